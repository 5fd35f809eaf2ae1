"""Where the cube went in FetchPush-Obstacle training runs, read from each run's last checkpoint.

    python docs/results/fetchpush_obstacle/cube_moves.py RUN_DIR [RUN_DIR ...]

The replay of a single-env run holds its episodes in order (``train_episode_steps`` each; the
whole run while it fits the buffer). For each episode: did the cube move more than 1 cm, get
past either end of the wall (|x - gripper start x| > the wall's half length), or reach the
goal's side of the wall (a cube centre 2.5 cm beyond its face)? Shares of all episodes and per
fifth of the run.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import yaml

from gsrl.envs.robotics.fetch_push import GRIPPER_XY, WALL_CENTRE, WALL_HALF_SIZE


def episode_flags(achieved: np.ndarray, length: int) -> dict[str, np.ndarray]:
    """Per-episode flags from the replay's achieved goals (``(n, 3)`` cube positions)."""
    achieved = achieved[np.any(achieved != 0, axis=1)]
    ep = achieved[: len(achieved) // length * length].reshape(-1, length, 3)
    moved = np.linalg.norm(ep[:, :, :2] - ep[:, :1, :2], axis=2).max(axis=1)
    beyond_end = np.abs(ep[:, :, 0] - GRIPPER_XY[0]).max(axis=1) > WALL_HALF_SIZE[0]
    goal_side = (ep[:, :, 1] > WALL_CENTRE[1] + WALL_HALF_SIZE[1] + 0.025).any(axis=1)
    return {"moved > 1 cm": moved > 0.01, "past the wall's end": beyond_end,
            "on the goal's side": goal_side}


def main(run_dirs: list[str]) -> None:
    print("| run | episodes | " + " | ".join(
        f"{k} (all; per fifth)" for k in ("moved > 1 cm", "past the wall's end",
                                           "on the goal's side")) + " |")
    print("| --- | ---: | --- | --- | --- |")
    for run in map(Path, run_dirs):
        last = sorted((run / "checkpoints").glob("step_*"))[-1]
        length = yaml.safe_load((run / "config.yaml").read_text())["train_episode_steps"]
        with np.load(last / "arrays.npz") as arrays:
            key = next(k for k in arrays.files if k.endswith("achieved_goal"))
            flags = episode_flags(arrays[key].reshape(-1, 3), length)
        cells = []
        for f in flags.values():
            fifths = np.array_split(f, 5)
            per_fifth = " / ".join(f"{p.mean():.3f}" for p in fifths)
            cells.append(f"{f.mean():.3f} ({int(f.sum())}); {per_fifth}")
        n = len(next(iter(flags.values())))
        print(f"| {run.name} ({last.name}) | {n} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main(sys.argv[1:])
