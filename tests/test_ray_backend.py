"""Ray sweeps with ``--storage``: the storage sync on a local path and a ``file://``
URI, bad ``--storage`` values, and on a local Ray instance a task whose worker is killed with
SIGKILL mid-run, retried by Ray (or re-run by the same command) and resumed from its newest
checkpoint in storage, giving the uninterrupted run's ``progress.csv``."""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rich.console import Console

from gsrl.config import ConfigError
from gsrl.experiments.backends import ray_available
from resume_helpers import logged_rows

# CI sets GSRL_REQUIRE_RAY: there a missing ray extra fails instead of skipping these tests
REQUIRED = bool(os.environ.get("GSRL_REQUIRE_RAY"))
if REQUIRED:
    import pyarrow  # noqa: F401
    import ray  # noqa: F401
else:
    pytest.importorskip("pyarrow", reason="--storage needs pyarrow: pip install 'gsrl[ray]'")

from gsrl.experiments.storage import RunStorage, open_storage  # noqa: E402
from gsrl.experiments.sweep import compare  # noqa: E402

needs_ray = pytest.mark.skipif(not REQUIRED and not ray_available(),
                               reason="Ray is not installed: pip install 'gsrl[ray]'")

NAME = "PointMaze-U__gsrl__0"
# 3 training episodes of 200 steps, a checkpoint after each (exact resume needs nothing else:
# every config resumes exactly; tiny networks keep the run short)
STEPS = 600
SETS = ["buffer_size=20000", "gradient_steps=2", "batch_size=16", "net_arch=16,16", "eval_freq=200",
        "eval_episodes=1", "learning_starts=100", "checkpoint_every=200", "map_episodes=1,2"]


# ---------------------------------------------------------------------------- the sync
def _fake_run(run: Path, steps: tuple[int, ...], finished: bool = False) -> None:
    """A run directory with logs and complete checkpoints at ``steps``."""
    (run / "maps").mkdir(parents=True, exist_ok=True)
    (run / "progress.csv").write_text("time/total_timesteps\n" +
                                      "".join(f"{s}\n" for s in steps))
    (run / "config.yaml").write_text("seed: 0\n")
    (run / "maps" / "episode_00001.npz").write_bytes(b"\x00map")
    for step in steps:
        ckpt = run / "checkpoints" / f"step_{step:010d}"
        ckpt.mkdir(parents=True, exist_ok=True)
        data = os.urandom(3 << 20)   # more than one copy chunk
        (ckpt / "arrays.npz").write_bytes(data)
        (ckpt / "manifest.json").write_text(json.dumps(   # as a real one: the files' hashes
            {"step": step, "sha256": hashlib.sha256(data).hexdigest()}))
    (run / "checkpoints" / "step_0000009999.tmp").mkdir(exist_ok=True)  # a torn local write
    if finished:
        (run / "summary.json").write_text('{"total_timesteps": 1}')


def _tree(root: Path) -> dict[str, bytes]:
    return {p.relative_to(root).as_posix(): p.read_bytes()
            for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("as_uri", [False, True], ids=["path", "file-uri"])
def test_push_mirrors_a_run_and_pull_restores_it(tmp_path: Path, as_uri: bool) -> None:
    where = tmp_path / "store"
    store = open_storage(where.as_uri() if as_uri else str(where))
    assert isinstance(store, RunStorage) and store.root == str(where)
    run = tmp_path / "node" / NAME
    _fake_run(run, (200, 400))
    store.write_text(NAME, "spec.json", '{"config": {"seed": 0}}')   # the driver's record
    store.push(NAME, run)
    stored = where / NAME
    assert {k: v for k, v in _tree(stored).items() if k != "spec.json"} == _tree(run)
    assert not list(stored.rglob("*.part")) and not (stored / "checkpoints" /
                                                      "step_0000009999.tmp").exists()
    assert store.status(store.files(NAME)) == "unfinished"
    assert store.recorded_config(NAME) == {"seed": 0}

    # the next checkpoint: the oldest is pruned locally, so in storage too
    _fake_run(run, (600,))
    shutil.rmtree(run / "checkpoints" / "step_0000000200")
    store.push(NAME, run)
    assert sorted(p.name for p in (stored / "checkpoints").iterdir()) == \
        ["step_0000000400", "step_0000000600"]
    # an upload cut off before its manifest: never pulled
    torn = stored / "checkpoints" / "step_0000000800"
    torn.mkdir()
    (torn / "arrays.npz").write_bytes(b"half")

    back = tmp_path / "retry" / NAME
    pulled = store.pull(NAME, back)
    assert pulled == ["checkpoints/step_0000000400", "checkpoints/step_0000000600"]
    assert {k: v for k, v in _tree(back).items() if k != "spec.json"} == _tree(run)
    assert (back / "spec.json").is_file()

    # the end: summary.json marks the run finished; the driver's copy has no checkpoints
    (run / "summary.json").write_text('{"total_timesteps": 600}')
    store.push(NAME, run)
    assert not torn.exists()   # what the node does not have is deleted
    assert store.status(store.files(NAME)) == "finished"
    assert set(store.index()) == {NAME}
    out = tmp_path / "out" / NAME
    store.collect(NAME, out)
    got = _tree(out)
    assert "summary.json" in got and "progress.csv" in got and "maps/episode_00001.npz" in got
    assert not any(k.startswith("checkpoints/") for k in got)


def test_a_changed_checkpoint_of_the_same_step_is_uploaded_again(tmp_path: Path) -> None:
    store = open_storage(str(tmp_path / "store"))
    run = tmp_path / "node" / NAME
    _fake_run(run, (200,))
    store.push(NAME, run)
    _fake_run(run, (200,))   # the run started afresh: same step, other content
    store.push(NAME, run)
    stored = tmp_path / "store" / NAME / "checkpoints" / "step_0000000200" / "arrays.npz"
    assert stored.read_bytes() == (run / "checkpoints" / "step_0000000200" /
                                   "arrays.npz").read_bytes()


@pytest.mark.parametrize(("storage", "message"), [
    ("nosuch://bucket/x", "Unrecognized filesystem type"),
    ("{file}/below-a-file", "cannot write there"),
    ("mock:///x", "lives in one process"),
])
def test_bad_storage_is_one_line_exit_2_before_anything_runs(tmp_path: Path, storage: str,
                                                             message: str) -> None:
    (tmp_path / "file").write_text("not a directory")
    out = tmp_path / "sweep"
    p = subprocess.run(
        [sys.executable, "-m", "gsrl.cli", "compare", "--envs", "PointMaze-U", "--algos", "her",
         "--seeds", "1", "--steps", "600", "--out", str(out), "--backend", "ray",
         "--storage", storage.format(file=tmp_path / "file")],
        capture_output=True, text=True, timeout=120)
    assert p.returncode == 2, (p.stdout, p.stderr)
    assert p.stderr.startswith("gsrl: error: --storage") and message in p.stderr, p.stderr
    assert p.stderr.strip().count("\n") == 0 and not out.exists()


def test_storage_needs_the_ray_backend_and_retries_are_counted(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="--storage is for --backend ray"):
        compare(["PointMaze-U"], ["her"], 1, tmp_path / "o", storage=str(tmp_path / "s"))
    with pytest.raises(ConfigError, match="--max-retries -1"):
        compare(["PointMaze-U"], ["her"], 1, tmp_path / "o", backend="ray", max_retries=-1)


# ---------------------------------------------------------------------------- real runs
def _quiet() -> Console:
    return Console(file=open(os.devnull, "w"))


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The uninterrupted run, on the local backend."""
    out = tmp_path_factory.mktemp("reference")
    result = compare(["PointMaze-U"], ["gsrl"], 1, out, steps=STEPS, sets=SETS, workers=1,
                     console=_quiet())
    assert result.finished == [NAME], result.failed
    return out / "runs" / NAME


def test_a_run_finished_in_storage_is_collected_not_rerun(reference: Path,
                                                          tmp_path: Path) -> None:
    """The driver stopped after a task finished: the next sweep copies the run from storage
    (no Ray needed: nothing is left to run), and refuses one of another configuration."""
    store = open_storage(str(tmp_path / "store"))
    store.push(NAME, reference)
    store.write_text(NAME, "spec.json", (reference / "spec.json").read_text())
    out = tmp_path / "sweep"
    result = compare(["PointMaze-U"], ["gsrl"], 1, out, steps=STEPS, sets=SETS, backend="ray",
                     storage=str(tmp_path / "store"), console=_quiet())
    assert result.skipped == [NAME] and not result.finished and not result.failed
    run = out / "runs" / NAME
    assert logged_rows(run) == logged_rows(reference)
    assert (run / "summary.json").is_file() and not (run / "checkpoints").exists()
    assert (out / "summary.md").is_file()
    with pytest.raises(ConfigError, match=r"in --storage .*different configuration.*seed"):
        compare(["PointMaze-U"], ["gsrl"], 1, tmp_path / "other", steps=STEPS,
                sets=[*SETS, "seed=7"], backend="ray", storage=str(tmp_path / "store"),
                console=_quiet())


def _start(out: Path, store: Path, retries: int) -> subprocess.Popen[str]:
    sets = [a for s in SETS for a in ("--set", s)]
    return subprocess.Popen(
        [sys.executable, "-m", "gsrl.cli", "compare", "--envs", "PointMaze-U", "--algos", "gsrl",
         "--seeds", "1", "--steps", str(STEPS), "--out", str(out), "--backend", "ray",
         "--workers", "2", "--storage", store.as_uri(), "--max-retries", str(retries), *sets],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**os.environ, "PYTHONWARNINGS": "ignore", "COLUMNS": "250"})


def _kill_after_first_checkpoint(proc: subprocess.Popen[str], store: Path,
                                 sig: int = signal.SIGKILL) -> int:
    """Wait until the task has pushed its first checkpoint, then send ``sig`` to its worker
    (its pid is in the train.log it pushed with it)."""
    run = store / NAME
    deadline = time.monotonic() + 600   # Ray start-up and a run on a loaded machine
    while not list(run.glob("checkpoints/step_*/manifest.json")):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no checkpoint reached the storage"
        time.sleep(0.05)
    (pid,) = re.findall(r"task on .*, pid (\d+);", (run / "train.log").read_text())
    os.kill(int(pid), sig)
    assert not (run / "summary.json").exists(), "the run finished before it was killed"
    return int(pid)


def _finish(proc: subprocess.Popen[str]) -> tuple[int, str, str]:
    out, err = proc.communicate(timeout=900)
    return proc.returncode, out, err


@needs_ray
def test_a_task_whose_worker_is_killed_is_retried_and_resumes(reference: Path,
                                                              tmp_path: Path) -> None:
    out, store = tmp_path / "sweep", tmp_path / "store"
    proc = _start(out, store, retries=2)
    killed = _kill_after_first_checkpoint(proc, store)
    code, stdout, stderr = _finish(proc)
    assert code == 0, (stdout, stderr)
    assert f"done {NAME} in" in stdout, stdout
    run = out / "runs" / NAME
    log = (run / "train.log").read_text()
    tasks = re.findall(r"task on .*, pid (\d+); (.*)", log)
    assert len(tasks) == 2 and int(tasks[0][0]) == killed and tasks[1][0] != str(killed), log
    assert tasks[1][1].startswith("resuming from step_"), log
    assert "resumed at step" in log
    assert logged_rows(run) == logged_rows(reference)
    assert json.loads((run / "summary.json").read_text())["total_timesteps"] == STEPS
    assert not (run / "checkpoints").exists() and list((store / NAME).glob("checkpoints/*"))


@needs_ray
@pytest.mark.slow   # 60-150 s; the retried-and-resumed path above stays in the default run
def test_rerunning_the_sweep_resumes_a_run_whose_retries_ran_out(reference: Path,
                                                                 tmp_path: Path) -> None:
    """SIGTERM this time (a node being drained): the run checkpoints at the episode's end,
    then its worker ends as Ray's handler has it; no retries left, so the sweep records it
    failed, and the same command resumes it from storage."""
    out, store = tmp_path / "sweep", tmp_path / "store"
    proc = _start(out, store, retries=0)
    _kill_after_first_checkpoint(proc, store, signal.SIGTERM)
    code, stdout, stderr = _finish(proc)
    assert code == 1, (stdout, stderr)
    error = (out / "runs" / NAME / "error.txt").read_text().splitlines()[0]
    assert "ray task failed after 0 retries" in error and "again to resume" in error, error
    assert not (store / NAME / "error.txt").exists()   # in storage, the run is unfinished
    assert "stopped by SIGTERM" in (store / NAME / "train.log").read_text()

    again = _start(out, store, retries=0)
    code, stdout, stderr = _finish(again)
    assert code == 0, (stdout, stderr)
    assert "1 to run on local Ray, 2 CPUs (1 resumed)" in stdout, stdout
    run = out / "runs" / NAME
    assert "resumed at step" in (run / "train.log").read_text()
    assert logged_rows(run) == logged_rows(reference)
    assert not (run / "error.txt").exists()
