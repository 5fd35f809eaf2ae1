"""``gsrl reproduce NAME``: run one of the paper's experiments (:data:`REPRODUCE`) as a sweep.

Algorithms this version of gsrl does not have (their config does not validate) are left out
with a clear message; the rest of the preset runs. ``--full`` switches to the paper's budgets
(see :mod:`gsrl.experiments.presets`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from rich.console import Console

from gsrl.config import ConfigError, build_config
from gsrl.experiments.backends import DEFAULT_MAX_RETRIES
from gsrl.experiments.presets import REPRODUCE, ReproducePreset
from gsrl.experiments.specs import base_algo
from gsrl.experiments.sweep import SweepResult, compare

DEFAULT_ROOT = Path("runs") / "reproduce"
"""Parent of the default sweep directories (``runs/`` is where ``gsrl train`` writes too)."""


def get_reproduce_preset(name: str) -> ReproducePreset:
    """:raises ConfigError: unknown name (the message lists the presets)"""
    try:
        return REPRODUCE[name]
    except KeyError:
        raise ConfigError(f"unknown experiment {name!r}; choose one of: "
                          f"{', '.join(REPRODUCE)}") from None


def algo_unavailable(method: str, env: str) -> str | None:
    """``None`` if ``method`` builds a valid config for ``env`` in this version, else why not."""
    try:
        build_config(None, [], algo=method, env=env)
    except ConfigError as exc:
        return str(exc)
    return None


def reproduce(name: str, full: bool = False, out: str | Path | None = None,
              backend: str = "local", workers: int | None = None, address: str | None = None,
              seeds: int | Sequence[int] | None = None, steps: int | None = None,
              console: Console | None = None, storage: str | None = None,
              max_retries: int = DEFAULT_MAX_RETRIES, config_file: str | Path | None = None,
              sets: Sequence[str] = ()) -> SweepResult:
    """Run preset ``name`` (resumable like any sweep).

    :param name: a key of :data:`REPRODUCE`
    :param full: the paper's budgets and 10 seeds
    :param out: sweep directory (default ``runs/reproduce/NAME``, ``.../NAME-full``)
    :param backend: ``local`` or ``ray``
    :param workers: parallel runs
    :param address: Ray cluster address
    :param seeds: override the preset's seeds: a number N (seeds ``0 .. N-1``) or explicit
        seeds
    :param steps: override the preset's env steps per run
    :param console: where to print
    :param storage: Ray backend: where runs checkpoint (:func:`gsrl.experiments.sweep.compare`)
    :param max_retries: Ray backend: retries of a task whose worker or node died
    :param config_file: YAML config applied to every run (e.g. ``recipe: paper``)
    :param sets: ``key=value`` overrides for every run, after the preset's own
    :raises ConfigError: unknown preset, or none of its algorithms exists
    """
    con = console or Console(highlight=False, soft_wrap=True)
    preset = get_reproduce_preset(name)
    missing: dict[str, str] = {}
    for label in preset.algos:
        method = base_algo(label)
        if method not in missing:
            reason = algo_unavailable(method, preset.envs[0])
            if reason is not None:
                missing[method] = reason
    labels = [a for a in preset.algos if base_algo(a) not in missing]
    if missing:
        con.print(f"[bold yellow]gsrl reproduce {name}: not available in this version of "
                  f"gsrl, left out[/]: {', '.join(missing)} ({next(iter(missing.values()))})")
    if not labels:
        raise ConfigError(f"reproduce {name}: none of its algorithms ({', '.join(preset.algos)})"
                          " is available")
    algo_sets = [s for s in preset.algo_sets if s.partition(":")[0] in labels]
    all_sets = [*preset.sets, *(preset.full_sets if full else ()), *sets]
    chosen = seeds if seeds is not None else (preset.full_seeds if full else preset.seeds)
    n_seeds = chosen if isinstance(chosen, int) else len(chosen)
    n_steps = steps if steps is not None else (preset.full_steps if full else preset.steps)
    target = Path(out) if out is not None else (
        DEFAULT_ROOT / (f"{preset.out_name}-full" if full else preset.out_name))
    con.print(f"gsrl reproduce {name}: {preset.what}", markup=False)
    shown_steps = "the recipe's" if n_steps is None else n_steps
    budget = f"{n_seeds} seeds x {shown_steps} steps (--full)" if full else preset.budget
    if not full and (seeds is not None or steps is not None):
        budget = (f"{n_seeds} seeds x {shown_steps} steps (overridden; preset: "
                  f"{preset.budget})")
    con.print(f"  budget: {budget}", markup=False)
    for note in preset.notes:
        con.print(f"  note: {note}", markup=False)
    result = compare(preset.envs, labels, chosen, target, steps=n_steps, sets=all_sets,
                     algo_sets=algo_sets, config_file=config_file, backend=backend,
                     workers=workers, address=address,
                     title=f"gsrl reproduce {name}: {preset.what}", console=con,
                     storage=storage, max_retries=max_retries)
    focus = {"asymptote": "the asymptote column of summary.md (Table 1 format: mean ± std)",
             "exploration": "the exploration table of summary.md (graph nodes / edges at "
                            "episodes 10, 50, 100)",
             "summary": "summary.md and plots/learning_curves.png"}[preset.focus]
    con.print(f"gsrl reproduce {name}: see {focus} in {result.out}", markup=False)
    return result
