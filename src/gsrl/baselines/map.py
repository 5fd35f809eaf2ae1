"""MAP: mapping state space using landmarks for universal goal reaching (Huang et al., 2019).

"Mapping State Space using Landmarks for Universal Goal Reaching", Zhiao Huang, Fangchen Liu,
Hao Su, NeurIPS 2019 (code: ``map_planner``). A goal-conditioned agent (here DDPG/DQN + HER,
trained exactly as HER) is combined with a planner over *landmarks*:

1. **landmarks**: farthest point sampling (FPS) over achieved goals drawn from the replay buffer
   (their 2D maze: 100 landmarks from 500 samples), plus the target itself;
2. **landmark graph**: the edge ``i -> j`` has the length ``d(s_i, l_j)`` the critic estimates
   for reaching landmark ``j`` from landmark ``i``'s stored state; edges longer than a cutoff
   are removed except each node's nearest incoming neighbour (their ``clip_dist`` with
   ``reserve``; ``clip_v = -4``);
3. **shortest paths**: all pairs (SciPy's ``csgraph``), of which the distances to the target
   are used;
4. **subgoal**: at every step, if the target is estimated far (more than 10 steps; their
   ``obs2ld[-1] < -10``), the agent's goal becomes the landmark ``l`` minimising
   ``d(s, l) + D(l, target)`` over landmarks within the cutoff of the current state (sampled
   from ``softmax(-heat * length)``, their ``heat`` = 0.9; ``heat = 0`` takes the minimum);
   otherwise the target itself.

In their code the planner is used at test time only and training is plain HER: that is the
default here (``map.eval_planner``); ``map.train_planner`` also plans during training.
:class:`PlannerWrapper` is the gym wrapper that does step 4 on an env; success stays judged on
the real target. The numerical core (:func:`farthest_point_sampling`,
:func:`steps_from_values`, :func:`prune_edges`, :func:`distances_to_target`,
:func:`choose_subgoal`) is numpy/SciPy only. Differences from their code are listed in
``docs/implementation_details.md``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import shortest_path
from stable_baselines3.common.buffers import DictReplayBuffer

from gsrl.baselines._buffer import StateSource, array_source, stored_states
from gsrl.proposers.base import ValueFunction

if TYPE_CHECKING:
    from gsrl.config import TrainConfig

__all__ = ["POOL_ATTRIBUTE", "LandmarkPlanner", "PlannerWrapper", "choose_subgoal",
           "distances_to_target", "farthest_point_sampling", "planner_from_config", "pool_hook",
           "prune_edges", "saved_pool_source", "steps_from_values"]

TARGET = -1
""":func:`choose_subgoal`'s answer for "go to the target itself"."""


def farthest_point_sampling(points: np.ndarray, k: int, eps: float = 1e-3) -> np.ndarray:
    """MAP's farthest point sampling: start at point 0, then repeatedly add the point farthest
    (mean squared coordinate difference) from the chosen set; stop early when every point is
    within ``eps`` of it (duplicates).

    Example: points 0, 1, 10 on a line, ``k = 2`` -> [0, 2] (10 is farthest from 0).

    :param points: ``(n, d)``
    :param k: landmarks wanted
    :return: indices into ``points``, in selection order, at most ``k``
    """
    x = np.asarray(points, dtype=np.float64)
    assert x.ndim == 2, f"points must be (n, d), got {x.shape}"
    dist = np.full(x.shape[0], np.inf)
    chosen: list[int] = []
    while len(chosen) < min(k, x.shape[0]):
        if dist.max() < eps:
            break
        idx = int(np.argmax(dist))
        chosen.append(idx)
        dist = np.minimum(dist, np.mean((x - x[idx]) ** 2, axis=1))
    return np.asarray(chosen, dtype=np.int64)


def steps_from_values(values: np.ndarray, gamma: float) -> np.ndarray:
    """Steps to the goal implied by a sparse-reward (-1 per step) discounted value:
    ``V = -(1 - gamma^d) / (1 - gamma)``  =>  ``d = log(1 + (1 - gamma) V) / log(gamma)``.

    Values above 0 count as 0 steps; values at or below ``-1 / (1 - gamma)`` (never reached)
    as infinitely many.

    :param values: critic values, any shape
    :param gamma: discount in (0, 1)
    """
    v = np.minimum(np.asarray(values, dtype=np.float64), 0.0)
    inner = 1.0 + (1.0 - gamma) * v
    with np.errstate(divide="ignore"):
        d = np.log(np.maximum(inner, 0.0)) / np.log(gamma)
    return np.where(inner <= 0.0, np.inf, d)


def prune_edges(lengths: np.ndarray, cutoff: float) -> np.ndarray:
    """MAP's edge clipping: keep ``i -> j`` if its length is within ``cutoff`` or it is ``j``'s
    shortest incoming edge (so every node stays reachable from its nearest neighbour).

    :param lengths: ``(n, n)`` edge lengths ``lengths[i, j]`` for ``i -> j`` (diagonal ignored)
    :param cutoff: longest kept edge
    :return: lengths with removed edges (and the diagonal) set to ``inf``
    """
    w = np.array(lengths, dtype=np.float64)
    n = w.shape[0]
    assert w.shape == (n, n), w.shape
    np.fill_diagonal(w, np.inf)
    nearest_in = w.min(axis=0)  # per target j: shortest i -> j
    keep = w <= np.maximum(cutoff, nearest_in)[None, :]
    return np.where(keep, w, np.inf)


def distances_to_target(pruned: np.ndarray) -> np.ndarray:
    """Shortest-path length from every node to the last node (the target), by SciPy's
    all-pairs ``shortest_path`` (Dijkstra) on the pruned directed graph.

    :param pruned: ``(n, n)`` lengths, ``inf`` = no edge
    :return: ``(n,)``; ``inf`` where the target is unreachable, 0 for the target
    """
    w = np.asarray(pruned, dtype=np.float64)
    rows, cols = np.nonzero(np.isfinite(w))
    # a sparse graph keeps zero-length edges (a dense one would read 0 as "no edge")
    graph = csr_matrix((w[rows, cols], (rows, cols)), shape=w.shape)
    all_pairs = shortest_path(graph, method="D", directed=True)
    return all_pairs[:, -1]


def choose_subgoal(to_landmarks: np.ndarray, landmarks_to_target: np.ndarray, cutoff: float,
                   far: float, heat: float = 0.0,
                   rng: np.random.Generator | None = None) -> int:
    """MAP's run-time choice: the target itself when it is at most ``far`` steps away, else the
    landmark minimising ``d(s, l) + D(l, target)`` over the landmarks within ``cutoff`` of the
    current state (all landmarks when none is).

    :param to_landmarks: ``(n,)`` steps from the current state to every node, the target last
    :param landmarks_to_target: ``(n,)`` shortest-path steps from every node to the target
    :param cutoff: longest first hop
    :param far: the target counts as far beyond this many steps
    :param heat: 0 = take the minimum (ties: the one nearest the target); > 0 = sample from
        ``softmax(-heat * length)`` (MAP: 0.9)
    :param rng: generator for sampling
    :return: node index, or :data:`TARGET` for the target itself
    """
    d = np.asarray(to_landmarks, dtype=np.float64)
    rest = np.asarray(landmarks_to_target, dtype=np.float64)
    assert d.shape == rest.shape and d.ndim == 1, (d.shape, rest.shape)
    if d[-1] <= far:
        return TARGET
    first = np.where(d <= cutoff, d, np.inf)
    first[-1] = np.inf  # the target is far: not a first hop
    if not np.isfinite(first).any():
        first = d.copy()
        first[-1] = np.inf
    total = first + rest
    if not np.isfinite(total).any():
        return TARGET  # no path: head for the target
    if heat > 0.0:
        rng = rng if rng is not None else np.random.default_rng()
        finite = np.isfinite(total)
        logits = -heat * (total[finite] - total[finite].min())
        p = np.exp(logits) / np.exp(logits).sum()
        idx = int(np.flatnonzero(finite)[rng.choice(int(finite.sum()), p=p)])
    else:
        # ties (exactly additive distances) go to the landmark nearest the target, so a
        # landmark the agent stands on never beats the next one on the path
        ties = np.flatnonzero(total <= total.min() + 1e-9)
        idx = int(ties[np.argmin(rest[ties])])
    return TARGET if idx == len(d) - 1 else idx


class LandmarkPlanner:
    """Builds the landmark graph for a target and gives the subgoal for a state.

    :param value_fn: the critic's ``V(obs, ag, goal)`` (injected once the model exists)
    :param source: stored states (replay buffer, or a saved pool)
    :param gamma: discount of the critic (values -> steps)
    :param n_landmarks: landmarks by FPS (MAP's 2D maze: 100)
    :param initial_samples: stored states FPS chooses from (MAP: 500)
    :param cutoff: longest edge, in steps (MAP: clip_v = -4)
    :param far: plan only when the target is farther, in steps (MAP: -10)
    :param heat: subgoal sampling temperature (MAP: 0.9; 0 = shortest path)
    :param max_step: largest change of a goal coordinate in one env step; when given, no
        distance is shorter than ``||goal - ag||_inf / max_step`` steps (a floor against the
        critic's over-estimates; None = the critic alone)
    :param seed: seed of the planner's generator
    """

    def __init__(self, value_fn: ValueFunction | None = None, source: StateSource | None = None,
                 gamma: float = 0.98, n_landmarks: int = 100, initial_samples: int = 500,
                 cutoff: float = 4.0, far: float = 10.0, heat: float = 0.9,
                 max_step: float | None = None, seed: int = 0):
        self.value_fn = value_fn
        self.source = source
        self.gamma = float(gamma)
        self.n_landmarks = int(n_landmarks)
        self.initial_samples = int(initial_samples)
        self.cutoff = float(cutoff)
        self.far = float(far)
        self.heat = float(heat)
        self.max_step = None if max_step is None else float(max_step)
        self.rng = np.random.default_rng(seed)
        self.landmarks: np.ndarray | None = None   # (n+1, goal_dim), target last
        self.to_target: np.ndarray | None = None   # (n+1,) shortest-path steps to the target
        self.plans = 0

    @property
    def ready(self) -> bool:
        """A value function and stored states are available."""
        return self.value_fn is not None and self.source is not None

    def _steps(self, obs: np.ndarray, ag: np.ndarray, goals: np.ndarray) -> np.ndarray:
        assert self.value_fn is not None
        d = steps_from_values(self.value_fn(obs, ag, goals), self.gamma)
        if self.max_step is not None:
            gap = np.abs(np.asarray(goals, np.float64) - np.asarray(ag, np.float64))
            d = np.maximum(d, gap.reshape(len(gap), -1).max(axis=1) / self.max_step)
        return d

    def plan(self, target: np.ndarray) -> bool:
        """Landmarks and shortest paths to ``target`` (MAP does this once per goal).

        :return: whether a graph was built (False: no critic or no stored states yet)
        """
        self.landmarks = self.to_target = None
        if not self.ready:
            return False
        assert self.source is not None
        obs_all, ag_all = self.source()
        if len(ag_all) == 0:
            return False
        pick = self.rng.integers(len(ag_all), size=self.initial_samples)  # with replacement, as MAP
        obs_s, ag_s = np.asarray(obs_all[pick]), np.asarray(ag_all[pick])
        idx = farthest_point_sampling(ag_s, self.n_landmarks)
        obs_l, ag_l = obs_s[idx], ag_s[idx]
        goals = np.concatenate([ag_l, np.asarray(target, dtype=ag_l.dtype)[None]], axis=0)
        n, m = len(idx), len(goals)
        # lengths[i, j] = steps from landmark i's state to node j, one batched critic pass
        lengths = self._steps(np.repeat(obs_l, m, axis=0), np.repeat(ag_l, m, axis=0),
                              np.tile(goals, (n, 1))).reshape(n, m)
        full = np.full((m, m), np.inf)
        full[:n, :] = lengths  # the target is never a source
        self.to_target = distances_to_target(prune_edges(full, self.cutoff))
        self.landmarks = goals
        self.plans += 1
        return True

    def subgoal(self, observation: dict[str, np.ndarray], target: np.ndarray) -> np.ndarray:
        """The goal to condition on in ``observation``'s state: a landmark or ``target``."""
        if self.landmarks is None or self.to_target is None:
            return target
        m = len(self.landmarks)
        d = self._steps(np.repeat(np.asarray(observation["observation"])[None], m, axis=0),
                        np.repeat(np.asarray(observation["achieved_goal"])[None], m, axis=0),
                        self.landmarks)
        k = choose_subgoal(d, self.to_target, self.cutoff, self.far, self.heat, self.rng)
        return target if k == TARGET else self.landmarks[k].astype(target.dtype)


class PlannerWrapper(gym.Wrapper):
    """Feeds the agent MAP's subgoal as ``desired_goal`` while the env keeps its real target.

    At ``reset()`` the planner builds the landmark graph for the episode's target; every
    ``replan_every`` steps it picks the subgoal for the current state. ``info["is_success"]``
    is never touched, so success is judged on the real target. With ``relabel_reward`` (the
    training mode) the reward is recomputed for the subgoal the action was taken for, so that
    stored transitions are consistent with the goal in their observation; evaluation leaves
    the env's reward (for the real target) alone.

    :param env: a goal env (dict observations)
    :param planner: the landmark planner
    :param replan_every: steps between subgoal choices (MAP: 1)
    :param relabel_reward: recompute the reward for the subgoal (training)
    """

    def __init__(self, env: gym.Env, planner: LandmarkPlanner, replan_every: int = 1,
                 relabel_reward: bool = False):
        super().__init__(env)
        self.planner = planner
        self.replan_every = max(1, int(replan_every))
        self.relabel_reward = relabel_reward
        self.target: np.ndarray | None = None
        self.current: np.ndarray | None = None
        self._t = 0
        self.subgoal_steps = 0

    def reset(self, **kwargs: Any) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self.target = np.array(obs["desired_goal"], copy=True)
        self.planner.plan(self.target)
        self._t = 0
        self.current = self.planner.subgoal(obs, self.target)
        return self._with_goal(obs), info

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        assert self.target is not None and self.current is not None
        if self.relabel_reward and not np.array_equal(self.current, self.target):
            reward = float(self.env.unwrapped.compute_reward(  # type: ignore[attr-defined]
                obs["achieved_goal"], self.current, info))
        self.subgoal_steps += int(not np.array_equal(self.current, self.target))
        self._t += 1
        if self._t % self.replan_every == 0:
            self.current = self.planner.subgoal(obs, self.target)
        return self._with_goal(obs), float(reward), terminated, truncated, info

    def _with_goal(self, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        out = dict(obs)
        assert self.current is not None
        out["desired_goal"] = np.asarray(self.current, dtype=obs["desired_goal"].dtype).copy()
        return out


POOL_ATTRIBUTE = "map_landmark_pool"
"""Model attribute holding the saved pool of states (``{"observation", "achieved_goal"}``)."""


def planner_from_config(config: TrainConfig, value_fn: ValueFunction | None = None,
                        source: StateSource | None = None, seed_offset: int = 0,
                        max_step: float | None = None) -> LandmarkPlanner:
    """A :class:`LandmarkPlanner` with ``config.map``'s settings and the run's ``gamma``.

    :param max_step: the env's largest goal change per step, for the distance floor (used
        only with ``map.distance_floor``)
    """
    m = config.map
    return LandmarkPlanner(value_fn, source, gamma=config.gamma, n_landmarks=m.n_landmarks,
                           initial_samples=m.initial_samples, cutoff=m.edge_cutoff,
                           far=m.far_threshold, heat=m.heat,
                           max_step=max_step if m.distance_floor else None,
                           seed=config.seed + seed_offset)


def pool_hook(buffer: DictReplayBuffer, size: int, seed: int = 0) -> Callable[[Any], None]:
    """A ``before_save`` hook that stores up to ``size`` random stored states of ``buffer`` in
    the model's :data:`POOL_ATTRIBUTE`, so ``gsrl eval`` can plan without the replay buffer."""
    rng = np.random.default_rng(seed)

    def hook(model: Any) -> None:
        obs, ag = stored_states(buffer)
        pick = rng.choice(len(ag), size=min(size, len(ag)), replace=False) if len(ag) else \
            np.zeros(0, dtype=np.int64)
        setattr(model, POOL_ATTRIBUTE, {"observation": np.array(obs[pick]),
                                        "achieved_goal": np.array(ag[pick])})

    return hook


def saved_pool_source(model: Any) -> StateSource | None:
    """The :data:`StateSource` of a loaded model's saved pool (None if it has none)."""
    pool = getattr(model, POOL_ATTRIBUTE, None)
    if not isinstance(pool, dict) or "achieved_goal" not in pool:
        return None
    return array_source(pool["observation"], pool["achieved_goal"])
