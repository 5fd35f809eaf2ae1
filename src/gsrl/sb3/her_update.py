"""DDPG/TD3 gradient steps as the HER benchmark takes them, and fast.

:class:`HERUpdateMixin` replaces SB3's ``TD3.train`` (DDPG is TD3 with one critic, no target
noise and no policy delay) with the same algorithm plus the two parts of OpenAI's HER
``ddpg.py`` that SB3 lacks:

- **target clipping**: ``y = clip(r + gamma (1 - d) Q'(s', pi'(s')), lo, hi)`` with
  ``[lo, hi]`` the discounted return range the rewards allow (:func:`return_bounds`:
  ``[-1/(1-gamma), 0]`` for -1/0 rewards, HER's ``clip_return``);
- **action L2 penalty**: ``L_pi = -mean Q(s, pi(s)) + action_l2 * mean(pi(s)^2)`` on the
  scaled actions in [-1, 1] (HER's ``action_l2 = 1``).

and, with ``value_bound=map`` (beyond the paper and HER), the map's bound: a batch that carries
``next_value_upper`` (:class:`~gsrl.sb3.map_bound.MapValueBound`, the bound on ``V(s', g)``
from the hops the transition graph knows) has each target clipped to
``r + gamma (1 - d) * next_value_upper`` (:func:`map_bounded_target`); ``train/value_bound_cut``
logs the share of targets the bound lowered.

and, with ``imitation`` > 0 (beyond the paper and HER), goal-conditioned behaviour cloning of
the replay's own routes: the actor loss gains ``imitation * mean ||pi(s, g) - a||^2`` over the
rows HER relabelled (their goal ``g`` is an achieved goal later in the same episode, so the
stored action ``a`` is one step of a route that reached ``g``: GCSL's relabelled successes,
Ghosh et al. 2019), kept where the critic prefers the stored action to the actor's with
``imitation_filter="q"`` (Nair et al. 2018's Q-filter; :func:`imitation_term`);
``train/imitation_kept`` logs the share of relabelled rows imitated.

and, with ``action_preact_l2`` > 0 (beyond the paper and HER), an L2 penalty on the actor's
pre-tanh outputs ``u`` (``pi = tanh(u)``): ``L_pi += action_preact_l2 * mean(u^2)``
(:func:`preact_penalty`; rlkit's ``policy_pre_activation_weight``). HER's penalty on ``pi``
has no gradient where ``tanh`` saturates; this one has, so an actor whose outputs sit at
``+-1`` whatever the state and goal is pulled back into the range where ``Q`` can steer it.
With ``action_preact_margin`` ``m`` > 0 only the part of ``|u|`` beyond ``m`` is penalised,
``mean(max(|u| - m, 0)^2)``: actions up to ``tanh(m)`` cost nothing, deep saturation does.
With ``action_preact_when="collapsed"`` the penalty applies only on the updates whose batch of
actions is a collapsed actor's, one saturated action whatever the state and goal
(:func:`collapsed`); ``train/preact_on`` logs the share of actor updates it applied to (between
two dumps of the log). On the
rooms maze a raw-input actor collapses to one corner action and its map freezes; a healthy
actor's batch spreads its actions over the state and goal, so its updates stay SB3's.

and, as an option, the HER code's schedule of the target networks: ``target_update="phase"``
moves them once, after the phase's last gradient step (its ``update_target_net()`` after
``n_batches`` calls of ``train()``), instead of after every gradient step (SB3, the default).

and does the same arithmetic with less overhead than SB3's loop:

- the dict observations are flattened once per batch (SB3's ``CombinedExtractor`` has no
  parameters here, so actor, critic and both targets see the same tensor) instead of once per
  network call;
- the actor step back-propagates into the actor's parameters only
  (``backward(inputs=...)``), not into the critic's, whose gradients SB3 computes and drops;
- the Polyak update is one ``torch._foreach_lerp_`` per network
  (``target + tau (param - target)``, SB3: ``(1 - tau) target + tau param``);
- losses stay tensors until the end of the phase (one host sync, not two per step).

Fused Adam comes with the optimiser (``optimizer_kwargs={"fused": True}``,
:func:`gsrl.sb3.agents.make_model`). With ``target_bounds=None`` and ``action_l2=0`` this is
SB3's update.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
import torch.nn.functional as F


def return_bounds(reward_levels: tuple[float, float], gamma: float) -> tuple[float, float]:
    """The range of discounted returns ``sum_t gamma^t r_t`` when every reward lies between
    the two levels: ``[min / (1 - gamma), max / (1 - gamma)]``.

    -1/0 rewards give ``[-1/(1-gamma), 0]`` (HER's ``clip_return``); 0/1 rewards (Gymnasium-
    Robotics' mazes) ``[0, 1/(1-gamma)]``.

    :param reward_levels: ``(failure reward, success reward)`` of a sparse goal reward
    :param gamma: discount in (0, 1)
    """
    lo, hi = sorted(float(r) for r in reward_levels)
    scale = 1.0 / (1.0 - float(gamma))
    return lo * scale, hi * scale


def td_target(rewards: th.Tensor, dones: th.Tensor, discounts: th.Tensor | float,
              next_q: th.Tensor, bounds: tuple[float, float] | None,
              absorbing_gamma: float | None = None) -> th.Tensor:
    """``y = r + gamma (1 - d) Q'``, clipped to ``bounds`` (HER's ``clip_return``) if given.

    With ``absorbing_gamma`` (the config key ``absorbing_terminals``) a terminal next state is
    absorbing, not worth 0: the agent stays there and gets its reward ``r`` for the same goal at
    every later step, ``V(s') = r / (1 - gamma)``, so ``y = r + gamma d r / (1 - gamma) +
    gamma (1 - d) Q'`` (``r / (1 - gamma)`` for a terminal transition). For -1/0 goal rewards
    a terminal state away from the goal is then the worst there is, not the best.
    """
    target = rewards + (1 - dones) * discounts * next_q
    if absorbing_gamma is not None:
        target = target + dones * discounts * rewards / (1.0 - absorbing_gamma)
    return target if bounds is None else target.clamp(bounds[0], bounds[1])


def map_bounded_target(target: th.Tensor, rewards: th.Tensor, dones: th.Tensor,
                       discounts: th.Tensor | float, next_upper: th.Tensor | None
                       ) -> tuple[th.Tensor, th.Tensor | None]:
    """The TD target clipped to ``r + gamma (1 - d) * next_upper`` (the map's bound on
    ``V(s', g)``; ``+inf``: no bound), and which targets the bound lowered; ``(target, None)``
    without a bound."""
    if next_upper is None:
        return target, None
    bound = th.where(th.isinf(next_upper), next_upper,
                     rewards + (1 - dones) * discounts * next_upper)
    return th.minimum(target, bound), target > bound


def actor_outputs(mu: th.nn.Module, obs: th.Tensor) -> tuple[th.Tensor, th.Tensor | None]:
    """The actor's actions and, when its last layer is a ``Tanh`` (SB3's DDPG/TD3 actor), the
    pre-activations under it: ``(tanh(u), u)``; ``(mu(obs), None)`` otherwise."""
    if isinstance(mu, th.nn.Sequential) and len(mu) > 1 and isinstance(mu[-1], th.nn.Tanh):
        u = mu[:-1](obs)
        return th.tanh(u), u
    return mu(obs), None


COLLAPSED_ABS = 0.9
"""A batch of actions whose mean ``|a|`` is above this is saturated (:func:`collapsed`)."""
COLLAPSED_STD = 0.1
"""... and one whose spread over the batch (std, averaged over the action dimensions) is below
this is the same action everywhere."""


def collapsed(actions: th.Tensor) -> th.Tensor:
    """``1.0`` when a batch of actions ``(n, action_dim)`` in [-1, 1] is one saturated action
    whatever the state and goal (mean ``|a|`` > :data:`COLLAPSED_ABS` and the mean over the
    action dimensions of the batch std < :data:`COLLAPSED_STD`), else ``0.0``; a 0-d float
    tensor on the actions' device, without gradient (no host sync)."""
    a = actions.detach()
    return ((a.abs().mean() > COLLAPSED_ABS) & (a.std(dim=0).mean() < COLLAPSED_STD)).float()


def preact_penalty(preact: th.Tensor, weight: float, margin: float = 0.0) -> th.Tensor:
    """``weight * mean(max(|u| - margin, 0)^2)`` over the batch and the action dimensions
    (``weight * mean(u^2)`` at ``margin`` 0)."""
    if margin > 0:
        preact = (preact.abs() - margin).clamp(min=0.0)
    return weight * preact.pow(2).mean()


def actor_objective(q: th.Tensor, actions: th.Tensor, action_l2: float) -> th.Tensor:
    """HER's actor loss ``-mean Q(s, pi(s)) + action_l2 * mean(pi(s)^2)`` (actions scaled to
    [-1, 1], so ``pi / max_u`` of the HER code is ``pi`` here)."""
    loss = -q.mean()
    return loss + action_l2 * actions.pow(2).mean() if action_l2 > 0 else loss


def imitation_term(pi: th.Tensor, actions: th.Tensor, relabelled: th.Tensor,
                   q_pi: th.Tensor | None, q_stored: th.Tensor | None, weight: float
                   ) -> tuple[th.Tensor, th.Tensor]:
    """Behaviour cloning of the stored actions of HER's relabelled rows, and the share kept.

    ``weight * sum_i m_i ||pi_i - a_i||^2 / max(1, sum_i r_i)`` with ``r_i`` the relabelled
    rows and ``m_i = r_i`` (no filter) or ``m_i = r_i [Q(s_i, a_i) > Q(s_i, pi_i)]`` (the
    Q-filter, when both values are given): the mean over relabelled rows of the squared
    distance to the stored action, filtered rows counting 0.

    :param pi: the actor's actions, ``(n, action_dim)`` (with gradients)
    :param actions: the stored actions, ``(n, action_dim)``
    :param relabelled: ``(n, 1)`` bool, the rows whose goal HER relabelled
    :param q_pi: ``Q(s, pi(s))`` ``(n, 1)``, or None for no filter
    :param q_stored: ``Q(s, a)`` ``(n, 1)``, or None for no filter
    :param weight: the term's weight
    :return: ``(loss, share of the relabelled rows kept)``
    """
    mask = relabelled.reshape(-1)
    if q_pi is not None and q_stored is not None:
        mask = mask & (q_stored.detach().reshape(-1) > q_pi.detach().reshape(-1))
    n = relabelled.sum().clamp(min=1)
    sq = (pi - actions).pow(2).sum(dim=1)
    loss = weight * (sq * mask).sum() / n
    return loss, mask.sum() / n


def sparse_reward_levels(env: Any) -> tuple[float, float]:
    """``(failure reward, success reward)`` of a goal env, read off its ``compute_reward``: the
    reward for a goal far from the achieved one and for the achieved goal itself (-1/0 for
    gsrl's and the Fetch tasks, 0/1 for Gymnasium-Robotics' mazes).

    :param env: a GoalEnv (wrapped or not) with an ``achieved_goal`` observation box
    :return: ``(-1.0, 0.0)`` when the two cannot be read off (no finite reward, or equal)
    """
    base = env.unwrapped
    box = env.observation_space["achieved_goal"]
    low = np.where(np.isfinite(box.low), box.low, -1.0).astype(np.float64)
    high = np.where(np.isfinite(box.high), box.high, 1.0).astype(np.float64)
    ag = ((low + high) / 2.0).astype(box.dtype)
    far = (ag + 1e3 * (1.0 + high - low)).astype(box.dtype)
    try:
        success = float(np.asarray(base.compute_reward(ag, ag, {})).reshape(-1)[0])
        failure = float(np.asarray(base.compute_reward(ag, far, {})).reshape(-1)[0])
    except Exception:
        return -1.0, 0.0
    if not (np.isfinite(success) and np.isfinite(failure)) or success == failure:
        return -1.0, 0.0
    return failure, success


def _flatten_once(policy: Any) -> bool:
    """Whether one flattening of the observations serves actor, critic and their targets:
    every features extractor is parameter-free and of the same class (SB3's default
    ``CombinedExtractor`` over Box spaces)."""
    extractors = [policy.actor.features_extractor, policy.actor_target.features_extractor,
                  policy.critic.features_extractor, policy.critic_target.features_extractor]
    return (len({type(e) for e in extractors}) == 1
            and not any(p.numel() for e in extractors for p in e.parameters()))


class HERUpdateMixin:
    """TD3/DDPG ``train()`` with HER's target clipping and action penalty (module docstring).

    :param target_bounds: ``(lo, hi)`` the TD target is clipped to; ``None``: no clipping
    :param action_l2: weight of the actor's action L2 penalty; 0: none
    :param action_preact_l2: weight of the penalty on the actor's pre-tanh outputs; 0: none
    :param action_preact_margin: ``|u|`` up to this is not penalised (:func:`preact_penalty`)
    :param action_preact_when: ``"always"``, or ``"collapsed"``: only on the updates whose
        batch of actions is :func:`collapsed`
    :param target_update: ``"step"``: Polyak-average the target networks after every actor
        update (SB3); ``"phase"``: once per ``train()`` call, after its last gradient step (the
        HER code's ``update_target_net()`` once per cycle)
    :param imitation: weight of the behaviour cloning of relabelled rows (:func:`imitation_term`);
        0: none
    :param imitation_filter: ``"q"``: only where ``Q(s, a) > Q(s, pi(s))``; ``"none"``: every
        relabelled row
    :param absorbing_terminals: value a terminal next state as absorbing (:func:`td_target`)
    """

    def __init__(self, *args: Any, target_bounds: tuple[float, float] | None = None,
                 action_l2: float = 0.0, action_preact_l2: float = 0.0,
                 action_preact_margin: float = 0.0, action_preact_when: str = "always",
                 target_update: str = "step",
                 imitation: float = 0.0, imitation_filter: str = "q",
                 absorbing_terminals: bool = False, **kwargs: Any):
        if action_preact_when not in ("always", "collapsed"):
            raise ValueError(f"action_preact_when={action_preact_when!r}: always or collapsed")
        self.action_preact_when = action_preact_when
        if target_update not in ("step", "phase"):
            raise ValueError(f"target_update={target_update!r}: step or phase")
        if imitation_filter not in ("q", "none"):
            raise ValueError(f"imitation_filter={imitation_filter!r}: q or none")
        if not imitation >= 0.0:
            raise ValueError(f"imitation={imitation}: a weight >= 0")
        self.imitation = float(imitation)
        self.imitation_filter = imitation_filter
        self.target_bounds = None if target_bounds is None else (
            float(target_bounds[0]), float(target_bounds[1]))
        self.action_l2 = float(action_l2)
        if not action_preact_l2 >= 0.0:
            raise ValueError(f"action_preact_l2={action_preact_l2}: a weight >= 0")
        self.action_preact_l2 = float(action_preact_l2)
        if not action_preact_margin >= 0.0:
            raise ValueError(f"action_preact_margin={action_preact_margin}: a margin >= 0")
        self.action_preact_margin = float(action_preact_margin)
        self.target_update = target_update
        self.absorbing_terminals = bool(absorbing_terminals)
        super().__init__(*args, **kwargs)

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        policy: Any = self.policy  # type: ignore[attr-defined]
        if not _flatten_once(policy):   # e.g. a learned features extractor: SB3's loop
            if self.target_bounds is not None or self.action_l2 > 0 \
                    or self.action_preact_l2 > 0 \
                    or self.target_update != "step" or self.absorbing_terminals \
                    or getattr(self.replay_buffer, "value_bound", None) is not None:  # type: ignore[attr-defined]
                raise ValueError("target clipping, action_l2, action_preact_l2, "
                                 "target_update=phase, "
                                 "absorbing_terminals and value_bound=map need "
                                 "parameter-free features extractors "
                                 "(SB3's CombinedExtractor)")
            super().train(gradient_steps, batch_size)  # type: ignore[misc]
            return
        actor, critic = policy.actor, policy.critic
        actor_target, critic_target = policy.actor_target, policy.critic_target
        policy.set_training_mode(True)
        self._update_learning_rate(  # type: ignore[attr-defined]
            [actor.optimizer, critic.optimizer])
        actor_params = list(actor.parameters())
        pairs = [(list(critic.parameters()), list(critic_target.parameters())),
                 (actor_params, list(actor_target.parameters()))]
        norm_stats = [(self.critic_batch_norm_stats,  # type: ignore[attr-defined]
                       self.critic_batch_norm_stats_target),  # type: ignore[attr-defined]
                      (self.actor_batch_norm_stats,  # type: ignore[attr-defined]
                       self.actor_batch_norm_stats_target)]  # type: ignore[attr-defined]
        flatten = critic.extract_features
        extractor = critic.features_extractor
        tau = float(self.tau)  # type: ignore[attr-defined]
        noise_std = float(self.target_policy_noise)  # type: ignore[attr-defined]
        noise_clip = float(self.target_noise_clip)  # type: ignore[attr-defined]
        delay = int(self.policy_delay)  # type: ignore[attr-defined]
        gamma = float(self.gamma)  # type: ignore[attr-defined]
        per_step = self.target_update == "step"
        absorbing_gamma = gamma if self.absorbing_terminals else None

        def polyak() -> None:
            with th.no_grad():
                for params, targets in pairs:
                    th._foreach_lerp_(targets, params, tau)
                for stats, stats_target in norm_stats:
                    for s, t in zip(stats, stats_target, strict=True):
                        t.copy_(s)

        critic_losses: list[th.Tensor] = []
        actor_losses: list[th.Tensor] = []
        bound_cuts: list[th.Tensor] = []
        imitation_kept: list[th.Tensor] = []
        preact_on: list[th.Tensor] = []
        for _ in range(gradient_steps):
            self._n_updates += 1  # type: ignore[attr-defined]
            data = self.replay_buffer.sample(  # type: ignore[attr-defined]
                batch_size, env=self._vec_normalize_env)  # type: ignore[attr-defined]
            discounts = getattr(data, "discounts", None)
            if discounts is None:
                discounts = gamma
            with th.no_grad():
                obs = flatten(data.observations, extractor)
                next_obs = flatten(data.next_observations, extractor)
                # y = r + gamma (1 - d) min_i Q'_i(s', pi'(s') + clipped noise)  (TD3; DDPG: no
                # noise, one critic), clipped to the return range (HER's clip_return)
                next_actions = actor_target.mu(next_obs)
                if noise_std > 0:
                    noise = data.actions.clone().normal_(0, noise_std).clamp(
                        -noise_clip, noise_clip)
                    next_actions = (next_actions + noise).clamp(-1, 1)
                x_next = th.cat([next_obs, next_actions], dim=1)
                next_q = critic_target.q_networks[0](x_next)
                for q_net in critic_target.q_networks[1:]:
                    next_q = th.minimum(next_q, q_net(x_next))
                target = td_target(data.rewards, data.dones, discounts, next_q,
                                   self.target_bounds, absorbing_gamma)
                target, cut = map_bounded_target(target, data.rewards, data.dones, discounts,
                                                 getattr(data, "next_value_upper", None))
                if cut is not None:
                    bound_cuts.append(cut.float().mean())
            x = th.cat([obs, data.actions], dim=1)
            critic_loss = sum(F.mse_loss(q_net(x), target) for q_net in critic.q_networks)
            assert isinstance(critic_loss, th.Tensor)
            critic.optimizer.zero_grad()
            critic_loss.backward()
            critic.optimizer.step()
            critic_losses.append(critic_loss.detach())

            if self._n_updates % delay == 0:  # type: ignore[attr-defined]
                if self.action_preact_l2 > 0:
                    pi, preact = actor_outputs(actor.mu, obs)
                    if preact is None:
                        raise ValueError("action_preact_l2 needs an actor whose last layer is "
                                         "a Tanh (SB3's DDPG/TD3 actor)")
                else:
                    pi, preact = actor.mu(obs), None
                q_pi = critic.q_networks[0](th.cat([obs, pi], dim=1))
                actor_loss = actor_objective(q_pi, pi, self.action_l2)
                if preact is not None:
                    penalty = preact_penalty(preact, self.action_preact_l2,
                                             self.action_preact_margin)
                    if self.action_preact_when == "collapsed":
                        gate = collapsed(pi)
                        preact_on.append(gate)
                        penalty = gate * penalty
                    actor_loss = actor_loss + penalty
                if self.imitation > 0:
                    relabelled = getattr(data, "relabelled", None)
                    if relabelled is None:
                        raise ValueError("imitation needs a replay buffer whose batches say "
                                         "which rows HER relabelled (GoalHerReplayBuffer)")
                    q_stored = None
                    if self.imitation_filter == "q":
                        with th.no_grad():
                            q_stored = critic.q_networks[0](x)
                    term, kept = imitation_term(pi, data.actions, relabelled,
                                                q_pi if q_stored is not None else None,
                                                q_stored, self.imitation)
                    actor_loss = actor_loss + term
                    imitation_kept.append(kept.detach())
                actor.optimizer.zero_grad()
                actor_loss.backward(inputs=actor_params)   # no critic gradients
                actor.optimizer.step()
                actor_losses.append(actor_loss.detach())
                if per_step:
                    polyak()
        if actor_losses and not per_step:   # the HER code: once per phase
            polyak()

        self.logger.record("train/n_updates", self._n_updates,  # type: ignore[attr-defined]
                           exclude="tensorboard")
        if actor_losses:
            self.logger.record("train/actor_loss",  # type: ignore[attr-defined]
                               float(th.stack(actor_losses).mean()))
        if critic_losses:
            self.logger.record("train/critic_loss",  # type: ignore[attr-defined]
                               float(th.stack(critic_losses).mean()))
        if bound_cuts:
            self.logger.record("train/value_bound_cut",  # type: ignore[attr-defined]
                               float(th.stack(bound_cuts).mean()))
        if imitation_kept:
            self.logger.record("train/imitation_kept",  # type: ignore[attr-defined]
                               float(th.stack(imitation_kept).mean()))
        if preact_on:   # averaged over every update phase between two dumps of the log
            self.logger.record_mean("train/preact_on",  # type: ignore[attr-defined]
                                    float(th.stack(preact_on).mean()))

