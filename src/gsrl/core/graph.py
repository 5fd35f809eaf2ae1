"""The dynamic state-transition graph of GSRL (Sec. 3.1, Alg. 1 line 11, Def. 1, App. A).

A directed graph over integer cell ids (``phi(ag)``, see :mod:`gsrl.core.discretiser`), grown
one stored transition at a time. Everything the exploration strategy needs per episode is kept
up to date incrementally, so adding a transition is O(1) amortised:

- out- and in-neighbour sets (self-loops included, as in the paper's logs);
- certainty ``cert(s)`` (Def. 1): the number of distinct actions taken from ``s`` (discrete
  actions, exact) or the out-degree of ``s`` (continuous actions, the paper's approximation);
  or, beyond the paper (``certainty="good_turing"``), ``|A|`` times one minus the Good-Turing
  estimate of the chance that the next transition from ``s`` finds a successor never seen
  (:class:`~gsrl.core.certainty.GoodTuringCertainty`), which a cell against a wall can also
  reach;
- the boundary ``dG`` (App. A, Fig. 7): nodes with uncertainty ``|A| - cert(s) > 0``;
- a visit count per node;
- a representative per node: the latest full observation whose achieved goal fell in the cell,
  and that achieved goal (the goal vector a proposer hands out, so every goal was really
  achieved: App. E.2 "Reachability"), in growable numpy arrays indexed by a dense node index so
  candidates can be scored in one batched critic pass;
- the episodes that touched each node (an :class:`~gsrl.core.episode_index.EpisodeIndex`,
  for related experience replay, Eq. 7).

Nodes and edges are never removed: the graph is the map of everything explored so far (Fig. 2),
even after the transitions that built it leave the replay buffer. Only the episode index
forgets.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Set
from typing import Any, Literal

import numpy as np

from gsrl.core.certainty import GoodTuringCertainty
from gsrl.core.episode_index import EpisodeIndex

__all__ = ["TransitionGraph"]

_EMPTY = np.zeros(0, dtype=np.int64)
_INITIAL_CAPACITY = 64


class _SetView(Set[int]):
    """Read-only live view of a set (O(1) membership, no copy)."""

    __slots__ = ("_s",)

    def __init__(self, s: set[int]) -> None:
        self._s = s

    def __contains__(self, x: object) -> bool:
        return x in self._s

    def __iter__(self) -> Iterator[int]:
        return iter(self._s)

    def __len__(self) -> int:
        return len(self._s)

    def __repr__(self) -> str:
        return f"SetView({sorted(self._s)})"


class TransitionGraph:
    """Directed state-transition graph ``G = <V, E>`` with certainty and boundary (Sec. 3.1).

    ``|A|`` of Def. 1 is ``n_actions`` in discrete mode and ``max_degree`` in continuous mode
    (see :meth:`gsrl.core.discretiser.UniformDiscretiser.max_degree`). Uncertainty is
    ``max(|A| - cert(s), 0)``; the boundary is every node with uncertainty > 0 (App. A). A new
    node has certainty 0 and so starts on the boundary; it leaves the boundary exactly when its
    certainty reaches ``|A|``.

    :param mode: ``"discrete"`` (certainty = distinct action ids taken, exact) or
        ``"continuous"`` (certainty = out-degree, Def. 1's approximation).
    :param n_actions: ``|A|`` for discrete mode, ``>= 1``.
    :param max_degree: ``|A|`` for continuous mode, ``>= 1``.
    :param certainty: ``"degree"`` (Def. 1 as above, the paper) or, beyond the paper, a
        :class:`~gsrl.core.certainty.GoodTuringCertainty` (or ``"good_turing"`` for a new one):
        ``uncertainty(s) = round(|A| * M(s))`` with ``M(s)`` the Good-Turing missing mass of
        ``s``'s successors. A node then leaves the boundary once new successors have become
        rare, even when walls cap its out-degree below ``|A|``, and comes back if one turns up.
    :raises ValueError: on an unknown mode or a missing/invalid ``|A|``.
    """

    def __init__(
        self,
        mode: Literal["discrete", "continuous"],
        n_actions: int | None = None,
        max_degree: int | None = None,
        certainty: Literal["degree", "good_turing"] | GoodTuringCertainty = "degree",
    ) -> None:
        if mode == "discrete":
            size = n_actions
            name = "n_actions"
        elif mode == "continuous":
            size = max_degree
            name = "max_degree"
        else:
            raise ValueError(f"mode must be 'discrete' or 'continuous', got {mode!r}")
        if size is None or isinstance(size, bool) or int(size) != size or int(size) < 1:
            raise ValueError(f"{mode} mode needs an integer {name} >= 1, got {size!r}")
        self.mode: Literal["discrete", "continuous"] = mode
        self.n_actions: int | None = int(n_actions) if n_actions is not None else None
        self.max_degree: int | None = int(max_degree) if max_degree is not None else None
        if certainty == "good_turing":
            certainty = GoodTuringCertainty()
        elif not (certainty == "degree" or isinstance(certainty, GoodTuringCertainty)):
            raise ValueError(f"certainty must be 'degree' or 'good_turing', got {certainty!r}")
        self._size_a = int(size)
        self._discrete = mode == "discrete"
        #: the certainty estimator beyond the paper (None: Def. 1)
        self._estimator = certainty if isinstance(certainty, GoodTuringCertainty) else None
        self.certainty_mode: Literal["degree", "good_turing"] = (
            "degree" if self._estimator is None else "good_turing")

        # Per node, keyed by cell id (dict membership == node membership).
        self._index: dict[int, int] = {}  # cell id -> dense index
        self._out: dict[int, set[int]] = {}
        self._in: dict[int, set[int]] = {}
        self._actions: dict[int, set[int]] = {}  # discrete mode only
        self._boundary: set[int] = set()
        self._boundary_cache: np.ndarray | None = None
        self._n_edges = 0

        # Per node, by dense index, in growable arrays (capacity doubles).
        self._capacity = _INITIAL_CAPACITY
        self._cells = np.zeros(self._capacity, dtype=np.int64)
        self._cert = np.zeros(self._capacity, dtype=np.int64)
        self._visits = np.zeros(self._capacity, dtype=np.int64)
        self._has_obs = np.zeros(self._capacity, dtype=np.bool_)
        self._has_ag = np.zeros(self._capacity, dtype=np.bool_)
        self._obs: np.ndarray | None = None  # (capacity, obs_dim), allocated on first obs
        self._ag: np.ndarray | None = None  # (capacity, goal_dim), allocated on first ag

        #: Episodes touching each node (Eq. 7); forget episodes here when they leave the buffer.
        self.episodes = EpisodeIndex()

    # ------------------------------------------------------------------ construction
    def add_node(self, u: int, obs: np.ndarray | None = None, ag: np.ndarray | None = None) -> bool:
        """Add node ``u`` if new (Alg. 1 line 1: ``G = {s_0}``) and optionally its representative.

        :param u: cell id.
        :param obs: full observation whose achieved goal fell in ``u`` (stored as ``u``'s
            representative if given).
        :param ag: that achieved goal.
        :returns: ``True`` if the node was new.
        """
        u = int(u)
        new = u not in self._index
        iu = self._new_node(u) if new else self._index[u]
        if obs is not None or ag is not None:
            self._set_rep(iu, obs, ag)
        return new

    def add_transition(
        self,
        u: int,
        v: int,
        action_key: int | None = None,
        obs_next: np.ndarray | None = None,
        ag_next: np.ndarray | None = None,
        episode: int | None = None,
        obs: np.ndarray | None = None,
        ag: np.ndarray | None = None,
    ) -> bool:
        """Add the transition ``u -> v`` (Alg. 1 line 11), O(1) amortised.

        Adds ``u`` and ``v`` if new, the edge if new (self-loops included), updates the
        certainty of ``u`` (and the boundary, only at ``u``), the visit counts, the
        representatives and the episode index.

        Visit counts count stored transitions touching a node: ``u`` and ``v`` each get +1, a
        self-loop +1 once; so every node has at least one visit.

        :param u: cell of ``ag_t``.
        :param v: cell of ``ag_{t+1}``.
        :param action_key: discrete action id taken (required in discrete mode; ignored in
            continuous mode).
        :param obs_next: observation at ``t+1``; becomes ``v``'s representative.
        :param ag_next: achieved goal at ``t+1`` (in cell ``v``); stored with ``obs_next``.
        :param episode: episode id; recorded for ``u`` and ``v`` in :attr:`episodes`.
        :param obs: observation at ``t``; becomes ``u``'s representative (before ``v``'s, so
            for a self-loop the later ``obs_next`` wins).
        :param ag: achieved goal at ``t`` (in cell ``u``).
        :returns: ``True`` if the edge ``u -> v`` was new.
        :raises ValueError: if ``action_key`` is missing in discrete mode.
        """
        if self._discrete and action_key is None:
            raise ValueError("discrete mode needs action_key for every transition")
        u = int(u)
        v = int(v)
        index = self._index
        iu = index.get(u)
        if iu is None:
            iu = self._new_node(u)
        iv = index.get(v)
        if iv is None:
            iv = self._new_node(v)

        out_u = self._out[u]
        new_edge = v not in out_u
        if new_edge:
            out_u.add(v)
            self._in[v].add(u)
            self._n_edges += 1
        if self._estimator is not None:
            self._set_uncertainty(u, iu, self._estimator.add(u, v, 1, self._size_a))
        elif self._discrete:
            acts = self._actions[u]
            a = int(action_key)  # type: ignore[arg-type]  # checked above
            if a not in acts:
                acts.add(a)
                self._bump_certainty(u, iu)
        elif new_edge:
            self._bump_certainty(u, iu)

        self._visits[iu] += 1
        if iv != iu:
            self._visits[iv] += 1
        if obs is not None or ag is not None:
            self._set_rep(iu, obs, ag)
        if obs_next is not None or ag_next is not None:
            self._set_rep(iv, obs_next, ag_next)
        if episode is not None:
            self.episodes.add(episode, u)
            if v != u:
                self.episodes.add(episode, v)
        return new_edge

    # ------------------------------------------------------------------ sizes
    @property
    def action_space_size(self) -> int:
        """``|A|`` of Def. 1: ``n_actions`` (discrete) or ``max_degree`` (continuous)."""
        return self._size_a

    @property
    def n_nodes(self) -> int:
        """Number of nodes ``|V|``."""
        return len(self._index)

    @property
    def n_edges(self) -> int:
        """Number of distinct directed edges ``|E|`` (self-loops included)."""
        return self._n_edges

    @property
    def n_boundary(self) -> int:
        """Number of boundary nodes ``|dG|``."""
        return len(self._boundary)

    def __len__(self) -> int:
        return len(self._index)

    def __contains__(self, u: object) -> bool:
        return u in self._index

    # ------------------------------------------------------------------ node queries
    def nodes(self) -> np.ndarray:
        """All node cell ids, int64 ``(n_nodes,)``, in insertion (dense index) order."""
        return self._cells[: self.n_nodes].copy()

    def edges(self) -> np.ndarray:
        """All edges as an int64 ``(n_edges, 2)`` array of ``(u, v)`` rows, sorted."""
        if self._n_edges == 0:
            return np.zeros((0, 2), dtype=np.int64)
        flat = np.fromiter(
            (x for u, vs in self._out.items() for v in vs for x in (u, v)),
            dtype=np.int64,
            count=2 * self._n_edges,
        ).reshape(-1, 2)
        return flat[np.lexsort((flat[:, 1], flat[:, 0]))]

    def index_of(self, nodes: Iterable[int] | np.ndarray,
                 missing: int | None = None) -> np.ndarray:
        """Dense indices of ``nodes`` (rows of the per-node arrays, in :meth:`nodes` order).

        :param nodes: cell ids.
        :param missing: the index given to a node not in the graph; ``None``: raise.
        :returns: int64 array aligned with ``nodes``.
        :raises KeyError: for a node not in the graph, when ``missing`` is ``None``.
        """
        index = self._index
        cells = _as_int_list(nodes)
        if missing is None:
            return np.fromiter((index[c] for c in cells), dtype=np.int64, count=len(cells))
        return np.fromiter((index.get(c, missing) for c in cells), dtype=np.int64,
                           count=len(cells))

    def certainty(self, u: int) -> int:
        """``cert(u)`` (Def. 1): distinct actions taken (discrete) or out-degree (continuous);
        with ``certainty="good_turing"``, ``|A| - round(|A| * missing_mass(u))``.

        :raises KeyError: if ``u`` is not a node.
        """
        return int(self._cert[self._index[int(u)]])

    def missing_mass(self, u: int) -> float:
        """Good-Turing estimate ``M(u)`` of the probability that the next transition from
        ``u`` reaches a successor not seen from ``u`` before
        (:meth:`~gsrl.core.certainty.GoodTuringCertainty.missing_mass`).

        :raises KeyError: if ``u`` is not a node.
        :raises ValueError: in ``certainty="degree"`` mode.
        """
        if self._estimator is None:
            raise ValueError("missing_mass needs a graph built with certainty='good_turing'")
        u = int(u)
        if u not in self._index:
            raise KeyError(u)
        return self._estimator.missing_mass(u)

    def uncertainty(self, u: int) -> int:
        """``max(|A| - cert(u), 0)``: the number of untaken candidate actions (Sec. 3.1).

        :raises KeyError: if ``u`` is not a node.
        """
        return max(self._size_a - self.certainty(u), 0)

    def certainty_array(self, nodes: Iterable[int] | np.ndarray) -> np.ndarray:
        """Vectorised :meth:`certainty`, int64 aligned with ``nodes``."""
        return self._cert[self.index_of(nodes)]

    def uncertainty_array(self, nodes: Iterable[int] | np.ndarray) -> np.ndarray:
        """Vectorised :meth:`uncertainty`, int64 aligned with ``nodes``."""
        return np.maximum(self._size_a - self.certainty_array(nodes), 0)

    def visit_count(self, u: int) -> int:
        """Number of stored transitions touching ``u`` (see :meth:`add_transition`).

        :raises KeyError: if ``u`` is not a node.
        """
        return int(self._visits[self._index[int(u)]])

    def visit_counts(self, nodes: Iterable[int] | np.ndarray) -> np.ndarray:
        """Vectorised :meth:`visit_count`, int64 aligned with ``nodes``."""
        return self._visits[self.index_of(nodes)]

    def actions_taken(self, u: int) -> np.ndarray:
        """Sorted distinct action ids taken from ``u`` (discrete mode; empty in continuous)."""
        return _sorted_array(self._actions.get(int(u), ()))

    # ------------------------------------------------------------------ boundary
    @property
    def boundary(self) -> Set[int]:
        """Live read-only set view of the boundary ``dG`` (App. A); O(1) membership."""
        return _SetView(self._boundary)

    def in_boundary(self, u: int) -> bool:
        """Whether ``u`` is on the boundary (uncertainty > 0)."""
        return int(u) in self._boundary

    def boundary_array(self) -> np.ndarray:
        """The boundary as a sorted int64 array (a fresh copy; cached until it changes)."""
        if self._boundary_cache is None:
            self._boundary_cache = _sorted_array(self._boundary)
        return self._boundary_cache.copy()

    # ------------------------------------------------------------------ neighbourhoods
    def out_neighbours(self, u: int) -> np.ndarray:
        """Sorted int64 successors of ``u``. :raises KeyError: if ``u`` is not a node."""
        return _sorted_array(self._out[int(u)])

    def in_neighbours(self, u: int) -> np.ndarray:
        """Sorted int64 predecessors of ``u``. :raises KeyError: if ``u`` is not a node."""
        return _sorted_array(self._in[int(u)])

    def out_degree(self, u: int) -> int:
        """Out-degree of ``u`` (self-loop counts 1)."""
        return len(self._out[int(u)])

    def neighbourhood_set(self, u: int) -> set[int]:
        """``N^1(u) = {u} ∪ in(u) ∪ out(u)`` (Sec. 3.2) as a new Python set."""
        u = int(u)
        return {u} | self._in[u] | self._out[u]

    def neighbourhood(self, u: int) -> np.ndarray:
        """``N^1(u) = {u} ∪ in(u) ∪ out(u)`` (Sec. 3.2), sorted int64."""
        return _sorted_array(self.neighbourhood_set(u))

    # ------------------------------------------------------------------ search
    def bfs_levels(self, src: int, max_hops: int | None = None) -> list[set[int]]:
        """Level-synchronous BFS along out-edges: ``levels[h]`` = nodes exactly ``h`` hops away.

        Each level is expanded with C-level set unions, so a full BFS costs O(|V| + |E|) with a
        small constant.

        :param src: source node (must be in the graph).
        :param max_hops: stop after this many hops (``None``: until exhausted).
        :returns: ``[{src}, level_1, ...]``, each level non-empty.
        :raises KeyError: if ``src`` is not a node.
        """
        src = int(src)
        out = self._out
        if src not in out:
            raise KeyError(src)
        frontier = {src}
        seen = {src}
        levels = [frontier]
        while max_hops is None or len(levels) <= max_hops:
            nxt = set().union(*[out[c] for c in frontier])
            nxt -= seen
            if not nxt:
                break
            seen |= nxt
            levels.append(nxt)
            frontier = nxt
        return levels

    def bfs_hops(self, src: int, max_hops: int | None = None) -> dict[int, int]:
        """Hop distances from ``src`` along out-edges (unweighted BFS).

        :param src: source node.
        :param max_hops: only nodes within this many hops (``None``: all reachable).
        :returns: ``{node: hops}`` for every reached node, ``src`` at 0; unreachable nodes are
            absent.
        :raises KeyError: if ``src`` is not a node.
        """
        return {c: h for h, level in enumerate(self.bfs_levels(src, max_hops)) for c in level}

    def bfs_hops_to(self, dst: int) -> dict[int, int]:
        """Hop distances *to* ``dst`` along out-edges (BFS over in-edges from ``dst``).

        :returns: ``{node: hops to dst}`` for every node with a path to ``dst`` (``dst`` at 0).
        :raises KeyError: if ``dst`` is not a node.
        """
        dst = int(dst)
        into = self._in
        if dst not in into:
            raise KeyError(dst)
        hops = {dst: 0}
        frontier = {dst}
        h = 0
        while frontier:
            h += 1
            nxt = set().union(*[into[c] for c in frontier])
            nxt.difference_update(hops)
            for c in nxt:
                hops[c] = h
            frontier = nxt
        return hops

    def shortest_path(self, src: int, dst: int) -> list[int] | None:
        """Shortest path ``src -> dst`` along out-edges by BFS (unweighted, as the paper plans).

        Ties are broken deterministically: walking back from ``dst``, the predecessor with the
        smallest cell id in the previous BFS level is taken.

        :param src: start node.
        :param dst: end node.
        :returns: the node list ``[src, ..., dst]`` (``[src]`` if equal), or ``None`` if either
            node is unknown or ``dst`` is unreachable.
        """
        src = int(src)
        dst = int(dst)
        out = self._out
        if src not in out or dst not in out:
            return None
        if src == dst:
            return [src]
        frontier = {src}
        seen = {src}
        levels = [frontier]
        while True:
            nxt = set().union(*[out[c] for c in frontier])
            nxt -= seen
            if not nxt:
                return None
            levels.append(nxt)
            if dst in nxt:
                break
            seen |= nxt
            frontier = nxt
        path = [dst]
        cur = dst
        for level in reversed(levels[:-1]):
            cur = min(self._in[cur] & level)
            path.append(cur)
        path.reverse()
        return path

    # ------------------------------------------------------------------ representatives
    def has_representative(self, nodes: Iterable[int] | np.ndarray) -> np.ndarray:
        """Bool array aligned with ``nodes``: whether both an observation and a goal were stored."""
        idx = self.index_of(nodes)
        return self._has_obs[idx] & self._has_ag[idx]

    def representatives(self, nodes: Iterable[int] | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Representative observations and achieved goals of ``nodes``, for one batched pass.

        Rows of nodes without a stored representative are NaN (see :meth:`has_representative`).

        :param nodes: cell ids in the graph.
        :returns: ``(obs (n, obs_dim), ag (n, goal_dim))`` float64 copies aligned with ``nodes``.
        :raises ValueError: if no observation or goal was ever stored.
        :raises KeyError: for a node not in the graph.
        """
        if self._obs is None or self._ag is None:
            raise ValueError("no representative observation/achieved goal stored yet")
        idx = self.index_of(nodes)
        return self._obs[idx], self._ag[idx]

    def representative_goal(self, u: int) -> np.ndarray:
        """The stored achieved goal of ``u`` (a copy), NaN if none was stored.

        :raises ValueError: if no achieved goal was ever stored.
        """
        if self._ag is None:
            raise ValueError("no representative achieved goal stored yet")
        return self._ag[self._index[int(u)]].copy()

    # ------------------------------------------------------------------ persistence
    def state_dict(self) -> dict[str, Any]:
        """Snapshot as plain arrays/lists/scalars (no pickled objects) for checkpoints.

        :returns: a dict with ``mode``, ``n_actions``, ``max_degree``, ``cells`` (n,),
            ``visits`` (n,), ``edges`` (E, 2), ``actions`` (M, 2) ``(u, action)`` rows,
            ``has_obs`` / ``has_ag`` (n,), ``obs`` / ``ag`` (n, dim) or ``None``, and
            ``episodes`` (the :meth:`EpisodeIndex.state_dict`).
        """
        n = self.n_nodes
        if self._discrete and self._actions:
            actions = np.array(
                sorted((u, a) for u, acts in self._actions.items() for a in acts),
                dtype=np.int64,
            ).reshape(-1, 2)
        else:
            actions = np.zeros((0, 2), dtype=np.int64)
        counts = None
        if self._estimator is not None:
            edges = self.edges()
            count = self._estimator.count
            counts = np.fromiter((count(u, v) for u, v in edges.tolist()),
                                 dtype=np.int64, count=len(edges))
        return {
            "mode": self.mode,
            "certainty": self.certainty_mode,
            "successor_counts": counts,
            "n_actions": self.n_actions,
            "max_degree": self.max_degree,
            "cells": self._cells[:n].copy(),
            "visits": self._visits[:n].copy(),
            "edges": self.edges(),
            "actions": actions,
            "has_obs": self._has_obs[:n].copy(),
            "has_ag": self._has_ag[:n].copy(),
            "obs": None if self._obs is None else self._obs[:n].copy(),
            "ag": None if self._ag is None else self._ag[:n].copy(),
            "episodes": self.episodes.state_dict(),
        }

    @classmethod
    def from_state_dict(cls, state: dict[str, Any]) -> TransitionGraph:
        """Rebuild a graph from :meth:`state_dict` output (certainty and boundary recomputed).

        :param state: the snapshot.
        :returns: the graph, equal in every query to the one snapshotted.
        """
        g = cls(state["mode"], n_actions=state["n_actions"], max_degree=state["max_degree"],
                certainty=state.get("certainty", "degree"))
        cells = np.asarray(state["cells"], dtype=np.int64)
        for c in cells.tolist():
            g._new_node(c)
        edges = np.asarray(state["edges"], dtype=np.int64).reshape(-1, 2).tolist()
        counts = state.get("successor_counts")
        counts = [1] * len(edges) if counts is None else np.asarray(counts).tolist()
        for (u, v), n in zip(edges, counts, strict=True):
            if v not in g._out[u]:
                g._out[u].add(v)
                g._in[v].add(u)
                g._n_edges += 1
                if g._estimator is not None:
                    g._set_uncertainty(u, g._index[u], g._estimator.add(u, v, int(n), g._size_a))
                elif not g._discrete:
                    g._bump_certainty(u, g._index[u])
        if g._discrete and g._estimator is None:
            for u, a in np.asarray(state["actions"], dtype=np.int64).reshape(-1, 2).tolist():
                if a not in g._actions[u]:
                    g._actions[u].add(a)
                    g._bump_certainty(u, g._index[u])
        n = cells.size
        g._visits[:n] = np.asarray(state["visits"], dtype=np.int64)
        g._has_obs[:n] = np.asarray(state["has_obs"], dtype=np.bool_)
        g._has_ag[:n] = np.asarray(state["has_ag"], dtype=np.bool_)
        for key in ("obs", "ag"):
            arr = state[key]
            if arr is not None:
                arr = np.asarray(arr, dtype=np.float64).reshape(n, -1)
                full = np.full((g._capacity, arr.shape[1]), np.nan)
                full[:n] = arr
                setattr(g, "_" + key, full)
        g.episodes = EpisodeIndex.from_state_dict(state["episodes"])
        return g

    # ------------------------------------------------------------------ internals
    def _new_node(self, u: int) -> int:
        iu = len(self._index)
        if iu == self._capacity:
            self._grow()
        self._index[u] = iu
        self._out[u] = set()
        self._in[u] = set()
        if self._discrete:
            self._actions[u] = set()
        self._cells[iu] = u
        # cert = 0 < |A|: a new node is on the boundary.
        self._boundary.add(u)
        self._boundary_cache = None
        return iu

    def _bump_certainty(self, u: int, iu: int) -> None:
        c = int(self._cert[iu]) + 1
        self._cert[iu] = c
        if c == self._size_a:  # uncertainty reaches 0: leave the boundary (exactly once)
            self._boundary.discard(u)
            self._boundary_cache = None

    def _set_uncertainty(self, u: int, iu: int, unc: int) -> None:
        """The estimator's new uncertainty of ``u`` (dense index ``iu``): ``cert(u) =
        |A| - unc`` and ``u``'s boundary membership (on it while ``unc > 0``)."""
        self._cert[iu] = self._size_a - unc
        on = u in self._boundary
        if unc > 0 and not on:
            self._boundary.add(u)
            self._boundary_cache = None
        elif unc == 0 and on:
            self._boundary.discard(u)
            self._boundary_cache = None

    def _grow(self) -> None:
        new_cap = 2 * self._capacity

        def grow(a: np.ndarray, fill: float | int | bool = 0) -> np.ndarray:
            out = np.full((new_cap, *a.shape[1:]), fill, dtype=a.dtype)
            out[: self._capacity] = a
            return out

        self._cells = grow(self._cells)
        self._cert = grow(self._cert)
        self._visits = grow(self._visits)
        self._has_obs = grow(self._has_obs, False)
        self._has_ag = grow(self._has_ag, False)
        if self._obs is not None:
            self._obs = grow(self._obs, np.nan)
        if self._ag is not None:
            self._ag = grow(self._ag, np.nan)
        self._capacity = new_cap

    def _set_rep(self, iu: int, obs: np.ndarray | None, ag: np.ndarray | None) -> None:
        if obs is not None:
            o = np.asarray(obs, dtype=np.float64).ravel()
            if self._obs is None:
                self._obs = np.full((self._capacity, o.size), np.nan)
            self._obs[iu] = o
            self._has_obs[iu] = True
        if ag is not None:
            g = np.asarray(ag, dtype=np.float64).ravel()
            if self._ag is None:
                self._ag = np.full((self._capacity, g.size), np.nan)
            self._ag[iu] = g
            self._has_ag[iu] = True


def _as_int_list(nodes: Iterable[int] | np.ndarray) -> list[int]:
    if isinstance(nodes, np.ndarray):
        return nodes.astype(np.int64, copy=False).ravel().tolist()
    if isinstance(nodes, (int, np.integer)):
        return [int(nodes)]
    return [int(c) for c in nodes]


def _sorted_array(items: Iterable[int]) -> np.ndarray:
    arr = np.fromiter(items, dtype=np.int64)
    arr.sort()
    return arr
