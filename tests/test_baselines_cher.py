"""CHER (Fang et al. 2019): the facility-location + proximity greedy on hand-checkable toy sets,
and the buffer's batches (HER-consistent rewards, lambda schedule)."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium import spaces
from stable_baselines3.common.vec_env import DummyVecEnv

from gsrl.baselines.cher import (
    CHERReplayBuffer,
    curriculum_select,
    goal_similarity,
    proximity_similarity,
)
from gsrl.envs.presets import make_env

# five goals on a line; the desired goal is 0: three close ones, two far and apart
LINE = np.array([[0.0], [0.05], [0.1], [5.0], [10.0]])
TO_DESIRED = np.abs(LINE[:, 0])


def test_goal_similarity_uses_the_mean_nearest_neighbour_distance() -> None:
    g = np.array([[0.0, 0.0], [1.0, 0.0], [3.0, 0.0]])
    # nearest-neighbour distances 1, 1, 2 -> sigma = 4/3
    sim = goal_similarity(g)
    sigma2 = (4 / 3) ** 2
    assert np.allclose(np.diag(sim), 1.0)
    assert sim[0, 1] == pytest.approx(np.exp(-1 / sigma2))
    assert sim[0, 2] == pytest.approx(np.exp(-9 / sigma2))
    assert np.allclose(sim, sim.T)


def test_proximity_is_one_at_the_desired_goal_and_falls_with_distance() -> None:
    prox = proximity_similarity(np.array([0.0, 1.0, 3.0]))
    # scale = mean positive distance = 2
    assert prox == pytest.approx([1.0, np.exp(-1 / 4), np.exp(-9 / 4)])


def test_early_curriculum_picks_diverse_goals() -> None:
    # lambda = 0: pure facility location. The first pick covers the close cluster (any of its
    # three points covers all three); covering the cluster again gains ~0, so the next two picks
    # are the far points 5 and 10: one goal per region.
    picked = curriculum_select(goal_similarity(LINE), proximity_similarity(TO_DESIRED), 3,
                               lam=0.0)
    assert picked[0] in (0, 1, 2)
    assert set(picked[1:].tolist()) == {3, 4}


def test_late_curriculum_picks_close_goals() -> None:
    # lambda = 100: proximity (~1 for the cluster, 0.18 and 0.001 for 5 and 10) dominates
    picked = curriculum_select(goal_similarity(LINE), proximity_similarity(TO_DESIRED), 3,
                               lam=100.0)
    assert set(picked.tolist()) == {0, 1, 2}


def test_greedy_never_repeats_and_stochastic_subsets_stay_valid() -> None:
    rng = np.random.default_rng(0)
    goals = rng.uniform(0, 15, size=(40, 2))
    prox = proximity_similarity(np.linalg.norm(goals - 7.5, axis=1))
    for subset in (0, 3):
        picked = curriculum_select(goal_similarity(goals), prox, 20, 1.0, subset, rng)
        assert len(set(picked.tolist())) == 20 and picked.max() < 40
    with pytest.raises(ValueError, match="n_select"):
        curriculum_select(goal_similarity(goals), prox, 41, 1.0)


EP_LEN = 10
SPACE = spaces.Dict({
    "observation": spaces.Box(0, 15, (2,), np.float32),
    "achieved_goal": spaces.Box(0, 15, (2,), np.float32),
    "desired_goal": spaces.Box(0, 15, (2,), np.float32),
})


def _filled_buffer(**kwargs) -> CHERReplayBuffer:
    env = DummyVecEnv([lambda: make_env("PointMaze-U")])
    buffer = CHERReplayBuffer(100, SPACE, spaces.Box(-1, 1, (2,)), env, device="cpu",
                              n_sampled_goal=4, goal_selection_strategy="future", seed=0,
                              **kwargs)
    for e in range(3):
        for t in range(EP_LEN):
            ag = np.array([[0.5 + t, 0.5 + 4 * e]], np.float32)
            nxt = ag + np.array([[1.0, 0.0]], np.float32)
            g = np.array([[12.5, 12.5]], np.float32)
            buffer.add({"observation": ag, "achieved_goal": ag, "desired_goal": g},
                       {"observation": nxt, "achieved_goal": nxt, "desired_goal": g},
                       np.zeros((1, 2), np.float32), np.array([-1.0]),
                       np.array([t == EP_LEN - 1]), [{}])
    return buffer


@pytest.mark.parametrize("proximity", ["desired", "achieved"])
def test_buffer_batches_are_her_consistent(proximity: str) -> None:
    buffer = _filled_buffer(proximity=proximity)
    batch = buffer.sample(16)
    assert batch.actions.shape == (16, 2) and batch.rewards.shape == (16, 1)
    ag_next = batch.next_observations["achieved_goal"].numpy()
    goal = batch.observations["desired_goal"].numpy()
    assert np.array_equal(goal, batch.next_observations["desired_goal"].numpy())
    expected = -(np.linalg.norm(ag_next - goal, axis=1) >= 1.0).astype(np.float32)
    assert np.array_equal(batch.rewards.numpy()[:, 0], expected)  # r = reward(ag_t+1, g)


def test_lambda_grows_as_one_plus_rate_to_the_batches() -> None:
    buffer = _filled_buffer(lambda_start=2.0, lambda_growth=0.5)
    assert buffer.lam == 2.0
    for _ in range(3):
        buffer.sample(8)
    assert buffer.lam == pytest.approx(2.0 * 1.5**3)


def test_late_buffer_batches_prefer_real_goals() -> None:
    # with proximity to the desired goal and a huge lambda, the real (not relabelled)
    # transitions, whose goal *is* the desired goal, are all picked: 32 candidates of which
    # 32 - int(0.8 * 32) = 7 are real (SB3's HER split)
    buffer = _filled_buffer(lambda_start=1e6, subset_size=0, candidate_factor=4.0)
    goal = buffer.sample(8).observations["desired_goal"].numpy()
    assert int(np.all(goal == 12.5, axis=1).sum()) == 7


def test_the_buffer_keeps_the_goals_of_the_picked_batches() -> None:
    # the critic trains on the picked candidates: the phase's goals are the two batches' (raw,
    # no normaliser here), each with its 7 real goals (12.5, 12.5) as above
    buffer = _filled_buffer(lambda_start=1e6, subset_size=0, candidate_factor=4.0)
    goals = [buffer.sample(8).observations["desired_goal"].numpy() for _ in range(2)]
    np.testing.assert_array_equal(buffer.phase_goals(), np.concatenate(goals))
    assert int(np.all(buffer.phase_goals() == 12.5, axis=1).sum()) == 14
