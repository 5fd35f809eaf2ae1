"""GSRL's replay buffer: HER relabelling on batches of *related* experience (Eq. 7, Alg. 1 l.13).

A :class:`~stable_baselines3.HerReplayBuffer` subclass. On ``add()`` it keeps an episode index
(cell -> stored episodes that touched it) and forgets an episode the moment SB3 starts to
overwrite it in the circular buffer. After each finished episode it fixes the *anchor cells* of
the coming update phase (F.3: 50 batches after each trajectory): the episode's final cell (the
"current state" ``s`` of Eq. 7 at update time) or, with ``related_anchor="episode"``, every
cell it visited. ``sample()`` then draws ``related_fraction`` of each batch uniformly from the
transitions of episodes touching ``N^1`` of an anchor cell, the rest uniformly from the whole
buffer, and relabels both with HER exactly as SB3 does (``related_fraction=0`` is the ALL
ablation, i.e. plain HER sampling).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from gsrl.core.episode_index import EpisodeIndex
from gsrl.proposers.graph_feed import GraphFeed
from gsrl.sb3.her_buffer import BoundedDictReplayBufferSamples, GoalHerReplayBuffer


class RelatedHerReplayBuffer(GoalHerReplayBuffer):
    """HER buffer with GSRL's related-experience sampling (Eq. 7).

    :param feed: the graph feed whose discretiser and graph (for ``N^1``) are used; ``None``
        disables related sampling (a plain HER buffer, e.g. when a saved model is loaded)
    :param related_fraction: share of each batch from related episodes, in [0, 1]
    :param related_anchor: ``"last"`` (the episode's final cell) or ``"episode"`` (all its cells)
    """

    def __init__(self, buffer_size: int, observation_space: spaces.Dict,
                 action_space: spaces.Space, env: VecEnv, device: th.device | str = "auto",
                 n_envs: int = 1, *, feed: GraphFeed | None = None,
                 related_fraction: float = 1.0, related_anchor: str = "last",
                 **kwargs: Any):
        super().__init__(buffer_size, observation_space, action_space, env, device=device,
                         n_envs=n_envs, **kwargs)
        if n_envs != 1:
            raise ValueError("RelatedHerReplayBuffer supports one env (n_envs=1)")
        if related_anchor not in ("last", "episode"):
            raise ValueError(f"related_anchor={related_anchor!r}: use 'last' or 'episode'")
        self.feed = feed
        self.related_fraction = float(related_fraction)
        self.related_anchor = related_anchor
        self.episode_index = EpisodeIndex()
        # episode id of every stored transition (-1: empty); start and length per live episode
        self.episode_of = np.full(self.buffer_size, -1, dtype=np.int64)
        self.episode_span: dict[int, tuple[int, int]] = {}
        self.next_episode = 0
        self.anchor_cells: np.ndarray = np.zeros(0, dtype=np.int64)
        self._pool: np.ndarray | None = None
        self.last_related_episodes = 0

    def __getstate__(self) -> dict[str, Any]:
        state = super().__getstate__()
        state["feed"] = None  # the feed belongs to the run, not to a pickled buffer
        return state

    # ------------------------------------------------------------------ storing
    def add(self, obs: dict[str, np.ndarray], next_obs: dict[str, np.ndarray],  # type: ignore[override]
            action: np.ndarray, reward: np.ndarray, done: np.ndarray,
            infos: list[dict[str, Any]]) -> None:
        # SB3 invalidates the whole old episode when its first overwritten slot is reused:
        # the index must forget it at the same moment (so it is never "related" again).
        if self.ep_length[self.pos, 0] > 0:
            old = int(self.episode_of[self.pos])
            if old >= 0 and self.episode_index.forget(old):
                self.episode_span.pop(old, None)
                self._pool = None
        self.episode_of[self.pos] = self.next_episode
        episode_start = int(self._current_ep_start[0])
        super().add(obs, next_obs, action, reward, done, infos)
        if done[0]:
            self._index_finished_episode(episode_start)

    def _index_finished_episode(self, start: int) -> None:
        """Record the just-finished episode's cells and set the next update phase's anchors."""
        length = int(self.ep_length[start, 0])
        eid = self.next_episode
        self.next_episode += 1
        self.episode_span[eid] = (start, length)
        if self.feed is None:
            return
        idx = np.arange(start, start + length) % self.buffer_size
        phi = self.feed.discretiser
        ag = np.concatenate([self.observations["achieved_goal"][idx[:1], 0],
                             self.next_observations["achieved_goal"][idx, 0]])
        cells = np.asarray(phi(ag), dtype=np.int64)  # s_0, s_1, ..., s_T
        self.episode_index.add_episode(eid, np.unique(cells))
        self.anchor_cells = cells[-1:] if self.related_anchor == "last" else np.unique(cells)
        self._pool = None

    # ------------------------------------------------------------------ sampling
    def related_pool(self) -> np.ndarray:
        """Buffer indices of every transition of every related episode (cached per phase)."""
        if self._pool is None:
            assert self.feed is not None
            episodes = self.episode_index.related_episodes(self.feed.graph, self.anchor_cells)
            self.last_related_episodes = int(episodes.size)
            spans = [self.episode_span[e] for e in episodes.tolist() if e in self.episode_span]
            if spans:
                self._pool = np.concatenate(
                    [np.arange(s, s + n) % self.buffer_size for s, n in spans])
            else:
                self._pool = np.zeros(0, dtype=np.int64)
        return self._pool

    def sample(self, batch_size: int, env: VecNormalize | None = None  # type: ignore[override]
               ) -> BoundedDictReplayBufferSamples:
        """A batch of which ``related_fraction`` comes from related episodes (Eq. 7), then HER.

        The real/virtual split and relabelling are SB3's own (``_get_real_samples``,
        ``_get_virtual_samples``); only the choice of transition indices differs.
        """
        if self.feed is None or self.related_fraction <= 0.0 or self.anchor_cells.size == 0:
            return super().sample(batch_size, env)
        pool = self.related_pool()
        if pool.size == 0:
            return super().sample(batch_size, env)
        n_related = round(self.related_fraction * batch_size)
        related = np.random.choice(pool, size=n_related, replace=True)  # noqa: NPY002
        n_uniform = batch_size - n_related
        uniform = np.zeros(0, dtype=np.int64)
        if n_uniform > 0:   # valid (finished, not overwritten) transitions
            uniform = np.random.choice(self.valid_indices(), size=n_uniform,  # noqa: NPY002
                                       replace=True)
        # shuffle so related and uniform transitions share the real/virtual split evenly
        batch_indices = np.random.permutation(np.concatenate([related, uniform]))  # noqa: NPY002
        return self.samples_at(batch_indices, np.zeros_like(batch_indices), env)
