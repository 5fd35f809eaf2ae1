"""Sweeps and the paper's experiments: ``gsrl compare``, ``gsrl reproduce``.

- :func:`compare`: envs x algorithm labels x seeds, resumable, on a local process pool or Ray;
  writes ``summary.csv``, ``summary.md`` and the plots (:mod:`gsrl.experiments.sweep`);
- :func:`reproduce`: one of the paper's figures or tables as a preset sweep
  (:data:`REPRODUCE` in :mod:`gsrl.experiments.presets`; :mod:`gsrl.experiments.paper`).
"""

from gsrl.experiments.paper import reproduce
from gsrl.experiments.presets import REPRODUCE, ReproducePreset
from gsrl.experiments.specs import RunSpec, base_algo, plan_runs
from gsrl.experiments.sweep import SweepResult, compare, write_outputs

__all__ = ["REPRODUCE", "ReproducePreset", "RunSpec", "SweepResult", "base_algo", "compare",
           "plan_runs", "reproduce", "write_outputs"]
