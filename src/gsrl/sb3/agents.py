"""Build the off-policy backbone (DDPG/TD3/SAC or DQN) with HER relabelling.

The paper uses DDPG + HER for every method (Sec. 4, App. F.3) and DQN for discrete actions.
SB3 has every F.3 setting except the probability of a uniformly random action, which
:class:`RandomActionMixin` adds through ``_sample_action`` (SB3's hook for exploration), and
the HER benchmark's TD-target clipping and action L2 penalty, which
:class:`~gsrl.sb3.her_update.HERUpdateMixin` adds in a faster ``train()`` (DDPG/TD3). The
input normaliser is a VecEnv wrapper (:mod:`gsrl.sb3.normalize`, applied in
:func:`gsrl.agent.make_agent`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3 import DDPG, DQN, SAC, TD3, HerReplayBuffer
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.vec_env import VecEnv

from gsrl.config import ConfigError, TrainConfig
from gsrl.proposers.base import ValueFunction
from gsrl.sb3.extractors import BoundsScaledExtractor
from gsrl.sb3.her_buffer import GoalHerReplayBuffer
from gsrl.sb3.her_update import HERUpdateMixin, return_bounds
from gsrl.sb3.policies import DQNGoalPolicy, SACGoalPolicy, TD3GoalPolicy


class RandomActionMixin:
    """With probability ``random_action_prob`` replace the behaviour action by a uniformly
    random one (HER baselines' ``random_eps``, F.3: 0.2), after the warm-up phase.

    Uses numpy's global generator, which SB3 seeds with the run's seed.

    ``extra_random_prob`` (set on the model, never saved) may add a probability that changes
    from step to step: MEGA's go-explore after the behaviour goal is reached.
    """

    extra_random_prob: Callable[[], float] | None = None

    def __init__(self, *args: Any, random_action_prob: float = 0.0, **kwargs: Any):
        self.random_action_prob = float(random_action_prob)
        super().__init__(*args, **kwargs)

    def _sample_action(self, learning_starts: int, action_noise: Any = None,
                       n_envs: int = 1) -> tuple[np.ndarray, np.ndarray]:
        action, buffer_action = super()._sample_action(  # type: ignore[misc]
            learning_starts, action_noise, n_envs)
        p = self.random_action_prob
        if self.extra_random_prob is not None:
            p = min(1.0, p + self.extra_random_prob())
        if p > 0.0 and self.num_timesteps >= learning_starts:  # type: ignore[attr-defined]
            # numpy's global generator on purpose: SB3 seeds it with the run's seed
            mask = np.random.random(n_envs) < p  # noqa: NPY002
            if mask.any():
                # the buffer stores actions scaled to [-1, 1]; the env gets them unscaled
                shape = (int(mask.sum()), *buffer_action.shape[1:])
                scaled = np.random.uniform(-1.0, 1.0, size=shape)  # noqa: NPY002
                buffer_action = buffer_action.copy()
                action = action.copy()
                buffer_action[mask] = scaled
                action[mask] = self.policy.unscale_action(scaled)  # type: ignore[attr-defined]
        return action, buffer_action


class SaveHooksMixin:
    """Run ``model.before_save`` hooks (never saved themselves) right before SB3's ``save()``.

    A hook may set plain attributes on the model, which SB3 then saves in ``model.zip`` and
    restores on ``load()``: MAP stores the pool of states its planner needs at ``gsrl eval``
    (the replay buffer itself is not saved).
    """

    before_save: list[Callable[[Any], None]]

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(),  # type: ignore[misc]
                "before_save", "extra_random_prob"]

    def save(self, *args: Any, **kwargs: Any) -> None:
        for hook in getattr(self, "before_save", ()):
            hook(self)
        super().save(*args, **kwargs)  # type: ignore[misc]


class ExploringDDPG(SaveHooksMixin, RandomActionMixin, HERUpdateMixin, DDPG):
    """SB3 DDPG with F.3's random-action probability and HER's update (target clipping,
    action L2)."""

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        **DDPG.policy_aliases, "MultiInputPolicy": TD3GoalPolicy}


class ExploringTD3(SaveHooksMixin, RandomActionMixin, HERUpdateMixin, TD3):
    """SB3 TD3 with F.3's random-action probability and HER's update (target clipping,
    action L2)."""

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        **TD3.policy_aliases, "MultiInputPolicy": TD3GoalPolicy}


class ExploringSAC(SaveHooksMixin, RandomActionMixin, SAC):
    """SB3 SAC with F.3's random-action probability."""

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        **SAC.policy_aliases, "MultiInputPolicy": SACGoalPolicy}


class GoalDQN(SaveHooksMixin, DQN):
    """SB3 DQN (epsilon-greedy) with the save hooks and the same ``extra_random_prob`` hook as
    :class:`RandomActionMixin`: with that probability a uniformly random discrete action."""

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        **DQN.policy_aliases, "MultiInputPolicy": DQNGoalPolicy}

    extra_random_prob: Callable[[], float] | None = None

    def _sample_action(self, learning_starts: int, action_noise: Any = None,
                       n_envs: int = 1) -> tuple[np.ndarray, np.ndarray]:
        action, buffer_action = super()._sample_action(learning_starts, action_noise, n_envs)
        if self.extra_random_prob is not None and self.num_timesteps >= learning_starts:
            p = min(1.0, self.extra_random_prob())
            mask = np.random.random(n_envs) < p  # noqa: NPY002 - seeded by SB3
            if mask.any():
                action = action.copy()
                assert isinstance(self.action_space, spaces.Discrete)
                action[mask] = np.random.randint(  # noqa: NPY002
                    int(self.action_space.n), size=int(mask.sum()))
                buffer_action = action
        return action, buffer_action


ALGO_CLASSES: dict[str, type[OffPolicyAlgorithm]] = {
    "ddpg": ExploringDDPG, "td3": ExploringTD3, "sac": ExploringSAC, "dqn": GoalDQN,
}


def resolve_backbone(config: TrainConfig, action_space: spaces.Space) -> str:
    """``auto`` -> ``dqn`` for discrete actions, ``ddpg`` otherwise; check compatibility.

    :raises ValueError: a continuous backbone on discrete actions or the reverse
    """
    discrete = isinstance(action_space, spaces.Discrete)
    backbone = config.backbone
    if backbone == "auto":
        return "dqn" if discrete else "ddpg"
    if discrete != (backbone == "dqn"):
        kind = "discrete" if discrete else "continuous"
        raise ValueError(f"backbone={backbone!r} does not fit the env's {kind} actions; "
                         f"use {'dqn' if discrete else 'ddpg, td3 or sac'} (or auto)")
    return backbone


def make_model(config: TrainConfig, env: VecEnv,
               replay_buffer_class: type[HerReplayBuffer] = HerReplayBuffer,
               replay_buffer_kwargs: dict[str, Any] | None = None,
               tensorboard_log: str | None = None,
               reward_levels: tuple[float, float] = (-1.0, 0.0)) -> OffPolicyAlgorithm:
    """Create the SB3 model for ``config`` on ``env`` with a HER replay buffer.

    Adam is PyTorch's fused implementation (the same update, fewer kernel launches).

    :param config: validated run configuration
    :param env: the (wrapped) training VecEnv
    :param replay_buffer_class: ``HerReplayBuffer`` or a subclass (GSRL, CHER)
    :param replay_buffer_kwargs: extra kwargs for the buffer class
    :param tensorboard_log: unused by gsrl (the run's logger is set explicitly)
    :param reward_levels: ``(failure, success)`` rewards of the env, for the TD-target bounds
        (``config.target_clip``)
    """
    from gsrl.resolve import unset_keys

    if unset_keys(config):
        raise ConfigError(f"make_model needs a resolved config (gsrl.resolve.resolve_config); "
                          f"unset: {', '.join(unset_keys(config))}")
    backbone = resolve_backbone(config, env.action_space)
    if config.target_update != "step" and backbone not in ("ddpg", "td3"):
        raise ConfigError(f"target_update={config.target_update} needs backbone ddpg or td3 "
                          f"(got {backbone}: SB3's own update)")
    if config.value_bound != "none" and backbone not in ("ddpg", "td3"):
        raise ConfigError(f"value_bound={config.value_bound} needs backbone ddpg or td3 "
                          f"(got {backbone}: SB3's own update)")
    if config.absorbing_terminals and backbone not in ("ddpg", "td3"):
        raise ConfigError(f"absorbing_terminals=true needs backbone ddpg or td3 "
                          f"(got {backbone}: SB3's own update)")
    if config.imitation > 0 and backbone not in ("ddpg", "td3"):
        raise ConfigError(f"imitation={config.imitation} needs backbone ddpg or td3 "
                          f"(got {backbone}: SB3's own update)")
    if config.imitation > 0 and not issubclass(replay_buffer_class, GoalHerReplayBuffer):
        raise ConfigError(f"imitation={config.imitation} needs a GoalHerReplayBuffer, not "
                          f"{replay_buffer_class.__name__}")
    buffer_kwargs = {"n_sampled_goal": config.n_sampled_goal,
                     "goal_selection_strategy": config.goal_selection_strategy}
    if config.target_relabel > 0:
        if not issubclass(replay_buffer_class, GoalHerReplayBuffer):
            raise ConfigError(f"target_relabel={config.target_relabel} needs a "
                              f"GoalHerReplayBuffer, not {replay_buffer_class.__name__}")
        buffer_kwargs["target_relabel"] = config.target_relabel
    buffer_kwargs.update(replay_buffer_kwargs or {})
    common: dict[str, Any] = dict(
        policy="MultiInputPolicy",
        env=env,
        learning_rate=config.learning_rate,
        buffer_size=config.buffer_size,
        learning_starts=config.learning_starts,
        batch_size=config.batch_size,
        gamma=config.gamma,
        train_freq=(1, "episode"),
        gradient_steps=config.gradient_steps,
        replay_buffer_class=replay_buffer_class,
        replay_buffer_kwargs=buffer_kwargs,
        policy_kwargs={"net_arch": list(config.net_arch), "activation_fn": th.nn.ReLU,
                       "optimizer_kwargs": {"fused": True},
                       **({"features_extractor_class": BoundsScaledExtractor}
                          if config.input_scale == "bounds" else {})},
        seed=config.seed,
        device=config.device,
        verbose=0,
        tensorboard_log=tensorboard_log,
    )
    if backbone == "dqn":
        d = config.dqn
        return GoalDQN(**common, tau=1.0, target_update_interval=d.target_update_interval,
                   exploration_fraction=d.exploration_fraction,
                   exploration_initial_eps=d.exploration_initial_eps,
                   exploration_final_eps=d.exploration_final_eps)
    assert isinstance(env.action_space, spaces.Box)
    noise = None
    if backbone in ("ddpg", "td3") and config.action_noise > 0:
        dim = int(np.prod(env.action_space.shape))
        noise = NormalActionNoise(np.zeros(dim), config.action_noise * np.ones(dim))
    cls: Any = ALGO_CLASSES[backbone]
    extra: dict[str, Any] = {}
    if backbone in ("ddpg", "td3"):   # SAC keeps SB3's update (implementation_details)
        extra = {"action_l2": float(config.action_l2 or 0.0),
                 "action_preact_l2": float(config.action_preact_l2),
                 "action_preact_margin": float(config.action_preact_margin),
                 "action_preact_when": config.action_preact_when,
                 "target_bounds": return_bounds(reward_levels, config.gamma)
                 if config.target_clip else None,
                 "target_update": config.target_update,
                 "imitation": float(config.imitation),
                 "imitation_filter": config.imitation_filter,
                 "absorbing_terminals": bool(config.absorbing_terminals)}
    return cls(**common, tau=config.tau, action_noise=noise,
               random_action_prob=config.random_action_prob, **extra)


def value_function(model: OffPolicyAlgorithm,
                   reward_levels: tuple[float, float] = (-1.0, 0.0)) -> ValueFunction:
    """Batched ``V(o, g)`` from the model's critic, for goal proposers (Eq. 4).

    DDPG/TD3/SAC: ``Q(o, pi(o, g), g)`` with the deterministic actor (first critic);
    DQN: ``max_a Q(o, a, g)``. Inputs are raw (goal proposers work in raw goal coordinates)
    and normalised here with the model's ``VecNormalize`` statistics, exactly as a sampled
    batch is before a gradient step. Values are returned in the -1-per-step convention
    (``V = -(1 - gamma^d) / (1 - gamma)`` for a goal ``d`` steps away), whatever the env's
    reward levels: ``(V - s/(1-gamma)) / (s - f)`` for failure/success rewards ``f``/``s``
    (0/1 rewards: ``V - 1/(1-gamma)``), so MAP's distances and MEGA's cutoff mean the same on
    every env.

    :param model: a trained or training SB3 model with dict observations
    :param reward_levels: ``(failure, success)`` rewards of the env
    :return: function of ``(observations (n, obs_dim), achieved_goals (n, goal_dim),
        goals (n, goal_dim))`` returning values (n,)
    """
    policy = model.policy
    fail, success = (float(r) for r in reward_levels)
    shift = success / (1.0 - float(model.gamma))
    scale = (success - fail) if success != fail else 1.0

    def v(observations: np.ndarray, achieved_goals: np.ndarray, goals: np.ndarray) -> np.ndarray:
        obs: Any = {"observation": np.asarray(observations, dtype=np.float32),
                    "achieved_goal": np.asarray(achieved_goals, dtype=np.float32),
                    "desired_goal": np.asarray(goals, dtype=np.float32)}
        norm = model._vec_normalize_env   # set by SB3 when the env is wrapped by VecNormalize
        if norm is not None:
            obs = norm.normalize_obs(obs)
        return (raw_values(obs) - shift) / scale

    def raw_values(obs: Any) -> np.ndarray:
        with th.no_grad():
            tensor_obs, _ = policy.obs_to_tensor(obs)
            if isinstance(model, DQN):
                q = model.q_net(tensor_obs)
                # amax, not max(dim=1): the latter took ~6 ms a call on a busy 2-core machine
                return q.amax(dim=1).cpu().numpy()
            actions = policy.actor(tensor_obs)  # type: ignore[operator]
            q1 = policy.critic(tensor_obs, actions)[0]  # type: ignore[operator]
            return q1.squeeze(-1).cpu().numpy()

    return v
