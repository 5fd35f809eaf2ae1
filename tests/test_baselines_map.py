"""MAP (Huang et al. 2019): farthest point sampling, critic values -> steps, edge pruning and
shortest paths on toy landmark sets with known distances, the subgoal choice, and the wrapper
that keeps success on the real target."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from gsrl.baselines._buffer import array_source
from gsrl.baselines.map import (
    TARGET,
    LandmarkPlanner,
    PlannerWrapper,
    choose_subgoal,
    distances_to_target,
    farthest_point_sampling,
    prune_edges,
    steps_from_values,
)
from gsrl.envs.presets import make_env

GAMMA = 0.98
INF = np.inf


def _value(steps: np.ndarray) -> np.ndarray:
    """The discounted value of a -1-per-step path of ``steps`` steps."""
    return -(1 - GAMMA ** np.asarray(steps, dtype=np.float64)) / (1 - GAMMA)


def test_farthest_point_sampling_on_a_line() -> None:
    points = np.array([[0.0], [1.0], [10.0], [4.0]])
    # start at 0; 10 is farthest (100); then 4 (min(16, 36) = 16 beats 1's 1)
    assert farthest_point_sampling(points, 3).tolist() == [0, 2, 3]
    assert farthest_point_sampling(points, 10).tolist() == [0, 2, 3, 1]
    assert farthest_point_sampling(np.zeros((3, 2)), 3).tolist() == [0]  # duplicates stop it


def test_steps_invert_the_discounted_value() -> None:
    d = steps_from_values(_value([0.0, 1.0, 5.0, 37.0]), GAMMA)
    assert d == pytest.approx([0.0, 1.0, 5.0, 37.0])
    assert steps_from_values(np.array([0.3, -1 / (1 - GAMMA), -60.0]), GAMMA).tolist() == \
        [0.0, INF, INF]


# nodes A, B, C and the target T (last): a chain A -3-> B -3-> C -3-> T, plus long shortcuts
CHAIN = np.array([
    #  A    B    C     T
    [0.0, 3.0, 6.0, 12.0],   # from A
    [3.0, 0.0, 3.0, 8.0],    # from B
    [6.0, 3.0, 0.0, 3.0],    # from C
    [INF, INF, INF, 0.0],    # the target is never a source
])


def test_pruning_removes_long_edges_but_keeps_the_nearest_neighbour() -> None:
    pruned = prune_edges(CHAIN, cutoff=4.0)
    assert np.isinf(pruned[0, 2]) and np.isinf(pruned[0, 3]) and np.isinf(pruned[1, 3])
    assert pruned[0, 1] == 3.0 and pruned[2, 3] == 3.0
    assert np.isinf(np.diag(pruned)).all()
    # B's only incoming edge (7) is longer than the cutoff: kept, so B stays reachable
    lone = np.array([[0.0, 7.0, INF], [7.0, 0.0, 2.0], [INF, INF, 0.0]])
    assert prune_edges(lone, cutoff=4.0)[0, 1] == 7.0


def test_shortest_paths_to_the_target() -> None:
    to_target = distances_to_target(prune_edges(CHAIN, cutoff=4.0))
    assert to_target == pytest.approx([9.0, 6.0, 3.0, 0.0])  # A->B->C->T, not A->T (12)
    cut = prune_edges(CHAIN, cutoff=4.0)
    cut[2, 3] = cut[1, 3] = INF
    assert np.isinf(distances_to_target(cut)[:3]).all()


def test_subgoal_is_the_next_landmark_on_the_shortest_path() -> None:
    to_target = np.array([9.0, 6.0, 3.0, 0.0])
    # the target is 10.5 steps away (> 10): plan; only A is within 4 steps -> A
    assert choose_subgoal(np.array([1.0, 5.0, 8.0, 10.5]), to_target, 4.0, 10.0) == 0
    # A and B both in reach: via B is 3 + 6 = 9 < 1 + 9 -> B
    assert choose_subgoal(np.array([1.0, 3.0, 8.0, 12.0]), to_target, 4.0, 10.0) == 1
    # the target is near: go straight there
    assert choose_subgoal(np.array([1.0, 3.0, 8.0, 9.0]), to_target, 4.0, 10.0) == TARGET
    # nothing in reach: the best total over all landmarks (C: 8 + 3)
    assert choose_subgoal(np.array([6.0, 7.0, 8.0, 12.0]), to_target, 4.0, 10.0) == 2
    # with heat, one landmark in reach is the only possible sample
    rng = np.random.default_rng(0)
    assert choose_subgoal(np.array([1.0, 5.0, 8.0, 10.5]), to_target, 4.0, 10.0, 0.9, rng) == 0


def test_sampled_subgoals_favour_short_paths() -> None:
    rng = np.random.default_rng(0)
    picks = [choose_subgoal(np.array([1.0, 3.0, 8.0, 12.0]), np.array([9.0, 6.0, 3.0, 0.0]),
                            4.0, 10.0, heat=0.9, rng=rng) for _ in range(400)]
    # totals 10 (A) and 9 (B): P(B) = 1 / (1 + exp(-0.9)) = 0.71
    assert np.mean(np.asarray(picks) == 1) == pytest.approx(0.711, abs=0.06)


def _line_planner(**kwargs: Any) -> LandmarkPlanner:
    """States 0, 2, ..., 20 on a line, a critic that knows the true number of steps |dx|."""
    xs = np.arange(0, 21, 2, dtype=np.float64)[:, None]

    def value(obs: np.ndarray, ag: np.ndarray, goals: np.ndarray) -> np.ndarray:
        return _value(np.abs(goals[:, 0] - ag[:, 0]))

    return LandmarkPlanner(value, array_source(xs, xs), gamma=GAMMA, **kwargs)


def test_planner_on_a_line_heads_for_the_next_landmark() -> None:
    planner = _line_planner(n_landmarks=11, initial_samples=500, cutoff=5.0, far=10.0, heat=0.0)
    target = np.array([20.0])
    assert planner.plan(target)
    assert planner.landmarks is not None and planner.to_target is not None
    # 500 draws of the 11 states: FPS keeps each once (duplicates are within eps); + the target
    assert sorted(planner.landmarks[:-1, 0].tolist()) == list(range(0, 21, 2))
    # edges of 2 and 4 steps survive the cutoff of 5: D(l) = 20 - l
    assert planner.to_target == pytest.approx(20.0 - planner.landmarks[:, 0])
    at_zero = {"observation": np.array([0.0]), "achieved_goal": np.array([0.0])}
    # in reach (<= 5): the landmarks at 0, 2 and 4, all on a 20-step path: the one nearest the
    # target
    assert planner.subgoal(at_zero, target) == pytest.approx([4.0])
    near = {"observation": np.array([12.0]), "achieved_goal": np.array([12.0])}
    assert planner.subgoal(near, target) == pytest.approx([20.0])  # 8 <= 10: the target


def test_planner_without_critic_or_states_passes_the_target_through() -> None:
    planner = LandmarkPlanner()
    target = np.array([3.0, 4.0])
    assert not planner.plan(target)
    obs = {"observation": np.zeros(2), "achieved_goal": np.zeros(2)}
    assert planner.subgoal(obs, target) is target


class _FixedPlanner(LandmarkPlanner):
    """Always proposes the subgoal (1, 1)."""

    def plan(self, target: np.ndarray) -> bool:
        self.planned_for = np.array(target)
        return True

    def subgoal(self, observation: dict[str, np.ndarray], target: np.ndarray) -> np.ndarray:
        return np.array([1.0, 1.0])


@pytest.mark.parametrize("relabel", [False, True])
def test_wrapper_feeds_subgoals_but_judges_the_real_target(relabel: bool) -> None:
    base = make_env("PointMaze-U", evaluation=True)
    env = PlannerWrapper(base, _FixedPlanner(), relabel_reward=relabel)
    obs, _ = env.reset(seed=0)
    target = np.array([2.5, 12.5])
    assert np.allclose(env.planner.planned_for, target)  # type: ignore[attr-defined]
    assert np.allclose(obs["desired_goal"], [1.0, 1.0])
    obs, reward, *_rest, info = env.step(np.array([-1.0, -1.0], np.float32))
    assert np.allclose(obs["desired_goal"], [1.0, 1.0])
    assert info["is_success"] == 0.0  # the real target is far
    subgoal_reward = float(base.unwrapped.compute_reward(  # type: ignore[attr-defined]
        obs["achieved_goal"], np.array([1.0, 1.0]), info))
    target_reward = float(base.unwrapped.compute_reward(  # type: ignore[attr-defined]
        obs["achieved_goal"], target, info))
    assert reward == (subgoal_reward if relabel else target_reward)
    assert isinstance(env, gym.Wrapper)


def test_distance_floor_guards_against_an_over_optimistic_critic() -> None:
    xs = np.arange(0, 21, 2, dtype=np.float64)[:, None]

    def optimist(obs: np.ndarray, ag: np.ndarray, goals: np.ndarray) -> np.ndarray:
        return np.full(len(goals), 0.5)  # "everything is 0 steps away": a wormhole graph

    blind = LandmarkPlanner(optimist, array_source(xs, xs), gamma=GAMMA, n_landmarks=11,
                            initial_samples=500, heat=0.0)
    assert blind.plan(np.array([20.0])) and blind.to_target is not None
    assert np.allclose(blind.to_target, 0.0)
    floored = LandmarkPlanner(optimist, array_source(xs, xs), gamma=GAMMA, n_landmarks=11,
                              initial_samples=500, heat=0.0, max_step=2.0)
    assert floored.plan(np.array([20.0])) and floored.landmarks is not None
    # at least |dx| / 2 steps per edge: the shortest paths are the straight-line bounds
    assert floored.to_target == pytest.approx((20.0 - floored.landmarks[:, 0]) / 2.0)
