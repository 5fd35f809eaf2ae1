"""A user's own maze: the text format and ``maze_map``, the one-line errors
of bad layouts (through the CLI: exit 2, nothing written), shortest paths by hand, episode
lengths from the layout, and tiny end-to-end runs of a custom PointMaze and GridMaze through
``gsrl train``, ``gsrl compare`` and ``gym.make``.

(The wall property test on generated custom layouts is in test_envs.py, beside the built-in
one.)
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import gsrl.envs  # noqa: F401  (registers the ids)
from cli_helpers import gsrl_here
from gsrl.agent import make_agent
from gsrl.config import ConfigError, TrainConfig, build_config
from gsrl.envs import PRESETS, GridMazeEnv, PointMazeEnv, make_env
from gsrl.envs.custom_maze import (
    MazeError,
    layout_from_maze_map,
    load_maze,
    maze_text,
    parse_maze,
    shortest_path_cells,
)
from gsrl.envs.presets import episode_steps, get_preset
from gsrl.plotting import load_map

GSRL = [sys.executable, "-m", "gsrl.cli"]
ENV = {**os.environ, "PYTHONWARNINGS": "ignore"}
EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "mazes" / "spiral.txt"
TINY = ["--no-progress", "--set", "buffer_size=20000", "--set", "eval_freq=200",
        "--set", "eval_episodes=1",
        "--set", "gradient_steps=2", "--set", "batch_size=16", "--set", "learning_starts=200",
        "--set", "map_episodes=1", "--set", "threads=1"]

# S and G are on either side of a wall: the path goes round it, 6 cell moves
HOOK = "name: hook\ncell_size: 2\nS#G\n.#.\n...\n"


def run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*GSRL, *args], capture_output=True, text=True, timeout=600, cwd=cwd,
                          env=ENV)


# ----------------------------------------------------------------------------- the format

def test_text_format_by_hand() -> None:
    layout = parse_maze(HOOK)
    assert layout.name == "hook" and layout.cell_size == 2.0
    # MazeLayout rows are bottom first: the drawing's last row is cells[0]
    assert layout.cells == ("000", "010", "010")
    assert (layout.width, layout.height) == (6.0, 6.0)
    assert layout.start == (1.0, 5.0)       # centre of the top-left cell
    assert layout.far_goal == (5.0, 5.0)    # centre of the top-right cell
    assert layout.ascii() == "S#G\n.#.\n..."
    assert parse_maze(maze_text(layout)) == layout  # what a run's config.yaml records


def test_shortest_path_by_hand() -> None:
    # down 2, right 2, up 2: 6 moves of 2 units (the wall column blocks the direct move)
    layout = parse_maze(HOOK)
    assert shortest_path_cells(layout) == 6
    assert layout.cell_path_length == 12.0
    # an open room: Manhattan distance; 4 x 3 cells, S top-left, G bottom-right
    room = parse_maze("S...\n....\n...G\n")
    assert shortest_path_cells(room) == 3 + 2
    # the example: 14 moves (down the left side, into the middle, round the block)
    assert shortest_path_cells(load_maze(EXAMPLE)) == 14


def test_maze_map_is_the_same_layout_as_the_drawing() -> None:
    maze_map = [["r", 1, "g"], [0, 1, 0], [0, 0, 0]]
    assert layout_from_maze_map(maze_map, cell_size=2, name="hook") == parse_maze(HOOK)
    upper = [["R", 1, "G"], ["0", "1", "0"], [0, 0, 0]]
    assert layout_from_maze_map(upper, cell_size=2, name="hook") == parse_maze(HOOK)
    cells = layout_from_maze_map([[0, 1, 0], [0, 1, 0], [0, 0, 0]], cell_size=2, name="hook",
                                 reset_cell=(0, 0), goal_cell=(0, 2))
    assert cells == parse_maze(HOOK)


def test_file_name_is_the_default_name(tmp_path: Path) -> None:
    path = tmp_path / "my-maze.txt"
    path.write_text("S.G\n")
    assert load_maze(path).name == "my_maze"
    assert load_maze(EXAMPLE).name == "spiral"  # its name: line


BAD_LAYOUTS = [
    ("#S..#\n#..#\n#..G#\n", "row 2, column 5: the row ends after 4 columns, row 1 has 5"),
    ("#S..#\n#...##\n#..G#\n", "row 2, column 6: the row goes on past row 1's 5 columns"),
    ("#...#\n#..G#\n", "no S (start) cell"),
    ("#S..#\n#...#\n", "no G (goal) cell"),
    ("#S.S#\n#..G#\n", "row 1, column 4: a second S (start); the first is at row 1, column 2"),
    ("#S.G#\n#..G#\n", "row 2, column 4: a second G (goal); the first is at row 1, column 4"),
    ("#S#.#\n###G#\n", "G at row 2, column 4 cannot be reached from S at row 1, column 2"),
    ("#S.x.G#\n", "row 1, column 4: unknown character 'x'"),
    ("cell_size: 2\n#S..#\n#.. #\n#..G#\n",
     "row 2, column 4 (line 3): unknown character ' '"),
    ("\n".join(["S" + "." * 9] + ["." * 10] * 63 + ["G" + "." * 9]) + "\n",
     "row 65: too large, 65 rows; at most 64"),
    ("S" + "." * 63 + "G\n", "row 1, column 65: too large, 65 columns; at most 64"),
    ("S.G\n\nG.S\n", "line 2: blank line inside the maze (after row 1)"),
    ("colour: red\nS.G\n", "line 1: unknown setting 'colour'"),
    ("cell_size: 0.5\nS.G\n", "cell_size 0.5 is out of range; allowed: 1 to 10"),
    ("name: U\nS.G\n", "name 'U' is taken by a built-in layout"),
]


@pytest.mark.parametrize("text, needle", BAD_LAYOUTS)
def test_bad_layouts_are_one_line_errors(text: str, needle: str) -> None:
    with pytest.raises(MazeError) as info:
        parse_maze(text)
    assert needle in str(info.value) and "\n" not in str(info.value), str(info.value)


# through the CLI (one process each, so two of the layouts): exit 2, the one line, nothing written
@pytest.mark.parametrize("text, needle", [BAD_LAYOUTS[0], BAD_LAYOUTS[-2]])
def test_a_bad_layout_through_the_cli_is_one_error_line(text: str, needle: str,
                                                        tmp_path: Path) -> None:
    path = tmp_path / "bad.txt"
    path.write_text(text)
    out = tmp_path / "runs"
    p = run("train", "--env", "PointMaze", "--maze", str(path), "--steps", "100",
            "--out", str(out), "--no-progress")
    assert p.returncode == 2, p.stderr
    assert p.stderr.startswith("gsrl: error: ") and p.stderr.count("\n") == 1, p.stderr
    assert needle in p.stderr and str(path) in p.stderr, p.stderr
    assert p.stdout == "" and not out.exists()


@pytest.mark.parametrize("maze_map, kwargs, needle", [
    ([[1, 1, 1], [1, "r", 1], [1, 1, 1]], {"goal_cell": (0, 1)},
     "goal_cell=(0, 1) is in a wall: row 1, column 2 (maze_map[0][1]) is 1"),
    ([[1, 0, "g"], [1, 1, 1]], {"reset_cell": (1, 0)},
     "reset_cell=(1, 0) is in a wall: row 2, column 1 (maze_map[1][0]) is 1"),
    ([["r", 0, "g"], [0, 0]], {}, "row 2, column 3 (maze_map[1][2]): the row ends after 2"),
    ([["r", 0, "c"]], {}, "row 1, column 3 (maze_map[0][2]): unknown value 'c'"),
    ([["r", 2, "g"]], {}, "row 1, column 2 (maze_map[0][1]): unknown value 2"),
    ([["r", 1, "g"]], {}, "G at row 1, column 3 (maze_map[0][2]) cannot be reached"),
    ([["r", 0, "g"]], {"goal_cell": (0, 1)}, "goal_cell and a g cell at row 1, column 3"),
])
def test_bad_maze_maps_are_one_line_errors(maze_map: list, kwargs: dict, needle: str) -> None:
    for env_id in ("PointMaze", "GridMaze"):
        with pytest.raises(MazeError) as info:
            gym.make(env_id, maze_map=maze_map, **kwargs)
        assert needle in str(info.value) and "\n" not in str(info.value), str(info.value)


def test_bad_env_or_cell_size_for_the_family(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    fractional = tmp_path / "half.txt"
    fractional.write_text("cell_size: 2.5\nS.G\n")
    out = tmp_path / "runs"
    cases = [
        (["--env", "GridMaze", "--maze", str(fractional)],
         "cell_size 2.5 is not a whole number; a GridMaze needs one"),
        (["--env", "PointMaze-U", "--maze", str(EXAMPLE)],
         "a custom maze goes with env PointMaze, PointMaze-Far, GridMaze, GridMaze-Far, "
         "not 'PointMaze-U'"),
        (["--env", "PointMaze", "--maze", str(tmp_path / "missing.txt")],
         "does not exist"),
        (["--env", "PointMaze"], "(a custom maze: --env PointMaze --maze FILE, or the config key "
                                  "maze)"),
    ]
    for args, needle in cases:
        p = gsrl_here(capsys, "train", *args, "--steps", "100", "--out", str(out),
                      "--no-progress")
        assert p.returncode == 2 and needle in p.stderr, p.stderr
        assert p.stderr.count("\n") == 1 and not out.exists()
    p = gsrl_here(capsys, "compare", "--envs", "PointMaze,GridMaze", "--algos", "her",
                  "--maze", str(fractional), "--out", str(out))
    assert p.returncode == 2 and "a GridMaze needs one" in p.stderr, p.stderr
    assert not out.exists()


# ----------------------------------------------------------------------------- presets

def test_episode_lengths_follow_the_layout() -> None:
    for preset in PRESETS.values():  # every built-in keeps the paper's 200 / 500
        assert (preset.train_episode_steps, preset.eval_episode_steps) == (200, 500)
    assert episode_steps(parse_maze(HOOK)) == (200, 500)
    # a 64-cell corridor of 10-unit cells: 63 moves = 630 units; at the L maze's 200 / 150
    # and 500 / 150 steps per unit: 840 and 2100 steps
    long = "name: long\ncell_size: 10\nS" + "." * 62 + "G\n"
    assert episode_steps(parse_maze(long)) == (840, 2100)
    config = build_config(None, [], env="PointMaze-Far", maze=long)
    assert config.env == "PointMaze-long-Far"
    preset = get_preset(config.env)
    assert (preset.train_episode_steps, preset.eval_episode_steps) == (840, 2100)
    assert preset.goal_low == (0.0, 0.0) and preset.goal_high == (640.0, 10.0)
    assert make_env(config.env).spec.max_episode_steps == 840
    assert make_env(config.env, evaluation=True).spec.max_episode_steps == 2100
    grid = get_preset(build_config(None, [], env="GridMaze", maze=long).env)
    assert grid.env_id == "GridMaze-long" and grid.exact_cells
    assert grid.goal_low == (-0.5, -0.5) and grid.goal_high == (639.5, 9.5)


def test_config_records_the_maze_text_and_checks_its_env(tmp_path: Path) -> None:
    config = build_config(None, [f"maze={EXAMPLE}"], env="GridMaze")
    assert config.env == "GridMaze-spiral"
    assert parse_maze(config.maze) == load_maze(EXAMPLE)
    again = build_config(None, [], env=config.env, maze=config.maze)  # config.yaml round trip
    assert again.env == config.env and again.maze == config.maze
    from gsrl.resolve import resolve_config

    with pytest.raises(ConfigError, match="the env id of a custom maze is 'GridMaze-spiral'"):
        resolve_config(TrainConfig(env="GridMaze", maze=config.maze))   # registers the maze
    yaml_file = tmp_path / "c.yaml"
    yaml_file.write_text(yaml.safe_dump({"env": "PointMaze", "maze": HOOK}))
    assert build_config(yaml_file).env == "PointMaze-hook"


def test_envs_prints_the_maze_and_its_shortest_path(tmp_path: Path) -> None:
    path = tmp_path / "hook.txt"
    path.write_text(HOOK)
    p = run("envs", "--maze", str(path))
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert lines[1:4] == ["S#G", ".#.", "..."]
    assert "shortest path S -> G: 6 cells (12 units)" in p.stdout
    assert "3 x 3 cells of 2 x 2 units (6 x 6)" in lines[0]
    assert "PointMaze-hook" in p.stdout and "GridMaze-hook" in p.stdout
    bad = tmp_path / "bad.txt"
    bad.write_text("S#G\n")
    p = run("envs", "--maze", str(bad))
    assert p.returncode == 2 and "cannot be reached" in p.stderr and p.stdout == ""


# ----------------------------------------------------------------------------- end to end

def _snapshot_cells_are_free(run_dir: Path, free: object) -> int:
    """Every node of the run's map snapshot lies in free space; returns the node count."""
    snaps = sorted((run_dir / "maps").glob("episode_*.npz"))
    assert snaps, "no map snapshot"
    snap = load_map(snaps[-1])
    ag = snap["node_ag"][~np.isnan(snap["node_ag"]).any(axis=1)]
    assert len(ag) >= 3
    assert all(free(p) for p in ag), ag  # type: ignore[operator]
    return len(ag)


@pytest.fixture(scope="module")
def cli_runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("custom")
    runs = {}
    for family in ("PointMaze", "GridMaze"):
        run_dir = root / family
        p = run("train", "--env", family, "--maze", str(EXAMPLE), "--algo", "gsrl",
                "--steps", "400", "--seed", "1", "--run-dir", str(run_dir), *TINY)
        assert p.returncode == 0, p.stderr
        assert p.stdout.startswith(f"gsrl: training gsrl on {family}-spiral for 400 steps")
        runs[family] = run_dir
    return runs


@pytest.mark.parametrize("family", ["PointMaze", "GridMaze"])
def test_custom_maze_trains_through_the_cli(cli_runs: dict[str, Path], family: str) -> None:
    run_dir = cli_runs[family]
    for name in ("config.yaml", "progress.csv", "model.zip", "summary.json",
                 "learning_curve.png", "maps/episode_00001.npz"):
        assert (run_dir / name).is_file(), name
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["total_timesteps"] == 400 and summary["env"] == f"{family}-spiral"
    recorded = yaml.safe_load((run_dir / "config.yaml").read_text())
    layout = load_maze(EXAMPLE)
    assert recorded["env"] == f"{family}-spiral" and parse_maze(recorded["maze"]) == layout
    # the run's env, rebuilt from its config alone (as resume and eval do), is the custom maze
    config = build_config(run_dir / "config.yaml", [])
    env = make_env(config.env, evaluation=True)
    assert env.unwrapped.layout == layout and env.spec.max_episode_steps == 500
    snap = load_map(run_dir / "maps" / "episode_00001.npz")
    if family == "PointMaze":
        np.testing.assert_array_equal(snap["disc_low"], [0.0, 0.0])
        np.testing.assert_array_equal(snap["disc_high"], [20.0, 16.0])
        _snapshot_cells_are_free(run_dir, layout.is_free)
    else:  # one discretiser bin per grid cell: 20 x 16
        np.testing.assert_array_equal(snap["disc_bins"], [20, 16])
        walls = GridMazeEnv(maze=str(EXAMPLE)).walls
        _snapshot_cells_are_free(run_dir, lambda p: not walls[round(p[1]), round(p[0])])


def test_custom_maze_run_resumes(cli_runs: dict[str, Path], tmp_path: Path) -> None:
    """A fresh process continues the run from its config.yaml alone (the maze file is not
    needed again: the text is in the config)."""
    import shutil

    run_dir = tmp_path / "copy"
    shutil.copytree(cli_runs["GridMaze"], run_dir)
    p = run("train", "--resume", str(run_dir), "--steps", "600", "--no-progress")
    assert p.returncode == 0, p.stderr
    assert json.loads((run_dir / "summary.json").read_text())["total_timesteps"] == 600
    p = run("train", "--resume", str(run_dir), "--maze", str(EXAMPLE), "--steps", "800")
    assert p.returncode == 2 and "drop --maze" in p.stderr, p.stderr


@pytest.mark.parametrize("family", ["PointMaze", "GridMaze"])
def test_custom_maze_trains_through_gym_make(family: str) -> None:
    maze_map = [[1, 1, 1, 1, 1, 1],
                [1, "r", 0, 0, 0, 1],
                [1, 1, 1, 1, 0, 1],
                [1, "g", 0, 0, 0, 1],
                [1, 1, 1, 1, 1, 1]]
    config = TrainConfig(algo="gsrl", steps=300, learning_starts=100, batch_size=16,
                         buffer_size=20_000,
                         gradient_steps=2, threads=1, progress_bar=False)
    grid = family == "GridMaze"
    agent = make_agent(lambda: gym.make(family, maze_map=maze_map), config,
                       goal_low=(-0.5, -0.5) if grid else (0.0, 0.0),
                       goal_high=(5.5, 4.5) if grid else (6.0, 5.0),
                       max_step=1.0, exact_cells=grid)
    env = agent.env.envs[0].unwrapped
    assert env.layout == layout_from_maze_map(maze_map)
    assert isinstance(env, GridMazeEnv if grid else PointMazeEnv)
    agent.model.learn(400)
    assert agent.model.num_timesteps == 400  # two whole episodes of gym.make's 200 steps
    nodes = agent.feed.graph.nodes()
    ag = agent.feed.graph.representatives(nodes)[1]
    assert len(ag) >= 3  # it moved along the corridor...
    for p in ag:  # ...and never into a wall
        if grid:
            assert not env.walls[round(p[1]), round(p[0])], p
        else:
            assert env.layout.is_free(p), p


def test_compare_records_the_maze_and_resumes(tmp_path: Path) -> None:
    maze = tmp_path / "hook.txt"
    maze.write_text(HOOK)
    out = tmp_path / "sweep"
    args = ["compare", "--envs", "GridMaze", "--algos", "her", "--seeds", "1", "--steps", "300",
            "--maze", str(maze), "--out", str(out), "--workers", "1",
            "--set", "eval_freq=300", "--set", "eval_episodes=1", "--set", "gradient_steps=2",
            "--set", "batch_size=16", "--set", "learning_starts=100", "--set", "threads=1"]
    p = run(*args)
    assert p.returncode == 0, p.stderr
    (run_dir,) = (out / "runs").iterdir()
    spec = json.loads((run_dir / "spec.json").read_text())["config"]
    recorded = yaml.safe_load((run_dir / "config.yaml").read_text())
    for config in (spec, recorded):
        assert config["env"] == "GridMaze-hook" and parse_maze(config["maze"]) == parse_maze(HOOK)
    first = (run_dir / "summary.json").read_text()
    p = run(*args)  # the same command again: the finished run is kept
    assert p.returncode == 0, p.stderr
    assert (run_dir / "summary.json").read_text() == first
    maze.write_text(HOOK.replace(".#.\n", "...\n"))  # another maze: not the recorded run
    p = run(*args)
    assert p.returncode == 2 and "ran a different configuration" in p.stderr, p.stderr
