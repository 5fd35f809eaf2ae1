"""Any Gymnasium-Robotics GoalEnv by its id (``gsrl train --env FetchReach-v4``).

:func:`infer_preset` builds an :class:`~gsrl.envs.presets.EnvPreset` for a registered id that is
not one of gsrl's: the library's own goals and episode length for training and evaluation, and
the goal-space bounds for the discretiser from, in this order, the env's ``achieved_goal``
space (when finite) or a table of the robotics families whose goal regions are known:

- **Fetch** (``Fetch{Reach,Push,Slide,PickAndPlace}``): the goal sampling box around the
  gripper's start (``target_range``, ``obj_range``, ``target_offset``, 5 cm of margin; goals in
  the air up to 0.45 m for PickAndPlace). Push and Slide goals lie on the table, so their height
  gets two 2 cm discretiser bins (``bins = (K, K, 2)``), the first centred on a resting cube.
- **Mazes** (``PointMaze_*``, ``AntMaze_*``): the bounding box of the maze's free cells.

Otherwise (e.g. the Shadow hand's position + quaternion goals) the bounds stay unknown and a run
that needs them stops with a one-line error asking for ``goal_low`` / ``goal_high`` in the config.

:class:`GoalEnvAdapter` gives such envs what gsrl expects: ``info["is_success"]`` (the mazes
report ``info["success"]``) and ``compute_success(ag, g)``, used to judge behaviour goals.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from gsrl.envs.robotics import import_gymnasium_robotics

__all__ = ["MAZE_SUCCESS_RADIUS", "GoalEnvAdapter", "family_goal_bounds", "goal_env_summary"]

MAZE_SUCCESS_RADIUS = 0.45
"""Gymnasium-Robotics' maze success radius (hard-coded in ``maze_v4.MazeEnv``)."""

Bounds = tuple[tuple[float, ...], tuple[float, ...], tuple[int, ...]]


def _is_maze(env: gym.Env) -> bool:
    from gymnasium_robotics.envs.maze.maze_v4 import MazeEnv

    return isinstance(env, MazeEnv)


def family_goal_bounds(env: gym.Env) -> Bounds | None:
    """``(low, high, bins)`` of a known robotics family's goal region, or ``None``.

    ``bins`` holds per-dimension K overrides (0: the run's ``gsrl.bins``); ``()`` for none.

    :param env: the unwrapped env (after construction; Fetch's gripper start is known then).
    """
    if all(hasattr(env, a) for a in ("initial_gripper_xpos", "target_range", "has_object")):
        centre = np.asarray(env.initial_gripper_xpos[:3], np.float64)  # type: ignore[attr-defined]
        half = float(env.target_range)  # type: ignore[attr-defined]
        if env.has_object:  # type: ignore[attr-defined]
            half = max(half, float(env.obj_range))  # type: ignore[attr-defined]
            centre = centre + np.asarray(env.target_offset)  # type: ignore[attr-defined]
        half += 0.05
        low, high = centre - half, centre + half
        bins: tuple[int, ...] = ()
        if env.has_object:  # type: ignore[attr-defined]
            h = float(env.height_offset)  # type: ignore[attr-defined]
            if env.target_in_the_air:  # type: ignore[attr-defined]
                low[2], high[2] = h - 0.05, h + 0.45 + 0.05
            else:  # goals and the object stay on the table: a resting and a tipped bin
                low[2], high[2], bins = h - 0.01, h + 0.03, (0, 0, 2)
        return tuple(low.tolist()), tuple(high.tolist()), bins
    if _is_maze(env):
        maze = env.maze  # type: ignore[attr-defined]
        cells = [(i, j) for i, row in enumerate(maze.maze_map) for j, c in enumerate(row)
                 if c != 1]
        centres = np.array([maze.cell_rowcol_to_xy(np.array(c)) for c in cells])
        half = maze.maze_size_scaling / 2
        low, high = centres.min(axis=0) - half, centres.max(axis=0) + half
        return tuple(low.tolist()), tuple(high.tolist()), ()
    return None


def goal_env_summary(env_id: str) -> dict[str, Any]:
    """Inspect a registered Gymnasium(-Robotics) GoalEnv once.

    :param env_id: a registered id, e.g. ``"FetchReach-v4"``
    :return: ``{"goal_dim", "goal_low", "goal_high", "bins", "discrete_actions",
        "episode_steps", "class_name"}``; bounds are ``()`` when unknown
    :raises KeyError: the id is not registered
    :raises ValueError: the env is not a GoalEnv (no dict observation with ``achieved_goal``
        and ``desired_goal`` boxes, or no ``compute_reward``)
    """
    import_gymnasium_robotics()
    if env_id not in gym.registry:
        raise KeyError(env_id)
    env = gym.make(env_id)
    try:
        base = env.unwrapped
        space = env.observation_space
        if not (isinstance(space, spaces.Dict)
                and isinstance(space.spaces.get("achieved_goal"), spaces.Box)
                and isinstance(space.spaces.get("desired_goal"), spaces.Box)
                and callable(getattr(base, "compute_reward", None))):
            raise ValueError(f"{env_id} is not a goal-conditioned env (gsrl needs a dict "
                             "observation with achieved_goal and desired_goal boxes and a "
                             "compute_reward method)")
        box = space.spaces["achieved_goal"]
        assert isinstance(box, spaces.Box)
        if box.shape is None or len(box.shape) != 1:
            raise ValueError(f"{env_id}: achieved_goal must be a flat vector, got shape "
                             f"{box.shape}")
        low, high = np.asarray(box.low, np.float64), np.asarray(box.high, np.float64)
        bounds: Bounds | None
        if np.all(np.isfinite(low)) and np.all(np.isfinite(high)):
            bounds = (tuple(low.tolist()), tuple(high.tolist()), ())
        else:
            bounds = family_goal_bounds(base)
        steps = env.spec.max_episode_steps if env.spec is not None else None
        return {
            "goal_dim": int(box.shape[0]),
            "goal_low": bounds[0] if bounds else (),
            "goal_high": bounds[1] if bounds else (),
            "bins": bounds[2] if bounds else (),
            "discrete_actions": isinstance(env.action_space, spaces.Discrete),
            "episode_steps": int(steps) if steps else None,
            "class_name": type(base).__name__,
        }
    finally:
        env.close()


class GoalEnvAdapter(gym.Wrapper):
    """What gsrl needs from a library GoalEnv: ``info["is_success"]`` and ``compute_success``.

    Gymnasium-Robotics' mazes report ``info["success"]`` (a bool); it is copied to
    ``info["is_success"]`` (a float), at reset too, which SB3's evaluation and gsrl's logging
    read. ``compute_success(ag, g)`` judges success for any goal (a behaviour goal): the env's
    own ``_is_success`` (Fetch, hands) or the maze radius :data:`MAZE_SUCCESS_RADIUS`.
    Observations, rewards and terminations are not touched.

    :param env: a Gymnasium-Robotics GoalEnv (made with ``gymnasium.make``)
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self._maze = _is_maze(env.unwrapped)

    def compute_success(self, achieved_goal: np.ndarray, desired_goal: np.ndarray
                        ) -> float | np.ndarray:
        """``1.0`` where ``achieved_goal`` achieves ``desired_goal`` else ``0.0`` (vectorised).

        :raises TypeError: the env has no known success test
        """
        base = self.env.unwrapped
        if self._maze:
            d = np.linalg.norm(np.asarray(achieved_goal, np.float64)
                               - np.asarray(desired_goal, np.float64), axis=-1)
            success: Any = (d <= MAZE_SUCCESS_RADIUS).astype(np.float64)
        elif callable(getattr(base, "_is_success", None)):
            success = np.asarray(base._is_success(achieved_goal, desired_goal),  # type: ignore[attr-defined]
                                 np.float64)
        else:
            raise TypeError(f"{type(base).__name__} has no success test gsrl knows "
                            "(_is_success or a maze)")
        return float(success) if np.ndim(success) == 0 else success

    def _with_success(self, obs: dict[str, np.ndarray], info: dict[str, Any]
                      ) -> dict[str, Any]:
        info = dict(info)
        if "is_success" not in info:
            if "success" in info:
                info["is_success"] = float(info["success"])
            else:
                try:
                    info["is_success"] = self.compute_success(obs["achieved_goal"],
                                                              obs["desired_goal"])
                except TypeError:
                    pass
        return info

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        return obs, self._with_success(obs, info)

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, reward, terminated, truncated, self._with_success(obs, info)
