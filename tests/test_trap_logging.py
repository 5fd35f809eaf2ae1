"""What makes the dead-end trap visible: per-episode discovery, when the
behaviour goal was reached, where the goal lay on the map, and the last goals on the map."""

from __future__ import annotations

import csv
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from gsrl.config import TrainConfig
from gsrl.core.discretiser import UniformDiscretiser
from gsrl.core.graph import TransitionGraph
from gsrl.envs.presets import make_env
from gsrl.plotting import load_map, plot_map
from gsrl.proposers.base import GoalProposer
from gsrl.proposers.graph_feed import GraphFeed
from gsrl.sb3.wrappers import BehaviourGoalWrapper
from gsrl.train import train


def _obs(x: float, y: float) -> dict[str, np.ndarray]:
    p = np.array([x, y], dtype=np.float32)
    return {"observation": p, "achieved_goal": p, "desired_goal": np.array([2.5, 12.5])}


def _feed() -> GraphFeed:
    # unit cells over [0, 4]^2: cell id = 4 * ix + iy (row-major in x) -- see the discretiser
    return GraphFeed(UniformDiscretiser([0, 0], [4, 4], 4), TransitionGraph(
        "continuous", max_degree=9), discrete_actions=False, recent=3)


def test_new_nodes_per_episode_by_hand() -> None:
    feed = _feed()
    feed.start_episode(_obs(0.5, 0.5))                 # episode 1: cell (0,0)
    for x in (1.5, 2.5, 2.5):                          # (1,0), (2,0), (2,0) again
        feed.step(None, _obs(x, 0.5))
    feed.start_episode(_obs(0.5, 0.5))                 # episode 2 starts: ep 1 found 3 cells
    assert feed.stats()["graph/new_nodes"] == 3
    for x, y in ((1.5, 0.5), (1.5, 1.5)):              # (1,0) known, (1,1) new
        feed.step(None, _obs(x, y))
    feed.start_episode(_obs(3.5, 3.5))                 # a new start cell counts for episode 3
    assert feed.stats()["graph/new_nodes"] == 1
    feed.step(None, _obs(3.5, 3.5))
    feed.start_episode(_obs(0.5, 0.5))
    assert feed.stats()["graph/new_nodes"] == 1        # (3,3), its start, only


def test_goal_report_by_hand() -> None:
    """A chain (0,0) -> (1,0) -> (2,0) -> (2,1): the goal at the chain's end is s_last and on
    the boundary; hops to the target's cell along out-edges; NaN when unreachable."""
    feed = _feed()
    feed.start_episode(_obs(0.5, 0.5))
    for x, y in ((1.5, 0.5), (2.5, 0.5), (2.5, 1.5)):
        feed.step(None, _obs(x, y))
    feed.start_episode(_obs(0.5, 0.5))                 # s_last = (2,1)
    report = feed.goal_report(np.array([2.5, 1.5]), np.array([2.5, 1.5]))
    assert report == {"goal/is_s_last": 1.0, "goal/on_boundary": 1.0,
                      "goal/graph_distance_to_target": 0.0}
    report = feed.goal_report(np.array([0.5, 0.5]), np.array([2.6, 1.4]))
    assert report["goal/is_s_last"] == 0.0
    assert report["goal/graph_distance_to_target"] == 3.0
    # backwards along the chain: no out-edge path; an unknown goal cell: not on the map
    assert np.isnan(feed.goal_report(np.array([2.5, 1.5]), np.array([0.5, 0.5]))[
        "goal/graph_distance_to_target"])
    unknown = feed.goal_report(np.array([3.5, 3.5]), np.array([0.5, 0.5]))
    assert unknown["goal/on_boundary"] == 0.0 and np.isnan(
        unknown["goal/graph_distance_to_target"])
    # the last three goals are remembered, oldest first
    np.testing.assert_array_equal(np.array(feed.recent_goals),
                                  [[0.5, 0.5], [2.5, 1.5], [3.5, 3.5]])


class FixedGoal(GoalProposer):
    def __init__(self, goal: np.ndarray) -> None:
        super().__init__()
        self.goal = goal

    def choose(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        return self.goal


def _walk(wrapper: BehaviourGoalWrapper, action: tuple[float, float]) -> dict:
    """Step ``wrapper`` with a fixed ``action`` to the episode's end; its last info."""
    info: dict = {}
    done = False
    while not done:
        _o, _r, terminated, truncated, info = wrapper.step(np.array(action, np.float32))
        done = terminated or truncated
    return info


def test_wrapper_reports_the_first_step_the_behaviour_goal_was_reached() -> None:
    env = make_env("PointMaze-U")
    wrapper = BehaviourGoalWrapper(env, FixedGoal(np.array([5.5, 2.3], np.float32)))
    wrapper.reset(seed=0)   # start (2.64, 2.27); steps of +1 in x: 1.86, 0.86 away at step 2
    info = _walk(wrapper, (1.0, 0.0))
    assert info["behaviour_goal_reached_at"] == 2
    wrapper = BehaviourGoalWrapper(env, FixedGoal(np.array([2.5, 12.5], np.float32)))
    wrapper.reset(seed=0)
    info = _walk(wrapper, (0.0, 0.0))
    assert info["behaviour_goal_reached_at"] == -1
    assert info["target_reached_at"] == -1


def test_wrapper_reports_the_first_step_the_real_target_was_reached() -> None:
    """A behaviour goal elsewhere; the env's own target is passed at step 2 and left: the
    last step's ``target_success`` is 0, ``target_reached_at`` is 2."""
    env = make_env("PointMaze-U")
    wrapper = BehaviourGoalWrapper(env, FixedGoal(np.array([12.5, 2.5], np.float32)))
    wrapper.reset(seed=0)   # start (2.64, 2.27); steps of +1 in x: 1.46, 0.46, 0.54, 1.54 away
    env.unwrapped._goal = np.array([5.1, 2.3])   # type: ignore[attr-defined]  # the target
    info = _walk(wrapper, (1.0, 0.0))
    assert info["target_success"] == 0.0
    assert info["target_reached_at"] == 2


@pytest.mark.parametrize("algo", ["gsrl", "her"])
def test_a_run_logs_the_trap_keys_and_the_map_holds_recent_goals(tmp_path: Path,
                                                                  algo: str) -> None:
    config = TrainConfig(env="PointMaze-U-Far", algo=algo, steps=2400, batch_size=32,
                         buffer_size=20_000,
                         net_arch=(32, 32), gradient_steps=2, learning_starts=400,
                         eval_freq=2400, eval_episodes=1, progress_bar=False, threads=1,
                         map_episodes=(10,))
    train(config, tmp_path / "run", echo=False)
    with (tmp_path / "run" / "progress.csv").open() as f:
        rows = list(csv.DictReader(f))
    keys = ("graph/new_nodes", "goal/reached_any", "goal/is_s_last", "goal/on_boundary")
    for key in keys:
        values = [float(r[key]) for r in rows if r.get(key)]
        assert values, key
        assert all(v >= 0 for v in values)
    if algo == "her":   # the env's own far goal: never s_last; straight-line distance 0
        assert all(float(r["goal/is_s_last"]) == 0 for r in rows if r.get("goal/is_s_last"))
    snap = load_map(tmp_path / "run" / "maps" / "episode_00010.npz")
    assert snap["recent_goals"].shape == (11, 2)   # episodes 1..11, at most 20
    np.testing.assert_allclose(snap["recent_goals"][-1], snap["behaviour_goal"])
    assert plot_map(tmp_path / "run" / "maps" / "episode_00010.npz").is_file()


def test_the_route_to_a_mapped_target_by_hand() -> None:
    feed = _feed()
    feed.start_episode(_obs(0.5, 0.5))
    for x, y in ((1.5, 0.5), (2.5, 0.5), (2.5, 1.5), (2.5, 2.5)):
        feed.step(None, _obs(x, y))
    feed.start_episode(_obs(0.5, 0.5))
    obs, ag = feed.route_to(np.array([2.2, 2.9]))           # the cell of (2.5, 2.5)
    np.testing.assert_allclose(ag, [[0.5, 0.5], [1.5, 0.5], [2.5, 0.5], [2.5, 1.5],
                                    [2.5, 2.5]])
    np.testing.assert_allclose(obs, ag)
    assert feed.route_to(np.array([0.5, 3.5])) is None       # not on the map


class _Logger:
    def __init__(self) -> None:
        self.means: dict[str, list[float]] = {}

    def record_mean(self, key: str, value: float) -> None:
        self.means.setdefault(key, []).append(float(value))

    def record(self, key: str, value: float, exclude: object = None) -> None:
        pass


def test_the_episode_stats_log_the_route_and_the_pursued_target() -> None:
    """At an episode's end: the critic's values along the route to the episode's target
    (here a critic that counts cells to the target: value_rise 1), and the target success of
    episodes whose behaviour goal was the target."""
    from gsrl.sb3.callbacks import EpisodeStatsCallback

    feed = _feed()
    feed.start_episode(_obs(0.5, 0.5))
    for x in (1.5, 2.5, 3.5):
        feed.step(None, _obs(x, 0.5))
    feed.start_episode(_obs(0.5, 0.5))
    seen: list[np.ndarray] = []

    def values(o: np.ndarray, ag: np.ndarray, g: np.ndarray) -> np.ndarray:
        seen.append(g)
        return -np.abs(g - ag).sum(axis=1)

    cb = EpisodeStatsCallback(feed, values=values, gamma=0.5)
    logger = _Logger()
    cb.model = SimpleNamespace(logger=logger)   # type: ignore[assignment]  # what SB3 reads
    target = np.array([3.5, 0.5])
    done = {"target_goal": target, "pursued_target": True, "target_success": 1.0,
            "target_reached_at": 7}
    other = {"target_goal": target, "pursued_target": False, "target_success": 0.0,
             "target_reached_at": 3}                       # reached at step 3, then left
    passed = {"target_goal": target, "pursued_target": True, "target_success": 0.0,
              "target_reached_at": 12}
    missed = {"target_goal": target, "pursued_target": True, "target_success": 0.0,
              "target_reached_at": -1}
    cb.locals = {"dones": np.array([True, True, False]), "infos": [done, other, passed]}
    cb._on_step()
    cb.locals = {"dones": np.array([True, True]), "infos": [passed, missed]}
    cb._on_step()
    assert logger.means["rollout/pursued_target_success"] == [1.0, 0.0, 0.0]
    assert logger.means["rollout/pursued_target_reached_any"] == [1.0, 1.0, 0.0]
    assert logger.means["rollout/target_reached_any"] == [1.0, 1.0, 1.0, 0.0]
    logger.means = {key: v[:2] for key, v in logger.means.items()}   # the first call's
    assert logger.means["rollout/target_success"] == [1.0, 0.0]
    assert logger.means["route/hops"] == [3.0, 3.0]
    assert logger.means["route/value_rise"] == [1.0, 1.0]
    assert logger.means["route/value_start"] == [-3.0, -3.0]
    np.testing.assert_allclose(seen[0], np.repeat(target[None], 4, axis=0))


def test_the_episode_stats_log_what_the_critic_was_trained_on_by_hand() -> None:
    """``replay/``: of the last update phase's goals (two batches, 8 goals), 3 lie in the
    target's cell 13 = (3, 1) and 5 on the map's route 0 -> 4 -> 8 -> 12 -> 13 to it."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    from gsrl.sb3.callbacks import EpisodeStatsCallback
    from gsrl.sb3.her_buffer import GoalHerReplayBuffer

    feed = _feed()
    feed.start_episode(_obs(0.5, 0.5))
    for x, y in ((1.5, 0.5), (2.5, 0.5), (3.5, 0.5), (3.5, 1.5)):
        feed.step(None, _obs(x, y))
    feed.start_episode(_obs(0.5, 0.5))
    assert feed.route_cells(np.array([3.5, 1.5])) == [0, 4, 8, 12, 13]
    env = DummyVecEnv([lambda: make_env("PointMaze-U")])
    buffer = GoalHerReplayBuffer(100, env.observation_space, env.action_space, env)
    cb = EpisodeStatsCallback(feed)
    logger = _Logger()
    cb.model = SimpleNamespace(logger=logger, replay_buffer=buffer)  # type: ignore[assignment]
    end = {"target_goal": np.array([3.5, 1.5]), "target_reached_at": -1}
    cb.locals = {"dones": np.array([True]), "infos": [end]}
    cb._on_step()                                   # no update phase yet: nothing
    assert not any(k.startswith("replay/") for k in logger.means)
    goals = np.array([[3.2, 1.1], [3.9, 1.9], [3.5, 1.5],    # cell 13, the target's
                      [0.2, 0.7], [2.5, 0.5],                # cells 0 and 8, on the route
                      [0.5, 3.5], [1.5, 1.5], [2.5, 2.5]],   # cells 3, 5, 10
                     dtype=np.float32)
    buffer.record_batch_goals(goals[:5])
    buffer.record_batch_goals(goals[5:])
    cb._on_step()
    unmapped = {"target_goal": np.array([0.5, 3.5]), "target_reached_at": -1}   # cell 3
    cb.locals = {"dones": np.array([True]), "infos": [unmapped]}
    cb._on_step()
    assert logger.means["replay/target_goal_share"] == [3 / 8, 1 / 8]
    assert logger.means["replay/route_goal_share"] == [5 / 8]   # no route to cell 3


def test_a_far_goal_run_logs_its_replay_shares(tmp_path: Path) -> None:
    """The same keys from a tiny far-goal run (values of the other keys: the same-seed and
    resume tests, and tests/test_gsrl_paper_variant.py's recording)."""
    config = TrainConfig(env="PointMaze-U-Far", algo="gsrl", steps=1200, batch_size=32,
                         buffer_size=20_000, net_arch=(32, 32), gradient_steps=2,
                         learning_starts=200, eval_freq=1200, eval_episodes=1,
                         progress_bar=False, threads=1)
    train(config, tmp_path / "run", echo=False)
    with (tmp_path / "run" / "progress.csv").open() as f:
        rows = list(csv.DictReader(f))
    target = [float(r["replay/target_goal_share"]) for r in rows
              if r.get("replay/target_goal_share")]
    assert target and all(0.0 <= v <= 1.0 for v in target)
    for r in rows:
        if r.get("replay/route_goal_share"):
            assert float(r["replay/target_goal_share"]) <= float(r["replay/route_goal_share"]) \
                <= 1.0


def test_target_relabel_puts_the_real_target_into_the_replay(tmp_path: Path) -> None:
    """The same tiny run with ``target_relabel=0.5``: half of HER's relabelled goals (0.8 of a
    batch) are the far target, so its cell's share of the replayed goals is at least ~0.4 in
    every update phase, far above the run without it."""
    shares = {}
    for share in (0.0, 0.5):
        config = TrainConfig(env="PointMaze-U-Far", algo="gsrl", steps=1200, batch_size=32,
                             buffer_size=20_000, net_arch=(32, 32), gradient_steps=2,
                             learning_starts=200, eval_freq=1200, eval_episodes=1,
                             progress_bar=False, threads=1, target_relabel=share)
        train(config, tmp_path / f"run{share}", echo=False)
        with (tmp_path / f"run{share}" / "progress.csv").open() as f:
            shares[share] = [float(r["replay/target_goal_share"]) for r in csv.DictReader(f)
                             if r.get("replay/target_goal_share")]
    assert shares[0.5] and min(shares[0.5]) >= 0.25
    assert np.mean(shares[0.5]) >= 0.3 > np.mean(shares[0.0]) + 0.15


def test_the_wrapper_names_the_episodes_own_target_at_every_step() -> None:
    env = make_env("PointMaze-U-Far")

    class Elsewhere(GoalProposer):
        def choose(self, observation: dict[str, np.ndarray]) -> np.ndarray:
            return np.array([1.0, 1.0], np.float32)

    wrapper = BehaviourGoalWrapper(env, Elsewhere())
    obs, _ = wrapper.reset(seed=0)
    target = env.unwrapped._goal.copy()
    assert not np.allclose(obs["desired_goal"], target)
    for _ in range(3):
        info = wrapper.step(np.zeros(2, np.float32))[4]
        np.testing.assert_array_equal(info["target_goal"], target)
