"""gsrl.waypoint_hops: the training env shows waypoints along the graph; the wrapper reads the
behaviour-goal wrapper through its public API (pursues_target, add_report)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from gsrl.envs.presets import make_env
from gsrl.proposers.graph_feed import GraphFeed
from gsrl.proposers.parts.waypoints import Waypoints
from gsrl.sb3.wrappers import BehaviourGoalWrapper, WaypointWrapper
from maze_walks import FixedGoal


def _stack(u_far_feed: Callable[[np.ndarray], GraphFeed], goal: np.ndarray, steps: int,
           to_target: bool = True, store_target: bool = False
           ) -> tuple[WaypointWrapper, BehaviourGoalWrapper, GraphFeed]:
    base = make_env("PointMaze-U-Far", max_episode_steps=steps)
    feed = u_far_feed(base.reset(seed=0)[0]["achieved_goal"].astype(np.float64))
    behaviour = BehaviourGoalWrapper(base, FixedGoal(goal), feed)
    env = Waypoints(4, to_target=to_target, store_target=store_target).wrap_train(
        behaviour, behaviour)
    assert isinstance(env, WaypointWrapper) and env.behaviour is behaviour
    return env, behaviour, feed


def test_the_episodes_goal_report_counts_the_waypoint_steps(
        u_far_feed: Callable[[np.ndarray], GraphFeed]) -> None:
    """Standing still 12 steps with a far goal (the U's far end, next to the target): every
    step acts for the first waypoint."""
    env, behaviour, _ = _stack(u_far_feed, np.array([3.5, 12.5]), steps=12)
    env.reset(seed=0)
    assert env.route.aim is not None and not behaviour.pursues_target
    done, steps = False, 0
    while not done:
        _, _, terminated, truncated, info = env.step(np.zeros(2, np.float32))
        done, steps = terminated or truncated, steps + 1
    assert steps == 12 and info["goal_report"]["goal/waypoint_steps"] == 12.0
    assert set(info["goal_report"]) >= {"goal/is_s_last", "goal/on_boundary"}


def test_an_episode_pursuing_the_target_gets_none_with_to_target_false(
        u_far_feed: Callable[[np.ndarray], GraphFeed]) -> None:
    target = make_env("PointMaze-U-Far").reset(seed=0)[0]["desired_goal"].astype(np.float64)
    env, behaviour, _ = _stack(u_far_feed, target, steps=5, to_target=False)
    obs, _ = env.reset(seed=0)
    assert behaviour.pursues_target and env.route.aim is None
    np.testing.assert_allclose(obs["desired_goal"], target, atol=1e-6)
    for _ in range(5):
        *_, info = env.step(np.zeros(2, np.float32))
    assert info["goal_report"]["goal/waypoint_steps"] == 0.0


def test_target_route_follows_waypoints_and_stores_the_target(
        u_far_feed: Callable[[np.ndarray], GraphFeed]) -> None:
    """gsrl.target_route: an episode pursuing the real target is shown waypoints (even with
    to_target=False), and each step's info says to store the target and its reward: -1 while
    the agent stands at the start, far from it, while the waypoint 4 hops ahead is shown."""
    from gsrl.sb3.her_buffer import stored_goals

    target = make_env("PointMaze-U-Far").reset(seed=0)[0]["desired_goal"].astype(np.float64)
    env, behaviour, feed = _stack(u_far_feed, target, steps=5, to_target=False,
                                  store_target=True)
    obs, _ = env.reset(seed=0)
    assert behaviour.pursues_target and env.route.aim is not None
    waypoint = obs["desired_goal"].copy()
    assert feed.discretiser(waypoint) != feed.discretiser(target)
    for _ in range(5):
        next_obs, _, _, _, info = env.step(np.zeros(2, np.float32))
        np.testing.assert_allclose(info["stored_goal"], target, atol=1e-6)
        assert info["stored_reward"] == -1.0
        np.testing.assert_array_equal(next_obs["desired_goal"], waypoint)
    assert info["goal_report"]["goal/waypoint_steps"] == 5.0
    # an exploration episode's steps store what the policy saw
    env, behaviour, _ = _stack(u_far_feed, np.array([3.5, 12.5]), steps=3, store_target=True)
    env.reset(seed=0)
    *_, info = env.step(np.zeros(2, np.float32))
    assert not behaviour.pursues_target and "stored_goal" not in info
    # and the buffer's view: row 1 takes the stored goal and reward, row 0 and the inputs stay
    obs2 = {"desired_goal": np.array([[1.0, 1.0], [2.0, 2.0]]), "observation": np.zeros((2, 2))}
    stored, stored_next, rewards = stored_goals(
        obs2, {**obs2}, np.array([0.0, 0.0]),
        [{}, {"stored_goal": np.array([9.0, 8.0]), "stored_reward": -1.0}])
    np.testing.assert_array_equal(stored["desired_goal"], [[1, 1], [9, 8]])
    np.testing.assert_array_equal(stored_next["desired_goal"], [[1, 1], [9, 8]])
    np.testing.assert_array_equal(rewards, [0.0, -1.0])
    np.testing.assert_array_equal(obs2["desired_goal"], [[1, 1], [2, 2]])


def test_settings() -> None:
    from gsrl.config import ConfigError, build_config

    with pytest.raises(ValueError, match="waypoint_hops"):
        Waypoints(0)
    with pytest.raises(ConfigError, match=r"target_route=true needs gsrl\.waypoint_hops >= 1"):
        build_config(sets=["env=PointMaze-U-Far", "gsrl.target_route=true",
                           "gsrl.waypoint_hops=0", "gsrl.eval_waypoints=false"])


def test_the_agents_replay_buffer_stores_the_target_it_is_told_to() -> None:
    import dataclasses

    from gsrl.agent import make_agent
    from gsrl.config import TrainConfig

    agent = make_agent("PointMaze-U-Far", TrainConfig(
        buffer_size=400, net_arch=(8,), progress_bar=False, threads=1,
        gsrl=dataclasses.replace(TrainConfig().gsrl, target_route=True)))
    part = next(p for p in agent.proposer.parts if isinstance(p, Waypoints))
    assert part.store_target and part.to_target is False
    obs = {"observation": np.array([[1.0, 2.0]], np.float32),
           "achieved_goal": np.array([[1.0, 2.0]], np.float32),
           "desired_goal": np.array([[5.0, 5.0]], np.float32)}
    buffer = agent.model.replay_buffer
    buffer.add(obs, obs, np.zeros((1, 2), np.float32), np.array([0.0]), np.array([False]),
               [{"stored_goal": np.array([2.5, 12.5]), "stored_reward": -1.0}])
    np.testing.assert_array_equal(buffer.observations["desired_goal"][0, 0], [2.5, 12.5])
    np.testing.assert_array_equal(buffer.next_observations["desired_goal"][0, 0], [2.5, 12.5])
    assert buffer.rewards[0, 0] == -1.0
