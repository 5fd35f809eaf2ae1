"""GSRL's goal proposer: groups on the graph boundary, attention selector, highest-value goal.

Per episode, reading like Algorithm 1 (the numbers are its lines):

- 17-18 (for the episode that just ended, on the new graph ``G^{e+1}_0``): find the hindsight
  optimal goal ``g_e*`` (Def. 2) on the shortest path to the highest-value node, label the
  groups of episode ``e`` that contain it and train the selector on the label (Eq. 5);
- 3 (for the new episode): divide the boundary ``dG^{e+1}_0`` into ``N`` groups and let the
  attention selector pick one (Eq. 2-3, epsilon-greedy while labels are few);
- 4: the behaviour goal ``g_{e+1}`` is the representative achieved goal of the highest-value
  state of the chosen group (Eq. 4), values from the critic in one batched pass.

That is the paper's algorithm, and all of it with no parts. The mechanisms beyond the paper
(``docs/implementation_details.md``) are parts (:mod:`gsrl.proposers.parts`), each called at
its hook in line 4: score terms add to Eq. (4)'s value, filters rank the candidates before the
score (:func:`gsrl.core.groups.best_in_group`), and a part may pursue another goal this episode
once the candidate is chosen; at the episode's end every part learns whether the goal was
reached.

:meth:`GSRLProposer.choose` is called by the env wrapper at ``reset()``, after the graph feed
has recorded every transition of the finished episode.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from gsrl.core.groups import best_in_group, divide_boundary, group_candidates, group_features
from gsrl.core.hindsight import group_label, highest_value_node, hindsight_optimal_goal
from gsrl.proposers.base import GoalProposer
from gsrl.proposers.graph_feed import GraphFeed
from gsrl.proposers.parts.base import Choice, Part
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
    :param parts: the mechanisms beyond the paper, in the order of
        :data:`gsrl.proposers.parts.PARTS` (none: the paper's goal choice)
    """

    name = "gsrl"

    def __init__(self, feed: GraphFeed, selector: GroupSelector,
                 group_mode: Literal["uncertain", "neighbour"] = "uncertain",
                 n_groups: int = 3, selector_steps: int = 4, parts: Sequence[Part] = ()):
        super().__init__()
        self.feed = feed
        self.selector = selector
        self.group_mode = group_mode
        self.n_groups = int(n_groups)
        self.selector_steps = int(selector_steps)
        self.parts = list(parts)
        self.snapshot: EpisodeSnapshot | None = None
        self.stats: dict[str, float] = {}
        self.goal_cell: int | None = None
        """the chosen candidate this episode pursues (``None``: another goal, or none yet)"""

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

    def episode_end(self, info: dict[str, Any]) -> None:
        reached = int(info.get("behaviour_goal_reached_at", -1)) >= 0
        for part in self.parts:
            part.episode_end(reached, self.goal_cell)
        self.goal_cell = None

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
        selected = self.selector.select(features) if self.n_groups > 1 else 0   # Eq. (3)
        self.snapshot = EpisodeSnapshot(start, boundary, groups, features, selected, target)
        choice = Choice(graph, feed.discretiser, nodes, values, groups[selected], s_last, start,
                        target, self.stats)
        choice.cell = self.best_candidate(choice)              # line 4, Eq. (4)
        self.stats.update({"goal/group": float(selected), "goal/epsilon": self.selector.epsilon,
                           "goal/value": choice.value_of(choice.cell)})
        other = None
        for part in self.parts:                                 # every part sees the choice
            goal = part.chosen(choice)
            other = goal if other is None else other
        self.goal_cell = choice.cell if other is None else None
        return graph.representative_goal(choice.cell) if other is None else other

    def best_candidate(self, choice: Choice) -> int:
        """Line 4: the chosen group's best candidate. Eq. (4)'s value plus the parts' score
        terms is the score; the parts' filters rank the candidates before it, in the order of
        the parts (:func:`gsrl.core.groups.best_in_group`)."""
        scores = choice.values
        for part in self.parts:
            scores = part.score(choice, scores)
        verdicts = [v for v in (part.verdict(choice) for part in self.parts) if v is not None]
        return best_in_group(choice.group, choice.nodes, scores, verdicts)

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
