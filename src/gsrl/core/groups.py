"""Group division of the boundary and group features (Sec. 3.1 "Exploration Strategy", Fig. 3,
App. C, App. E.3).

At the start of each episode the boundary ``dG`` is split into ``N`` candidate groups
``C_1 .. C_N`` by one of two perspectives, both extending from ``s_last`` (the cell of the final
achieved goal of the previous episode):

- *extending from uncertain nodes* (``"uncertain"``, the paper's main setting UNCERT3):
  ``C_n`` = boundary nodes with uncertainty exactly ``n`` (out-degree ``|A| - n``) for
  ``n = 1 .. N-1``, ``C_N`` = the rest of the boundary. O(|dG|) (App. E.3).
- *extending from neighbour nodes* (``"neighbour"``, NEIGH3): ``C_n`` = boundary nodes exactly
  ``n`` hops from ``s_last`` along out-edges for ``n = 1 .. N-1``, ``C_N`` = the rest of the
  boundary. The BFS stops after ``N-1`` hops: O(d^{N-1}) plus O(|dG|) for the rest (App. E.3).

``s_last`` (the paper's ``C_0``) is appended to every group "to keep all the groups not empty"
(Sec. 3.1 "Attention Strategy"; App. C). **Hop 0 / ``s_last`` on the boundary:** ``s_last`` is
taken out of the partition and only appears as the appended last element of every group, so
the groups are pairwise disjoint apart from ``s_last`` and their union is ``dG ∪ {s_last}``,
whether or not ``s_last`` itself is on the boundary. ``N = 1`` (NOGroup) gives one group: the
whole boundary plus ``s_last``.

Every group is returned as an int64 array: its own boundary nodes sorted ascending, then
``s_last`` last.

**Values contract** (for Eq. 4 and the features): candidates are scored in one batched critic
pass over ``nodes = group_candidates(groups)`` (sorted unique union of all groups), e.g.
``obs, ag = graph.representatives(nodes)``; ``values`` is a float array aligned with ``nodes``.
:func:`group_features` and :func:`best_in_group` look values up with ``np.searchsorted``.
Non-finite values (e.g. ``-inf`` for a node without a representative) are ignored.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np

from gsrl.core.graph import TransitionGraph
from gsrl.core.ranking import Verdict, rank

__all__ = [
    "GROUP_FEATURE_NAMES",
    "N_GROUP_FEATURES",
    "best_in_group",
    "divide_boundary",
    "divide_by_neighbours",
    "divide_by_uncertainty",
    "group_candidates",
    "group_features",
]

#: Column order of :func:`group_features`.
GROUP_FEATURE_NAMES: tuple[str, ...] = (
    "log_size",  # log |C_n| (s_last included, so >= 0)
    "mean_uncertainty",  # mean over C_n of uncertainty / |A|, in [0, 1]
    "max_uncertainty",  # max over C_n of uncertainty / |A|, in [0, 1]
    "max_value",  # max V(s) over C_n (finite values only; 0 if none)
    "mean_value",  # mean V(s) over C_n (finite values only; 0 if none)
    "mean_hops_from_last",  # mean min(hops(s_last -> s), cap) / cap, unreachable = 1
    "mean_hops_from_start",  # mean min(hops(start -> s), cap) / cap, unreachable = 1
    "log_mean_visits",  # log(1 + mean visit count over C_n)
    "group_index",  # n / N for C_n, n = 1 .. N
)
#: Number of columns of :func:`group_features`.
N_GROUP_FEATURES = len(GROUP_FEATURE_NAMES)


def _check(graph: TransitionGraph, n_groups: int, s_last: int) -> tuple[int, int]:
    if isinstance(n_groups, bool) or int(n_groups) != n_groups or int(n_groups) < 1:
        raise ValueError(f"n_groups must be an integer >= 1, got {n_groups!r}")
    s_last = int(s_last)
    if s_last not in graph:
        raise ValueError(f"s_last={s_last} is not a node of the graph")
    return int(n_groups), s_last


def _append_last(parts: list[np.ndarray], s_last: int) -> list[np.ndarray]:
    tail = np.array([s_last], dtype=np.int64)
    return [np.concatenate([p[p != s_last], tail]) for p in parts]


def divide_by_uncertainty(graph: TransitionGraph, n_groups: int, s_last: int) -> list[np.ndarray]:
    """Extending from uncertain nodes (Sec. 3.1, Fig. 3): split ``dG`` by uncertainty.

    ``C_n = {s in dG : uncertainty(s) = n}`` for ``n = 1 .. N-1``; ``C_N`` = the rest of ``dG``
    (uncertainty ``>= N``). ``s_last`` is appended to every group (module docstring).

    :param graph: the transition graph ``G_0^e``.
    :param n_groups: ``N >= 1``.
    :param s_last: cell of the previous episode's final achieved goal (a node of ``graph``).
    :returns: ``N`` int64 arrays, each sorted boundary nodes then ``s_last``.
    :raises ValueError: on a bad ``n_groups`` or an ``s_last`` not in the graph.
    """
    n_groups, s_last = _check(graph, n_groups, s_last)
    boundary = graph.boundary_array()
    unc = graph.uncertainty_array(boundary)
    parts = [boundary[unc == n] for n in range(1, n_groups)]
    parts.append(boundary[unc >= n_groups])
    return _append_last(parts, s_last)


def divide_by_neighbours(graph: TransitionGraph, n_groups: int, s_last: int) -> list[np.ndarray]:
    """Extending from neighbour nodes (Sec. 3.1, Fig. 3): split ``dG`` by hops from ``s_last``.

    ``C_n = N^n(s_last) ∩ dG`` (exactly ``n`` hops along out-edges) for ``n = 1 .. N-1``;
    ``C_N`` = the rest of ``dG`` (``>= N`` hops or unreachable). Hop 0 is ``s_last`` itself,
    which is in every group anyway (module docstring).

    :param graph: the transition graph ``G_0^e``.
    :param n_groups: ``N >= 1``.
    :param s_last: cell of the previous episode's final achieved goal (a node of ``graph``).
    :returns: ``N`` int64 arrays, each sorted boundary nodes then ``s_last``.
    :raises ValueError: on a bad ``n_groups`` or an ``s_last`` not in the graph.
    """
    n_groups, s_last = _check(graph, n_groups, s_last)
    boundary_set = graph.boundary
    levels = graph.bfs_levels(s_last, max_hops=n_groups - 1)
    parts: list[np.ndarray] = []
    near: set[int] = set()
    for n in range(1, n_groups):
        level = levels[n] if n < len(levels) else set()
        members = np.fromiter((c for c in level if c in boundary_set), dtype=np.int64)
        members.sort()
        near.update(members.tolist())
        parts.append(members)
    boundary = graph.boundary_array()
    if near:
        boundary = boundary[~np.isin(boundary, np.fromiter(near, dtype=np.int64))]
    parts.append(boundary)
    return _append_last(parts, s_last)


def divide_boundary(
    graph: TransitionGraph,
    mode: Literal["uncertain", "neighbour"],
    n_groups: int,
    s_last: int,
) -> list[np.ndarray]:
    """Divide the boundary ``dG`` into ``N`` groups (Alg. 1 line 3), see the module docstring.

    :param graph: the transition graph ``G_0^e``.
    :param mode: ``"uncertain"`` (:func:`divide_by_uncertainty`, UNCERTn) or ``"neighbour"``
        (:func:`divide_by_neighbours`, NEIGHn).
    :param n_groups: ``N >= 1``; ``1`` is NOGroup.
    :param s_last: cell of the previous episode's final achieved goal.
    :returns: ``N`` int64 arrays.
    :raises ValueError: on an unknown mode (and see the two functions).
    """
    if mode == "uncertain":
        return divide_by_uncertainty(graph, n_groups, s_last)
    if mode == "neighbour":
        return divide_by_neighbours(graph, n_groups, s_last)
    raise ValueError(f"mode must be 'uncertain' or 'neighbour', got {mode!r}")


def group_candidates(groups: list[np.ndarray]) -> np.ndarray:
    """Sorted unique union of the groups: the nodes to score in one batched critic pass.

    :param groups: output of :func:`divide_boundary`.
    :returns: sorted int64 array; ``values`` for :func:`group_features` align with it.
    """
    if not groups:
        return np.zeros(0, dtype=np.int64)
    return np.unique(np.concatenate(groups).astype(np.int64))


def _positions(nodes: np.ndarray, group: np.ndarray) -> np.ndarray:
    """Where each member of ``group`` sits in the sorted ``nodes``."""
    pos = np.searchsorted(nodes, group)
    if (pos >= nodes.size).any() or (nodes[np.minimum(pos, nodes.size - 1)] != group).any():
        raise ValueError("a group node is missing from nodes (values must cover every group)")
    return pos


def _lookup(nodes: np.ndarray, values: np.ndarray, group: np.ndarray) -> np.ndarray:
    return values[_positions(nodes, group)]


def best_in_group(group: np.ndarray, nodes: np.ndarray, values: np.ndarray,
                  verdicts: Sequence[Verdict] = ()) -> int:
    """Eq. (4): the node of ``group`` with the highest value (or any score aligned the same
    way: beyond the paper, value plus score terms such as ``gsrl.depth``).

    Ties go to the first in group order (boundary nodes before the appended ``s_last``).
    Non-finite values are treated as ``-inf``; if none is finite, ``s_last`` (the group's last
    element) is returned.

    Beyond the paper, ``verdicts`` of candidate filters (aligned with ``nodes``, highest
    priority first) rank the candidates before the score (:func:`gsrl.core.ranking.rank`).

    :param group: one group (int64 array).
    :param nodes: sorted node ids ``values`` is aligned with (:func:`group_candidates`).
    :param values: float values aligned with ``nodes``.
    :param verdicts: the filters' verdicts on ``nodes``; none: Eq. (4) as written.
    :returns: the chosen cell id ``g_e``.
    """
    group = np.asarray(group, dtype=np.int64)
    nodes = np.asarray(nodes, dtype=np.int64)
    pos = _positions(nodes, group)
    v = np.asarray(values, dtype=np.float64)[pos]
    if not np.isfinite(v).any():
        return int(group[-1])
    return int(group[rank(v, [verdict.take(pos) for verdict in verdicts])[0]])


def _mean_capped_hops(group: np.ndarray, hops: dict[int, int], cap: int) -> float:
    h = np.fromiter((hops.get(c, cap) for c in group.tolist()), dtype=np.float64)
    return float(np.minimum(h, cap).mean() / cap)


def group_features(
    groups: list[np.ndarray],
    graph: TransitionGraph,
    values: np.ndarray,
    s_last: int,
    start: int,
    nodes: np.ndarray | None = None,
    hop_cap: int = 64,
    hops_from_last: dict[int, int] | None = None,
    hops_from_start: dict[int, int] | None = None,
) -> np.ndarray:
    """Feature vector ``f_n`` of every group for the attention selector (Eq. 2).

    Columns, in the order of :data:`GROUP_FEATURE_NAMES` (docs/design.md, "How we read the
    paper"), computed over all members of ``C_n`` including the appended ``s_last``:

    0. ``log |C_n|``;
    1.-2. mean and max uncertainty divided by ``|A|``;
    3.-4. max and mean value (finite values only; 0 if none);
    5.-6. mean BFS hops (out-edges) from ``s_last`` and from ``start``, each clipped at
       ``hop_cap`` and divided by it; an unreachable node counts as ``hop_cap`` (so 1.0);
    7. ``log(1 + mean visit count)``;
    8. ``n / N``.

    Cost: O(sum of group sizes) plus one BFS from each of ``s_last`` and ``start`` (pass
    ``hops_from_last`` / ``hops_from_start`` to reuse BFS results).

    :param groups: output of :func:`divide_boundary`, ``N`` groups.
    :param graph: the transition graph the groups came from.
    :param values: float ``V(s)`` aligned with ``nodes`` (module docstring).
    :param s_last: the previous episode's final cell.
    :param start: the episode's start cell (unknown to the graph: all hops count as the cap).
    :param nodes: sorted ids ``values`` is aligned with; default ``group_candidates(groups)``.
    :param hop_cap: hop clip and normaliser, ``>= 1``.
    :param hops_from_last: precomputed ``graph.bfs_hops(s_last, hop_cap)``.
    :param hops_from_start: precomputed ``graph.bfs_hops(start, hop_cap)``.
    :returns: float64 array ``(N, N_GROUP_FEATURES)``.
    """
    if hop_cap < 1:
        raise ValueError(f"hop_cap must be >= 1, got {hop_cap}")
    nodes_a = group_candidates(groups) if nodes is None else np.asarray(nodes, dtype=np.int64)
    values_a = np.asarray(values, dtype=np.float64)
    if values_a.shape != nodes_a.shape:
        raise ValueError(f"values shape {values_a.shape} != nodes shape {nodes_a.shape}")
    if hops_from_last is None:
        hops_from_last = graph.bfs_hops(s_last, hop_cap) if s_last in graph else {}
    if hops_from_start is None:
        hops_from_start = graph.bfs_hops(start, hop_cap) if start in graph else {}
    size_a = float(graph.action_space_size)
    n_total = len(groups)
    feats = np.zeros((n_total, N_GROUP_FEATURES), dtype=np.float64)
    for n, group in enumerate(groups):
        group = np.asarray(group, dtype=np.int64)
        unc = graph.uncertainty_array(group) / size_a
        v = _lookup(nodes_a, values_a, group)
        v = v[np.isfinite(v)]
        feats[n] = (
            np.log(group.size),
            unc.mean(),
            unc.max(),
            v.max() if v.size else 0.0,
            v.mean() if v.size else 0.0,
            _mean_capped_hops(group, hops_from_last, hop_cap),
            _mean_capped_hops(group, hops_from_start, hop_cap),
            np.log1p(graph.visit_counts(group).mean()),
            (n + 1) / n_total,
        )
    return feats
