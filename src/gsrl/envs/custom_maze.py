"""A user's own maze: a text drawing or a Gymnasium-Robotics style ``maze_map``, checked and
turned into a :class:`~gsrl.envs.layouts.MazeLayout`.

**The text format** (``examples/mazes/corridor.txt``)::

    name: corridor
    cell_size: 2
    ########
    #S.....#
    ######.#
    #G.....#
    ########

- optional settings first, one ``key: value`` per line: ``cell_size`` (side of one character's
  cell in world units, 1 to 10, default 1; a GridMaze needs a whole number: each character
  is ``cell_size x cell_size`` grid cells) and ``name`` (letters, digits and ``_``; default:
  the file's stem, or ``custom``);
- then the maze, top row first, one character per cell: ``#`` wall, ``.`` free, ``S`` the
  start, ``G`` the evaluation (far) goal; exactly one ``S`` and one ``G``, and ``G`` reachable
  from ``S`` through free cells sharing a side (a point cannot squeeze between two walls that
  touch at a corner, and a grid step cannot cut a corner);
- the outer border is a wall whether you draw it or not; trailing spaces and blank lines
  before and after the maze are ignored;
- at most :data:`MAX_MAZE_SIDE` rows and as many columns.

**maze_map** (Gymnasium-Robotics' convention, ``gym.make(..., maze_map=...)``): a list of rows,
top row first, of ``1`` (wall), ``0`` (free), ``"r"`` (reset: the start) and ``"g"`` (goal),
either case; or mark the cells with ``reset_cell=(row, col)`` / ``goal_cell=(row, col)``
(0-based, as in Gymnasium-Robotics' reset options). gsrl's envs have one start and one
evaluation goal, so exactly one of each.

Every problem is a :class:`MazeError` whose message is one line naming the row and column
(1-based, top row first; for ``maze_map`` also its ``[i][j]`` index).
"""

from __future__ import annotations

import math
import numbers
import re
from collections import deque
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from gsrl.envs.layouts import LAYOUTS, MazeLayout, get_layout

__all__ = [
    "MAX_CELL_SIZE",
    "MAX_MAZE_SIDE",
    "MazeError",
    "check_grid_cell_size",
    "describe_maze",
    "layout_from_maze_map",
    "load_maze",
    "maze_text",
    "parse_maze",
    "resolve_layout",
    "shortest_path_cells",
]

MAX_MAZE_SIDE = 64
"""Most rows (and columns) a custom maze may have: 64 x 64 cells keeps a PointMaze step (a
sweep against every wall rectangle) and a GridMaze BFS cheap."""
MAX_CELL_SIZE = 10.0
"""Largest ``cell_size``; the smallest is 1 (a point moves up to 1 per step and succeeds
within 1 of its goal, so smaller cells would let it reach goals through walls)."""

SYMBOLS = {"#": "wall", ".": "free", "S": "start", "G": "goal"}
_NAME = re.compile(r"[A-Za-z0-9_]+")
_RESERVED = frozenset(LAYOUTS) | {"Far"}


class MazeError(ValueError):
    """A custom maze is malformed; the message is one line with the row and column."""


def _check_name(name: str, source: str) -> str:
    if not _NAME.fullmatch(name):
        raise MazeError(f"{source}: name {name!r} must be letters, digits and _ only")
    if name in _RESERVED:
        raise MazeError(f"{source}: name {name!r} is taken by a built-in layout; choose another")
    return name


def _name_from_stem(stem: str) -> str:
    name = re.sub(r"[^A-Za-z0-9_]", "_", stem) or "custom"
    return f"{name}_maze" if name in _RESERVED else name


def parse_maze(text: str, name: str | None = None, source: str = "maze") -> MazeLayout:
    """The layout drawn in ``text`` (the format of this module's docstring).

    :param text: settings lines, then the maze rows (top row first)
    :param name: the layout's name when the text has no ``name:`` line (default ``custom``)
    :param source: what the messages call the maze (e.g. its file name)
    :raises MazeError: a malformed maze (one line, with the row and column)
    """
    settings: dict[str, str] = {}
    rows: list[str] = []
    lines: list[int] = []  # file line of each maze row
    blank_after: int | None = None
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.rstrip()
        if not line:
            if rows and blank_after is None:
                blank_after = lineno
            continue
        if not rows and ":" in line:
            key, _, value = line.partition(":")
            key = key.strip()
            if key not in ("cell_size", "name"):
                raise MazeError(f"{source}: line {lineno}: unknown setting {key!r}; settings "
                                "are cell_size and name (then the maze: # wall, . free, "
                                "S start, G goal)")
            if key in settings:
                raise MazeError(f"{source}: line {lineno}: {key} is set twice")
            settings[key] = value.strip()
            continue
        if blank_after is not None:
            raise MazeError(f"{source}: line {blank_after}: blank line inside the maze (after "
                            f"row {len(rows)})")
        rows.append(line)
        lines.append(lineno)
    offset = {r + 1: line for r, line in enumerate(lines)}

    def where(r: int, c: int | None = None) -> str:
        at = f"row {r}" if c is None else f"row {r}, column {c}"
        return at if offset.get(r, r) == r else f"{at} (line {offset[r]})"

    cell_size = 1.0
    if "cell_size" in settings:
        try:
            cell_size = float(settings["cell_size"])
        except ValueError:
            raise MazeError(f"{source}: cell_size {settings['cell_size']!r} must be a number"
                            ) from None
    layout_name = _check_name(settings.get("name") or name or "custom", source)
    grid: list[list[str]] = []
    for r, row in enumerate(rows, start=1):
        for c, ch in enumerate(row, start=1):
            if ch not in SYMBOLS:
                raise MazeError(f"{source}: {where(r, c)}: unknown character {ch!r}; use "
                                "# wall, . free, S start, G goal")
        grid.append(list(row))
    return _layout_from_grid(grid, cell_size, layout_name, source, where)


def layout_from_maze_map(
    maze_map: Sequence[Sequence[Any]],
    cell_size: float = 1.0,
    name: str = "custom",
    reset_cell: Sequence[int] | None = None,
    goal_cell: Sequence[int] | None = None,
) -> MazeLayout:
    """The layout of a Gymnasium-Robotics style ``maze_map`` (top row first).

    :param maze_map: rows of ``1`` (wall), ``0`` (free), ``"r"`` (start), ``"g"`` (goal)
    :param cell_size: side of one cell in world units (Gymnasium-Robotics'
        ``maze_size_scaling``)
    :param name: the layout's name
    :param reset_cell: ``(row, col)`` of the start instead of an ``"r"`` (0-based)
    :param goal_cell: ``(row, col)`` of the goal instead of a ``"g"`` (0-based)
    :raises MazeError: a malformed map (one line, with the row and column)
    """
    source = "maze_map"
    if isinstance(maze_map, (str, bytes)) or not isinstance(maze_map, Sequence):
        raise MazeError(f"{source} must be a list of rows, got {type(maze_map).__name__}")

    def where(r: int, c: int | None = None) -> str:
        if c is None:
            return f"row {r} (maze_map[{r - 1}])"
        return f"row {r}, column {c} (maze_map[{r - 1}][{c - 1}])"

    tokens = {"1": "#", "0": ".", "r": "S", "g": "G"}
    grid: list[list[str]] = []
    for r, row in enumerate(maze_map, start=1):
        if isinstance(row, (str, bytes)) or not isinstance(row, Sequence):
            raise MazeError(f"{source}: {where(r)} must be a list of cells, got "
                            f"{type(row).__name__}")
        out = []
        for c, value in enumerate(row, start=1):
            plain = isinstance(value, (numbers.Integral, str)) and not isinstance(value, bool)
            key = str(value).lower() if plain else None
            if key not in tokens:
                hint = (" (combined 'c' cells are not supported: gsrl has one start and one "
                        "goal)" if key == "c" else "")
                raise MazeError(f"{source}: {where(r, c)}: unknown value {value!r}; use 1 "
                                f"(wall), 0 (free), 'r' (start), 'g' (goal){hint}")
            out.append(tokens[key])
        grid.append(out)
    for label, cell, symbol in (("reset_cell", reset_cell, "S"), ("goal_cell", goal_cell, "G")):
        if cell is None:
            continue
        if len(cell) != 2 or not all(
                isinstance(v, numbers.Integral) and not isinstance(v, bool) for v in cell):
            raise MazeError(f"{source}: {label}={tuple(cell)!r} must be (row, col) integers")
        i, j = int(cell[0]), int(cell[1])
        if not (0 <= i < len(grid) and 0 <= j < len(grid[i])):
            raise MazeError(f"{source}: {label}=({i}, {j}) is outside the map")
        if grid[i][j] == "#":
            raise MazeError(f"{source}: {label}=({i}, {j}) is in a wall: {where(i + 1, j + 1)} "
                            "is 1")
        marked = [(a, b) for a, row in enumerate(grid) for b, ch in enumerate(row)
                  if ch == symbol]
        if marked:
            a, b = marked[0]
            raise MazeError(f"{source}: {label} and a {'r' if symbol == 'S' else 'g'} cell at "
                            f"{where(a + 1, b + 1)}; give one of them")
        grid[i][j] = symbol
    return _layout_from_grid(grid, float(cell_size), _check_name(name, source), source, where)


def _layout_from_grid(grid: list[list[str]], cell_size: float, name: str, source: str,
                      where: Callable[..., str]) -> MazeLayout:
    """Check a grid of ``#.SG`` characters (top row first) and build its layout."""
    if not grid:
        raise MazeError(f"{source}: no maze rows; draw it with # wall, . free, S start, G goal")
    if len(grid) > MAX_MAZE_SIDE:
        raise MazeError(f"{source}: {where(MAX_MAZE_SIDE + 1)}: too large, {len(grid)} rows; "
                        f"at most {MAX_MAZE_SIDE}")
    width = len(grid[0])
    for r, row in enumerate(grid, start=1):
        if len(row) < width:
            raise MazeError(f"{source}: {where(r, len(row) + 1)}: the row ends after "
                            f"{len(row)} columns, row 1 has {width}; rows must be equally long")
        if len(row) > width:
            raise MazeError(f"{source}: {where(r, width + 1)}: the row goes on past row 1's "
                            f"{width} columns; rows must be equally long")
    if width == 0:
        raise MazeError(f"{source}: {where(1)} is empty")
    if width > MAX_MAZE_SIDE:
        raise MazeError(f"{source}: {where(1, MAX_MAZE_SIDE + 1)}: too large, {width} columns; "
                        f"at most {MAX_MAZE_SIDE}")
    if not (math.isfinite(cell_size) and 1.0 <= cell_size <= MAX_CELL_SIZE):
        raise MazeError(f"{source}: cell_size {cell_size:g} is out of range; allowed: 1 to "
                        f"{MAX_CELL_SIZE:g}")
    found: dict[str, tuple[int, int]] = {}
    for symbol, label in (("S", "start"), ("G", "goal")):
        cells = [(r, c) for r, row in enumerate(grid, start=1)
                 for c, ch in enumerate(row, start=1) if ch == symbol]
        if not cells:
            raise MazeError(f"{source}: no {symbol} ({label}) cell; mark one free cell {symbol}")
        if len(cells) > 1:
            raise MazeError(f"{source}: {where(*cells[1])}: a second {symbol} ({label}); the "
                            f"first is at {where(*cells[0])}")
        found[symbol] = cells[0]
    free = [[ch != "#" for ch in row] for row in grid]
    if _bfs_moves(free, found["S"], found["G"]) is None:
        raise MazeError(f"{source}: G at {where(*found['G'])} cannot be reached from S at "
                        f"{where(*found['S'])} through free cells sharing a side")
    n_rows = len(grid)
    # MazeLayout rows are bottom first; text row r (1-based, top first) is layout row n - r
    rows = tuple("".join("1" if ch == "#" else "0" for ch in row) for row in reversed(grid))

    def centre(rc: tuple[int, int]) -> tuple[float, float]:
        r, c = rc
        return ((c - 0.5) * cell_size, (n_rows - r + 0.5) * cell_size)

    return MazeLayout(name=name, cells=rows, cell_size=cell_size, start=centre(found["S"]),
                      far_goal=centre(found["G"]))


def _bfs_moves(free: list[list[bool]], start: tuple[int, int], goal: tuple[int, int]
               ) -> int | None:
    """Fewest 4-connected moves over free cells (1-based ``(row, col)``); ``None``: none."""
    dist = {start: 0}
    queue = deque([start])
    while queue:
        r, c = queue.popleft()
        if (r, c) == goal:
            return dist[(r, c)]
        for nr, nc in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
            if (1 <= nr <= len(free) and 1 <= nc <= len(free[0]) and free[nr - 1][nc - 1]
                    and (nr, nc) not in dist):
                dist[(nr, nc)] = dist[(r, c)] + 1
                queue.append((nr, nc))
    return None


def check_grid_cell_size(layout: MazeLayout) -> None:
    """A GridMaze rasterises a layout at one grid cell per unit: its cell size must be whole.

    :raises MazeError: it is not
    """
    if layout.cell_size != round(layout.cell_size):
        raise MazeError(f"maze {layout.name!r}: cell_size {layout.cell_size:g} is not a whole "
                        "number; a GridMaze needs one (each maze cell is cell_size x cell_size "
                        "grid cells)")


def shortest_path_cells(layout: MazeLayout) -> int:
    """Shortest path from the start cell to the goal cell in cell moves (BFS over free cells
    sharing a side); -1 when there is none.

    :param layout: any layout (built-in or custom)
    """
    length = layout.cell_path_length
    return -1 if math.isinf(length) else round(length / layout.cell_size)


def load_maze(maze: str | Path, name: str | None = None) -> MazeLayout:
    """A maze from a file path or from its text (a string holding a line break is text).

    :param maze: path of a maze file, or the maze text
    :param name: the name when the maze sets none (default: the file's stem, or ``custom``)
    :raises MazeError: unreadable file or malformed maze
    """
    if isinstance(maze, str) and "\n" in maze:
        return parse_maze(maze, name=name)
    from gsrl.config import read_text_file

    path = Path(maze)
    text = read_text_file(path, "maze file", MazeError)
    return parse_maze(text, name=name or _name_from_stem(path.stem), source=str(path))


def maze_text(layout: MazeLayout) -> str:
    """``layout`` in the text format (``name``, ``cell_size``, the drawing): what a run's
    ``config.yaml`` records, read back by :func:`parse_maze` to the same layout."""
    return f"name: {layout.name}\ncell_size: {layout.cell_size:g}\n{layout.ascii()}\n"


def resolve_layout(
    layout: str | MazeLayout = "U",
    maze: str | Path | None = None,
    maze_map: Sequence[Sequence[Any]] | None = None,
    cell_size: float | None = None,
    reset_cell: Sequence[int] | None = None,
    goal_cell: Sequence[int] | None = None,
) -> MazeLayout:
    """The layout the maze envs' constructor arguments ask for.

    :param layout: a built-in layout name or a :class:`MazeLayout` (used when neither
        ``maze`` nor ``maze_map`` is given)
    :param maze: a maze file path or the maze text (:func:`load_maze`)
    :param maze_map: a Gymnasium-Robotics style map (:func:`layout_from_maze_map`)
    :param cell_size: with ``maze_map``: the cell side (default 1)
    :param reset_cell: with ``maze_map``: the start cell ``(row, col)``
    :param goal_cell: with ``maze_map``: the goal cell ``(row, col)``
    :raises MazeError: a malformed maze, or arguments that do not go together
    """
    if maze is not None and maze_map is not None:
        raise MazeError("give maze or maze_map, not both")
    if maze_map is None and (cell_size is not None or reset_cell is not None
                             or goal_cell is not None):
        raise MazeError("cell_size, reset_cell and goal_cell go with maze_map (a maze text "
                        "sets its cell size with a cell_size: line)")
    if maze_map is not None:
        return layout_from_maze_map(maze_map, 1.0 if cell_size is None else cell_size,
                                    reset_cell=reset_cell, goal_cell=goal_cell)
    if maze is not None:
        return load_maze(maze)
    return get_layout(layout)


def describe_maze(path: str | Path) -> list[str]:
    """What ``gsrl envs --maze FILE`` prints: the maze as read, its shortest path (BFS over free
    cells sharing a side), and the env ids and episode lengths it trains with.

    :param path: a maze file
    :raises MazeError: a malformed maze
    """
    from gsrl.envs.grid_maze import GridMazeEnv
    from gsrl.envs.presets import episode_steps

    layout = load_maze(path)
    s = layout.cell_size
    moves = shortest_path_cells(layout)
    train, evaluate = episode_steps(layout)
    start = ", ".join(f"{v:g}" for v in layout.start)
    goal = ", ".join(f"{v:g}" for v in layout.far_goal)
    lines = [f"{path}: maze {layout.name!r}, {layout.n_cols} x {layout.n_rows} cells of "
             f"{s:g} x {s:g} units ({layout.width:g} x {layout.height:g}); start ({start}), "
             f"goal ({goal})", *layout.ascii().splitlines(),
             f"shortest path S -> G: {moves} cells ({moves * s:g} units), BFS over free "
             f"cells sharing a side",
             f"episodes: {train} training / {evaluate} evaluation steps"]
    if s == round(s):
        steps = GridMazeEnv(layout=layout).shortest_path_steps()
        lines.append(f"GridMaze: {layout.width:g} x {layout.height:g} grid cells, fewest steps "
                     f"S -> G {steps} (8 moves, no corner cutting)")
    lines.append(f"env ids: PointMaze-{layout.name}, GridMaze-{layout.name} (-Far: training "
                 f"on the goal G); train with: gsrl train --env PointMaze --maze {path}")
    return lines
