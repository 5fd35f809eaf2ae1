"""Where AntMaze runs stand: evaluations, map size, and how far the ant walks in training.

    python docs/results/antmaze_anchor_schedule/status.py RUN_DIR [RUN_DIR ...]

From each run's ``progress.csv``: the env steps reached, every evaluation (planning / the
policy alone for GSRL) and the graph's nodes. From its last checkpoint's replay (a single-env
run stores its episodes in order): per quarter of the stored episodes, the mean over episodes
of the torso's largest distance from the episode's start, and the share of episodes that
ended with the ant upside down, reached the U's connecting corridor (``x > 6``) and then the
goal's arm (``x < 2, y > 6``);
and, for 100,000 (transition, goal) pairs drawn as HER's ``future`` strategy draws them (a later
achieved goal of the same episode), the share of relabelled goals already within the success
radius (2.5) and within the run's reward radius of the transition's next achieved goal: the
share of HER's relabelled rewards that say "reached".
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np
import yaml


def _evaluations(rows: list[dict[str, str]]) -> str:
    out = []
    for r in rows:
        if r.get("eval/success_rate"):
            k = int(float(r["time/total_timesteps"])) // 1000
            policy = r.get("eval_policy/success_rate")
            out.append(f"{k}k: {float(r['eval/success_rate']):.1f}"
                       + (f"/{float(policy):.1f}" if policy else ""))
    return ", ".join(out) or "none yet"


def _walks(run: Path) -> str:
    checkpoints = sorted((run / "checkpoints").glob("step_*"))
    if not checkpoints:
        return "no checkpoint"
    config = yaml.safe_load((run / "config.yaml").read_text())
    length = config["train_episode_steps"]
    radius = float(config.get("reward_radius") or 0.0) or 2.5
    with np.load(checkpoints[-1] / "arrays.npz") as arrays:
        key = next(k for k in arrays.files if k.endswith("next_observations.achieved_goal"))
        ag = arrays[key].reshape(-1, 2)
        key = next(k for k in arrays.files if k.endswith("next_observations.observation"))
        obs = arrays[key].reshape(-1, arrays[key].shape[-1])
    stored = np.any(ag != 0, axis=1)
    ag, obs = ag[stored], obs[stored]
    ep = ag[: len(ag) // length * length].reshape(-1, length, 2)
    # the torso's quaternion is observation[1:5] (w, x, y, z): its up axis points down when
    # 1 - 2 (qx^2 + qy^2) < 0
    last = obs[: len(ep) * length].reshape(len(ep), length, -1)[:, -1]
    upside_down = 1 - 2 * (last[:, 2] ** 2 + last[:, 3] ** 2) < 0
    far = np.linalg.norm(ep - ep[:, :1], axis=2).max(axis=1)
    corridor = (ep[:, :, 0] > 6).any(axis=1)
    far_arm = ((ep[:, :, 0] < 2) & (ep[:, :, 1] > 6)).any(axis=1) & corridor
    quarters = " / ".join(f"{q.mean():.1f}" for q in np.array_split(far, 4))
    rng = np.random.default_rng(0)
    e = rng.integers(0, len(ep), 100_000)
    t = rng.integers(0, length, 100_000)
    later = t + (rng.random(100_000) * (length - t)).astype(np.int64)   # t .. length - 1
    gap = np.linalg.norm(ep[e, t] - ep[e, later], axis=1)
    return (f"{checkpoints[-1].name}: {len(ep)} episodes; largest distance from the start "
            f"{quarters}; ends upside down: {upside_down.mean():.2f}; corridor "
            f"{corridor.mean():.3f}, goal arm {far_arm.mean():.3f}; "
            f"relabelled goals reached within 2.5: {np.mean(gap < 2.5):.3f}, within the reward "
            f"radius {radius:g}: {np.mean(gap < radius):.3f}")


def main(runs: list[str]) -> None:
    print("| run | env steps | evaluations (planning / policy alone) | graph nodes | "
          "training episodes (last checkpoint) |")
    print("| --- | ---: | --- | ---: | --- |")
    for run in map(Path, runs):
        with (run / "progress.csv").open() as f:
            rows = list(csv.DictReader(f))
        nodes = next((r["graph/nodes"] for r in reversed(rows) if r.get("graph/nodes")), "")
        steps = int(float(rows[-1]["time/total_timesteps"]))
        print(f"| {run.name} | {steps} | {_evaluations(rows)} | {float(nodes or 0):.0f} | "
              f"{_walks(run)} |")


if __name__ == "__main__":
    main(sys.argv[1:])
