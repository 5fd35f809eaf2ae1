"""MEGA: maximum entropy gain exploration (Pitis et al., ICML 2020).

"Maximum Entropy Gain Exploration for Long Horizon Multi-goal Reinforcement Learning", Silviu
Pitis, Harris Chan, Stephen Zhao, Bradly Stadie, Jimmy Ba. Each episode's behaviour goal is an
*achieved* goal from the replay buffer chosen to grow the entropy of the achieved-goal
distribution (their ``DensityAchievedGoalCuriosity`` with a ``RawKernelDensity``, mrl):

1. sample ``candidates`` (100) achieved goals from the buffer;
2. drop those the critic deems unreachable from the episode's start: ``V(s_0, g) < cutoff``;
   the cutoff adapts to the agent's success on its own behaviour goals (raised by 1 when it
   succeeds on <= 30% of the last 10, lowered by 1 at >= 70%, between a floor derived from the
   horizon and ``initial_cutoff`` = -3);
3. pick the reachable candidate of **lowest density** under a Gaussian kernel density estimate
   (bandwidth 0.1) fitted on 10,000 achieved goals normalised to zero mean and unit variance.
   When no candidate is reachable, the one of highest value;
4. go-explore: once the behaviour goal has been reached ``k`` times in an episode, actions are
   uniformly random with an extra probability ``k * 0.1`` (mrl's ``go_eexplore``), so the agent
   explores beyond the frontier goal instead of waiting on it (:class:`GoExploreWrapper`
   counts, the model's ``extra_random_prob`` hook acts).

The numerical core is numpy only: :func:`normalise`, :func:`kde_log_density`,
:func:`mega_pick`, :class:`AdaptiveCutoff`. Differences from mrl are listed in
``docs/implementation_details.md``.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from scipy.special import logsumexp

from gsrl.baselines._buffer import StateSource
from gsrl.proposers.base import GoalProposer

__all__ = ["AdaptiveCutoff", "GoExploreWrapper", "MEGAProposer", "kde_log_density",
           "mega_pick", "normalise"]


def normalise(samples: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and std (+1e-4, as mrl) per dimension of ``samples`` ``(n, d)``."""
    x = np.asarray(samples, dtype=np.float64)
    assert x.ndim == 2 and x.shape[0] > 0, f"samples must be (n>0, d), got {x.shape}"
    return x.mean(axis=0), x.std(axis=0) + 1e-4


def kde_log_density(data: np.ndarray, queries: np.ndarray, bandwidth: float) -> np.ndarray:
    """Log density of an isotropic Gaussian KDE (scikit-learn's ``KernelDensity`` formula):

        log p(q) = logsumexp_i(-||q - x_i||^2 / (2 h^2)) - log n - (d/2) log(2 pi h^2)

    :param data: kernel centres ``(n, d)``
    :param queries: points ``(m, d)``
    :param bandwidth: ``h`` > 0
    :return: ``(m,)`` log densities
    """
    x = np.asarray(data, dtype=np.float64)
    q = np.asarray(queries, dtype=np.float64)
    assert x.ndim == 2 and q.ndim == 2 and x.shape[1] == q.shape[1], (x.shape, q.shape)
    n, d = x.shape
    d2 = (np.sum(q**2, axis=1)[:, None] - 2.0 * q @ x.T + np.sum(x**2, axis=1)[None, :])
    d2 = np.maximum(d2, 0.0)
    return (logsumexp(-d2 / (2.0 * bandwidth**2), axis=1) - np.log(n)
            - 0.5 * d * np.log(2.0 * np.pi * bandwidth**2))


def mega_pick(log_density: np.ndarray, values: np.ndarray, cutoff: float) -> int:
    """Index of the lowest-density candidate among the reachable ones (``value >= cutoff``);
    the highest-value candidate when none is reachable (mrl's ``argmin`` with unreachable
    scores replaced by ``-1e-8 * q``).

    :param log_density: ``(n,)`` log densities of the candidates
    :param values: ``(n,)`` critic values ``V(s_0, g)``
    :param cutoff: reachability threshold on the value
    """
    logp = np.asarray(log_density, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    assert logp.shape == v.shape and logp.ndim == 1 and logp.size > 0, (logp.shape, v.shape)
    reachable = v >= cutoff
    if not reachable.any():
        return int(np.argmax(v))
    return int(np.flatnonzero(reachable)[np.argmin(logp[reachable])])


class AdaptiveCutoff:
    """mrl's dynamic value cutoff for "reachable" goals.

    After every ``window`` behaviour-goal outcomes: success rate >= ``high`` lowers the cutoff
    by 1 (harder goals allowed), <= ``low`` raises it by 1 (at most ``initial``); the outcomes
    are then cleared. The cutoff never goes below ``min_cutoff``, which starts at ``initial``
    and follows the lowest value seen, down to the floor ``-(1 - r^(0.8 T)) / (1 - r)``,
    ``r = min(gamma, 0.99)``: the value of failing for 80% of a ``T``-step episode.

    :param initial: starting (and largest) cutoff (mrl: -3)
    :param gamma: discount factor of the critic
    :param horizon: ``T``, steps per training episode
    :param low: success rate at or below which the cutoff rises (mrl: 0.3)
    :param high: success rate at or above which it falls (mrl: 0.7)
    :param window: outcomes per adjustment (mrl: 10)
    """

    def __init__(self, initial: float = -3.0, gamma: float = 0.98, horizon: int = 200,
                 low: float = 0.3, high: float = 0.7, window: int = 10):
        r = min(gamma, 0.99)
        self.floor = -(1.0 - r ** (horizon * 0.8)) / (1.0 - r) if gamma < 1.0 \
            else -horizon * 0.8
        self.initial = float(initial)
        self.min_cutoff = max(self.initial, self.floor)
        self.cutoff = self.min_cutoff
        self.low, self.high = float(low), float(high)
        self.outcomes: deque[float] = deque(maxlen=int(window))

    def record(self, success: float) -> None:
        """Add one behaviour-goal outcome (1 = reached)."""
        self.outcomes.append(float(success))

    def update(self, min_value: float) -> float:
        """Adjust once a full window of outcomes is in (mrl's order), return the cutoff.

        :param min_value: lowest candidate value of this choice
        """
        if len(self.outcomes) == self.outcomes.maxlen:
            self.min_cutoff = max(self.floor, min(min_value, self.min_cutoff))
            rate = float(np.mean(self.outcomes))
            if rate >= self.high:
                self.cutoff = max(self.min_cutoff, self.cutoff - 1.0)
                self.outcomes.clear()
            elif rate <= self.low:
                self.cutoff = max(min(self.initial, self.cutoff + 1.0), self.floor)
                self.outcomes.clear()
        return self.cutoff


class MEGAProposer(GoalProposer):
    """Behaviour goals of minimum achieved-goal density among reachable ones (MEGA).

    :param cutoff: the adaptive reachability cutoff
    :param candidates: achieved goals sampled per choice (MEGA: 100)
    :param kde_samples: achieved goals the KDE is fitted on, refitted every episode (10,000)
    :param bandwidth: KDE bandwidth on normalised goals (MEGA: 0.1)
    :param seed: seed of the proposer's generator
    """

    name = "mega"

    def __init__(self, cutoff: AdaptiveCutoff, candidates: int = 100, kde_samples: int = 10_000,
                 bandwidth: float = 0.1, seed: int = 0):
        super().__init__()
        self.cutoff = cutoff
        self.candidates = int(candidates)
        self.kde_samples = int(kde_samples)
        self.bandwidth = float(bandwidth)
        self.rng = np.random.default_rng(seed)
        self.source: StateSource | None = None
        self.stats: dict[str, float] = {}
        self._own_goal = False
        self.outcomes_from_wrapper = False
        """True when a :class:`GoExploreWrapper` reports "reached at any step" (mrl's success);
        else the last step's ``is_success`` counts"""

    def set_state_source(self, source: StateSource) -> None:
        """Where stored achieved goals come from (the model's replay buffer)."""
        self.source = source

    def choose(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        self.stats = {}
        self._own_goal = False
        if self.source is None:
            return observation["desired_goal"]
        _obs, ags = self.source()
        if len(ags) == 0:
            return observation["desired_goal"]
        goals = ags[self.rng.integers(len(ags), size=self.candidates)].astype(np.float64)
        fit = ags[self.rng.integers(len(ags), size=self.kde_samples)].astype(np.float64)
        mean, std = normalise(fit)
        logp = kde_log_density((fit - mean) / std, (goals - mean) / std, self.bandwidth)
        if self.value_fn is not None:
            n = len(goals)
            values = np.asarray(self.value_fn(
                np.repeat(np.asarray(observation["observation"])[None], n, axis=0),
                np.repeat(np.asarray(observation["achieved_goal"])[None], n, axis=0),
                goals), dtype=np.float64)
        else:
            values = np.zeros(len(goals))
        cutoff = self.cutoff.update(float(values.min()))
        k = mega_pick(logp, values, cutoff)
        self._own_goal = True
        self.stats = {"goal/value": float(values[k]), "goal/cutoff": cutoff,
                      "goal/log_density": float(logp[k]),
                      "goal/reachable": float(np.mean(values >= cutoff))}
        return goals[k]

    def episode_end(self, info: dict[str, Any]) -> None:
        if self._own_goal and not self.outcomes_from_wrapper:
            self.cutoff.record(float(info.get("is_success", 0.0)))

    def report_reached(self, reached: bool) -> None:
        """Outcome of the episode that just ended: was its behaviour goal reached at any step
        (called by :class:`GoExploreWrapper`, before the next goal is chosen)."""
        if self._own_goal:
            self.cutoff.record(float(reached))


class GoExploreWrapper(gym.Wrapper):
    """Counts the steps of the current episode at which the behaviour goal was reached
    (``info["is_success"]`` of :class:`~gsrl.sb3.wrappers.BehaviourGoalWrapper`), for mrl's
    go-explore: :meth:`random_prob` = ``min(1, go_explore * count)`` is the extra probability of
    a random action the model adds (its ``extra_random_prob``).

    At the end of each episode it reports whether the behaviour goal was reached at any step
    to ``on_episode_end`` (mrl's success for the cutoff: with go-explore the agent walks away
    from a reached goal, so the last step says little).

    :param env: the behaviour-goal-wrapped training env
    :param go_explore: extra random-action probability per success step (mrl: 0.1)
    :param on_episode_end: called with "reached at any step" when an episode ends
    """

    def __init__(self, env: gym.Env, go_explore: float = 0.1,
                 on_episode_end: Callable[[bool], None] | None = None):
        super().__init__(env)
        self.go_explore = float(go_explore)
        self.on_episode_end = on_episode_end
        self.count = 0

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        self.count = 0
        return self.env.reset(**kwargs)

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.count += int(float(info.get("is_success", 0.0)) > 0.0)
        if (terminated or truncated) and self.on_episode_end is not None:
            self.on_episode_end(self.count > 0)
        return obs, reward, terminated, truncated, info

    def random_prob(self) -> float:
        """Extra random-action probability for the next step."""
        return min(1.0, self.go_explore * self.count)
