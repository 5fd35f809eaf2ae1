"""MEGA (Pitis et al. 2020): KDE log densities by hand, the lowest-density reachable pick, mrl's
adaptive cutoff, and the proposer on a toy buffer."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from gsrl.baselines._buffer import array_source
from gsrl.baselines.mega import (
    AdaptiveCutoff,
    GoExploreWrapper,
    MEGAProposer,
    kde_log_density,
    mega_pick,
    normalise,
)
from gsrl.config import build_config
from gsrl.train import build_agent


def test_kde_log_density_matches_the_formula() -> None:
    data = np.array([[0.0], [2.0]])
    h = 1.0
    # p(1) = 1/2 [N(1; 0, 1) + N(1; 2, 1)] = N(1; 0, 1) = exp(-1/2) / sqrt(2 pi)
    assert kde_log_density(data, np.array([[1.0]]), h)[0] == pytest.approx(
        -0.5 - 0.5 * np.log(2 * np.pi))
    # 2-D, one kernel: log N(q; x, h^2 I) = -|q-x|^2 / 2h^2 - log(2 pi h^2)
    q = kde_log_density(np.zeros((1, 2)), np.array([[0.3, 0.4]]), 0.5)
    assert q[0] == pytest.approx(-0.25 / 0.5 - np.log(2 * np.pi * 0.25))


def test_normalise_adds_mrl_epsilon() -> None:
    mean, std = normalise(np.array([[0.0, 1.0], [2.0, 1.0]]))
    assert mean == pytest.approx([1.0, 1.0]) and std == pytest.approx([1.0001, 1e-4])


def test_pick_is_the_lowest_density_among_reachable() -> None:
    logp = np.array([-1.0, -5.0, -3.0, -9.0])
    values = np.array([-1.0, -2.0, -2.5, -20.0])  # the rarest (index 3) is unreachable
    assert mega_pick(logp, values, cutoff=-3.0) == 1
    assert mega_pick(logp, values, cutoff=-30.0) == 3
    # nothing reachable: the highest value
    assert mega_pick(logp, values, cutoff=0.0) == 0


def test_pick_on_a_toy_buffer_prefers_the_sparse_region() -> None:
    # 50 goals piled at (0, 0), 5 at (10, 0), one lonely at (10, 10) that is unreachable
    data = np.concatenate([np.zeros((50, 2)), np.tile([10.0, 0.0], (5, 1)), [[10.0, 10.0]]])
    mean, std = normalise(data)
    candidates = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    logp = kde_log_density((data - mean) / std, (candidates - mean) / std, 0.1)
    assert logp[2] < logp[1] < logp[0]
    assert mega_pick(logp, np.array([-1.0, -2.0, -40.0]), cutoff=-3.0) == 1


def test_adaptive_cutoff_follows_mrl() -> None:
    c = AdaptiveCutoff(initial=-3.0, gamma=0.98, horizon=200, window=2)
    assert c.floor == pytest.approx(-(1 - 0.98**160) / 0.02)
    assert c.cutoff == -3.0
    assert c.update(min_value=-10.0) == -3.0            # window not full yet
    c.record(1.0)
    c.record(1.0)                                        # 100% success -> allow harder goals
    assert c.update(min_value=-10.0) == -4.0 and c.min_cutoff == -10.0
    c.record(1.0)
    c.record(1.0)
    assert c.update(min_value=-10.0) == -5.0
    c.record(0.0)
    c.record(0.0)                                        # 0% -> back towards the initial cutoff
    assert c.update(min_value=-10.0) == -4.0
    c.record(1.0)
    c.record(0.0)                                        # 50%: unchanged, window kept
    assert c.update(min_value=-10.0) == -4.0 and len(c.outcomes) == 2


def test_proposer_picks_rare_reachable_goal_and_counts_successes() -> None:
    ags = np.concatenate([np.zeros((500, 2)), np.tile([5.0, 0.0], (10, 1)),
                          np.tile([9.0, 9.0], (3, 1))]).astype(np.float32)
    proposer = MEGAProposer(AdaptiveCutoff(window=1), candidates=300, kde_samples=513, seed=0)
    proposer.set_state_source(array_source(ags, ags))

    def value(obs: np.ndarray, ag: np.ndarray, goals: np.ndarray) -> np.ndarray:
        return -np.linalg.norm(goals - ag, axis=1)  # reachable within 3 units of the start

    proposer.set_value_function(value)
    obs = {"observation": np.zeros(2, np.float32), "achieved_goal": np.zeros(2, np.float32),
           "desired_goal": np.array([9.0, 9.0], np.float32)}
    # cutoff -3: (9, 9) (value -12.7) and (5, 0) (-5) are rarer but unreachable; only the
    # pile at the start is left
    assert proposer.propose(obs) == pytest.approx([0.0, 0.0])
    proposer.episode_end({"is_success": 1.0})   # a window of 1 at 100%: the cutoff drops by 1
    assert proposer.propose(obs) == pytest.approx([0.0, 0.0])  # cutoff -4: still only (0, 0)
    proposer.episode_end({"is_success": 1.0})
    assert proposer.propose(obs) == pytest.approx([5.0, 0.0])  # cutoff -5: the rarest in reach
    assert proposer.stats["goal/cutoff"] == pytest.approx(-5.0)
    assert proposer.stats["goal/value"] == pytest.approx(-5.0)


def test_proposer_without_data_returns_the_env_goal() -> None:
    proposer = MEGAProposer(AdaptiveCutoff())
    obs = {"observation": np.zeros(2), "achieved_goal": np.zeros(2),
           "desired_goal": np.array([3.0, 4.0])}
    assert proposer.propose(obs) == pytest.approx([3.0, 4.0])
    proposer.set_state_source(array_source(np.zeros((0, 2)), np.zeros((0, 2))))
    assert proposer.propose(obs) == pytest.approx([3.0, 4.0])


def test_go_explore_counts_success_steps_and_resets() -> None:
    class Succeeding(gym.Env):
        """Succeeds whenever the action is positive."""

        observation_space = gym.spaces.Box(-1, 1, (1,))
        action_space = gym.spaces.Box(-1, 1, (1,))

        def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict[str, Any]]:
            return np.zeros(1, np.float32), {}

        def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
            return np.zeros(1, np.float32), 0.0, False, False, {"is_success": float(action[0] > 0)}

    env = GoExploreWrapper(Succeeding(), go_explore=0.3)
    env.reset()
    for a in (1.0, -1.0, 1.0, 1.0):
        env.step(np.array([a]))
    assert env.count == 3 and env.random_prob() == pytest.approx(0.9)
    for _ in range(2):
        env.step(np.array([1.0]))
    assert env.random_prob() == 1.0                # capped
    env.reset()
    assert env.random_prob() == 0.0


@pytest.mark.parametrize("env_id", ["PointMaze-U", "GridMaze-U"])
def test_extra_random_prob_hook_randomises_actions(env_id: str, tmp_path: Path) -> None:
    # no noise, no random actions, no epsilon: without the hook the behaviour is the policy's
    quiet = ["algo=mega", "net_arch=8", "random_action_prob=0", "action_noise=0",
             "dqn.exploration_initial_eps=0", "dqn.exploration_final_eps=0",
             "learning_starts=0", "buffer_size=2000"]
    agent = build_agent(build_config(None, [f"env={env_id}", *quiet]))
    model = agent.model
    assert model.extra_random_prob is not None  # wired to the go-explore wrapper
    model._last_obs = agent.env.reset()
    model._setup_learn(10, progress_bar=False)

    def actions() -> set[tuple[float, ...]]:
        return {tuple(np.round(model._sample_action(0, None, 1)[0].ravel(), 6))
                for _ in range(20)}

    model.extra_random_prob = lambda: 0.0
    assert len(actions()) == 1                     # the deterministic policy
    model.extra_random_prob = lambda: 1.0
    assert len(actions()) > 1                      # random actions
    model.save(tmp_path / "m.zip")                 # the hook itself is not saved


def test_go_explore_reports_reached_at_any_step_to_the_cutoff() -> None:
    proposer = MEGAProposer(AdaptiveCutoff(window=5))
    proposer.outcomes_from_wrapper = True
    proposer._own_goal = True
    proposer.episode_end({"is_success": 0.0})      # the last step: ignored
    proposer.report_reached(True)
    assert list(proposer.cutoff.outcomes) == [1.0]
