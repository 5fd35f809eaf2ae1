"""Beyond the paper: a graph-distance curriculum for GSRL's behaviour goals.

The critic's ``V(s_0, g)`` is a poor judge of whether a goal behind a wall can be reached (it
extrapolates by straight-line distance, the trap of the far-goal mazes), but the transition
graph knows: a candidate ``h`` hops from the start cell along recorded transitions was really
reached from there in ``h`` steps between cells. :class:`HopCutoff` is a hop radius ``H``
that follows the agent's success on its own behaviour goals, MEGA's adaptive rule (Pitis et
al. 2020) on hops instead of values, with multiplicative steps so it keeps pace with a graph
that grows by tens of hops:

- after every ``window`` outcomes, success rate ``>= high``: ``H <- ceil(H * factor)``
  (further goals allowed); ``<= low``: ``H <- max(floor, floor(H / factor))``; then the
  outcomes are cleared;
- candidates with ``hops <= H`` count as reachable.

Pure Python; the reach filter (:mod:`gsrl.proposers.parts.reach`) supplies the hop counts
(``TransitionGraph.bfs_hops``).
"""

from __future__ import annotations

import math
from collections import deque

__all__ = ["HopCutoff"]


class HopCutoff:
    """Adaptive hop radius for "reachable" behaviour goals (module docstring).

    :param initial: starting radius ``H`` in hops, ``>= 1``
    :param low: success rate at or below which ``H`` shrinks
    :param high: success rate at or above which ``H`` grows
    :param window: outcomes per adjustment
    :param factor: growth / shrink factor, ``> 1``
    :param floor: smallest radius, ``>= 1``
    """

    def __init__(self, initial: int = 10, low: float = 0.3, high: float = 0.7,
                 window: int = 10, factor: float = 1.5, floor: int = 2):
        if initial < 1 or floor < 1 or factor <= 1 or window < 1 or not 0 <= low <= high <= 1:
            raise ValueError(f"bad HopCutoff settings: initial={initial}, floor={floor}, "
                             f"factor={factor}, window={window}, low={low}, high={high}")
        self.radius = max(int(initial), int(floor))
        self.low, self.high = float(low), float(high)
        self.factor = float(factor)
        self.floor = int(floor)
        self.outcomes: deque[float] = deque(maxlen=int(window))

    def record(self, success: float) -> None:
        """Add one behaviour-goal outcome (1 = reached)."""
        self.outcomes.append(float(success))

    def update(self) -> int:
        """Adjust once a full window of outcomes is in; return the radius ``H``."""
        if len(self.outcomes) == self.outcomes.maxlen:
            rate = sum(self.outcomes) / len(self.outcomes)
            if rate >= self.high:
                self.radius = math.ceil(self.radius * self.factor)
                self.outcomes.clear()
            elif rate <= self.low:
                self.radius = max(self.floor, math.floor(self.radius / self.factor))
                self.outcomes.clear()
        return self.radius
