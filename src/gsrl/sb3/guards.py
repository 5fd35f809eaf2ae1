"""Guards against NaN and inf: stop a run at the first non-finite value, with its step.

Stable-Baselines3 does not check for non-finite numbers: a NaN observation or reward is
stored in the replay buffer, a NaN loss turns every network weight into NaN, and training then
goes on for hours on garbage while the logs show ``nan``. Two guards stop that early:

- :class:`FiniteCheckWrapper` (a Gymnasium wrapper) checks every observation key, the reward
  and the action of every ``reset()`` / ``step()``. It raises before SB3 sees the value, so a
  bad transition never reaches the replay buffer (SB3 stores a transition after ``env.step``
  returns) nor, when the wrapper sits directly around the base env, the transition graph.
- :class:`FiniteLossCallback` (an SB3 callback) checks, after every training phase, the
  ``train/`` values the algorithm logged (critic/actor loss, entropy coefficient, ...) and every
  policy parameter, optionally keeping a copy of the last good parameters and optimiser state.

Both raise :class:`NonFiniteError`, which carries the env step and where the value was seen.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback

__all__ = ["FiniteCheckWrapper", "FiniteLossCallback", "NonFiniteError", "first_non_finite"]


class NonFiniteError(RuntimeError):
    """A NaN or inf was found; the message is one line.

    :param step: env step at which it was found (see the guard that raised for the exact
        meaning)
    :param where: what held it, e.g. ``"observation['observation']"``, ``"reward"``,
        ``"train/critic_loss"``, ``"policy parameters"``
    :param detail: extra words for the message (e.g. ``"nan at index 2"``)
    """

    def __init__(self, step: int, where: str, detail: str = "") -> None:
        self.step = int(step)
        self.where = where
        self.detail = detail
        text = f"non-finite value in {where} at env step {self.step}"
        super().__init__(f"{text} ({detail})" if detail else text)


def first_non_finite(value: Any) -> str | None:
    """Describe the first NaN/inf in ``value`` (a number or an array), or ``None`` if finite.

    Integer and boolean arrays are always finite and are not scanned.

    :return: e.g. ``"nan at index 3"``, ``"inf"`` (scalars), ``None``
    """
    arr = np.asarray(value)
    if arr.dtype.kind == "O":  # e.g. a list mixing Python and numpy numbers
        try:
            arr = arr.astype(np.float64)
        except (TypeError, ValueError):
            return None  # not numbers: nothing this guard can judge
    if arr.dtype.kind not in "fc":
        return None
    if np.isfinite(arr).all():
        return None
    flat = arr.reshape(-1)
    i = int(np.flatnonzero(~np.isfinite(flat))[0])
    bad = flat[i]
    kind = "nan" if np.isnan(bad) else ("-inf" if np.real(bad) < 0 else "inf")
    return kind if arr.ndim == 0 else f"{kind} at index {i}"


class FiniteCheckWrapper(gym.Wrapper):
    """Raise :class:`NonFiniteError` on a NaN/inf observation, reward or action.

    Checks, per call: every key of a dict observation (``observation['<key>']``) or the whole
    array observation (``observation``), the reward (``reward``) and, before passing it on,
    the action (``action``). Place it directly around the base env so a bad value is caught
    before the transition graph, goal proposers or the replay buffer see it.

    ``step`` of the error: the number of env steps taken through this wrapper *including* the
    one that produced the value (a bad action: the step it was meant for); at ``reset()``, the
    number of steps taken so far. With one training env this is SB3's ``num_timesteps`` after
    the step. Set :attr:`steps` when continuing a run so the count continues.

    :param env: the env to check
    :param steps: env steps already taken (a resumed run's ``num_timesteps``)
    """

    def __init__(self, env: gym.Env, steps: int = 0) -> None:
        super().__init__(env)
        self.steps = int(steps)

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._check_observation(obs)
        return obs, info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        self.steps += 1
        bad = first_non_finite(action)
        if bad is not None:
            raise NonFiniteError(self.steps, "action", bad)
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._check_observation(obs)
        bad = first_non_finite(reward)
        if bad is not None:
            raise NonFiniteError(self.steps, "reward", bad)
        return obs, reward, terminated, truncated, info

    def _check_observation(self, obs: Any) -> None:
        items = obs.items() if isinstance(obs, Mapping) else (("", obs),)
        for key, value in items:
            bad = first_non_finite(value)
            if bad is not None:
                where = f"observation[{key!r}]" if isinstance(obs, Mapping) else "observation"
                raise NonFiniteError(self.steps, where, bad)


class FiniteLossCallback(BaseCallback):
    """After every training phase, raise :class:`NonFiniteError` on a NaN/inf logged loss or
    policy parameter.

    A training phase is one ``model.train()`` call (for gsrl's ``train_freq=(1, "episode")``:
    the gradient steps after each episode). The checks run at the start of the next rollout
    (SB3 calls ``train()`` between rollouts) and once more at the end of training, and look at:

    - ``train/<name>`` values in ``model.logger.name_to_value`` (what ``train()`` logged:
      ``train/critic_loss``, ``train/actor_loss``, ``train/ent_coef``, ...), ``where`` = the key;
    - every parameter of ``model.policy`` (actor, critic and their targets, or the Q-nets),
      ``where = "policy parameters"``, the parameter's name in the message;
    - the parameters of ``modules`` (e.g. ``{"selector": proposer.selector.net}``),
      ``where = "<name> parameters"``.

    ``step`` of the error is ``model.num_timesteps`` when the bad values were found: the
    training phase that produced them ran after that many env steps.

    With ``keep_last_good``, each passed check stores a copy of the policy's parameters and
    of every optimiser's state (:attr:`last_good_step` says when); :meth:`restore_last_good`
    puts them back, so a checkpoint written after the error holds the last good state, not the
    NaNs (the optimiser's moments are restored too: they are NaN after a NaN gradient).

    :param modules: more ``torch.nn.Module`` s to check, by name
    :param keep_last_good: keep a copy of the last checked-good policy and optimiser state
    """

    def __init__(self, modules: Mapping[str, th.nn.Module] | None = None,
                 keep_last_good: bool = False, verbose: int = 0) -> None:
        super().__init__(verbose)
        self.modules = dict(modules or {})
        self.keep_last_good = keep_last_good
        self.last_good_step: int | None = None
        self._last_good: dict[str, Any] | None = None

    # ------------------------------------------------------------------ SB3 hooks
    def _on_training_start(self) -> None:
        self.check()

    def _on_rollout_start(self) -> None:
        self.check()

    def _on_step(self) -> bool:
        return True

    def _on_training_end(self) -> None:
        self.check()

    # ------------------------------------------------------------------ checks
    def check(self) -> None:
        """Run every check now; on success, snapshot the state if ``keep_last_good``.

        :raises NonFiniteError: the first non-finite logged ``train/`` value or parameter
        """
        step = int(self.model.num_timesteps)
        for key, value in self.model.logger.name_to_value.items():
            if key.startswith("train/"):
                try:
                    number = float(value)
                except (TypeError, ValueError):
                    continue
                if not math.isfinite(number):
                    raise NonFiniteError(step, key, f"logged {number}")
        _check_parameters(self.model.policy, "policy parameters", step)
        for name, module in self.modules.items():
            _check_parameters(module, f"{name} parameters", step)
        if self.keep_last_good:
            self._last_good = {"policy": _clone_state(self.model.policy.state_dict()),
                               "optimizers": {name: copy.deepcopy(opt.state_dict())
                                              for name, opt in _optimizers(self.model.policy)}}
            self.last_good_step = step

    def restore_last_good(self) -> int | None:
        """Load the last good policy parameters and optimiser states back into the model.

        :return: the env step of the restored state, or ``None`` if none was kept (then
            nothing changes)
        """
        if self._last_good is None:
            return None
        policy = self.model.policy
        policy.load_state_dict(self._last_good["policy"])
        saved = self._last_good["optimizers"]
        for name, opt in _optimizers(policy):
            if name in saved:
                opt.load_state_dict(saved[name])
        return self.last_good_step


def _check_parameters(module: th.nn.Module, where: str, step: int) -> None:
    params = list(module.parameters())
    if not params:
        return
    with th.no_grad():
        finite = th.stack([th.isfinite(p).all() for p in params]).all()
        if bool(finite):
            return
        for name, p in module.named_parameters():
            if not bool(th.isfinite(p).all()):
                n_bad = int((~th.isfinite(p)).sum())
                raise NonFiniteError(step, where, f"{name}: {n_bad} of {p.numel()} values")
    raise NonFiniteError(step, where)  # pragma: no cover - a parameter outside named_parameters


def _clone_state(state: Mapping[str, th.Tensor]) -> dict[str, th.Tensor]:
    return {k: v.detach().clone() for k, v in state.items()}


def _optimizers(policy: th.nn.Module) -> list[tuple[str, th.optim.Optimizer]]:
    """SB3 keeps one optimiser per network on the network (``actor.optimizer``,
    ``critic.optimizer``, DQN's ``policy.optimizer``): every such optimiser, by module name."""
    found: list[tuple[str, th.optim.Optimizer]] = []
    for name, module in policy.named_modules():
        opt = getattr(module, "optimizer", None)
        if isinstance(opt, th.optim.Optimizer):
            found.append((name or "policy", opt))
    return found
