"""``input_scale=bounds``: the networks see every bounded input dimension mapped to [-1, 1]
by the env's Box bounds; the buffer, rewards, graph and proposers keep raw coordinates."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3.common.torch_layers import CombinedExtractor

from gsrl.agent import make_agent
from gsrl.config import ConfigError, TrainConfig, build_config
from gsrl.evaluate import load_run
from gsrl.sb3.agents import value_function
from gsrl.sb3.extractors import BoundsScaledExtractor, bounds_affine
from gsrl.sb3.her_update import _flatten_once
from gsrl.train import train

TINY: dict[str, Any] = dict(steps=600, learning_starts=200, batch_size=32, net_arch=(32, 32),
                            gradient_steps=2, eval_freq=400, eval_episodes=1,
                            progress_bar=False, threads=1)


def test_bounds_affine_by_hand() -> None:
    centre, half = bounds_affine(spaces.Box(np.array([0.0, -2.0, -np.inf, 3.0]),
                                            np.array([36.0, 2.0, 1.0, 3.0])))
    np.testing.assert_array_equal(centre, [18.0, 0.0, 0.0, 0.0])   # infinite, empty: as is
    np.testing.assert_array_equal(half, [18.0, 2.0, 1.0, 1.0])


def test_the_extractor_maps_the_maze_corners_to_minus_and_plus_one() -> None:
    box = spaces.Box(0.0, 35.0, (2,), np.float32)
    space = spaces.Dict({"observation": box, "achieved_goal": box, "desired_goal": box})
    ext = BoundsScaledExtractor(space)
    assert ext.features_dim == 6 and not list(ext.parameters())
    obs = {"achieved_goal": th.tensor([[0.0, 35.0]]), "desired_goal": th.tensor([[17.5, 7.0]]),
           "observation": th.tensor([[35.0, 0.0]])}
    np.testing.assert_allclose(ext(obs).numpy(), [[-1.0, 1.0, 0.0, -0.6, 1.0, -1.0]], atol=1e-6)
    # the same order as SB3's CombinedExtractor: only the scale differs
    plain = CombinedExtractor(space)(obs).numpy()
    np.testing.assert_allclose(ext(obs).numpy(), plain / 17.5 - 1.0, atol=1e-6)


def test_every_network_sees_the_scaled_inputs_and_values_take_raw_ones() -> None:
    agent = make_agent("PointMaze-L-Far", TrainConfig(algo="her", input_scale="bounds", **TINY))
    policy = agent.model.policy
    for net in (policy.actor, policy.actor_target, policy.critic, policy.critic_target):
        assert isinstance(net.features_extractor, BoundsScaledExtractor)
    assert _flatten_once(policy)   # the fast update still flattens once per batch
    seen: list[th.Tensor] = []
    hook = policy.critic.q_networks[0].register_forward_pre_hook(
        lambda _m, args: seen.append(args[0].detach().clone()))
    value_function(agent.model)(np.array([[35.0, 0.0]]), np.array([[0.0, 35.0]]),
                                np.array([[17.5, 7.0]]))
    hook.remove()
    np.testing.assert_allclose(seen[-1][0, :6].numpy(), [-1.0, 1.0, 0.0, -0.6, 1.0, -1.0],
                               atol=1e-6)
    # the replay buffer keeps raw coordinates
    agent.model.learn(300)
    stored = agent.model.replay_buffer.observations["achieved_goal"][:300]
    assert stored.max() > 1.5


def test_dqn_takes_it_too() -> None:
    agent = make_agent("GridMaze-U", TrainConfig(algo="her", input_scale="bounds", **TINY))
    assert isinstance(agent.model.q_net.features_extractor, BoundsScaledExtractor)
    plain = make_agent("GridMaze-U", TrainConfig(algo="her", **TINY))
    assert type(plain.model.q_net.features_extractor) is CombinedExtractor


def test_it_is_not_combined_with_the_normaliser() -> None:
    with pytest.raises(ConfigError, match="input_scale=bounds and normalize=true"):
        build_config(env="PointMaze-U", sets=["input_scale=bounds", "normalize=true"])
    with pytest.raises(ConfigError, match="input_scale"):
        build_config(env="PointMaze-U", sets=["input_scale=affine"])
    assert build_config(env="PointMaze-U", sets=["input_scale=bounds"]).input_scale == "bounds"


def test_a_saved_run_evaluates_with_the_same_scaled_networks(tmp_path: Path) -> None:
    config = build_config(env="PointMaze-L-Far", algo="her",
                          sets=["input_scale=bounds", *(f"{k}={v}" for k, v in TINY.items()
                                                        if k != "net_arch"),
                                "net_arch=[32,32]"])
    result = train(config, tmp_path / "run", echo=False)
    loaded = load_run(tmp_path / "run")
    assert loaded.config.input_scale == "bounds"
    obs = {"observation": np.array([[3.0, 30.0]], np.float32),
           "achieved_goal": np.array([[3.0, 30.0]], np.float32),
           "desired_goal": np.array([[20.0, 5.0]], np.float32)}
    np.testing.assert_allclose(loaded.model.predict(obs, deterministic=True)[0],
                               result.model.predict(obs, deterministic=True)[0], atol=1e-6)
    assert isinstance(loaded.model.policy.actor.features_extractor, BoundsScaledExtractor)
