"""Feeds the transition graph from the transitions the agent makes (Alg. 1 lines 1 and 11).

The env wrapper calls :meth:`GraphFeed.start_episode` at every reset and
:meth:`GraphFeed.step` after every step, so when the next episode's behaviour goal is chosen
(at the reset that SB3's VecEnv performs *inside* the final ``step``), ``G^{e+1}_0`` already
holds every transition of episode ``e``, the last one included. (SB3 stores that last
transition in the replay buffer only after the reset; feeding from the buffer's ``add()`` would
leave it out. Every transition the buffer stores passes through here first, so the graph is
the same.)
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np

from gsrl.core.discretiser import UniformDiscretiser
from gsrl.core.graph import TransitionGraph


class GraphFeed:
    """The discretiser ``phi`` and the graph ``G`` it feeds, plus the current episode's cells.

    :param discretiser: maps achieved goals to cell ids
    :param graph: the (initially empty) transition graph
    :param discrete_actions: record the action id of each transition (exact certainty)
    :param recent: behaviour goals remembered for the map (:attr:`recent_goals`)
    """

    def __init__(self, discretiser: UniformDiscretiser, graph: TransitionGraph,
                 discrete_actions: bool, recent: int = 20):
        self.discretiser = discretiser
        self.graph = graph
        self.discrete_actions = discrete_actions
        self.episodes = 0
        self.start_cell: int | None = None
        self.current_cell: int | None = None
        self.last_cell: int | None = None  # s_last: final cell of the previous episode
        self.nodes_at_start = 0           # graph size when the current episode started
        self.new_nodes = 0                # nodes the previous episode discovered
        self.recent_goals: deque[np.ndarray] = deque(maxlen=int(recent))

    def start_episode(self, obs: dict[str, np.ndarray]) -> int:
        """Record the start state ``s_0`` of a new episode as a node (Alg. 1 line 1).

        :return: its cell
        """
        if self.current_cell is not None:
            self.last_cell = self.current_cell
            self.new_nodes = self.graph.n_nodes - self.nodes_at_start
        self.nodes_at_start = self.graph.n_nodes   # a new start cell counts for this episode
        ag = obs["achieved_goal"]
        cell = int(self.discretiser(ag))
        self.graph.add_node(cell, obs["observation"], ag)
        self.start_cell = cell
        self.current_cell = cell
        self.episodes += 1
        return cell

    def step(self, action: Any, next_obs: dict[str, np.ndarray]) -> int:
        """Add ``phi(ag_t) -> phi(ag_{t+1})`` (Alg. 1 line 11); ``O(1)``.

        :param action: the action taken (its integer id is the certainty key for discrete
            actions)
        :param next_obs: the observation after the step
        :return: the new current cell
        """
        assert self.current_cell is not None, "start_episode() must come first"
        ag = next_obs["achieved_goal"]
        v = int(self.discretiser(ag))
        key = int(np.asarray(action).reshape(-1)[0]) if self.discrete_actions else None
        self.graph.add_transition(self.current_cell, v, key, obs_next=next_obs["observation"],
                                  ag_next=ag)
        self.current_cell = v
        return v

    def stats(self) -> dict[str, float]:
        """``graph/nodes``, ``graph/edges``, ``graph/boundary`` (App. F.5) and
        ``graph/new_nodes``, the nodes the episode that just ended discovered, for logging."""
        g = self.graph
        return {"graph/nodes": float(g.n_nodes), "graph/edges": float(g.n_edges),
                "graph/boundary": float(g.n_boundary), "graph/new_nodes": float(self.new_nodes)}

    def route_to(self, goal: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """The map's shortest route from the current episode's start cell to ``goal``'s cell
        (BFS along recorded transitions), as the cells' representative observations and
        achieved goals, for one batched value query.

        :return: ``(obs (n + 1, obs_dim), ag (n + 1, goal_dim))`` for the route's ``n`` hops,
            or ``None``: no episode started, the goal's cell is not reachable on the map, or a
            cell of the route has no representative
        """
        return self.route_points(self.route_cells(goal))

    def route_points(self, path: list[int] | None) -> tuple[np.ndarray, np.ndarray] | None:
        """The representative observations and achieved goals of a route's cells
        (:meth:`route_cells`), or ``None``: no route, or a cell without a representative."""
        if path is None or not np.all(self.graph.has_representative(path)):
            return None
        return self.graph.representatives(path)

    def route_cells(self, goal: np.ndarray) -> list[int] | None:
        """The cells of the map's shortest route (BFS hops along recorded transitions) from
        the current episode's start cell to ``goal``'s cell, both ends included.

        :return: ``[start, ..., goal's cell]``, or ``None``: no episode started, or the goal's
            cell is not reachable on the map
        """
        if self.start_cell is None:
            return None
        cell = int(self.discretiser(np.asarray(goal, dtype=np.float64).reshape(-1)))
        return self.graph.shortest_path(self.start_cell, cell)

    def goal_report(self, behaviour_goal: np.ndarray, target_goal: np.ndarray
                    ) -> dict[str, float]:
        """Where a just-chosen behaviour goal lies on the map (called at the episode's reset,
        when the goal is chosen), and remember it for the map (:attr:`recent_goals`):

        - ``goal/is_s_last``: its cell is ``s_last``, the previous episode's final cell;
        - ``goal/on_boundary``: its cell is on the boundary ``dG`` (Def. 1);
        - ``goal/graph_distance_to_target``: BFS hops along the graph from its cell to the
          target's cell (NaN: the target's cell is not reachable on the graph yet).

        :param behaviour_goal: the episode's behaviour goal (raw goal coordinates)
        :param target_goal: the env's real target
        """
        goal = np.asarray(behaviour_goal, dtype=np.float64).reshape(-1)
        self.recent_goals.append(goal.copy())
        cell = int(self.discretiser(goal))
        target = int(self.discretiser(np.asarray(target_goal, dtype=np.float64).reshape(-1)))
        graph = self.graph
        hops = float("nan")
        if cell in graph:
            hops = float(graph.bfs_hops(cell).get(target, float("nan")))
        return {"goal/is_s_last": float(self.last_cell is not None and cell == self.last_cell),
                "goal/on_boundary": float(cell in graph and graph.in_boundary(cell)),
                "goal/graph_distance_to_target": hops}
