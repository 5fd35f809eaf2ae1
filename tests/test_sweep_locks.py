"""Sweeps and the run lock: a sweep re-run beside another process that holds one of its runs
(the same sweep in another terminal, a ``gsrl train --resume``) neither deletes nor trains
that run; it reports it held and exits 1, and the next re-run picks it up."""

from __future__ import annotations

import csv
import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from typer.testing import CliRunner

from gsrl.cli import app
from gsrl.experiments.runner import RunJob, run_job
from gsrl.experiments.sweep import compare
from gsrl.run_lock import LOCK_FILE
from test_experiments_sweep import QUIET, FakeBackend, _compare, backend  # noqa: F401
from test_run_lock import hold

HELD = "PointMaze-U__her__0"


@pytest.fixture
def held_run(tmp_path: Path) -> Iterator[tuple[Path, subprocess.Popen[str]]]:
    """A sweep directory whose run HELD is unfinished (a partial file, no checkpoint: the
    resume rule would delete it) and held by another live process."""
    out = tmp_path / "sweep"
    run = out / "runs" / HELD
    run.mkdir(parents=True)
    (run / "progress.csv").write_text("time/total_timesteps\n200\n")
    proc = hold(run)
    yield out, proc
    proc.kill()
    proc.wait()


def test_a_sweep_leaves_a_run_another_process_holds_alone(
        held_run: tuple[Path, subprocess.Popen[str]], backend: FakeBackend) -> None:  # noqa: F811
    out, proc = held_run
    run = out / "runs" / HELD
    result = _compare(out, algos=("her",))
    assert list(result.held) == [HELD]
    assert result.held[HELD].startswith(f"held by pid {proc.pid} on host {socket.gethostname()}")
    assert backend.names == {"PointMaze-U__her__1"}     # not trained twice
    assert (run / "progress.csv").read_text() == "time/total_timesteps\n200\n"   # untouched
    assert not (run / "spec.json").exists() and not (run / "error.txt").exists()
    proc.kill()
    proc.wait()
    backend.jobs.clear()
    again = _compare(out, algos=("her",))   # its holder is gone: now it runs, once
    assert backend.names == {HELD} and not again.held
    assert again.skipped == ["PointMaze-U__her__1"]


def test_compare_reports_held_runs_and_exits_1(
        held_run: tuple[Path, subprocess.Popen[str]], backend: FakeBackend) -> None:  # noqa: F811
    out, proc = held_run
    cli = CliRunner().invoke(app, ["compare", "--envs", "PointMaze-U", "--algos", "her",
                                   "--seeds", "2", "--steps", "3000", "--out", str(out)])
    assert cli.exit_code == 1, (cli.stdout, cli.stderr)
    assert f"{HELD}: held by pid {proc.pid}" in cli.stdout
    assert "1 of 2 runs are held by another process" in cli.stderr
    assert "failed" not in cli.stderr


def test_a_worker_does_not_touch_a_run_another_process_holds(
        held_run: tuple[Path, subprocess.Popen[str]]) -> None:
    """Between the driver's check and the worker's start another process took the run: the
    worker reports it held, writing nothing (no train.log line, no error.txt)."""
    out, proc = held_run
    run = out / "runs" / HELD
    outcome = run_job(RunJob(HELD, str(run), {"env": "PointMaze-U", "algo": "her"}))
    assert outcome.status == "held" and f"pid {proc.pid}" in outcome.error
    assert sorted(p.name for p in run.iterdir()) == sorted([LOCK_FILE, "progress.csv"])


SETS = ["batch_size=16", "net_arch=[16,16]", "gradient_steps=1", "learning_starts=100",
        "eval_freq=400", "eval_episodes=1", "eval_episode_steps=20", "buffer_size=20000",
        "train_episode_steps=100", "checkpoint_every=200"]


def _sweep_training(out: Path, run: Path, seeds: int = 1) -> subprocess.Popen[str]:
    """``gsrl compare`` of ``seeds`` long HER runs on one worker in a new session, returned
    once its worker trains ``run``."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "gsrl.cli", "compare", "--envs", "PointMaze-U", "--algos", "her",
         "--seeds", str(seeds), "--steps", "200000", "--out", str(out), "--workers", "1",
         *[a for s in SETS for a in ("--set", s)]],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        deadline = time.monotonic() + 240
        while not (run / "progress.csv").is_file():
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "the sweep did not start training"
            time.sleep(0.2)
    except BaseException:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        raise
    return proc


def test_the_same_sweep_in_a_second_terminal_trains_no_run_twice(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    run = out / "runs" / "PointMaze-U__her__0"
    first = _sweep_training(out, run)
    try:
        worker = json.loads((run / LOCK_FILE).read_text())["pid"]
        assert worker not in (first.pid, os.getpid())
        spec = (run / "spec.json").read_text()
        second = compare(["PointMaze-U"], ["her"], 1, out, steps=200000, sets=SETS,
                         workers=1, console=QUIET)
        assert second.held == {run.name: second.held[run.name]}
        assert f"pid {worker}" in second.held[run.name]
        assert not second.finished and not second.failed
        assert (run / "spec.json").read_text() == spec and run.is_dir()
        assert json.loads((run / LOCK_FILE).read_text())["pid"] == worker   # still training
    finally:
        os.killpg(first.pid, signal.SIGKILL)
        first.communicate()
    with (run / "progress.csv").open() as f:
        steps = [int(float(r["time/total_timesteps"])) for r in csv.DictReader(f)]
    assert steps == sorted(steps)   # one writer: no second run's rows in between


def _running(pid: int) -> bool:
    """The process exists and is not a zombie (Linux: its /proc state)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return False
    return stat.rpartition(")")[2].split()[0] != "Z"


@pytest.mark.parametrize(("stop", "seeds"), [(signal.SIGKILL, 1), (signal.SIGTERM, 2)])
def test_a_worker_whose_sweep_driver_dies_checkpoints_and_stops(
        tmp_path: Path, stop: signal.Signals, seeds: int) -> None:
    """``kill -9`` (or SIGTERM) of the ``gsrl compare`` process alone: its pool worker does not
    train on as an orphan holding the run; it checkpoints, stops and frees the run for the
    re-run. With a second run queued behind it (which the pool had already handed the worker)
    the worker does not start that one: the re-run finds it untouched."""
    from gsrl.run_lock import holder_of

    out = tmp_path / "sweep"
    run = out / "runs" / "PointMaze-U__her__0"
    queued = out / "runs" / "PointMaze-U__her__1"
    first = _sweep_training(out, run, seeds=seeds)
    try:
        worker = json.loads((run / LOCK_FILE).read_text())["pid"]
        os.kill(first.pid, stop)                    # the driver only, not its process group
        deadline = time.monotonic() + 120
        while holder_of(run) is not None or _running(worker):
            assert time.monotonic() < deadline, f"worker {worker} still runs"
            time.sleep(0.2)
        first.communicate(timeout=30)               # no process left writing to its pipes
    finally:
        try:
            os.killpg(first.pid, signal.SIGKILL)   # whatever is left of the group
        except ProcessLookupError:
            pass
    log = (run / "train.log").read_text()
    assert "gsrl: run stopped: RunStopped: stopped by SIGTERM" in log
    assert "Exception in thread" not in log
    assert any((run / "checkpoints").iterdir())
    assert not (queued / "train.log").exists() and not (queued / "progress.csv").exists()
