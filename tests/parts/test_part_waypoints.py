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
           to_target: bool = True) -> tuple[WaypointWrapper, BehaviourGoalWrapper, GraphFeed]:
    base = make_env("PointMaze-U-Far", max_episode_steps=steps)
    feed = u_far_feed(base.reset(seed=0)[0]["achieved_goal"].astype(np.float64))
    behaviour = BehaviourGoalWrapper(base, FixedGoal(goal), feed)
    env = Waypoints(4, to_target=to_target).wrap_train(behaviour, behaviour)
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


def test_settings() -> None:
    with pytest.raises(ValueError, match="waypoint_hops"):
        Waypoints(0)
