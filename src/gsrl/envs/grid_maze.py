"""The discrete twin of the point maze: the same layouts on a 1-unit grid, for DQN."""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces

from gsrl.envs._common import AGENT_RGB, GOAL_RGB, MazeEnvBase, blank_canvas, draw_disk
from gsrl.envs.custom_maze import check_grid_cell_size
from gsrl.envs.layouts import MazeLayout

__all__ = ["ACTION_DELTAS", "ACTION_NAMES", "GridMazeEnv"]

ACTION_DELTAS = np.array(
    [(1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1), (0, 0)],
    dtype=np.int64,
)
"""``(dx, dy)`` of each action: the 8 moves counter-clockwise from east, then stay."""
ACTION_DELTAS.setflags(write=False)

ACTION_NAMES: tuple[str, ...] = ("E", "NE", "N", "NW", "W", "SW", "S", "SE", "stay")
"""Compass names of the actions, in action order (N = +y, E = +x)."""


class GridMazeEnv(MazeEnvBase):
    """A discrete maze on integer cells: 8 moves plus stay, sparse goal rewards.

    The discrete-action maze of the paper (used with a DQN backbone), built from the same
    layouts as :class:`gsrl.envs.point_maze.PointMazeEnv`, rasterised at one grid cell per world
    unit. Certainty of a cell is exact here (distinct actions taken; docs/design.md, "How we read
    the paper").

    ## Description

    The agent occupies an integer cell ``(x, y)`` of a ``W x H`` grid (U: 15x15; grid cell
    ``(x, y)`` covers ``[x, x+1] x [y, y+1]``, so U's wall cells are ``x in 0..9, y in 5..9``).
    A move whose target cell is a wall or outside the grid leaves the agent where it is. A
    diagonal move is also refused (the agent stays) when **either** of the two orthogonal cells
    it passes between is a wall: no corner cutting, not even touching a wall corner.

    ## Action Space

    ``Discrete(9)``; action ``i`` moves by ``ACTION_DELTAS[i]``:

    ===== ===== =========
    index name  (dx, dy)
    ===== ===== =========
    0     E     (+1, 0)
    1     NE    (+1, +1)
    2     N     (0, +1)
    3     NW    (-1, +1)
    4     W     (-1, 0)
    5     SW    (-1, -1)
    6     S     (0, -1)
    7     SE    (+1, -1)
    8     stay  (0, 0)
    ===== ===== =========

    ## Observation Space

    ``Dict`` of three ``Box((2,), float32)`` with bounds ``[0, W-1] x [0, H-1]`` holding integer
    cell coordinates: ``observation`` and ``achieved_goal`` (the agent's cell) and
    ``desired_goal`` (the goal cell).

    ## Rewards

    Sparse: ``0.0`` if ``||achieved_goal - desired_goal|| < distance_threshold`` (default 0.5,
    i.e. same cell) else ``-1.0``; computed by the vectorised :meth:`compute_reward` from the
    returned values, so ``reward == env.compute_reward(ag, g, info)`` exactly.
    ``info["is_success"]`` is ``1.0`` on success else ``0.0``.

    ## Starting State

    The cell of the layout's start (U: ``(2, 2)``), plus integer noise uniform in
    ``[-start_noise, start_noise]^2`` (default 0), resampled until free. The goal is a uniform
    free cell (``goal_mode="uniform"``) or the cell of the layout's far goal (``"far"``; U:
    ``(2, 12)``). ``reset(options={"start": (x, y), "goal": (x, y)})`` fixes either.

    ## Episode End

    Never terminated; episodes end by ``TimeLimit`` truncation (200 steps for training, 500 for
    evaluation by default: see :mod:`gsrl.envs.presets`).

    ## Arguments

    :param layout: layout name (``"U"``, ``"S"``, ``"M"``, ``"L"``) or a :class:`MazeLayout`
        (its cell size must be a whole number of units).
    :param maze: instead of ``layout``: a maze file path or the maze text (``#`` wall, ``.``
        free, ``S`` start, ``G`` goal; :mod:`gsrl.envs.custom_maze`); each character is
        ``cell_size x cell_size`` grid cells.
    :param maze_map: instead of ``layout``: a Gymnasium-Robotics style map, rows top first of
        ``1`` (wall), ``0`` (free), ``"r"`` (start), ``"g"`` (goal).
    :param cell_size: with ``maze_map``: grid cells per map cell and side (default 1).
    :param reset_cell: with ``maze_map``: the start cell ``(row, col)`` instead of an ``"r"``.
    :param goal_cell: with ``maze_map``: the goal cell ``(row, col)`` instead of a ``"g"``.
    :param goal_mode: ``"uniform"`` or ``"far"``.
    :param start_noise: integer half-width of the start noise, in cells.
    :param distance_threshold: success radius in cells (``0.5`` = same cell).
    :param render_mode: ``None`` or ``"rgb_array"`` (``"human"`` is not supported).
    :param render_pixels_per_cell: image resolution for ``"rgb_array"``.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 10}  # noqa: RUF012

    def __init__(
        self,
        layout: str | MazeLayout = "U",
        goal_mode: str = "uniform",
        start_noise: int = 0,
        distance_threshold: float = 0.5,
        render_mode: str | None = None,
        render_pixels_per_cell: int = 12,
        maze: str | None = None,
        maze_map: Sequence[Sequence[Any]] | None = None,
        cell_size: float | None = None,
        reset_cell: Sequence[int] | None = None,
        goal_cell: Sequence[int] | None = None,
    ) -> None:
        super().__init__(layout, goal_mode, distance_threshold, render_mode,
                         render_pixels_per_cell, maze, maze_map, cell_size, reset_cell,
                         goal_cell)
        if int(start_noise) != start_noise or start_noise < 0:
            raise ValueError(f"start_noise must be a non-negative integer, got {start_noise}")
        self.start_noise = int(start_noise)
        self._ppc = int(render_pixels_per_cell)

        self.walls: np.ndarray = self.layout.rasterise(1.0)  # [y, x]
        self.walls.setflags(write=False)
        self.height, self.width = self.walls.shape
        ys, xs = np.nonzero(~self.walls)
        self._free_cells = np.stack([xs, ys], axis=1).astype(np.int64)
        self.start_cell = self._cell_of(self.layout.start)
        self.far_goal_cell = self._cell_of(self.layout.far_goal)

        self._set_goal_space([self.width - 1, self.height - 1])
        self.action_space = spaces.Discrete(len(ACTION_DELTAS))

        self._cell = self.start_cell.copy()
        self._goal = self.far_goal_cell.copy()

    def _check_layout(self, layout: MazeLayout) -> None:
        check_grid_cell_size(layout)

    def _cell_of(self, point: tuple[float, float]) -> np.ndarray:
        cell = np.floor(np.asarray(point, dtype=np.float64)).astype(np.int64)
        if not self.is_free(cell):
            raise ValueError(f"layout {self.layout.name!r}: {point} falls in a wall grid cell")
        return cell

    # ------------------------------------------------------------------ helpers
    @property
    def position(self) -> np.ndarray:
        """Current cell ``(x, y)`` (int64 copy)."""
        return self._cell.copy()

    def is_free(self, cell: np.ndarray | tuple[int, int]) -> bool:
        """Whether ``cell`` is inside the grid and not a wall.

        :param cell: integer ``(x, y)``.
        """
        x, y = int(cell[0]), int(cell[1])
        return 0 <= x < self.width and 0 <= y < self.height and not self.walls[y, x]

    def move(self, cell: np.ndarray | tuple[int, int], action: int) -> np.ndarray:
        """The dynamics as a pure function (see Description).

        :param cell: current integer ``(x, y)``.
        :param action: action index in ``0..8`` (see the Action Space table).
        :return: the next cell (int64 array of shape ``(2,)``).
        """
        a = int(action)
        if not 0 <= a < len(ACTION_DELTAS):
            raise ValueError(f"action must be in 0..{len(ACTION_DELTAS) - 1}, got {action!r}")
        x, y = int(cell[0]), int(cell[1])
        dx, dy = (int(v) for v in ACTION_DELTAS[a])
        target = (x + dx, y + dy)
        blocked = not self.is_free(target)
        if dx != 0 and dy != 0 and not blocked:
            blocked = not (self.is_free((x + dx, y)) and self.is_free((x, y + dy)))
        return np.array((x, y) if blocked else target, dtype=np.int64)

    def shortest_path_steps(
        self,
        start: np.ndarray | tuple[int, int] | None = None,
        goal: np.ndarray | tuple[int, int] | None = None,
    ) -> int:
        """Fewest steps from ``start`` to ``goal`` under these dynamics (BFS); -1 if unreachable.

        :param start: start cell (default: the layout's start cell).
        :param goal: goal cell (default: the layout's far-goal cell).
        """
        s0 = self.start_cell if start is None else start
        g0 = self.far_goal_cell if goal is None else goal
        s, g = (int(s0[0]), int(s0[1])), (int(g0[0]), int(g0[1]))
        dist = {s: 0}
        queue = deque([s])
        while queue:
            c = queue.popleft()
            if c == g:
                return dist[c]
            for a in range(len(ACTION_DELTAS) - 1):
                nxt = self.move(c, a)
                n = (int(nxt[0]), int(nxt[1]))
                if n not in dist:
                    dist[n] = dist[c] + 1
                    queue.append(n)
        return -1

    def _get_obs(self) -> dict[str, np.ndarray]:
        cell = self._cell.astype(np.float32)
        return {
            "observation": cell.copy(),
            "achieved_goal": cell.copy(),
            "desired_goal": self._goal.astype(np.float32),
        }

    def _cell_option(self, options: dict[str, Any], key: str) -> np.ndarray | None:
        if key not in options or options[key] is None:
            return None
        cell = np.asarray(options[key]).reshape(2)
        if not np.all(cell == np.round(cell)) or not self.is_free(cell):
            raise ValueError(f"options[{key!r}]={cell.tolist()} is not a free grid cell")
        return cell.astype(np.int64)

    # ------------------------------------------------------------------ gym API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start a new episode.

        :param seed: seeds ``self.np_random`` (same seed, same episode).
        :param options: optional ``{"start": (x, y), "goal": (x, y)}`` overrides (free cells).
        :return: ``(obs, info)`` with ``info["is_success"]``.
        """
        super().reset(seed=seed)
        options = options or {}
        start = self._cell_option(options, "start")
        if start is None:
            start = self.start_cell.copy()
            if self.start_noise > 0:
                while True:
                    offset = self.np_random.integers(-self.start_noise, self.start_noise + 1, 2)
                    if self.is_free(self.start_cell + offset):
                        start = self.start_cell + offset
                        break
        goal = self._cell_option(options, "goal")
        if goal is None:
            if self.goal_mode == "far":
                goal = self.far_goal_cell.copy()
            else:
                goal = self._free_cells[self.np_random.integers(len(self._free_cells))].copy()
        self._cell, self._goal = start.astype(np.int64), goal.astype(np.int64)
        return self._reset_result()

    def step(
        self, action: int | np.integer | np.ndarray
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Take one of the 9 actions, never terminating.

        :param action: action index in ``0..8``.
        :return: ``(obs, reward, terminated=False, truncated=False, info)``.
        """
        self._cell = self.move(self._cell, int(np.asarray(action).reshape(())))
        return self._step_result()

    def _draw(self) -> np.ndarray:
        """The grid as an ``(H * ppc, W * ppc, 3)`` image, one ``ppc`` square per cell."""
        img = blank_canvas(self.walls, self._ppc)
        draw_disk(img, self._goal + 0.5, 0.4, GOAL_RGB, self._ppc)
        draw_disk(img, self._cell + 0.5, 0.3, AGENT_RGB, self._ppc)
        return img
