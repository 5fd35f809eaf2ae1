"""What the critic is trained on: how much replayed experience is about the real target
(a diagnostic, beyond the paper).

Each gradient step trains the critic on a batch of desired goals, stored ones and HER's
relabelled ones (mostly achieved goals of the same episode). A policy learns the route to a far
target only from batches whose goals are that target, or cells on the way to it. Given the
cells ``phi(g_i)`` of every desired goal sampled in one update phase, the target's cell and the
map's shortest route (in hops) from the start cell to it:

- ``replay/target_goal_share``: the share of the goals whose cell is the target's cell;
- ``replay/route_goal_share``: the share whose cell lies on the route, both ends included (so
  at least the target share); absent when the map has no route to the target yet.

Numpy only; :class:`gsrl.sb3.callbacks.EpisodeStatsCallback` logs it per training episode.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["replay_goal_report"]


def replay_goal_report(goal_cells: np.ndarray, target_cell: int,
                       route: Sequence[int] | np.ndarray | None) -> dict[str, float]:
    """The ``replay/`` figures (module docstring) of one update phase's sampled goals.

    :param goal_cells: cell ids of the sampled desired goals, shape ``(n,)``, ``n >= 1``
    :param target_cell: the real target's cell
    :param route: the route's cells ``[start, ..., target_cell]``, or ``None`` (no route
        known: no ``replay/route_goal_share``)
    :raises ValueError: ``goal_cells`` is empty or not 1-D

    >>> cells = np.array([7, 7, 3, 5, 9, 7, 1, 4])
    >>> replay_goal_report(cells, 7, [1, 3, 7])
    {'replay/target_goal_share': 0.375, 'replay/route_goal_share': 0.625}
    >>> replay_goal_report(cells, 7, None)
    {'replay/target_goal_share': 0.375}
    """
    cells = np.asarray(goal_cells)
    if cells.ndim != 1 or cells.size == 0:
        raise ValueError(f"replay_goal_report needs a non-empty 1-D array of cells, "
                         f"got shape {cells.shape}")
    out = {"replay/target_goal_share": float(np.mean(cells == int(target_cell)))}
    if route is not None:
        on_route = np.isin(cells, np.asarray(route, dtype=cells.dtype))
        out["replay/route_goal_share"] = float(np.mean(on_route))
    return out
