"""NaN/inf guards: the env wrapper stops at the first bad observation, reward or action and
reports its step; the SB3 callback stops after a training phase that left a non-finite loss or
parameter, and can restore the last good state."""

from __future__ import annotations

import tempfile
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces

from gsrl.agent import Agent, make_agent
from gsrl.config import TrainConfig
from gsrl.envs.presets import get_preset, make_env
from gsrl.sb3.guards import FiniteCheckWrapper, FiniteLossCallback, NonFiniteError, first_non_finite


class ToyGoalEnv(gym.Env):
    """1-D goal env whose ``bad_key`` (an observation key or ``"reward"``) is ``bad`` at env
    step ``bad_step`` (counted over the env's whole life; 0 = at the first reset)."""

    def __init__(self, bad_key: str | None = None, bad_step: int = -1,
                 bad: float = float("nan"), horizon: int = 10) -> None:
        box = spaces.Box(-10.0, 10.0, shape=(2,), dtype=np.float32)
        self.observation_space = spaces.Dict({"observation": box, "achieved_goal": box,
                                              "desired_goal": box})
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.bad_key, self.bad_step, self.bad, self.horizon = bad_key, bad_step, bad, horizon
        self.steps = 0
        self.t = 0
        self.pos = np.zeros(2, dtype=np.float32)

    def _obs(self) -> dict[str, np.ndarray]:
        obs = {"observation": self.pos.copy(), "achieved_goal": self.pos.copy(),
               "desired_goal": np.ones(2, dtype=np.float32)}
        if self.bad_key in obs and self.steps == self.bad_step:
            obs[self.bad_key][1] = self.bad
        return obs

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.pos[:] = 0.0
        self.t = 0
        return self._obs(), {}

    def step(self, action):
        self.steps += 1
        self.t += 1
        self.pos = np.clip(self.pos + np.asarray(action, dtype=np.float32), -10, 10)
        reward = -1.0
        if self.bad_key == "reward" and self.steps == self.bad_step:
            reward = self.bad
        return self._obs(), reward, False, self.t >= self.horizon, {}


def roll(env: gym.Env, steps: int) -> None:
    env.reset(seed=0)
    for _ in range(steps):
        _obs, _r, terminated, truncated, _info = env.step(np.full(2, 0.1, dtype=np.float32))
        if terminated or truncated:
            env.reset()


def test_first_non_finite_names_kind_and_index() -> None:
    assert first_non_finite(np.array([1.0, 2.0])) is None
    assert first_non_finite(np.array([1, 2])) is None  # integers are always finite
    assert first_non_finite(3.0) is None
    assert first_non_finite(np.array([0.0, np.inf, np.nan])) == "inf at index 1"
    assert first_non_finite(np.array([[0.0], [-np.inf]])) == "-inf at index 1"
    assert first_non_finite(float("nan")) == "nan"


@pytest.mark.parametrize("key", ["observation", "achieved_goal", "desired_goal"])
@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_wrapper_reports_the_observation_key_and_step(key: str, bad: float) -> None:
    env = FiniteCheckWrapper(ToyGoalEnv(key, bad_step=23, bad=bad))  # 3rd episode, its 3rd step
    with pytest.raises(NonFiniteError) as info:
        roll(env, 100)
    err = info.value
    assert err.step == 23
    assert err.where == f"observation[{key!r}]"
    assert "at index 1" in err.detail
    assert "at env step 23" in str(err) and "\n" not in str(err)


def test_wrapper_reports_a_bad_reward() -> None:
    env = FiniteCheckWrapper(ToyGoalEnv("reward", bad_step=7, bad=float("inf")))
    with pytest.raises(NonFiniteError) as info:
        roll(env, 100)
    assert (info.value.step, info.value.where, info.value.detail) == (7, "reward", "inf")


def test_wrapper_checks_reset_and_actions_and_continues_a_step_count() -> None:
    env = FiniteCheckWrapper(ToyGoalEnv("observation", bad_step=0))
    with pytest.raises(NonFiniteError) as info:
        env.reset(seed=0)
    assert info.value.step == 0
    resumed = FiniteCheckWrapper(ToyGoalEnv(), steps=1000)
    resumed.reset(seed=0)
    resumed.step(np.zeros(2, dtype=np.float32))
    with pytest.raises(NonFiniteError) as info:
        resumed.step(np.array([0.0, np.nan], dtype=np.float32))
    assert (info.value.step, info.value.where) == (1002, "action")


def test_wrapper_passes_finite_envs_through_unchanged() -> None:
    plain, checked = make_env("PointMaze-U"), FiniteCheckWrapper(make_env("PointMaze-U"))
    o1, _ = plain.reset(seed=4)
    o2, _ = checked.reset(seed=4)
    rng = np.random.default_rng(0)
    for _ in range(450):  # crosses two episode ends
        a = rng.uniform(-1, 1, size=2).astype(np.float32)
        o1, r1, t1, u1, _ = plain.step(a)
        o2, r2, t2, u2, _ = checked.step(a)
        assert all(np.array_equal(o1[k], o2[k]) for k in o1) and (r1, t1, u1) == (r2, t2, u2)
        if t1 or u1:
            plain.reset()
            checked.reset()
    assert checked.steps == 450
    roll(FiniteCheckWrapper(ToyGoalEnv()), 200)  # no raise


# ----------------------------------------------------------------------------- SB3 callback

def tiny_agent(env_fn=None) -> Agent:
    preset = get_preset("PointMaze-U")
    config = TrainConfig(algo="her", batch_size=8, buffer_size=20_000, learning_starts=50,
                         net_arch=(16,),
                         gradient_steps=1, steps=400, progress_bar=False, threads=1)
    return make_agent(env_fn or (lambda: make_env("PointMaze-U")), config,
                      goal_low=preset.goal_low, goal_high=preset.goal_high,
                      max_step=preset.max_step)


def corrupt_after_train(agent: Agent, on_call: int, what: str) -> None:
    """Make the model's ``train()`` leave a NaN parameter or an inf loss on its n-th call."""
    model = agent.model
    original = model.train
    calls = [0]

    def train(*args: Any, **kwargs: Any) -> None:
        original(*args, **kwargs)
        calls[0] += 1
        if calls[0] == on_call:
            if what == "parameter":
                with th.no_grad():
                    model.critic.qf0[0].weight[0, 0] = float("nan")
            else:
                model.logger.record("train/critic_loss", float("inf"))

    model.train = train  # type: ignore[method-assign]


def test_callback_passes_a_healthy_run(tmp_path: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))   # where SB3's default logger writes
    agent = tiny_agent()
    guard = FiniteLossCallback()
    agent.model.learn(400, callback=guard)
    assert agent.model.num_timesteps == 400
    assert "train/critic_loss" in agent.model.logger.name_to_value  # the check saw real losses
    assert list(tmp_path.glob("SB3-*")) == []   # the API's learn() makes no SB3-<time> directory


def test_callback_stops_after_the_phase_that_made_a_nan_parameter() -> None:
    agent = tiny_agent()
    corrupt_after_train(agent, on_call=1, what="parameter")  # first train(): after 200 steps
    with pytest.raises(NonFiniteError) as info:
        agent.model.learn(400, callback=FiniteLossCallback())
    err = info.value
    assert (err.step, err.where) == (200, "policy parameters")
    assert "critic.qf0.0.weight: 1 of" in str(err)
    assert agent.model.num_timesteps == 200  # stopped before acting with the broken policy


def test_callback_stops_on_an_inf_loss_and_checks_the_last_phase_too() -> None:
    agent = tiny_agent()
    corrupt_after_train(agent, on_call=2, what="loss")  # the last train(), at 400 steps
    with pytest.raises(NonFiniteError) as info:
        agent.model.learn(400, callback=FiniteLossCallback())
    assert (info.value.step, info.value.where) == (400, "train/critic_loss")


def test_callback_checks_extra_modules() -> None:
    agent = tiny_agent()
    extra = th.nn.Linear(2, 2)
    with th.no_grad():
        extra.bias[1] = float("inf")
    with pytest.raises(NonFiniteError) as info:
        agent.model.learn(400, callback=FiniteLossCallback({"selector": extra}))
    assert (info.value.step, info.value.where) == (0, "selector parameters")


def test_restore_last_good_puts_back_parameters_and_optimiser_state() -> None:
    agent = tiny_agent()
    model = agent.model
    guard = FiniteLossCallback(keep_last_good=True)
    model.learn(400, callback=guard)
    assert guard.last_good_step == 400
    good = {k: v.clone() for k, v in model.policy.state_dict().items()}
    good_moment = model.critic.optimizer.state_dict()["state"][0]["exp_avg"].clone()
    with th.no_grad():  # what a NaN gradient step leaves behind
        for p in model.policy.parameters():
            p.fill_(float("nan"))
        model.critic.optimizer.state[model.critic.optimizer.param_groups[0]["params"][0]][
            "exp_avg"].fill_(float("nan"))
    assert guard.restore_last_good() == 400
    restored = model.policy.state_dict()
    assert all(th.equal(restored[k], good[k]) for k in good)
    assert th.equal(model.critic.optimizer.state_dict()["state"][0]["exp_avg"], good_moment)
    assert FiniteLossCallback().restore_last_good() is None


class NaNAt(gym.Wrapper):
    """Makes the base env's observation NaN at one env step (a simulator blowing up)."""

    def __init__(self, env: gym.Env, at: int) -> None:
        super().__init__(env)
        self.at, self.steps = at, 0

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.steps += 1
        if self.steps == self.at:
            obs = {**obs, "observation": np.full_like(obs["observation"], np.nan)}
        return obs, reward, terminated, truncated, info


def test_wrapper_stops_sb3_training_before_the_bad_transition_is_stored() -> None:
    agent = tiny_agent(lambda: FiniteCheckWrapper(NaNAt(make_env("PointMaze-U"), at=301)))
    with pytest.raises(NonFiniteError) as info:
        agent.model.learn(400, callback=FiniteLossCallback())
    assert (info.value.step, info.value.where) == (301, "observation['observation']")
    buffer = agent.model.replay_buffer
    assert buffer.pos == 300  # transitions 1..300 stored, the bad 301st never
    for key in ("observation", "achieved_goal", "desired_goal"):
        assert np.isfinite(buffer.observations[key][:300]).all()
        assert np.isfinite(buffer.next_observations[key][:300]).all()
