"""gsrl's built-in goal-conditioned environments, registered with Gymnasium on import.

Registered ids (unversioned; ``max_episode_steps`` = the training length, 200):

- ``PointMaze-U``, ``PointMaze-S``, ``PointMaze-M``, ``PointMaze-L``: the continuous point
  mazes with uniform training goals; ``...-Far`` twins train on the far goal;
- ``GridMaze-U``, ``GridMaze-S``, ``GridMaze-M``, ``GridMaze-L`` and their ``-Far`` twins: the
  discrete grid mazes.

Entry points are lazy ``"module:Class"`` strings, so importing this package is cheap.
Registration is idempotent: ids already in ``gymnasium.registry`` are left alone. Prefer
:func:`make_env` over ``gymnasium.make``: it applies the preset's train or eval episode length and
the evaluation kwargs (far goal).
"""

from __future__ import annotations

import gymnasium

from gsrl.envs.grid_maze import GridMazeEnv
from gsrl.envs.layouts import LAYOUTS, MazeLayout, get_layout
from gsrl.envs.point_maze import PointMazeEnv
from gsrl.envs.presets import (
    ENTRY_POINTS,
    PRESETS,
    EnvPreset,
    get_preset,
    make_env,
    registration_kwargs,
)

__all__ = [
    "LAYOUTS",
    "PRESETS",
    "EnvPreset",
    "GridMazeEnv",
    "MazeLayout",
    "PointMazeEnv",
    "get_layout",
    "get_preset",
    "make_env",
    "register_envs",
]


def register_envs() -> None:
    """Register every id of :data:`PRESETS` with Gymnasium (no-op for ids already registered)."""
    for env_id, preset in PRESETS.items():
        if env_id in gymnasium.registry:
            continue
        gymnasium.register(
            id=env_id,
            entry_point=ENTRY_POINTS[env_id.split("-")[0]],
            max_episode_steps=preset.train_episode_steps,
            kwargs=registration_kwargs(env_id),
        )


register_envs()
