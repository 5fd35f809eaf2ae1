"""Where a sweep's runs execute: a local process pool, or Ray tasks (DESIGN.md §5).

- :func:`run_local`: :class:`concurrent.futures.ProcessPoolExecutor` with the ``spawn`` start
  method (fresh interpreters: no forked torch state), ``workers`` processes, each pinned to one
  torch thread by :func:`~gsrl.experiments.runner.init_worker` and reused for the next run
  (each run seeds everything itself; importing torch and SB3 costs a few seconds per
  process).
- :func:`run_ray`: one ``ray.remote(num_cpus=1)`` task per run, collected with ``ray.wait``;
  Ray's scheduler places them (a local ``ray.init()``, or an existing cluster with
  ``address``). Each task trains in a temporary directory on its node and returns the run
  directory's files, which the driver unpacks into the sweep directory, so no shared
  filesystem is needed. Every node needs ``gsrl`` installed (``pip install .[ray]``).

Both call ``on_done(outcome)`` in the driver as each run ends, in completion order.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from functools import partial
from pathlib import Path
from typing import Any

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
                               initializer=partial(init_worker, threads))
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


def ray_available() -> bool:
    """Whether ``import ray`` works."""
    try:
        import ray  # noqa: F401
    except ImportError:
        return False
    return True


def run_ray(jobs: Sequence[RunJob], workers: int | None, on_done: OnDone,
            address: str | None = None) -> None:
    """Run ``jobs`` as Ray tasks (``num_cpus=1`` each, no retries: a failed run is recorded).

    :param jobs: the runs
    :param workers: CPUs of a local Ray instance started here (ignored with ``address``)
    :param on_done: called with each outcome as it arrives
    :param address: an existing cluster (``ray.init(address=...)``, e.g. ``"auto"`` or
        ``"ray://head:10001"``); ``None`` starts a local instance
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
                ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise ConfigError(f"ray.init(address={address!r}) failed: {first}") from None
        started = True
    refs: dict[Any, RunJob] = {}
    try:
        task = ray.remote(num_cpus=1, max_retries=0)(run_job_packed)
        refs = {task.remote(job): job for job in jobs}
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                job = refs[ref]
                try:
                    outcome, payload = ray.get(ref)
                    unpack_dir(payload, Path(job.run_dir))
                except Exception as exc:  # the task or its worker died
                    outcome = _lost(job, exc, "ray task failed")
                on_done(outcome)
    except BaseException:
        for ref in refs:  # interrupted: stop what still runs (finished ones are unaffected)
            ray.cancel(ref, force=True)
        raise
    finally:
        if started:
            ray.shutdown()
