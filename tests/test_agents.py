"""The SB3 backbone as configured for the paper: F.3 settings land in the model, the
random-action probability works, the value function is the critic's."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from stable_baselines3 import DQN, HerReplayBuffer

from gsrl.config import TrainConfig, apply_overrides
from gsrl.sb3.agents import ExploringDDPG, resolve_backbone, value_function
from gsrl.sb3.policies import ModeCacheMixin
from gsrl.train import build_agent


def _model(**overrides):
    config = apply_overrides(TrainConfig(), {"algo": "her", "learning_starts": 0,
                                             **overrides}).validate()
    return build_agent(config).model


def test_ddpg_has_the_paper_settings() -> None:
    model = _model()
    assert isinstance(model, ExploringDDPG)
    assert isinstance(model.replay_buffer, HerReplayBuffer)
    assert model.replay_buffer.her_ratio == pytest.approx(0.8)
    assert model.tau == pytest.approx(0.02) and model.batch_size == 256
    assert model.gradient_steps == 50 and model.train_freq.unit.value == "episode"
    linear = [m for m in model.actor.mu if isinstance(m, th.nn.Linear)]
    assert [m.out_features for m in linear] == [256, 256, 256, 2]
    assert any(isinstance(m, th.nn.ReLU) for m in model.actor.mu)
    assert model.action_noise is not None
    np.testing.assert_allclose(model.action_noise._sigma, [0.2, 0.2])
    assert model.random_action_prob == 0.2


def test_dqn_for_discrete_actions() -> None:
    config = apply_overrides(TrainConfig(), {"env": "GridMaze-U", "algo": "her"}).validate()
    agent = build_agent(config)
    env = agent.env
    assert resolve_backbone(config, env.action_space) == "dqn"
    assert isinstance(agent.model, DQN)
    with pytest.raises(ValueError, match="does not fit"):
        resolve_backbone(apply_overrides(config, {"backbone": "ddpg"}), env.action_space)


@pytest.mark.parametrize("prob", [0.0, 0.2, 1.0])
def test_random_action_probability(prob: float) -> None:
    model = _model(random_action_prob=prob, action_noise=0.0)
    model._last_obs = model.env.reset()
    np.random.seed(0)  # noqa: NPY002  (the global generator the mixin uses)
    n = 2000
    policy_action, _ = model.predict(model._last_obs, deterministic=True)
    actions = np.array([model._sample_action(learning_starts=0)[1][0] for _ in range(n)])
    is_random = ~np.all(np.isclose(actions, model.policy.scale_action(policy_action)), axis=1)
    assert is_random.mean() == pytest.approx(prob, abs=0.03)
    if prob == 1.0:  # uniform on [-1, 1]: mean 0, std 1/sqrt(3)
        assert np.abs(actions.mean(axis=0)).max() < 0.05
        np.testing.assert_allclose(actions.std(axis=0), 1 / np.sqrt(3), atol=0.03)


def test_value_function_is_the_critic() -> None:
    model = _model(normalize=False)   # raw inputs; normalised ones: tests/test_backbone.py
    v = value_function(model)
    rng = np.random.default_rng(0)
    obs = rng.uniform(0, 15, (7, 2)).astype(np.float32)
    goals = rng.uniform(0, 15, (7, 2)).astype(np.float32)
    values = v(obs, obs, goals)
    assert values.shape == (7,)
    with th.no_grad():
        t = {"observation": th.as_tensor(obs), "achieved_goal": th.as_tensor(obs),
             "desired_goal": th.as_tensor(goals)}
        expected = model.critic(t, model.actor(t))[0].squeeze(-1).numpy()
    np.testing.assert_allclose(values, expected, rtol=1e-6)


def test_value_function_dqn_is_max_q() -> None:
    config = apply_overrides(TrainConfig(), {"env": "GridMaze-U", "algo": "her",
                                             "normalize": False}).validate()
    model = build_agent(config).model
    obs = np.array([[2, 2], [3, 4]], dtype=np.float32)
    goals = np.array([[2, 12], [5, 5]], dtype=np.float32)
    with th.no_grad():
        t = {"observation": th.as_tensor(obs), "achieved_goal": th.as_tensor(obs),
             "desired_goal": th.as_tensor(goals)}
        expected = model.q_net(t).max(dim=1).values.numpy()
    np.testing.assert_allclose(value_function(model)(obs, obs, goals), expected, rtol=1e-6)



@pytest.mark.parametrize("overrides", [{}, {"backbone": "sac"}, {"env": "GridMaze-U"}],
                         ids=["ddpg", "sac", "dqn"])
def test_predict_walks_the_modules_only_when_the_mode_changes(
        overrides: dict, monkeypatch: pytest.MonkeyPatch) -> None:
    model = _model(buffer_size=1000, **overrides)
    policy = model.policy
    assert isinstance(policy, ModeCacheMixin)
    calls: list[bool] = []
    original = th.nn.Module.train

    def counting_train(self: th.nn.Module, mode: bool = True) -> th.nn.Module:
        calls.append(mode)
        return original(self, mode)

    monkeypatch.setattr(th.nn.Module, "train", counting_train)
    obs = model.env.reset()
    model.predict(obs, deterministic=True)
    assert calls and not any(calls)                              # SB3 set eval mode ...
    assert not any(m.training for m in policy.modules())        # ... on every module
    walked = len(calls)
    model.predict(obs, deterministic=True)
    assert len(calls) == walked                                  # already there: no walk
    policy.set_training_mode(True)                               # a real change still walks
    assert len(calls) > walked and all(calls[walked:]) and policy.training
