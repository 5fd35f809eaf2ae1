"""The `gsrl` command: a tiny run through a subprocess, its run directory, eval, bad input
(in this process through ``gsrl.cli.main``, two cases through a subprocess)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
import yaml

from cli_helpers import gsrl_here

GSRL = [sys.executable, "-m", "gsrl.cli"]
ENV = {**os.environ, "PYTHONWARNINGS": "ignore"}


def run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*GSRL, *args], capture_output=True, text=True, timeout=600, cwd=cwd,
                          env=ENV)


@pytest.fixture(scope="module")
def tiny_train(tmp_path_factory) -> tuple[Path, str]:
    """A tiny run: its directory and what `gsrl train` printed."""
    run_dir = tmp_path_factory.mktemp("runs") / "tiny"
    p = run("train", "--env", "PointMaze-U", "--algo", "her", "--steps", "1200", "--seed", "1",
            "--run-dir", str(run_dir), "--no-progress", "--device", "auto",
            "--set", "eval_freq=600", "--set", "eval_episodes=2", "--set", "gradient_steps=5",
            "--set", "batch_size=32",
            "--set", "learning_starts=400", "--set", "map_episodes=1", "--set", "buffer_size=20000",
            cwd=run_dir.parent)  # outside the venv: the closing lines give absolute commands
    assert p.returncode == 0, p.stderr
    return run_dir, p.stdout


@pytest.fixture(scope="module")
def tiny_run(tiny_train: tuple[Path, str]) -> Path:
    return tiny_train[0]


def test_train_writes_a_complete_run_directory(tiny_run: Path) -> None:
    for name in ("config.yaml", "progress.csv", "model.zip", "summary.json",
                 "learning_curve.png", "evaluations.npz"):
        assert (tiny_run / name).is_file(), name
    assert list(tiny_run.glob("events.out.tfevents.*")), "no TensorBoard events"
    summary = json.loads((tiny_run / "summary.json").read_text())
    assert summary["total_timesteps"] == 1200
    assert summary["evaluations"] == 2  # at 600 and 1200 steps
    assert 0.0 <= summary["final_success"] <= 1.0
    header = (tiny_run / "progress.csv").read_text().splitlines()[0].split(",")
    assert {"eval/success_rate", "time/total_timesteps", "train/critic_loss"} <= set(header)
    config = yaml.safe_load((tiny_run / "config.yaml").read_text())
    assert config["device"] == ("cuda" if torch.cuda.is_available() else "cpu")  # auto, resolved


def test_train_ends_with_where_its_pictures_and_logs_are(tiny_train: tuple[Path, str]
                                                         ) -> None:
    """The closing lines name the learning curve, the maps and TensorBoard."""
    run_dir, stdout = tiny_train
    lines = stdout.splitlines()
    assert lines[0].startswith("gsrl: training her on PointMaze-U for 1200 steps")
    done = next(i for i, line in enumerate(lines) if line.startswith("gsrl: done in "))
    tail = lines[done + 1:]
    assert tail == [
        f"  learning curve: {run_dir / 'learning_curve.png'} (data: {run_dir / 'progress.csv'})",
        f"  maps: {run_dir / 'maps'} (after episodes 1); draw them with: "
        f"{Path(sys.executable).parent / 'gsrl'} map {run_dir}",
        f"  TensorBoard: {Path(sys.executable).parent / 'tensorboard'} --logdir {run_dir}",
    ], stdout
    assert (run_dir / "maps" / "episode_00001.npz").is_file()


def test_eval_loads_the_checkpoint(tiny_run: Path) -> None:
    p = run("eval", str(tiny_run), "--episodes", "2")
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith("success_rate ")
    rate = float(p.stdout.split()[1])
    assert 0.0 <= rate <= 1.0


def test_eval_set_changes_test_time_keys_only(tiny_run: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    """`gsrl eval --set` takes the test-time keys; any other key, or a bad value, is one error
    line and exit 2, and the run directory is left as it was."""
    before = sorted(p.name for p in tiny_run.rglob("*"))
    p = gsrl_here(capsys, "eval", str(tiny_run), "--episodes", "1", "--set",
                  "eval_episode_steps=3")
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith("success_rate ")
    p = gsrl_here(capsys, "eval", str(tiny_run), "--checkpoint", "--episodes", "1", "--set",
                  "eval_episode_steps=3")            # the newest checkpoint's networks
    assert p.returncode == 0 and p.stdout.startswith("success_rate "), p.stderr
    for item, needle in (("steps=5", "only the test-time keys"),
                         ("gsrl.route_clearance=2", "only the test-time keys"),   # training's
                         ("gsrl.eval_waypoint_patience=-1", "eval_waypoint_patience"),
                         ("gsrl.route_clearance", "expected key=value")):
        p = gsrl_here(capsys, "eval", str(tiny_run), "--set", item)
        lines = p.stderr.splitlines()
        assert p.returncode == 2 and len(lines) == 1 and needle in lines[0], p.stderr
    assert sorted(p.name for p in tiny_run.rglob("*")) == before


def test_existing_run_directory_is_refused(tiny_run: Path) -> None:
    before = (tiny_run / "summary.json").read_text()
    p = run("train", "--run-dir", str(tiny_run), "--steps", "100")
    assert p.returncode == 2
    assert "already holds a run" in p.stderr
    assert p.stdout == "", "announced a run it then refused"
    assert (tiny_run / "summary.json").read_text() == before


def test_a_bad_run_directory_is_one_error_line_without_a_started_line(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`--run-dir FILE` and `--resume` of a directory without a checkpoint print the error
    alone, no "gsrl: training ..." or "gsrl: resuming ..." line before it."""
    afile = tmp_path / "a-file"
    afile.write_text("not a run\n")
    no_ckpt = tmp_path / "no-checkpoint"
    no_ckpt.mkdir()
    (no_ckpt / "config.yaml").write_text("env: PointMaze-U\nalgo: her\nsteps: 300\n")
    for args, needle in ((["--run-dir", str(afile), "--steps", "10"], "is not a directory"),
                         (["--resume", str(no_ckpt)], "no checkpoint")):
        p = gsrl_here(capsys, "train", *args)
        assert p.returncode == 2, (p.stdout, p.stderr)
        assert p.stdout == "", p.stdout
        lines = p.stderr.splitlines()
        assert len(lines) == 1 and lines[0].startswith("gsrl: error: ") and needle in lines[0], \
            p.stderr
    assert afile.read_text() == "not a run\n"
    assert sorted(p.name for p in no_ckpt.iterdir()) == ["config.yaml"]


BAD_INPUT = [
    ["train", "--env", "NoSuchEnv-v0"],
    ["train", "--set", "stepz=10"],
    ["train", "--set", "steps=-1"],
    ["train", "--set", "gamma=abc"],
    ["train", "--algo", "nope"],
    ["train", "--config", "/nonexistent/config.yaml"],
    ["eval", "/nonexistent/run"],
]


def _assert_one_line_exit_2(p: subprocess.CompletedProcess[str], run_dir: Path
                            ) -> None:
    assert p.returncode == 2, (p.stdout, p.stderr)
    assert "Traceback" not in p.stderr
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("gsrl: error: "), p.stderr
    assert not run_dir.exists()


@pytest.mark.parametrize("args", BAD_INPUT)
def test_bad_input_is_one_line_exit_2(args: list[str], tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    run_dir = tmp_path / "r"
    extra = ["--run-dir", str(run_dir)] if args[0] == "train" else []
    _assert_one_line_exit_2(gsrl_here(capsys, *args, *extra), run_dir)


@pytest.mark.parametrize("args", [BAD_INPUT[0], BAD_INPUT[-1]])
def test_bad_input_through_the_installed_command(args: list[str], tmp_path: Path) -> None:
    """The same through a real process (the entry point's own exit code and streams)."""
    run_dir = tmp_path / "r"
    extra = ["--run-dir", str(run_dir)] if args[0] == "train" else []
    _assert_one_line_exit_2(run(*args, *extra), run_dir)


def test_envs_lists_every_builtin_id() -> None:
    p = run("envs")
    assert p.returncode == 0
    ids = [line.split()[0] for line in p.stdout.splitlines() if line and line[0] != " "]
    assert {"PointMaze-U", "PointMaze-U-Far", "GridMaze-U", "PointMaze-L"} <= set(ids)
    assert "  maze (8 envs): PointMaze-U, 5 seeds: GSRL 0.9" in p.stdout   # each recipe's result
    assert "  grid (8 envs): not measured" in p.stdout


def test_config_says_what_the_default_gsrl_is_above_the_table(
        capsys: pytest.CaptureFixture[str]) -> None:
    """The header names the keys in which the default GSRL differs from the paper's, and they
    are exactly where the resolved default and gsrl.method=paper differ; gsrl.variant=deep is
    the default key for key."""
    from gsrl.config import EVAL_PLANNER_KEYS, build_config, config_help

    p = gsrl_here(capsys, "config")
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    blank = lines.index("")
    header, table = " ".join(lines[:blank]), lines[blank + 1:]
    assert header.startswith("The default GSRL (--algo gsrl, gsrl.method=default) is the "
                             "paper's algorithm")
    for words in ("gsrl.method=paper is the paper's algorithm alone",
                  "Keys shown as (recipe) come from the env's recipe: `gsrl envs ENV`"):
        assert words in header, header
    assert [line.split()[0] for line in table] == [key for key, _, _ in config_help()]

    def gsrl_keys(*sets: str) -> dict[str, object]:
        keys = build_config(env="PointMaze-U", sets=list(sets)).to_dict()["gsrl"]
        return {k: v for k, v in keys.items() if k not in ("variant", "method")}

    default, paper = gsrl_keys(), gsrl_keys("gsrl.method=paper")
    assert default == gsrl_keys("gsrl.variant=deep")
    listed = {item.split("=")[0] for item in header.split() if item.startswith("gsrl.")
              and "=" in item and not item.startswith(("gsrl.variant", "gsrl.method"))}
    assert listed == {f"gsrl.{k}" for k in default    # the test-time planner's own keys
                      if default[k] != paper[k] and k not in EVAL_PLANNER_KEYS}   # follow
