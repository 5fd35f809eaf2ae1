"""gsrl's built-in goal-conditioned environments, registered with Gymnasium on import.

Registered ids (unversioned; ``max_episode_steps`` = the training length, 200):

- ``PointMaze-U``, ``PointMaze-S``, ``PointMaze-M``, ``PointMaze-L``: the continuous point
  mazes with uniform training goals; ``...-Far`` twins train on the far goal;
- ``GridMaze-U``, ``GridMaze-S``, ``GridMaze-M``, ``GridMaze-L`` and their ``-Far`` twins: the
  discrete grid mazes;
- ``PointMaze`` and ``GridMaze``: your own maze, ``gymnasium.make("PointMaze",
  maze_map=[[1, 1, 1, 1], [1, "r", 0, 1], [1, 1, "g", 1], [1, 1, 1, 1]])`` (Gymnasium-Robotics'
  convention) or ``maze="my.txt"`` (a file or text: ``#`` wall, ``.`` free, ``S``, ``G``;
  :mod:`gsrl.envs.custom_maze`); without either, the U layout. For training, give the maze
  to the config (``gsrl train --env PointMaze --maze my.txt``): the run's env is then
  ``PointMaze-<maze name>``, known to :func:`make_env` and :func:`get_preset` once the config
  is validated (not to ``gymnasium.make``), with goal bounds and episode lengths from the
  layout;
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

from gsrl.envs.custom_maze import MazeError, layout_from_maze_map, load_maze, parse_maze
from gsrl.envs.grid_maze import GridMazeEnv
from gsrl.envs.layouts import LAYOUTS, MazeLayout, get_layout
from gsrl.envs.point_maze import PointMazeEnv
from gsrl.envs.presets import (
    ENTRY_POINTS,
    PRESETS,
    ROBOTICS_PRESETS,
    TRAIN_EPISODE_STEPS,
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
    "MazeError",
    "MazeLayout",
    "PointMazeEnv",
    "available_presets",
    "get_layout",
    "get_preset",
    "layout_from_maze_map",
    "load_maze",
    "make_env",
    "parse_maze",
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
    for family, entry_point in ENTRY_POINTS.items():  # gym.make("PointMaze", maze_map=...)
        if family not in gymnasium.registry:
            gymnasium.register(id=family, entry_point=entry_point,
                               max_episode_steps=TRAIN_EPISODE_STEPS)


register_envs()
