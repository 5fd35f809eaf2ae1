"""Read stored states out of an SB3 replay buffer (MEGA's and MAP's candidate goals)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from stable_baselines3.common.buffers import DictReplayBuffer

StateSource = Callable[[], tuple[np.ndarray, np.ndarray]]
"""``() -> (observations (n, obs_dim), achieved_goals (n, goal_dim))`` of stored states."""


def stored_states(buffer: DictReplayBuffer) -> tuple[np.ndarray, np.ndarray]:
    """Views of every written slot's observation and achieved goal (env 0).

    ``observations[:pos]`` until the circular buffer is full, then all of it. The rows belong to
    one state each (``observation`` and ``achieved_goal`` of the same step).

    :param buffer: an SB3 dict replay buffer (e.g. a ``HerReplayBuffer``)
    """
    n = buffer.buffer_size if buffer.full else buffer.pos
    return (buffer.observations["observation"][:n, 0],
            buffer.observations["achieved_goal"][:n, 0])


def buffer_source(buffer: DictReplayBuffer) -> StateSource:
    """A :data:`StateSource` reading ``buffer`` at call time."""
    return lambda: stored_states(buffer)


def array_source(observations: np.ndarray, achieved_goals: np.ndarray) -> StateSource:
    """A :data:`StateSource` over fixed arrays (e.g. a pool saved with a model)."""
    obs = np.asarray(observations)
    ag = np.asarray(achieved_goals)
    if obs.shape[0] != ag.shape[0]:
        raise ValueError(f"{obs.shape[0]} observations but {ag.shape[0]} achieved goals")
    return lambda: (obs, ag)
