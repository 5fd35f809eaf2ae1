"""reward_radius: the training reward's own radius (HER's relabelled rewards too); success keeps
the env's."""

from __future__ import annotations

import numpy as np
import pytest

from gsrl.agent import make_agent
from gsrl.config import ConfigError, TrainConfig


def test_stored_and_relabelled_rewards_use_the_reward_radius() -> None:
    config = TrainConfig(algo="her", reward_radius=0.1, learning_starts=10_000,
                         buffer_size=5_000, net_arch=(16, 16), progress_bar=False, threads=1)
    agent = make_agent("PointMaze-U", config)
    base = agent.base_env
    assert base is not None
    env = base.unwrapped
    a, b = np.array([1.0, 1.0]), np.array([1.5, 1.0])      # 0.5 apart
    assert env.compute_reward(a, b, {}) == -1.0             # outside the reward radius 0.1
    assert env.compute_success(a, b) == 1.0                 # inside the success radius 1.0
    assert env.compute_reward(a, a + 0.05, {}) == 0.0
    agent.model.learn(600)   # random actions: three episodes, stored and then relabelled
    np.random.seed(1)  # noqa: NPY002 - SB3's sampling uses numpy's global generator
    data = agent.model.replay_buffer.sample(256)
    reached = data.next_observations["achieved_goal"].numpy()   # raw: no normaliser here
    goals = data.observations["desired_goal"].numpy()
    dist = np.linalg.norm(reached - goals, axis=1)
    expected = -(dist >= 0.1).astype(np.float32)
    np.testing.assert_array_equal(data.rewards.numpy().reshape(-1), expected)
    assert np.any((dist >= 0.1) & (dist < 1.0))   # rewards the success radius would call 0


def test_an_env_without_a_reward_threshold_is_refused() -> None:
    pytest.importorskip("mujoco")
    pytest.importorskip("gymnasium_robotics")
    with pytest.raises(ConfigError, match=r"reward_radius=0.1: the env .* has no "
                                           r"reward_threshold"):
        make_agent("FetchPush", TrainConfig(algo="her", reward_radius=0.1))
