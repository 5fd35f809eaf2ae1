"""Slow learning checks (excluded by default; run with `make test ARGS="-m slow"`).

Budgets are the ones measured on this project's 2-core machine (README, issue notes); each
asserts the best evaluation success within the budget, for one fixed seed.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from gsrl.config import build_config
from gsrl.train import train

pytestmark = pytest.mark.slow


def _best(tmp_path: Path, *sets: str) -> float:
    config = build_config(None, ["progress_bar=false", *sets])
    result = train(config, tmp_path / "run", echo=False)
    best = result.summary["best_success"]
    assert best is not None
    return float(best)


def test_her_learns_pointmaze_u(tmp_path: Path) -> None:
    # measured: seed 0 reaches 1.0 at 10k env steps (gamma 0.98 and 0.995); on PointMaze-U-Far
    # seeds 0, 1, 2 reach 1.0 at 5k, 5k and 10k
    assert _best(tmp_path, "env=PointMaze-U", "algo=her", "steps=20000", "seed=0") >= 0.8


def test_dqn_her_learns_gridmaze_u(tmp_path: Path) -> None:
    # measured: seed 0 reaches 1.0 at 45k env steps
    assert _best(tmp_path, "env=GridMaze-U", "algo=her", "steps=60000", "seed=0") >= 0.8


def test_gsrl_learns_pointmaze_u_far(tmp_path: Path) -> None:
    # measured with today's default, the deep route (eval every 2.5k, threads=1: the first 20k
    # steps of the docs/results/deep_route_pointmazes_5seeds/u runs): seeds 0, 1, 2 reach 0.9
    # at 5k, 2.5k and 5k with test-time planning (the policy alone at 7.5k each). The paper's GSRL
    # (gsrl.variant=paper) was trapped with seed 0 (README, "The paper's GSRL")
    best = [_best(tmp_path / f"s{seed}", "env=PointMaze-U-Far", "algo=gsrl", "steps=20000",
                  f"seed={seed}", "eval_freq=2500", "threads=1") for seed in (0, 1, 2)]
    assert all(b >= 0.8 for b in best), best


def test_gsrl_finds_and_learns_the_far_goal_of_pointmaze_s_far(tmp_path: Path) -> None:
    # a hard-exploration maze: HER (gamma 0.98) never reaches 0.9 in 50k on seeds 0 and 1;
    # the default GSRL on the point mazes' recipe (gamma 0.995) with seed 0 is at 0.5 / 0.4 /
    # 1.0 at 5k / 10k / 15k (threads=1, the docs/results/maze_backbone discount sweep's
    # gsrl[gamma995] run, evaluated every 2.5k); the paper's GSRL (gsrl.variant=paper) stays at
    # 0.0, its graph flat at ~106 nodes
    assert _best(tmp_path, "env=PointMaze-S-Far", "algo=gsrl", "steps=15000", "seed=0",
                 "eval_freq=5000", "threads=1") >= 0.8
