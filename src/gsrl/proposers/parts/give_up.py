"""``gsrl.give_up``: a goal missed ``k`` episodes in a row is given up until it is reached
(beyond the paper).

Eq. (4) chooses the same highest-value cell every episode while nothing changes its value; a
cell the policy cannot get to is then proposed forever (the trap of the hop curriculum on
PointMaze-M-Far). This filter counts, per cell, the consecutive episodes that pursued it as
their behaviour goal and missed it; a cell missed ``k`` times ranks below every other
candidate until an episode reaches it, which clears its count.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from gsrl.core.ranking import Verdict
from gsrl.proposers.parts.base import Choice, Part

if TYPE_CHECKING:
    from gsrl.config import TrainConfig

__all__ = ["GiveUp"]


class GiveUp(Part):
    """A candidate filter: drop the cells missed ``k`` times in a row (module docstring).

    Logs ``goal/given_up``, how many candidates are given up. State: the miss counts.

    :param k: consecutive misses after which a cell is given up, ``>= 1``
    """

    key = "gsrl.give_up"

    def __init__(self, k: int):
        if k < 1:
            raise ValueError(f"give_up must be >= 1 to give goals up, got {k}")
        self.k = int(k)
        self.misses: dict[int, int] = {}   # goal cell -> consecutive episodes it was missed

    @classmethod
    def from_config(cls, config: TrainConfig) -> GiveUp | None:
        return cls(config.gsrl.give_up) if config.gsrl.give_up > 0 else None

    def verdict(self, choice: Choice) -> Verdict:
        misses, k = self.misses, self.k
        given_up = np.fromiter((misses.get(c, 0) >= k for c in choice.nodes.tolist()),
                               dtype=bool, count=choice.nodes.size)
        choice.stats["goal/given_up"] = float(given_up.sum())
        return Verdict(~given_up)

    def episode_end(self, reached: bool, goal_cell: int | None) -> None:
        if goal_cell is None:
            return
        if reached:
            self.misses.pop(goal_cell, None)
        else:
            self.misses[goal_cell] = self.misses.get(goal_cell, 0) + 1

    def get_state(self) -> dict[str, Any]:
        return {"misses": self.misses}

    def set_state(self, state: dict[str, Any]) -> None:
        self.misses = dict(state["misses"])
