"""``gsrl.reach=hops``: goal candidates within a hop radius of the start, a curriculum
(beyond the paper).

Candidates more than ``H`` hops from the episode's start cell along the graph rank below every
candidate within ``H``; when none is within, the nearest is chosen, whatever its value. ``H``
follows the agent's success on its own behaviour goals, MEGA's adaptive rule on hops
(:class:`~gsrl.core.curriculum.HopCutoff`). Hops and not the critic: ``V(s_0, g)``
extrapolates through walls as ``V(s, g*)`` does, while the graph's hops are real transitions.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from gsrl.core.curriculum import HopCutoff
from gsrl.core.ranking import Verdict
from gsrl.proposers.parts.base import Choice, Part

if TYPE_CHECKING:
    from gsrl.config import TrainConfig

__all__ = ["HopReach"]


class HopReach(Part):
    """A candidate filter with a curriculum: keep the candidates within ``H`` hops of ``s_0``,
    rank the others by their hops (module docstring).

    Logs ``goal/cutoff`` (``-H``) and ``goal/reachable`` (the share of candidates within it).
    State: the curriculum (radius and recent outcomes).

    :param cutoff: the hop radius and its adaptive rule
    """

    key = "gsrl.reach"

    def __init__(self, cutoff: HopCutoff):
        self.cutoff = cutoff

    @classmethod
    def from_config(cls, config: TrainConfig) -> HopReach | None:
        g, e = config.gsrl, config.mega
        if g.reach != "hops":
            return None
        return cls(HopCutoff(g.reach_hops, e.cutoff_low, e.cutoff_high, e.cutoff_window))

    def verdict(self, choice: Choice) -> Verdict:
        hops = choice.start_hops(np.inf)
        radius = self.cutoff.update()
        reachable = hops <= radius
        choice.stats.update({"goal/cutoff": -float(radius),
                             "goal/reachable": float(reachable.mean())})
        return Verdict(reachable, order=-hops)      # unreachable: the nearest first

    def episode_end(self, reached: bool, goal_cell: int | None) -> None:
        if goal_cell is not None:   # an episode that pursued the target does not count
            self.cutoff.record(float(reached))

    def get_state(self) -> dict[str, Any]:
        return {"cutoff": self.cutoff}

    def set_state(self, state: dict[str, Any]) -> None:
        self.cutoff = state["cutoff"]
