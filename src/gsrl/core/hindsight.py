"""Hindsight optimal goal and group label (Def. 2, Fig. 4, Fig. 10, Alg. 1 line 17, Eq. 5).

At the start of episode ``e+1`` the selector's choice for episode ``e`` is supervised in
hindsight (Sec. 3.2 "Goal Learning Strategy"): take the highest-value node of the new graph
``G_0^{e+1}`` as the target, plan the BFS shortest path ``P_{e+1}`` to it from episode ``e``'s
start cell, walk the path backwards and take the first node that was on episode ``e``'s
boundary ``dG_0^e``: that is ``g_e^*``. The label of Eq. (5) is multi-hot over episode ``e``'s
groups: every group containing ``g_e^*``.

We intersect with the boundary snapshot (docs/design.md, "How we read the paper",
following Sec. 3.2 "the intersection state between P_{e+1} and dG^e" and Prop. 2, which shows
``g_e^*`` lies on the boundary); Def. 2's literal "included in G_0^e" is obtained by passing
all of episode ``e``'s nodes as ``boundary_prev``.
"""

from __future__ import annotations

from collections.abc import Iterable, Set

import numpy as np

from gsrl.core.graph import TransitionGraph

__all__ = ["group_label", "highest_value_node", "hindsight_optimal_goal"]


def highest_value_node(nodes: np.ndarray, values: np.ndarray) -> int | None:
    """The target of Def. 2: the node with the highest value (first on ties).

    :param nodes: node ids.
    :param values: float values aligned with ``nodes``; non-finite values are ignored.
    :returns: the node id, or ``None`` if no value is finite.
    """
    v = np.asarray(values, dtype=np.float64)
    nodes = np.asarray(nodes, dtype=np.int64)
    if v.shape != nodes.shape:
        raise ValueError(f"values shape {v.shape} != nodes shape {nodes.shape}")
    finite = np.isfinite(v)
    if not finite.any():
        return None
    return int(nodes[np.argmax(np.where(finite, v, -np.inf))])


def hindsight_optimal_goal(
    graph_next: TransitionGraph,
    start: int,
    target: int,
    boundary_prev: Set[int] | Iterable[int] | np.ndarray,
) -> int | None:
    """``g_e^*`` of Def. 2 (Fig. 4): last node of ``P_{e+1}`` on episode ``e``'s boundary.

    Worked example (Fig. 4 / Fig. 10): on ``G_0^{e+1}`` the highest-value node is ``s9`` and
    ``P_{e+1} = <s0, s1, s3, s6, s9>``; walking it backwards, ``s9`` was not in ``G_0^e`` and
    ``s6`` was on ``dG_0^e``, so ``g_e^* = s6``.

    :param graph_next: ``G_0^{e+1}``, the graph after episode ``e`` (the current graph).
    :param start: episode ``e``'s start cell.
    :param target: the highest-value node of ``graph_next`` (:func:`highest_value_node`).
    :param boundary_prev: snapshot of ``dG_0^e`` taken when episode ``e``'s groups were made
        (``graph.boundary_array()`` then; not the live ``graph.boundary`` view, which has moved
        on to ``dG_0^{e+1}``).
    :returns: ``g_e^*``, or ``None`` if ``target`` is unreachable from ``start`` or no node
        of the path was on ``boundary_prev`` (then skip the label).
    """
    path = graph_next.shortest_path(start, target)
    if path is None:
        return None
    if isinstance(boundary_prev, np.ndarray):
        snapshot: Set[int] = set(boundary_prev.astype(np.int64).ravel().tolist())
    elif isinstance(boundary_prev, Set):
        snapshot = boundary_prev
    else:
        snapshot = {int(c) for c in boundary_prev}
    for node in reversed(path):
        if node in snapshot:
            return node
    return None


def group_label(groups: list[np.ndarray], g_star: int) -> np.ndarray:
    """Multi-hot label ``y`` of Eq. (5): ``y_n = 1`` iff ``g_star`` is in ``C_n``.

    ``s_last`` is in every group, so ``g_star = s_last`` gives all ones. A ``g_star`` in no
    group gives all zeros (cannot happen when the groups and the boundary snapshot come from
    the same episode start).

    :param groups: episode ``e``'s groups.
    :param g_star: the hindsight optimal goal.
    :returns: float32 array ``(N,)``.
    """
    g_star = int(g_star)
    return np.array([float(np.any(np.asarray(c) == g_star)) for c in groups], dtype=np.float32)
