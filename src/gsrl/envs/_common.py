"""Shared pieces of the maze envs: the sparse goal reward, the base class both maze envs build
on (:class:`MazeEnvBase`) and numpy raster drawing."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from gsrl.envs.custom_maze import resolve_layout
from gsrl.envs.layouts import MazeLayout

FREE_RGB = (255, 255, 255)
WALL_RGB = (40, 40, 40)
AGENT_RGB = (30, 90, 230)
GOAL_RGB = (220, 30, 30)


def sparse_goal_reward(
    achieved_goal: np.ndarray, desired_goal: np.ndarray, distance_threshold: float
) -> float | np.ndarray:
    """Sparse goal reward: ``0.0`` if ``||ag - g||_2 < distance_threshold`` else ``-1.0``.

    Vectorised over leading dimensions: ``(d,)`` inputs give a Python ``float``, ``(n, d)``
    inputs a float64 array of shape ``(n,)``. The distance is computed in float64 from the given
    values, elementwise, so a batched call gives bit-identical results to per-row calls.

    :param achieved_goal: achieved goal(s), shape ``(d,)`` or ``(..., d)``.
    :param desired_goal: desired goal(s), broadcastable to ``achieved_goal``.
    :param distance_threshold: success radius.
    """
    diff = np.asarray(achieved_goal, dtype=np.float64) - np.asarray(desired_goal, dtype=np.float64)
    dist = np.sqrt(np.sum(diff * diff, axis=-1))
    reward = -(dist >= distance_threshold).astype(np.float64)
    if reward.ndim == 0:
        return float(reward)
    return reward


def check_maze_arguments(env_name: str, goal_mode: str, goal_modes: tuple[str, ...],
                         distance_threshold: float, render_mode: str | None,
                         render_modes: list[str], resolution: int) -> None:
    """Validate the constructor arguments both maze envs share.

    :raises ValueError: naming the bad argument and what is allowed
    """
    if goal_mode not in goal_modes:
        raise ValueError(f"goal_mode must be one of {goal_modes}, got {goal_mode!r}")
    if distance_threshold <= 0:
        raise ValueError(f"distance_threshold must be > 0, got {distance_threshold}")
    if render_mode is not None and render_mode not in render_modes:
        raise ValueError(f"render_mode {render_mode!r} is not supported by {env_name}; "
                         f"supported: {render_modes} (or None)")
    if int(resolution) < 1:
        raise ValueError(f"render resolution must be >= 1, got {resolution}")


class GoalRewardMixin:
    """``compute_reward`` for GoalEnv-style envs; the class sets ``distance_threshold``.

    ``reward_threshold`` (``None``: ``distance_threshold``) is the radius of the reward alone,
    success keeping ``distance_threshold``: the config key ``reward_radius`` sets it on the
    training env, as the anchors train AntMaze with a reward radius of 0.1 and judge success
    within 2.5.
    """

    distance_threshold: float
    reward_threshold: float | None = None

    def compute_reward(
        self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any
    ) -> float | np.ndarray:
        """Sparse reward, vectorised: ``0.0`` if ``||ag - g|| < distance_threshold`` (or
        ``reward_threshold`` when set) else ``-1.0``.

        ``reward == env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)`` holds
        exactly for every step.

        :param achieved_goal: achieved goal(s), shape ``(2,)`` or ``(n, 2)``.
        :param desired_goal: desired goal(s), same shape.
        :param info: ignored (a dict, or an array of dicts for batches, as HER passes it).
        :return: a ``float`` for a single goal pair, an array of shape ``(n,)`` for a batch.
        """
        del info
        radius = self.distance_threshold if self.reward_threshold is None \
            else self.reward_threshold
        return sparse_goal_reward(achieved_goal, desired_goal, radius)

    def compute_success(
        self, achieved_goal: np.ndarray, desired_goal: np.ndarray
    ) -> float | np.ndarray:
        """Success of ``achieved_goal`` for ``desired_goal`` (``1.0``/``0.0``), vectorised like
        :meth:`compute_reward`; ``info["is_success"]`` of a step is this for its goal. Used to
        judge success for a goal other than the env's own (a behaviour goal).

        :param achieved_goal: achieved goal(s), shape ``(2,)`` or ``(n, 2)``.
        :param desired_goal: desired goal(s), same shape.
        """
        return 1.0 + sparse_goal_reward(achieved_goal, desired_goal, self.distance_threshold)


class MazeEnvBase(GoalRewardMixin, gym.Env):
    """What the point maze and the grid maze share: the layout, the checked constructor
    arguments, the goal-space ``Dict`` observation space, the ``(obs, reward, info)`` of a
    reset and a step, and ``render``'s handling of a missing ``render_mode``.

    A subclass calls ``super().__init__(...)`` first, then :meth:`_set_goal_space` with its
    upper bounds; it keeps the agent's state and implements ``_get_obs`` and ``_draw``. See
    :class:`gsrl.envs.point_maze.PointMazeEnv` and :class:`gsrl.envs.grid_maze.GridMazeEnv` for
    the arguments.
    """

    GOAL_MODES: ClassVar[tuple[str, ...]] = ("uniform", "far")
    layout: MazeLayout
    _goal: np.ndarray

    def __init__(
        self,
        layout: str | MazeLayout,
        goal_mode: str,
        distance_threshold: float,
        render_mode: str | None,
        render_resolution: int,
        maze: str | None,
        maze_map: Sequence[Sequence[Any]] | None,
        cell_size: float | None,
        reset_cell: Sequence[int] | None,
        goal_cell: Sequence[int] | None,
    ) -> None:
        super().__init__()
        self.layout = resolve_layout(layout, maze, maze_map, cell_size, reset_cell, goal_cell)
        self._check_layout(self.layout)
        check_maze_arguments(type(self).__name__, goal_mode, self.GOAL_MODES,
                             distance_threshold, render_mode, self.metadata["render_modes"],
                             render_resolution)
        self.goal_mode = goal_mode
        self.distance_threshold = float(distance_threshold)
        self.render_mode = render_mode

    def _check_layout(self, layout: MazeLayout) -> None:
        """Refuse a layout this env cannot be built from (default: every layout is fine).

        :raises ValueError: naming what is wrong with it
        """

    def _set_goal_space(self, high: Sequence[float]) -> None:
        """Bounds ``[0, 0] .. high`` (float32) of the position, which is the goal space, and
        the ``Dict`` observation space of three such ``Box((2,))``."""
        self._low = np.zeros(2, dtype=np.float32)
        self._high = np.array(high, dtype=np.float32)
        box = spaces.Box(self._low, self._high, shape=(2,), dtype=np.float32)
        self.observation_space = spaces.Dict(
            {"observation": box, "achieved_goal": box, "desired_goal": box}
        )

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Goal/position space bounds ``(low, high)``: float32 copies of ``[0, 0]`` and the
        upper corner (point maze ``[W, H]``, grid maze ``[W-1, H-1]``)."""
        return self._low.copy(), self._high.copy()

    def wall_rectangles(self) -> list[tuple[float, float, float, float]]:
        """Wall rectangles ``(x0, y0, x1, y1)`` in world units, the outer border excluded (in
        the grid maze, cell ``(x, y)`` is the unit square ``[x, x+1] x [y, y+1]``, so its
        centre is ``(x + 0.5, y + 0.5)``)."""
        return self.layout.wall_rectangles()

    @property
    def goal(self) -> np.ndarray:
        """Current desired goal, a copy (point maze: float32 position; grid maze: int64 cell)."""
        return self._goal.copy()

    def _get_obs(self) -> dict[str, np.ndarray]:
        raise NotImplementedError

    def _draw(self) -> np.ndarray:
        raise NotImplementedError

    def _reset_result(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """``reset``'s return for the state just set: ``(obs, {"is_success": ...})``."""
        obs = self._get_obs()
        reward = self.compute_reward(obs["achieved_goal"], obs["desired_goal"], None)
        return obs, {"is_success": 1.0 + float(reward)}

    def _step_result(self) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """``step``'s return for the state just reached: never terminated (nor truncated here:
        the ``TimeLimit`` wrapper truncates), the reward computed from the returned goals."""
        obs = self._get_obs()
        info: dict[str, Any] = {}
        reward = float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"], info))
        info["is_success"] = 1.0 + reward
        return obs, reward, False, False, info

    def render(self) -> np.ndarray | None:
        """Draw the maze: white free space, dark walls, red goal dot, blue agent dot.

        :return: an ``(H_px, W_px, 3)`` uint8 array for ``render_mode="rgb_array"``, else
            ``None`` (with a warning).
        """
        if self.render_mode is None:
            gym.logger.warn(
                "You are calling render() without a render_mode; "
                'create the env with render_mode="rgb_array".'
            )
            return None
        return self._draw()


def blank_canvas(wall_mask: np.ndarray, pixels_per_cell: int) -> np.ndarray:
    """An RGB image of a wall mask (indexed ``[y, x]``, row 0 at the bottom).

    The image has row 0 at the *top* (image convention), so it is the mask flipped upside down,
    each mask cell a ``pixels_per_cell`` square.

    :param wall_mask: boolean array ``(ny, nx)``.
    :param pixels_per_cell: side of one mask cell in pixels.
    """
    big = np.kron(wall_mask[::-1].astype(np.uint8), np.ones((pixels_per_cell,) * 2, np.uint8))
    img = np.empty((*big.shape, 3), dtype=np.uint8)
    img[...] = np.asarray(FREE_RGB, dtype=np.uint8)
    img[big.astype(bool)] = np.asarray(WALL_RGB, dtype=np.uint8)
    return img


def draw_disk(
    img: np.ndarray,
    center_xy: np.ndarray,
    radius: float,
    rgb: tuple[int, int, int],
    pixels_per_unit: float,
) -> None:
    """Paint a filled disk in world coordinates onto ``img`` in place.

    World ``(x, y)`` maps to pixel column ``x * ppu`` and row ``H_px - y * ppu`` (y up).

    :param img: ``(H_px, W_px, 3)`` uint8 image.
    :param center_xy: disk centre ``(x, y)`` in world units.
    :param radius: radius in world units (at least 1.5 pixels are drawn).
    :param rgb: colour.
    :param pixels_per_unit: pixels per world unit.
    """
    h_px, w_px = img.shape[:2]
    cx = float(center_xy[0]) * pixels_per_unit
    cy = h_px - float(center_xy[1]) * pixels_per_unit
    r = max(radius * pixels_per_unit, 1.5)
    cols = np.arange(w_px) + 0.5
    rows = np.arange(h_px) + 0.5
    mask = (cols[None, :] - cx) ** 2 + (rows[:, None] - cy) ** 2 <= r * r
    img[mask] = np.asarray(rgb, dtype=np.uint8)
