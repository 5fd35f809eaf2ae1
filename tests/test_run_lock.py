"""One writer per run directory (:mod:`gsrl.run_lock`): a second ``gsrl train`` on a run another
live process holds is one line, exit 2, naming the holder; a lock left by a dead process is
taken over with a one-line notice. The holders are real processes."""

from __future__ import annotations

import csv
import errno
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
import yaml

from cli_helpers import gsrl_here
from gsrl.config import ConfigError, TrainConfig
from gsrl.run_dirs import check_run_dir
from gsrl.run_lock import LOCK_FILE, RunLockedError, RunLockSlot, acquire, holder_of
from gsrl.sb3.checkpoint import list_checkpoints
from gsrl.train import train

HOLD = ("import sys, time; from gsrl.run_lock import acquire; lock = acquire(sys.argv[1]); "
        "print('held', flush=True); time.sleep(600)")


def hold(run: Path) -> subprocess.Popen[str]:
    """Another process that takes ``run``'s lock and keeps it."""
    proc = subprocess.Popen([sys.executable, "-c", HOLD, str(run)], stdout=subprocess.PIPE,
                            text=True)
    assert proc.stdout is not None and proc.stdout.readline() == "held\n"
    return proc


@pytest.fixture
def holder(tmp_path: Path) -> Iterator[tuple[Path, subprocess.Popen[str]]]:
    """A run directory (config and a checkpoint, as `gsrl train` leaves them) held by a live
    process."""
    run = tmp_path / "run"
    (run / "checkpoints" / "step_0000000200").mkdir(parents=True)
    config = TrainConfig(env="PointMaze-U", algo="her", steps=400)
    (run / "config.yaml").write_text(yaml.safe_dump(config.to_dict(), sort_keys=False))
    (run / "progress.csv").write_text("time/total_timesteps\n200\n")
    proc = hold(run)
    yield run, proc
    proc.kill()
    proc.wait()


def _files(run: Path) -> dict[str, bytes]:
    return {str(p.relative_to(run)): p.read_bytes() for p in sorted(run.rglob("*"))
            if p.is_file()}


def _refused(p: subprocess.CompletedProcess[str], pid: int) -> None:
    assert p.returncode == 2, (p.stdout, p.stderr)
    lines = p.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("gsrl: error: "), p.stderr
    assert f"pid {pid} on host {socket.gethostname()}" in lines[0] and "in use" in lines[0]
    assert p.stdout == ""


def test_a_live_holder_refuses_a_second_writer(holder: tuple[Path, subprocess.Popen[str]],
                                               capsys: pytest.CaptureFixture[str]) -> None:
    run, proc = holder
    before = _files(run)
    _refused(gsrl_here(capsys, "train", "--resume", str(run), "--no-progress"), proc.pid)
    for extra in ([], ["--overwrite"]):
        _refused(gsrl_here(capsys, "train", "--env", "PointMaze-U", "--run-dir", str(run),
                           "--no-progress", *extra), proc.pid)
    with pytest.raises(RunLockedError, match=f"pid {proc.pid} on host"):
        train(TrainConfig(env="PointMaze-U", algo="her", steps=400), run, resume=True,
              echo=False)
    with pytest.raises(RunLockedError):
        acquire(run)
    assert holder_of(run) is not None and holder_of(run).pid == proc.pid  # type: ignore[union-attr]
    assert _files(run) == before   # nothing written, nothing deleted


def test_a_dead_holders_lock_is_taken_over_with_a_notice(
        holder: tuple[Path, subprocess.Popen[str]]) -> None:
    run, proc = holder
    proc.send_signal(signal.SIGKILL)   # dies holding it: the OS drops the flock, the name stays
    proc.wait()
    assert json.loads((run / LOCK_FILE).read_text())["pid"] == proc.pid
    assert holder_of(run) is None
    notices: list[str] = []
    with acquire(run, notice=notices.append):
        mine = json.loads((run / LOCK_FILE).read_text())
        assert mine["pid"] == os.getpid() and mine["host"] == socket.gethostname()
    assert len(notices) == 1 and f"left by pid {proc.pid}" in notices[0]
    assert "that process is gone" in notices[0]
    assert (run / LOCK_FILE).read_text() == ""   # released cleanly: nothing left to take over


def test_stale_content_of_a_dead_pid_on_this_host_is_taken_over(tmp_path: Path) -> None:
    done = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)
    dead = int(done.stdout)
    (tmp_path / LOCK_FILE).write_text(json.dumps({"host": socket.gethostname(), "pid": dead}))
    notices: list[str] = []
    lock = acquire(tmp_path, notice=notices.append)
    lock.release()
    assert len(notices) == 1 and f"pid {dead}" in notices[0] and "gone" in notices[0]


def test_the_lock_is_reentrant_in_one_process_and_released_by_the_last(tmp_path: Path) -> None:
    outer = acquire(tmp_path)
    with RunLockSlot(tmp_path) as slot:
        slot.acquire()
        slot.acquire()   # once per slot
    assert json.loads((tmp_path / LOCK_FILE).read_text())["pid"] == os.getpid()
    probe = subprocess.run([sys.executable, "-c", HOLD, str(tmp_path)], capture_output=True,
                           text=True, timeout=120)
    assert probe.returncode != 0 and "RunLockedError" in probe.stderr   # still held
    outer.release()
    assert (tmp_path / LOCK_FILE).read_text() == "" and holder_of(tmp_path) is None


def test_a_run_directory_that_cannot_be_locked_is_one_line(tmp_path: Path) -> None:
    (tmp_path / LOCK_FILE).mkdir()   # stands for a file that cannot be opened for writing
    with pytest.raises(ConfigError, match="cannot take the lock of run directory"):
        acquire(tmp_path)


def test_a_lock_file_alone_is_not_a_run(tmp_path: Path) -> None:
    acquire(tmp_path).release()
    assert check_run_dir(tmp_path) == tmp_path   # no "already holds a run"


def test_without_flock_the_named_live_holder_still_refuses(
        holder: tuple[Path, subprocess.Popen[str]], monkeypatch: pytest.MonkeyPatch) -> None:
    """A filesystem that refuses flock (ENOLCK): the pid in the file decides."""
    run, proc = holder

    def no_flock(fd: int, op: int) -> None:
        raise OSError(errno.ENOLCK, "No locks available")

    monkeypatch.setattr("gsrl.run_lock.fcntl.flock", no_flock)
    with pytest.raises(RunLockedError, match=f"pid {proc.pid}"):
        acquire(run)
    proc.kill()
    proc.wait()
    notices: list[str] = []
    acquire(run, notice=notices.append).release()
    assert len(notices) == 1 and "gone" in notices[0]


# ---------------------------------------------------------------------------- a real run
def _steps(run: Path) -> list[int]:
    with (run / "progress.csv").open() as f:
        return [int(float(r["time/total_timesteps"])) for r in csv.DictReader(f)]


def test_a_training_process_refuses_a_second_resume_of_its_run(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = tmp_path / "run"
    sets = ["batch_size=16", "net_arch=[16,16]", "gradient_steps=1", "learning_starts=100",
            "eval_freq=400", "eval_episodes=1", "eval_episode_steps=20", "threads=1",
            "buffer_size=20000"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "gsrl.cli", "train", "--env", "GridMaze-U", "--algo", "her",
         "--steps", "200000", "--run-dir", str(run), "--no-progress", "--checkpoint-every",
         "200", *[a for s in sets for a in ("--set", s)]],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 180
        while not list_checkpoints(run):
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "no checkpoint"
            time.sleep(0.2)
        assert json.loads((run / LOCK_FILE).read_text())["pid"] == proc.pid
        _refused(gsrl_here(capsys, "train", "--resume", str(run), "--no-progress"), proc.pid)
        proc.send_signal(signal.SIGTERM)
        _out, err = proc.communicate(timeout=120)
        assert proc.returncode == 128 + signal.SIGTERM, err
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    steps = _steps(run)
    assert steps == sorted(steps)
    assert (run / LOCK_FILE).read_text() == ""   # a stopped run releases its lock
