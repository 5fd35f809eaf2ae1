"""CHER: curriculum-guided hindsight experience replay (Fang et al., NeurIPS 2019).

"Curriculum-guided Hindsight Experience Replay", Meng Fang, Tianyi Zhou, Yali Du, Lei Han,
Zhengyou Zhang. For each minibatch CHER relabels a *larger* candidate set of transitions with
HER (their code: 128 candidates for 64 picks), then keeps the subset ``A`` that greedily
maximises

    F(A) = sum_{i in C} max_{k in A} sim(g_i, g_k)   +   lambda * sum_{k in A} prox_k

- the first term is a *facility-location* function over the candidates' (relabelled) goals
  ``C``: it rewards a subset that covers the candidate goals, i.e. diverse goals (curiosity);
- the second is *goal proximity*: how close the candidate's goal is to the desired goal;
- ``lambda = lambda_start * (1 + growth)^t`` with ``t`` the number of sampled batches (their
  schedule, growth 1e-4), so the curriculum moves from diverse goals early to close goals late.

The maximisation is the stochastic ("lazier than lazy") greedy of their code: each pick scores a
random subset of the remaining candidates (3 in their code) and takes the best marginal gain.
Differences from their code are listed in ``docs/implementation_details.md``.

The numerical core (:func:`goal_similarity`, :func:`proximity_similarity`,
:func:`curriculum_select`) is numpy only; :class:`CHERReplayBuffer` plugs it into SB3's
:class:`~stable_baselines3.HerReplayBuffer` without changing how HER relabels.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from gsrl.sb3.her_buffer import BoundedDictReplayBufferSamples, GoalHerReplayBuffer

__all__ = ["CHERReplayBuffer", "curriculum_select", "goal_similarity", "proximity_similarity"]

_EPS = 1e-8


def _scale(d: np.ndarray) -> float:
    """Mean of positive distances (the kernel width), 1.0 when there is none."""
    positive = d[d > _EPS]
    return float(positive.mean()) if positive.size else 1.0


def goal_similarity(goals: np.ndarray) -> np.ndarray:
    """Pairwise goal similarity ``sim_ij = exp(-||g_i - g_j||^2 / sigma^2)``.

    ``sigma`` is the mean distance from each goal to its nearest *other* candidate, the scale
    CHER's code uses for its similarities (it builds them on a nearest-neighbour graph).

    :param goals: candidate goals, shape ``(n, d)``
    :return: symmetric ``(n, n)`` matrix with ones on the diagonal
    """
    g = np.asarray(goals, dtype=np.float64)
    assert g.ndim == 2, f"goals must be (n, d), got {g.shape}"
    n = g.shape[0]
    d2 = np.zeros((n, n))
    for k in range(g.shape[1]):  # goal spaces are small: a loop over dimensions, no BLAS
        d2 += (g[:, None, k] - g[None, :, k]) ** 2
    if n < 2:
        return np.ones((n, n))
    off = d2 + np.diag(np.full(n, np.inf))
    sigma = _scale(np.sqrt(off.min(axis=1)))
    return np.exp(-d2 / sigma**2)


def proximity_similarity(distances: np.ndarray) -> np.ndarray:
    """Goal proximity ``prox_k = exp(-d_k^2 / mean(d)^2)`` in [0, 1] from the distances ``d_k``
    between each candidate's goal and its reference (the desired goal); 1 for ``d_k = 0``.

    :param distances: shape ``(n,)``, >= 0
    """
    d = np.asarray(distances, dtype=np.float64)
    assert d.ndim == 1, f"distances must be (n,), got {d.shape}"
    return np.exp(-(d**2) / _scale(d) ** 2)


def curriculum_select(similarity: np.ndarray, proximity: np.ndarray, n_select: int,
                      lam: float, subset_size: int = 0,
                      rng: np.random.Generator | None = None) -> np.ndarray:
    """Greedy maximisation of ``F(A) = sum_i max_{k in A} sim_ik + lam * sum_{k in A} prox_k``.

    Each pick adds the candidate ``k`` with the largest marginal gain

        gain_k = sum_i max(sim_ik - cover_i, 0) + lam * prox_k,   cover_i = max_{j in A} sim_ij

    over all remaining candidates (``subset_size=0``) or over a random subset of
    ``subset_size`` of them (stochastic greedy, CHER's code: 3). Small worked example: three
    goals at 0, 0.1 and 5 on a line, proximity highest for the first two: with ``lam = 0`` the
    first pick is 0 or 0.1 (each covers both) and the second is 5 (it covers itself, the other
    near one adds ~0), a diverse pair; with a large ``lam`` the pair is {0, 0.1}, the close one.

    :param similarity: ``(n, n)`` candidate similarities, ``sim_kk = 1``
    :param proximity: ``(n,)`` proximity of each candidate, in [0, 1]
    :param n_select: picks, ``<= n``
    :param lam: weight of proximity (the curriculum's lambda)
    :param subset_size: candidates scored per pick (0 = all remaining)
    :param rng: random generator for the subsets
    :return: indices of the picked candidates, in pick order, shape ``(n_select,)``
    """
    sim = np.asarray(similarity, dtype=np.float64)
    prox = np.asarray(proximity, dtype=np.float64)
    n = sim.shape[0]
    assert sim.shape == (n, n) and prox.shape == (n,), (sim.shape, prox.shape)
    if not 0 <= n_select <= n:
        raise ValueError(f"n_select={n_select} must be in [0, {n}]")
    rng = rng if rng is not None else np.random.default_rng()
    cover = np.zeros(n)
    # order[:m] holds the remaining candidates; a pick is swapped behind them (O(1) removal)
    order = np.arange(n)
    m = n
    chosen = np.empty(n_select, dtype=np.int64)
    for t in range(n_select):
        if 0 < subset_size < m:
            pos = rng.integers(m, size=subset_size)
            while len(set(pos.tolist())) < subset_size:  # a uniform subset of distinct ones
                pos = rng.integers(m, size=subset_size)
        else:
            pos = np.arange(m)
        pool = order[pos]
        # sim is symmetric: rows sim[pool] are the columns sim[:, pool], contiguous
        gains = np.maximum(sim[pool] - cover[None, :], 0.0).sum(axis=1) + lam * prox[pool]
        j = int(np.argmax(gains))
        k = int(pool[j])
        chosen[t] = k
        order[pos[j]], order[m - 1] = order[m - 1], order[pos[j]]
        m -= 1
        np.maximum(cover, sim[k], out=cover)
    return chosen


class CHERReplayBuffer(GoalHerReplayBuffer):
    """HER buffer whose minibatches are CHER's curriculum selection of a larger candidate set.

    ``sample(batch_size)`` draws ``candidate_factor * batch_size`` transitions, splits them into
    real and relabelled ones and relabels exactly as SB3's HER does (``_get_real_samples``,
    ``_get_virtual_samples``: strategy ``future``, ratio 0.8 by default), then keeps the
    ``batch_size`` candidates chosen by :func:`curriculum_select`.

    :param candidate_factor: candidates per minibatch element (CHER: 128 / 64 = 2)
    :param subset_size: candidates scored per greedy pick (CHER's code: 3; 0 = all)
    :param lambda_start: lambda at the first batch (CHER: 1)
    :param lambda_growth: lambda = lambda_start * (1 + lambda_growth)^t (CHER: 1e-4)
    :param proximity: the reference of goal proximity: ``"desired"`` (the transition's stored
        desired goal, the paper's "proximity to the true goals") or ``"achieved"`` (the
        transition's achieved goal at t, what CHER's code measures)
    :param seed: seed of the subset generator (default: drawn from numpy's global generator,
        which SB3 seeds with the run's seed)
    """

    def __init__(self, buffer_size: int, observation_space: spaces.Dict,
                 action_space: spaces.Space, env: VecEnv, device: th.device | str = "auto",
                 n_envs: int = 1, *, candidate_factor: float = 2.0, subset_size: int = 3,
                 lambda_start: float = 1.0, lambda_growth: float = 1e-4,
                 proximity: Literal["desired", "achieved"] = "desired",
                 seed: int | None = None, **kwargs: Any):
        super().__init__(buffer_size, observation_space, action_space, env, device=device,
                         n_envs=n_envs, **kwargs)
        if candidate_factor < 1.0:
            raise ValueError(f"candidate_factor={candidate_factor} must be >= 1")
        if proximity not in ("desired", "achieved"):
            raise ValueError(f"proximity={proximity!r}: use 'desired' or 'achieved'")
        self.candidate_factor = float(candidate_factor)
        self.subset_size = int(subset_size)
        self.lambda_start = float(lambda_start)
        self.lambda_growth = float(lambda_growth)
        self.proximity = proximity
        self.batches_sampled = 0
        if seed is None:
            seed = int(np.random.randint(2**31 - 1))  # noqa: NPY002 - SB3 seeds the global one
        self.rng = np.random.default_rng(seed)

    @property
    def lam(self) -> float:
        """The curriculum's current lambda, ``lambda_start * (1 + growth)^t``."""
        return self.lambda_start * (1.0 + self.lambda_growth) ** self.batches_sampled

    def sample(self, batch_size: int, env: VecNormalize | None = None  # type: ignore[override]
               ) -> BoundedDictReplayBufferSamples:
        """``batch_size`` transitions picked by CHER's curriculum from relabelled candidates."""
        n_candidates = max(batch_size, round(self.candidate_factor * batch_size))
        sampled = np.random.choice(self.valid_indices(), size=n_candidates,  # noqa: NPY002
                                   replace=True)
        batch_indices, env_indices = np.unravel_index(sampled, self.ep_length.shape)
        nb_virtual = int(self.her_ratio * n_candidates)
        virtual_batch, real_batch = np.split(batch_indices, [nb_virtual])
        virtual_env, real_env = np.split(env_indices, [nb_virtual])
        # raw candidates: CHER's similarity and proximity are in goal coordinates; the picked
        # batch is normalised at the end (HerReplayBuffer normalises after relabelling too)
        real = self._get_real_samples(real_batch, real_env, None)
        virtual = self._get_virtual_samples(virtual_batch, virtual_env, None)
        # candidates in the order of the concatenation below: real ones first, then virtual
        order_batch = np.concatenate([real_batch, virtual_batch])
        order_env = np.concatenate([real_env, virtual_env])
        goals = th.cat((real.observations["desired_goal"],
                        virtual.observations["desired_goal"])).cpu().numpy()
        key = "desired_goal" if self.proximity == "desired" else "achieved_goal"
        reference = self.observations[key][order_batch, order_env]
        distance = np.linalg.norm(goals.reshape(n_candidates, -1)
                                  - reference.reshape(n_candidates, -1), axis=1)
        picked = curriculum_select(goal_similarity(goals.reshape(n_candidates, -1)),
                                   proximity_similarity(distance), batch_size, self.lam,
                                   self.subset_size, self.rng)
        self.batches_sampled += 1
        # the critic trains on the picked candidates: their raw goals, in the order of goals
        batch_goals = self._batch_goals(real_batch, real_env)
        self.record_batch_goals(batch_goals[picked])
        index = th.as_tensor(picked, device=real.actions.device)
        upper = None
        if self.value_bound is not None:   # the map's bound on V(s', g), as in samples_at
            reached = self.next_observations["achieved_goal"][order_batch, order_env]
            upper = self.to_torch(
                self.value_bound.bounds(reached[picked], batch_goals[picked]).reshape(-1, 1))

        def pick(a: th.Tensor, b: th.Tensor) -> th.Tensor:
            return th.cat((a, b))[index]

        def picked_obs(a: dict[str, th.Tensor], b: dict[str, th.Tensor]) -> dict[str, th.Tensor]:
            out = {k: pick(a[k], b[k]) for k in b}
            if env is None:
                return out
            normed = self._normalize_obs({k: v.cpu().numpy() for k, v in out.items()}, env)
            assert isinstance(normed, dict)
            return {k: self.to_torch(v) for k, v in normed.items()}

        return BoundedDictReplayBufferSamples(
            observations=picked_obs(real.observations, virtual.observations),
            actions=pick(real.actions, virtual.actions),
            next_observations=picked_obs(real.next_observations, virtual.next_observations),
            dones=pick(real.dones, virtual.dones),
            rewards=pick(real.rewards, virtual.rewards),
            next_value_upper=upper,
            relabelled=pick(th.zeros(len(real_batch), 1, dtype=th.bool, device=index.device),
                            th.ones(nb_virtual, 1, dtype=th.bool, device=index.device)),
        )
