"""The MuJoCo tasks (gsrl.envs.robotics): AntMaze-U (+Far, +Obstacle), FetchPush (+Obstacle) and
any Gymnasium-Robotics GoalEnv id. Skipped without the mujoco extra, unless
GSRL_REQUIRE_MUJOCO is set (CI), where a missing extra fails."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering, before MuJoCo is imported
if os.environ.get("GSRL_REQUIRE_MUJOCO"):
    import gymnasium_robotics  # noqa: F401
    import mujoco  # noqa: F401
else:
    pytest.importorskip("mujoco")
    pytest.importorskip("gymnasium_robotics")

import gymnasium as gym
import numpy as np
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env
from typer.testing import CliRunner

import gsrl.envs  # noqa: F401  (registers the ids)
from gsrl.cli import app
from gsrl.config import ConfigError, build_config
from gsrl.envs.presets import ROBOTICS_PRESETS, get_preset, make_env
from gsrl.envs.robotics.ant_maze import (
    FAR_GOAL,
    INTERIOR,
    OBSTACLE,
    OFFSET,
    AntMazeUEnv,
)
from gsrl.envs.robotics.fetch_push import (
    GRIPPER_XY,
    OBJECT_HALF_SIZE,
    FetchPushObstacleEnv,
    ScriptedPusher,
)
from gsrl.envs.robotics.generic import GoalEnvAdapter, family_goal_bounds
from gsrl.proposers.base import GoalProposer
from gsrl.resolve import resolve_config
from gsrl.sb3.buffers import RelatedHerReplayBuffer
from gsrl.sb3.wrappers import BehaviourGoalWrapper, goal_success
from gsrl.train import train

IDS = sorted(ROBOTICS_PRESETS)
ANT_IDS = [i for i in IDS if i.startswith("AntMaze")]
FETCH_IDS = [i for i in IDS if i.startswith("FetchPush")]
# the libraries' observation spaces are unbounded; Gymnasium's checker warns about that
UNBOUNDED = ("maximum value is infinity", "minimum value is -infinity")


def other_warnings(record: list[warnings.WarningMessage]) -> list[str]:
    return [str(w.message) for w in record if not any(u in str(w.message) for u in UNBOUNDED)]


def rollout(env: gym.Env, seed: int, steps: int) -> list[tuple]:
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    out = []
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        out.append((obs, reward, terminated, truncated, info))
    return out


# ---------------------------------------------------------------------- registration, API
def test_ids_are_registered_and_listed() -> None:
    listed = CliRunner().invoke(app, ["envs"])
    assert listed.exit_code == 0
    ids = {line.split()[0] for line in listed.output.splitlines() if line[:1].strip()}
    assert set(IDS) <= ids and "PointMaze-U" in ids
    assert set(IDS) == {"AntMaze-U", "AntMaze-U-Far", "AntMaze-U-Obstacle", "FetchPush",
                        "FetchPush-Obstacle"}
    for env_id in IDS:
        preset = get_preset(env_id)
        assert gym.spec(preset.gym_id).max_episode_steps == 200 == preset.train_episode_steps
        assert preset.eval_episode_steps == 500
        assert get_preset(preset.gym_id) is preset  # the Gymnasium id works too
        assert make_env(env_id, evaluation=True).spec.max_episode_steps == 500


@pytest.mark.parametrize("env_id", IDS)
def test_check_env_is_clean(env_id: str) -> None:
    env = gym.make(get_preset(env_id).gym_id)
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        # the render check would try render_mode="human" (needs a display); see the render test
        gym_check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped, warn=True)
    assert other_warnings(record) == []
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_reward_is_compute_reward_and_success_is_reported(env_id: str) -> None:
    env = make_env(env_id)
    base = env.unwrapped
    obs, info = env.reset(seed=1)
    assert info["is_success"] == base.compute_success(obs["achieved_goal"], obs["desired_goal"])
    steps = rollout(env, seed=1, steps=60)
    ags = np.array([s[0]["achieved_goal"] for s in steps])
    goals = np.array([s[0]["desired_goal"] for s in steps])
    for obs, reward, terminated, _truncated, info in steps:
        assert isinstance(reward, float) and terminated is False
        assert reward == base.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
        assert info["is_success"] == base.compute_success(obs["achieved_goal"],
                                                           obs["desired_goal"])
        assert info["is_success"] == 1.0 + reward  # sparse -1/0 rewards
    # vectorised (HER relabels in batches): the same as row by row, for other goals too
    others = goals[::-1]
    batch = base.compute_reward(ags, others, [{}] * len(ags))
    np.testing.assert_array_equal(batch, [base.compute_reward(a, g, {}) for a, g in
                                          zip(ags, others, strict=True)])
    np.testing.assert_array_equal(base.compute_success(ags, others), 1.0 + batch)
    # success at the threshold: just inside and just outside
    radius = base.distance_threshold
    ag, step = ags[0], np.eye(len(ags[0]))[0] * radius
    assert base.compute_success(ag, ag + 0.99 * step) == 1.0
    assert base.compute_success(ag, ag + 1.01 * step) == 0.0


@pytest.mark.parametrize("env_id", IDS)
def test_seeded_determinism(env_id: str) -> None:
    a = rollout(make_env(env_id), seed=7, steps=30)
    b = rollout(make_env(env_id), seed=7, steps=30)
    c = rollout(make_env(env_id), seed=8, steps=30)
    for (oa, ra, *_), (ob, rb, *_) in zip(a, b, strict=True):
        for key in oa:
            np.testing.assert_array_equal(oa[key], ob[key])
        assert ra == rb
    assert not np.array_equal(a[-1][0]["observation"], c[-1][0]["observation"])


@pytest.mark.parametrize("env_id", IDS)
def test_rgb_array_rendering(env_id: str) -> None:
    env = make_env(env_id, render_mode="rgb_array", width=96, height=96, seed=0)
    env.reset(seed=0)
    first = env.render()
    for _ in range(10):
        env.step(env.action_space.sample())
    later = env.render()
    env.close()
    assert first.shape == (96, 96, 3) and first.dtype == np.uint8
    assert first.std() > 5  # an image, not a blank frame
    assert not np.array_equal(first, later)  # the scene moved


def test_the_wall_is_drawn() -> None:
    brown = []
    for env_id in FETCH_IDS:
        env = make_env(env_id, render_mode="rgb_array", width=128, height=128)
        env.reset(seed=0)
        img = env.render().astype(int)
        env.close()
        r, g, b = img[..., 0], img[..., 1], img[..., 2]
        brown.append(int(((r > g + 20) & (g > b + 20)).sum()))  # the wall's colour
    assert brown[0] == 0 and brown[1] > 20


# ---------------------------------------------------------------------- AntMaze: the paper frame
def test_antmaze_frame_walls_and_goals() -> None:
    env = make_env("AntMaze-U", seed=0)
    base = env.unwrapped
    assert isinstance(base, AntMazeUEnv) and base.distance_threshold == 2.5
    obs, _ = env.reset(seed=0)
    # achieved goal = the library's torso position + (4, 4)
    np.testing.assert_allclose(obs["achieved_goal"], base.data.qpos[:2] + OFFSET)
    # the walls, read back from the MuJoCo model, in the paper frame
    model = base.model
    blocks = [g for g in range(model.ngeom) if model.geom(g).name.startswith("block_")]
    rects = sorted((round(float(model.geom_pos[g][0] - model.geom_size[g][0] + OFFSET[0]), 6),
                    round(float(model.geom_pos[g][1] - model.geom_size[g][1] + OFFSET[1]), 6),
                    round(float(model.geom_pos[g][0] + model.geom_size[g][0] + OFFSET[0]), 6),
                    round(float(model.geom_pos[g][1] + model.geom_size[g][1] + OFFSET[1]), 6))
                   for g in blocks)
    assert rects == sorted(base.wall_rectangles())
    assert (-2.0, 2.0, 2.0, 6.0) in rects and (2.0, 2.0, 6.0, 6.0) in rects  # the U's inner wall
    free_cells = [(x, y) for x in (0, 4, 8) for y in (0, 4, 8) if (x, y) not in ((0, 4), (4, 4))]
    assert all(base.is_free(c) for c in free_cells) and not base.is_free((2.0, 4.0))
    assert get_preset("AntMaze-U").goal_low == INTERIOR[:2]
    assert get_preset("AntMaze-U").goal_high == INTERIOR[2:]
    # training: uniform goals and starts over the free interior, reaching both arms of the U
    goals, starts = [], []
    for _ in range(300):
        o, _ = env.reset()
        goals.append(o["desired_goal"])
        starts.append(o["achieved_goal"])
    goals, starts = np.array(goals), np.array(starts)
    assert all(base.is_free(g) for g in goals)
    assert all(base.is_free(s, clearance=0.9) for s in starts)  # legs clear of the walls
    for points in (goals, starts):
        assert (points[:, 1] < 2).mean() > 0.2 and (points[:, 1] > 6).mean() > 0.2
        assert (points[:, 0] > 6).mean() > 0.3  # the connecting corridor too
    # evaluation and the -Far twin: from (0, 0) to the far goal (0, 8)
    for env_id, evaluation in (("AntMaze-U", True), ("AntMaze-U-Far", False)):
        e = make_env(env_id, evaluation=evaluation, seed=3)
        for _ in range(5):
            o, _ = e.reset()
            np.testing.assert_array_equal(o["desired_goal"], FAR_GOAL)
            assert np.abs(o["achieved_goal"]).max() <= 0.5 + 1e-9
    with pytest.raises(ValueError, match="free space"):
        env.reset(options={"goal": (2.0, 4.0)})  # inside the wall


def test_antmaze_obstacle_layout() -> None:
    env = make_env("AntMaze-U-Obstacle", seed=0)
    base = env.unwrapped
    model = base.model
    g = model.geom("obstacle").id
    np.testing.assert_allclose(model.geom_pos[g][:2] + OFFSET, [8.0, 4.0])
    np.testing.assert_allclose(model.geom_size[g], [0.5, 0.5, 1.0])
    assert model.geom_bodyid[g] == 0  # a world geom: no joint, it cannot move
    assert not base.is_free((8.0, 4.0)) and base.is_free((6.7, 4.0)) and base.is_free((9.3, 4.0))
    assert OBSTACLE in base.wall_rectangles()
    x0, y0, x1, y1 = OBSTACLE
    for _ in range(300):
        o, _ = env.reset()
        for p, margin in ((o["desired_goal"], 0.0), (o["achieved_goal"], 0.9)):
            assert not (x0 - margin < p[0] < x1 + margin and y0 - margin < p[1] < y1 + margin)
    with pytest.raises(ValueError, match="free space"):
        env.reset(options={"start": (8.0, 4.0)})


def _push_ant(env_id: str, force: float = 10.0, steps: int = 100, x: float = 8.0) -> np.ndarray:
    """Push the ant's torso up the connecting corridor (at ``x``) with a constant force."""
    env = make_env(env_id)
    obs, _ = env.reset(seed=0, options={"start": (x, 1.0), "goal": (8.0, 8.0)})
    base = env.unwrapped
    base.data.xfrc_applied[base.model.body("torso").id, 1] = force
    track = []
    for _ in range(steps):
        obs, *_ = env.step(np.zeros(8))
        track.append(obs["achieved_goal"].copy())
    return np.array(track)


def test_the_obstacle_stops_the_ant() -> None:
    free, blocked = _push_ant("AntMaze-U"), _push_ant("AntMaze-U-Obstacle")
    assert free[:, 1].max() > OBSTACLE[3] + 1.0  # without the block the push crosses y = 4.5
    assert blocked[:, 1].max() < OBSTACLE[1] - 0.25  # the torso (radius 0.25) stops before it
    assert np.abs(blocked[-20:, 1] - blocked[-1, 1]).max() < 0.05  # and stays stopped
    # the way round it: pushed up the middle of either 1.5-wide gap, the ant gets past it;
    # 0.25 off the middle its legs catch the block
    for middle in (OBSTACLE[0] - 0.75, OBSTACLE[2] + 0.75):
        assert _push_ant("AntMaze-U-Obstacle", steps=150, x=middle)[:, 1].max() > OBSTACLE[3] + 1.0
        assert _push_ant("AntMaze-U-Obstacle", steps=150, x=middle + 0.25 * np.sign(
            8.0 - middle))[:, 1].max() < OBSTACLE[1]


# ---------------------------------------------------------------------- FetchPush
def test_fetch_presets_match_the_generic_fetch_rule() -> None:
    for env_id in FETCH_IDS:
        preset = get_preset(env_id)
        env = make_env(env_id, seed=0)
        low, high, bins = family_goal_bounds(env.unwrapped)
        np.testing.assert_allclose(preset.goal_low, low, atol=2e-4)
        np.testing.assert_allclose(preset.goal_high, high, atol=2e-4)
        assert preset.bins == bins == (0, 0, 2)
        np.testing.assert_allclose(env.unwrapped.initial_gripper_xpos[:2], GRIPPER_XY, atol=2e-4)
        # the resting cube sits in the middle of the first height bin
        z = env.reset()[0]["achieved_goal"][2]
        assert abs(z - (preset.goal_low[2] + 0.01)) < 1e-3
    generic = get_preset("FetchPush-v4")
    np.testing.assert_allclose(generic.goal_low, get_preset("FetchPush").goal_low, atol=2e-4)
    assert generic.train_episode_steps == 50 and generic.generic


def test_fetch_obstacle_regions_never_overlap_the_wall() -> None:
    env = make_env("FetchPush-Obstacle", seed=0)
    base = env.unwrapped
    assert isinstance(base, FetchPushObstacleEnv)
    model, data = base.model, base.data
    g = model.geom("obstacle0").id
    assert model.geom_bodyid[g] == 0  # a world geom, no joint
    centre, half = data.geom_xpos[g], model.geom_size[g]
    assert abs(centre[2] - half[2] - 0.4) < 1e-9  # standing on the table top
    reach = half[:2] + OBJECT_HALF_SIZE
    sides = []
    for _ in range(200):
        obs, _ = env.reset()
        cube, goal = obs["achieved_goal"], obs["desired_goal"]
        for p in (cube, goal):  # a cube at p keeps 5 mm off the wall
            assert np.any(np.abs(p[:2] - centre[:2]) > reach + 0.005)
        assert cube[1] < centre[1] < goal[1]  # the wall lies between them
        assert abs(goal[2] - base.height_offset) < 1e-12  # goals on the table
        assert np.linalg.norm(cube[:2] - np.array(GRIPPER_XY)) >= 0.1
        sides.append(goal[0] > centre[0])
        # nothing touches the wall at the start (gripper and cube are clear of it)
        assert not any(g in (data.contact[i].geom1, data.contact[i].geom2)
                       for i in range(data.ncon))
    assert 0.3 < np.mean(sides) < 0.7


def _push_straight(env_id: str) -> float:
    """Push the cube from behind the wall straight at it; the cube's largest y."""
    gx, gy = GRIPPER_XY
    env = make_env(env_id)
    obs, _ = env.reset(seed=0, options={"object": (gx, gy - 0.13), "goal": (gx, gy + 0.12,
                                                                              0.42489)})
    pusher = ScriptedPusher(wall=False)
    pusher.reset(obs)
    ys = []
    for _ in range(150):
        obs, *_ = env.step(pusher(obs))
        ys.append(obs["achieved_goal"][1])
    return max(ys) - gy


def test_the_wall_stops_the_cube() -> None:
    assert _push_straight("FetchPush") > 0.1  # no wall: the cube reaches the goal side
    wall_near_face = -0.06 - 0.015  # WALL_CENTRE and WALL_HALF_SIZE, relative to the gripper
    assert _push_straight("FetchPush-Obstacle") < wall_near_face - OBJECT_HALF_SIZE + 0.003


@pytest.mark.parametrize(("env_id", "at_least"), [("FetchPush", 9), ("FetchPush-Obstacle", 5)])
def test_a_scripted_pusher_solves_episodes(env_id: str, at_least: int) -> None:
    env = make_env(env_id)
    pusher = ScriptedPusher(wall=env_id.endswith("Obstacle"))
    solved = 0
    for seed in range(10):
        obs, _ = env.reset(seed=seed)
        pusher.reset(obs)
        for _ in range(200):
            obs, _, _, _, info = env.step(pusher(obs))
        solved += int(info["is_success"])  # judged at the last step, as evaluations are
    assert solved >= at_least


# ---------------------------------------------------------------------- wrapper with library envs
class FixedGoal(GoalProposer):
    def __init__(self, goal: np.ndarray) -> None:
        super().__init__()
        self.goal = np.asarray(goal, dtype=np.float64)

    def propose(self, obs):
        return self.goal.copy()


def test_behaviour_goal_episodes_on_an_episodic_library_maze() -> None:
    # PointMaze_UMaze-v3 with continuing_task=False terminates when *its* goal is reached
    env = make_env("PointMaze_UMaze-v3", continuing_task=False)
    assert isinstance(env, GoalEnvAdapter)
    _, info = env.reset(seed=0)
    assert info["is_success"] == 0.0 and "success" in info
    wrapped = BehaviourGoalWrapper(env, FixedGoal(np.array([10.0, 10.0])))
    obs, _ = wrapped.reset(seed=0)
    base = env.unwrapped
    base.goal = obs["achieved_goal"].copy()  # move the real target onto the point
    obs, reward, terminated, _, info = wrapped.step(np.zeros(2))
    assert info["target_success"] == 1.0  # read from the maze's info["success"]
    assert terminated is False and info["is_success"] == 0.0 and reward == 0.0
    # the behaviour goal reached: the episode ends as the env would end it for its own goal
    wrapped.behaviour_goal = obs["achieved_goal"].copy()
    _, reward, terminated, _, info = wrapped.step(np.zeros(2))
    assert terminated is True and info["is_success"] == 1.0 and reward == 1.0  # 0/1 rewards
    assert goal_success(env, np.zeros(2), np.array([0.3, 0.3]), {}) == 1.0  # radius 0.45
    assert goal_success(env, np.zeros(2), np.array([0.4, 0.4]), {}) == 0.0


def test_behaviour_goal_on_fetchpush_is_judged_by_its_threshold() -> None:
    env = make_env("FetchPush")
    obs, _ = env.reset(seed=0)
    ag, dx = obs["achieved_goal"], np.array([1.0, 0.0, 0.0])
    assert goal_success(env, ag, ag + 0.049 * dx, {}) == 1.0
    assert goal_success(env, ag, ag + 0.051 * dx, {}) == 0.0
    wrapped = BehaviourGoalWrapper(env, FixedGoal(ag + 0.02 * dx))
    obs, _ = wrapped.reset(seed=0)
    obs, reward, _, _, info = wrapped.step(np.zeros(4))  # the cube does not move
    assert reward == 0.0 and info["is_success"] == 1.0 and info["target_success"] == 0.0


# ---------------------------------------------------------------------- any Gymnasium-Robotics id
def test_generic_ids_get_inferred_presets() -> None:
    reach = get_preset("FetchReach-v4")
    env = make_env("FetchReach-v4", seed=0)
    centre = env.unwrapped.initial_gripper_xpos
    np.testing.assert_allclose(reach.goal_low, centre - 0.2)
    np.testing.assert_allclose(reach.goal_high, centre + 0.2)
    assert reach.train_episode_steps == reach.eval_episode_steps == 50 and reach.bins == ()
    maze = get_preset("PointMaze_UMaze-v3")
    assert maze.goal_low == (-1.5, -1.5) and maze.goal_high == (1.5, 1.5)
    hand = get_preset("HandReach-v3")
    assert hand.goal_low == () and hand.goal_dim == 15
    with pytest.raises(KeyError, match="not a goal-conditioned env"):
        get_preset("CartPole-v1")
    with pytest.raises(KeyError, match="known ids"):
        get_preset("NoSuchEnv-v0")


def test_unknown_goal_bounds_need_the_config() -> None:
    with pytest.raises(ConfigError, match="cannot infer the goal-space bounds of HandReach-v3"):
        resolve_config(build_config(None, ["env=HandReach-v3", "algo=gsrl"]))
    with pytest.raises(ConfigError, match="15"):
        resolve_config(build_config(None, ["env=HandReach-v3", "goal_low=0,0",
                                                 "goal_high=1,1"]))
    ok = resolve_config(build_config(None, ["env=HandReach-v3",
                                                  "goal_low=" + ",".join(["-1"] * 15),
                                                  "goal_high=" + ",".join(["1"] * 15)]))
    assert len(ok.goal_low) == 15
    her = build_config(None, ["env=HandReach-v3", "algo=her", "graph_stats=false"])
    assert resolve_config(her).goal_low == ()  # HER without a graph needs no bounds
    with pytest.raises(ConfigError, match="goal_low"):
        build_config(None, ["goal_low=0,0", "goal_high=1"])
    with pytest.raises(ConfigError, match="must be <"):
        build_config(None, ["goal_low=0,2", "goal_high=1,1"])


def test_cli_one_line_error_when_bounds_cannot_be_inferred(tmp_path: Path) -> None:
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    p = subprocess.run([sys.executable, "-m", "gsrl.cli", "train", "--env", "HandReach-v3",
                        "--run-dir", str(tmp_path / "r")], capture_output=True, text=True,
                       timeout=300, env=env)
    assert p.returncode == 2
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("gsrl: error: gsrl cannot infer"), p.stderr
    assert not (tmp_path / "r").exists()


# ---------------------------------------------------------------------- tiny training runs
TINY = ["steps=400", "learning_starts=200", "gradient_steps=2", "batch_size=16",
        "eval_freq=400", "eval_episodes=1", "net_arch=16,16", "progress_bar=false",
        "threads=1", "gsrl.selector_steps=1", "map_episodes=1",
        "buffer_size=20000"]


def _rows(run_dir: Path) -> list[dict[str, str]]:
    with open(run_dir / "progress.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def _values(rows: list[dict[str, str]], key: str) -> list[float]:
    return [float(r[key]) for r in rows if r.get(key, "") != ""]


@pytest.mark.parametrize("algo", ["her", "gsrl"])
@pytest.mark.parametrize("env_id", IDS)
def test_tiny_training_run(env_id: str, algo: str, tmp_path: Path) -> None:
    config = build_config(None, [*TINY, f"env={env_id}", f"algo={algo}"])
    result = train(config, tmp_path / "run", echo=False)
    assert result.summary["total_timesteps"] == 400
    rows = _rows(result.run_dir)
    assert _values(rows, "eval/success_rate") in ([0.0], [1.0])
    nodes = _values(rows, "graph/nodes")
    assert nodes and nodes[-1] > 1  # the (passive, for HER) graph saw the achieved goals
    feed = result.model.replay_buffer.feed if algo == "gsrl" else None
    if algo == "gsrl":
        assert isinstance(result.model.replay_buffer, RelatedHerReplayBuffer)
        assert _values(rows, "goal/group")  # GSRL chose goals through its groups
        phi, graph = feed.discretiser, feed.graph
        fetch = env_id.startswith("FetchPush")
        np.testing.assert_array_equal(phi.bins, [20, 20, 2] if fetch else [20, 20])
        assert graph.max_degree == (50 if fetch else 9)  # the presets' |A| (max_step, K)
        assert (result.run_dir / "maps" / "episode_00001.npz").is_file()
        distances = _values(rows, "goal/distance_to_target")
        assert distances and all(0 <= d < (0.6 if fetch else 17.0) for d in distances)


def test_cli_trains_on_a_gymnasium_robotics_id(tmp_path: Path) -> None:
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    run_dir = tmp_path / "reach"
    sets = ["buffer_size=20000", "learning_starts=150", "gradient_steps=2", "batch_size=16",
            "eval_freq=300",
            "eval_episodes=1", "net_arch=16,16", "threads=1"]
    p = subprocess.run([sys.executable, "-m", "gsrl.cli", "train", "--env", "FetchReach-v4",
                        "--algo", "gsrl", "--steps", "300", "--run-dir", str(run_dir),
                        "--no-progress", *[a for s in sets for a in ("--set", s)]],
                       capture_output=True, text=True, timeout=600, env=env)
    assert p.returncode == 0, p.stderr
    rows = _rows(run_dir)
    assert _values(rows, "graph/nodes")[-1] > 1
    assert _values(rows, "eval/success_rate")  # FetchReach reports is_success


@pytest.mark.parametrize("env_id", ["FetchPush", "AntMaze-U"])
def test_resumed_robotic_run_matches_the_uninterrupted_one(env_id: str, tmp_path: Path) -> None:
    """Checkpoints hold what a MuJoCo task needs too (numpy-scalar successes, the task's RNG):
    a run resumed from its first checkpoint logs exactly what the uninterrupted one did."""
    from gsrl.sb3.checkpoint import list_checkpoints
    from resume_helpers import crash_after_first_checkpoint, logged_rows

    sets = [*TINY, f"env={env_id}", "algo=gsrl", "steps=800", "eval_freq=400",
            "checkpoint_every=300", "checkpoint_keep=3", "train_episode_steps=200"]
    full = train(build_config(None, sets), tmp_path / "full", echo=False).run_dir
    checkpoints = list_checkpoints(full)
    # due at 300, taken at the episode end (200-step episodes, FetchPush's recipe has 50);
    # the final one at 800
    assert [int(p.name.split("_")[1]) for p in checkpoints] == [400, 800]
    crashed = tmp_path / "crashed"
    crash_after_first_checkpoint(full, crashed)
    train(build_config(None, sets), crashed, echo=False, resume=True)
    assert logged_rows(crashed) == logged_rows(full)
    a, b = np.load(full / "evaluations.npz"), np.load(crashed / "evaluations.npz")
    for key in a.files:
        np.testing.assert_allclose(a[key], b[key])


def _upside_down_share(motor_gear: float, episodes: int = 6) -> float:
    """Share of 200-step episodes of uniformly random actions that end with the ant upside
    down (its torso's up axis pointing down: ``1 - 2 (qx^2 + qy^2) < 0``)."""
    from gsrl.envs.presets import make_env

    env = make_env("AntMaze-U-Far", motor_gear=motor_gear)
    rng = np.random.default_rng(0)
    flipped = 0
    for episode in range(episodes):
        obs, _ = env.reset(seed=episode)
        for _ in range(200):
            obs, *_ = env.step(rng.uniform(-1, 1, env.action_space.shape))
        o = obs["observation"]   # [z, qw, qx, qy, qz, ...]
        flipped += int(1 - 2 * (o[2] ** 2 + o[3] ** 2) < 0)
    env.close()
    return flipped / episodes


def test_the_ants_motors_are_maps_and_random_actions_do_not_flip_it() -> None:
    """With Gymnasium's gear (150) random actions turn the ant upside down in most episodes
    (90% of 20 measured), from which it cannot walk; with MAP's torques (the default, 30)
    in none."""
    from gsrl.envs.presets import make_env
    from gsrl.envs.robotics.ant_maze import MOTOR_GEAR

    env = make_env("AntMaze-U-Far")
    assert MOTOR_GEAR == 30.0
    assert np.all(env.unwrapped.ant_env.model.actuator_gear[:, 0] == MOTOR_GEAR)
    env.close()
    assert _upside_down_share(MOTOR_GEAR) == 0.0
    assert _upside_down_share(150.0) >= 0.5
    with pytest.raises(ValueError, match="motor_gear must be > 0"):
        make_env("AntMaze-U-Far", motor_gear=0.0)


def test_an_ant_step_lasts_as_gymnasiums_and_maps_on_request() -> None:
    """One action lasts 0.05 s (FRAME_SKIP = 5 MuJoCo steps of 0.01 s, Gymnasium's); MAP's
    0.1 s with frame_skip=10; render_fps follows the step (videos play at the ant's own pace);
    a step count that is not a positive integer is refused."""
    from gsrl.envs.presets import make_env
    from gsrl.envs.robotics.ant_maze import FRAME_SKIP

    env = make_env("AntMaze-U-Far")
    assert FRAME_SKIP == 5
    assert env.unwrapped.ant_env.dt == pytest.approx(0.05)
    assert env.unwrapped.metadata["render_fps"] == 20
    env.close()
    env = make_env("AntMaze-U-Far", frame_skip=10)
    assert env.unwrapped.ant_env.dt == pytest.approx(0.1)
    assert env.unwrapped.metadata["render_fps"] == 10
    env.close()
    for bad in (0, 2.5):
        with pytest.raises(ValueError, match="frame_skip must be an integer >= 1"):
            make_env("AntMaze-U-Far", frame_skip=bad)


def test_an_upside_down_ant_ends_its_episode_on_request() -> None:
    """torso_up_z by hand; end_upside_down "truncate" / "terminate" end the episode at the step
    that leaves the torso upside down (truncated / terminated, also for a behaviour goal, whose
    termination is re-asked from compute_terminated), upright steps do not; "never" goes on;
    info["upside_down"] reports the orientation either way; a bad mode is refused."""
    from gsrl.envs.presets import make_env
    from gsrl.envs.robotics.ant_maze import torso_up_z
    from gsrl.proposers.base import GoalProposer
    from gsrl.sb3.wrappers import BehaviourGoalWrapper

    assert torso_up_z(np.array([1.0, 0.0, 0.0, 0.0])) == pytest.approx(1.0)     # upright
    assert torso_up_z(np.array([0.0, 1.0, 0.0, 0.0])) == pytest.approx(-1.0)    # 180 deg on x
    half = np.sqrt(0.5)                                                         # 90 deg on y
    assert torso_up_z(np.array([half, 0.0, half, 0.0])) == pytest.approx(0.0)
    assert torso_up_z(np.array([half, 0.0, 0.0, half])) == pytest.approx(1.0)   # yaw only

    class Near(GoalProposer):
        def choose(self, observation):
            return observation["achieved_goal"] + np.array([1.0, 0.0])

    zero = np.zeros(8, dtype=np.float32)
    for mode, behaviour in (("truncate", False), ("terminate", False), ("terminate", True),
                            ("never", False)):
        env = make_env("AntMaze-U-Far", end_upside_down=mode)
        if behaviour:
            env = BehaviourGoalWrapper(env, Near())
        env.reset(seed=0)
        _, _, terminated, truncated, info = env.step(zero)
        assert not terminated and not truncated and info["upside_down"] is False
        ant = env.unwrapped.ant_env
        qpos, qvel = ant.data.qpos.copy(), ant.data.qvel.copy()
        qpos[2], qpos[3:7] = 0.6, [0.0, 1.0, 0.0, 0.0]    # on its back above the floor
        ant.set_state(qpos, qvel * 0)
        _, _, terminated, truncated, info = env.step(zero)
        assert info["upside_down"] is True
        assert (terminated, truncated) == (mode == "terminate", mode == "truncate")
        env.close()
    with pytest.raises(ValueError, match="end_upside_down must be one of"):
        make_env("AntMaze-U-Far", end_upside_down=True)
