"""GSRL's goal proposer: groups on the graph boundary, attention selector, highest-value goal.

Per episode, reading like Algorithm 1 (the numbers are its lines):

- 17-18 (for the episode that just ended, on the new graph ``G^{e+1}_0``): find the hindsight
  optimal goal ``g_e*`` (Def. 2) on the shortest path to the highest-value node, label the
  groups of episode ``e`` that contain it and train the selector on the label (Eq. 5);
- 3 (for the new episode): divide the boundary ``dG^{e+1}_0`` into ``N`` groups and let the
  attention selector pick one (Eq. 2-3, epsilon-greedy while labels are few);
- 4: the behaviour goal ``g_{e+1}`` is the representative achieved goal of the highest-value
  state of the chosen group (Eq. 4), values from the critic in one batched pass.

Beyond the paper (``docs/implementation_details.md``), switches of the goal choice:
``last="boundary"`` keeps ``s_last`` a candidate only while it is still on the boundary (it
stays appended to every group, so the selector's features are unchanged); and with a ``reach``
cutoff only candidates deemed reachable from the episode's start are scored (the most reachable
one when none is), the cutoff following the agent's success on its own behaviour goals: a
:class:`~gsrl.core.curriculum.HopCutoff` asks the graph, ``hops(s_0 -> g) <= H``
(``gsrl.reach=hops``). With ``target_share`` > 0, once the real
target's cell is a node of the graph (the agent has been there), that share of episodes
pursues the real target itself instead (``gsrl.target_share``), so the policy practises the
task it is evaluated on as soon as exploration has found it (OMEGA's idea, Pitis et al. 2020,
on the graph). With ``give_up`` = k > 0, a cell chosen as the behaviour goal and missed k
episodes in a row ranks below every other candidate until it is reached again
(``gsrl.give_up``): a goal the policy cannot get to stops being proposed forever. With
``depth`` = w > 0 every candidate's score gains ``w * hops(s_0 -> g)``
(:func:`~gsrl.core.groups.depth_scores`, ``gsrl.depth``): deeper into the maze along recorded
transitions beats straight-line value.

Both happen in :meth:`GSRLProposer.choose`, called by the env wrapper at ``reset()``, after the
graph feed has recorded every transition of the finished episode.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from gsrl.core.curriculum import HopCutoff
from gsrl.core.groups import (
    best_in_group,
    depth_scores,
    divide_boundary,
    group_candidates,
    group_features,
)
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
    :param last: ``"always"`` (the paper: ``s_last`` is a candidate of every group) or
        ``"boundary"`` (only while ``s_last`` is on the boundary)
    :param reach: reachability cutoff on graph hops (None: every candidate, the paper)
    :param target_share: probability of pursuing the real target itself once its cell is a
        graph node (0 = the paper: always Eq. 4)
    :param give_up: consecutive misses after which a goal cell ranks last (0 = never)
    :param depth: weight of the graph-depth bonus ``hops(s_0 -> g)`` of the goal score
        (0 = Eq. 4)
    :param seed: seed of the target-share draws
    """

    name = "gsrl"

    def __init__(self, feed: GraphFeed, selector: GroupSelector,
                 group_mode: Literal["uncertain", "neighbour"] = "uncertain",
                 n_groups: int = 3, selector_steps: int = 4,
                 last: Literal["always", "boundary"] = "always",
                 reach: HopCutoff | None = None, target_share: float = 0.0,
                 give_up: int = 0, depth: float = 0.0, seed: int | None = None):
        super().__init__()
        if depth < 0:
            raise ValueError(f"depth must be >= 0, got {depth}")
        self.depth = float(depth)
        if give_up < 0:
            raise ValueError(f"give_up must be >= 0, got {give_up}")
        self.give_up = int(give_up)
        self.misses: dict[int, int] = {}  # goal cell -> consecutive episodes it was missed
        self._goal_cell: int | None = None  # this episode's goal cell (None: the target)
        if not 0.0 <= target_share <= 1.0:
            raise ValueError(f"target_share must be in [0, 1], got {target_share}")
        self.target_share = float(target_share)
        self.rng = np.random.default_rng(seed)
        if last not in ("always", "boundary"):
            raise ValueError(f"last must be 'always' or 'boundary', got {last!r}")
        self.last = last
        self.reach = reach
        self._chose = False  # this episode's goal was scored (its outcome trains the cutoff)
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

    def reach_values(self, nodes: np.ndarray, hops: dict[int, int] | None = None
                     ) -> np.ndarray:
        """How reachable each node is from the episode's start: ``-hops(s_0 -> node)`` along
        the graph (-1e6 when no path; ``hops``: the start's BFS if already computed)."""
        start = self.feed.start_cell
        if hops is None:
            hops = self.feed.graph.bfs_hops(start) if start is not None else {}
        return -np.fromiter((hops.get(c, 1e6) for c in nodes.tolist()), dtype=np.float64,
                            count=nodes.size)

    def episode_end(self, info: dict[str, Any]) -> None:
        reached = int(info.get("behaviour_goal_reached_at", -1)) >= 0
        if self.reach is not None and self._chose:
            self.reach.record(float(reached))
        self._chose = False
        if self.give_up and self._goal_cell is not None:
            if reached:
                self.misses.pop(self._goal_cell, None)
            else:
                self.misses[self._goal_cell] = self.misses.get(self._goal_cell, 0) + 1
        self._goal_cell = None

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
        scores = values
        hops: dict[int, int] | None = None
        if self.depth > 0:  # deeper along recorded transitions beats straight-line value
            hops = graph.bfs_hops(start)
            depths = np.fromiter((hops.get(c, 0) for c in nodes.tolist()), dtype=np.float64,
                                 count=nodes.size)
            scores = depth_scores(scores, depths, self.depth)
        if self.reach is not None:
            v0 = self.reach_values(nodes, hops)
            cutoff = self.reach.update(float(v0.min()))
            reachable = v0 >= cutoff
            # unreachable candidates rank below every reachable one, by reachability
            scores = np.where(reachable, scores, -1e9 + v0)
            self.stats.update({"goal/cutoff": cutoff,
                               "goal/reachable": float(reachable.mean())})
            self._chose = True
        if self.give_up:  # goals missed give_up times in a row rank below every other
            given_up = np.fromiter((self.misses.get(c, 0) >= self.give_up
                                    for c in nodes.tolist()), dtype=bool, count=nodes.size)
            scores = np.where(given_up, scores - 1e12, scores)
            self.stats["goal/given_up"] = float(given_up.sum())
        with_last = self.last == "always" or graph.in_boundary(s_last)
        group = groups[selected]
        goal_cell = best_in_group(group, nodes, scores, with_last)  # line 4, Eq. (4)
        self.snapshot = EpisodeSnapshot(start, boundary, groups, features, selected, target)
        self.stats.update({"goal/group": float(selected), "goal/epsilon": self.selector.epsilon,
                           "goal/value": float(values[np.searchsorted(nodes, goal_cell)])})
        if self.depth > 0:
            self.stats["goal/depth"] = float(depths[np.searchsorted(nodes, goal_cell)])
        if self.target_share > 0 and self.pursue_target(target):
            self._chose = False  # not a curriculum goal: its outcome does not move the cutoff
            return target.copy()
        self._goal_cell = goal_cell
        return graph.representative_goal(goal_cell)

    def pursue_target(self, target: np.ndarray) -> bool:
        """Whether this episode pursues the real target ``g*`` itself (``target_share``): a
        draw with that probability, made only once ``g*``'s cell is a graph node. Logged as
        ``goal/target_pursued`` (and ``goal/target_known``)."""
        known = int(self.feed.discretiser(target)) in self.feed.graph
        pursue = known and bool(self.rng.random() < self.target_share)
        self.stats.update({"goal/target_known": float(known),
                           "goal/target_pursued": float(pursue)})
        return pursue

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
