"""Tiny real sweeps (2 algorithms x 2 seeds, 1000 env steps, tiny networks) on the local
process pool and on a local Ray instance: every run trains, logs, saves its map snapshots,
and a second invocation resumes with nothing left to do. And ``gsrl compare`` with a budget
below ``eval_freq`` (no evaluation at all) finishes and says n/a."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rich.console import Console

from gsrl.experiments.backends import ray_available
from gsrl.experiments.sweep import compare

TINY = ["buffer_size=20000", "gradient_steps=2", "batch_size=16", "net_arch=16,16", "eval_freq=500",
        "eval_episodes=1", "learning_starts=400", "map_episodes=2,5"]
RUNS = {f"PointMaze-U__{a}__{s}" for a in ("gsrl", "her") for s in (0, 1)}


def _check_sweep(out: Path) -> None:
    for name in RUNS:
        run = out / "runs" / name
        summary = json.loads((run / "summary.json").read_text())
        assert summary["total_timesteps"] == 1000 and summary["evaluations"] == 2
        assert summary["seed"] == int(name[-1])
        log = (run / "train.log").read_text()
        assert "step     1000  eval success" in log, log
        config = json.loads((run / "spec.json").read_text())["config"]
        assert config["threads"] == 1 and config["progress_bar"] is False
        for n in (2, 5):  # GSRL's map and HER's passive graph are both saved
            with np.load(run / "maps" / f"episode_{n:05d}.npz", allow_pickle=False) as snap:
                assert int(snap["episode"]) == n and snap["nodes"].size > 1
                groups = snap["group_member"].shape[0]
                assert groups == (3 if "gsrl" in name else 0)
    md = (out / "summary.md").read_text()
    assert "| PointMaze-U | `gsrl` | 2/2 |" in md and "| PointMaze-U | `her` | 2/2 |" in md
    for png in ("learning_curves.png", "exploration.png", "maps/PointMaze-U__gsrl__0.png",
                "maps/PointMaze-U__her__0.png"):
        assert (out / "plots" / png).is_file(), png


def _sweep(out: Path, backend: str):
    with open(os.devnull, "w") as sink:
        return compare(["PointMaze-U"], ["gsrl", "her"], 2, out, steps=1000, sets=TINY,
                       backend=backend, workers=2, console=Console(file=sink))


def test_tiny_sweep_on_the_local_process_pool(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    result = _sweep(out, "local")
    assert set(result.finished) == RUNS and not result.failed, result.failed
    _check_sweep(out)
    again = _sweep(out, "local")  # resume: everything is finished
    assert set(again.skipped) == RUNS and not again.finished


@pytest.mark.skipif(not ray_available(), reason="Ray is not installed: pip install 'gsrl[ray]'")
def test_tiny_sweep_on_a_local_ray(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    result = _sweep(out, "ray")
    assert set(result.finished) == RUNS and not result.failed, result.failed
    _check_sweep(out)


def test_compare_without_any_evaluation_finishes_and_says_na(tmp_path: Path) -> None:
    """300 steps with eval_freq 5000 (no evaluation at all) finish with n/a, exit 0. (One run:
    the summary and plots of several such runs, mixed with evaluated ones, are tested on
    synthetic runs in test_experiments_summary.py and test_plotting_sweep.py.)"""
    out = tmp_path / "sweep"
    p = subprocess.run(
        [sys.executable, "-m", "gsrl.cli", "compare", "--envs", "PointMaze-U", "--algos", "her",
         "--seeds", "1", "--steps", "300", "--out", str(out), "--workers", "1",
         "--set", "eval_freq=5000", "--set", "learning_starts=400", "--set", "batch_size=16",
         "--set", "net_arch=16,16", "--set", "map_episodes=1", "--set", "buffer_size=20000"],
        capture_output=True, text=True, timeout=300,
        env={**os.environ, "PYTHONWARNINGS": "ignore", "COLUMNS": "200"})
    assert p.returncode == 0, (p.stdout, p.stderr)
    assert "Traceback" not in p.stderr
    assert "done PointMaze-U__her__0 in" in p.stdout, p.stdout
    assert "final n/a, best n/a, steps to 0.5 n/a" in p.stdout, p.stdout
    run = out / "runs" / "PointMaze-U__her__0"
    summary = json.loads((run / "summary.json").read_text())
    assert summary["evaluations"] == 0 and summary["final_success"] is None
    md = (out / "summary.md").read_text()
    assert "| PointMaze-U | `her` | 1/1 (1 without evaluation) | n/a | n/a | n/a | n/a | n/a |" \
        in md, md
    for png in ("learning_curves.png", "exploration.png", "maps/PointMaze-U__her__0.png"):
        assert (out / "plots" / png).is_file(), png
