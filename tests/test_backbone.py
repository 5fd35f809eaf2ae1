"""The HER benchmark's backbone parts: the input normaliser, TD-target clipping,
the action L2 penalty, the fast update, and the value queries that see what the critic sees
in a gradient step."""

from __future__ import annotations

import copy
import shutil
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3.common.vec_env import DummyVecEnv

from gsrl.agent import make_agent
from gsrl.config import ConfigError, TrainConfig, apply_overrides
from gsrl.envs.presets import make_env, robotics_available
from gsrl.evaluate import evaluate_run, load_run
from gsrl.resolve import resolve_config
from gsrl.sb3.agents import ExploringDDPG, value_function
from gsrl.sb3.her_update import (
    actor_objective,
    return_bounds,
    sparse_reward_levels,
    td_target,
)
from gsrl.sb3.normalize import (
    GoalVecNormalize,
    find_normaliser,
    normaliser_state,
    set_normaliser_state,
)
from gsrl.train import build_agent, train


class ScriptedGoalEnv(gym.Env):
    """Observation ``[t, 2t]``, achieved goal ``[t]``, desired goal ``[10]`` at step ``t``;
    reward 1 on the goal, else 0 (the 0/1 convention of Gymnasium-Robotics' mazes)."""

    def __init__(self) -> None:
        self.observation_space = spaces.Dict({
            "observation": spaces.Box(-100, 100, (2,), np.float32),
            "achieved_goal": spaces.Box(-100, 100, (1,), np.float32),
            "desired_goal": spaces.Box(-100, 100, (1,), np.float32)})
        self.action_space = spaces.Box(-1, 1, (1,), np.float32)
        self.t = 0

    def _obs(self) -> dict[str, np.ndarray]:
        t = float(self.t)
        return {"observation": np.array([t, 2 * t], np.float32),
                "achieved_goal": np.array([t], np.float32),
                "desired_goal": np.array([10.0], np.float32)}

    def compute_reward(self, ag: np.ndarray, g: np.ndarray, info: Any) -> np.ndarray:
        return (np.abs(np.asarray(ag) - np.asarray(g)).sum(axis=-1) < 0.5).astype(np.float64)

    def reset(self, *, seed: int | None = None, options: Any = None) -> tuple[Any, dict]:
        super().reset(seed=seed)
        self.t = 0
        return self._obs(), {}

    def step(self, action: np.ndarray) -> tuple[Any, float, bool, bool, dict]:
        self.t += 1
        obs = self._obs()
        return obs, float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"], {})), \
            False, False, {}


# ---------------------------------------------------------------------------- normaliser
def test_normaliser_statistics_by_hand() -> None:
    norm = GoalVecNormalize(DummyVecEnv([ScriptedGoalEnv]), clip=5.0)
    norm.reset()          # t = 0
    norm.step(np.zeros((1, 1)))   # t = 1
    norm.step(np.zeros((1, 1)))   # t = 2
    # observations [0,0], [1,2], [2,4]: mean [1, 2], population variance [2/3, 8/3]
    rms = norm.obs_rms["observation"]
    np.testing.assert_allclose(rms.mean, [1.0, 2.0], atol=1e-4)
    np.testing.assert_allclose(rms.var, [2 / 3, 8 / 3], rtol=1e-3)
    # goals share one statistic: achieved 0, 1, 2 and desired 10, 10, 10 -> mean 33/6 = 5.5,
    # variance mean(x^2) - 5.5^2 = (0 + 1 + 4 + 300) / 6 - 30.25 = 20.5833
    assert norm.obs_rms["desired_goal"] is norm.obs_rms["achieved_goal"]
    goal = norm.obs_rms["achieved_goal"]
    np.testing.assert_allclose(goal.mean, [5.5], atol=1e-3)
    np.testing.assert_allclose(goal.var, [20.5833], rtol=1e-3)
    # normalised: (x - mean) / sqrt(var + 0.01^2), clipped to +-5
    out = norm.normalize_obs({"observation": np.array([[2.0, 4.0]]),
                              "achieved_goal": np.array([[100.0]]),
                              "desired_goal": np.array([[5.5]])})
    np.testing.assert_allclose(out["observation"], [[1 / np.sqrt(2 / 3 + 1e-4),
                                                     2 / np.sqrt(8 / 3 + 1e-4)]], rtol=1e-3)
    assert out["achieved_goal"][0, 0] == pytest.approx(5.0)   # clipped
    assert out["desired_goal"][0, 0] == pytest.approx(0.0, abs=1e-3)


def test_normaliser_state_round_trip_keeps_the_shared_goal_statistic() -> None:
    norm = GoalVecNormalize(DummyVecEnv([ScriptedGoalEnv]))
    norm.reset()
    for _ in range(3):
        norm.step(np.zeros((1, 1)))
    state = normaliser_state(norm)
    assert sorted(state) == ["goal.count", "goal.mean", "goal.var", "observation.count",
                             "observation.mean", "observation.var"]
    fresh = GoalVecNormalize(DummyVecEnv([ScriptedGoalEnv]))
    set_normaliser_state(fresh, state)
    assert fresh.obs_rms["desired_goal"] is fresh.obs_rms["achieved_goal"]
    for key, value in normaliser_state(fresh).items():
        np.testing.assert_array_equal(value, state[key])
    with pytest.raises(ValueError, match="shape"):
        set_normaliser_state(fresh, {**state, "goal.mean": np.zeros(3)})


def test_a_constant_input_is_not_blown_up() -> None:
    norm = GoalVecNormalize(DummyVecEnv([ScriptedGoalEnv]))
    norm.obs_rms["observation"].var[:] = 0.0   # a dimension that never changed
    norm.obs_rms["observation"].mean[:] = 1.0
    out = norm.normalize_obs({"observation": np.array([[1.001, 1.0]]),
                              "achieved_goal": np.zeros((1, 1)), "desired_goal": np.zeros((1, 1))})
    np.testing.assert_allclose(out["observation"], [[0.1, 0.0]], atol=1e-4)   # std floor 0.01


# ---------------------------------------------------------------------------- rewards, targets
def test_return_bounds_follow_the_reward_levels() -> None:
    assert return_bounds((-1.0, 0.0), 0.98) == pytest.approx((-50.0, 0.0))
    assert return_bounds((0.0, 1.0), 0.98) == pytest.approx((0.0, 50.0))
    assert return_bounds((0.0, -1.0), 0.9) == pytest.approx((-10.0, 0.0))


def test_reward_levels_are_read_off_compute_reward() -> None:
    assert sparse_reward_levels(make_env("PointMaze-U")) == (-1.0, 0.0)
    assert sparse_reward_levels(make_env("GridMaze-U")) == (-1.0, 0.0)
    assert sparse_reward_levels(ScriptedGoalEnv()) == (0.0, 1.0)


def test_td_target_by_hand() -> None:
    r = th.tensor([[-1.0], [-1.0], [0.0], [-1.0]])
    d = th.tensor([[0.0], [0.0], [0.0], [1.0]])
    next_q = th.tensor([[5.0], [-100.0], [-10.0], [-30.0]])
    # -1 + 0.98 * 5 = 3.9 -> 0;  -1 - 98 = -99 -> -50;  -9.8 stays;  done: -1
    y = td_target(r, d, 0.98, next_q, (-50.0, 0.0))
    np.testing.assert_allclose(y.numpy().ravel(), [0.0, -50.0, -9.8, -1.0], rtol=1e-6)
    unclipped = td_target(r, d, 0.98, next_q, None)
    np.testing.assert_allclose(unclipped.numpy().ravel(), [3.9, -99.0, -9.8, -1.0], rtol=1e-6)



def test_absorbing_terminal_target_by_hand() -> None:
    """gamma 0.9: a terminal transition away from the goal is worth -1 / 0.1 = -10 (the worst
    return), one at the goal 0; non-terminal rows are the usual target."""
    r = th.tensor([[-1.0], [0.0], [-1.0]])
    d = th.tensor([[1.0], [1.0], [0.0]])
    next_q = th.tensor([[-3.0], [-3.0], [-3.0]])
    y = td_target(r, d, 0.9, next_q, None, absorbing_gamma=0.9)
    np.testing.assert_allclose(y.numpy().ravel(), [-10.0, 0.0, -3.7], rtol=1e-6)
    clipped = td_target(r, d, 0.9, next_q, (-5.0, 0.0), absorbing_gamma=0.9)
    np.testing.assert_allclose(clipped.numpy().ravel(), [-5.0, 0.0, -3.7], rtol=1e-6)
    np.testing.assert_allclose(td_target(r, d, 0.9, next_q, None).numpy().ravel(),
                               [-1.0, 0.0, -3.7], rtol=1e-6)   # SB3's: a terminal is worth 0


def test_absorbing_terminals_reach_the_update_and_need_ddpg_or_td3() -> None:
    config = TrainConfig(algo="her", absorbing_terminals=True, net_arch=(8, 8), threads=1,
                         progress_bar=False)
    assert make_agent("PointMaze-U", config).model.absorbing_terminals is True
    assert make_agent("PointMaze-U", TrainConfig(
        algo="her", net_arch=(8, 8), threads=1, progress_bar=False)).model.absorbing_terminals \
        is False
    with pytest.raises(ConfigError, match="absorbing_terminals=true needs backbone ddpg or td3"):
        make_agent("PointMaze-U", TrainConfig(algo="her", backbone="sac",
                                              absorbing_terminals=True))

def test_actor_objective_by_hand() -> None:
    q = th.tensor([[-2.0], [-4.0]])
    pi = th.tensor([[0.5, -1.0], [0.0, 1.0]])
    # -mean(q) = 3; mean(pi^2) = (0.25 + 1 + 0 + 1) / 4 = 0.5625
    assert float(actor_objective(q, pi, 1.0)) == pytest.approx(3.5625)
    assert float(actor_objective(q, pi, 0.0)) == pytest.approx(3.0)


# ---------------------------------------------------------------------------- the model
HER_BACKBONE = {"normalize": True, "target_clip": True, "action_l2": 1.0}


def _agent(**overrides: Any) -> Any:
    config = apply_overrides(TrainConfig(), {
        "algo": "her", "learning_starts": 200, "batch_size": 32, "net_arch": [32, 32],
        "gradient_steps": 2, "progress_bar": False, "threads": 1, **HER_BACKBONE,
        **overrides}).validate()
    return build_agent(config)


def test_unset_keys_take_the_envs_backbone() -> None:
    """The built-in mazes' recipe is SB3's plain DDPG (measured faster there), every other
    env's the HER benchmark's parts; set keys win; make_agent, given the env id or an env
    object of a built-in id, resolves them as gsrl train does."""
    plain = resolve_config(TrainConfig(env="PointMaze-U-Far"))
    assert (plain.normalize, plain.target_clip, plain.action_l2) == (False, False, 0.0)
    grid = resolve_config(TrainConfig(env="GridMaze-U", algo="her"))
    assert grid.normalize is False
    mixed = resolve_config(TrainConfig(env="PointMaze-U", target_clip=True))
    assert (mixed.normalize, mixed.target_clip) == (False, True)
    for env in ("PointMaze-U", lambda: make_env("PointMaze-U")):
        model = make_agent(env, TrainConfig(algo="her")).model
        assert model._vec_normalize_env is None and model.action_l2 == 0.0
    assert build_agent(TrainConfig(algo="her")).model._vec_normalize_env is None


@pytest.mark.skipif(not robotics_available(), reason="needs the mujoco extra")
def test_the_mujoco_tasks_take_the_her_backbone() -> None:
    config = resolve_config(TrainConfig(env="FetchPush"))
    assert (config.normalize, config.target_clip, config.action_l2) == (True, True, 1.0)


def test_the_her_backbone_wires_the_three_parts() -> None:
    agent = _agent(gamma=0.98)   # TD targets clipped to [-1/(1-0.98), 0]
    model = agent.model
    assert isinstance(model, ExploringDDPG)
    assert isinstance(model.get_env(), GoalVecNormalize)
    assert model._vec_normalize_env is find_normaliser(agent.env)
    assert model.target_bounds == pytest.approx((-50.0, 0.0))
    assert model.action_l2 == 1.0
    assert model.actor.optimizer.defaults["fused"] is True
    off = _agent(normalize=False, target_clip=False, action_l2=0.0).model
    assert off._vec_normalize_env is None and off.target_bounds is None and off.action_l2 == 0


def test_value_query_sees_what_the_critic_sees_in_a_gradient_step() -> None:
    """A GSRL/MEGA/MAP value query on raw inputs calls the critic with the same tensors as a
    gradient step on the same (relabelled) transitions."""
    agent = _agent()
    model = agent.model
    model.learn(600)   # statistics far from the initial 0/1
    norm = model._vec_normalize_env
    assert np.abs(norm.obs_rms["observation"].mean).max() > 1.0
    seen: list[th.Tensor] = []
    hook = model.critic.q_networks[0].register_forward_pre_hook(
        lambda _m, args: seen.append(args[0].detach().clone()))
    batches: list[Any] = []
    sample = model.replay_buffer.sample

    def recording_sample(*args: Any, **kwargs: Any) -> Any:
        batches.append(sample(*args, **kwargs))
        return batches[-1]

    model.replay_buffer.sample = recording_sample   # type: ignore[method-assign]
    model.train(gradient_steps=1, batch_size=32)
    model.replay_buffer.sample = sample   # type: ignore[method-assign]
    step_input = seen[0]   # critic(s, a) of the critic loss
    batch = {k: v.numpy() for k, v in batches[0].observations.items()}
    raw = norm.unnormalize_obs(batch)
    seen.clear()
    values = value_function(model)(raw["observation"], raw["achieved_goal"],
                                   raw["desired_goal"])
    hook.remove()
    query_input = seen[-1]   # critic(s, pi(s)) of the value query
    act_dim = 2
    np.testing.assert_allclose(query_input[:, :-act_dim].numpy(),
                               step_input[:, :-act_dim].numpy(), atol=1e-5)
    with th.no_grad():
        obs = {k: th.as_tensor(v) for k, v in batch.items()}
        expected = model.critic(obs, model.actor(obs))[0].squeeze(-1).numpy()
    np.testing.assert_allclose(values, expected, rtol=1e-4, atol=1e-5)


def test_values_of_01_reward_envs_are_converted_to_the_step_cost_convention() -> None:
    model = _agent(normalize=False, gamma=0.98).model
    rng = np.random.default_rng(1)
    obs = rng.uniform(0, 15, (5, 2)).astype(np.float32)
    goals = rng.uniform(0, 15, (5, 2)).astype(np.float32)
    plain = value_function(model)(obs, obs, goals)
    shifted = value_function(model, (0.0, 1.0))(obs, obs, goals)   # V - 1/(1-gamma)
    np.testing.assert_allclose(shifted, plain - 50.0, rtol=1e-5)


def _state(model: Any) -> dict[str, Any]:
    return {"policy": copy.deepcopy(model.policy.state_dict()),
            "actor_opt": copy.deepcopy(model.actor.optimizer.state_dict()),
            "critic_opt": copy.deepcopy(model.critic.optimizer.state_dict()),
            "n_updates": model._n_updates}


def _load(model: Any, state: dict[str, Any]) -> None:
    model.policy.load_state_dict(state["policy"])
    model.actor.optimizer.load_state_dict(state["actor_opt"])
    model.critic.optimizer.load_state_dict(state["critic_opt"])
    model._n_updates = state["n_updates"]


@pytest.mark.parametrize("backbone", ["ddpg", "td3"])
def test_fast_update_is_sb3s_update_without_clipping_and_penalty(backbone: str) -> None:
    model = _agent(backbone=backbone, target_clip=False, action_l2=0.0).model
    model.learn(400)
    start = _state(model)
    np.random.seed(3)  # noqa: NPY002 - the buffer samples with numpy's global generator
    th.manual_seed(3)
    model.train(gradient_steps=4, batch_size=32)
    ours = copy.deepcopy(model.policy.state_dict())
    _load(model, start)
    np.random.seed(3)  # noqa: NPY002
    th.manual_seed(3)
    super(type(model).__mro__[3], model).train(gradient_steps=4, batch_size=32)  # SB3's TD3
    theirs = model.policy.state_dict()
    assert type(model).__mro__[3].__name__ == "HERUpdateMixin"
    for key, value in ours.items():
        np.testing.assert_allclose(value.numpy(), theirs[key].numpy(), atol=1e-5, err_msg=key)
    assert any(not th.equal(v, start["policy"][k]) for k, v in ours.items())


def test_clipping_and_penalty_change_the_update() -> None:
    model = _agent().model
    model.learn(400)
    start = _state(model)
    results = []
    for bounds, l2 in [((-50.0, 0.0), 1.0), (None, 1.0), ((-50.0, 0.0), 0.0)]:
        _load(model, start)
        model.target_bounds, model.action_l2 = bounds, l2
        np.random.seed(5)  # noqa: NPY002
        model.train(gradient_steps=3, batch_size=32)
        results.append(copy.deepcopy(model.policy.state_dict()))
    actor_key = next(k for k in results[0] if k.startswith("actor.mu"))
    assert not th.equal(results[0][actor_key], results[2][actor_key])   # the penalty acts


def test_phase_target_update_moves_the_targets_once_per_phase() -> None:
    """target_update=phase (the HER code's update_target_net once per cycle): after a phase of
    3 gradient steps each target parameter is ``t0 + tau (p3 - t0)``, one Polyak step towards
    the phase's final weights; with step (SB3) the targets moved three times, so differ."""
    model = _agent(target_update="phase", tau=0.05).model
    assert model.target_update == "phase"
    model.learn(400)
    start = _state(model)
    results = {}
    for mode in ("phase", "step"):
        _load(model, start)
        model.target_update = mode
        np.random.seed(7)  # noqa: NPY002
        model.train(gradient_steps=3, batch_size=32)
        results[mode] = copy.deepcopy(model.policy.state_dict())
    after, before = results["phase"], start["policy"]
    pairs = [(k, k.replace("_target", "", 1)) for k in after if k.startswith(
        ("actor_target.", "critic_target."))]
    assert len(pairs) >= 8
    for target_key, online_key in pairs:
        t0, p3 = before[target_key].double(), after[online_key].double()
        np.testing.assert_allclose(after[target_key].double().numpy(),
                                   (t0 + 0.05 * (p3 - t0)).numpy(), atol=1e-6, err_msg=target_key)
    assert not th.allclose(results["step"]["critic_target.qf0.0.weight"],
                           after["critic_target.qf0.0.weight"])


def test_phase_target_update_needs_our_ddpg_update() -> None:
    with pytest.raises(ConfigError, match="target_update=phase needs backbone ddpg or td3"):
        apply_overrides(TrainConfig(), {"target_update": "phase", "backbone": "sac"}).validate()
    config = apply_overrides(TrainConfig(), {"env": "GridMaze-U", "algo": "her",
                                             "target_update": "phase"}).validate()
    with pytest.raises(ConfigError, match="target_update=phase needs backbone ddpg or td3"):
        build_agent(config)


def test_critic_values_stay_in_the_clipped_range_when_trained_on_clipped_targets() -> None:
    """With every TD target clipped to [-50, 0], a critic trained from a large positive bias
    comes down; without clipping, targets follow the bias (bootstrapped values above 0)."""
    outs = {}
    for clip in (True, False):
        model = _agent(target_clip=clip, action_l2=0.0, normalize=False).model
        model.learn(400)
        with th.no_grad():
            model.critic.q_networks[0][-1].bias.add_(20.0)
            model.critic_target.q_networks[0][-1].bias.add_(20.0)
        model.train(gradient_steps=60, batch_size=32)
        rng = np.random.default_rng(0)
        obs = rng.uniform(0, 15, (64, 2)).astype(np.float32)
        outs[clip] = value_function(model)(obs, obs, rng.uniform(0, 15, (64, 2)).astype(
            np.float32))
    assert outs[True].mean() < outs[False].mean()


def test_cached_valid_indices_draw_sb3s_batches() -> None:
    """GoalHerReplayBuffer draws exactly SB3's HerReplayBuffer batches for the same seed, and
    an episode added between two batches is seen by the second."""
    from stable_baselines3 import HerReplayBuffer

    from gsrl.sb3.her_buffer import GoalHerReplayBuffer

    env = DummyVecEnv([lambda: make_env("PointMaze-U")])
    buffers = [cls(2000, env.observation_space, env.action_space, env, n_sampled_goal=4)
               for cls in (HerReplayBuffer, GoalHerReplayBuffer)]
    rng = np.random.default_rng(0)

    def add_episode(length: int) -> None:
        obs = env.reset()
        for t in range(length):
            action = rng.uniform(-1, 1, (1, 2)).astype(np.float32)
            nxt, reward, done, infos = env.step(action)
            done = np.array([t == length - 1])
            for b in buffers:
                b.add(obs, nxt, action, reward, done, infos)
            obs = nxt

    add_episode(30)
    for _ in range(2):
        batches = []
        for b in buffers:
            np.random.seed(7)  # noqa: NPY002
            batches.append(b.sample(16))
        for key in batches[0].observations:
            assert th.equal(batches[0].observations[key], batches[1].observations[key])
        assert th.equal(batches[0].rewards, batches[1].rewards)
        add_episode(20)   # invalidates the cache: the next draw covers the new episode too
    assert buffers[1].valid_indices().size == 30 + 20 + 20


# ---------------------------------------------------------------------------- runs
def test_a_run_saves_the_statistics_and_gsrl_eval_uses_them(tmp_path: Path) -> None:
    config = apply_overrides(TrainConfig(), {
        "algo": "her", "steps": 600, "learning_starts": 200, "batch_size": 32,
        "net_arch": [32, 32], "gradient_steps": 2, "eval_freq": 400, "eval_episodes": 1,
        "progress_bar": False, "threads": 1, **HER_BACKBONE}).validate()
    result = train(config, tmp_path / "run", echo=False)
    with np.load(tmp_path / "run" / "normaliser.npz") as saved:
        live = normaliser_state(find_normaliser(result.model.get_env()))
        for key, value in live.items():
            np.testing.assert_array_equal(saved[key], value)
    assert evaluate_run(tmp_path / "run", episodes=1).episodes == 1
    # gsrl eval reads them from the final model (model/), which holds them too
    loaded = find_normaliser(load_run(tmp_path / "run").eval_env)
    for key, value in normaliser_state(loaded).items():
        np.testing.assert_array_equal(live[key], value)
    (tmp_path / "run" / "normaliser.npz").unlink()
    assert evaluate_run(tmp_path / "run", episodes=1).episodes == 1
    # a run of an older gsrl (model.zip only) needs normaliser.npz beside it
    shutil.rmtree(tmp_path / "run" / "model")
    with pytest.raises(ConfigError, match=r"normaliser\.npz"):
        evaluate_run(tmp_path / "run", episodes=1, trust_pickle=True)


@pytest.mark.parametrize(("key", "value"), [("normalize_clip", 0.0), ("normalize_clip", -1.0),
                                            ("action_l2", -0.5), ("normalize", "maybe"),
                                            ("target_clip", 3), ("target_update", "cycle")])
def test_bad_values_of_the_new_keys(key: str, value: Any) -> None:
    with pytest.raises(ConfigError, match=key):
        apply_overrides(TrainConfig(), {key: value}).validate()


@pytest.mark.parametrize(("gradient_steps", "updates"), [(5, 15), (-1, 60)])
def test_gradient_steps_minus_one_updates_once_per_env_step_of_the_episode(
        gradient_steps: int, updates: int) -> None:
    """Updates follow each 20-step episode once learning has started (after 40 steps):
    episodes end at 60, 80, 100, so 3 x 5 with gradient_steps=5 and 3 x 20 with -1 (one per
    env step of the episode, SB3's -1, so an episode truncated early gets fewer)."""
    th.set_num_threads(1)
    config = TrainConfig(algo="her", gradient_steps=gradient_steps, train_episode_steps=20,
                         learning_starts=40, batch_size=16, net_arch=(8, 8), threads=1,
                         progress_bar=False)
    agent = make_agent("PointMaze-U", config)
    agent.model.learn(100)
    assert agent.model._n_updates == updates
