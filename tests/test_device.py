"""The ``device`` of a run: ``auto`` picks CUDA when torch finds it, a CUDA device the machine
lacks is a one-line error before anything is written (SB3 alone would train on the CPU).
CUDA's presence is monkeypatched, so these hold on machines with and without a GPU."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from cli_helpers import gsrl_here
from gsrl.config import ConfigError, build_config
from gsrl.device import resolve_device


def _cuda(monkeypatch: pytest.MonkeyPatch, count: int) -> None:
    """Make torch report ``count`` CUDA devices (0: no CUDA)."""
    monkeypatch.setattr(torch.cuda, "is_available", lambda: count > 0)
    monkeypatch.setattr(torch.cuda, "device_count", lambda: count)


@pytest.mark.parametrize(("count", "auto"), [(0, "cpu"), (1, "cuda")])
def test_auto_is_cuda_when_torch_finds_it_else_cpu(monkeypatch: pytest.MonkeyPatch,
                                                   count: int, auto: str) -> None:
    _cuda(monkeypatch, count)
    assert resolve_device("auto") == auto
    assert resolve_device("cpu") == "cpu"


def test_cuda_without_cuda_is_an_error_naming_what_to_use(
        monkeypatch: pytest.MonkeyPatch) -> None:
    _cuda(monkeypatch, 0)
    for device in ("cuda", "cuda:0"):
        with pytest.raises(ConfigError, match=rf"^device='{device}': torch finds no CUDA "
                                              r"device on this machine \(torch .*\); use "
                                              r"device=cpu or device=auto$"):
            resolve_device(device)


def test_a_cuda_index_the_machine_lacks_is_an_error(monkeypatch: pytest.MonkeyPatch) -> None:
    _cuda(monkeypatch, 2)
    assert resolve_device("cuda") == "cuda" and resolve_device("cuda:1") == "cuda:1"
    with pytest.raises(ConfigError, match=r"device='cuda:2': this machine has 2 CUDA "
                                          r"device\(s\), cuda:0 \.\. cuda:1"):
        resolve_device("cuda:2")


def test_mps_without_mps_is_an_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(torch.backends.mps, "is_available", lambda: False)
    with pytest.raises(ConfigError, match="torch finds no MPS device"):
        resolve_device("mps")


def test_train_refuses_cuda_without_cuda_before_writing_anything(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from gsrl.train import train

    _cuda(monkeypatch, 0)
    config = build_config(env="PointMaze-U", algo="her", steps=300, device="cuda",
                          progress_bar=False)
    announced: list[bool] = []
    with pytest.raises(ConfigError, match="torch finds no CUDA device"):
        train(config, tmp_path / "run", announce=lambda: announced.append(True))
    assert not (tmp_path / "run").exists() and announced == []


@pytest.mark.parametrize(("device", "message"), [
    ("cuda", "gsrl: error: device='cuda': torch finds no CUDA device on this machine"),
    ("cuda:1", "gsrl: error: device='cuda:1': torch finds no CUDA device on this machine"),
    ("gpu", "gsrl: error: device='gpu' is not allowed; choose one of: auto, cpu, cuda"),
])
def test_gsrl_train_device_errors_are_one_line_exit_2(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str],
        device: str, message: str) -> None:
    _cuda(monkeypatch, 0)
    run_dir = tmp_path / "run"
    p = gsrl_here(capsys, "train", "--env", "PointMaze-U", "--algo", "her", "--steps", "300",
                  "--device", device, "--run-dir", str(run_dir))
    assert p.returncode == 2, (p.stdout, p.stderr)
    assert p.stdout == "", "announced a run, then refused it"
    lines = p.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(message), p.stderr
    assert not run_dir.exists()


def test_resume_takes_device_and_checks_it_first(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
        ) -> None:
    """``--resume RUN --device D`` overrides the recorded device (a run recorded with
    ``cuda`` can continue elsewhere), and D is checked before the checkpoint is looked for."""
    _cuda(monkeypatch, 0)
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "config.yaml").write_text("env: PointMaze-U\nalgo: her\nsteps: 300\n"
                                         "device: cpu\n")
    p = gsrl_here(capsys, "train", "--resume", str(run_dir), "--device", "cuda")
    assert p.returncode == 2 and "device='cuda': torch finds no CUDA device" in p.stderr
    p = gsrl_here(capsys, "train", "--resume", str(run_dir), "--device", "auto")
    assert p.returncode == 2 and "no checkpoint" in p.stderr   # auto is fine: on to the run
    assert sorted(f.name for f in run_dir.iterdir()) == ["config.yaml"]
