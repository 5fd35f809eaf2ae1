"""A failed write loses nothing: a checkpoint or final save that fails part way (a full disk, a
permission error, injected here) leaves the previous checkpoint and ``progress.csv`` intact and
stops the run with one line naming the path and the cause; ``gsrl train --resume`` continues
once the cause is gone."""

from __future__ import annotations

import csv
import errno
import json
import re
from pathlib import Path
from typing import Any

import pytest

from cli_helpers import gsrl_here
from gsrl import final_model
from gsrl.experiments.runner import RunJob, run_job
from gsrl.run_files import replace_file
from gsrl.sb3 import checkpoint
from gsrl.sb3.checkpoint import list_checkpoints, load_checkpoint, write_snapshot

SETS = ["batch_size=16", "net_arch=[16,16]", "gradient_steps=1", "learning_starts=100",
        "eval_freq=200", "eval_episodes=1", "eval_episode_steps=20", "threads=1",
        "buffer_size=20000", "train_episode_steps=100"]


def _train(capsys: pytest.CaptureFixture[str], run: Path, *extra: str) -> Any:
    return gsrl_here(capsys, "train", "--env", "PointMaze-U", "--algo", "her", "--run-dir",
                     str(run), "--no-progress", *[a for s in SETS for a in ("--set", s)],
                     *extra)


def _rows(run: Path) -> list[list[str]]:
    with (run / "progress.csv").open(newline="") as f:
        return list(csv.reader(f))


def _fail_on_call(monkeypatch: pytest.MonkeyPatch, owner: Any, name: str, call: int,
                  exc: OSError) -> None:
    """The ``call``-th call of ``owner.name`` raises ``exc`` (the ones before work)."""
    real = getattr(owner, name)
    calls = [0]

    def flaky(*args: Any, **kwargs: Any) -> Any:
        calls[0] += 1
        if calls[0] == call:
            raise exc
        return real(*args, **kwargs)

    monkeypatch.setattr(owner, name, flaky)


def test_a_checkpoint_that_cannot_be_written_stops_the_run_and_loses_nothing(
        tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    run = tmp_path / "run"
    with monkeypatch.context() as patch:   # the second checkpoint's tensors: the disk is full
        _fail_on_call(patch, checkpoint.th, "save", 2,
                      OSError(errno.ENOSPC, "No space left on device"))
        p = _train(capsys, run, "--steps", "1000", "--checkpoint-every", "200")
    assert p.returncode == 1, (p.stdout, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    failed = re.search(r"could not write checkpoint (step_\d{10}) \(([^)]*)\)", lines[0])
    assert failed is not None, lines[0]
    assert failed[2] == str(run / "checkpoints" / failed[1])
    assert "No space left on device" in lines[0] and "--resume" in lines[0]
    (first,) = list_checkpoints(run)   # the one written before: kept, and it verifies
    assert first.name < failed[1]
    ckpt = load_checkpoint(first)   # verifies against its manifest
    kept = int(ckpt.state["csv_rows"])
    ckpt.close()
    assert not list((run / "checkpoints").glob("*.tmp"))   # the torn write is cleaned up
    rows = _rows(run)
    assert len(rows) - 1 >= kept and len({tuple(r) for r in rows}) == len(rows)
    assert not (run / "summary.json").exists()
    # the cause is gone: the run continues from the checkpoint that was kept
    p = gsrl_here(capsys, "train", "--resume", str(run), "--no-progress")
    assert p.returncode == 0, p.stderr
    assert f"resumed at step {int(first.name[5:])}" in p.stdout
    assert json.loads((run / "summary.json").read_text())["total_timesteps"] == 1000


def test_a_final_save_that_fails_is_finished_by_resume_without_training_again(
        tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    run = tmp_path / "run"
    with monkeypatch.context() as patch:   # model.zip: permission denied
        _fail_on_call(patch, final_model, "replace_file", 2,   # 1: normaliser.npz
                      PermissionError(errno.EACCES, "Permission denied"))
        p = _train(capsys, run, "--steps", "400", "--set", "normalize=true")
    assert p.returncode == 1, (p.stdout, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    assert f"could not write model.zip ({run / 'model.zip'})" in lines[0]
    assert "Permission denied" in lines[0] and f"gsrl train --resume {run}" in lines[0]
    assert not (run / "summary.json").exists() and not (run / "model.zip").exists()
    newest = list_checkpoints(run)[-1]
    assert newest.name == "step_0000000400"
    rows = _rows(run)
    p = gsrl_here(capsys, "train", "--resume", str(run), "--no-progress")
    assert p.returncode == 0, p.stderr
    assert json.loads((run / "summary.json").read_text())["total_timesteps"] == 400
    assert (run / "model.zip").is_file() and (run / "model" / "manifest.json").is_file()
    assert _rows(run) == rows   # nothing trained twice
    p = gsrl_here(capsys, "eval", str(run), "--episodes", "1")
    assert p.returncode == 0, p.stderr


def test_a_sweep_keeps_a_run_stopped_by_a_failed_write_resumable(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """In a sweep such a run is unfinished, not failed: re-running resumes it."""
    from gsrl.config import build_config

    config = build_config(None, [*SETS, "env=PointMaze-U", "algo=her", "steps=600",
                                 "checkpoint_every=200", "progress_bar=false"]).to_dict()
    job = RunJob("PointMaze-U__her__0", str(tmp_path / "run"), config)
    with monkeypatch.context() as patch:
        _fail_on_call(patch, checkpoint.th, "save", 2,
                      OSError(errno.ENOSPC, "No space left on device"))
        outcome = run_job(job)
    assert outcome.status == "failed" and "No space left on device" in outcome.error
    assert not (tmp_path / "run" / "error.txt").exists()   # so the sweep resumes it
    assert "run stopped" in (tmp_path / "run" / "train.log").read_text()
    assert len(list_checkpoints(tmp_path / "run")) == 1   # the first, kept


def test_a_file_replaced_whole_or_not_at_all(tmp_path: Path) -> None:
    target = tmp_path / "model.zip"
    target.write_bytes(b"old")
    with pytest.raises(OSError, match="No space"), replace_file(target) as out:
        out.write(b"new, half")
        raise OSError(errno.ENOSPC, "No space left on device")
    assert target.read_bytes() == b"old" and sorted(p.name for p in tmp_path.iterdir()) == \
        ["model.zip"]
    with replace_file(target) as out:
        out.write(b"new")
    assert target.read_bytes() == b"new"


def test_a_snapshot_replaced_whole_or_not_at_all(tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    final = tmp_path / "model"
    write_snapshot(final, {"step": 1}, {"a": 1}, {}, {})
    before = {p.name: p.read_bytes() for p in final.iterdir()}

    def denied(*_args: Any, **_kwargs: Any) -> None:
        raise PermissionError(errno.EACCES, "Permission denied")

    monkeypatch.setattr("gsrl.sb3.checkpoint.th.save", denied)
    with pytest.raises(PermissionError):
        write_snapshot(final, {"step": 2}, {"a": 2}, {}, {})
    assert {p.name: p.read_bytes() for p in final.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model"]
