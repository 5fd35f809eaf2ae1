"""GSRL's goal proposer: groups on the graph boundary, attention selector, highest-value goal.

Per episode, reading like Algorithm 1 (the numbers are its lines):

- 17-18 (for the episode that just ended, on the new graph ``G^{e+1}_0``): find the hindsight
  optimal goal ``g_e*`` (Def. 2) on the shortest path to the highest-value node, label the
  groups of episode ``e`` that contain it and train the selector on the label (Eq. 5);
- 3 (for the new episode): divide the boundary ``dG^{e+1}_0`` into ``N`` groups and let the
  attention selector pick one (Eq. 2-3, epsilon-greedy while labels are few);
- 4: the behaviour goal ``g_{e+1}`` is the representative achieved goal of the highest-value
  state of the chosen group (Eq. 4), values from the critic in one batched pass.

Both happen in :meth:`GSRLProposer.choose`, called by the env wrapper at ``reset()``, after the
graph feed has recorded every transition of the finished episode.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from gsrl.core.groups import best_in_group, divide_boundary, group_candidates, group_features
from gsrl.core.hindsight import group_label, highest_value_node, hindsight_optimal_goal
from gsrl.proposers.base import GoalProposer
from gsrl.proposers.graph_feed import GraphFeed
from gsrl.selector import GroupSelector


@dataclass
class EpisodeSnapshot:
    """What episode ``e``'s hindsight label needs (kept one episode back only)."""

    start: int
    boundary: np.ndarray
    groups: list[np.ndarray]
    features: np.ndarray
    selected: int
    target: np.ndarray


class GSRLProposer(GoalProposer):
    """Behaviour goals from the boundary of the dynamic graph (Sec. 3.1-3.2, Alg. 1).

    :param feed: the graph feed (shared with the env wrapper and the replay buffer)
    :param selector: the attention group selector
    :param group_mode: ``"uncertain"`` (UNCERT-N) or ``"neighbour"`` (NEIGH-N)
    :param n_groups: N; 1 = NOGroup
    :param selector_steps: selector gradient steps after each new label
    """

    name = "gsrl"

    def __init__(self, feed: GraphFeed, selector: GroupSelector,
                 group_mode: Literal["uncertain", "neighbour"] = "uncertain",
                 n_groups: int = 3, selector_steps: int = 4):
        super().__init__()
        self.feed = feed
        self.selector = selector
        self.group_mode = group_mode
        self.n_groups = int(n_groups)
        self.selector_steps = int(selector_steps)
        self.snapshot: EpisodeSnapshot | None = None
        self.stats: dict[str, float] = {}

    # ------------------------------------------------------------------ values
    def node_values(self, nodes: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """``V(s, g*)`` for graph nodes (Eq. 4): the critic on each node's stored observation
        and achieved goal, conditioned on the real target ``goal``; one batched pass.

        Without a value function (before the model exists) every value is 0.
        """
        if self.value_fn is None or nodes.size == 0:
            return np.zeros(nodes.size)
        obs, ag = self.feed.graph.representatives(nodes)
        goals = np.repeat(np.asarray(goal, dtype=np.float64)[None, :], nodes.size, axis=0)
        return np.asarray(self.value_fn(obs, ag, goals), dtype=np.float64)

    # ------------------------------------------------------------------ Alg. 1
    def choose(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        self.stats = {}
        self.learn_from_last_episode()                        # Alg. 1 lines 17-18
        graph, feed = self.feed.graph, self.feed
        target = np.asarray(observation["desired_goal"], dtype=np.float64)
        start = feed.start_cell
        assert start is not None, "the feed must record the start state before choose()"
        s_last = feed.last_cell if feed.last_cell is not None else start
        boundary = graph.boundary_array()
        groups = divide_boundary(graph, self.group_mode, self.n_groups, s_last)  # line 3
        nodes = group_candidates(groups)
        values = self.node_values(nodes, target)
        features = group_features(groups, graph, values, s_last, start, nodes=nodes)
        selected = self.selector.select(features) if self.n_groups > 1 else 0
        goal_cell = best_in_group(groups[selected], nodes, values)  # line 4, Eq. (4)
        self.snapshot = EpisodeSnapshot(start, boundary, groups, features, selected, target)
        self.stats.update({"goal/group": float(selected), "goal/epsilon": self.selector.epsilon,
                           "goal/value": float(values[np.searchsorted(nodes, goal_cell)])})
        return graph.representative_goal(goal_cell)

    def learn_from_last_episode(self) -> None:
        """Def. 2 + Eq. (5): hindsight label of the previous episode's groups, selector step.

        The target of the planning path is the highest-value node of the new graph, valued for
        the previous episode's real target; no label when no path reaches it through the
        previous boundary.
        """
        snap = self.snapshot
        if snap is None or self.n_groups < 2:
            return
        graph = self.feed.graph
        nodes = graph.nodes()
        target_node = highest_value_node(nodes, self.node_values(nodes, snap.target))
        if target_node is None:
            return
        g_star = hindsight_optimal_goal(graph, snap.start, target_node, snap.boundary)
        if g_star is None:
            self.stats["goal/label_found"] = 0.0
            return
        label = group_label(snap.groups, g_star)
        self.selector.add_label(snap.features, label, selected=snap.selected)
        loss = self.selector.train_step(self.selector_steps) if self.selector_steps else np.nan
        self.stats.update({"goal/label_found": 1.0,
                           "goal/selector_hit": float(label[snap.selected] > 0),
                           "goal/selector_loss": float(loss)})
