"""``gsrl.last_candidate=boundary``: ``s_last`` a goal candidate only while on the boundary
(beyond the paper).

The paper appends ``s_last``, the previous episode's final cell, to every group "to keep all
the groups not empty" (Sec. 3.1), so it is always a candidate of Eq. (4); once the policy ends
its episodes at a high-value dead end, that cell is chosen again and again. This filter keeps
``s_last`` in every group (the selector's features and labels are unchanged) but drops it as a
candidate while it is off the boundary; a group with no other member still yields it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from gsrl.core.ranking import Verdict
from gsrl.proposers.parts.base import Choice, Part

if TYPE_CHECKING:
    from gsrl.config import TrainConfig

__all__ = ["LastOnBoundary"]


class LastOnBoundary(Part):
    """A candidate filter: ``s_last`` ranks below every other member of the chosen group while
    it is off the boundary (module docstring). No state."""

    key = "gsrl.last_candidate"

    @classmethod
    def from_config(cls, config: TrainConfig) -> LastOnBoundary | None:
        return cls() if config.gsrl.last_candidate == "boundary" else None

    def verdict(self, choice: Choice) -> Verdict | None:
        if choice.group.size == 1 or choice.graph.in_boundary(choice.s_last):
            return None
        return Verdict(choice.nodes != choice.s_last)
