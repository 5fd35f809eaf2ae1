"""Ray with ``--storage``: a retried task whose first attempt is still alive cannot overwrite
the newer attempt's uploads. Each attempt claims the run in storage (``attempt.json``); an
older attempt's push is refused (:class:`SupersededError`) and stops its training, and a
manifest from a later attempt is never replaced. No Ray needed: the task function runs here."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

pytest.importorskip("pyarrow", reason="--storage needs pyarrow: pip install 'gsrl[ray]'")

from gsrl.config import build_config
from gsrl.experiments.runner import RunJob
from gsrl.experiments.storage import (
    ATTEMPT,
    RunStorage,
    SupersededError,
    _clear_dead_attempts,
    node_run_dir,
    open_storage,
    run_job_stored,
)
from gsrl.run_lock import LOCK_FILE, acquire
from test_ray_backend import NAME, _fake_run, _tree
from test_run_lock import hold


def test_an_older_attempt_cannot_overwrite_a_newer_ones_uploads(tmp_path: Path) -> None:
    store = open_storage(str(tmp_path / "store"))
    old, new = tmp_path / "node-a" / NAME, tmp_path / "node-b" / NAME
    first = store.claim(NAME)
    _fake_run(old, (200,))
    store.push(NAME, old, first)
    second = store.claim(NAME)   # Ray retried the task: the first attempt is still alive
    assert (first, second) == (1, 2)
    _fake_run(new, (200, 400))
    (new / "checkpoints" / "step_0000000200" / "arrays.npz").write_bytes(b"newer run")
    store.push(NAME, new, second)
    stored = tmp_path / "store" / NAME
    before = _tree(stored)
    assert json.loads(before["checkpoints/step_0000000400/manifest.json"])["attempt"] == 2
    _fake_run(old, (200, 400, 600), finished=True)   # the older one goes on and pushes again
    with pytest.raises(SupersededError, match=r"attempt 1 of .* attempt 2"):
        store.push(NAME, old, first)
    assert _tree(stored) == before   # nothing replaced, nothing deleted, no summary
    assert store.status(store.files(NAME)) == "unfinished"
    # without the attempt file (an older gsrl's claim lost), the manifests still refuse it
    (stored / ATTEMPT).unlink()
    with pytest.raises(SupersededError, match="is from attempt 2"):
        store.push(NAME, old, first)
    assert not (stored / "summary.json").exists()
    assert store.read_text(NAME, "checkpoints/step_0000000200/arrays.npz") == "newer run"


def test_the_attempt_record_and_lock_files_stay_out_of_runs(tmp_path: Path) -> None:
    store = open_storage(str(tmp_path / "store"))
    run = tmp_path / "node" / NAME
    _fake_run(run, (200,))
    with acquire(run):
        attempt = store.claim(NAME)
        store.push(NAME, run, attempt)
    assert not (tmp_path / "store" / NAME / LOCK_FILE).exists()
    back = tmp_path / "back" / NAME
    store.pull(NAME, back)
    assert not (back / ATTEMPT).exists() and not (back / LOCK_FILE).exists()
    assert store.attempt_record(NAME)["attempt"] == 1


STEPS = 600
SETS = ["buffer_size=20000", "gradient_steps=1", "batch_size=16", "net_arch=16,16",
        "eval_freq=200", "eval_episodes=1", "eval_episode_steps=20", "learning_starts=100",
        "train_episode_steps=100", "checkpoint_every=200", "progress_bar=false", "threads=1"]


def test_a_task_taken_over_by_a_newer_attempt_stops_without_overwriting_it(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    uri = (tmp_path / "store").as_uri()
    config = build_config(None, [*SETS, "env=PointMaze-U", "algo=her",
                                 f"steps={STEPS}"]).to_dict()
    job = RunJob(NAME, str(tmp_path / "driver" / NAME), config)
    pushes: list[int | None] = []
    real_push = RunStorage.push

    def push_then_retried(self: RunStorage, name: str, local: Path,
                          attempt: int | None = None) -> None:
        pushes.append(attempt)
        real_push(self, name, local, attempt)
        if len(pushes) == 1:   # Ray starts a second attempt while this one still runs
            self.claim(name)

    monkeypatch.setattr(RunStorage, "push", push_then_retried)
    outcome = run_job_stored(job, uri)
    assert outcome.status == "held" and "attempt 2" in outcome.error, outcome
    assert pushes == [1, 1]   # the second push was refused, and training stopped there
    stored = tmp_path / "store" / NAME
    assert not (stored / "summary.json").exists()
    manifests = sorted(stored.glob("checkpoints/*/manifest.json"))
    assert len(manifests) == 1   # only what attempt 1 pushed before attempt 2 claimed the run
    assert json.loads(manifests[0].read_text())["attempt"] == 1
    assert json.loads((stored / ATTEMPT).read_text())["attempt"] == 2
    assert not node_run_dir(uri, NAME, 1).exists()   # its node directory is cleaned up


def test_a_retry_on_the_same_node_keeps_a_live_attempts_directory(tmp_path: Path) -> None:
    uri = (tmp_path / "store").as_uri()
    live, dead = node_run_dir(uri, NAME, 1), node_run_dir(uri, NAME, 2)
    holder = hold(live)   # attempt 1's worker, still training
    try:
        (live / "progress.csv").write_text("training")
        dead.mkdir(parents=True)
        (dead / "progress.csv").write_text("left by a killed attempt")
        _clear_dead_attempts(node_run_dir(uri, NAME, 3))
        assert (live / "progress.csv").read_text() == "training"
        assert not dead.exists()
    finally:
        holder.kill()
        holder.wait()
        shutil.rmtree(live.parent, ignore_errors=True)
