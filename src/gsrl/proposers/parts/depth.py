"""``gsrl.depth``: a goal's score gains its depth on the graph (beyond the paper).

Every candidate's score gains ``w * hops(s_0 -> g)``, its BFS hop count from the episode's
start cell along recorded transitions (0 where none leads there). The critic's ``V(s, g*)``
extrapolates by straight-line distance, so where the target lies behind a wall the cells just
under the wall score best although they are the nearest to the start along the maze; the hop
count is real path length. Values are in the -1-per-step convention, so weight 1 makes one
hop deeper worth one step of value.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from gsrl.proposers.parts.base import Choice, Part

if TYPE_CHECKING:
    from gsrl.config import TrainConfig

__all__ = ["Depth"]


class Depth(Part):
    """A score term: ``score + w * hops(s_0 -> g)`` (module docstring).

    Logs ``goal/depth``, the chosen goal's hops from the start. No state.

    :param weight: ``w``, ``>= 0`` (0: Eq. (4) unchanged)
    """

    key = "gsrl.depth"

    def __init__(self, weight: float):
        if weight < 0:
            raise ValueError(f"depth must be >= 0, got {weight}")
        self.weight = float(weight)

    @classmethod
    def from_config(cls, config: TrainConfig) -> Depth | None:
        return cls(config.gsrl.depth) if config.gsrl.depth > 0 else None

    def score(self, choice: Choice, scores: np.ndarray) -> np.ndarray:
        return scores + self.weight * choice.start_hops(0.0)

    def chosen(self, choice: Choice) -> None:
        assert choice.cell is not None
        choice.stats["goal/depth"] = float(choice.hops_from_start.get(choice.cell, 0))
