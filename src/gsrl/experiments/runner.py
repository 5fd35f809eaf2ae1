"""The worker side of a sweep: run one validated configuration into its run directory.

:func:`run_job` never raises for a failing run: it writes ``error.txt`` (first line: the one-line
error; then the traceback) and returns a ``failed`` :class:`RunOutcome`, so one bad run never
stops the others. Everything the run prints (evaluation lines, warnings) goes to
``RUN_DIR/train.log``. A run whose directory another live process holds
(:mod:`gsrl.run_lock`: another sweep, a ``gsrl train --resume``) is not touched: its outcome is
``held``.

This module imports no torch or SB3 at import time, so a spawned worker can pin its threads
(:func:`init_worker`) before torch starts its thread pools.
"""

from __future__ import annotations

import io
import os
import signal
import tarfile
import tempfile
import threading
import time
import traceback
from collections.abc import Callable
from contextlib import redirect_stderr, redirect_stdout
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from gsrl.config import ConfigError, TrainConfig, apply_overrides
from gsrl.run_lock import LOCK_FILE, RunLockedError, acquire


@dataclass(frozen=True)
class RunJob:
    """One run to execute: its name, directory and fully resolved configuration.

    :param name: ``{env}__{algo}__{seed}``
    :param run_dir: absolute run directory
    :param config: ``TrainConfig.to_dict()`` of the validated configuration
    """

    name: str
    run_dir: str
    config: dict[str, Any]
    resume: bool = False
    """continue the unfinished run in ``run_dir`` from its checkpoint (afresh if unusable)"""


@dataclass
class RunOutcome:
    """What a worker reports back: ``finished``, ``failed`` or ``held`` (another process holds
    the run directory; ``error`` names it), with the run's summary or its one-line error."""

    name: str
    status: str
    seconds: float
    summary: dict[str, Any] = field(default_factory=dict)
    error: str = ""
    signal: int | None = None
    """the SIGINT/SIGTERM that stopped the run, after it wrote a checkpoint (it can resume)"""


def config_from_dict(data: dict[str, Any]) -> TrainConfig:
    """Rebuild a validated :class:`TrainConfig` from its ``to_dict()`` (no variant re-applied:
    the dict already holds every resolved key)."""
    config: TrainConfig = apply_overrides(TrainConfig(), data)
    return config.validate()


def one_line_error(exc: BaseException) -> str:
    """``ConfigError`` messages as they are; other errors as ``Type: message`` (first line)."""
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    if isinstance(exc, ConfigError):
        return text
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def write_error(run_dir: str | Path, message: str, details: str = "") -> Path:
    """Record a failed run: ``run_dir/error.txt`` with the one-line ``message`` first."""
    path = Path(run_dir)
    path.mkdir(parents=True, exist_ok=True)
    out = path / "error.txt"
    out.write_text(message.strip() + "\n" + (f"\n{details.rstrip()}\n" if details else ""))
    return out


def init_worker(threads: int = 1, stop_with_parent: bool = False) -> None:
    """Pin a worker process's CPU threads before torch is used (one per run by default), so
    parallel runs do not oversubscribe the cores.

    :param stop_with_parent: a local pool's worker: when the sweep's driver process dies (a
        ``kill`` of its pid, SIGKILL, a closed terminal), send this worker SIGTERM, so its run
        checkpoints and stops (resumed by re-running the sweep) instead of training on, an
        orphan holding its run's lock
    """
    if stop_with_parent:
        watch_parent(os.getppid())
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ[var] = str(threads)
    import torch

    torch.set_num_threads(threads)
    try:
        torch.set_num_interop_threads(threads)
    except RuntimeError:  # already set in this process
        pass


_ACTIVE: list[str] = []   # the run this process is training (watch_parent waits for it)
_ORPHANED = threading.Event()   # set by watch_parent once the parent is gone: start no run


def watch_parent(parent: int, every: float = 0.5) -> threading.Thread:
    """Start a daemon thread that ends this process once its parent is no longer ``parent``
    (the parent died and the process was re-parented), checking every ``every`` seconds.

    A run in progress is sent SIGTERM first (``train()``'s handler finishes the episode and
    checkpoints), unless it is already stopping (a Ctrl-C reached the whole process group: a
    second signal would stop it before its checkpoint); the process exits once the run has
    ended and released its lock. A pool worker between runs exits at once (its job queue never
    reports the parent's end, since the worker holds both of its pipe ends). From then on
    :func:`run_job` starts no run: a pool worker holds the next job in its queue before the
    current one ends, and without that rule it would train it as an orphan.
    """
    # imported here, not in the thread: an import there races the run's own imports
    from gsrl.run_state import stop_pending

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(every)
        _ORPHANED.set()
        if _ACTIVE and not stop_pending():
            os.kill(os.getpid(), signal.SIGTERM)
        while _ACTIVE:
            time.sleep(0.05)
        os._exit(128 + signal.SIGTERM)

    thread = threading.Thread(target=watch, name="gsrl-parent-watch", daemon=True)
    thread.start()
    return thread


def run_job(job: RunJob, on_checkpoint: Callable[[Path], None] | None = None) -> RunOutcome:
    """Train ``job`` into ``job.run_dir`` (stdout and stderr to ``train.log``); never raises
    for a failing run.

    :param job: the run
    :param on_checkpoint: called with each checkpoint directory once it is written
    :return: its outcome
    """
    if _ORPHANED.is_set():   # the sweep that asked for it is gone: leave it for the re-run
        return RunOutcome(job.name, "held", 0.0, error="not started: its sweep driver is gone")
    path = Path(job.run_dir)
    notices: list[str] = []
    try:   # held while the run trains (train() takes it again: re-entrant)
        lock = acquire(path, notice=notices.append)
    except RunLockedError as exc:
        return RunOutcome(job.name, "held", 0.0, error=f"held by {exc.holder.describe()}")
    _ACTIVE.append(job.name)
    try:
        return _run_locked(job, path, notices, on_checkpoint)
    finally:
        lock.release()
        _ACTIVE.remove(job.name)


def _run_locked(job: RunJob, path: Path, notices: list[str],
                on_checkpoint: Callable[[Path], None] | None) -> RunOutcome:
    start = time.perf_counter()
    with open(path / "train.log", "a", buffering=1) as log:
        for line in notices:
            log.write(f"gsrl: {line}\n")
        try:
            with redirect_stdout(log), redirect_stderr(log):
                from gsrl.train import train

                config = config_from_dict(job.config)
                print(f"gsrl: run {job.name}: {config.algo} on {config.env}, {config.steps} "
                      f"steps, seed {config.seed}", flush=True)
                result = None
                if job.resume:
                    try:
                        result = train(config, path, echo=True, resume=True,
                                       on_checkpoint=on_checkpoint)
                    except ConfigError as exc:   # no usable checkpoint after all
                        print(f"gsrl: cannot resume ({exc}); starting afresh", flush=True)
                if result is None:
                    result = train(config, path, overwrite=True, echo=True,
                                   on_checkpoint=on_checkpoint)
            return RunOutcome(job.name, "finished", time.perf_counter() - start,
                              summary=result.summary)
        except Exception as exc:
            from gsrl.train import RunStopped

            message = one_line_error(exc)
            details = traceback.format_exc()
            code = exc.exit_code if isinstance(exc, RunStopped) else 0
            # SIGINT/SIGTERM after its checkpoint, or a write that failed (disk full): the
            # run is unfinished, not failed, so the sweep resumes it
            if code > 128 or getattr(exc, "resumable", False):
                log.write(f"gsrl: run stopped: {message}\n")
            else:
                log.write(f"gsrl: run failed: {message}\n{details}")
                write_error(path, message, details)
            return RunOutcome(job.name, "failed", time.perf_counter() - start, error=message,
                              signal=code - 128 if code > 128 else None)


def pack_dir(path: Path) -> bytes:
    """A directory's files as ``tar.gz`` bytes (paths relative to it; not its lock file)."""
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w:gz") as tar:
        for item in sorted(path.rglob("*")):
            if item.is_file() and item.relative_to(path).as_posix() != LOCK_FILE:
                tar.add(item, arcname=str(item.relative_to(path)))
    return buffer.getvalue()


def unpack_dir(payload: bytes, path: Path) -> None:
    """Extract :func:`pack_dir` bytes into ``path`` (created; only plain files and dirs)."""
    path.mkdir(parents=True, exist_ok=True)
    with tarfile.open(fileobj=io.BytesIO(payload), mode="r:gz") as tar:
        if hasattr(tarfile, "data_filter"):
            tar.extractall(path, filter="data")
        else:  # pragma: no cover - Python < 3.10.12 / 3.11.4
            tar.extractall(path)  # our own archive: relative paths only


def run_job_packed(job: RunJob) -> tuple[RunOutcome, bytes]:
    """:func:`run_job` in a private temporary directory, returning the run directory's files
    as bytes. Used by the Ray backend so a run on another node (no shared filesystem) still
    lands in the driver's sweep directory."""
    init_worker(int(job.config.get("threads", 1)))
    with tempfile.TemporaryDirectory(prefix="gsrl-run-") as tmp:
        local = Path(tmp) / job.name
        outcome = run_job(replace(job, run_dir=str(local)))
        return outcome, pack_dir(local)
