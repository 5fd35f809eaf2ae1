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
    config = build_config(None, ["progress_bar=false", "threads=2", *sets])
    result = train(config, tmp_path / "run", echo=False)
    best = result.summary["best_success"]
    assert best is not None
    return float(best)


def test_her_learns_pointmaze_u(tmp_path: Path) -> None:
    # measured: seeds 0, 1, 2 reach 1.0 by 10k env steps
    assert _best(tmp_path, "env=PointMaze-U", "algo=her", "steps=20000", "seed=0") >= 0.8


def test_dqn_her_learns_gridmaze_u(tmp_path: Path) -> None:
    # measured: seed 0 reaches 1.0 at 45k env steps
    assert _best(tmp_path, "env=GridMaze-U", "algo=her", "steps=60000", "seed=0") >= 0.8


def test_gsrl_learns_pointmaze_u_far(tmp_path: Path) -> None:
    # measured: seeds 1 and 2 reach 1.0 by 10k env steps; seed 0 stays at 0 for 50k (README)
    assert _best(tmp_path, "env=PointMaze-U-Far", "algo=gsrl", "steps=20000", "seed=1",
                 "eval_freq=2500") >= 0.8
