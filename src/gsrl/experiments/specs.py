"""What a sweep runs: algorithm labels, per-label overrides, and one :class:`RunSpec` per
(env, algo label, seed).

**Algorithm labels.** An entry of ``--algos`` is a label ``NAME`` or ``NAME[TAG]``: ``NAME`` is
the method (the config's ``algo``), ``TAG`` only names a variant so its runs get their own
directories, rows and curves, e.g. ``gsrl[NEIGH3]``. What a variant changes comes from
``--set-algo LABEL:key=value`` (or, for every label of a method, ``--set-algo NAME:key=value``)::

    --algos gsrl,gsrl[NEIGH3] --set-algo gsrl[NEIGH3]:gsrl.variant=NEIGH3

A ``gsrl`` tag that names a ``gsrl.variant`` (``gsrl[paper]``, ``gsrl[NEIGH3]``, ...) sets that
variant by itself, so ``--algos gsrl,gsrl[paper]`` runs today's GSRL beside the paper's.

Overrides of one run apply in this order (later wins): ``threads=1`` (the sweep's default:
one torch thread per worker), the global ``--set`` items, ``--set-algo NAME:...``,
``gsrl.variant=TAG`` (a ``gsrl`` tag naming a variant), ``--set-algo NAME[TAG]:...``;
``progress_bar=false`` always comes last.
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field

from gsrl.config import ALGOS, MAX_SEED, VARIANT_METHOD, VARIANTS, ConfigError

_LABEL = re.compile(r"^(?P<name>[A-Za-z0-9_-]+)(?:\[(?P<tag>[A-Za-z0-9_.=+-]+)\])?$")

MAX_SWEEP_SEEDS = 10_000
"""Most seeds one ``--seeds`` may give (far more runs than a sweep finishes; a larger count or
range is a typo, not a plan, and its list of runs would fill the memory)."""

SWEEP_DEFAULT_SETS = ("threads=1",)
"""Applied before the user's overrides: one torch thread per run (runs share the cores)."""

SWEEP_FINAL_SETS = ("progress_bar=false",)
"""Applied after the user's overrides: workers write logs, not progress bars."""


def split_list(text: str) -> list[str]:
    """Split a comma-separated option value, ignoring commas inside ``[...]`` and blanks.

    >>> split_list("gsrl, her,gsrl[NEIGH3]")
    ['gsrl', 'her', 'gsrl[NEIGH3]']
    """
    items, depth, current = [], 0, ""
    for ch in text:
        depth += (ch == "[") - (ch == "]")
        if ch == "," and depth == 0:
            items.append(current)
            current = ""
        else:
            current += ch
    items.append(current)
    return [item.strip() for item in items if item.strip()]


def parse_seeds(text: str) -> list[int]:
    """The seeds of ``--seeds``: a count N (seeds ``0 .. N-1``), a comma-separated list, or an
    inclusive range ``A-B``; list items may be ranges. One seed S alone is ``S-S`` (or ``S,``).

    >>> parse_seeds("3"), parse_seeds("10,11,12"), parse_seeds("0-4"), parse_seeds("0-1,7")
    ([0, 1, 2], [10, 11, 12], [0, 1, 2, 3, 4], [0, 1, 7])
    >>> parse_seeds("7,")
    [7]

    :raises ConfigError: anything else (one line naming the value), a count below 1, a
        reversed range, a seed given twice or above :data:`gsrl.config.MAX_SEED`, more than
        :data:`MAX_SWEEP_SEEDS` seeds
    """
    number = re.compile(r"[0-9]+")
    usage = (f"--seeds {text!r}: expected a count (5), a list (10,11,12) or a range (0-4) of "
             "seeds")
    items = [item.strip() for item in text.split(",") if item.strip()]
    if "," not in text and number.fullmatch(text.strip()):   # a count
        if int(text) < 1:
            raise ConfigError(f"--seeds {text!r}: need at least 1 seed")
        items = [f"0-{int(text) - 1}"]
    if not items:
        raise ConfigError(usage)
    seeds: list[int] = []
    for item in items:
        low, dash, high = (part.strip() for part in item.partition("-"))
        if not number.fullmatch(low) or (dash and not number.fullmatch(high)):
            raise ConfigError(usage)
        first, last = int(low), int(high) if dash else int(low)
        if last < first:
            raise ConfigError(f"--seeds {text!r}: the range {item!r} runs backwards")
        if last > MAX_SEED:
            raise ConfigError(f"--seeds {text!r}: seeds go up to {MAX_SEED}")
        if len(seeds) + last - first + 1 > MAX_SWEEP_SEEDS:
            raise ConfigError(f"--seeds {text!r}: more than {MAX_SWEEP_SEEDS} seeds")
        seeds.extend(range(first, last + 1))
    twice = [seed for seed, n in Counter(seeds).items() if n > 1]
    if twice:
        raise ConfigError(f"--seeds {text!r}: seed {twice[0]} given twice")
    return seeds


def check_methods(labels: Sequence[str]) -> None:
    """Refuse algorithm labels whose method gsrl does not have, before a sweep writes anything.

    :raises ConfigError: a label that is not ``NAME`` or ``NAME[TAG]``, or whose ``NAME`` is not
        one of :data:`gsrl.config.ALGOS` (the first such label, with the choices)
    """
    for label in labels:
        method = base_algo(label)
        if method not in ALGOS:
            raise ConfigError(f"--algos {label!r}: unknown algorithm {method!r}; choose one "
                              f"of: {', '.join(ALGOS)} (a label is NAME or NAME[TAG])")


def base_algo(label: str) -> str:
    """The method of an algorithm label: ``"gsrl[NEIGH3]"`` -> ``"gsrl"``.

    :raises ConfigError: not ``NAME`` or ``NAME[TAG]`` (letters, digits, ``_-``; the tag may
        also hold ``.=+``)
    """
    match = _LABEL.match(label)
    if match is None:
        raise ConfigError(f"algorithm label {label!r} is not NAME or NAME[TAG] (e.g. gsrl, "
                          "gsrl[NEIGH3]; letters, digits, _ and -)")
    return match.group("name")


def label_variant(label: str) -> tuple[str, ...]:
    """The GSRL keys a ``gsrl[TAG]`` label names: ``TAG`` a variant
    (:data:`gsrl.config.VARIANTS`) gives ``gsrl.variant=TAG``; ``METHOD+VARIANT`` (``paper`` or
    ``default``, then a variant) gives ``gsrl.method=METHOD`` and ``gsrl.variant=VARIANT``, so
    ``gsrl[paper+NEIGH3]`` is the paper's algorithm with NEIGH3's groups. Any other label gives
    ``()`` (its keys come from ``--set-algo``).

    >>> label_variant("gsrl[paper]"), label_variant("gsrl[fast]"), label_variant("her[paper]")
    (('gsrl.variant=paper',), (), ())
    >>> label_variant("gsrl[paper+NEIGH3]")
    ('gsrl.method=paper', 'gsrl.variant=NEIGH3')
    """
    match = _LABEL.match(label)
    if match is None or match.group("name") != "gsrl" or match.group("tag") is None:
        return ()
    tag = match.group("tag")
    if tag in VARIANTS:
        return (f"gsrl.variant={tag}",)
    method, plus, variant = tag.partition("+")
    if plus and method in ("paper", "default") and variant in VARIANTS \
            and variant not in VARIANT_METHOD:
        return (f"gsrl.method={method}", f"gsrl.variant={variant}")
    return ()


def parse_algo_sets(items: Sequence[str], labels: Sequence[str]) -> dict[str, list[str]]:
    """``["gsrl[NEIGH3]:gsrl.variant=NEIGH3", "her:gamma=0.95"]`` -> ``{label or name: [k=v]}``.

    :param items: ``--set-algo`` values, ``ALGO:key=value``
    :param labels: the sweep's algorithm labels; ``ALGO`` must be one of them or the method of
        one of them
    :raises ConfigError: an item without ``:`` or ``=``, or an ``ALGO`` the sweep does not run
    """
    known = set(labels) | {base_algo(label) for label in labels}
    out: dict[str, list[str]] = {}
    for item in items:
        algo, sep, assignment = item.partition(":")
        algo = algo.strip()
        if not sep or not algo or "=" not in assignment:
            raise ConfigError(f"--set-algo {item!r}: expected ALGO:key=value "
                              "(e.g. gsrl[NEIGH3]:gsrl.variant=NEIGH3)")
        if algo not in known:
            raise ConfigError(f"--set-algo {item!r}: {algo!r} is not in --algos "
                              f"({', '.join(labels)})")
        out.setdefault(algo, []).append(assignment.strip())
    return out


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep, before validation.

    :param env: environment id
    :param algo: algorithm label (``NAME`` or ``NAME[TAG]``)
    :param seed: random seed
    :param steps: env steps (``None``: the config's default)
    :param sets: every ``key=value`` override of this run, in the order they apply
    :param config_file: optional YAML file applied before the overrides
    """

    env: str
    algo: str
    seed: int
    steps: int | None
    sets: tuple[str, ...] = field(default_factory=tuple)
    config_file: str | None = None

    @property
    def name(self) -> str:
        """The run directory name ``{env}__{algo}__{seed}``."""
        return f"{self.env}__{self.algo}__{self.seed}"

    @property
    def method(self) -> str:
        """The config's ``algo``: the label without its ``[TAG]``."""
        return base_algo(self.algo)


def plan_runs(envs: Sequence[str], algos: Sequence[str], seeds: Sequence[int],
              steps: int | None = None, sets: Sequence[str] = (),
              algo_sets: dict[str, list[str]] | None = None,
              config_file: str | None = None) -> list[RunSpec]:
    """Every (env, algo label, seed) of a sweep, env-major, then algo, then seed.

    :param envs: environment ids
    :param algos: algorithm labels
    :param seeds: seeds
    :param steps: env steps per run
    :param sets: global ``key=value`` overrides
    :param algo_sets: per-method or per-label overrides (:func:`parse_algo_sets`)
    :param config_file: optional YAML file
    :raises ConfigError: a bad label, an unknown method (:func:`check_methods`), or a
        duplicate env, label or seed
    """
    for what, values in (("--envs", envs), ("--algos", algos), ("--seeds", seeds)):
        if not values:
            raise ConfigError(f"{what}: give at least one")
        dup = sorted({str(v) for v, n in Counter(values).items() if n > 1})
        if dup:
            raise ConfigError(f"{what}: {', '.join(dup)} given twice")
    check_methods(algos)
    per_algo = algo_sets or {}
    specs = []
    for env in envs:
        for label in algos:
            method = base_algo(label)
            run_sets = (*SWEEP_DEFAULT_SETS, *sets, *per_algo.get(method, []),
                        *label_variant(label),
                        *(per_algo.get(label, []) if label != method else []),
                        *SWEEP_FINAL_SETS)
            for seed in seeds:
                specs.append(RunSpec(env, label, int(seed), steps, tuple(run_sets), config_file))
    return specs
