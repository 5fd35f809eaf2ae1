"""SB3's HER replay buffer without its per-batch scan of the whole buffer.

``HerReplayBuffer.sample`` finds the valid transitions (stored in a finished episode that has
not been overwritten) with ``np.flatnonzero(ep_length > 0)`` over all ``buffer_size`` slots, for
every batch: at the default 10^6 slots that scan costs about as much as relabelling the batch.
The valid set only changes when a transition is added, so :class:`GoalHerReplayBuffer` keeps
it until the next ``add()`` (50 batches per update phase reuse it). Everything else, and every
call to numpy's generator, is SB3's: the same seed draws the same batches.

A transition whose info carries ``stored_goal`` and ``stored_reward``
(:class:`~gsrl.sb3.wrappers.WaypointWrapper` with ``gsrl.target_route``) is stored with that
desired goal, in its observation and next observation, and that reward, instead of the goal
the policy acted for.

With ``target_relabel`` > 0 (the config key of that name) the buffer also stores each
transition's *own target*, ``info["target_goal"]`` (the env's desired goal of the episode, which
:class:`~gsrl.sb3.wrappers.BehaviourGoalWrapper` replaces by the behaviour goal in what the
policy sees and the buffer stores), and replaces that share of HER's relabelling goals by it,
transition by transition; SB3 recomputes their rewards as for any relabelled goal.

With a :class:`~gsrl.sb3.map_bound.MapValueBound` (the config key ``value_bound=map``) every
batch also carries ``next_value_upper``, the map's upper bound on ``V(s', g)`` of each
transition (from its raw next achieved goal and raw desired goal), which
:class:`~gsrl.sb3.her_update.HERUpdateMixin` clips the TD targets with; it draws nothing.

The buffer also keeps the desired goals of every batch of the last update phase, as the critic
is trained on them (after HER's relabelling, in raw goal coordinates:
:meth:`GoalHerReplayBuffer.phase_goals`), for the ``replay/`` figures
(:mod:`gsrl.core.replay_goals`). Recording them reads what sampling drew and draws nothing.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import torch as th
from stable_baselines3 import HerReplayBuffer
from stable_baselines3.common.type_aliases import TensorDict
from stable_baselines3.common.vec_env import VecNormalize

if TYPE_CHECKING:
    from gsrl.sb3.map_bound import MapValueBound

__all__ = ["BoundedDictReplayBufferSamples", "GoalHerReplayBuffer", "stored_goals"]


class BoundedDictReplayBufferSamples(NamedTuple):
    """SB3's ``DictReplayBufferSamples`` with the map's bound on each ``V(s', g)`` and which
    rows HER relabelled (``relabelled``, shape ``(n, 1)``, bool: the goal is an achieved goal of
    the same episode, drawn by the relabelling strategy; what ``imitation`` imitates)."""

    observations: TensorDict
    actions: th.Tensor
    next_observations: TensorDict
    dones: th.Tensor
    rewards: th.Tensor
    discounts: th.Tensor | None = None
    next_value_upper: th.Tensor | None = None
    relabelled: th.Tensor | None = None


def stored_goals(obs: dict[str, np.ndarray], next_obs: dict[str, np.ndarray],
                 reward: np.ndarray, infos: list[dict[str, Any]]
                 ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray], np.ndarray]:
    """The transitions as they are stored: env ``i`` whose info has ``stored_goal`` gets that
    ``desired_goal`` in both observations and ``info["stored_reward"]`` as its reward. The
    inputs are not changed (copies where a row changes)."""
    rows = [i for i, info in enumerate(infos) if "stored_goal" in info]
    if not rows:
        return obs, next_obs, reward
    obs = {**obs, "desired_goal": np.array(obs["desired_goal"], copy=True)}
    next_obs = {**next_obs, "desired_goal": np.array(next_obs["desired_goal"], copy=True)}
    reward = np.array(reward, copy=True)
    for i in rows:
        obs["desired_goal"][i] = infos[i]["stored_goal"]
        next_obs["desired_goal"][i] = infos[i]["stored_goal"]
        reward[i] = infos[i]["stored_reward"]
    return obs, next_obs, reward


class GoalHerReplayBuffer(HerReplayBuffer):
    """:class:`~stable_baselines3.HerReplayBuffer` with the valid indices cached between
    ``add()`` calls, and the desired goals of the last update phase's batches kept
    (:meth:`phase_goals`); the base of GSRL's and CHER's buffers."""

    def __init__(self, *args: Any, target_relabel: float = 0.0,
                 value_bound: MapValueBound | None = None, **kwargs: Any):
        super().__init__(*args, **kwargs)
        self.value_bound = value_bound
        if not 0.0 <= target_relabel <= 1.0:
            raise ValueError(f"target_relabel={target_relabel}: a share in [0, 1]")
        self.target_relabel = float(target_relabel)
        # each slot's own target (info["target_goal"]); only kept when it is used
        self.target_goals: np.ndarray | None = (
            np.zeros_like(self.observations["desired_goal"]) if self.target_relabel > 0 else None)
        self._valid_cache: np.ndarray | None = None
        # raw desired goals of each batch of the last update phase; an add() since the last
        # batch ends that phase (the next batch starts a new one)
        self._phase_batches: list[np.ndarray] = []
        self._phase_ended = False
        self._virtual_goals: np.ndarray | None = None   # the last _sample_goals() result

    def add(self, obs: dict[str, np.ndarray], next_obs: dict[str, np.ndarray],  # type: ignore[override]
            action: np.ndarray, reward: np.ndarray, done: np.ndarray,
            infos: list[dict[str, Any]]) -> None:
        self._valid_cache = None   # a finished or overwritten episode changes the valid set
        self._phase_ended = True
        if self.target_goals is not None:   # before the stored goal replaces the seen one
            for i, info in enumerate(infos):
                self.target_goals[self.pos, i] = info.get("target_goal", obs["desired_goal"][i])
        obs, next_obs, reward = stored_goals(obs, next_obs, reward, infos)
        super().add(obs, next_obs, action, reward, done, infos)

    def phase_goals(self) -> np.ndarray:
        """The desired goals of every batch sampled in the last update phase (the batches
        since the ``add()`` before them), as the critic was trained on them: real transitions'
        stored goals and HER's relabelled ones, in raw goal coordinates (before the input
        normaliser), batch after batch.

        :return: shape ``(n, goal_dim)``; ``n = 0`` before the first batch
        """
        if not self._phase_batches:
            stored = self.observations["desired_goal"]
            return np.zeros((0, *stored.shape[2:]), dtype=stored.dtype)
        return np.concatenate(self._phase_batches)

    def record_batch_goals(self, goals: np.ndarray) -> None:
        """Add one sampled batch's desired goals to the update phase's (:meth:`phase_goals`);
        the first batch after an ``add()`` starts a new phase.

        :param goals: the batch's raw desired goals, shape ``(batch_size, goal_dim)``
        """
        if self._phase_ended:
            self._phase_batches = []
            self._phase_ended = False
        self._phase_batches.append(goals)

    def _sample_goals(self, batch_indices: np.ndarray, env_indices: np.ndarray) -> np.ndarray:
        """SB3's relabelling goals (the same draws), a ``target_relabel`` share of them
        replaced by their transitions' own targets; kept for :meth:`_batch_goals`."""
        goals = super()._sample_goals(batch_indices, env_indices)
        if self.target_goals is not None:
            own = np.random.random_sample(len(batch_indices)) < self.target_relabel  # noqa: NPY002
            goals = np.array(goals, copy=True)
            goals[own] = self.target_goals[batch_indices[own], env_indices[own]]
        self._virtual_goals = goals
        return goals

    def _batch_goals(self, real_batch: np.ndarray, real_env: np.ndarray) -> np.ndarray:
        """The raw desired goals of a batch just built: the real transitions' stored goals,
        then the goals ``_get_virtual_samples`` relabelled with (its last call's); a copy."""
        virtual = self._virtual_goals
        assert virtual is not None, "_get_virtual_samples() must come first"
        self._virtual_goals = None
        return np.concatenate((self.observations["desired_goal"][real_batch, real_env],
                               virtual))

    def truncate_last_trajectory(self) -> None:
        self._valid_cache = None
        super().truncate_last_trajectory()

    def valid_indices(self) -> np.ndarray:
        """Flat indices (into ``ep_length``, shape ``(buffer_size, n_envs)``) of the valid
        transitions, as SB3's ``np.flatnonzero(self.ep_length > 0)``.

        :raises RuntimeError: no episode has finished yet (SB3's message)
        """
        if self._valid_cache is None:
            self._valid_cache = np.flatnonzero(self.ep_length > 0)
        if self._valid_cache.size == 0:
            raise RuntimeError("Unable to sample before the end of the first episode. We "
                               "recommend choosing a value for learning_starts that is greater "
                               "than the maximum number of timesteps in the environment.")
        return self._valid_cache

    def sample(self, batch_size: int, env: VecNormalize | None = None  # type: ignore[override]
               ) -> BoundedDictReplayBufferSamples:
        """SB3's ``sample``: uniform over valid transitions, the first ``her_ratio`` of the batch
        relabelled (virtual), the rest real."""
        sampled = np.random.choice(self.valid_indices(), size=batch_size,  # noqa: NPY002
                                   replace=True)
        batch_indices, env_indices = np.unravel_index(sampled, self.ep_length.shape)
        return self.samples_at(batch_indices, env_indices, env)

    def samples_at(self, batch_indices: np.ndarray, env_indices: np.ndarray,
                   env: VecNormalize | None = None) -> BoundedDictReplayBufferSamples:
        """The batch of these transitions: the first ``int(her_ratio * n)`` relabelled by HER
        (``_get_virtual_samples``), the rest as stored (``_get_real_samples``), real first;
        its raw desired goals join the update phase's (:meth:`record_batch_goals`)."""
        nb_virtual = int(self.her_ratio * len(batch_indices))
        virtual_batch, real_batch = np.split(batch_indices, [nb_virtual])
        virtual_env, real_env = np.split(env_indices, [nb_virtual])
        real = self._get_real_samples(real_batch, real_env, env)
        virtual = self._get_virtual_samples(virtual_batch, virtual_env, env)
        goals = self._batch_goals(real_batch, real_env)
        self.record_batch_goals(goals)
        upper = None
        if self.value_bound is not None:
            next_ag = self.next_observations["achieved_goal"]
            reached = np.concatenate((next_ag[real_batch, real_env],
                                      next_ag[virtual_batch, virtual_env]))
            upper = self.to_torch(self.value_bound.bounds(reached, goals).reshape(-1, 1))
        relabelled = th.cat((th.zeros(len(real_batch), 1, dtype=th.bool),
                             th.ones(nb_virtual, 1, dtype=th.bool))).to(real.actions.device)
        return BoundedDictReplayBufferSamples(
            observations={k: th.cat((real.observations[k], virtual.observations[k]))
                          for k in virtual.observations},
            actions=th.cat((real.actions, virtual.actions)),
            next_observations={k: th.cat((real.next_observations[k],
                                          virtual.next_observations[k]))
                               for k in virtual.next_observations},
            dones=th.cat((real.dones, virtual.dones)),
            rewards=th.cat((real.rewards, virtual.rewards)),
            next_value_upper=upper,
            relabelled=relabelled,
        )
