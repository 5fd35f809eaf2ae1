"""Where a sweep's runs execute: a local process pool, or Ray tasks (docs/design.md, "The
packages"; docs/experiments.md).

- :func:`run_local`: :class:`concurrent.futures.ProcessPoolExecutor` with the ``spawn`` start
  method (fresh interpreters: no forked torch state), ``workers`` processes, each pinned to one
  torch thread by :func:`~gsrl.experiments.runner.init_worker` and reused for the next run
  (each run seeds everything itself; importing torch and SB3 costs a few seconds per
  process). A worker whose driver dies (its pid killed, the terminal closed) gets SIGTERM: its
  run checkpoints and stops, to be resumed by re-running the sweep, rather than training on
  unseen.
- :func:`run_ray`: one ``ray.remote(num_cpus=1, max_retries=N)`` task per run, collected with
  ``ray.wait``; Ray's scheduler places them (a local ``ray.init()``, or an existing cluster
  with ``address``). Every node needs ``gsrl`` installed (``pip install .[ray]``).

  - Without ``storage``, each task trains in a temporary directory on its node and returns the
    run directory's files, which the driver unpacks into the sweep directory, so no shared
    filesystem is needed. A task retried after its worker died starts its run over.
  - With ``storage`` (:mod:`gsrl.experiments.storage`), each task copies its run to the
    storage location after each checkpoint and at the end, and starts by pulling the run's
    newest checkpoint from there: a task retried after its worker or node died resumes where
    the last checkpoint left it. The driver collects each ended run (all but its checkpoints)
    into the sweep directory.

  Ray retries a task only for a system failure (its worker process or node died:
  ``max_retries``, ``retry_exceptions=False``); a run that raises is recorded as failed, as on
  the local backend.

Both call ``on_done(outcome)`` in the driver as each run ends, in completion order.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gsrl.config import ConfigError
from gsrl.experiments.runner import (
    RunJob,
    RunOutcome,
    init_worker,
    run_job,
    run_job_packed,
    unpack_dir,
    write_error,
)

if TYPE_CHECKING:
    from gsrl.experiments.storage import RunStorage

BACKENDS = ("local", "ray")

OnDone = Callable[[RunOutcome], None]


def _lost(job: RunJob, exc: BaseException, where: str) -> RunOutcome:
    """A run whose worker died or whose task failed outside :func:`run_job`."""
    text = str(exc).strip()
    message = f"{where}: {type(exc).__name__}" + (f": {text.splitlines()[0]}" if text else "")
    write_error(job.run_dir, message)
    return RunOutcome(job.name, "failed", 0.0, error=message)


def run_local(jobs: Sequence[RunJob], workers: int, on_done: OnDone, threads: int = 1) -> None:
    """Run ``jobs`` in a local process pool.

    :param jobs: the runs
    :param workers: parallel processes (e.g. the number of cores)
    :param on_done: called with each outcome as it arrives
    :param threads: torch threads per worker
    """
    if not jobs:
        return
    pool = ProcessPoolExecutor(max_workers=max(1, min(workers, len(jobs))),
                               mp_context=multiprocessing.get_context("spawn"),
                               initializer=partial(init_worker, threads, stop_with_parent=True))
    try:
        futures: dict[Future[RunOutcome], RunJob] = {pool.submit(run_job, job): job
                                                     for job in jobs}
        for future in as_completed(futures):
            job = futures[future]
            try:
                outcome = future.result()
            except Exception as exc:  # the worker process died (BrokenProcessPool, OOM, ...)
                outcome = _lost(job, exc, "worker process lost")
            on_done(outcome)
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def _collect(ray: Any, ref: Any, job: RunJob, storage: RunStorage, retries: str
             ) -> RunOutcome:
    """The outcome of a stored run's task, with its files collected into ``job.run_dir``."""
    try:
        outcome: RunOutcome = ray.get(ref)
    except Exception as exc:  # retries used up, or the task raised (its storage failed)
        outcome = _lost(job, exc, f"ray task failed {retries} (its newest checkpoint stays "
                                  f"in {storage.uri}: run the same command again to resume)")
    if outcome.status == "held":   # another attempt or sweep trains it: nothing to collect
        return outcome
    try:
        storage.collect(job.name, Path(job.run_dir))
    except Exception as exc:
        text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        message = f"could not collect the run from {storage.uri}: {text}"
        write_error(job.run_dir, message)
        return RunOutcome(job.name, "failed", outcome.seconds, error=message)
    if outcome.status == "failed" and not (Path(job.run_dir) / "error.txt").is_file():
        write_error(job.run_dir, outcome.error)
    return outcome


def ray_available() -> bool:
    """Whether ``import ray`` works."""
    try:
        import ray  # noqa: F401
    except ImportError:
        return False
    return True


DEFAULT_MAX_RETRIES = 3
"""Ray retries of a task whose worker or node died (``--max-retries``)."""


def run_ray(jobs: Sequence[RunJob], workers: int | None, on_done: OnDone,
            address: str | None = None, storage: RunStorage | None = None,
            max_retries: int = DEFAULT_MAX_RETRIES) -> None:
    """Run ``jobs`` as Ray tasks (``num_cpus=1`` each; see the module docstring).

    :param jobs: the runs
    :param workers: CPUs of a local Ray instance started here (ignored with ``address``)
    :param on_done: called with each outcome as it arrives
    :param address: an existing cluster (``ray.init(address=...)``, e.g. ``"auto"`` or
        ``"ray://head:10001"``); ``None`` starts a local instance
    :param storage: where the tasks keep their runs (``None``: results travel back through
        Ray's object store)
    :param max_retries: retries of a task whose worker or node died
    :raises ConfigError: Ray is not installed, or the cluster cannot be reached
    """
    if not jobs:
        return
    try:
        import ray
    except ImportError:
        raise ConfigError("the ray backend needs Ray: pip install 'gsrl[ray]' "
                          "(or pip install 'ray>=2.9')") from None
    started = False
    if not ray.is_initialized():
        try:
            if address is not None:
                ray.init(address=address, log_to_driver=False)
            else:
                # "local": a new instance even if another sweep on this machine runs one
                ray.init(address="local", num_cpus=workers, include_dashboard=False,
                         log_to_driver=False)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise ConfigError(f"ray.init(address={address!r}) failed: {first}") from None
        started = True
    refs: dict[Any, RunJob] = {}
    retries = f"after {max_retries} retr{'y' if max_retries == 1 else 'ies'}"
    try:
        # retry_exceptions=False: Ray retries system failures only (the worker or node died)
        decorate = ray.remote(num_cpus=1, max_retries=max_retries, retry_exceptions=False)
        if storage is None:
            packed = decorate(run_job_packed)
            refs = {packed.remote(job): job for job in jobs}
        else:
            from gsrl.experiments.storage import run_job_stored

            stored = decorate(run_job_stored)
            refs = {stored.remote(job, storage.uri): job for job in jobs}
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                job = refs[ref]
                if storage is None:
                    try:
                        outcome, payload = ray.get(ref)
                        unpack_dir(payload, Path(job.run_dir))
                    except Exception as exc:  # the task or its worker died
                        outcome = _lost(job, exc, f"ray task failed {retries}")
                else:
                    outcome = _collect(ray, ref, job, storage, retries)
                on_done(outcome)
    except BaseException:
        for ref in refs:  # interrupted: stop what still runs (finished ones are unaffected)
            ray.cancel(ref, force=True)
        raise
    finally:
        if started:
            ray.shutdown()
