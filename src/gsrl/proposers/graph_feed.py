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

from typing import Any

import numpy as np

from gsrl.core.discretiser import UniformDiscretiser
from gsrl.core.graph import TransitionGraph


class GraphFeed:
    """The discretiser ``phi`` and the graph ``G`` it feeds, plus the current episode's cells.

    :param discretiser: maps achieved goals to cell ids
    :param graph: the (initially empty) transition graph
    :param discrete_actions: record the action id of each transition (exact certainty)
    """

    def __init__(self, discretiser: UniformDiscretiser, graph: TransitionGraph,
                 discrete_actions: bool):
        self.discretiser = discretiser
        self.graph = graph
        self.discrete_actions = discrete_actions
        self.episodes = 0
        self.start_cell: int | None = None
        self.current_cell: int | None = None
        self.last_cell: int | None = None  # s_last: final cell of the previous episode

    def start_episode(self, obs: dict[str, np.ndarray]) -> int:
        """Record the start state ``s_0`` of a new episode as a node (Alg. 1 line 1).

        :return: its cell
        """
        if self.current_cell is not None:
            self.last_cell = self.current_cell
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
        """``graph/nodes``, ``graph/edges``, ``graph/boundary`` for logging (App. F.5)."""
        g = self.graph
        return {"graph/nodes": float(g.n_nodes), "graph/edges": float(g.n_edges),
                "graph/boundary": float(g.n_boundary)}
