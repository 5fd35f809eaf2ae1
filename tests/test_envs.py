"""Tests of the maze environments (gsrl.envs): API checks, wall safety, rewards, seeding, maps."""

from __future__ import annotations

import math
import warnings
from collections import deque

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import gsrl.envs  # noqa: F401  (registers the ids)
from gsrl.envs import LAYOUTS, PRESETS, GridMazeEnv, PointMazeEnv, make_env
from gsrl.envs.grid_maze import ACTION_DELTAS, ACTION_NAMES
from gsrl.envs.point_maze import WALL_MARGIN

ALL_IDS = sorted(PRESETS)
POINT_IDS = [i for i in ALL_IDS if i.startswith("PointMaze")]
GRID_IDS = [i for i in ALL_IDS if i.startswith("GridMaze")]
UNIFORM_IDS = [i for i in ALL_IDS if not i.endswith("-Far")]

# Documented in gsrl/envs/layouts.py (module docstring table).
CELL_PATH = {"U": 30.0, "S": 50.0, "M": 80.0, "L": 150.0}
GEODESIC = {"U": 20.81, "S": 40.36, "M": 66.01, "L": 121.22}
GRID_STEPS = {"U": 22, "S": 42, "M": 68, "L": 126}

_POINT_ENVS = {name: PointMazeEnv(layout=name) for name in LAYOUTS}


# ---------------------------------------------------------------------- independent geometry
def in_closed_rect(p: np.ndarray, rect: tuple[float, float, float, float]) -> bool:
    x0, y0, x1, y1 = rect
    return bool(x0 <= p[0] <= x1 and y0 <= p[1] <= y1)


def segment_enters_open_rect(
    p: np.ndarray, q: np.ndarray, rect: tuple[float, float, float, float]
) -> bool:
    """Liang-Barsky: does the closed segment p->q meet the open rectangle?"""
    lo_t, hi_t = 0.0, 1.0
    for axis, (lo, hi) in enumerate(((rect[0], rect[2]), (rect[1], rect[3]))):
        start, delta = float(p[axis]), float(q[axis] - p[axis])
        if delta == 0.0:
            if not lo < start < hi:
                return False
            continue
        ta, tb = (lo - start) / delta, (hi - start) / delta
        lo_t, hi_t = max(lo_t, min(ta, tb)), min(hi_t, max(ta, tb))
    return lo_t < hi_t


def cell_bfs_length(cells: tuple[str, ...], start: tuple[int, int], goal: tuple[int, int]) -> int:
    """4-connected BFS over maze cells (row 0 at the bottom); number of moves."""
    dist = {start: 0}
    queue = deque([start])
    while queue:
        c, r = queue.popleft()
        for dc, dr in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            n = (c + dc, r + dr)
            if 0 <= n[1] < len(cells) and 0 <= n[0] < len(cells[0]) and cells[n[1]][n[0]] == "0":
                if n not in dist:
                    dist[n] = dist[(c, r)] + 1
                    queue.append(n)
    return dist[goal]


def assert_no_warnings(record: list[warnings.WarningMessage]) -> None:
    assert not record, [str(w.message) for w in record]


# ---------------------------------------------------------------------- API checkers
@pytest.mark.parametrize("env_id", ALL_IDS)
def test_gymnasium_check_env(env_id: str) -> None:
    env = gym.make(env_id)
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        gym_check_env(env.unwrapped)
    assert_no_warnings(record)
    env.close()


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_sb3_check_env(env_id: str) -> None:
    env = gym.make(env_id)
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        sb3_check_env(env.unwrapped, warn=True)
    assert_no_warnings(record)


def test_spaces_and_bounds() -> None:
    env = PointMazeEnv("U")
    low, high = env.bounds
    np.testing.assert_array_equal(low, [0.0, 0.0])
    np.testing.assert_array_equal(high, [15.0, 15.0])
    for key in ("observation", "achieved_goal", "desired_goal"):
        space = env.observation_space[key]
        assert space.shape == (2,) and space.dtype == np.float32
        np.testing.assert_array_equal(space.high, high)
    assert env.action_space.dtype == np.float32
    np.testing.assert_array_equal(env.action_space.low, [-1, -1])
    assert env.wall_rectangles() == [(0.0, 5.0, 10.0, 10.0)]

    genv = GridMazeEnv("U")
    assert genv.action_space == gym.spaces.Discrete(9)
    np.testing.assert_array_equal(genv.bounds[1], [14.0, 14.0])
    # U grid: wall cells exactly x in 0..9, y in 5..9 ([y, x] indexing).
    expected = np.zeros((15, 15), dtype=bool)
    expected[5:10, 0:10] = True
    np.testing.assert_array_equal(genv.walls, expected)


def test_human_render_mode_is_rejected() -> None:
    with pytest.raises(ValueError, match="human"):
        PointMazeEnv(render_mode="human")
    with pytest.raises(ValueError, match="human"):
        GridMazeEnv(render_mode="human")


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="goal_mode"):
        PointMazeEnv(goal_mode="near")
    with pytest.raises(KeyError, match="known"):
        PointMazeEnv(layout="XL")
    env = PointMazeEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0.0], dtype=np.float32))
    with pytest.raises(ValueError, match="free space"):
        env.reset(options={"goal": (5.0, 7.5)})  # inside the wall


# ---------------------------------------------------------------------- walls are never crossed
def _corner_targets(env: PointMazeEnv) -> list[np.ndarray]:
    targets = []
    for x0, y0, x1, y1 in env.wall_rectangles():
        targets += [np.array(c) for c in ((x0, y0), (x0, y1), (x1, y0), (x1, y1))]
        targets += [np.array(((x0 + x1) / 2, y0)), np.array(((x0 + x1) / 2, y1))]
        targets += [np.array((x0, (y0 + y1) / 2)), np.array((x1, (y0 + y1) / 2))]
    return targets


raw_action = st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)).map(lambda a: ("raw", *a))
max_action = st.sampled_from([(sx, sy) for sx in (-1.0, 0.0, 1.0) for sy in (-1.0, 0.0, 1.0)])
aim_action = st.tuples(st.integers(0, 100), st.floats(-0.2, 0.2)).map(lambda a: ("aim", *a))
actions = st.lists(
    st.one_of(raw_action, max_action.map(lambda a: ("raw", *a)), aim_action),
    min_size=1,
    max_size=30,
)


@st.composite
def start_positions(draw: st.DrawFn) -> tuple[str, tuple[float, float]]:
    name = draw(st.sampled_from(sorted(LAYOUTS)))
    env = _POINT_ENVS[name]
    if draw(st.booleans()):  # near a wall corner or face: the hard cases
        targets = _corner_targets(env)
        base = targets[draw(st.integers(0, len(targets) - 1))]
        off = draw(st.tuples(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5)))
        point = (float(base[0] + off[0]), float(base[1] + off[1]))
    else:
        point = (
            draw(st.floats(0.0, env.layout.width)),
            draw(st.floats(0.0, env.layout.height)),
        )
    return name, point


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(start=start_positions(), plan=actions)
def test_walls_are_never_crossed(
    start: tuple[str, tuple[float, float]], plan: list[tuple[str, float, float]]
) -> None:
    name, point = start
    assert_walls_hold(_POINT_ENVS[name], point, plan)


@st.composite
def generated_mazes(draw: st.DrawFn) -> str:
    """A random maze in the text format: walls anywhere, S and G on two free cells that are
    connected (G is picked among the cells reachable from S), a random cell size."""
    n_rows, n_cols = draw(st.integers(1, 7)), draw(st.integers(2, 7))
    walls = draw(st.lists(st.lists(st.booleans(), min_size=n_cols, max_size=n_cols),
                          min_size=n_rows, max_size=n_rows))
    free = [(r, c) for r in range(n_rows) for c in range(n_cols) if not walls[r][c]]
    assume(len(free) >= 2)
    s = draw(st.sampled_from(free))
    seen, queue = {s}, deque([s])
    while queue:
        r, c = queue.popleft()
        for n in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
            if n in free and n not in seen:
                seen.add(n)
                queue.append(n)
    assume(len(seen) >= 2)
    g = draw(st.sampled_from(sorted(seen - {s})))
    rows = ["".join("S" if (r, c) == s else "G" if (r, c) == g else "#" if walls[r][c] else "."
                    for c in range(n_cols)) for r in range(n_rows)]
    cell_size = draw(st.sampled_from(["1", "1.5", "2", "5"]))
    return f"cell_size: {cell_size}\n" + "\n".join(rows) + "\n"


@st.composite
def generated_starts(draw: st.DrawFn) -> tuple[PointMazeEnv, tuple[float, float]]:
    env = PointMazeEnv(maze=draw(generated_mazes()))
    targets = _corner_targets(env)
    if targets and draw(st.booleans()):  # near a wall corner or face
        base = targets[draw(st.integers(0, len(targets) - 1))]
        off = draw(st.tuples(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5)))
        return env, (float(base[0] + off[0]), float(base[1] + off[1]))
    return env, (draw(st.floats(0.0, env.layout.width)), draw(st.floats(0.0, env.layout.height)))


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(start=generated_starts(), plan=actions)
def test_walls_of_a_generated_custom_maze_are_never_crossed(
    start: tuple[PointMazeEnv, tuple[float, float]], plan: list[tuple[str, float, float]]
) -> None:
    """The same property on random user mazes: walls anywhere, any cell size."""
    env, point = start
    assert_walls_hold(env, point, plan)


def assert_walls_hold(env: PointMazeEnv, point: tuple[float, float],
                      plan: list[tuple[str, float, float]]) -> None:
    """Play ``plan`` from ``point``: no position is in a wall or outside the maze, the stand-off
    holds, and no straight move between consecutive positions enters a wall."""
    assume(env.is_clear(np.asarray(point, dtype=np.float32)))
    rects = env.wall_rectangles()
    w, h = env.layout.width, env.layout.height
    targets = _corner_targets(env) or [np.array((0.0, 0.0)), np.array((w, h))]  # no walls
    obs, _ = env.reset(seed=0, options={"start": point})
    prev = obs["observation"].astype(np.float64)
    for kind, u, v in plan:
        if kind == "raw":
            action = np.array([u, v], dtype=np.float32)
        else:  # aim at a wall corner / face midpoint at full speed (max-norm 1)
            direction = targets[int(u) % len(targets)] - env.position + v
            action = (direction / max(np.abs(direction).max(), 1e-9)).astype(np.float32)
        obs, _, terminated, truncated, _ = env.step(action)
        assert not terminated and not truncated
        cur = obs["observation"].astype(np.float64)
        internal = env.position
        for p in (cur, internal):
            assert 0.0 <= p[0] <= w and 0.0 <= p[1] <= h
            assert not any(in_closed_rect(p, r) for r in rects), (p, rects)
        # the internal state keeps its stand-off from every face
        m = 0.999 * WALL_MARGIN
        grown = [(x0 - m, y0 - m, x1 + m, y1 + m) for x0, y0, x1, y1 in rects]
        assert not any(in_closed_rect(internal, r) for r in grown)
        assert m <= internal[0] <= w - m and m <= internal[1] <= h - m
        # the straight move between consecutive positions never enters a wall
        assert not any(segment_enters_open_rect(prev, cur, r) for r in rects), (prev, cur)
        assert np.all(np.abs(cur - prev) <= 1.0 + 1e-5)
        np.testing.assert_array_equal(obs["achieved_goal"], obs["observation"])
        prev = cur


def test_grid_random_walk_in_a_custom_maze_stays_free() -> None:
    maze = "cell_size: 2\n#.S..#\n#.##.#\n#...G#\n"
    env = GridMazeEnv(maze=maze)
    assert env.walls.shape == (6, 12)  # 3 x 6 characters of 2 x 2 grid cells
    env.reset(seed=4)
    env.action_space.seed(4)
    visited = set()
    for _ in range(500):
        obs, *_ = env.step(env.action_space.sample())
        x, y = obs["observation"].astype(int)
        assert not env.walls[y, x]
        visited.add((int(x), int(y)))
    assert len(visited) > 10


def test_point_slides_along_walls_and_border() -> None:
    env = PointMazeEnv("U", start_noise=0.0)
    m = WALL_MARGIN
    # Pressed up into the bottom face (y = 5) of the wall block: x keeps moving, y stops.
    env.reset(options={"start": (5.0, 4.5)})
    env.step(np.array([0.5, 1.0], dtype=np.float32))
    np.testing.assert_allclose(env.position, [5.5, 5.0 - m], atol=1e-6)
    for k in range(4):  # keep pressing diagonally: slide right along the face
        env.step(np.array([1.0, 1.0], dtype=np.float32))
        np.testing.assert_allclose(env.position, [6.5 + k, 5.0 - m], atol=1e-6)
    # Pressed left into the right face (x = 10): y keeps moving.
    env.reset(options={"start": (10.5, 7.5)})
    env.step(np.array([-1.0, 0.5], dtype=np.float32))
    np.testing.assert_allclose(env.position, [10.0 + m, 8.0], atol=1e-6)
    # Pressed into the outer border: slides along it.
    env.reset(options={"start": (14.5, 2.0)})
    env.step(np.array([1.0, 0.3], dtype=np.float32))
    np.testing.assert_allclose(env.position, [15.0 - m, 2.3], atol=1e-6)
    # Into the concave corner between the wall block and the left border: stops there.
    env.reset(options={"start": (0.5, 4.5)})
    env.step(np.array([-1.0, 1.0], dtype=np.float32))
    np.testing.assert_allclose(env.position, [m, 5.0 - m], atol=1e-6)
    # Free space: the action is exactly the displacement.
    env.reset(options={"start": (12.0, 12.0)})
    env.step(np.array([-0.25, 0.75], dtype=np.float32))
    np.testing.assert_allclose(env.position, [11.75, 12.75], atol=1e-6)
    # Out-of-range actions are clipped to [-1, 1].
    env.step(np.array([5.0, -5.0], dtype=np.float32))
    np.testing.assert_allclose(env.position, [12.75, 11.75], atol=1e-6)


def test_diagonal_past_a_corner_does_not_cut_it() -> None:
    env = PointMazeEnv("U", start_noise=0.0)
    start = np.array([9.4, 10.5])
    env.reset(options={"start": tuple(start)})
    env.step(np.array([1.0, -1.0], dtype=np.float32))  # straight line would clip (10, 10)
    end = env.position
    assert not segment_enters_open_rect(start, end, (0.0, 5.0, 10.0, 10.0))
    np.testing.assert_allclose(end, [10.4, 10.0 + WALL_MARGIN], atol=1e-6)  # slid over the top


# ---------------------------------------------------------------------- rewards
def _rollout(env_id: str, seed: int, n_steps: int) -> dict[str, list]:
    env = make_env(env_id, seed=seed)  # also seeds the action space
    obs, info = env.reset(seed=seed)
    unwrapped = env.unwrapped
    out: dict[str, list] = {"obs": [obs], "rew": [], "info": [info], "ag": [], "g": []}
    for t in range(n_steps):
        if t % 3 == 0:  # a mix of random and goal-seeking actions, so both rewards occur
            action = env.action_space.sample()
        elif isinstance(unwrapped, GridMazeEnv):
            d = np.sign(obs["desired_goal"] - obs["achieved_goal"]).astype(int)
            matches = np.all(ACTION_DELTAS == d, axis=1)
            action = int(np.flatnonzero(matches)[0])
        else:
            d = obs["desired_goal"] - obs["achieved_goal"]
            action = np.clip(d, -1, 1).astype(np.float32)
        obs, reward, terminated, truncated, info = env.step(action)
        assert terminated is False and isinstance(truncated, bool)
        out["obs"].append(obs)
        out["rew"].append(reward)
        out["info"].append(info)
        out["ag"].append(obs["achieved_goal"])
        out["g"].append(obs["desired_goal"])
    return out


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_reward_is_compute_reward(env_id: str) -> None:
    env = gym.make(env_id)
    compute_reward = env.unwrapped.compute_reward
    run = _rollout(env_id, seed=1, n_steps=60)
    for ag, g, reward, info in zip(run["ag"], run["g"], run["rew"], run["info"][1:], strict=True):
        assert isinstance(reward, float)
        assert reward == compute_reward(ag, g, info)
        assert info["is_success"] == (1.0 if reward == 0.0 else 0.0)
        assert isinstance(info["is_success"], float)
    batched = compute_reward(np.stack(run["ag"]), np.stack(run["g"]), np.array(run["info"][1:]))
    assert batched.shape == (len(run["rew"]),)
    np.testing.assert_array_equal(batched, np.array(run["rew"]))


def test_both_reward_values_occur() -> None:
    rewards = set()
    for env_id in ("PointMaze-U", "GridMaze-U"):
        for seed in range(4):
            rewards.update(_rollout(env_id, seed=seed, n_steps=60)["rew"])
    assert rewards == {0.0, -1.0}


def test_reward_threshold_hand_computed() -> None:
    env = PointMazeEnv("U", start_noise=0.0)
    zero = np.zeros(2, dtype=np.float32)
    for goal_x, expected in ((3.4, 0.0), (3.49, 0.0), (3.51, -1.0), (4.0, -1.0)):
        env.reset(options={"start": (2.5, 2.5), "goal": (goal_x, 2.5)})
        _, reward, _, _, info = env.step(zero)
        assert reward == expected and info["is_success"] == 1.0 + expected
    # Vectorised: (2,) -> float, (n, 2) -> (n,), info may be an array of dicts (as HER gives).
    ag = np.array([[0.0, 0.0], [0.0, 0.0], [3.0, 4.0]], dtype=np.float32)
    g = np.array([[0.5, 0.5], [1.0, 0.0], [3.0, 4.0]], dtype=np.float32)
    out = env.compute_reward(ag, g, np.array([{}, {}, {}]))
    np.testing.assert_array_equal(out, [0.0, -1.0, 0.0])
    single = env.compute_reward(ag[0], g[0], {})
    assert isinstance(single, float) and single == 0.0

    genv = GridMazeEnv("U")
    cells = np.array([[2, 2], [2, 2], [3, 2]], dtype=np.float32)
    goal = np.array([[2, 2], [2, 3], [2, 2]], dtype=np.float32)
    np.testing.assert_array_equal(genv.compute_reward(cells, goal, None), [0.0, -1.0, -1.0])


# ---------------------------------------------------------------------- seeding
@pytest.mark.parametrize("env_id", ALL_IDS)
def test_same_seed_same_rollout(env_id: str) -> None:
    a, b = _rollout(env_id, seed=7, n_steps=40), _rollout(env_id, seed=7, n_steps=40)
    assert a["rew"] == b["rew"]
    for oa, ob in zip(a["obs"], b["obs"], strict=True):
        for key in ("observation", "achieved_goal", "desired_goal"):
            np.testing.assert_array_equal(oa[key], ob[key])


@pytest.mark.parametrize("env_id", UNIFORM_IDS)
def test_different_seeds_different_episodes(env_id: str) -> None:
    env = gym.make(env_id)
    goals, starts = set(), set()
    for seed in range(5):
        obs, _ = env.reset(seed=seed)
        goals.add(tuple(obs["desired_goal"].tolist()))
        starts.add(tuple(obs["observation"].tolist()))
    assert len(goals) >= 4
    if env_id.startswith("PointMaze"):  # start noise 0.5 by default
        assert len(starts) == 5


# ---------------------------------------------------------------------- layouts and goals
def test_layout_path_lengths() -> None:
    lengths = []
    for name in ("U", "S", "M", "L"):
        layout = LAYOUTS[name]
        moves = cell_bfs_length(
            layout.cells, layout.cell_of(layout.start), layout.cell_of(layout.far_goal)
        )
        assert moves * layout.cell_size == CELL_PATH[name] == layout.cell_path_length
        assert layout.geodesic_length == pytest.approx(GEODESIC[name], abs=0.01)
        lengths.append(layout.geodesic_length)
    assert lengths == sorted(lengths) and len(set(lengths)) == 4
    # Hand-computed: U goes round (10, 5) and (10, 10).
    assert LAYOUTS["U"].geodesic_length == pytest.approx(2 * math.sqrt(7.5**2 + 2.5**2) + 5.0)


def test_fine_grid_bfs_brackets_geodesic() -> None:
    """8-connected BFS on a 0.5-unit grid of wall-free points: a real path, so >= geodesic."""
    res = 0.5
    for name, layout in LAYOUTS.items():
        nx, ny = round(layout.width / res), round(layout.height / res)
        xs = (np.arange(nx) + 0.5) * res
        ys = (np.arange(ny) + 0.5) * res
        free = np.array([[layout.is_free((x, y)) for x in xs] for y in ys])  # [y, x]
        start = (int(layout.start[1] / res), int(layout.start[0] / res))
        goal = (int(layout.far_goal[1] / res), int(layout.far_goal[0] / res))
        dist = {start: 0.0}
        queue = deque([start])  # BFS by hops; fine since we only need an upper bound
        while queue:
            cur = queue.popleft()
            for dy in (-1, 0, 1):
                for dx in (-1, 0, 1):
                    n = (cur[0] + dy, cur[1] + dx)
                    if (
                        (dx or dy)
                        and 0 <= n[0] < ny
                        and 0 <= n[1] < nx
                        and free[n]
                        and (free[cur[0], n[1]] and free[n[0], cur[1]])
                        and n not in dist
                    ):
                        dist[n] = dist[cur] + res * math.hypot(dx, dy)
                        queue.append(n)
        assert goal in dist, name
        assert layout.geodesic_length <= dist[goal] + 1e-9 <= CELL_PATH[name] * 1.2


@pytest.mark.parametrize("name", sorted(LAYOUTS))
def test_start_and_far_goal_free_and_uniform_goals_free(name: str) -> None:
    layout = LAYOUTS[name]
    assert layout.is_free(layout.start) and layout.is_free(layout.far_goal)
    env = PointMazeEnv(layout=name)
    far_env = PointMazeEnv(layout=name, goal_mode="far")
    obs, _ = far_env.reset(seed=0)
    np.testing.assert_array_equal(obs["desired_goal"], np.array(layout.far_goal, np.float32))
    env.reset(seed=0)
    for _ in range(200):
        obs, _ = env.reset()
        assert layout.is_free(obs["desired_goal"]) and env.is_clear(obs["observation"])
        assert np.all(np.abs(obs["observation"] - np.array(layout.start)) <= 0.5 + 1e-6)

    genv = GridMazeEnv(layout=name)
    assert genv.shortest_path_steps() == GRID_STEPS[name]
    np.testing.assert_array_equal(genv.start_cell, [2, 2])
    np.testing.assert_array_equal(genv.far_goal_cell, np.floor(layout.far_goal))
    genv.reset(seed=0)
    for _ in range(200):
        obs, _ = genv.reset()
        gx, gy = obs["desired_goal"].astype(int)
        assert not genv.walls[gy, gx]
        np.testing.assert_array_equal(obs["desired_goal"], np.round(obs["desired_goal"]))
    assert list(GRID_STEPS.values()) == sorted(GRID_STEPS.values())


# ---------------------------------------------------------------------- grid dynamics
GRID_EXPECTED = {
    "E": (1, 0), "NE": (1, 1), "N": (0, 1), "NW": (-1, 1), "W": (-1, 0),
    "SW": (-1, -1), "S": (0, -1), "SE": (1, -1), "stay": (0, 0),
}  # fmt: skip


@pytest.mark.parametrize("action", range(9))
def test_grid_actions_move_as_documented(action: int) -> None:
    env = GridMazeEnv("U")
    env.reset(seed=0, options={"start": (12, 2), "goal": (0, 0)})
    obs, *_ = env.step(action)
    expected = np.array([12, 2]) + np.array(GRID_EXPECTED[ACTION_NAMES[action]])
    np.testing.assert_array_equal(obs["observation"], expected.astype(np.float32))
    np.testing.assert_array_equal(env.position, expected)


@pytest.mark.parametrize(
    ("start", "name", "expected"),
    [
        ((5, 4), "N", (5, 4)),  # into the wall block (y = 5)
        ((5, 4), "NE", (5, 4)),
        ((5, 4), "E", (6, 4)),
        ((10, 7), "W", (10, 7)),  # into its right side (x = 9)
        ((10, 7), "N", (10, 8)),
        ((10, 5), "SW", (10, 5)),  # (9, 4) is free but (9, 5) is a wall: no corner cutting
        ((9, 10), "SE", (9, 10)),  # (10, 9) is free but (9, 9) is a wall
        ((10, 10), "SW", (10, 10)),  # target (9, 9) is a wall
        ((0, 0), "W", (0, 0)),  # the border
        ((0, 0), "SW", (0, 0)),
        ((14, 14), "NE", (14, 14)),
        ((10, 4), "stay", (10, 4)),
    ],
)
def test_grid_walls_block(start: tuple[int, int], name: str, expected: tuple[int, int]) -> None:
    env = GridMazeEnv("U")
    env.reset(seed=0, options={"start": start, "goal": (14, 0)})
    env.step(ACTION_NAMES.index(name))
    np.testing.assert_array_equal(env.position, expected)


def test_grid_random_walk_stays_free() -> None:
    env = GridMazeEnv("M")
    env.reset(seed=3)
    env.action_space.seed(3)
    for _ in range(500):
        obs, *_ = env.step(env.action_space.sample())
        x, y = obs["observation"].astype(int)
        assert not env.walls[y, x]


# ---------------------------------------------------------------------- rendering
def _is_red(px: np.ndarray) -> bool:
    return bool(px[0] > 180 and px[1] < 90 and px[2] < 90)


def _is_blue(px: np.ndarray) -> bool:
    return bool(px[2] > 180 and px[0] < 90)


def _is_dark(px: np.ndarray) -> bool:
    return bool(np.all(px < 80))


@pytest.mark.parametrize("env_cls", [PointMazeEnv, GridMazeEnv])
def test_render_rgb_array(env_cls: type) -> None:
    env = env_cls("U", render_mode="rgb_array")
    if env_cls is PointMazeEnv:
        env.reset(seed=0, options={"start": (12.5, 2.5), "goal": (2.5, 12.5)})
    else:
        env.reset(seed=0, options={"start": (12, 2), "goal": (2, 12)})
    img = env.render()
    assert isinstance(img, np.ndarray) and img.dtype == np.uint8
    assert img.shape == (180, 180, 3)  # 15 units x 12 px, row 0 at the top

    def pixel(x: float, y: float) -> np.ndarray:
        return img[int(180 - y * 12), int(x * 12)]

    assert _is_red(pixel(2.5, 12.5))  # the goal
    assert _is_blue(pixel(12.5, 2.5))  # the agent
    assert _is_dark(pixel(5.0, 7.5))  # inside the wall block
    assert np.all(pixel(12.5, 12.5) == 255)  # free space is white
    assert _is_dark(img[90:110, 10:110]).__bool__()  # a whole wall patch
    red = (img[..., 0] > 180) & (img[..., 1] < 90)
    ys, xs = np.nonzero(red)
    assert 20 <= xs.mean() <= 40 and 20 <= ys.mean() <= 40  # red only around the goal


def test_render_without_mode_returns_none() -> None:
    env = PointMazeEnv()
    env.reset(seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert env.render() is None
