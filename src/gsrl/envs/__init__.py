"""gsrl's built-in goal-conditioned environments, registered with Gymnasium on import.

Registered ids (unversioned; ``max_episode_steps`` = the training length, 200):

- ``PointMaze-U``, ``PointMaze-S``, ``PointMaze-M``, ``PointMaze-L``: the continuous point
  mazes with uniform training goals; ``...-Far`` twins train on the far goal;
- ``GridMaze-U``, ``GridMaze-S``, ``GridMaze-M``, ``GridMaze-L`` and their ``-Far`` twins: the
  discrete grid mazes;
- with the ``mujoco`` extra (``gymnasium-robotics``, ``mujoco``) installed: ``AntMaze-U``,
  ``AntMaze-U-Far``, ``AntMaze-U-Obstacle``, ``FetchPush``, ``FetchPush-Obstacle``
  (:mod:`gsrl.envs.robotics`), registered as ``gsrl/AntMaze-U`` etc. (Gymnasium refuses an
  unversioned ``FetchPush`` next to the library's ``FetchPush-v4``); :func:`make_env` and
  ``gsrl`` take the short ids. Registering them imports neither library; making one does.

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
    ROBOTICS_PRESETS,
    EnvPreset,
    available_presets,
    get_preset,
    make_env,
    registration_kwargs,
    robotics_available,
)

__all__ = [
    "LAYOUTS",
    "PRESETS",
    "ROBOTICS_PRESETS",
    "EnvPreset",
    "GridMazeEnv",
    "MazeLayout",
    "PointMazeEnv",
    "available_presets",
    "get_layout",
    "get_preset",
    "make_env",
    "register_envs",
    "robotics_available",
]


def register_envs() -> None:
    """Register every id of :func:`available_presets` with Gymnasium (no-op for ids already
    registered): :data:`PRESETS`, and :data:`ROBOTICS_PRESETS` when the ``mujoco`` extra is
    installed."""
    for env_id, preset in available_presets().items():
        if preset.gym_id in gymnasium.registry:
            continue
        if preset.entry_point:
            entry_point, kwargs = preset.entry_point, dict(preset.kwargs)
        else:
            entry_point, kwargs = ENTRY_POINTS[env_id.split("-")[0]], registration_kwargs(env_id)
        gymnasium.register(id=preset.gym_id, entry_point=entry_point,
                           max_episode_steps=preset.train_episode_steps, kwargs=kwargs)


register_envs()
