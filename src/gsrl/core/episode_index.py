"""Index from graph cells to the stored episodes that touched them (Eq. 7, Alg. 1 line 13).

Related experience replay samples from the trajectories that contain at least one state of
``N^1(s)``, the 1-hop neighbourhood of an anchor state (Sec. 3.2 "Value Learning Strategy").
:class:`EpisodeIndex` answers "which stored episodes touch these cells" without scanning the
replay buffer, and forgets an episode when it leaves the circular buffer.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from gsrl.core.graph import TransitionGraph

__all__ = ["EpisodeIndex"]

_EMPTY = np.zeros(0, dtype=np.int64)


class EpisodeIndex:
    """Two-way map ``cell -> {episode ids}`` and ``episode id -> {cells}`` (Eq. 7).

    Episodes are identified by caller-chosen integers (e.g. a global episode counter). Adding
    is O(1) per (episode, cell) pair; :meth:`forget` is O(number of cells of that episode); a
    query is O(size of the answer) plus a sort.

    Typical use with a circular replay buffer holding ``C`` episodes: ``add_episode(e, cells)``
    when episode ``e`` is stored (or :meth:`add` per transition), and ``forget(e - C)`` when
    its slot is overwritten, so queries never return an episode the buffer no longer holds.
    """

    def __init__(self) -> None:
        self._cell_episodes: dict[int, set[int]] = {}
        self._episode_cells: dict[int, set[int]] = {}

    # ------------------------------------------------------------------ updates
    def add(self, episode_id: int, cell: int) -> None:
        """Record that episode ``episode_id`` touched ``cell`` (idempotent, O(1)).

        :param episode_id: the episode id.
        :param cell: the cell id.
        """
        episode_id = int(episode_id)
        cell = int(cell)
        cells = self._episode_cells.get(episode_id)
        if cells is None:
            cells = self._episode_cells[episode_id] = set()
        cells.add(cell)
        eps = self._cell_episodes.get(cell)
        if eps is None:
            eps = self._cell_episodes[cell] = set()
        eps.add(episode_id)

    def add_episode(self, episode_id: int, cells: Iterable[int] | np.ndarray) -> None:
        """Record every cell of an episode; merges with cells already recorded for it.

        :param episode_id: the episode id.
        :param cells: the cells the episode touched (repeats allowed).
        """
        episode_id = int(episode_id)
        cell_set = set(_as_int_iter(cells))
        if episode_id not in self._episode_cells:
            self._episode_cells[episode_id] = set()
        self._episode_cells[episode_id] |= cell_set
        for c in cell_set:
            eps = self._cell_episodes.get(c)
            if eps is None:
                eps = self._cell_episodes[c] = set()
            eps.add(episode_id)

    def forget(self, episode_id: int) -> bool:
        """Remove an episode from every cell it touched, O(len(cells of that episode)).

        Call it when the episode leaves the circular replay buffer.

        :param episode_id: the episode id.
        :returns: ``True`` if the episode was indexed, ``False`` if unknown (a no-op).
        """
        cells = self._episode_cells.pop(int(episode_id), None)
        if cells is None:
            return False
        for c in cells:
            eps = self._cell_episodes[c]
            eps.discard(int(episode_id))
            if not eps:
                del self._cell_episodes[c]
        return True

    def clear(self) -> None:
        """Forget every episode."""
        self._cell_episodes.clear()
        self._episode_cells.clear()

    # ------------------------------------------------------------------ queries
    def __len__(self) -> int:
        """Number of indexed episodes."""
        return len(self._episode_cells)

    def __contains__(self, episode_id: object) -> bool:
        return episode_id in self._episode_cells

    def episode_ids(self) -> np.ndarray:
        """Sorted int64 array of the indexed episode ids."""
        return _sorted_array(self._episode_cells.keys())

    def cells_of(self, episode_id: int) -> np.ndarray:
        """Sorted int64 array of the cells an episode touched (empty if unknown)."""
        return _sorted_array(self._episode_cells.get(int(episode_id), ()))

    def episodes_of(self, cell: int) -> np.ndarray:
        """Sorted int64 array of the indexed episodes touching ``cell`` (empty if none)."""
        return _sorted_array(self._cell_episodes.get(int(cell), ()))

    def episodes_touching(self, cells: Iterable[int] | np.ndarray) -> np.ndarray:
        """Episodes touching at least one of ``cells``.

        :param cells: cell ids (unknown cells are ignored).
        :returns: sorted unique int64 episode ids.
        """
        table = self._cell_episodes
        hits = [table[c] for c in _as_int_iter(cells) if c in table]
        if not hits:
            return _EMPTY.copy()
        return _sorted_array(set().union(*hits))

    def related_episodes(
        self, graph: TransitionGraph, anchor_cells: Iterable[int] | np.ndarray
    ) -> np.ndarray:
        """``D_related`` of Eq. (7): episodes touching ``N^1(s)`` of any anchor cell ``s``.

        ``N^1(s) = {s} ∪ in(s) ∪ out(s)`` on ``graph`` (Sec. 3.2). Anchors unknown to the graph
        contribute only themselves.

        :param graph: the transition graph giving the neighbourhoods.
        :param anchor_cells: the anchor cells (the current state's cell for per-step updates,
            or the just-collected episode's cells for per-episode updates; docs/design.md,
            "How we read the paper").
        :returns: sorted unique int64 episode ids.
        """
        cells: set[int] = set()
        for a in _as_int_iter(anchor_cells):
            if a in graph:
                cells |= graph.neighbourhood_set(a)
            else:
                cells.add(a)
        return self.episodes_touching(cells)

    # ------------------------------------------------------------------ persistence
    def state_dict(self) -> dict[str, Any]:
        """Plain-array snapshot (CSR over episodes, sorted) for checkpoints.

        :returns: ``{"episodes": (E,), "cell_ptr": (E + 1,), "cells": (M,)}`` int64 arrays; the
            cells of ``episodes[i]`` are ``cells[cell_ptr[i]:cell_ptr[i + 1]]``.
        """
        episodes = self.episode_ids()
        ptr = np.zeros(episodes.size + 1, dtype=np.int64)
        chunks = []
        for i, e in enumerate(episodes.tolist()):
            c = _sorted_array(self._episode_cells[e])
            chunks.append(c)
            ptr[i + 1] = ptr[i] + c.size
        cells = np.concatenate(chunks) if chunks else _EMPTY.copy()
        return {"episodes": episodes, "cell_ptr": ptr, "cells": cells}

    @classmethod
    def from_state_dict(cls, state: dict[str, Any]) -> EpisodeIndex:
        """Rebuild an index from :meth:`state_dict` output.

        :param state: the snapshot.
        :returns: the index.
        """
        index = cls()
        episodes = np.asarray(state["episodes"], dtype=np.int64)
        ptr = np.asarray(state["cell_ptr"], dtype=np.int64)
        cells = np.asarray(state["cells"], dtype=np.int64)
        if ptr.size != episodes.size + 1:
            raise ValueError(f"cell_ptr must have {episodes.size + 1} entries, got {ptr.size}")
        for i, e in enumerate(episodes.tolist()):
            index.add_episode(e, cells[ptr[i] : ptr[i + 1]])
        return index


def _as_int_iter(cells: Iterable[int] | np.ndarray) -> Iterable[int]:
    if isinstance(cells, np.ndarray):
        return cells.astype(np.int64, copy=False).ravel().tolist()
    if isinstance(cells, (int, np.integer)):
        return (int(cells),)
    return (int(c) for c in cells)


def _sorted_array(items: Iterable[int]) -> np.ndarray:
    arr = np.fromiter(items, dtype=np.int64)
    arr.sort()
    return arr
