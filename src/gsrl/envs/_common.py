"""Shared pieces of the maze envs: the sparse goal reward and numpy raster drawing."""

from __future__ import annotations

from typing import Any

import numpy as np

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
    """``compute_reward`` for GoalEnv-style envs; the class sets ``distance_threshold``."""

    distance_threshold: float

    def compute_reward(
        self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any
    ) -> float | np.ndarray:
        """Sparse reward, vectorised: ``0.0`` if ``||ag - g|| < distance_threshold`` else ``-1.0``.

        ``reward == env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)`` holds
        exactly for every step.

        :param achieved_goal: achieved goal(s), shape ``(2,)`` or ``(n, 2)``.
        :param desired_goal: desired goal(s), same shape.
        :param info: ignored (a dict, or an array of dicts for batches, as HER passes it).
        :return: a ``float`` for a single goal pair, an array of shape ``(n,)`` for a batch.
        """
        del info
        return sparse_goal_reward(achieved_goal, desired_goal, self.distance_threshold)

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
