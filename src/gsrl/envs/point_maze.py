"""A numpy point in a 2D maze, following the GoalEnv dict convention (docs/design.md, "The
packages")."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces

from gsrl.envs._common import AGENT_RGB, GOAL_RGB, MazeEnvBase, blank_canvas, draw_disk
from gsrl.envs.layouts import MazeLayout

__all__ = ["WALL_MARGIN", "PointMazeEnv"]

WALL_MARGIN = 1e-4
"""Stand-off kept between the point and every wall face (and the outer border), world units.

Large enough to survive the float32 rounding of observations (spacing <= 4e-6 below 64), so
returned observations are strictly outside the walls too.
"""

_TIE = 1e-12  # entry times closer than this are hits of the same instant

Box4 = tuple[float, float, float, float]


def _entry(px: float, py: float, dx: float, dy: float, box: Box4) -> tuple[float, int] | None:
    """First time ``t in [0, 1)`` at which ``p + t d`` enters the *open* box, and the faces hit.

    Slab method. Returns ``None`` when the segment ``t in [0, 1]`` never enters the open box
    (touching or sliding along its boundary is not entering). The second element is a bit mask
    of the axes whose faces are crossed at the entry time (1 = x, 2 = y, 3 = a corner).
    """
    t_enter, t_exit, axes = -math.inf, math.inf, 0
    for p, d, lo, hi, bit in ((px, dx, box[0], box[2], 1), (py, dy, box[1], box[3], 2)):
        if d == 0.0:
            if not lo < p < hi:
                return None
            continue
        t1, t2 = (lo - p) / d, (hi - p) / d
        if t1 > t2:
            t1, t2 = t2, t1
        if abs(t1 - t_enter) <= _TIE:
            axes |= bit
        elif t1 > t_enter:
            t_enter, axes = t1, bit
        t_exit = min(t_exit, t2)
    if t_enter >= t_exit or t_enter >= 1.0 or t_exit <= 0.0:
        return None
    return max(t_enter, 0.0), axes


class PointMazeEnv(MazeEnvBase):
    """A point moved by displacement actions through a 2D maze, with sparse goal rewards.

    The paper's 2D point U-maze (GSRL, Appendix F.2) and its S / M / L sizes (Fig. 6e), written
    in plain numpy so it runs anywhere and fast. Follows the GoalEnv dict convention
    (``observation`` / ``achieved_goal`` / ``desired_goal`` and a vectorised
    :meth:`compute_reward`) without depending on Gymnasium-Robotics.

    ## Description

    A point lives in ``[0, W] x [0, H]`` (see :mod:`gsrl.envs.layouts`; U is 15x15 with the wall
    block ``x in [0, 10], y in [5, 10]``). Each step the action is added to its position. Walls
    are the union of the layout's wall cells, each a closed rectangle, plus the outer border.

    *Collision handling (exact sweep with sliding).* The move ``p -> p + a`` is swept as a
    segment against every wall rectangle grown by :data:`WALL_MARGIN`; at the first face it
    would cross, the point stops on the (grown) face, the blocked component of the remaining
    displacement is dropped and the rest continues, so a point pushed diagonally into a wall
    slides along it. Hitting a corner exactly blocks both axes. If the straight chord from the
    old to the new position would still cut a grown wall (only possible when walls are closer
    together than one step), the move ends at the first contact instead. Hence, at any speed or
    angle: the point is never inside a wall, stays at least ``WALL_MARGIN`` from every wall
    face and from the border, and the segment between consecutive positions never meets a
    wall's interior.

    ## Action Space

    ``Box(-1, 1, (2,), float32)``: the displacement ``(dx, dy)`` for this step. Actions are
    clipped to ``[-1, 1]`` (per axis); non-finite actions raise ``ValueError``.

    ## Observation Space

    ``Dict`` of three ``Box((2,), float32)`` with bounds ``[0, W] x [0, H]``:

    - ``observation``: the point's position ``(x, y)``;
    - ``achieved_goal``: the same position (the goal space is the position space);
    - ``desired_goal``: the goal position.

    ## Rewards

    Sparse: ``0.0`` if ``||achieved_goal - desired_goal||_2 < distance_threshold`` else
    ``-1.0``. The reward is computed by :meth:`compute_reward` from the float32 values returned
    in the observation, so ``reward == env.compute_reward(ag, g, info)`` holds exactly.
    ``info["is_success"]`` is ``1.0`` when the reward is ``0.0``, else ``0.0``.

    ## Starting State

    The layout's start (U: ``(2.5, 2.5)``) plus uniform noise in
    ``[-start_noise, start_noise]^2``, resampled until it is in free space. The goal is uniform
    over free space (``goal_mode="uniform"``, the paper's training setting) or the layout's far
    goal (``goal_mode="far"``, U: ``(2.5, 12.5)``; the evaluation goal). ``reset(options=...)``
    accepts ``{"start": (x, y), "goal": (x, y)}`` to fix either (both must be free).

    ## Episode End

    The episode is never terminated (``terminated`` is always ``False``, also on success): it
    ends by truncation from the ``TimeLimit`` wrapper (``max_episode_steps``: 200 for training,
    500 for evaluation; see :mod:`gsrl.envs.presets`).

    ## Arguments

    :param layout: layout name (``"U"``, ``"S"``, ``"M"``, ``"L"``) or a :class:`MazeLayout`.
    :param maze: instead of ``layout``: a maze file path or the maze text (``#`` wall, ``.``
        free, ``S`` start, ``G`` goal; :mod:`gsrl.envs.custom_maze`).
    :param maze_map: instead of ``layout``: a Gymnasium-Robotics style map, rows top first of
        ``1`` (wall), ``0`` (free), ``"r"`` (start), ``"g"`` (goal).
    :param cell_size: with ``maze_map``: the side of one cell (default 1).
    :param reset_cell: with ``maze_map``: the start cell ``(row, col)`` instead of an ``"r"``.
    :param goal_cell: with ``maze_map``: the goal cell ``(row, col)`` instead of a ``"g"``.
    :param goal_mode: ``"uniform"`` (training goals uniform over free space) or ``"far"``
        (always the layout's far goal).
    :param start_noise: half-width of the uniform noise added to the start position.
    :param distance_threshold: success radius (world units).
    :param render_mode: ``None`` or ``"rgb_array"`` (``"human"`` is not supported).
    :param render_pixels_per_unit: image resolution for ``"rgb_array"``, pixels per world unit.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 30}  # noqa: RUF012

    def __init__(
        self,
        layout: str | MazeLayout = "U",
        goal_mode: str = "uniform",
        start_noise: float = 0.5,
        distance_threshold: float = 1.0,
        render_mode: str | None = None,
        render_pixels_per_unit: int = 12,
        maze: str | None = None,
        maze_map: Sequence[Sequence[Any]] | None = None,
        cell_size: float | None = None,
        reset_cell: Sequence[int] | None = None,
        goal_cell: Sequence[int] | None = None,
    ) -> None:
        super().__init__(layout, goal_mode, distance_threshold, render_mode,
                         render_pixels_per_unit, maze, maze_map, cell_size, reset_cell,
                         goal_cell)
        if start_noise < 0:
            raise ValueError(f"start_noise must be >= 0, got {start_noise}")
        self.start_noise = float(start_noise)
        self._pixels_per_cell = round(self.layout.cell_size * int(render_pixels_per_unit))

        w, h = self.layout.width, self.layout.height
        self._set_goal_space([w, h])
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)

        m = WALL_MARGIN
        thick = 2.0  # border slabs; any positive thickness works for a swept segment
        border = [(-thick, -thick, 0.0, h + thick), (w, -thick, w + thick, h + thick)]
        border += [(-thick, -thick, w + thick, 0.0), (-thick, h, w + thick, h + thick)]
        # Obstacles grown by the margin; the point must stay out of their open interiors.
        self._boxes: tuple[Box4, ...] = tuple(
            (x0 - m, y0 - m, x1 + m, y1 + m) for x0, y0, x1, y1 in self.layout.wall_rectangles()
        ) + tuple((x0 - m, y0 - m, x1 + m, y1 + m) for x0, y0, x1, y1 in border)

        self._pos = np.array(self.layout.start, dtype=np.float64)
        self._goal = np.array(self.layout.far_goal, dtype=np.float32)

    # ------------------------------------------------------------------ helpers
    @property
    def position(self) -> np.ndarray:
        """Current position (float64 copy of the internal state)."""
        return self._pos.copy()

    def is_clear(self, point: np.ndarray | tuple[float, float]) -> bool:
        """Whether the point may be at ``point``: inside the maze and ``WALL_MARGIN`` off walls.

        :param point: ``(x, y)`` in world units.
        """
        x, y = float(point[0]), float(point[1])
        return all(not (b[0] < x < b[2] and b[1] < y < b[3]) for b in self._boxes)

    def move(self, position: np.ndarray, action: np.ndarray) -> np.ndarray:
        """The dynamics as a pure function: where the point at ``position`` goes under ``action``.

        :param position: current ``(x, y)``; must satisfy :meth:`is_clear`.
        :param action: displacement, clipped to ``[-1, 1]`` per axis.
        :return: the new position (float64 array of shape ``(2,)``).
        """
        a = np.asarray(action, dtype=np.float64).reshape(2)
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite, got {action!r}")
        a = np.clip(a, -1.0, 1.0)
        x0, y0 = float(position[0]), float(position[1])
        px, py, dx, dy = x0, y0, float(a[0]), float(a[1])
        first_contact: tuple[float, float] | None = None
        for _ in range(4):  # at most one slide per axis, plus slack
            if dx == 0.0 and dy == 0.0:
                break
            t_hit, axes, faces = math.inf, 0, []
            for box in self._boxes:
                hit = _entry(px, py, dx, dy, box)
                if hit is None:
                    continue
                t, ax = hit
                if t < t_hit - _TIE:
                    t_hit, axes, faces = t, ax, [(box, ax)]
                elif abs(t - t_hit) <= _TIE:
                    axes |= ax
                    faces.append((box, ax))
            if not faces:
                px, py = px + dx, py + dy
                break
            nx, ny = px + t_hit * dx, py + t_hit * dy
            for box, ax in faces:  # land exactly on the grown face(s), never inside
                if ax & 1:
                    nx = box[0] if dx > 0 else box[2]
                if ax & 2:
                    ny = box[1] if dy > 0 else box[3]
            if first_contact is None:
                first_contact = (nx, ny)
            rest = 1.0 - t_hit
            dx = 0.0 if axes & 1 else dx * rest
            dy = 0.0 if axes & 2 else dy * rest
            px, py = nx, ny
        if first_contact is not None and (px, py) != first_contact:
            # The slid path is clear; make sure the straight chord is too (see Description).
            cx, cy = px - x0, py - y0
            if any(_entry(x0, y0, cx, cy, box) is not None for box in self._boxes):
                px, py = first_contact
        if not self.is_clear((px, py)):  # numerical safety net; not expected to trigger
            px, py = x0, y0
        return np.array([px, py], dtype=np.float64)

    def _sample_free(self, center: np.ndarray | None, half_width: float) -> np.ndarray:
        """Rejection-sample a clear point, uniform in a square (or the whole maze if ``None``)."""
        for _ in range(10_000):
            if center is None:
                p = self.np_random.uniform(self._low, self._high)
            else:
                p = center + self.np_random.uniform(-half_width, half_width, size=2)
            p32 = p.astype(np.float32)
            if self.is_clear(p32):
                return p32.astype(np.float64)
        raise RuntimeError("could not sample a free position; check the layout and start_noise")

    def _free_point_option(self, options: dict[str, Any], key: str) -> np.ndarray | None:
        if key not in options or options[key] is None:
            return None
        p = np.asarray(options[key], dtype=np.float32).reshape(2)
        if not self.is_clear(p):
            raise ValueError(f"options[{key!r}]={p.tolist()} is not in free space")
        return p.astype(np.float64)

    def _get_obs(self) -> dict[str, np.ndarray]:
        pos = self._pos.astype(np.float32)
        return {
            "observation": pos.copy(),
            "achieved_goal": pos.copy(),
            "desired_goal": self._goal.copy(),
        }

    # ------------------------------------------------------------------ gym API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start a new episode.

        :param seed: seeds ``self.np_random`` (same seed, same episode).
        :param options: optional ``{"start": (x, y), "goal": (x, y)}`` overrides.
        :return: ``(obs, info)`` with ``info["is_success"]``.
        """
        super().reset(seed=seed)
        options = options or {}
        start = self._free_point_option(options, "start")
        if start is None:
            if self.start_noise > 0:
                start = self._sample_free(np.array(self.layout.start), self.start_noise)
            else:
                start = np.array(self.layout.start, dtype=np.float64)
        goal = self._free_point_option(options, "goal")
        if goal is None:
            if self.goal_mode == "far":
                goal = np.array(self.layout.far_goal, dtype=np.float64)
            else:
                goal = self._sample_free(None, 0.0)
        self._pos = start
        self._goal = goal.astype(np.float32)
        return self._reset_result()

    def step(
        self, action: np.ndarray
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Move by ``action`` (see Description), never terminating.

        :param action: displacement in ``[-1, 1]^2``.
        :return: ``(obs, reward, terminated=False, truncated=False, info)``.
        """
        self._pos = self.move(self._pos, action)
        return self._step_result()

    def _draw(self) -> np.ndarray:
        """The maze as an image, ``render_pixels_per_unit`` pixels per world unit."""
        img = blank_canvas(self.layout.wall_cells, self._pixels_per_cell)
        ppu = self._pixels_per_cell / self.layout.cell_size
        draw_disk(img, self._goal, 0.5, GOAL_RGB, ppu)
        draw_disk(img, self._pos, 0.4, AGENT_RGB, ppu)
        return img
