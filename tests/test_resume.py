"""Determinism and resume: same seed -> same run; a resumed run matches the
uninterrupted one; SIGTERM / kill -9 lose at most the work since the last checkpoint."""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch as th

from gsrl.config import ConfigError, TrainConfig
from gsrl.sb3.checkpoint import list_checkpoints, load_checkpoint
from gsrl.train import train
from resume_helpers import crash_after_first_checkpoint, logged_rows

COMBOS = [("gsrl", "PointMaze-U"), ("her", "PointMaze-U"), ("gsrl", "GridMaze-U"),
          ("her", "GridMaze-U")]
STEPS = 1600


def tiny(algo: str, env: str, seed: int = 0, **extra: Any) -> TrainConfig:
    fields: dict[str, Any] = dict(
        env=env, algo=algo, steps=STEPS, seed=seed, batch_size=32, buffer_size=20_000,
        net_arch=(32, 32),
        gradient_steps=4, learning_starts=200, eval_freq=400, eval_episodes=1,
        checkpoint_every=600, checkpoint_keep=3, progress_bar=False, threads=1,
        normalize=True, target_clip=True, action_l2=1.0)   # the HER benchmark's backbone
    fields.update(extra)
    return TrainConfig(**fields)


_RUNS: dict[tuple[str, str, int], Path] = {}


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> Any:
    """One uninterrupted run per (algo, env, seed), made on first use."""

    def get(algo: str, env: str, seed: int = 0) -> Path:
        key = (algo, env, seed)
        if key not in _RUNS:
            path = tmp_path_factory.mktemp(f"{algo}_{env}_{seed}")
            train(tiny(algo, env, seed), path, overwrite=True, echo=False)
            _RUNS[key] = path
        return _RUNS[key]

    return get


# two of the four combinations in the default run (DDPG-GSRL, DQN-HER): the other two are
# covered by their resume tests, which need the same determinism (resumed == uninterrupted)
@pytest.mark.parametrize(("algo", "env"), [
    COMBOS[0], pytest.param(*COMBOS[1], marks=pytest.mark.slow),
    pytest.param(*COMBOS[2], marks=pytest.mark.slow), COMBOS[3]])
def test_same_seed_same_run_different_seed_differs(runs: Any, tmp_path: Path, algo: str,
                                                   env: str) -> None:
    first = runs(algo, env)
    again = tmp_path / "again"
    train(tiny(algo, env), again, echo=False)
    assert logged_rows(first) == logged_rows(again)
    other = logged_rows(runs(algo, env, seed=1))
    assert len(other) == len(logged_rows(first)) and other != logged_rows(first)


def _model_params(ckpt_dir: Path) -> dict[str, Any]:
    ckpt = load_checkpoint(ckpt_dir)
    params = ckpt.tensors["model"]["params"]
    ckpt.close()
    return params


@pytest.mark.parametrize(("algo", "env"), COMBOS)
def test_resumed_run_matches_the_uninterrupted_one(runs: Any, tmp_path: Path, algo: str,
                                                   env: str) -> None:
    full = runs(algo, env)
    steps = [int(p.name.split("_")[1]) for p in list_checkpoints(full)]
    assert steps == [800, 1400, STEPS]   # due at 600 / 1200: written at the next episode end
    # "crash" after step 800: keep only the first checkpoint and the logs written since
    crashed = tmp_path / "crashed"
    crash_after_first_checkpoint(full, crashed)
    train(tiny(algo, env), crashed, echo=False, resume=True)
    # the resume writes its checkpoints where the uninterrupted run did, none extra
    assert [int(p.name.split("_")[1]) for p in list_checkpoints(crashed)] == steps
    assert logged_rows(crashed) == logged_rows(full)   # no duplicated or missing rows, same values
    a, b = np.load(full / "evaluations.npz"), np.load(crashed / "evaluations.npz")
    for key in a.files:
        np.testing.assert_array_equal(a[key], b[key])
    last = f"step_{STEPS:010d}"
    pa = _model_params(full / "checkpoints" / last)
    pb = _model_params(crashed / "checkpoints" / last)
    for name in pa:
        for k in pa[name]:
            if isinstance(pa[name][k], th.Tensor):
                assert th.equal(pa[name][k], pb[name][k]), (name, k)
    fa = load_checkpoint(full / "checkpoints" / last)
    fb = load_checkpoint(crashed / "checkpoints" / last)
    graph_keys = [k for k in fa.arrays.files if ".graph." in k or k.startswith("buffer.")]
    assert graph_keys
    # every array of the checkpoint (buffer, graph, generators, the normaliser's statistics)
    assert "normaliser" in json.dumps(fa.state["episode"])
    assert sorted(fa.arrays.files) == sorted(fb.arrays.files)
    for k in fa.arrays.files:
        np.testing.assert_array_equal(fa.arrays[k], fb.arrays[k], err_msg=k)
    fa.close()
    fb.close()


def test_a_planning_run_resumes_exactly_with_its_policy_alone_evaluation(tmp_path: Path
                                                                         ) -> None:
    """gsrl.variant=route (waypoints on exploration episodes, test-time waypoints): the
    extra policy-alone evaluation (``eval_policy/``) resumes exactly too."""
    def config() -> TrainConfig:
        cfg = tiny("gsrl", "PointMaze-U-Far")
        cfg.gsrl.target_share, cfg.gsrl.waypoint_hops = 0.5, 3
        cfg.gsrl.waypoints_to_target, cfg.gsrl.eval_waypoints = False, True
        return cfg

    full = tmp_path / "full"
    train(config(), full, echo=False)
    rows = logged_rows(full)
    assert [r["eval_policy/success_rate"] != "" for r in rows] == \
        [r["eval/success_rate"] != "" for r in rows]
    crashed = tmp_path / "crashed"
    crash_after_first_checkpoint(full, crashed)
    train(config(), crashed, echo=False, resume=True)
    assert logged_rows(crashed) == rows


def test_resume_refuses_what_it_cannot_continue(runs: Any, tmp_path: Path) -> None:
    full = runs("her", "GridMaze-U")
    with pytest.raises(ConfigError, match="already has 1600 steps"):
        train(tiny("her", "GridMaze-U"), full, echo=False, resume=True)
    with pytest.raises(ConfigError, match=r"algo='her'.*algo='gsrl'"):
        train(tiny("gsrl", "GridMaze-U", steps=3000), full, echo=False, resume=True)
    with pytest.raises(ConfigError, match="no checkpoint"):
        train(tiny("her", "GridMaze-U"), tmp_path, echo=False, resume=True)


def test_a_finished_run_can_be_extended(runs: Any, tmp_path: Path) -> None:
    run = tmp_path / "extended"
    shutil.copytree(runs("gsrl", "GridMaze-U"), run)
    train(tiny("gsrl", "GridMaze-U", steps=STEPS + 400), run, echo=False, resume=True)
    steps = [int(float(r["time/total_timesteps"])) for r in csv.DictReader(
        (run / "progress.csv").open())]
    assert steps == sorted(steps) and steps[-1] == STEPS + 400



def test_a_resume_that_does_not_fit_leaves_the_run_as_it_was(runs: Any, tmp_path: Path) -> None:
    """A checkpoint that does not fit the config given (other network sizes) is refused with
    one line, and the run's config.yaml, progress.csv and checkpoints are left byte for byte:
    nothing is written before the checkpoint is restored."""
    crashed = tmp_path / "crashed"
    crash_after_first_checkpoint(runs("gsrl", "GridMaze-U"), crashed)
    before = {f.relative_to(crashed): f.read_bytes() for f in crashed.rglob("*") if f.is_file()}
    with pytest.raises(ConfigError, match="does not fit this run"):
        train(tiny("gsrl", "GridMaze-U", net_arch=(16, 16)), crashed, echo=False, resume=True)
    after = {f.relative_to(crashed): f.read_bytes() for f in crashed.rglob("*") if f.is_file()
             if f.name != "run.lock"}
    assert after == {k: v for k, v in before.items() if k.name != "run.lock"}
    train(tiny("gsrl", "GridMaze-U"), crashed, echo=False, resume=True)   # still resumable
    assert logged_rows(crashed) == logged_rows(runs("gsrl", "GridMaze-U"))

# ---------------------------------------------------------------------------- processes
TINY_SETS = ["batch_size=32", "net_arch=[32,32]", "gradient_steps=4", "learning_starts=200",
             "eval_freq=400", "eval_episodes=2", "threads=1", "buffer_size=20000"]


def _gsrl(*args: str) -> list[str]:
    return [sys.executable, "-m", "gsrl.cli", *args]


def _wait_for(predicate: Any, proc: subprocess.Popen[str], timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.2)


def _timesteps(run: Path) -> list[int]:
    with (run / "progress.csv").open() as f:
        return [int(float(r["time/total_timesteps"])) for r in csv.DictReader(f)]


def _start(run: Path, checkpoint_every: int) -> subprocess.Popen[str]:
    sets = [a for s in TINY_SETS for a in ("--set", s)]
    return subprocess.Popen(
        _gsrl("train", "--env", "GridMaze-U", "--algo", "gsrl", "--steps", "200000",
              "--run-dir", str(run), "--no-progress", "--checkpoint-every",
              str(checkpoint_every), *sets),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_sigterm_writes_a_checkpoint_and_resume_continues(tmp_path: Path) -> None:
    run = tmp_path / "run"
    proc = _start(run, checkpoint_every=0)
    _wait_for(lambda: (run / "progress.csv").is_file() and _timesteps(run), proc)
    proc.send_signal(signal.SIGTERM)
    _out, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert "stopped by SIGTERM" in err and "--resume" in err
    (ckpt,) = list_checkpoints(run)
    stopped_at = int(ckpt.name.split("_")[1])
    assert stopped_at > 0 and stopped_at % 200 == 0   # an episode boundary
    before = _raw_rows(run)
    target = stopped_at + 400
    done = subprocess.run(_gsrl("train", "--resume", str(run), "--steps", str(target),
                                "--no-progress"), capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    _assert_continued(run, before, stopped_at, target)


def _raw_rows(run: Path) -> list[tuple[str, ...]]:
    with (run / "progress.csv").open() as f:
        return [tuple(r.values()) for r in csv.DictReader(f)]


def _assert_continued(run: Path, before: list[tuple[str, ...]], saved: int, target: int) -> None:
    """Rows up to the checkpoint kept as they were, none repeated, the rest up to ``target``.
    (An evaluation and the 4-episode dump may share a step, so steps repeat; rows don't.)"""
    after = _raw_rows(run)
    steps = _timesteps(run)
    kept = [r for r, s in zip(before, _steps_of(before, run), strict=True) if s <= saved]
    # columns first logged after the resume pad the older rows with empty fields (SB3's CSV
    # writer rewrites the file with the wider header, as in an uninterrupted run)
    assert [_trimmed(r) for r in after[:len(kept)]] == [_trimmed(r) for r in kept]
    assert len(after) == len(set(after)) and len(after) > len(kept)
    assert steps == sorted(steps) and steps[-1] <= target
    assert json.loads((run / "summary.json").read_text())["total_timesteps"] == target


def _trimmed(row: tuple[str | None, ...]) -> tuple[str, ...]:
    """A csv row without its trailing empty fields."""
    values = [x or "" for x in row]
    while values and values[-1] == "":
        values.pop()
    return tuple(values)


def _steps_of(raw: list[tuple[str, ...]], run: Path) -> list[int]:
    with (run / "progress.csv").open() as f:
        header = next(csv.reader(f))
    i = header.index("time/total_timesteps")
    return [int(float(r[i])) for r in raw]


def test_kill9_loses_only_the_work_since_the_last_checkpoint(tmp_path: Path) -> None:
    run = tmp_path / "run"
    proc = _start(run, checkpoint_every=400)
    _wait_for(lambda: len(list_checkpoints(run)) >= 2, proc)
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=60)
    saved = max(int(p.name.split("_")[1]) for p in list_checkpoints(run))
    before = _raw_rows(run)
    target = saved + 400
    done = subprocess.run(_gsrl("train", "--resume", str(run), "--steps", str(target),
                                "--no-progress"), capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert f"resumed at step {saved}" in done.stdout
    _assert_continued(run, before, saved, target)


def test_resume_flags_that_would_change_the_run_are_refused(tmp_path: Path) -> None:
    bad = subprocess.run(_gsrl("train", "--resume", str(tmp_path), "--env", "PointMaze-U"),
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2
    assert bad.stderr.strip().count("\n") == 0 and "drop --env" in bad.stderr
    missing = subprocess.run(_gsrl("train", "--resume", str(tmp_path / "nope")),
                             capture_output=True, text=True, timeout=120)
    assert missing.returncode == 2 and "not a run directory" in missing.stderr


def test_nan_observation_stops_the_run_at_its_step_with_a_good_checkpoint(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from gsrl.envs.point_maze import PointMazeEnv
    from gsrl.train import RunStopped

    real_step = PointMazeEnv.step
    calls = {"n": 0}

    def step(self: PointMazeEnv, action: Any) -> Any:
        obs, reward, terminated, truncated, info = real_step(self, action)
        calls["n"] += 1
        if calls["n"] == 1100:   # the training env's 1100th step (no evaluation in this run)
            obs = dict(obs, achieved_goal=np.full_like(obs["achieved_goal"], np.nan))
        return obs, reward, terminated, truncated, info

    monkeypatch.setattr(PointMazeEnv, "step", step)
    run = tmp_path / "run"
    with pytest.raises(RunStopped) as stopped:
        train(tiny("gsrl", "PointMaze-U", steps=2000, eval_freq=10_000, checkpoint_every=400),
              run, echo=False)
    message = str(stopped.value)
    assert "non-finite value in observation['achieved_goal'] at env step 1100" in message
    assert "last good checkpoint is step_0000001000" in message and "\n" not in message
    assert stopped.value.exit_code == 1
    ckpt = load_checkpoint(run / "checkpoints" / "step_0000001000")
    for name in ckpt.arrays.files:   # nothing non-finite was saved (graph, buffer, ...)
        values = ckpt.arrays[name]
        if values.dtype.kind == "f" and not name.endswith(("._obs", "._ag")):
            assert np.isfinite(values).all(), name
    ckpt.close()
    assert not (run / "summary.json").exists()
