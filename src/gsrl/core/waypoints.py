"""Beyond the paper: reach a far behaviour goal along the graph, a few hops at a time.

Exploration by frontier goals (Eq. 4) fails when the policy cannot yet *return* to the
frontier: on a long corridor (PointMaze-M-Far) the boundary goals lie 40-60 graph hops from the
start, the policy has learnt goals a dozen hops away, and every far goal is missed. The graph
already holds a route there, made of transitions the agent really made. :class:`GraphRoute`
turns it into waypoints, as landmark planners do (MAP, Huang et al. 2019; SoRB, Eysenbach et
al. 2019) but on GSRL's own transition graph:

- :meth:`start` computes, once per episode, every node's hop distance *to* the behaviour
  goal's cell (one BFS over in-edges, :meth:`~gsrl.core.graph.TransitionGraph.bfs_hops_to`);
- :meth:`waypoint` descends that distance field ``hops`` steps from the agent's cell (each
  step to the out-neighbour nearest the goal, ties to the smaller cell id) and names the cell
  it lands on; the waypoint stays the aim until the agent is at least as close to the goal as
  it (so a stored transition's goal changes once per waypoint, not every step), and a cell the
  episode discovered (not in the field) keeps the current aim;
- ``None`` means "the behaviour goal itself": within ``hops`` of it, or no route known;
- :meth:`advance` names the waypoint after the current one, ``hops`` further down the field
  from *it* rather than from the agent, for a route of fixed waypoints each passed by coming
  near it in goal space (``gsrl.waypoint_reach``; the wrapper judges "near").

With ``costs`` (``gsrl.route_clearance``, :func:`clearance_costs`) the distance field is the
cheapest way rather than the fewest hops: entering cell ``v`` costs ``1 + costs[v]``, so a route
keeps off cells next to walls (their grid neighbours unmapped) when a way through open cells is
not much longer. On AntMaze-U the fewest-hops route hugs the inner wall one unit from its face,
where a hand route down the corridors' centre line carries the same policy round the U.

Pure Python over :class:`~gsrl.core.graph.TransitionGraph` (and numpy for the costs).
"""

from __future__ import annotations

import heapq
from collections.abc import Iterable, Mapping, Sequence

import numpy as np

from gsrl.core.graph import TransitionGraph

__all__ = ["GraphRoute", "clearance_costs"]


def clearance_costs(nodes: Iterable[int], shape: Sequence[int], weight: float,
                    radius: int = 1) -> dict[int, float]:
    """Each node's extra cost for a route through it: ``weight`` x the share of the cells
    around it, within ``radius`` cells in every dimension (the ``(2 radius + 1)^d - 1`` cells
    of that box, those beyond the grid's edge included), that are not on the map.

    In a corridor ``w`` cells wide a radius of about ``w / 2`` makes the share smallest on its
    centre line; radius 1 only marks the cells along a wall.

    :param nodes: the map's cells (flat ids of a grid of ``shape``, C order, as
        :class:`~gsrl.core.discretiser.UniformDiscretiser` numbers them)
    :param shape: cells per dimension
    :param weight: the cost of a cell none of whose surrounding cells is mapped, ``>= 0``
    :param radius: the box's half-width in cells, ``>= 1``
    :returns: ``{node: cost}``
    """
    if weight < 0:
        raise ValueError(f"clearance weight must be >= 0, got {weight}")
    if radius < 1:
        raise ValueError(f"clearance radius must be >= 1 cell, got {radius}")
    ids = np.asarray(list(nodes), dtype=np.int64)
    dims = tuple(int(k) for k in shape)
    if ids.size == 0:
        return {}
    r = int(radius)
    mapped = np.zeros(dims, dtype=np.int64)
    mapped[np.unravel_index(ids, dims)] = 1
    counts = np.pad(mapped, r)             # beyond the edge: unmapped
    for axis in range(len(dims)):          # box sums, one axis at a time
        c = np.cumsum(counts, axis=axis)
        c = np.concatenate([np.zeros_like(c.take([0], axis=axis)), c], axis=axis)
        n = counts.shape[axis]
        hi = np.minimum(np.arange(n) + r + 1, n)
        lo = np.maximum(np.arange(n) - r, 0)
        counts = c.take(hi, axis=axis) - c.take(lo, axis=axis)
    inner = tuple(slice(r, r + k) for k in dims)
    box = (2 * r + 1) ** len(dims) - 1
    around = counts[inner][np.unravel_index(ids, dims)] - 1      # mapped cells around, not itself
    unmapped = 1.0 - around / box
    return {int(v): float(weight * u) for v, u in zip(ids.tolist(), unmapped, strict=True)}


class GraphRoute:
    """Waypoints along the graph towards a goal cell (module docstring).

    :param graph: the transition graph (read only)
    :param hops: how many hops ahead the waypoint is, ``>= 1``
    """

    def __init__(self, graph: TransitionGraph, hops: int):
        if hops < 1:
            raise ValueError(f"waypoint hops must be >= 1, got {hops}")
        self.graph = graph
        self.hops = int(hops)
        self.to_goal: Mapping[int, float] = {}  # cell -> hops (or cost) to the goal cell
        self.costs: Mapping[int, float] = {}  # extra cost of entering a cell (none: hops)
        self.aim: int | None = None          # current waypoint cell

    def start(self, cell: int, goal: int | None,
              costs: Mapping[int, float] | None = None) -> None:
        """Plan towards ``goal`` from anywhere (``None`` or unknown: no waypoints); with
        ``costs``, along the cheapest way (entering ``v`` costs ``1 + costs.get(v, 0)``)."""
        self.costs = costs or {}
        known = goal is not None and goal in self.graph
        if not known:
            self.to_goal = {}
        elif self.costs:
            self.to_goal = self._cheapest_to(int(goal))  # type: ignore[arg-type]
        else:
            self.to_goal = self.graph.bfs_hops_to(goal)  # type: ignore[arg-type]
        self.aim = None
        self.waypoint(cell)

    def _cheapest_to(self, goal: int) -> dict[int, float]:
        """Dijkstra over in-edges: every node's cheapest cost to ``goal``."""
        dist: dict[int, float] = {goal: 0.0}
        heap = [(0.0, goal)]
        into, costs = self.graph.in_neighbours, self.costs
        while heap:
            d, v = heapq.heappop(heap)
            if d > dist[v]:
                continue
            step = 1.0 + costs.get(v, 0.0)   # entering v
            for u in into(v).tolist():
                if d + step < dist.get(u, float("inf")):
                    dist[u] = d + step
                    heapq.heappush(heap, (d + step, u))
        return dist

    def _next(self, cell: int) -> int:
        """The out-neighbour one hop down the distance field from ``cell``."""
        dist, costs = self.to_goal, self.costs
        options = [v for v in self.graph.out_neighbours(cell).tolist() if v in dist]
        if not costs:
            return min((dist[v], v) for v in options)[1]
        return min((1.0 + costs.get(v, 0.0) + dist[v], v) for v in options)[1]

    def descend(self, cell: int, steps: int) -> int:
        """The cell ``steps`` hops down the distance field from ``cell`` (in the field)."""
        for _ in range(steps):
            if self.to_goal[cell] == 0:
                break
            cell = self._next(cell)
        return cell

    def advance(self) -> int | None:
        """The next waypoint after the current aim: ``hops`` further down the field from the
        aim itself (``None``: the goal, when the aim is within ``hops`` of it, or no aim)."""
        if self.aim is None:
            return None
        ahead = self.descend(self.aim, self.hops)
        self.aim = None if self.to_goal[ahead] == 0 else ahead
        return self.aim

    def waypoint(self, cell: int) -> int | None:
        """The cell to aim at from ``cell``, or ``None`` for the behaviour goal itself."""
        dist = self.to_goal
        cell = int(cell)
        if cell not in dist:                 # no route known from here: keep the aim
            return self.aim
        if self.aim is not None and dist[cell] > dist[self.aim]:
            return self.aim                  # not yet as near the goal as the waypoint
        if self.costs:                       # near = the goal within `hops` steps down the field
            ahead = self.descend(cell, self.hops)
            self.aim = None if dist[ahead] == 0 else ahead
        else:                                # near = within `hops` hops (the field is hops)
            self.aim = None if dist[cell] <= self.hops else self.descend(cell, self.hops)
        return self.aim
