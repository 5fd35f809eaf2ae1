"""Evaluate a saved run on its evaluation goal (deterministic actions, success at the last
step), as during training.

The run's final model is loaded without pickle (:mod:`gsrl.final_model`): the agent is rebuilt
from the run's ``config.yaml`` and its policy weights are read from ``model/``. A run that has
only SB3's ``model.zip`` (an older gsrl) is refused unless ``trust_pickle`` is given.

MAP runs (``--algo map``) are evaluated with their landmark planner, as during training
(``map.eval_planner``, default true): the planner's states come from the pool saved with the
final model (the replay buffer itself is not saved).

With ``checkpoint=True`` (``gsrl eval --checkpoint``) the networks and the normaliser's
statistics come from the run's newest checkpoint instead (a run still training, or stopped
before its budget: AntMaze's 1M steps take hours), and GSRL plans on that checkpoint's graph,
as it always does; MAP's planner needs the final model's landmark pool."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3 import HerReplayBuffer
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from gsrl.agent import Agent, map_eval_wrapper
from gsrl.baselines.map import planner_from_config, saved_pool_source
from gsrl.config import ConfigError, TrainConfig, apply_overrides, as_it_ran, load_yaml
from gsrl.envs.presets import get_preset, make_env
from gsrl.final_model import FinalModel, pickle_refused, read_final_model, restore_policy
from gsrl.proposers.base import EnvGoalProposer
from gsrl.proposers.parts import build_parts, parts_eval_wrapper
from gsrl.resolve import resolve_config
from gsrl.sb3.agents import ALGO_CLASSES, value_function
from gsrl.sb3.her_update import sparse_reward_levels
from gsrl.sb3.normalize import (
    GoalVecNormalize,
    find_normaliser,
    load_normaliser_file,
    set_normaliser_state,
)
from gsrl.train import build_agent, episode_length, make_eval_env


@dataclass
class EvalResult:
    """Success rate and mean episode return over ``episodes`` evaluation episodes."""

    success_rate: float
    mean_return: float
    episodes: int


def load_run_config(run_dir: str | Path) -> TrainConfig:
    """Read and validate ``RUN_DIR/config.yaml``, as the run ran (:func:`~gsrl.config.as_it_ran`:
    a run recorded without the test-time planner's own keys plans with its training keys, not
    with its env's recipe of today).

    :raises ConfigError: missing or malformed file
    """
    path = Path(run_dir) / "config.yaml"
    if not path.is_file():
        raise ConfigError(f"{str(run_dir)!r} is not a gsrl run directory (no config.yaml)")
    return apply_overrides(TrainConfig(), as_it_ran(load_yaml(path))).validate()


@dataclass
class LoadedRun:
    """A saved run ready to act: its configuration, its final model and its evaluation env
    (normalised as in training, wrapped by MAP's planner for MAP runs)."""

    config: TrainConfig
    model: Any
    eval_env: VecEnv


def evaluate_run(run_dir: str | Path, episodes: int = 10, seed: int | None = None,
                 plan: bool = True, trust_pickle: bool = False,
                 test_time: Mapping[str, Any] | None = None,
                 checkpoint: bool | str | Path = False) -> EvalResult:
    """Load a run's final model (:func:`load_run`) and evaluate it on the run's evaluation goal.

    :param run_dir: a finished run directory
    :param episodes: evaluation episodes
    :param seed: evaluation env seed (default: the run's evaluation seed)
    :param plan: with the run's test-time planner, if it has one (see :func:`load_run`)
    :param trust_pickle: see :func:`load_run`
    :param test_time: see :func:`load_run`
    :param checkpoint: see :func:`load_run`
    """
    run = load_run(run_dir, episodes=episodes, seed=seed, plan=plan, trust_pickle=trust_pickle,
                   test_time=test_time, checkpoint=checkpoint)
    successes: list[float] = []

    def on_step(locals_: dict, _globals: dict) -> None:
        if locals_["done"]:
            successes.append(float(locals_["info"].get("is_success", 0.0)))

    returns, _lengths = evaluate_policy(run.model, run.eval_env, n_eval_episodes=episodes,
                                        deterministic=True, return_episode_rewards=True,
                                        callback=on_step)
    return EvalResult(float(np.mean(successes)), float(np.mean(returns)), episodes)


TEST_TIME_KEYS = ("gsrl.eval_waypoints", "gsrl.eval_waypoint_patience",
                  "gsrl.eval_waypoint_hops", "gsrl.eval_route_clearance",
                  "gsrl.eval_route_clearance_radius", "gsrl.eval_waypoint_reach",
                  "map.eval_planner", "eval_episode_steps")
"""Config keys ``gsrl eval --set`` may change: what the evaluation plans and how long its
episodes are, nothing the trained networks depend on."""


def with_test_time_keys(config: TrainConfig, overrides: Mapping[str, Any]) -> TrainConfig:
    """``config`` with test-time keys (:data:`TEST_TIME_KEYS`) changed, validated.

    :raises ConfigError: a key that is not a test-time key, or a bad value
    """
    other = sorted(set(overrides) - set(TEST_TIME_KEYS))
    if other:
        raise ConfigError(f"gsrl eval --set changes only the test-time keys "
                          f"({', '.join(TEST_TIME_KEYS)}), not {', '.join(other)}")
    return apply_overrides(config, dict(overrides)).validate()


def load_run(run_dir: str | Path, episodes: int = 1, seed: int | None = None,
             env_kwargs: dict[str, Any] | None = None,
             wrap: Callable[[gym.Env], gym.Env] | None = None, plan: bool = True,
             trust_pickle: bool = False, test_time: Mapping[str, Any] | None = None,
             checkpoint: bool | str | Path = False) -> LoadedRun:
    """Load a run's final model with the evaluation env :func:`evaluate_run` uses: the agent
    rebuilt from ``config.yaml`` with the weights of ``model/``, read without pickle.

    :param run_dir: a finished run directory
    :param episodes: evaluation episodes the caller will play (checked here: >= 1)
    :param seed: evaluation env seed (default: the run's evaluation seed)
    :param env_kwargs: extra env constructor kwargs (``render_mode="rgb_array"``, ...)
    :param wrap: an outermost env wrapper (see :func:`gsrl.train.make_eval_env`)
    :param plan: plan at test time as the run did (MAP's ``map.eval_planner``, GSRL's
        ``gsrl.eval_waypoints``); false = the policy alone on the real target
    :param trust_pickle: for a run without ``model/`` (an older gsrl), load SB3's
        ``model.zip``, which unpickles objects stored in it: that runs any code its author put
        there, so only for runs you trust
    :param test_time: test-time keys to evaluate with instead of the run's
        (:data:`TEST_TIME_KEYS`, e.g. ``{"gsrl.eval_route_clearance": 2}``)
    :param checkpoint: the newest checkpoint's networks and normaliser instead of the final
        model's (a run that has not finished); a checkpoint directory of the run (one of
        :func:`run_checkpoints`): that checkpoint's, and GSRL plans on its graph
    :raises ConfigError: not a run directory, no model (or only ``model.zip`` without
        ``trust_pickle``), a torn ``model/``, a missing or unfitting normaliser, a key in
        ``test_time`` that is not a test-time key; with ``checkpoint``: no readable
        checkpoint
    """
    config = load_run_config(run_dir)
    config = resolve_config(config)   # as gsrl train did (a no-op on a resolved config.yaml)
    if test_time:
        config = with_test_time_keys(config, test_time)
    if episodes < 1:
        raise ConfigError(f"episodes={episodes} must be >= 1")
    chosen = None if isinstance(checkpoint, bool) else Path(checkpoint)
    if checkpoint is not False:
        model, env, levels, stats = _from_checkpoint(run_dir, config, chosen)
    elif (final := read_final_model(run_dir)) is not None:
        model, env, levels, stats = _rebuild(run_dir, config, final)
    else:
        zipped = Path(run_dir) / "model.zip"
        if not zipped.is_file():
            raise ConfigError(f"{str(run_dir)!r} has no final model (model/): the run has not "
                              "finished (--checkpoint evaluates its newest checkpoint)")
        if not trust_pickle:
            raise pickle_refused(run_dir)
        model, env, levels, stats = _load_sb3_zip(run_dir, config, zipped)
    model._vec_normalize_env = find_normaliser(env)   # value queries normalise like training
    agent = None
    if plan and config.algo == "map" and config.map.eval_planner:
        source = saved_pool_source(model)
        if source is None:
            raise ConfigError(f"{str(run_dir)!r} is a MAP run without a saved landmark pool "
                              "in its final model; set map.eval_planner: false in its "
                              "config.yaml to evaluate the policy alone")
        planner = planner_from_config(config, value_function(model, levels), source,
                                      max_step=get_preset(config.env).max_step)
        agent = Agent(model, EnvGoalProposer(), None, env, map_eval_wrapper(config, planner))
    planning = [p for p in build_parts(config) if p.plans_at_test_time] \
        if plan and config.algo == "gsrl" else []
    if planning:   # GSRL's test-time planning on the run's final graph
        from gsrl.video import run_graph_feed

        feed = run_graph_feed(run_dir, chosen)
        keys = ", ".join(p.key for p in planning)
        if feed is None:
            raise ConfigError(f"{str(run_dir)!r} plans on its graph at evaluation ({keys}) "
                              "but keeps no checkpoint with the graph; switch "
                              f"{keys} off in its config.yaml to evaluate the policy alone")
        agent = Agent(model, EnvGoalProposer(), feed, env, parts_eval_wrapper(planning, feed))
    eval_env = make_eval_env(config, agent, env_kwargs=env_kwargs, wrap=wrap)
    if stats is not None:
        norm = find_normaliser(eval_env)
        assert norm is not None
        _load_stats(norm, stats, run_dir)
    if seed is not None:
        eval_env.seed(seed)
    return LoadedRun(config, model, eval_env)


def _policy_agent(config: TrainConfig) -> Agent:
    """The agent of the run's config (:func:`gsrl.train.build_agent`) with a replay buffer of
    one episode: only the policy is needed."""
    probe = make_env(config.env, **episode_length(config))
    horizon = probe.spec.max_episode_steps if probe.spec is not None else None
    probe.close()
    return build_agent(apply_overrides(config, {"buffer_size": min(config.buffer_size,
                                                                   int(horizon or 1) + 1)}))


def _rebuild(run_dir: str | Path, config: TrainConfig, final: FinalModel
             ) -> tuple[Any, VecEnv, tuple[float, float], dict[str, np.ndarray] | None]:
    """:func:`_policy_agent` with the final model's policy weights and normaliser."""
    agent = _policy_agent(config)
    restore_policy(agent.model, final)
    return _with_stats(run_dir, config, agent, final.normaliser, "its final model")


def run_checkpoints(run_dir: str | Path) -> list[tuple[int, Path]]:
    """A run's kept checkpoints as ``(env step, directory)``, oldest first (``gsrl eval
    --checkpoints``; ``checkpoint_keep`` says how many a run keeps)."""
    from gsrl.sb3.checkpoint import list_checkpoints

    return [(int(p.name.removeprefix("step_")), p) for p in list_checkpoints(Path(run_dir))]


def _from_checkpoint(run_dir: str | Path, config: TrainConfig, path: Path | None = None
                     ) -> tuple[Any, VecEnv, tuple[float, float], dict[str, np.ndarray] | None]:
    """:func:`_policy_agent` with the networks and normaliser of checkpoint ``path`` (default:
    the newest)."""
    from gsrl import state as tree_state
    from gsrl.sb3.checkpoint import (
        CheckpointError,
        find_checkpoint,
        list_checkpoints,
        load_checkpoint,
        restore_model,
    )

    try:
        if path is None:
            ckpt = find_checkpoint(Path(run_dir))
        elif path.resolve() not in [p.resolve() for p in list_checkpoints(Path(run_dir))]:
            raise CheckpointError(f"{str(path)!r} is not one of its checkpoints")
        else:
            ckpt = load_checkpoint(path)
    except CheckpointError as exc:
        raise ConfigError(f"{str(run_dir)!r}: {exc}") from None
    try:
        agent = _policy_agent(config)
        restore_model(agent.model, ckpt.state["model"], ckpt.tensors["model"])
        entry = dict(ckpt.state["episode"]["__dict__"]).get("normaliser")
        stats = None if entry is None else tree_state.restore(entry, ckpt.arrays, {})
    except (KeyError, ValueError, RuntimeError) as exc:   # StateError is a ValueError
        raise ConfigError(f"{str(run_dir)!r}: checkpoint {ckpt.path.name} does not fit the "
                          f"run's config.yaml: {exc}") from None
    finally:
        ckpt.close()
    return _with_stats(run_dir, config, agent, stats, f"checkpoint {ckpt.path.name}")


def _with_stats(run_dir: str | Path, config: TrainConfig, agent: Agent,
                stats: dict[str, np.ndarray] | None, source: str
                ) -> tuple[Any, VecEnv, tuple[float, float], dict[str, np.ndarray] | None]:
    """The agent's model and env, its normaliser (if any) loaded with ``stats``."""
    if config.normalize and stats is None:
        raise ConfigError(f"{str(run_dir)!r} was trained with the input normaliser but "
                          f"{source} holds no statistics")
    norm = find_normaliser(agent.env)
    if stats is not None:
        if norm is None:
            raise ConfigError(f"{str(run_dir)!r}: {source} holds normaliser statistics but "
                              "its config.yaml builds no normaliser (normalize)")
        norm.training = False
        _load_stats(norm, stats, run_dir)
    return agent.model, agent.env, agent.reward_levels, stats


def _load_sb3_zip(run_dir: str | Path, config: TrainConfig, checkpoint: Path
                  ) -> tuple[Any, VecEnv, tuple[float, float], dict[str, np.ndarray] | None]:
    """SB3's ``load`` of ``model.zip`` (unpickles: only with ``trust_pickle``)."""
    stats = None
    if config.normalize:
        try:
            stats = load_normaliser_file(run_dir)
        except FileNotFoundError:
            raise ConfigError(f"{str(run_dir)!r} was trained with the input normaliser but has no "
                              "normaliser.npz beside model.zip") from None
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
    cls = ALGO_CLASSES[config.backbone]
    # Only the policy is needed: rebuild a one-slot plain HER buffer instead of the run's
    # (HerReplayBuffer needs an env to rebuild; the training env is cheap to make).
    env: Any = DummyVecEnv([lambda: Monitor(make_env(config.env, **episode_length(config)))])
    levels = sparse_reward_levels(env.envs[0])
    if stats is not None:
        env = GoalVecNormalize(env, clip=config.normalize_clip, training=False)
        _load_stats(env, stats, run_dir)
    model = cls.load(checkpoint, env=env, device=config.device,
                     custom_objects={"buffer_size": 1, "replay_buffer_class": HerReplayBuffer,
                                     "replay_buffer_kwargs": {}})
    return model, env, levels, stats


def _load_stats(norm: GoalVecNormalize, stats: dict[str, np.ndarray], run_dir: str | Path
                ) -> None:
    try:
        set_normaliser_state(norm, stats)
    except ValueError as exc:
        raise ConfigError(f"{str(run_dir)!r}: normaliser.npz does not fit the env: {exc}"
                          ) from None
