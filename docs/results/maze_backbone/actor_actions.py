"""What a run's final actor does over the whole maze: saturated, and towards the goal or not.

    python docs/results/maze_backbone/actor_actions.py RUN_DIR [RUN_DIR ...]

For each finished DDPG/TD3 run: 2000 states and goals drawn uniformly over the env's goal
bounds (``goal_low``/``goal_high`` of its config; a point maze's observation is its position),
normalised as the run's networks see them, and the deterministic actor's actions. Printed per
run: the share of action components at +-0.99 or beyond (tanh saturated), the mean ``|a|``,
the mean cosine between the action and the direction to the goal (1: straight at it, 0: no
relation), and the mean action (a constant action shows as a mean at +-1).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import torch as th

from gsrl.evaluate import load_run
from gsrl.sb3.normalize import find_normaliser


def actions(run_dir: str, n: int = 2000, seed: int = 0) -> dict[str, float | list[float]]:
    run = load_run(run_dir)
    low = np.asarray(run.config.goal_low, dtype=np.float64)
    high = np.asarray(run.config.goal_high, dtype=np.float64)
    rng = np.random.default_rng(seed)
    pos, goal = rng.uniform(low, high, (n, len(low))), rng.uniform(low, high, (n, len(low)))
    obs = {"observation": pos.astype(np.float32), "achieved_goal": pos.astype(np.float32),
           "desired_goal": goal.astype(np.float32)}
    norm = find_normaliser(run.eval_env)           # the run's input normaliser, if any
    if norm is not None:
        obs = norm.normalize_obs(obs)
    with th.no_grad():
        a = run.model.actor({k: th.as_tensor(v) for k, v in obs.items()}).numpy()
    to_goal = goal - pos
    cos = (a * to_goal).sum(1) / (np.linalg.norm(a, axis=1) * np.linalg.norm(to_goal, axis=1)
                                  + 1e-9)
    return {"saturated": float((np.abs(a) >= 0.99).mean()), "mean_abs": float(np.abs(a).mean()),
            "cos": float(cos.mean()), "mean": [float(x) for x in a.mean(0)]}


def main(runs: list[str]) -> None:
    print("| run | saturated (\\|a\\| >= 0.99) | mean \\|a\\| | cos(a, goal - s) | mean a |")
    print("| --- | --- | --- | --- | --- |")
    for r in runs:
        out = actions(r)
        mean = ", ".join(f"{x:+.2f}" for x in out["mean"])  # type: ignore[union-attr]
        print(f"| {Path(r).name} | {out['saturated']:.2f} | {out['mean_abs']:.2f} | "
              f"{out['cos']:.2f} | ({mean}) |")


if __name__ == "__main__":
    main(sys.argv[1:])
