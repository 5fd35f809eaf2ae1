"""Tiny end-to-end runs of every baseline on the continuous (DDPG) and the discrete (DQN) maze,
through the same code path as `gsrl train`, plus `gsrl eval` of a MAP run with its planner."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from gsrl.baselines.cher import CHERReplayBuffer
from gsrl.baselines.map import POOL_ATTRIBUTE, PlannerWrapper
from gsrl.config import ConfigError, build_config
from gsrl.evaluate import evaluate_run
from gsrl.train import build_agent, make_eval_env, train

TINY = ["steps=800", "learning_starts=400", "gradient_steps=2", "batch_size=16",
        "eval_freq=800", "eval_episodes=1", "net_arch=16,16", "progress_bar=false",
        "buffer_size=5000"]
SMALL = {
    "cher": [],
    "mega": ["mega.kde_samples=500"],
    "map": ["map.n_landmarks=10", "map.initial_samples=50", "map.saved_pool=200"],
    "goalgan": ["goalgan.generator_layers=16,16", "goalgan.discriminator_layers=16,16",
                "goalgan.outer_iters=1", "goalgan.discriminator_iters=5",
                "goalgan.generator_iters=1", "goalgan.new_goals=2", "goalgan.old_goals=1",
                "goalgan.attempts=1"],
}
LOGGED = {"cher": None, "mega": "goal/cutoff", "map": None, "goalgan": "goal/from_replay"}


def _rows(run_dir: Path) -> list[dict[str, str]]:
    with open(run_dir / "progress.csv", newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.parametrize("env_id", ["PointMaze-U", "GridMaze-U"])
@pytest.mark.parametrize("algo", ["cher", "mega", "map", "goalgan"])
def test_every_baseline_runs_on_both_action_kinds(algo: str, env_id: str,
                                                  tmp_path: Path) -> None:
    config = build_config(None, [*TINY, f"env={env_id}", f"algo={algo}", *SMALL[algo]])
    result = train(config, tmp_path / "run", echo=False)
    assert result.summary["total_timesteps"] == 800
    assert result.summary["algo"] == algo
    assert (result.run_dir / "model.zip").is_file()
    rows = _rows(result.run_dir)
    assert any(r.get("eval/success_rate", "") != "" for r in rows)
    key = LOGGED[algo]
    if key is not None:
        assert any(r.get(key, "") != "" for r in rows), f"{key} never logged"
    assert isinstance(result.model.replay_buffer, CHERReplayBuffer) == (algo == "cher")
    if algo == "cher":
        assert result.model.replay_buffer.batches_sampled > 0
    if algo == "map":
        pool = getattr(result.model, POOL_ATTRIBUTE)
        assert 0 < len(pool["achieved_goal"]) <= 200


def test_map_evaluates_with_the_planner_and_eval_reloads_it(tmp_path: Path) -> None:
    config = build_config(None, [*TINY, "env=PointMaze-U", "algo=map", *SMALL["map"]])
    agent = build_agent(config)
    assert agent.eval_wrapper is not None
    eval_env = make_eval_env(config, agent)
    wrapper = eval_env.envs[0].env
    assert isinstance(wrapper, PlannerWrapper)
    agent.model.learn(400)  # two random episodes in the buffer

    def far_everywhere(obs: np.ndarray, ag: np.ndarray, goals: np.ndarray) -> np.ndarray:
        return -np.linalg.norm(goals - ag, axis=1)  # -1 per unit: "steps" ~ distance

    wrapper.planner.value_fn = far_everywhere  # a critic that makes every target far
    obs = eval_env.reset()
    assert wrapper.planner.plans == 1 and wrapper.planner.landmarks is not None
    target = wrapper.target
    assert target is not None and np.allclose(target, [2.5, 12.5])
    assert not np.allclose(obs["desired_goal"][0], target)  # the agent sees a landmark

    result = train(config, tmp_path / "map", echo=False)
    res = evaluate_run(result.run_dir, episodes=1)
    assert 0.0 <= res.success_rate <= 1.0 and res.episodes == 1
    # without the saved pool the planner cannot run at `gsrl eval`
    no_planner = build_config(None, [*TINY, "env=PointMaze-U", "algo=map", *SMALL["map"],
                                     "map.eval_planner=false"])
    assert build_agent(no_planner).eval_wrapper is None


def test_map_can_plan_during_training(tmp_path: Path) -> None:
    config = build_config(None, [*TINY, "env=PointMaze-U", "algo=map", *SMALL["map"],
                                 "map.train_planner=true", "map.replan_every=5"])
    agent = build_agent(config)
    assert isinstance(agent.env.envs[0].env.env, PlannerWrapper)   # Monitor > EpisodeEndHook >
    result = train(config, tmp_path / "run", echo=False)
    assert result.summary["total_timesteps"] == 800


@pytest.mark.parametrize(("sets", "message"), [
    (["cher.proximity=goal"], "cher.proximity='goal' is not allowed"),
    (["cher.candidate_factor=0.5"], "cher.candidate_factor=0.5 is out of range"),
    (["goalgan.r_min=0.8", "goalgan.r_max=0.2"], "goalgan.r_min=0.8 must be <="),
    (["goalgan.generator_layers=0"], "goalgan.generator_layers=[0]"),
    (["map.n_landmarks=600"], "map.n_landmarks=600 must be <= map.initial_samples=500"),
    (["mega.bandwidth=0"], "mega.bandwidth=0.0 is out of range"),
    (["mega.cutoff_low=0.8"], "mega.cutoff_low=0.8 must be < mega.cutoff_high=0.7"),
    (["algo=hgg"], "algo='hgg' is not allowed; choose one of: her, gsrl, cher, goalgan"),
])
def test_bad_baseline_settings_are_one_line_errors(sets: list[str], message: str) -> None:
    with pytest.raises(ConfigError) as info:
        build_config(None, sets)
    assert message in str(info.value) and "\n" not in str(info.value)
