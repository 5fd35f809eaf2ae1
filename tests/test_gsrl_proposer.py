"""GSRLProposer (Alg. 1 lines 3-4, 17-18) on hand-built graphs, and the graph feed through the
env wrapper."""

from __future__ import annotations

import itertools

import numpy as np

from gsrl.core.discretiser import UniformDiscretiser
from gsrl.core.graph import TransitionGraph
from gsrl.core.groups import N_GROUP_FEATURES
from gsrl.envs.presets import make_env
from gsrl.proposers.base import GoalProposer
from gsrl.proposers.graph_feed import GraphFeed
from gsrl.proposers.gsrl import GSRLProposer
from gsrl.sb3.wrappers import BehaviourGoalWrapper
from gsrl.selector import GroupSelector

TARGET = np.array([14.5, 0.5], dtype=np.float32)
FAVOURITE = np.array([2.5, 0.5])


def _value(obs: np.ndarray, ag: np.ndarray, goals: np.ndarray) -> np.ndarray:
    """A fake critic: states near (2.5, 0.5) are worth most, whatever the goal."""
    assert obs.shape == ag.shape == goals.shape
    return -np.linalg.norm(ag - FAVOURITE, axis=1)


def _walk(feed: GraphFeed, points: list[tuple[float, float]]) -> None:
    feed.start_episode({"observation": np.array(points[0]), "achieved_goal": np.array(points[0])})
    for p in points[1:]:
        feed.step(np.zeros(2), {"observation": np.array(p), "achieved_goal": np.array(p)})


def _proposer(n_groups: int) -> GSRLProposer:
    feed = GraphFeed(UniformDiscretiser([0, 0], [15, 15], 15),
                     TransitionGraph("continuous", max_degree=9), discrete_actions=False)
    proposer = GSRLProposer(feed, GroupSelector(N_GROUP_FEATURES, seed=0), "uncertain",
                            n_groups, selector_steps=1)
    proposer.set_value_function(_value)
    return proposer


def _reset_obs(point: tuple[float, float]) -> dict[str, np.ndarray]:
    p = np.array(point, np.float32)
    return {"observation": p, "achieved_goal": p.copy(), "desired_goal": TARGET}


def test_nogroup_goal_is_the_highest_value_boundary_state() -> None:
    proposer = _proposer(n_groups=1)
    _walk(proposer.feed, [(0.5 + x, 0.5) for x in range(6)])  # cells (0,0) .. (5,0)
    proposer.feed.start_episode(_reset_obs((0.5, 0.5)))
    goal = proposer.propose(_reset_obs((0.5, 0.5)))
    np.testing.assert_array_equal(goal, [2.5, 0.5])  # Eq. (4): argmax V over the boundary
    assert goal.dtype == np.float32
    assert proposer.stats["goal/group"] == 0.0


def test_goal_is_the_best_state_of_the_selected_group_and_s_last_is_in_every_group() -> None:
    proposer = _proposer(n_groups=3)
    _walk(proposer.feed, [(0.5 + x, 0.5) for x in range(6)])
    proposer.feed.start_episode(_reset_obs((0.5, 0.5)))
    goal = proposer.propose(_reset_obs((0.5, 0.5)))
    snap = proposer.snapshot
    assert snap is not None
    s_last = int(proposer.feed.discretiser(np.array([5.5, 0.5])))
    assert all(group[-1] == s_last for group in snap.groups)
    # a straight walk: every cell has out-degree 1 (uncertainty 8) but the last (uncertainty 9),
    # so C_1 = C_2 = {s_last} and C_3 holds the rest of the boundary
    assert [len(g) for g in snap.groups] == [1, 1, 6]
    expected = [5.5, 0.5] if snap.selected < 2 else [2.5, 0.5]
    np.testing.assert_array_equal(goal, expected)
    assert snap.features.shape == (3, N_GROUP_FEATURES)


def test_hindsight_label_of_the_previous_episode_trains_the_selector() -> None:
    proposer = _proposer(n_groups=3)
    _walk(proposer.feed, [(0.5 + x, 0.5) for x in range(6)])
    proposer.feed.start_episode(_reset_obs((0.5, 0.5)))
    proposer.propose(_reset_obs((0.5, 0.5)))
    selected = proposer.snapshot.selected
    # episode e walks up the left column; then episode e+1 starts
    _walk(proposer.feed, [(0.5, 0.5 + y) for y in range(5)])
    proposer.feed.start_episode(_reset_obs((0.5, 0.5)))
    proposer.propose(_reset_obs((0.5, 0.5)))
    # highest-value node of G^{e+1} is (2, 0); the path (0,0) -> (1,0) -> (2,0) meets episode
    # e's boundary first (walking back) at (2, 0), which only C_3 holds: label [0, 0, 1]
    assert proposer.selector.n_labels == 1
    np.testing.assert_array_equal(proposer.selector._ys[-1], [0, 0, 1])
    assert proposer.stats["goal/selector_hit"] == float(selected == 2)
    assert np.isfinite(proposer.stats["goal/selector_loss"])


class _Recorder(GoalProposer):
    def __init__(self, feed: GraphFeed) -> None:
        super().__init__()
        self.feed = feed
        self.edges_at_reset: list[int] = []

    def choose(self, observation):
        self.edges_at_reset.append(self.feed.graph.n_edges)
        return observation["desired_goal"]


def test_feed_holds_every_transition_of_the_episode_when_the_next_goal_is_chosen() -> None:
    feed = GraphFeed(UniformDiscretiser([0, 0], [15, 15], 20),
                     TransitionGraph("continuous", max_degree=25), discrete_actions=False)
    recorder = _Recorder(feed)
    env = BehaviourGoalWrapper(make_env("PointMaze-U"), recorder, feed)
    obs, _ = env.reset(seed=0)
    cells = [int(feed.discretiser(obs["achieved_goal"]))]
    rng = np.random.default_rng(0)
    truncated = False
    while not truncated:
        obs, _, _, truncated, _ = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        cells.append(int(feed.discretiser(obs["achieved_goal"])))
    env.reset()
    edges = set(itertools.pairwise(cells))
    assert feed.graph.n_nodes == len(set(cells))
    assert feed.graph.n_edges == len(edges)
    assert recorder.edges_at_reset == [0, len(edges)]  # the final transition is in G^{e+1}_0
    assert feed.last_cell == cells[-1]
