"""GSRL's mechanisms beyond the paper, one part per mechanism, registered in :data:`PARTS`.

The paper's goal choice (Alg. 1 lines 3-4: groups, selector, Eq. (4)'s highest value in the
chosen group) is :class:`~gsrl.proposers.gsrl.GSRLProposer`; each mechanism the default GSRL
adds is one :class:`~gsrl.proposers.parts.base.Part` in its own module, with its own hooks and
state (``base.py`` lists the hooks). :func:`build_parts` builds, in the order of
:data:`PARTS`, the parts a configuration switches on. The order is meaningful: the filters'
verdicts rank the candidates in it (the first filter's verdict first), and the training-env
wrappers are stacked in it (the first innermost).

Adding a mechanism: its module here, its test (``tests/parts/``), its line in :data:`PARTS`,
its key in ``GSRLConfig`` and its line in ``docs/implementation_details.md``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

from gsrl.config import ConfigError
from gsrl.proposers.parts.base import Choice, Part
from gsrl.proposers.parts.certainty import GoodTuring
from gsrl.proposers.parts.depth import Depth
from gsrl.proposers.parts.eval_waypoints import EvalWaypoints
from gsrl.proposers.parts.give_up import GiveUp
from gsrl.proposers.parts.go_explore import GoExplore
from gsrl.proposers.parts.last_candidate import LastOnBoundary
from gsrl.proposers.parts.reach import HopReach
from gsrl.proposers.parts.stuck_explore import StuckExplore
from gsrl.proposers.parts.target_share import TargetShare
from gsrl.proposers.parts.waypoints import Waypoints

if TYPE_CHECKING:
    import gymnasium as gym

    from gsrl.config import TrainConfig
    from gsrl.core.certainty import GoodTuringCertainty
    from gsrl.proposers.graph_feed import GraphFeed

__all__ = ["PARTS", "Choice", "Part", "build_parts", "graph_certainty", "parts_eval_wrapper"]

PARTS: tuple[type[Part], ...] = (
    GoodTuring,      # gsrl.certainty=good_turing: the graph's boundary
    LastOnBoundary,  # gsrl.last_candidate=boundary: filter (first: s_last below all others)
    GiveUp,          # gsrl.give_up: filter, goals missed k times in a row
    HopReach,        # gsrl.reach=hops: filter, a hop-radius curriculum
    Depth,           # gsrl.depth: score term, hops from the start
    TargetShare,     # gsrl.target_share: the real target itself on a share of episodes
    Waypoints,       # gsrl.waypoint_hops: training-env wrapper, waypoints along the graph
    GoExplore,       # gsrl.go_explore: training-env wrapper, random actions once reached
    StuckExplore,    # gsrl.stuck_explore: random actions once goals keep failing
    EvalWaypoints,   # gsrl.eval_waypoints: evaluation-env wrapper, test-time planning
)
"""Every part, in the order the goal choice and the env stack use them (module docstring)."""


def build_parts(config: TrainConfig) -> list[Part]:
    """The parts ``config`` switches on, in the order of :data:`PARTS`.

    :raises ConfigError: a part refuses its settings (one line naming its key)
    """
    parts: list[Part] = []
    for cls in PARTS:
        try:
            part = cls.from_config(config)
        except ValueError as exc:
            raise ConfigError(f"{cls.key}: {exc}") from None
        if part is not None:
            parts.append(part)
    return parts


def graph_certainty(parts: Sequence[Part]) -> GoodTuringCertainty | None:
    """The graph's certainty estimator among ``parts`` (``None``: Def. 1's)."""
    return next((c for c in (p.certainty() for p in parts) if c is not None), None)


def parts_eval_wrapper(parts: Sequence[Part], feed: GraphFeed
                 ) -> Callable[[gym.Env], gym.Env] | None:
    """Wraps an evaluation env in the test-time planning of ``parts`` on ``feed``'s graph
    (``None``: no part plans at test time)."""
    planning = [p for p in parts if p.plans_at_test_time]
    if not planning:
        return None

    def wrap(env: gym.Env) -> gym.Env:
        for part in planning:
            env = part.wrap_eval(env, feed)
        return env

    return wrap
