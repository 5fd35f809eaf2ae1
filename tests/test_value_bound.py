"""value_bound=map: the map's upper bound on the critic's TD targets, by hand and in a run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch as th

from gsrl.config import ConfigError, TrainConfig
from gsrl.core.discretiser import UniformDiscretiser
from gsrl.core.graph import TransitionGraph
from gsrl.core.value_bound import value_upper_bound
from gsrl.proposers.graph_feed import GraphFeed
from gsrl.sb3.her_update import map_bounded_target
from gsrl.sb3.map_bound import MapValueBound
from tiny_runs import tiny_her_run


def test_the_bound_by_hand() -> None:
    # gamma 0.5, slack 1: 3 hops -> 2 steps: -(1 + 0.5) = -1.5; 1 and 0 hops -> 0 steps: 0
    np.testing.assert_allclose(value_upper_bound(np.array([3, 1, 0, -1]), 0.5, 1),
                               [-1.5, 0.0, 0.0, np.inf])   # no route: no bound
    # slack 0, gamma 0.9, 2 hops: -(1 + 0.9) = -1.9
    np.testing.assert_allclose(value_upper_bound(np.array([2]), 0.9, 0), [-1.9])
    # 0/1 rewards (Gymnasium-Robotics' mazes): reached in k steps, then 1 per step
    np.testing.assert_allclose(value_upper_bound(np.array([3, 1]), 0.5, 1, (0.0, 1.0)),
                               [0.5, 2.0])
    for gamma, slack in ((1.0, 1), (0.0, 1), (0.9, -1)):
        with pytest.raises(ValueError):
            value_upper_bound(np.array([1]), gamma, slack)


def _line_feed() -> GraphFeed:
    """Unit cells over [0, 4] x [0, 2] (used: y = 0.5); transitions 0 -> 1 -> 2 -> 3 and 3 -> 2
    between the cells of x = 0.5 .. 3.5."""
    feed = GraphFeed(UniformDiscretiser([0, 0], [4, 2], [4, 2]),
                     TransitionGraph("continuous", max_degree=9), discrete_actions=False)
    p = {x: np.array([x + 0.5, 0.5], dtype=np.float32) for x in range(4)}
    for u, v in ((0, 1), (1, 2), (2, 3), (3, 2)):
        feed.graph.add_transition(int(feed.discretiser(p[u])), int(feed.discretiser(p[v])))
    return feed


def _at(*xs: float) -> np.ndarray:
    return np.array([[x, 0.5] for x in xs], dtype=np.float32)


def test_hops_follow_the_graphs_directed_edges() -> None:
    feed = _line_feed()
    bound = MapValueBound(feed, gamma=0.5, slack=0)
    # 0 -> 3: 3 hops; 3 -> 2: 1; 3 -> 0: no route on the map; 0 -> a cell off the map
    # ((0.5, 1.5), never visited); within one cell: 0
    goals = _at(3.5, 2.5, 0.5, 0.5, 1.7)
    goals[3, 1] = 1.5
    hops = bound.hops(_at(0.5, 3.5, 3.5, 0.5, 1.2), goals)
    np.testing.assert_array_equal(hops, [3, 1, -1, -1, 0])
    np.testing.assert_allclose(bound.bounds(_at(0.5, 3.5), _at(3.5, 0.5)),
                               [-(1 + 0.5 + 0.25), np.inf])
    # the graph grows: 2 -> 1 -> 0 gives 3 -> 0 a route of 3 hops (the hops are recomputed)
    c = [int(feed.discretiser(p)) for p in _at(0.5, 1.5, 2.5)]
    feed.graph.add_transition(c[2], c[1])
    feed.graph.add_transition(c[1], c[0])
    np.testing.assert_array_equal(bound.hops(_at(3.5), _at(0.5)), [3])


def test_the_td_target_is_clipped_to_the_bound_by_hand() -> None:
    target = th.tensor([[-0.5], [-3.0], [-1.0], [0.5], [0.5]])
    rewards = th.tensor([[-1.0], [-1.0], [-1.0], [-1.0], [-1.0]])
    dones = th.tensor([[0.0], [0.0], [1.0], [0.0], [1.0]])
    upper = th.tensor([[-2.0], [-2.0], [-2.0], [np.inf], [np.inf]])
    # bound r + 0.5 (1 - d) upper = -2, -2, -1 (a terminal transition: r only), none, none
    clipped, cut = map_bounded_target(target, rewards, dones, 0.5, upper)
    assert clipped.flatten().tolist() == [-2.0, -3.0, -1.0, 0.5, 0.5]
    assert cut is not None and cut.flatten().tolist() == [True, False, False, False, False]
    same, none = map_bounded_target(target, rewards, dones, 0.5, None)
    assert same is target and none is None


def test_a_run_with_the_bound(tmp_path: Path) -> None:
    """With no slack the bound lowers a share of the TD targets, logged, and the critic learns
    something else than without it."""
    off = tiny_her_run(tmp_path, "off")
    tight = tiny_her_run(tmp_path, "tight", value_bound="map", value_bound_slack=0)

    def losses(rows: list[dict[str, str]]) -> list[str]:
        return [r["train/critic_loss"] for r in rows if r.get("train/critic_loss")]

    cuts = [float(r["train/value_bound_cut"]) for r in tight if r.get("train/value_bound_cut")]
    assert cuts and max(cuts) > 0.0 and all(0.0 <= c <= 1.0 for c in cuts)
    assert losses(off) and losses(tight) != losses(off)
    assert not any(r.get("train/value_bound_cut") for r in off)


def test_a_batch_carries_the_maps_bound_of_each_transition() -> None:
    """Each sampled transition's bound is the one of its hops on the graph, computed here by
    the graph's own BFS; and the bound draws nothing: the same batch as without it."""
    from gsrl.agent import make_agent

    def agent(bound: str):  # type: ignore[no-untyped-def]
        config = TrainConfig(algo="her", value_bound=bound, value_bound_slack=1,
                             learning_starts=10_000, buffer_size=5_000, net_arch=(16, 16),
                             progress_bar=False, threads=1)
        a = make_agent("PointMaze-U", config)
        a.model.learn(600)   # three episodes of random actions (before learning_starts)
        return a

    bounded, plain = agent("map"), agent("none")
    np.random.seed(3)  # noqa: NPY002 - SB3's sampling uses numpy's global generator
    data = bounded.model.replay_buffer.sample(64)
    np.random.seed(3)  # noqa: NPY002
    same = plain.model.replay_buffer.sample(64)
    for k in data.observations:
        assert th.equal(data.observations[k], same.observations[k])
    assert getattr(same, "next_value_upper", None) is None
    upper = data.next_value_upper
    assert upper is not None and upper.shape == (64, 1)

    feed = bounded.feed
    assert feed is not None
    reached = data.next_observations["achieved_goal"].numpy()   # raw: no normaliser here
    goals = bounded.model.replay_buffer.phase_goals()[-64:]
    np.testing.assert_allclose(goals, data.observations["desired_goal"].numpy(), rtol=1e-6)
    hops = []
    for a, g in zip(reached, goals, strict=True):
        src, dst = int(feed.discretiser(a)), int(feed.discretiser(g))
        hops.append(feed.graph.bfs_hops(src).get(dst, -1) if src in feed.graph else -1)
    expected = value_upper_bound(np.array(hops), bounded.config.gamma, 1)
    np.testing.assert_allclose(upper.numpy().reshape(-1), expected, rtol=1e-6)
    assert max(hops) >= 3   # some transitions are bounded below 0 ...
    assert np.all(expected[np.array(hops) >= 2] < 0)   # ... and those bounds are negative


def test_the_bound_needs_an_actor_critic_with_hers_update() -> None:
    with pytest.raises(ConfigError, match="value_bound=map needs backbone ddpg or td3"):
        from gsrl.agent import make_agent
        make_agent("PointMaze-U", TrainConfig(algo="her", value_bound="map", backbone="sac"))
