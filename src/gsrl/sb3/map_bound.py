"""The map's bound on the critic's TD targets (the config key ``value_bound``; beyond the paper).

:class:`MapValueBound` turns a replay batch's next achieved goals and desired goals into the
upper bound :func:`gsrl.core.value_bound.value_upper_bound` puts on ``V(s', g)``, from the hops
between their cells on the transition graph. The hops of every pair of nodes come from one
breadth-first search per node (SciPy's ``csgraph.shortest_path``, unweighted and directed, as
the graph's edges are observed transitions), recomputed when the graph has grown since the last
batch: once per update phase, as the graph grows between episodes. The graph, the discretiser
and the goals stay raw (the input normaliser is applied to what the networks see only).
:class:`~gsrl.sb3.her_update.HERUpdateMixin` clips each TD target to
``r + gamma (1 - d) * bound``.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import shortest_path

from gsrl.core.value_bound import value_upper_bound
from gsrl.proposers.graph_feed import GraphFeed

__all__ = ["MapValueBound"]


class MapValueBound:
    """Upper bounds on ``V(s', g)`` from the hops on the map (module docstring).

    :param feed: the graph feed whose discretiser and graph are read
    :param gamma: the discount
    :param slack: hops of leeway (:func:`~gsrl.core.value_bound.value_upper_bound`)
    :param reward_levels: ``(failure, success)`` rewards of the env
    """

    def __init__(self, feed: GraphFeed, gamma: float, slack: int,
                 reward_levels: tuple[float, float] = (-1.0, 0.0)):
        value_upper_bound(np.zeros(1, dtype=np.int64), gamma, slack, reward_levels)  # validate
        self.feed = feed
        self.gamma = float(gamma)
        self.slack = int(slack)
        self.reward_levels = (float(reward_levels[0]), float(reward_levels[1]))
        self._size: tuple[int, int] | None = None
        self._hops = np.zeros((0, 0), dtype=np.int64)   # rows and columns: the graph's indices

    def hops(self, from_goals: np.ndarray, to_goals: np.ndarray) -> np.ndarray:
        """Graph hops from each ``from_goals`` row's cell to the ``to_goals`` row's, ``-1`` where
        either cell is off the map or the map holds no route.

        :param from_goals: raw goals, ``(n, goal_dim)``
        :param to_goals: raw goals, ``(n, goal_dim)``
        """
        self._refresh()
        phi, graph = self.feed.discretiser, self.feed.graph
        src = graph.index_of(np.asarray(phi(np.asarray(from_goals))), missing=-1)
        dst = graph.index_of(np.asarray(phi(np.asarray(to_goals))), missing=-1)
        out = np.full(len(src), -1, dtype=np.int64)
        known = (src >= 0) & (dst >= 0)
        out[known] = self._hops[src[known], dst[known]]
        return out

    def bounds(self, next_achieved: np.ndarray, desired: np.ndarray) -> np.ndarray:
        """The upper bound on ``V(s', g)`` of each transition of a batch, float32 ``(n,)``.

        :param next_achieved: the batch's raw next achieved goals (``s'``)
        :param desired: the batch's raw desired goals (after HER's relabelling)
        """
        return value_upper_bound(self.hops(next_achieved, desired), self.gamma, self.slack,
                                 self.reward_levels).astype(np.float32)

    def _refresh(self) -> None:
        graph = self.feed.graph
        size = (graph.n_nodes, graph.n_edges)
        if size == self._size:
            return
        n = graph.n_nodes
        edges = graph.edges()
        rows, cols = graph.index_of(edges[:, 0]), graph.index_of(edges[:, 1])
        adjacency = csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
        dist = shortest_path(adjacency, directed=True, unweighted=True) if n else \
            np.zeros((0, 0))
        self._hops = np.where(np.isfinite(dist), dist, -1).astype(np.int64)
        self._size = size
