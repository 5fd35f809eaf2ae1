"""Tests of gsrl.envs presets, registration and make_env."""

from __future__ import annotations

import importlib
import warnings

import gymnasium as gym
import numpy as np
import pytest

import gsrl.envs
from gsrl.envs import LAYOUTS, PRESETS, EnvPreset, GridMazeEnv, PointMazeEnv, get_preset, make_env
from gsrl.envs.presets import ROBOTICS_PRESETS, robotics_available

EXPECTED_IDS = {
    f"{family}-{name}{suffix}"
    for family in ("PointMaze", "GridMaze")
    for name in ("U", "S", "M", "L")
    for suffix in ("", "-Far")
}
# the MuJoCo tasks (tests/test_robotics_envs.py), registered only with the mujoco extra
ROBOTICS_GYM_IDS = {p.gym_id for p in ROBOTICS_PRESETS.values()} if robotics_available() else set()
# the families, for gym.make("PointMaze", maze_map=...) (your own maze)
FAMILY_IDS = {"PointMaze", "GridMaze"}


def _gsrl_registered_ids() -> set[str]:
    return {
        env_id
        for env_id, spec in gym.registry.items()
        if isinstance(spec.entry_point, str) and spec.entry_point.startswith("gsrl.")
    }


def test_registered_ids_are_exactly_the_presets() -> None:
    assert set(PRESETS) == EXPECTED_IDS
    assert _gsrl_registered_ids() == EXPECTED_IDS | ROBOTICS_GYM_IDS | FAMILY_IDS
    for env_id, preset in PRESETS.items():
        assert isinstance(preset, EnvPreset) and preset.env_id == env_id
        spec = gym.spec(env_id)
        assert spec.max_episode_steps == preset.train_episode_steps == 200
        assert preset.eval_episode_steps == 500
        assert preset.description and "\n" not in preset.description
        assert get_preset(env_id) is preset


def test_registration_is_idempotent() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        importlib.reload(gsrl.envs)
        gsrl.envs.register_envs()
    assert _gsrl_registered_ids() == EXPECTED_IDS | ROBOTICS_GYM_IDS | FAMILY_IDS


@pytest.mark.parametrize("env_id", sorted(EXPECTED_IDS))
def test_train_and_eval_envs(env_id: str) -> None:
    preset = get_preset(env_id)
    layout = LAYOUTS[env_id.split("-")[1]]
    far_goal = np.floor(layout.far_goal) if preset.discrete_actions else np.array(layout.far_goal)

    train = make_env(env_id)
    assert train.spec is not None and train.spec.max_episode_steps == 200
    assert train.unwrapped.goal_mode == ("far" if env_id.endswith("-Far") else "uniform")

    evaluation = make_env(env_id, evaluation=True, seed=0)
    assert evaluation.spec is not None and evaluation.spec.max_episode_steps == 500
    assert evaluation.unwrapped.goal_mode == "far"
    obs, _ = evaluation.reset()
    np.testing.assert_array_equal(obs["desired_goal"], far_goal.astype(np.float32))
    expected_cls = GridMazeEnv if preset.discrete_actions else PointMazeEnv
    assert isinstance(evaluation.unwrapped, expected_cls)
    assert preset.max_step == 1.0


@pytest.mark.parametrize(("env_id", "limit"), [("PointMaze-U", 200), ("GridMaze-U", 500)])
def test_episodes_are_truncated_at_the_limit(env_id: str, limit: int) -> None:
    env = make_env(env_id, evaluation=limit == 500, seed=0)
    env.reset(seed=0)
    for t in range(1, limit + 1):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        assert terminated is False
        assert truncated is (t == limit)


def test_goal_bounds_match_the_envs() -> None:
    for env_id, preset in PRESETS.items():
        low, high = gym.make(env_id).unwrapped.bounds
        if preset.exact_cells:  # one discretiser bin per grid cell, centred on the cell
            assert preset.discrete_actions
            np.testing.assert_array_equal(preset.goal_low, low - 0.5)
            np.testing.assert_array_equal(preset.goal_high, high + 0.5)
            layout = LAYOUTS[env_id.split("-")[1]]
            width = np.array(preset.goal_high) - np.array(preset.goal_low)
            np.testing.assert_array_equal(width, [layout.width, layout.height])
        else:
            assert not preset.discrete_actions
            np.testing.assert_array_equal(preset.goal_low, low)
            np.testing.assert_array_equal(preset.goal_high, high)


def test_make_env_kwargs_and_seed() -> None:
    env = make_env("PointMaze-U", evaluation=True, goal_mode="uniform", max_episode_steps=7)
    assert env.unwrapped.goal_mode == "uniform" and env.spec.max_episode_steps == 7
    a, b = make_env("PointMaze-U", seed=3), make_env("PointMaze-U", seed=3)
    oa, _ = a.reset()
    ob, _ = b.reset()
    for key in oa:
        np.testing.assert_array_equal(oa[key], ob[key])
    np.testing.assert_array_equal(a.action_space.sample(), b.action_space.sample())
    img = make_env("GridMaze-S", render_mode="rgb_array", seed=0).render()
    assert img.shape == (15 * 12, 25 * 12, 3)


def test_unknown_id_raises_key_error_listing_ids() -> None:
    with pytest.raises(KeyError) as excinfo:
        get_preset("PointMaze-XXL")
    message = str(excinfo.value)
    assert "PointMaze-XXL" in message
    for env_id in EXPECTED_IDS:
        assert env_id in message
    with pytest.raises(KeyError, match="known ids"):
        make_env("NoSuchEnv-v0")
