"""Loading a run is data only: ``gsrl eval`` (and ``--video``), ``gsrl map``, ``gsrl train
--resume`` and :func:`gsrl.evaluate.evaluate_run` read the final model from ``model/`` (torch
state dicts and plain arrays) into an agent rebuilt from ``config.yaml``, never SB3's pickled
``model.zip``. A ``model.zip`` whose ``data`` carries a pickled payload is the test: the payload
would create a file when unpickled."""

from __future__ import annotations

import base64
import json
import pickle
import shutil
import zipfile
from pathlib import Path

import cloudpickle
import numpy as np
import pytest
import torch as th

from cli_helpers import gsrl_here
from gsrl.config import ConfigError, build_config
from gsrl.evaluate import evaluate_run, load_run
from gsrl.final_model import FINAL_DIR, read_final_model, save_final_model
from gsrl.train import train

TINY = ["steps=400", "learning_starts=100", "gradient_steps=1", "batch_size=16",
        "eval_freq=200", "eval_episodes=1", "net_arch=16,16", "progress_bar=false",
        "threads=1", "gsrl.selector_steps=1", "map_episodes=1,2", "buffer_size=20000",
        "eval_episode_steps=40", "checkpoint_every=200", "normalize=true"]


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A tiny finished GSRL run on PointMaze-U, with the input normaliser and map snapshots."""
    run = tmp_path_factory.mktemp("safe") / "run"
    train(build_config(None, [*TINY, "env=PointMaze-U", "algo=gsrl"]), run, echo=False)
    return run


class _Payload:
    """Unpickled, it opens (creates) the marker file: stands for arbitrary code."""

    def __init__(self, marker: Path):
        self.marker = str(marker)

    def __reduce__(self) -> tuple[object, tuple[str, str]]:
        return (open, (self.marker, "w"))


def plant_payload(run: Path, marker: Path) -> None:
    """Replace the ``lr_schedule`` entry of ``run/model.zip``'s ``data`` by a pickled payload,
    as SB3 stores its cloudpickled entries."""
    zip_path = run / "model.zip"
    with zipfile.ZipFile(zip_path) as archive:
        entries = {name: archive.read(name) for name in archive.namelist()}
    data = json.loads(entries["data"])
    assert ":serialized:" in data["lr_schedule"]   # what SB3's load unpickles
    data["lr_schedule"] = {":type:": "<class 'function'>",
                           ":serialized:": base64.b64encode(
                               pickle.dumps(_Payload(marker))).decode()}
    entries["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(zip_path, "w") as archive:
        for name, content in entries.items():
            archive.writestr(name, content)


@pytest.fixture
def planted(finished: Path, tmp_path: Path) -> tuple[Path, Path]:
    """A copy of the finished run whose model.zip carries the payload, and the marker path."""
    run = tmp_path / "shared-run"
    shutil.copytree(finished, run)
    marker = tmp_path / "payload-ran"
    plant_payload(run, marker)
    return run, marker


def _no_unpickling(monkeypatch: pytest.MonkeyPatch) -> None:
    """Any unpickling through pickle or cloudpickle fails the test."""
    def refuse(*_args: object, **_kwargs: object) -> None:
        raise AssertionError("something was unpickled")

    class NoUnpickler:
        def __init__(self, *_args: object, **_kwargs: object):
            refuse()

    for module in (pickle, cloudpickle):
        monkeypatch.setattr(module, "loads", refuse)
        monkeypatch.setattr(module, "load", refuse)
    monkeypatch.setattr(pickle, "Unpickler", NoUnpickler)


def test_the_planted_payload_runs_when_the_zip_is_unpickled(planted: tuple[Path, Path],
                                                           tmp_path: Path) -> None:
    """The crafted zip is a real attack: SB3's load (the --trust-pickle path) runs it."""
    run, marker = planted
    zip_only = tmp_path / "zip-only"
    shutil.copytree(run, zip_only)
    shutil.rmtree(zip_only / FINAL_DIR)
    try:
        evaluate_run(zip_only, episodes=1, trust_pickle=True)
    except Exception:   # what the payload leaves in lr_schedule may break the load after it
        pass
    assert marker.is_file()


def test_gsrl_eval_of_a_shared_run_does_not_run_its_payload(
        planted: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    run, marker = planted
    p = gsrl_here(capsys, "eval", str(run), "--episodes", "2")
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith("success_rate ") and "over 2 episodes" in p.stdout
    assert not marker.exists()
    clip = tmp_path / "clip.gif"
    p = gsrl_here(capsys, "eval", str(run), "--video", str(clip))
    assert p.returncode == 0, p.stderr
    assert clip.is_file() and not marker.exists()
    p = gsrl_here(capsys, "map", str(run))
    assert p.returncode == 0, p.stderr
    assert list((run / "maps").glob("episode_*.png")) and not marker.exists()
    _no_unpickling(monkeypatch)   # the Python API: nothing at all is unpickled
    result = evaluate_run(run, episodes=1)
    assert result.episodes == 1 and not marker.exists()


def test_resuming_a_shared_run_does_not_run_its_payload(
        planted: tuple[Path, Path], capsys: pytest.CaptureFixture[str]) -> None:
    run, marker = planted
    p = gsrl_here(capsys, "train", "--resume", str(run), "--steps", "600", "--no-progress")
    assert p.returncode == 0, p.stderr
    assert json.loads((run / "summary.json").read_text())["total_timesteps"] == 600
    assert not marker.exists()
    assert read_final_model(run) is not None   # rewritten by the extended run
    p = gsrl_here(capsys, "eval", str(run), "--episodes", "1")
    assert p.returncode == 0 and not marker.exists(), p.stderr


def test_a_run_with_only_an_sb3_zip_is_refused_without_the_flag(
        planted: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
        ) -> None:
    run, marker = planted
    shutil.rmtree(run / FINAL_DIR)
    for args in (["eval", str(run)], ["eval", str(run), "--video", str(tmp_path / "c.gif")]):
        p = gsrl_here(capsys, *args)
        assert p.returncode == 2, (p.stdout, p.stderr)
        lines = p.stderr.splitlines()
        assert len(lines) == 1 and lines[0].startswith("gsrl: error: "), p.stderr
        assert "--trust-pickle" in lines[0] and "model.zip" in lines[0]
        assert p.stdout == "" and not marker.exists()
    with pytest.raises(ConfigError, match="trust_pickle=True"):
        evaluate_run(run, episodes=1)
    assert not marker.exists()
    help_text = gsrl_here(capsys, "eval", "--help").stdout
    assert "--trust-pickle" in help_text and "code" in help_text


def test_trust_pickle_loads_an_older_runs_zip_with_the_same_weights(
        finished: Path, tmp_path: Path) -> None:
    old = tmp_path / "older-gsrl-run"
    shutil.copytree(finished, old)
    shutil.rmtree(old / FINAL_DIR)
    safe, trusted = load_run(finished), load_run(old, trust_pickle=True)
    mine, theirs = safe.model.policy.state_dict(), trusted.model.policy.state_dict()
    assert mine.keys() == theirs.keys()
    assert all(th.equal(mine[k], theirs[k]) for k in mine)
    a = evaluate_run(finished, episodes=2)
    b = evaluate_run(old, episodes=2, trust_pickle=True)
    assert (a.success_rate, a.mean_return) == (b.success_rate, b.mean_return)


def test_a_torn_final_model_is_refused_not_replaced_by_the_zip(
        finished: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = tmp_path / "torn"
    shutil.copytree(finished, run)
    weights = run / FINAL_DIR / "torch.pt"
    weights.write_bytes(weights.read_bytes()[:100])
    p = gsrl_here(capsys, "eval", str(run), "--trust-pickle")
    assert p.returncode == 2 and len(p.stderr.splitlines()) == 1, p.stderr
    assert "torn or damaged" in p.stderr and FINAL_DIR in p.stderr


def test_the_final_model_is_the_checkpoint_format_and_holds_no_pickle(finished: Path) -> None:
    final = finished / FINAL_DIR
    manifest = json.loads((final / "manifest.json").read_text())
    assert manifest["env"] == "PointMaze-U" and manifest["algo"] == "gsrl"
    assert manifest["step"] == 400 and set(manifest["files"]) == \
        {"state.json", "arrays.npz", "torch.pt"}
    tensors = th.load(final / "torch.pt", weights_only=True)
    assert "policy" in tensors["model"]["params"]
    with np.load(final / "arrays.npz", allow_pickle=False) as arrays:
        saved = {k: arrays[k] for k in arrays.files}
    with np.load(finished / "normaliser.npz", allow_pickle=False) as beside:
        for key in beside.files:   # the statistics beside model.zip are the same
            np.testing.assert_array_equal(saved[f"normaliser.{key}"], beside[key])


def test_saving_the_final_model_again_keeps_the_old_one_until_the_new_is_whole(
        finished: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    run = tmp_path / "again"
    shutil.copytree(finished, run)
    before = {p.name: p.read_bytes() for p in (run / FINAL_DIR).iterdir()}
    zip_before = (run / "model.zip").read_bytes()
    loaded = load_run(run)

    def full_disk(*_args: object, **_kwargs: object) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("gsrl.sb3.checkpoint.th.save", full_disk)
    with pytest.raises(OSError, match="No space left on device"):
        save_final_model(run, loaded.model, {"env": "PointMaze-U"})
    assert {p.name: p.read_bytes() for p in (run / FINAL_DIR).iterdir()} == before
    assert (run / "model.zip").read_bytes() == zip_before
    assert sorted(p.name for p in run.iterdir() if ".tmp" in p.name or "partial" in p.name) \
        == []
