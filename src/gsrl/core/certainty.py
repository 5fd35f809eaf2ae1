"""Beyond the paper: a node's certainty from how often new successors still turn up.

Def. 1 counts the distinct actions taken from ``s`` (discrete actions) or its out-degree
(continuous actions) against ``|A|``; a cell against a wall never reaches ``|A|`` distinct
successors, so it stays on the boundary forever. :class:`GoodTuringCertainty` estimates instead
the chance ``M(s)`` that the next transition from ``s`` finds a successor never seen from ``s``,
by the Good-Turing estimate ``M(s) = n_1(s) / n(s)`` (``n(s)``: transitions from ``s``,
``n_1(s)``: successors seen exactly once; ``M = 1`` before the first), and reports the
uncertainty ``round(|A| * M(s))`` (half up). A node then leaves the boundary once new
successors have become rare (``M < 1 / (2|A|)``), whatever walls cap its out-degree at, and
comes back when one turns up.

Pure Python, O(1) per transition; :class:`~gsrl.core.graph.TransitionGraph` keeps the
certainty and the boundary from what :meth:`GoodTuringCertainty.add` returns.
"""

from __future__ import annotations

__all__ = ["GoodTuringCertainty"]


class GoodTuringCertainty:
    """Good-Turing uncertainty of each node's successors (module docstring).

    Its state is the per-edge transition counts (and, from them, ``n(s)`` and ``n_1(s)``);
    it is checkpointed with the graph that owns it.
    """

    name = "good_turing"

    def __init__(self) -> None:
        self.successors: dict[int, dict[int, int]] = {}  # u -> {v: transitions u -> v}
        self.transitions: dict[int, int] = {}            # u -> n(u)
        self.once: dict[int, int] = {}                   # u -> n_1(u)

    def add(self, u: int, v: int, n: int, size_a: int) -> int:
        """Record ``n`` more transitions ``u -> v``; return the new uncertainty of ``u``,
        ``min(round(|A| * n_1(u) / n(u)), |A|)`` (round half up, in integers).

        :param size_a: ``|A|`` of Def. 1
        """
        succ = self.successors.setdefault(u, {})
        before = succ.get(v, 0)
        after = before + n
        succ[v] = after
        once = self.once.get(u, 0) + int(after == 1) - int(before == 1)
        self.once[u] = once
        total = self.transitions.get(u, 0) + n
        self.transitions[u] = total
        return min((2 * size_a * once + total) // (2 * total), size_a)

    def count(self, u: int, v: int) -> int:
        """Transitions ``u -> v`` recorded so far."""
        return self.successors.get(u, {}).get(v, 0)

    def missing_mass(self, u: int) -> float:
        """``M(u) = n_1(u) / n(u)``, the estimated chance that the next transition from ``u``
        reaches a successor not seen from ``u`` before; 1.0 before the first."""
        n = self.transitions.get(u, 0)
        return 1.0 if n == 0 else self.once[u] / n
