"""Maze layouts as plain data.

A layout is a grid of square *maze cells* (``"0"`` = free, ``"1"`` = wall), a cell size and two
points: the start and the far (evaluation) goal. Both the continuous :class:`PointMazeEnv
<gsrl.envs.point_maze.PointMazeEnv>` and the discrete :class:`GridMazeEnv
<gsrl.envs.grid_maze.GridMazeEnv>` are built from the same layouts.

**Convention.** ``cells[0]`` is the *bottom* row and ``cells[r][c]`` is the cell covering
``x in [c*s, (c+1)*s]``, ``y in [r*s, (r+1)*s]`` (``s`` = cell size): x grows to the right, y grows
upward, as in the paper's figures. (Images put row 0 at the top; :meth:`MazeLayout.ascii` prints
the maze top row first so it reads like a picture.) Walls are the union of the wall cells, each a
*closed* axis-aligned rectangle; the outer border of ``[0, W] x [0, H]`` is a wall too.

Built-in layouts (cell size 5; "cell path" = 4-connected BFS over maze cells from the start
cell to the goal cell, times the cell size, i.e. the corridor centre line; "geodesic" = exact
Euclidean shortest path of a point between start and far goal, through wall corners; the
continuous point maze needs at least ``geodesic / sqrt(2)`` steps of ``|a_i| <= 1``; "grid steps"
= fewest :class:`GridMazeEnv <gsrl.envs.grid_maze.GridMazeEnv>` steps, 8 moves without corner
cutting, from cell ``(2, 2)`` to the far-goal cell):

====== =========== ========== ============ ============ ========= ========= ==========
name   cells (WxH) size       start        far goal     cell path geodesic  grid steps
====== =========== ========== ============ ============ ========= ========= ==========
U      3 x 3       15 x 15    (2.5, 2.5)   (2.5, 12.5)  30        20.81     22
S      5 x 3       25 x 15    (2.5, 2.5)   (2.5, 12.5)  50        40.36     42
M      7 x 5       35 x 25    (2.5, 2.5)   (2.5, 22.5)  80        66.01     68
L      7 x 7       35 x 35    (2.5, 2.5)   (2.5, 32.5)  150       121.22    126
====== =========== ========== ============ ============ ========= ========= ==========

The U-maze is the paper's 15x15 square with one wall block ``x in [0, 10], y in [5, 10]``; S, M
and L are serpentines of growing length (the paper's SMALL / MEDIUM / LARGE, Fig. 6e). The
rasterised grid mazes (1 unit per grid cell) have the same sizes, e.g. U is a 15x15 grid whose
wall cells are ``x in 0..9, y in 5..9``.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections import deque
from dataclasses import dataclass
from functools import cached_property

import numpy as np

__all__ = ["LAYOUTS", "MazeLayout", "get_layout"]

Rect = tuple[float, float, float, float]


@dataclass(frozen=True)
class MazeLayout:
    """One maze: a grid of wall/free cells plus a start and a far goal.

    :param name: short name (``"U"``, ``"S"``, ...).
    :param cells: rows of ``"0"`` (free) / ``"1"`` (wall) characters, **row 0 at the bottom**
        (y increasing upward); all rows have the same length.
    :param cell_size: side of one maze cell in world units.
    :param start: start position ``(x, y)`` in world units (must be in free space).
    :param far_goal: far / evaluation goal ``(x, y)`` in world units (must be in free space).
    """

    name: str
    cells: tuple[str, ...]
    cell_size: float
    start: tuple[float, float]
    far_goal: tuple[float, float]

    def __post_init__(self) -> None:
        if not self.cells or any(len(row) != len(self.cells[0]) for row in self.cells):
            raise ValueError(f"layout {self.name!r}: rows must be non-empty and of equal length")
        if any(ch not in "01" for row in self.cells for ch in row):
            raise ValueError(f"layout {self.name!r}: cells must be made of '0' and '1'")
        if self.cell_size <= 0:
            raise ValueError(f"layout {self.name!r}: cell_size must be > 0")
        for label, point in (("start", self.start), ("far_goal", self.far_goal)):
            if not self.is_free(point):
                raise ValueError(f"layout {self.name!r}: {label} {point} is not in free space")

    # ------------------------------------------------------------------ geometry
    @property
    def n_cols(self) -> int:
        """Number of maze cells along x."""
        return len(self.cells[0])

    @property
    def n_rows(self) -> int:
        """Number of maze cells along y."""
        return len(self.cells)

    @property
    def width(self) -> float:
        """World width ``W`` (extent along x)."""
        return self.n_cols * self.cell_size

    @property
    def height(self) -> float:
        """World height ``H`` (extent along y)."""
        return self.n_rows * self.cell_size

    @cached_property
    def wall_cells(self) -> np.ndarray:
        """Boolean array of shape ``(n_rows, n_cols)``, indexed ``[row (y), col (x)]``."""
        grid = np.array([[ch == "1" for ch in row] for row in self.cells], dtype=bool)
        grid.setflags(write=False)
        return grid

    @cached_property
    def _rects(self) -> tuple[Rect, ...]:
        # Maximal horizontal runs of wall cells per row, then runs with identical x-extent in
        # consecutive rows merged vertically. Rectangles may share edges; the union is the wall.
        runs: list[tuple[int, int, int]] = []  # (row, col_start, col_end_exclusive)
        for r, row in enumerate(self.cells):
            c = 0
            while c < len(row):
                if row[c] == "1":
                    c0 = c
                    while c < len(row) and row[c] == "1":
                        c += 1
                    runs.append((r, c0, c))
                else:
                    c += 1
        merged: list[list[int]] = []  # [row0, row1_exclusive, c0, c1]
        for r, c0, c1 in runs:
            for m in merged:
                if m[1] == r and m[2] == c0 and m[3] == c1:
                    m[1] = r + 1
                    break
            else:
                merged.append([r, r + 1, c0, c1])
        s = self.cell_size
        return tuple((c0 * s, r0 * s, c1 * s, r1 * s) for r0, r1, c0, c1 in merged)

    def wall_rectangles(self) -> list[Rect]:
        """Wall rectangles ``(x0, y0, x1, y1)`` in world units (merged runs of wall cells).

        The outer border is not included. Their union is the wall region.
        """
        return list(self._rects)

    def is_free(self, point: tuple[float, float] | np.ndarray) -> bool:
        """Whether ``point`` lies inside ``[0, W] x [0, H]`` and in no (closed) wall rectangle.

        :param point: ``(x, y)`` in world units.
        """
        x, y = float(point[0]), float(point[1])
        if not (0.0 <= x <= self.width and 0.0 <= y <= self.height):
            return False
        return not any(x0 <= x <= x1 and y0 <= y <= y1 for x0, y0, x1, y1 in self._rects)

    def cell_of(self, point: tuple[float, float] | np.ndarray) -> tuple[int, int]:
        """Maze cell ``(col, row)`` containing ``point`` (clipped to the grid).

        :param point: ``(x, y)`` in world units.
        """
        col = min(max(math.floor(float(point[0]) / self.cell_size), 0), self.n_cols - 1)
        row = min(max(math.floor(float(point[1]) / self.cell_size), 0), self.n_rows - 1)
        return col, row

    def ascii(self) -> str:
        """The maze as text, top row first (``#`` wall, ``.`` free, ``S`` start, ``G`` goal)."""
        s_col, s_row = self.cell_of(self.start)
        g_col, g_row = self.cell_of(self.far_goal)
        lines = []
        for r in range(self.n_rows - 1, -1, -1):
            chars = []
            for c in range(self.n_cols):
                if (c, r) == (s_col, s_row):
                    chars.append("S")
                elif (c, r) == (g_col, g_row):
                    chars.append("G")
                else:
                    chars.append("#" if self.cells[r][c] == "1" else ".")
            lines.append("".join(chars))
        return "\n".join(lines)

    def rasterise(self, resolution: float = 1.0) -> np.ndarray:
        """Wall mask of a grid with square cells of side ``resolution`` world units.

        Grid cell ``(i, j)`` (x index ``i``, y index ``j``) is a wall iff its centre lies in a
        wall cell. ``cell_size`` must be a multiple of ``resolution``.

        :param resolution: side of one grid cell in world units.
        :return: boolean array of shape ``(ny, nx)`` indexed ``[y, x]``.
        """
        per_cell = self.cell_size / resolution
        if abs(per_cell - round(per_cell)) > 1e-9 or per_cell < 1:
            raise ValueError("cell_size must be a positive multiple of resolution")
        k = round(per_cell)
        return np.kron(self.wall_cells, np.ones((k, k), dtype=bool)).astype(bool)

    # ------------------------------------------------------------------ path lengths
    @cached_property
    def cell_path_length(self) -> float:
        """Length of the 4-connected shortest cell path start cell -> goal cell, times cell size.

        For the built-in corridor mazes this is the length of the corridor centre line.
        """
        start, goal = self.cell_of(self.start), self.cell_of(self.far_goal)
        dist = {start: 0}
        queue = deque([start])
        while queue:
            c, r = queue.popleft()
            if (c, r) == goal:
                return dist[(c, r)] * self.cell_size
            for dc, dr in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                nc, nr = c + dc, r + dr
                if (
                    0 <= nc < self.n_cols
                    and 0 <= nr < self.n_rows
                    and self.cells[nr][nc] == "0"
                    and (nc, nr) not in dist
                ):
                    dist[(nc, nr)] = dist[(c, r)] + 1
                    queue.append((nc, nr))
        return math.inf

    @cached_property
    def geodesic_length(self) -> float:
        """Exact Euclidean shortest-path length of a point from ``start`` to ``far_goal``.

        Dijkstra over the visibility graph of start, goal and the convex wall corners (a
        shortest path among polygonal obstacles bends only at their convex corners). Touching a
        wall (edge or corner) is allowed, entering its interior is not.
        """
        nodes: list[tuple[float, float]] = [self.start, self.far_goal]
        s = self.cell_size
        wall = self.wall_cells
        for vr in range(1, self.n_rows):
            for vc in range(1, self.n_cols):
                around = wall[vr - 1 : vr + 1, vc - 1 : vc + 1]
                if int(around.sum()) == 1:  # convex corner of the wall region
                    nodes.append((vc * s, vr * s))
        n = len(nodes)
        best = [math.inf] * n
        best[0] = 0.0
        heap = [(0.0, 0)]
        done = [False] * n
        while heap:
            d, i = heapq.heappop(heap)
            if done[i]:
                continue
            if i == 1:
                return d
            done[i] = True
            for j in range(n):
                if done[j] or not self.segment_is_free(nodes[i], nodes[j]):
                    continue
                nd = d + math.dist(nodes[i], nodes[j])
                if nd < best[j]:
                    best[j] = nd
                    heapq.heappush(heap, (nd, j))
        return math.inf

    def segment_is_free(
        self, p: tuple[float, float] | np.ndarray, q: tuple[float, float] | np.ndarray
    ) -> bool:
        """Whether the closed segment ``p -> q`` avoids the *interior* of the wall region.

        Exact for the union of wall cells: the segment is cut at every cell-grid line it crosses;
        each piece lies in one cell (or along one grid line) and is tested at its midpoint. A
        piece on a grid line is inside the wall iff the cells on both sides of it are walls.

        :param p: segment start ``(x, y)``.
        :param q: segment end ``(x, y)``.
        """
        p0 = np.asarray(p, dtype=np.float64)
        d = np.asarray(q, dtype=np.float64) - p0
        s = self.cell_size
        ts = {0.0, 1.0}
        for axis, n_lines in ((0, self.n_cols), (1, self.n_rows)):
            if d[axis] != 0.0:
                for k in range(n_lines + 1):
                    t = (k * s - p0[axis]) / d[axis]
                    if 0.0 < t < 1.0:
                        ts.add(float(t))
        t_sorted = sorted(ts)
        for ta, tb in itertools.pairwise(t_sorted):
            if tb - ta <= 1e-12:
                continue
            m = p0 + 0.5 * (ta + tb) * d
            if self._midpoint_in_wall(float(m[0]), float(m[1]), d):
                return False
        return True

    def _midpoint_in_wall(self, x: float, y: float, d: np.ndarray) -> bool:
        s = self.cell_size
        tol = 1e-9 * s
        fx, fy = x / s, y / s
        on_x_line = abs(fx - round(fx)) < tol and d[0] == 0.0
        on_y_line = abs(fy - round(fy)) < tol and d[1] == 0.0
        cols = [round(fx) - 1, round(fx)] if on_x_line else [math.floor(fx)]
        rows = [round(fy) - 1, round(fy)] if on_y_line else [math.floor(fy)]
        # Inside the wall's interior iff every cell touching the piece is a wall (cells outside
        # the grid count as walls: the border).
        for c in cols:
            for r in rows:
                if 0 <= c < self.n_cols and 0 <= r < self.n_rows and self.cells[r][c] == "0":
                    return False
        return True


LAYOUTS: dict[str, MazeLayout] = {
    "U": MazeLayout(
        name="U",
        cells=("000", "110", "000"),
        cell_size=5.0,
        start=(2.5, 2.5),
        far_goal=(2.5, 12.5),
    ),
    "S": MazeLayout(
        name="S",
        cells=("00000", "11110", "00000"),
        cell_size=5.0,
        start=(2.5, 2.5),
        far_goal=(2.5, 12.5),
    ),
    "M": MazeLayout(
        name="M",
        cells=("0000000", "1111110", "0000000", "0111111", "0000000"),
        cell_size=5.0,
        start=(2.5, 2.5),
        far_goal=(2.5, 22.5),
    ),
    "L": MazeLayout(
        name="L",
        cells=("0000000", "1111110", "0000000", "0111111", "0000000", "1111110", "0000000"),
        cell_size=5.0,
        start=(2.5, 2.5),
        far_goal=(2.5, 32.5),
    ),
}
"""Built-in layouts by name (see the module docstring for the table)."""


def get_layout(layout: str | MazeLayout) -> MazeLayout:
    """Look a layout up by name (a :class:`MazeLayout` is returned unchanged).

    :param layout: layout name (key of :data:`LAYOUTS`) or a layout object.
    :raises KeyError: unknown name; the message lists the known names.
    """
    if isinstance(layout, MazeLayout):
        return layout
    try:
        return LAYOUTS[layout]
    except KeyError:
        raise KeyError(f"unknown maze layout {layout!r}; known: {sorted(LAYOUTS)}") from None
