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
- ``None`` means "the behaviour goal itself": within ``hops`` of it, or no route known.

Pure Python over :class:`~gsrl.core.graph.TransitionGraph`.
"""

from __future__ import annotations

from gsrl.core.graph import TransitionGraph

__all__ = ["GraphRoute"]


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
        self.to_goal: dict[int, int] = {}    # cell -> hops to the goal cell
        self.aim: int | None = None          # current waypoint cell

    def start(self, cell: int, goal: int | None) -> None:
        """Plan towards ``goal`` from anywhere (``None`` or unknown: no waypoints)."""
        self.to_goal = self.graph.bfs_hops_to(goal) if goal is not None and goal in self.graph \
            else {}
        self.aim = None
        self.waypoint(cell)

    def descend(self, cell: int, steps: int) -> int:
        """The cell ``steps`` hops down the distance field from ``cell`` (in the field)."""
        dist, out = self.to_goal, self.graph.out_neighbours
        for _ in range(steps):
            if dist[cell] == 0:
                break
            cell = min((dist[v], v) for v in out(cell).tolist() if v in dist)[1]
        return cell

    def waypoint(self, cell: int) -> int | None:
        """The cell to aim at from ``cell``, or ``None`` for the behaviour goal itself."""
        dist = self.to_goal
        cell = int(cell)
        if cell not in dist:                 # no route known from here: keep the aim
            return self.aim
        if self.aim is None and dist[cell] <= self.hops:
            return None                      # near the goal: the goal itself from now on
        if self.aim is None or dist[cell] <= dist[self.aim]:
            self.aim = None if dist[cell] <= self.hops else self.descend(cell, self.hops)
        return self.aim
