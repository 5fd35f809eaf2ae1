"""``gsrl compare``: algorithms x seeds x envs, resumable, in parallel, with tables and plots.

Sweep directory::

    DIR/
      sweep.json                    the plan (envs, algos, seeds, steps, overrides, command)
      runs/{env}__{algo}__{seed}/   one run directory each (see :mod:`gsrl.train`), plus
          spec.json                 the run's resolved configuration, as planned
          train.log                 everything the run printed
          error.txt                 failed runs only: the one-line error, then the traceback
      summary.csv, summary.md       per (env, algo): see :mod:`gsrl.summary`
      runs.csv, exploration.csv     per run; graph size at episodes 10/50/100
      plots/                        learning_curves.png, exploration.png, maps/*.png

**Resume rule.** Re-running the same command skips every run whose ``summary.json`` exists
(finished) and re-runs the others: an unfinished run (a directory without either, e.g. after
Ctrl-C or a crash) that has a checkpoint of the planned configuration continues from it (local
backend; see :mod:`gsrl.run_state`); a failed run (``error.txt``) or an unfinished one without
a checkpoint is deleted and started afresh (a run stopped by SIGINT/SIGTERM after writing its
checkpoint is unfinished, not failed). A finished run, or an unfinished one with a checkpoint,
whose recorded configuration differs from the planned one stops the sweep before anything runs
(use another ``--out``, set the differing keys back, or delete that run).

**Ray with ``--storage``** (:mod:`gsrl.experiments.storage`). The runs live in the storage
location, ``DIR/runs/<run>/`` gets a copy of each ended run without its checkpoints. The
resume rule reads the storage: a run finished there (but not copied, e.g. the driver stopped)
is copied and kept; an unfinished one with a checkpoint of the planned configuration
continues from it (also after its task used up its retries); a failed one, or one without a
usable checkpoint, is deleted there and started afresh. A finished run there whose
configuration differs stops the sweep, as above.

**One writer per run.** A run directory another live process holds (:mod:`gsrl.run_lock`: the
same sweep in another terminal, a ``gsrl train --resume`` of it) is neither deleted nor
trained: it is reported as held by that process (host, pid) and the sweep exits with code 1
once the other runs are done; re-running the same command after that process ends picks it up
by the rule above. The driver holds each run's lock while it prepares the run (and, on Ray,
until the run's task has ended and its files are copied back); a worker holds it while it
trains.

**Failures.** Bad sweep arguments (an unknown algorithm or a malformed label, bad seeds, a
malformed ``--set``, a missing config file) stop the sweep before anything is written. A run
whose configuration does not validate (a bad ``--set`` value, an unknown env) is recorded as
failed with its one-line error without being started; a run that raises while training is
recorded the same way by its worker. Neither stops the other runs.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from gsrl.config import ConfigError, as_it_ran, build_config, load_yaml, parse_set_options
from gsrl.experiments.backends import BACKENDS, DEFAULT_MAX_RETRIES, run_local, run_ray
from gsrl.experiments.runner import RunJob, RunOutcome, write_error
from gsrl.experiments.specs import RunSpec, parse_algo_sets, plan_runs
from gsrl.experiments.storage import RunStorage, open_storage
from gsrl.run_lock import LOCK_FILE, RunLock, RunLockedError
from gsrl.run_lock import acquire as acquire_run_lock
from gsrl.summary import RUNS_SUBDIR, run_status, write_sweep_summary

IGNORED_FOR_RESUME = frozenset({"threads", "progress_bar"})
"""Config keys that do not change a run's results, so they may differ on resume."""


@dataclass
class SweepResult:
    """What :func:`compare` did."""

    out: Path
    total: int
    skipped: list[str] = field(default_factory=list)
    """runs finished before this call (kept)"""
    finished: list[str] = field(default_factory=list)
    """runs finished by this call"""
    failed: dict[str, str] = field(default_factory=dict)
    """run name -> one-line error"""
    stopped: dict[str, int] = field(default_factory=dict)
    """run name -> the signal (SIGINT/SIGTERM) that stopped it after a checkpoint: unfinished,
    not failed; re-running the same command resumes it"""
    held: dict[str, str] = field(default_factory=dict)
    """run name -> the other live process that holds its directory (not run here)"""
    summary_md: Path | None = None
    plots: list[Path] = field(default_factory=list)


def resolve_config(spec: RunSpec) -> dict[str, Any]:
    """The validated configuration of ``spec`` as a plain dict.

    :raises ConfigError: a bad key or value, an unknown algorithm or env
    """
    from gsrl.envs.presets import get_preset

    config = build_config(spec.config_file, list(spec.sets), env=spec.env, algo=spec.method,
                          steps=spec.steps, seed=spec.seed)
    try:
        get_preset(config.env)
    except KeyError as exc:
        raise ConfigError(str(exc.args[0]) if exc.args else f"unknown env {config.env!r}") \
            from None
    return config.to_dict()


def _flatten(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def config_differences(recorded: dict[str, Any], planned: dict[str, Any]) -> list[str]:
    """``key: old -> new`` for keys present in both configs whose values differ (keys only one
    side knows, e.g. added by a newer gsrl, and :data:`IGNORED_FOR_RESUME` are not compared).
    The record is read as the run ran (:func:`~gsrl.config.as_it_ran`: the test-time planner's
    keys of a run recorded without them are its training keys). ``backbone`` ``auto`` and a key
    recorded empty (a plan written before configurations were resolved) match whatever they
    resolve to."""
    a, b = _flatten(as_it_ran(recorded)), _flatten(planned)
    diffs = []
    for key in sorted(set(a) & set(b)):
        if key in IGNORED_FOR_RESUME or a[key] == b[key]:
            continue
        if key == "backbone" and "auto" in (a[key], b[key]):
            continue
        if a[key] is None or (key.endswith("_episode_steps") and a[key] == 0):
            continue   # recorded unresolved (left to the env's recipe): matches what it resolves to
        diffs.append(f"{key}: {a[key]!r} -> {b[key]!r}")
    return diffs


def _recorded_differences(run_dir: Path, planned: dict[str, Any] | None) -> list[str] | None:
    """:func:`config_differences` between the configuration ``run_dir/spec.json`` recorded and
    ``planned``; ``None`` when there is nothing to compare (no record, or no plan)."""
    record = run_dir / "spec.json"
    if planned is None or not record.is_file():
        return None
    return config_differences(json.loads(record.read_text()).get("config") or {}, planned)


def _conflicts(names: Sequence[str], resolved: dict[str, dict[str, Any] | None],
               runs_root: Path) -> list[str]:
    """``"name (key: old -> new; ...)"`` for each of these runs recorded with another
    configuration than planned."""
    out = []
    for name in names:
        diffs = _recorded_differences(runs_root / name, resolved[name])
        if diffs:
            out.append(f"{name} ({'; '.join(diffs[:3])})")
    return out


def finished_runs(specs: Sequence[RunSpec], resolved: dict[str, dict[str, Any] | None],
                  runs_root: Path) -> list[str]:
    """The resume rule's first half: names of the planned runs that finished already.

    :param specs: the planned runs
    :param resolved: each run's planned configuration (``None``: it did not validate)
    :param runs_root: ``DIR/runs``
    :raises ConfigError: a finished run recorded a different configuration than planned
    """
    finished = [s.name for s in specs if run_status(runs_root / s.name) == "finished"]
    conflicts = _conflicts(finished, resolved, runs_root)
    if conflicts:
        raise ConfigError(f"{len(conflicts)} finished run(s) in {str(runs_root)!r} ran a "
                          f"different configuration, e.g. {conflicts[0]}; use another --out "
                          "or delete those run directories")
    return finished


def check_checkpointed_runs(specs: Sequence[RunSpec],
                            resolved: dict[str, dict[str, Any] | None], runs_root: Path) -> None:
    """The resume rule's guard for unfinished runs: one that has a checkpoint but recorded a
    different configuration than planned would be deleted and started afresh, losing its
    training; stop the sweep instead (e.g. a default changed between two gsrl versions).

    :raises ConfigError: naming the first such run and its differing keys
    """
    from gsrl.sb3.checkpoint import list_checkpoints

    checkpointed = [s.name for s in specs if run_status(runs_root / s.name) == "unfinished"
                    and list_checkpoints(runs_root / s.name)]
    conflicts = _conflicts(checkpointed, resolved, runs_root)
    if conflicts:
        raise ConfigError(f"{len(conflicts)} unfinished run(s) in {str(runs_root)!r} have a "
                          f"checkpoint of a different configuration, e.g. {conflicts[0]}; set "
                          "those keys to the recorded values to resume, use another --out, or "
                          "delete those run directories")


def _resumable(run_dir: Path, planned: dict[str, Any]) -> bool:
    """An unfinished run (no summary, no error) with a checkpoint, recorded with the planned
    configuration."""
    from gsrl.sb3.checkpoint import list_checkpoints

    if run_status(run_dir) != "unfinished" or not list_checkpoints(run_dir):
        return False
    return _recorded_differences(run_dir, planned) == []


def stored_runs(specs: Sequence[RunSpec], resolved: dict[str, dict[str, Any] | None],
                store: RunStorage, skip: Sequence[str]
                ) -> tuple[list[str], list[str], dict[str, str]]:
    """The resume rule on a storage location: which planned runs (not in ``skip``) finished
    there, which can continue from a checkpoint there, and why the others there start afresh.

    :return: ``(finished, resumable, restarted)``: run names, and run name -> reason
    :raises ConfigError: a run finished in storage with a different configuration than planned
    """
    index = store.index()
    finished, resumable, conflicts = [], [], []
    restarted: dict[str, str] = {}
    for spec in specs:
        files, planned = index.get(spec.name), resolved[spec.name]
        if spec.name in skip or files is None or planned is None:
            continue
        status = store.status(files)
        if status not in ("finished", "unfinished"):
            restarted[spec.name] = "failed" if status == "failed" else "no complete checkpoint"
            continue
        recorded = store.recorded_config(spec.name)
        diffs = ["spec.json: missing"] if recorded is None \
            else config_differences(recorded, planned)
        if status == "unfinished":
            if diffs:
                restarted[spec.name] = f"another configuration ({'; '.join(diffs[:3])})"
            else:
                resumable.append(spec.name)
        elif diffs:
            conflicts.append(f"{spec.name} ({'; '.join(diffs[:3])})")
        else:
            finished.append(spec.name)
    if conflicts:
        raise ConfigError(f"{len(conflicts)} finished run(s) in --storage {store.uri!r} ran a "
                          f"different configuration, e.g. {conflicts[0]}; use another "
                          "--storage or delete those run directories there")
    return finished, resumable, restarted


def _spec_record(spec: RunSpec, config: dict[str, Any] | None, error: str) -> dict[str, Any]:
    return {"name": spec.name, "env": spec.env, "algo": spec.algo, "method": spec.method,
            "seed": spec.seed, "steps": spec.steps, "sets": list(spec.sets),
            "config_file": spec.config_file, "config": config, "error": error or None}


def _fmt_steps(value: Any) -> str:
    return "never" if value is None else f"{float(value) / 1000:.3g}k"


def _fmt_rate(value: Any) -> str:
    return "n/a" if value is None else f"{float(value):.2f}"


def done_line(name: str, seconds: float, summary: dict[str, Any]) -> str:
    """The progress line of a finished run. A run that logged no evaluation (its budget was
    below ``eval_freq``) has ``None`` for every success metric in its ``summary.json``: not
    measured, so ``n/a`` (not "never").

    >>> done_line("PointMaze-U__her__0", 3.2, {"evaluations": 0, "final_success": None})
    'done PointMaze-U__her__0 in 3s: final n/a, best n/a, steps to 0.5 n/a (no evaluation)'
    """
    head = f"done {name} in {seconds:.0f}s:"
    if summary.get("evaluations") == 0 or summary.get("final_success") is None:
        return f"{head} final n/a, best n/a, steps to 0.5 n/a (no evaluation)"
    return (f"{head} final {_fmt_rate(summary.get('final_success'))}, best "
            f"{_fmt_rate(summary.get('best_success'))}, steps to 0.5 "
            f"{_fmt_steps(summary.get('steps_to_0.5'))}")


def compare(envs: Sequence[str], algos: Sequence[str], seeds: int | Sequence[int],
            out: str | Path, steps: int | None = None, sets: Sequence[str] = (),
            algo_sets: Sequence[str] = (), config_file: str | Path | None = None,
            backend: str = "local", workers: int | None = None, address: str | None = None,
            title: str = "", console: Console | None = None, storage: str | None = None,
            max_retries: int = DEFAULT_MAX_RETRIES) -> SweepResult:
    """Run (or resume) a sweep and write its tables and plots (see the module docstring).

    :param envs: environment ids
    :param algos: algorithm labels (``gsrl``, ``her``, ``gsrl[NEIGH3]``, ...)
    :param seeds: a number N (seeds ``0 .. N-1``) or explicit seeds
        (:func:`~gsrl.experiments.specs.parse_seeds` reads ``--seeds``)
    :param out: the sweep directory
    :param steps: env steps per run (``None``: the config's default)
    :param sets: ``key=value`` overrides for every run
    :param algo_sets: ``ALGO:key=value`` overrides for one algorithm label or method
    :param config_file: YAML config applied to every run before the overrides
    :param backend: ``local`` (process pool) or ``ray``
    :param workers: parallel runs (default: the number of cores); for Ray, the CPUs of a local
        instance
    :param address: Ray cluster address (``ray`` backend only)
    :param title: heading of ``summary.md``
    :param console: where to print (default: stdout)
    :param storage: ``ray`` backend: a path or URI every node can reach, where the runs
        checkpoint and resume from (:mod:`gsrl.experiments.storage`); ``None``: results come
        back through Ray's object store
    :param max_retries: ``ray`` backend: retries of a task whose worker or node died
    :raises ConfigError: bad sweep arguments, e.g. an unknown algorithm (nothing is run,
        written or deleted)
    """
    con = console or Console(highlight=False, soft_wrap=True)
    if backend not in BACKENDS:
        raise ConfigError(f"--backend {backend!r}: choose one of: {', '.join(BACKENDS)}")
    if address is not None and backend != "ray":
        raise ConfigError("--address is for --backend ray")
    if storage is not None and backend != "ray":
        raise ConfigError("--storage is for --backend ray (the local backend keeps its runs "
                          "in --out)")
    if max_retries < 0:
        raise ConfigError(f"--max-retries {max_retries}: need at least 0")
    n_workers = workers if workers is not None else (os.cpu_count() or 1)
    if n_workers < 1:
        raise ConfigError(f"--workers {n_workers}: need at least 1")
    seed_list = list(range(seeds)) if isinstance(seeds, int) else [int(s) for s in seeds]
    if isinstance(seeds, int) and seeds < 1:
        raise ConfigError(f"--seeds {seeds}: need at least 1")
    if steps is not None and steps < 1:
        raise ConfigError(f"--steps {steps}: need at least 1")
    file = str(config_file) if config_file is not None else None
    if file is not None:
        load_yaml(file)  # a missing or malformed file is a sweep error, not a run error
    parse_set_options(list(sets))  # syntax only; bad keys/values fail the runs
    per_algo = parse_algo_sets(list(algo_sets), list(algos))
    specs = plan_runs(envs, algos, seed_list, steps, sets, per_algo, file)

    root = Path(out).resolve()
    runs_root = root / RUNS_SUBDIR
    resolved: dict[str, dict[str, Any] | None] = {}
    errors: dict[str, str] = {}
    for spec in specs:
        try:
            resolved[spec.name] = resolve_config(spec)
        except ConfigError as exc:
            resolved[spec.name], errors[spec.name] = None, str(exc)

    result = SweepResult(out=root, total=len(specs),
                         skipped=finished_runs(specs, resolved, runs_root))
    if backend == "local":
        check_checkpointed_runs(specs, resolved, runs_root)
    store = open_storage(storage) if storage is not None else None
    from_store: list[str] = []
    resumable_in_store: list[str] = []
    restarted: dict[str, str] = {}
    if store is not None:
        from_store, resumable_in_store, restarted = stored_runs(specs, resolved, store,
                                                                result.skipped)

    root.mkdir(parents=True, exist_ok=True)
    (root / "sweep.json").write_text(json.dumps({
        "title": title, "envs": list(envs), "algos": list(algos), "seeds": seed_list,
        "steps": steps, "sets": list(sets), "algo_sets": list(algo_sets), "config_file": file,
        "backend": backend, "storage": store.uri if store is not None else None,
        "command": " ".join(sys.argv),
        "started": time.strftime("%Y-%m-%d %H:%M:%S")}, indent=2))

    jobs: list[RunJob] = []
    locks: dict[str, RunLock] = {}
    _room_for_locks(len(specs))
    try:
        for spec in specs:
            if spec.name in result.skipped:
                continue
            run_dir = runs_root / spec.name
            try:   # nobody else starts, deletes or trains it while it is prepared here
                locks[spec.name] = acquire_run_lock(run_dir)
            except RunLockedError as exc:
                result.held[spec.name] = f"held by {exc.holder.describe()}"
                continue
            planned = resolved[spec.name]
            if backend == "local" and planned is not None and _resumable(run_dir, planned):
                jobs.append(RunJob(spec.name, str(run_dir), planned, resume=True))
                continue
            if run_dir.exists():
                _clear(run_dir)  # failed, or unfinished without a checkpoint: start afresh
            run_dir.mkdir(parents=True, exist_ok=True)
            error = errors.get(spec.name, "")
            record = json.dumps(_spec_record(spec, resolved[spec.name], error), indent=2)
            (run_dir / "spec.json").write_text(record)
            if store is not None and spec.name in from_store:
                store.collect(spec.name, run_dir)   # finished in storage: copy it, keep it
                result.skipped.append(spec.name)
                continue
            if store is not None and spec.name in resumable_in_store:
                assert planned is not None
                jobs.append(RunJob(spec.name, str(run_dir), planned, resume=True))
                continue
            if store is not None and not error:
                store.remove(spec.name)  # failed or without a usable checkpoint there: afresh
                store.write_text(spec.name, "spec.json", record)
            if error:
                write_error(run_dir, error, "the configuration did not validate; the run was "
                                            "not started")
                result.failed[spec.name] = error
            else:
                config = resolved[spec.name]
                assert config is not None
                jobs.append(RunJob(spec.name, str(run_dir), config))
    except BaseException:
        _release(locks)
        raise

    con.print(f"gsrl compare: {len(specs)} runs ({len(envs)} env(s) x {len(algos)} algo(s) x "
              f"{len(seed_list)} seed(s)) -> {root}")
    if result.skipped:
        con.print(f"  {len(result.skipped)} finished already: kept")
    for name, holder in result.held.items():
        con.print(f"  {name}: {holder}, another process trains it: not run here",
                  markup=False)
    for name, why in restarted.items():
        if name in result.held:
            continue
        con.print(f"  {name}: in {store.uri if store else ''} but {why}: started afresh",
                  markup=False)
    by_label: Counter[tuple[str, str]] = Counter(
        (s.algo, errors[s.name]) for s in specs if s.name in errors)
    for (label, error), count in by_label.items():
        con.print(f"  [bold red]{escape(label)}[/]: {count} run(s) recorded as failed, not "
                  f"started: {escape(str(error))}")
    where = (f"Ray ({address})" if address else f"local Ray, {n_workers} CPUs") \
        if backend == "ray" else f"{min(n_workers, max(len(jobs), 1))} local worker(s)"
    resumed = sum(job.resume for job in jobs)
    con.print(f"  {len(jobs)} to run on {where}" + (f" ({resumed} resumed)" if resumed else "")
              + (f"; logs in {runs_root}/<run>/train.log" if store is None else
                 f", checkpointing to {store.uri} (up to {max_retries} retries of a lost "
                 f"task); logs in {store.uri}/<run>/train.log, copied to {runs_root}/<run>/ "
                 "when a run ends"), markup=False)

    started = time.perf_counter()
    with Progress(TextColumn("[progress.description]{task.description}"), BarColumn(),
                  MofNCompleteColumn(), TextColumn("runs"), TimeElapsedColumn(),
                  console=con, transient=False) as bar:
        task = bar.add_task("sweep", total=len(specs),
                            completed=len(result.skipped) + len(result.failed)
                            + len(result.held))

        def on_done(outcome: RunOutcome) -> None:
            bar.advance(task)
            lock = locks.pop(outcome.name, None)   # Ray: its files are back in run_dir
            if lock is not None:
                lock.release()
            if outcome.status == "held":
                result.held[outcome.name] = outcome.error
                bar.console.print(f"  [bold yellow]HELD[/] {escape(outcome.name)}: "
                                  f"{escape(str(outcome.error))}; not run here")
            elif outcome.status == "finished":
                result.finished.append(outcome.name)
                # run names hold labels such as gsrl[paper]: not rich markup
                bar.console.print(f"  {done_line(outcome.name, outcome.seconds, outcome.summary)}",
                                  markup=False)
            elif outcome.signal is not None:
                result.stopped[outcome.name] = outcome.signal
                bar.console.print(f"  [bold yellow]STOPPED[/] {escape(outcome.name)}: "
                                  f"{escape(str(outcome.error))}")
            else:
                result.failed[outcome.name] = outcome.error
                bar.console.print(f"  [bold red]FAILED[/] {escape(outcome.name)}: "
                                  f"{escape(str(outcome.error))}")

        try:
            if backend == "ray":   # the tasks run elsewhere: the driver keeps the locks
                run_ray(jobs, n_workers, on_done, address=address, storage=store,
                        max_retries=max_retries)
            else:   # the workers take the locks themselves
                _release(locks)
                run_local(jobs, n_workers, on_done)
        finally:
            _release(locks)
    con.print(f"gsrl compare: {len(result.finished)} run(s) finished in "
              f"{time.perf_counter() - started:.0f}s, {len(result.failed)} failed, "
              f"{len(result.stopped)} stopped (checkpointed; re-run to resume), "
              f"{len(result.skipped)} kept" + (f", {len(result.held)} held by another process"
                                               if result.held else ""))
    result.summary_md, result.plots = write_outputs(root, title, con)
    return result


def _clear(run_dir: Path) -> None:
    """Delete what a run directory holds, except its lock file (held by the caller)."""
    for item in run_dir.iterdir():
        if item.name == LOCK_FILE:
            continue
        if item.is_dir() and not item.is_symlink():
            shutil.rmtree(item)
        else:
            item.unlink()


def _room_for_locks(n: int) -> None:
    """Raise this process's open-file limit (up to the hard limit) so that it can hold ``n``
    run locks (one open file each) beside what Ray and the rest keep open."""
    import resource

    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    want = n + 1024
    if soft != resource.RLIM_INFINITY and soft < want:
        top = want if hard == resource.RLIM_INFINITY else min(want, hard)
        try:
            resource.setrlimit(resource.RLIMIT_NOFILE, (max(soft, top), hard))
        except (ValueError, OSError):   # pragma: no cover - the limit stays as it was
            pass


def _release(locks: dict[str, RunLock]) -> None:
    while locks:
        locks.popitem()[1].release()


def write_outputs(root: Path, title: str = "", console: Console | None = None
                  ) -> tuple[Path | None, list[Path]]:
    """``summary.csv``/``summary.md`` and the plots of a sweep directory; a failure here is
    reported, never lost runs.

    :return: the summary.md path and the PNGs (``None`` / partial if something failed)
    """
    from gsrl.plotting import plot_sweep

    con = console or Console(highlight=False, soft_wrap=True)
    md: Path | None = None
    plots: list[Path] = []
    try:
        _, md = write_sweep_summary(root, title=title)
        con.print(f"  summary: {root / 'summary.csv'}, {md}", markup=False)
    except Exception as exc:  # pragma: no cover - reported, the runs are safe
        con.print(f"  [bold red]could not write the summary[/]: {type(exc).__name__}: "
                  f"{escape(str(exc))}")
    try:
        plots = plot_sweep(root)
        con.print(f"  plots: {', '.join(str(p.relative_to(root)) for p in plots)}",
                  markup=False)
    except Exception as exc:  # pragma: no cover - reported, the runs are safe
        con.print(f"  [bold red]could not draw the plots[/]: {type(exc).__name__}: "
                  f"{escape(str(exc))}")
    return md, plots
