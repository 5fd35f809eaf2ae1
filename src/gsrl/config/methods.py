"""GSRL's versions and the paper's ablations, as data.

Two axes that used to share one key:

- the **method** (``gsrl.method``): ``default``, the paper's algorithm plus the mechanisms beyond
  the paper that the far-goal mazes needed (:data:`METHODS`, docs/implementation_details.md),
  or ``paper``, Sec. 3 as written (every mechanism beyond the paper off);
- the paper's **ablation settings** (Sec. 4, Fig. 6(g)-(h), Table 1): plain keys
  (``gsrl.n_groups``, ``gsrl.group_mode``, ``gsrl.bins``, ``gsrl.related_fraction``), named
  by :data:`VARIANTS` (``gsrl.variant=NEIGH3`` sets ``group_mode=neighbour, n_groups=3``), so
  a sweep label ``gsrl[NEIGH3]`` runs NEIGH3 on whichever method it is given.

A GSRL key left empty takes, in this order, the variant's value, the method's, then
:data:`GSRL_DEFAULTS` (:func:`gsrl.resolve.resolve_config`). ``gsrl.variant=paper`` and
``deep`` are kept as names of the two methods.
"""

from __future__ import annotations

from typing import Any

from gsrl.config.schema import ConfigError

ALGOS = ("her", "gsrl", "cher", "goalgan", "map", "mega")
BACKBONES = ("auto", "ddpg", "td3", "sac", "dqn")

VARIANTS: dict[str, dict[str, Any]] = {
    "NOGroup": {"n_groups": 1},
    "UNCERT2": {"group_mode": "uncertain", "n_groups": 2},
    "UNCERT3": {"group_mode": "uncertain", "n_groups": 3},
    "UNCERT4": {"group_mode": "uncertain", "n_groups": 4},
    "NEIGH3": {"group_mode": "neighbour", "n_groups": 3},
    "DISCRETE10": {"bins": 10},
    "DISCRETE20": {"bins": 20},
    "DISCRETE30": {"bins": 30},
    "ALL": {"related_fraction": 0.0},
    "RELATED": {"related_fraction": 1.0},
    # the two methods by name (a variant naming a method sets the method when it is not given)
    "paper": {},
    "deep": {},
}
"""The paper's ablation settings by name (Sec. 4): each sets plain GSRL keys."""

VARIANT_METHOD = {"paper": "paper", "deep": "default"}
"""Variants that name a method."""

METHODS: dict[str, dict[str, Any]] = {
    # the default: the route to the goal along the graph (waypoints on exploration episodes,
    # the real target on half the episodes once reached, test-time planning on the graph that
    # drops a waypoint not reached in 25 steps), goals scored by their depth on the graph,
    # and the frontier fixes (Good-Turing certainty, s_last only on the boundary, go-explore,
    # uniform replay); each measured in docs/implementation_details.md
    "default": {"related_fraction": 0.0, "certainty": "good_turing",
                "last_candidate": "boundary", "go_explore": 0.1, "reach": "none",
                "target_share": 0.5, "give_up": 3, "depth": 1.0, "waypoint_hops": 8,
                "waypoints_to_target": False, "eval_waypoints": True,
                "eval_waypoint_patience": 25, "stuck_explore": 0, "target_route": False,
                "target_share_unmapped": 0.0},
    # the paper's algorithm (Sec. 3 as docs/design.md reads it): every beyond-the-paper key off
    "paper": {"group_mode": "uncertain", "n_groups": 3, "related_fraction": 1.0,
              "certainty": "degree", "last_candidate": "always", "go_explore": 0.0,
              "reach": "none", "target_share": 0.0, "give_up": 0, "depth": 0.0,
              "waypoint_hops": 0, "waypoints_to_target": True, "eval_waypoints": False,
              "eval_waypoint_patience": 0, "stuck_explore": 0, "target_route": False,
              "target_share_unmapped": 0.0},
}
"""The keys each version of GSRL sets (``gsrl.method``)."""

GSRL_DEFAULTS: dict[str, Any] = {
    "bins": 20, "group_mode": "uncertain", "n_groups": 3, **METHODS["default"]}
"""The value of every GSRL key a method or variant may set, where neither sets it: the
default method on UNCERT3 with K = 20 (F.3)."""

EVAL_PLANNER_KEYS: dict[str, str] = {
    "eval_waypoint_hops": "waypoint_hops",
    "eval_route_clearance": "route_clearance",
    "eval_route_clearance_radius": "route_clearance_radius",
    "eval_waypoint_reach": "waypoint_reach",
}
"""The test-time planner's keys (``gsrl.eval_waypoints``), each with the training key whose
value it takes where nothing sets it: the planner then plans as the training waypoints do."""

_LAST = "a34b189"   # the last commit with the removed keys and variants
_DEV = "docs/results/archive/mechanisms_dev_2seeds"
_INSTEAD = "the default ranks goals by gsrl.depth and drops missed ones with gsrl.give_up"
REMOVED_KEYS: dict[str, tuple[Any, str]] = {
    "gsrl.novelty": (0.0, f"no measured gain, {_DEV}; {_INSTEAD}"),
    "gsrl.explored_quantile": (1.0, f"no measured gain, never in a default; {_INSTEAD}"),
}
"""Keys gsrl no longer has: ``key -> (its old off value, why it went and what to use)``; the
last commit with them is a34b189."""

REMOVED_VALUES: dict[tuple[str, Any], str] = {
    ("gsrl.reach", "value"): f"no measured gain, {_DEV}; use gsrl.reach=hops, or --algo mega "
                             "for MEGA's own value cutoff",
    ("gsrl.variant", "route"): f"superseded by gsrl.method=default; commit {_LAST} has it",
    ("gsrl.variant", "waypoints"): f"superseded by gsrl.method=default; commit {_LAST} has it",
    ("gsrl.variant", "frontier"): f"superseded by gsrl.method=default; commit {_LAST} has it",
}
"""Values gsrl no longer takes: ``(key, value) -> why, and what to use``."""


def removed_key(name: str, value: Any) -> bool:
    """``True`` if ``name`` is a removed key given at its old off value (it is then ignored,
    so run directories written when it existed still load).

    :raises ConfigError: a removed key set to anything else (one line: why, and the commit
        that last had it)
    """
    if name not in REMOVED_KEYS:
        return False
    off, why = REMOVED_KEYS[name]
    try:
        is_off = value is None or float(value) == off
    except (TypeError, ValueError):
        is_off = False
    if is_off:
        return True
    raise ConfigError(f"{name} was removed ({why})")


def check_removed_value(name: str, value: Any) -> None:
    """:raises ConfigError: ``value`` of ``name`` was removed (one line: why, and the commit)"""
    why = REMOVED_VALUES.get((name, value)) if isinstance(value, str) else None
    if why is not None:
        raise ConfigError(f"{name}={value} was removed ({why})")
