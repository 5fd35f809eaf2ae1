"""``gsrl.certainty=good_turing``: the graph's boundary by Good-Turing certainty (beyond the
paper).

Def. 1's certainty counts distinct actions (discrete) or successors (continuous) against
``|A|``, so a cell against a wall, which never has ``|A|`` successors, stays on the boundary
forever and keeps being a goal candidate (the dead-end trap of the far-goal mazes). This part
gives the graph a :class:`~gsrl.core.certainty.GoodTuringCertainty` instead: a node leaves the
boundary once new successors have become rare. The groups (Sec. 3.1) and their features use
that uncertainty unchanged.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from gsrl.core.certainty import GoodTuringCertainty
from gsrl.proposers.parts.base import Part

if TYPE_CHECKING:
    from gsrl.config import TrainConfig

__all__ = ["GoodTuring"]


class GoodTuring(Part):
    """The graph's certainty estimator (module docstring). Its counts live in the graph and
    are checkpointed with it, so the part itself keeps no state."""

    key = "gsrl.certainty"

    def __init__(self) -> None:
        self.estimator = GoodTuringCertainty()

    @classmethod
    def from_config(cls, config: TrainConfig) -> GoodTuring | None:
        return cls() if config.gsrl.certainty == "good_turing" else None

    def certainty(self) -> GoodTuringCertainty:
        return self.estimator
