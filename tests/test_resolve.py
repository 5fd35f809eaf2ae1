"""One resolution path: the Python API and the CLI build the same run from the same settings."""

from __future__ import annotations

import csv
from pathlib import Path

import gymnasium as gym
import pytest
import yaml

from cli_helpers import gsrl_here
from gsrl.agent import make_agent
from gsrl.config import ConfigError, GSRLConfig, TrainConfig, build_config, load_yaml, user_config
from gsrl.envs.presets import make_env, robotics_available
from gsrl.envs.recipes import BASE, FAMILIES, RECIPE_KEYS
from gsrl.resolve import is_resolved, resolve_config, unset_keys
from gsrl.train import train

TINY = {"steps": 600, "learning_starts": 200, "gradient_steps": 2, "batch_size": 16,
        "net_arch": (16, 16), "eval_freq": 300, "eval_episodes": 2, "eval_envs": 2,
        "threads": 1, "progress_bar": False, "checkpoint_every": 0, "map_episodes": ()}


def _sets(settings: dict) -> list[str]:
    return [f"{k}={','.join(map(str, v)) if isinstance(v, tuple) else v}"
            for k, v in settings.items()]


def test_a_variant_set_in_python_resolves_as_on_the_command_line() -> None:
    """``TrainConfig(gsrl=GSRLConfig(variant="paper"))`` is the paper's algorithm, as
    ``--set gsrl.variant=paper`` is: every beyond-the-paper key at its paper value."""
    api = resolve_config(TrainConfig(gsrl=GSRLConfig(variant="paper")))
    cli = build_config(None, ["gsrl.variant=paper"])
    assert api == cli
    assert (api.gsrl.certainty, api.gsrl.depth, api.gsrl.waypoint_hops) == ("degree", 0.0, 0)
    # a key given explicitly beats the variant's
    mixed = resolve_config(TrainConfig(gsrl=GSRLConfig(variant="paper", certainty="good_turing")))
    assert mixed.gsrl.certainty == "good_turing" and mixed.gsrl.depth == 0.0


@pytest.mark.parametrize("env_id", ["PointMaze-U-Far", "GridMaze-U"])
def test_api_and_cli_resolve_to_the_same_config(env_id: str) -> None:
    settings = {"env": env_id, "algo": "gsrl", "seed": 3, **TINY}
    cli = build_config(None, _sets(settings))
    api = resolve_config(TrainConfig(**settings))
    agent = make_agent(env_id, TrainConfig(**{k: v for k, v in settings.items() if k != "env"}))
    assert cli == api == agent.config
    assert is_resolved(cli) and unset_keys(TrainConfig()) and not unset_keys(cli)
    assert resolve_config(cli) == cli   # resolving twice changes nothing


def _progress(run_dir: Path) -> list[dict[str, str]]:
    with (run_dir / "progress.csv").open() as f:
        return [{k: v for k, v in row.items() if not k.startswith("time/")}
                for row in csv.DictReader(f)]


@pytest.mark.parametrize("env_id", ["PointMaze-U", "GridMaze-U"])
def test_api_and_cli_train_the_identical_run(env_id: str, tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    """``gsrl train`` and :func:`gsrl.train.train` on a dataclass give the same config.yaml and
    the same progress.csv, row for row (wall-clock columns aside)."""
    settings = {"env": env_id, "algo": "gsrl", "seed": 1, **TINY}
    p = gsrl_here(capsys, "train", "--run-dir", str(tmp_path / "cli"),
                  *[a for s in _sets(settings) for a in ("--set", s)])
    assert p.returncode == 0, p.stderr
    train(TrainConfig(**settings), tmp_path / "api", echo=False)
    recorded = [load_yaml(tmp_path / d / "config.yaml") for d in ("cli", "api")]
    assert recorded[0] == recorded[1]
    rows = [_progress(tmp_path / d) for d in ("cli", "api")]
    assert len(rows[0]) >= 2 and rows[0] == rows[1]


def test_config_yaml_records_what_ran(tmp_path: Path) -> None:
    """No key is left empty or at a 0-means-the-env's value in a run's config.yaml."""
    train(TrainConfig(env="PointMaze-U", algo="her", **TINY), tmp_path / "run", echo=False)
    text = (tmp_path / "run" / "config.yaml").read_text()
    data = yaml.safe_load(text)
    assert data["train_episode_steps"] == 200 and data["eval_episode_steps"] == 500
    assert data["backbone"] == "ddpg" and data["normalize"] is False
    assert data["gsrl"]["certainty"] == "good_turing" and data["gsrl"]["n_groups"] == 3
    assert data["goal_low"] == [0.0, 0.0] and data["goal_high"] == [15.0, 15.0]
    assert is_resolved(user_config(tmp_path / "run" / "config.yaml"))


def test_recipe_keys_are_overridden_one_by_one() -> None:
    config = build_config(None, ["env=PointMaze-U", "learning_rate=0.002"])
    assert config.learning_rate == 0.002
    assert config.gradient_steps == 50 and config.batch_size == 256   # the rest: the recipe's
    assert set(RECIPE_KEYS) == {*BASE, "train_episode_steps", "eval_episode_steps"}


def test_an_old_config_yaml_with_zero_episode_steps_resolves(tmp_path: Path) -> None:
    """Run directories written before configurations were resolved say 0 for "the preset's"."""
    old = tmp_path / "config.yaml"
    old.write_text("env: PointMaze-U-Far\ntrain_episode_steps: 0\neval_episode_steps: 0\n"
                   "normalize: null\n")
    config = build_config(old)
    assert (config.train_episode_steps, config.eval_episode_steps) == (200, 500)
    assert config.normalize is False


@pytest.mark.skipif(not robotics_available(), reason="needs the mujoco extra")
def test_fetchpush_with_nothing_else_is_the_recipe_measured_to_learn() -> None:
    """``gsrl train --env FetchPush`` runs the settings under which HER and GSRL learned it
    (docs/results/fetchpush_her_recipe_500k, with its 500k budget); the paper's F.3 settings
    stay available as ``recipe=paper``."""
    config = build_config(None, ["env=FetchPush"])
    assert (config.train_episode_steps, config.eval_episode_steps) == (50, 50)
    assert (config.gradient_steps, config.batch_size, config.learning_rate) == (10, 512, 1e-3)
    assert (config.tau, config.target_update, config.random_action_prob) == (0.0125, "phase", 0.3)
    assert (config.steps, config.eval_freq, config.checkpoint_every) == (500_000, 25_000, 50_000)
    assert (config.normalize, config.target_clip, config.action_l2) == (True, True, 1.0)
    paper = build_config(None, ["env=FetchPush", "recipe=paper"])
    assert (paper.train_episode_steps, paper.gradient_steps, paper.learning_rate) == (200, 50,
                                                                                       5e-4)
    # the obstacle task: 100-step episodes (the way around the wall is longer), the same
    # updates per env step
    obstacle = build_config(None, ["env=FetchPush-Obstacle"])
    assert (obstacle.train_episode_steps, obstacle.eval_episode_steps) == (100, 100)
    assert obstacle.gradient_steps / obstacle.train_episode_steps == \
        config.gradient_steps / config.train_episode_steps
    assert (obstacle.batch_size, obstacle.learning_rate, obstacle.steps) == (512, 1e-3, 500_000)


@pytest.mark.skipif(not robotics_available(), reason="needs the mujoco extra")
def test_antmaze_runs_the_anchors_schedule_with_absorbing_flips() -> None:
    """``gsrl train --env AntMaze-U-Far`` runs the anchors' update schedule (one update of 128
    per env step, Adam 2e-4, gamma 0.99), their reward radius, absorbing terminal states
    (the env ends an episode where the ant turns upside down) and behaviour goals judged within
    0.5; the mazes keep the env's radii and SB3's terminal value; without absorbing terminal
    states the AntMaze agent is refused."""

    config = build_config(None, ["env=AntMaze-U-Far"])
    assert (config.gradient_steps, config.batch_size, config.learning_rate) == (-1, 128, 2e-4)
    assert (config.gamma, config.tau, config.action_l2) == (0.99, 0.0033, 0.0)
    assert (config.reward_radius, config.behaviour_radius, config.absorbing_terminals) == (
        0.1, 0.5, True)
    assert (config.steps, config.eval_freq, config.checkpoint_every) == (1_000_000, 50_000,
                                                                         50_000)
    paper = build_config(None, ["env=AntMaze-U", "recipe=paper"])
    assert (paper.gradient_steps, paper.learning_rate, paper.absorbing_terminals) == (50, 5e-4,
                                                                                      True)
    maze = build_config(None, ["env=PointMaze-U"])
    assert (maze.reward_radius, maze.behaviour_radius, maze.absorbing_terminals) == (0.0, 0.0,
                                                                                     False)
    for env_id in ("AntMaze-U", "AntMaze-U-Far", "AntMaze-U-Obstacle"):
        assert make_env(env_id).unwrapped.end_upside_down == "terminate"
        assert make_env(env_id, evaluation=True).unwrapped.end_upside_down == "terminate"
    with pytest.raises(ConfigError, match="needs absorbing_terminals=true"):
        make_agent("AntMaze-U-Far", TrainConfig(algo="her", absorbing_terminals=False))


def test_antmaze_plans_at_test_time_with_its_own_planner_and_trains_as_the_method() -> None:
    """The ant family sets the default GSRL's test-time planner (waypoints 3 hops apart along
    the route kept off the wall, each passed within 1.0, no patience) and leaves the training
    waypoints the method's; a user's key and the paper's method win over it; on the mazes the
    test-time planner takes the training waypoints' keys; other algorithms' configurations keep
    the method's values, since they do not plan with them."""
    ant = build_config(None, ["env=AntMaze-U"]).gsrl
    assert (ant.eval_waypoint_hops, ant.eval_route_clearance, ant.eval_route_clearance_radius,
            ant.eval_waypoint_reach, ant.eval_waypoint_patience) == (3, 4.0, 3, 1.0, 0)
    assert (ant.waypoint_hops, ant.route_clearance, ant.route_clearance_radius,
            ant.waypoint_reach) == (8, 0.0, 1, 0.0)               # training: the method's
    assert build_config(None, ["env=AntMaze-U", "recipe=paper"]).gsrl == ant
    assert build_config(None, ["env=AntMaze-U", "gsrl.eval_waypoint_hops=6"]
                        ).gsrl.eval_waypoint_hops == 6
    paper = build_config(None, ["env=AntMaze-U", "gsrl.method=paper"]).gsrl
    assert (paper.eval_waypoints, paper.eval_waypoint_patience, paper.eval_waypoint_hops) == (
        False, 0, 0)
    her = build_config(None, ["env=AntMaze-U", "algo=her"]).gsrl   # HER does not plan
    assert (her.eval_waypoint_hops, her.eval_route_clearance, her.eval_waypoint_patience) == (
        8, 0.0, 25)
    maze = build_config(None, ["env=PointMaze-U-Far", "gsrl.waypoint_hops=4",
                               "gsrl.waypoint_reach=0.5"]).gsrl
    assert (maze.eval_waypoint_hops, maze.eval_route_clearance, maze.eval_route_clearance_radius,
            maze.eval_waypoint_reach, maze.eval_waypoint_patience) == (4, 0.0, 1, 0.5, 25)
    assert "gsrl.eval_waypoint_hops" in unset_keys(TrainConfig())
    assert not unset_keys(build_config(None, ["env=AntMaze-U"]))


def test_a_run_recorded_without_the_test_time_planners_keys_plans_as_it_ran(
        tmp_path: Path) -> None:
    """An AntMaze run's config.yaml with only the training waypoints' keys (and one without
    route_clearance at all): `gsrl eval` plans with those, not with the ant family's planner."""
    from gsrl.config import EVAL_PLANNER_KEYS
    from gsrl.evaluate import load_run_config

    recorded = build_config(None, ["env=AntMaze-U"]).to_dict()
    for key in EVAL_PLANNER_KEYS:
        del recorded["gsrl"][key]
    recorded["gsrl"]["waypoint_reach"] = 0.5
    recorded["gsrl"]["eval_waypoint_patience"] = 25   # what the method then recorded
    del recorded["gsrl"]["route_clearance"]
    (tmp_path / "config.yaml").write_text(yaml.safe_dump(recorded))
    g = resolve_config(load_run_config(tmp_path)).gsrl
    assert (g.eval_waypoint_hops, g.eval_route_clearance, g.eval_route_clearance_radius,
            g.eval_waypoint_reach, g.eval_waypoint_patience) == (8, 0.0, 1, 0.5, 25)


def test_a_resume_continues_a_run_recorded_without_the_planners_keys_as_it_ran(
        tmp_path: Path) -> None:
    """`gsrl train --resume` of such a run plans with its training keys; `gsrl compare` finds
    that today's plan for it differs (and stops rather than resume it with the ant planner), but
    not for HER, which never plans, nor for a maze run, whose planner follows its training keys."""
    from gsrl.config import EVAL_PLANNER_KEYS
    from gsrl.experiments.sweep import config_differences

    def old_record(env: str, algo: str) -> dict:
        recorded = build_config(None, [f"env={env}", f"algo={algo}"]).to_dict()
        for key in EVAL_PLANNER_KEYS:
            del recorded["gsrl"][key]
        return recorded

    ant = old_record("AntMaze-U", "gsrl")
    (tmp_path / "config.yaml").write_text(yaml.safe_dump(ant))
    resumed = build_config(tmp_path / "config.yaml", [], record=True).gsrl
    assert (resumed.eval_waypoint_hops, resumed.eval_route_clearance,
            resumed.eval_waypoint_reach) == (8, 0.0, 0.0)
    today = build_config(tmp_path / "config.yaml", []).gsrl        # read as a user's file
    assert (today.eval_waypoint_hops, today.eval_route_clearance) == (3, 4.0)
    assert ant["gsrl"] == old_record("AntMaze-U", "gsrl")["gsrl"]   # the record is not changed

    plan = build_config(None, ["env=AntMaze-U", "algo=gsrl"]).to_dict()
    assert config_differences(ant, plan) == [
        "gsrl.eval_route_clearance: 0.0 -> 4.0", "gsrl.eval_route_clearance_radius: 1 -> 3",
        "gsrl.eval_waypoint_hops: 8 -> 3", "gsrl.eval_waypoint_reach: 0.0 -> 1.0"]
    her_plan = build_config(None, ["env=AntMaze-U", "algo=her"]).to_dict()
    assert config_differences(old_record("AntMaze-U", "her"), her_plan) == []
    maze_plan = build_config(None, ["env=PointMaze-U-Far", "algo=gsrl"]).to_dict()
    assert config_differences(old_record("PointMaze-U-Far", "gsrl"), maze_plan) == []


@pytest.mark.skipif(not robotics_available(), reason="needs the mujoco extra")
def test_the_obstacle_recipes_episodes_fit_the_way_around_the_wall() -> None:
    """The scripted pusher that knows the way needs more than FetchPush's 50 steps on the
    obstacle task in most episodes, and is done by the recipe's 100 in most of those it solves."""
    from gsrl.envs.robotics.fetch_push import ScriptedPusher

    steps = build_config(None, ["env=FetchPush-Obstacle"]).train_episode_steps
    env, pusher = make_env("FetchPush-Obstacle"), ScriptedPusher(wall=True)
    first = []
    for seed in range(10):
        obs, _ = env.reset(seed=seed)
        pusher.reset(obs)
        for t in range(1, 201):
            obs, _, _, _, info = env.step(pusher(obs))
            if info["is_success"]:
                first.append(t)
                break
    assert len(first) >= 5
    assert sum(t > 50 for t in first) >= len(first) // 2 - 1
    assert sum(t <= steps for t in first) >= len(first) - 1


@pytest.mark.skipif(not robotics_available(), reason="needs the mujoco extra")
def test_make_agent_refuses_an_env_object_without_the_recipes_episode_length() -> None:
    from gsrl.config import ConfigError

    with pytest.raises(ConfigError, match="FetchPush trains 50-step episodes"):
        make_agent(lambda: make_env("FetchPush"), TrainConfig(algo="her"))


def test_an_env_gsrl_has_no_preset_for_takes_the_generic_recipe() -> None:
    """An env object of a user's own id: its own episode length and bounds, the generic recipe
    (the paper's updates with the HER benchmark's backbone)."""
    env = gym.make("PointMaze", max_episode_steps=123)   # the family id: no preset of its own
    agent = make_agent(env, TrainConfig(algo="her", **{**TINY, "map_episodes": ()}))
    config = agent.config
    assert (config.train_episode_steps, config.eval_episode_steps) == (123, 123)
    assert config.normalize is True and config.gradient_steps == 2   # set keys win
    assert FAMILIES["generic"].default == BASE
