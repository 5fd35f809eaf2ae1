"""Sweep orchestration without training: the backend is replaced by one that writes synthetic
finished runs, so resume, failure recording, labels and overrides are checked in milliseconds.
(The real backends run in ``test_experiments_real.py``.)"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import pytest
from rich.console import Console
from typer.testing import CliRunner

from gsrl.cli import app
from gsrl.config import ConfigError, build_config
from gsrl.experiments import sweep as sweep_module
from gsrl.experiments.runner import RunJob, RunOutcome, run_job
from gsrl.experiments.specs import base_algo, parse_algo_sets, parse_seeds, plan_runs, split_list
from gsrl.experiments.sweep import compare, resolve_config
from test_experiments_summary import fake_run

QUIET = Console(file=open(os.devnull, "w"))


class FakeBackend:
    """Stands in for ``run_local``: records the jobs and writes a finished synthetic run."""

    def __init__(self) -> None:
        self.jobs: list[RunJob] = []

    def __call__(self, jobs: Sequence[RunJob], workers: int,
                 on_done: Callable[[RunOutcome], None], threads: int = 1) -> None:
        for job in jobs:
            self.jobs.append(job)
            run = Path(job.run_dir)
            env, algo, seed = job.config["env"], run.name.split("__")[1], job.config["seed"]
            fake_run(run.parent.parent, env, algo, seed, [0.2, 0.6, 1.0])
            on_done(RunOutcome(job.name, "finished", 0.1,
                               summary=json.loads((run / "summary.json").read_text())))

    @property
    def names(self) -> set[str]:
        return {j.name for j in self.jobs}


@pytest.fixture
def backend(monkeypatch: pytest.MonkeyPatch) -> FakeBackend:
    fake = FakeBackend()
    monkeypatch.setattr(sweep_module, "run_local", fake)
    monkeypatch.setattr("gsrl.plotting.plot_sweep", lambda root: [])  # plots tested elsewhere
    return fake


def _compare(out: Path, algos: Sequence[str] = ("gsrl", "her"), **kw: object):
    args: dict[str, object] = {"envs": ["PointMaze-U"], "algos": list(algos), "seeds": 2,
                               "out": out, "steps": 3000, "console": QUIET}
    args.update(kw)
    return compare(**args)  # type: ignore[arg-type]


def test_a_half_finished_sweep_reruns_only_what_is_missing(tmp_path: Path,
                                                           backend: FakeBackend) -> None:
    out = tmp_path / "sweep"
    first = _compare(out)
    assert backend.names == {"PointMaze-U__gsrl__0", "PointMaze-U__gsrl__1",
                             "PointMaze-U__her__0", "PointMaze-U__her__1"}
    assert sorted(first.finished) == sorted(backend.names) and not first.failed
    runs = out / "runs"
    # now: gsrl 0 finished (kept), gsrl 1 failed, her 0 interrupted mid-run, her 1 missing
    kept = (runs / "PointMaze-U__gsrl__0" / "summary.json").read_text()
    (runs / "PointMaze-U__gsrl__1" / "summary.json").unlink()
    (runs / "PointMaze-U__gsrl__1" / "error.txt").write_text("RuntimeError: boom\n")
    (runs / "PointMaze-U__her__0" / "summary.json").unlink()
    (runs / "PointMaze-U__her__0" / "stale.txt").write_text("partial")
    for f in (runs / "PointMaze-U__her__1").iterdir():
        f.unlink()
    (runs / "PointMaze-U__her__1").rmdir()
    backend.jobs.clear()
    second = _compare(out)
    assert backend.names == {"PointMaze-U__gsrl__1", "PointMaze-U__her__0",
                             "PointMaze-U__her__1"}
    assert second.skipped == ["PointMaze-U__gsrl__0"]
    assert (runs / "PointMaze-U__gsrl__0" / "summary.json").read_text() == kept
    assert not (runs / "PointMaze-U__her__0" / "stale.txt").exists()  # partial dir deleted
    assert not (runs / "PointMaze-U__gsrl__1" / "error.txt").exists()
    backend.jobs.clear()
    third = _compare(out)
    assert backend.jobs == [] and len(third.skipped) == 4
    assert (out / "summary.md").is_file() and (out / "summary.csv").is_file()


def test_an_interrupted_run_with_a_checkpoint_is_resumed_not_restarted(
        tmp_path: Path, backend: FakeBackend) -> None:
    out = tmp_path / "sweep"
    _compare(out, algos=("her",))
    runs = out / "runs"
    interrupted, plain = runs / "PointMaze-U__her__0", runs / "PointMaze-U__her__1"
    for run in (interrupted, plain):
        (run / "summary.json").unlink()
        (run / "progress.csv").write_text("partial")
    (interrupted / "checkpoints" / "step_0000000400").mkdir(parents=True)
    backend.jobs.clear()
    _compare(out, algos=("her",))
    resume = {j.name: j.resume for j in backend.jobs}
    assert resume == {"PointMaze-U__her__0": True, "PointMaze-U__her__1": False}
    assert (interrupted / "checkpoints").is_dir()          # kept for the resume
    assert not (plain / "progress.csv").read_text() == "partial"   # restarted afresh
    # a checkpoint of another configuration is not resumed
    (interrupted / "summary.json").unlink()
    planned = json.loads((interrupted / "spec.json").read_text())["config"]
    assert sweep_module._resumable(interrupted, planned)
    assert not sweep_module._resumable(interrupted, dict(planned, gamma=0.9))


def test_a_run_whose_override_does_not_validate_is_recorded_and_the_rest_runs(
        tmp_path: Path, backend: FakeBackend) -> None:
    out = tmp_path / "sweep"
    result = _compare(out, algos=("her", "gsrl"), algo_sets=["gsrl:gamma=abc"])
    assert backend.names == {"PointMaze-U__her__0", "PointMaze-U__her__1"}
    assert set(result.failed) == {"PointMaze-U__gsrl__0", "PointMaze-U__gsrl__1"}
    error = (out / "runs" / "PointMaze-U__gsrl__0" / "error.txt").read_text()
    assert error.splitlines()[0] == "gamma='abc' must be a number"
    assert result.failed["PointMaze-U__gsrl__1"] == "gamma='abc' must be a number"
    md = (out / "summary.md").read_text()
    assert "`PointMaze-U__gsrl__0`: failed: gamma='abc' must be a number" in md
    assert "| PointMaze-U | `her` | 2/2 |" in md
    # fixing the override re-runs only the failed runs
    backend.jobs.clear()
    again = _compare(out, algos=("her", "gsrl"))
    assert backend.names == {"PointMaze-U__gsrl__0", "PointMaze-U__gsrl__1"}
    assert not again.failed


@pytest.mark.parametrize("label", ["nosuch", "nosuch[x]"])
def test_an_unknown_algorithm_stops_the_sweep_before_anything_is_written(
        tmp_path: Path, backend: FakeBackend, label: str) -> None:
    out = tmp_path / "sweep"
    with pytest.raises(ConfigError, match=rf"^--algos '{re.escape(label)}': unknown algorithm "
                                          r"'nosuch'; choose one of: her, gsrl, "):
        _compare(out, algos=("her", label))
    assert backend.jobs == [] and not out.exists()


def test_seeds_are_a_count_a_list_or_a_range() -> None:
    assert parse_seeds("3") == [0, 1, 2] and parse_seeds(" 1 ") == [0]
    assert parse_seeds("10,11,12") == [10, 11, 12] and parse_seeds("7,") == [7]
    assert parse_seeds("0-4") == [0, 1, 2, 3, 4] and parse_seeds("5-5") == [5]
    assert parse_seeds("0-1, 7, 9-10") == [0, 1, 7, 9, 10]
    assert parse_seeds("4294967295-4294967295") == [4294967295]
    for bad, message in (("", "expected a count (5), a list (10,11,12) or a range (0-4)"),
                         ("x", "expected a count"), ("-3", "expected a count"),
                         ("1.5", "expected a count"), ("0-", "expected a count"),
                         (",", "expected a count"), ("0", "need at least 1 seed"),
                         ("3-1", "the range '3-1' runs backwards"),
                         ("1,2,1", "seed 1 given twice"), ("0-2,2", "seed 2 given twice"),
                         ("0-4294967296", "seeds go up to 4294967295"),
                         ("²", "expected a count"), ("0-10000", "more than 10000 seeds"),
                         ("10001", "more than 10000 seeds")):
        with pytest.raises(ConfigError, match=re.escape(f"--seeds {bad!r}: {message}")):
            parse_seeds(bad)
    with pytest.raises(ConfigError, match="--seeds: 3 given twice"):
        plan_runs(["PointMaze-U"], ["her"], [3, 3])   # the Python API's explicit seeds


def test_compare_and_reproduce_run_the_seeds_given(
        tmp_path: Path, backend: FakeBackend, capsys: pytest.CaptureFixture[str]) -> None:
    from cli_helpers import gsrl_here

    p = gsrl_here(capsys, "compare", "--envs", "PointMaze-U", "--algos", "her", "--seeds",
                  "10,12", "--steps", "3000", "--out", str(tmp_path / "list"))
    assert p.returncode == 0, p.stderr
    assert backend.names == {"PointMaze-U__her__10", "PointMaze-U__her__12"}
    assert json.loads((tmp_path / "list" / "sweep.json").read_text())["seeds"] == [10, 12]
    backend.jobs.clear()
    p = gsrl_here(capsys, "reproduce", "f5", "--seeds", "3-4", "--steps", "3000", "--out",
                  str(tmp_path / "range"))
    assert p.returncode == 0, p.stderr
    assert backend.names == {f"PointMaze-U__{a}__{s}" for a in ("gsrl", "gsrl[paper]", "her")
                             for s in (3, 4)}
    assert "budget: 2 seeds x 3000 steps (overridden" in p.stdout


def test_a_finished_run_with_another_configuration_stops_the_sweep(
        tmp_path: Path, backend: FakeBackend) -> None:
    out = tmp_path / "sweep"
    _compare(out, algos=("her",))
    before = sorted(p.name for p in (out / "runs").iterdir())
    with pytest.raises(ConfigError, match=r"different configuration.*steps: 3000 -> 5000"):
        _compare(out, algos=("her",), steps=5000)
    assert sorted(p.name for p in (out / "runs").iterdir()) == before
    # a thread count does not change results: no conflict
    backend.jobs.clear()
    _compare(out, algos=("her",), sets=["threads=2"])
    assert backend.jobs == []


def test_variant_labels_get_their_overrides(tmp_path: Path, backend: FakeBackend) -> None:
    out = tmp_path / "sweep"
    _compare(out, algos=("gsrl", "gsrl[NEIGH3]"), seeds=1,
             algo_sets=["gsrl[NEIGH3]:gsrl.variant=NEIGH3", "gsrl:gamma=0.9"],
             sets=["batch_size=64"])
    configs = {j.name: j.config for j in backend.jobs}
    plain, neigh = configs["PointMaze-U__gsrl__0"], configs["PointMaze-U__gsrl[NEIGH3]__0"]
    assert plain["algo"] == neigh["algo"] == "gsrl"
    assert plain["gsrl"]["group_mode"] == "uncertain"
    assert (neigh["gsrl"]["group_mode"], neigh["gsrl"]["n_groups"]) == ("neighbour", 3)
    assert plain["gamma"] == neigh["gamma"] == 0.9  # the method's override reaches its variants
    assert plain["batch_size"] == neigh["batch_size"] == 64
    assert plain["threads"] == 1 and plain["progress_bar"] is False  # sweep defaults
    spec = json.loads((out / "runs" / "PointMaze-U__gsrl[NEIGH3]__0" / "spec.json").read_text())
    assert spec["algo"] == "gsrl[NEIGH3]" and spec["method"] == "gsrl"
    assert "| PointMaze-U | `gsrl[NEIGH3]` | 1/1 |" in (out / "summary.md").read_text()


def test_labels_and_override_parsing() -> None:
    assert split_list("gsrl,her, gsrl[NEIGH3] ,") == ["gsrl", "her", "gsrl[NEIGH3]"]
    assert base_algo("gsrl[UNCERT2]") == "gsrl" and base_algo("her") == "her"
    for bad in ("gsrl[]", "gsrl[a b]", "gs rl", "gsrl[x]y", ""):
        with pytest.raises(ConfigError, match="is not NAME or NAME"):
            base_algo(bad)
    assert parse_algo_sets(["gsrl[X]:a=1", "gsrl:b=2", "gsrl[X]:c=3"], ["gsrl[X]"]) == {
        "gsrl[X]": ["a=1", "c=3"], "gsrl": ["b=2"]}
    with pytest.raises(ConfigError, match="expected ALGO:key=value"):
        parse_algo_sets(["gsrl=1"], ["gsrl"])
    with pytest.raises(ConfigError, match="'her' is not in --algos"):
        parse_algo_sets(["her:gamma=0.9"], ["gsrl"])
    specs = plan_runs(["E1", "E2"], ["her", "cher[x]"], [0, 1], 100, ["k=1"],
                      {"cher[x]": ["j=2"]})
    assert [s.name for s in specs][:4] == ["E1__her__0", "E1__her__1", "E1__cher[x]__0",
                                           "E1__cher[x]__1"]
    assert specs[2].sets == ("threads=1", "k=1", "j=2", "progress_bar=false")
    with pytest.raises(ConfigError, match="given twice"):
        plan_runs(["E1"], ["her", "her"], [0])


def test_resolve_config_reports_unknown_envs_in_one_line() -> None:
    spec = plan_runs(["NoSuchEnv"], ["her"], [0])[0]
    with pytest.raises(ConfigError, match="no gsrl preset for env id 'NoSuchEnv'"):
        resolve_config(spec)


def test_a_checkpointed_run_of_another_configuration_stops_the_sweep_and_is_kept(
        tmp_path: Path, backend: FakeBackend) -> None:
    """Re-planning a sweep whose defaults changed (a newer gsrl) must not delete the training
    an unfinished run has checkpointed: the sweep stops before anything runs."""
    out = tmp_path / "sweep"
    _compare(out, algos=("her",), seeds=1)
    run = out / "runs" / "PointMaze-U__her__0"
    (run / "summary.json").unlink()
    (run / "checkpoints" / "step_0000000400").mkdir(parents=True)
    backend.jobs.clear()
    with pytest.raises(ConfigError, match=r"unfinished run\(s\).*checkpoint of a different "
                                          r"configuration.*gamma: 0.995 -> 0.9"):
        _compare(out, algos=("her",), seeds=1, sets=["gamma=0.9"])
    assert backend.jobs == [] and (run / "checkpoints" / "step_0000000400").is_dir()
    _compare(out, algos=("her",), seeds=1)            # the recorded configuration resumes it
    assert [(j.name, j.resume) for j in backend.jobs] == [("PointMaze-U__her__0", True)]


def test_a_run_stopped_by_a_signal_is_unfinished_not_failed(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from gsrl.train import RunStopped

    def stopped(*args: object, **kwargs: object) -> None:
        raise RunStopped("stopped by SIGTERM at step 400; checkpoint step_0000000400 written",
                         exit_code=128 + 15)

    monkeypatch.setattr("gsrl.train.train", stopped)
    job = RunJob("x", str(tmp_path / "x"), {"env": "PointMaze-U", "algo": "her", "steps": 500})
    outcome = run_job(job)
    assert (outcome.status, outcome.signal) == ("failed", 15)
    assert not (tmp_path / "x" / "error.txt").exists()   # so the next sweep resumes it
    log = (tmp_path / "x" / "train.log").read_text()
    assert "run stopped: RunStopped: stopped by SIGTERM" in log


def test_a_sweep_whose_runs_were_stopped_reports_them_as_stopped_and_exits_143(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """SIGTERM to a sweep's workers (each writes a checkpoint and stops): the sweep counts
    the runs as stopped, not failed, and exits like a stopped `gsrl train` (128 + 15)."""

    def stopped_backend(jobs: Sequence[RunJob], workers: int,
                        on_done: Callable[[RunOutcome], None], threads: int = 1) -> None:
        for job in jobs:
            on_done(RunOutcome(job.name, "failed", 0.1, error="stopped by SIGTERM at step 400",
                               signal=15))

    monkeypatch.setattr(sweep_module, "run_local", stopped_backend)
    monkeypatch.setattr("gsrl.plotting.plot_sweep", lambda root: [])
    result = _compare(tmp_path / "a", algos=("her",), seeds=2)
    assert result.stopped == {"PointMaze-U__her__0": 15, "PointMaze-U__her__1": 15}
    assert not result.failed and not result.finished
    cli = CLI.invoke(app, ["compare", "--envs", "PointMaze-U", "--algos", "her", "--seeds", "1",
                           "--steps", "3000", "--out", str(tmp_path / "b")])
    assert cli.exit_code == 143, (cli.stdout, cli.stderr)
    assert "1 of 1 runs stopped after a checkpoint; re-run the same command" in cli.stderr
    assert "failed;" not in cli.stderr


def test_run_job_records_a_failing_run_instead_of_raising(tmp_path: Path) -> None:
    job = RunJob("x", str(tmp_path / "x"), {"env": "PointMaze-U", "algo": "her",
                                              "steps": -5})
    outcome = run_job(job)
    assert outcome.status == "failed"
    assert outcome.error == "steps=-5 is out of range; allowed: >= 1"
    lines = (tmp_path / "x" / "error.txt").read_text().splitlines()
    assert lines[0] == outcome.error and any("Traceback" in line for line in lines)
    assert "run failed" in (tmp_path / "x" / "train.log").read_text()


GSRL = [sys.executable, "-m", "gsrl.cli"]
CLI = CliRunner()


@pytest.mark.parametrize(("args", "message"), [
    (["compare", "--envs", "PointMaze-U", "--algos", "her", "--backend", "slurm"],
     "--backend 'slurm'"),
    (["compare", "--envs", "PointMaze-U", "--algos", "her", "--set-algo", "gsrl:gamma=1"],
     "'gsrl' is not in --algos"),
    (["compare", "--envs", "PointMaze-U", "--algos", "her", "--set", "gamma"],
     "expected key=value"),
    (["compare", "--envs", "PointMaze-U", "--algos", "her", "--config", "/nonexistent.yaml"],
     "does not exist"),
    (["compare", "--envs", "PointMaze-U", "--algos", "her[", "--seeds", "1"],
     "is not NAME or NAME[TAG]"),
    (["compare", "--envs", "PointMaze-U", "--algos", "her", "--workers", "0"], "--workers 0"),
    (["compare", "--envs", "PointMaze-U", "--algos", "her", "--address", "auto"],
     "--address is for --backend ray"),
    (["compare", "--envs", "PointMaze-U", "--algos", "her,foo"],
     "--algos 'foo': unknown algorithm 'foo'; choose one of: her, gsrl, cher, goalgan, map, "
     "mega"),
    (["compare", "--envs", "PointMaze-U", "--algos", "her", "--seeds", "two"],
     "--seeds 'two': expected a count (5), a list (10,11,12) or a range (0-4) of seeds"),
    (["compare", "--envs", "PointMaze-U", "--algos", "her", "--seeds", "4-2"], "runs backwards"),
    (["compare", "--envs", "PointMaze-U", "--algos", "her", "--seeds", "0"], "at least 1 seed"),
    (["reproduce", "f5", "--seeds", "1,1"], "--seeds '1,1': seed 1 given twice"),
    (["reproduce", "fig99"], "unknown experiment 'fig99'"),
    (["plot", "/nonexistent"], "is not a sweep directory"),
    (["map", "/nonexistent"], "has no maps/ directory"),
    (["map", "/nonexistent", "--episodes", "10,x"], "expected comma-separated integers"),
])
def test_cli_errors_are_one_line_exit_2(args: list[str], message: str, tmp_path: Path) -> None:
    if args[0] == "compare":
        args = [*args, "--out", str(tmp_path / "out")]
    result = CLI.invoke(app, args)
    assert result.exit_code == 2, (result.stdout, result.stderr)
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("gsrl: error: "), result.stderr
    assert message in lines[0]
    assert not (tmp_path / "out").exists()


def test_compare_with_failed_runs_exits_1_after_writing_the_summary(
        tmp_path: Path, backend: FakeBackend) -> None:
    out = tmp_path / "out"
    result = CLI.invoke(app, ["compare", "--envs", "PointMaze-U", "--algos", "her,gsrl",
                              "--set-algo", "gsrl:gamma=abc", "--seeds", "1", "--steps", "3000",
                              "--out", str(out)])
    assert result.exit_code == 1, result.stdout
    assert "gsrl: 1 of 2 runs failed" in result.stderr
    assert "gsrl: 1 run(s) recorded as failed, not started: gamma='abc' must be a number" \
        in result.stdout
    assert backend.names == {"PointMaze-U__her__0"}
    assert (out / "summary.md").is_file()


def test_reproduce_lists_its_presets_through_the_entry_point() -> None:
    p = subprocess.run([*GSRL, "reproduce", "--list"], capture_output=True, text=True,
                       timeout=120, env={**os.environ, "PYTHONWARNINGS": "ignore"})
    assert p.returncode == 0, p.stderr
    for name in ("fig6a", "fig6b", "fig6c", "fig6d", "fig6e", "fig6f", "fig6g", "table1",
                 "fig6h", "related", "f5"):
        assert name in p.stdout
    # each preset says what it measures, not when or in which ticket it was made
    assert not re.search(r"issue ?\d|session ?\d|before 20\d\d", p.stdout, re.IGNORECASE)


ROBOT_PRESETS = {"fig6b", "fig6c", "fig6d", "fig6f"}


@pytest.mark.parametrize("name", ["fig6a", "fig6b", "fig6c", "fig6d", "fig6e", "fig6f",
                                  "fig6g", "table1", "fig6h", "related", "f5"])
def test_every_reproduce_preset_plans_valid_runs(name: str) -> None:
    from gsrl.envs.presets import robotics_available
    from gsrl.experiments.presets import REPRODUCE

    if name in ROBOT_PRESETS and not robotics_available():
        pytest.skip("the MuJoCo presets need the mujoco extra")
    preset = REPRODUCE[name]
    per_algo = parse_algo_sets(list(preset.algo_sets), list(preset.algos))
    for full in (False, True):
        sets = [*preset.sets, *(preset.full_sets if full else ())]
        steps = preset.full_steps if full else preset.steps
        for spec in plan_runs(preset.envs, preset.algos, [0], steps, sets, per_algo):
            config = resolve_config(spec)
            budget = steps or build_config(env=spec.env).steps   # None: the env's recipe
            assert config["steps"] == budget and config["algo"] == spec.method
            if "[" in spec.algo:  # a variant label names its gsrl.variant (and method)
                tag = spec.algo.split("[")[1].rstrip("]")
                assert config["gsrl"]["variant"] == tag.rpartition("+")[2]
                if tag.startswith("paper+"):
                    assert config["gsrl"]["method"] == "paper"


def _preset_gsrl_configs(name: str) -> dict[str, dict]:
    """Each label of reproduce preset ``name``: its resolved ``gsrl`` config section."""
    from gsrl.experiments.presets import REPRODUCE

    preset = REPRODUCE[name]
    per_algo = parse_algo_sets(list(preset.algo_sets), list(preset.algos))
    return {spec.algo: resolve_config(spec)["gsrl"] for spec in plan_runs(
        preset.envs, preset.algos, [0], preset.steps, list(preset.sets), per_algo)}


# without waypoints the test-time planner's spacing follows the training one (0), unused
_MECHANISM_KEYS = {"waypoints": {"waypoint_hops", "eval_waypoints", "eval_waypoint_hops"},
                   "target": {"target_share"},
                   "give_up": {"give_up"}, "uniform_replay": {"related_fraction"},
                   "go_explore": {"go_explore"}, "boundary_s_last": {"last_candidate"},
                   "good_turing": {"certainty"}}


def test_the_ablation_preset_removes_one_mechanism_per_label() -> None:
    """Each row's run differs from the default method's run in that row's keys only."""
    configs = _preset_gsrl_configs("ablation")
    reference = configs.pop("gsrl")
    assert reference["waypoint_hops"] == 8 and reference["method"] == "default"
    changed = {label: {k for k in reference if cfg[k] != reference[k]}
               for label, cfg in configs.items()}
    assert changed == {**{f"gsrl[deep-{m}]": keys for m, keys in _MECHANISM_KEYS.items()},
                       "gsrl[deep-depth]": {"depth"}}


@pytest.mark.parametrize(("name", "settings"), [
    ("fig6g", {"NOGroup": {"n_groups": 1},
               "UNCERT2": {"group_mode": "uncertain", "n_groups": 2},
               "UNCERT3": {"group_mode": "uncertain", "n_groups": 3},
               "UNCERT4": {"group_mode": "uncertain", "n_groups": 4},
               "NEIGH3": {"group_mode": "neighbour", "n_groups": 3}}),
    ("fig6h", {f"DISCRETE{k}": {"bins": k} for k in (10, 20, 30)}),
    ("related", {"ALL": {"related_fraction": 0.0}, "RELATED": {"related_fraction": 1.0}}),
])
def test_the_paper_ablations_run_on_both_methods(name: str, settings: dict) -> None:
    """Each setting runs as the paper ran it (the paper's algorithm, ``gsrl[paper+X]``) and on
    the default (``gsrl[X]``): the method's keys, with the setting's own keys changed."""
    from gsrl.config import GSRL_DEFAULTS, METHODS

    configs = _preset_gsrl_configs(name)
    assert set(configs) == {f"gsrl[{x}]" for x in settings} | {f"gsrl[paper+{x}]" for x in settings}
    for setting, keys in settings.items():
        for label, method in ((f"gsrl[{setting}]", "default"),
                              (f"gsrl[paper+{setting}]", "paper")):
            cfg = configs[label]
            expected = {**GSRL_DEFAULTS, **METHODS[method], **keys}
            assert cfg["method"] == method and cfg["variant"] == setting
            assert {k: cfg[k] for k in expected} == expected, label


def test_reproduce_leaves_out_missing_algorithms_and_runs_the_rest(
        tmp_path: Path, backend: FakeBackend, monkeypatch: pytest.MonkeyPatch) -> None:
    from gsrl.experiments import paper as reproduce_module

    real = reproduce_module.algo_unavailable
    monkeypatch.setattr(reproduce_module, "algo_unavailable",
                        lambda m, e: "algo='map' is not allowed" if m == "map" else real(m, e))
    lines: list[str] = []
    console = Console(file=open(os.devnull, "w"), width=200)
    monkeypatch.setattr(console, "print", lambda *a, **k: lines.append(" ".join(map(str, a))))
    result = reproduce_module.reproduce("fig6a", out=tmp_path / "fig6a", seeds=1, steps=3000,
                                        console=console)
    assert {base_algo(n.split("__")[1]) for n in backend.names} == {"gsrl", "her", "cher",
                                                                     "goalgan"}
    assert not result.failed
    assert any("left out" in line and "map" in line for line in lines), lines
    with pytest.raises(ConfigError, match="none of its algorithms"):
        monkeypatch.setattr(reproduce_module, "algo_unavailable", lambda m, e: "no")
        reproduce_module.reproduce("f5", out=tmp_path / "f5", console=console)


def test_reproduce_takes_a_config_file_and_sets_for_every_run(
        tmp_path: Path, backend: FakeBackend, capsys: pytest.CaptureFixture[str]) -> None:
    """``gsrl reproduce NAME --config FILE --set K=V`` applies both to every run of the preset,
    after the preset's own overrides (here: the paper's recipe and one more key)."""
    from cli_helpers import gsrl_here

    paper = Path(__file__).resolve().parents[1] / "examples" / "configs" / "paper.yaml"
    p = gsrl_here(capsys, "reproduce", "f5", "--seeds", "1", "--steps", "3000", "--out",
                  str(tmp_path / "f5"), "--config", str(paper), "--set", "learning_rate=0.002")
    assert p.returncode == 0, p.stderr
    assert backend.names == {f"PointMaze-U__{a}__0" for a in ("gsrl", "gsrl[paper]", "her")}
    for job in backend.jobs:
        assert job.config["recipe"] == "paper" and job.config["learning_rate"] == 0.002
        assert job.config["gsrl"]["method"] == "paper"
        assert job.config["map_episodes"] == [10, 50, 100]   # the preset's own overrides
    p = gsrl_here(capsys, "reproduce", "f5", "--config", str(tmp_path / "nope.yaml"))
    assert p.returncode == 2 and "does not exist" in p.stderr


def test_progress_lines_keep_tagged_labels(tmp_path: Path, backend: FakeBackend) -> None:
    """Regression: rich read the ``[paper]`` of ``gsrl[paper]`` as markup and printed
    ``done PointMaze-U__gsrl__0``, the name of another run."""
    import io

    buf = io.StringIO()
    _compare(tmp_path / "sweep", algos=("gsrl[paper]",), seeds=1,
             console=Console(file=buf, width=200))
    assert "done PointMaze-U__gsrl[paper]__0" in buf.getvalue()
    assert "<run>/train.log" in buf.getvalue()
