"""Inputs the networks see the same way on mazes of every size (``input_scale=bounds``).

:class:`BoundsScaledExtractor` is SB3's ``CombinedExtractor`` over Box spaces (each entry of the
dict observation flattened, the entries concatenated in the space's key order) with each
dimension whose Box bounds are finite mapped affinely from ``[low, high]`` to ``[-1, 1]``:
``x' = 2 (x - low) / (high - low) - 1``. Dimensions with an infinite bound pass through. The
map is fixed (no statistics, no parameters), so it needs no warm-up, cannot drift and is the
same for the actor, the critic and their targets, which is what the fast update of
:mod:`gsrl.sb3.her_update` requires of an extractor. On a 36 x 36 maze the raw coordinates
reach 36; scaled, every maze's coordinates lie in [-1, 1] like the 15 x 15 U-maze's halves.

The replay buffer, the rewards, the graph and the goal proposers keep raw coordinates: only the
networks' inputs are scaled (the extractor is the first layer of every network).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor


def bounds_affine(space: spaces.Box) -> tuple[np.ndarray, np.ndarray]:
    """``(centre, half_width)`` of a Box, flattened: ``x' = (x - centre) / half_width`` maps
    ``[low, high]`` to ``[-1, 1]``; a dimension with an infinite or empty range gets
    ``(0, 1)`` (passes through).

    >>> bounds_affine(spaces.Box(np.array([0.0, -np.inf]), np.array([36.0, 1.0])))
    (array([18.,  0.]), array([18.,  1.]))
    """
    low = np.asarray(space.low, dtype=np.float64).reshape(-1)
    high = np.asarray(space.high, dtype=np.float64).reshape(-1)
    finite = np.isfinite(low) & np.isfinite(high) & (high > low)
    centre = np.where(finite, (low + high) / 2.0, 0.0)
    half = np.where(finite, (high - low) / 2.0, 1.0)
    return centre, half


class BoundsScaledExtractor(BaseFeaturesExtractor):
    """Flatten a dict of Box observations and scale each bounded dimension to [-1, 1].

    :param observation_space: a ``Dict`` of ``Box`` spaces (a goal env's observation space)
    :raises ValueError: an entry that is not a Box
    """

    def __init__(self, observation_space: gym.spaces.Dict) -> None:
        keys = list(observation_space.spaces)
        centres, halves = [], []
        for name in keys:
            sub = observation_space.spaces[name]
            if not isinstance(sub, spaces.Box):
                raise ValueError(f"input_scale=bounds needs Box observations; {name!r} is "
                                 f"{type(sub).__name__}")
            centre, half = bounds_affine(sub)
            centres.append(centre)
            halves.append(half)
        centre = np.concatenate(centres)
        super().__init__(observation_space, features_dim=int(centre.size))
        self.keys = keys
        self.register_buffer("centre", th.as_tensor(centre, dtype=th.float32))
        self.register_buffer("inv_half", th.as_tensor(1.0 / np.concatenate(halves),
                                                      dtype=th.float32))

    centre: th.Tensor
    inv_half: th.Tensor

    def forward(self, observations: dict[str, th.Tensor]) -> th.Tensor:
        flat = th.cat([th.flatten(observations[k], start_dim=1) for k in self.keys], dim=1)
        return (flat - self.centre) * self.inv_half
