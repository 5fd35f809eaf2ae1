"""One training run: build envs and agent from a config, learn, evaluate, write the run directory.

Run directory layout::

    RUN_DIR/
      config.yaml         resolved configuration (what ran, every key)
      progress.csv        SB3 logger rows (train/, rollout/, goal/, eval/ keys)
      events.out.tfevents.*  TensorBoard
      evaluations.npz     per-evaluation episode results (SB3 EvalCallback)
      model/              final model, pickle-free (what gsrl eval loads; :mod:`gsrl.final_model`)
      model.zip           final model in SB3's format (for SB3 users; gsrl never unpickles it
                          unless told to)
      normaliser.npz      the input normaliser's statistics (``normalize``)
      run.lock            held by the process training the run (:mod:`gsrl.run_lock`)
      summary.json        steps to 0.5/0.8/0.9 success, final/best success, wall-clock
      learning_curve.png  evaluation success vs env steps
      maps/episode_{n:05d}.npz  the map after n training episodes, n in ``map_episodes``
                          (runs with a graph; see :mod:`gsrl.sb3.map_callback`)
      checkpoints/step_{N:010d}/  the newest ``checkpoint_keep`` checkpoints, every
                          ``checkpoint_every`` steps and on SIGINT/SIGTERM (:mod:`gsrl.run_state`)

``train(..., resume=True)`` continues a run from its newest usable checkpoint.
"""

from __future__ import annotations

import json
import shutil
import threading
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
import yaml
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, EvalCallback
from stable_baselines3.common.logger import Logger, configure
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from gsrl.agent import Agent, make_agent
from gsrl.config import ConfigError, TrainConfig
from gsrl.device import resolve_device
from gsrl.envs.presets import make_env
from gsrl.final_model import FINAL_DIR, save_final_model
from gsrl.plotting import plot_learning_curve
from gsrl.resolve import resolve_config
from gsrl.run_dirs import check_env_id, check_run_dir
from gsrl.run_files import RunWriteError, stopped_by_write, write_text_file
from gsrl.run_lock import RunLockSlot
from gsrl.run_state import RunCheckpointer, finishes_run, restore_run, signal_name
from gsrl.sb3.agents import value_function
from gsrl.sb3.callbacks import (
    EVAL_STREAM,
    EpisodeStatsCallback,
    EvalReporter,
    PolicyEvalCallback,
    evaluation_seed,
)
from gsrl.sb3.checkpoint import CheckpointError, find_checkpoint, list_checkpoints
from gsrl.sb3.guards import FiniteCheckWrapper, FiniteLossCallback, NonFiniteError
from gsrl.sb3.log_formats import continued_logger
from gsrl.sb3.map_callback import MapSnapshotCallback
from gsrl.sb3.normalize import GoalVecNormalize, dummy_of, find_normaliser
from gsrl.summary import curve_summary, read_eval_curve


@dataclass
class RunResult:
    """What :func:`train` returns."""

    run_dir: Path
    model: OffPolicyAlgorithm
    summary: dict[str, Any]


class RunStopped(Exception):
    """Training stopped before ``config.steps``: a signal (a checkpoint was written first) or a
    NaN/inf (the newest checkpoint, written before it, is the last good state).

    :param message: one line for the user (step, checkpoint, how to resume)
    :param exit_code: 128 + the signal number, as shells report it; 1 for a NaN/inf or a
        failed write
    :param resumable: the run can continue from its newest checkpoint once the cause is fixed
        (a failed write): a sweep keeps it unfinished instead of recording it failed
    """

    def __init__(self, message: str, exit_code: int, resumable: bool = False):
        super().__init__(message)
        self.exit_code = exit_code
        self.resumable = resumable


def run_identity(config: TrainConfig) -> dict[str, Any]:
    """Manifest entries a checkpoint must match to be resumed by ``config``."""
    return {"env": config.env, "algo": config.algo, "backbone": config.backbone,
            "seed": config.seed}


def _write_config(path: Path, config: TrainConfig) -> None:
    """``RUN/config.yaml``: the resolved configuration, every key."""
    (path / "config.yaml").write_text(yaml.safe_dump(config.to_dict(), sort_keys=False))


def prepare_run_dir(run_dir: str | Path, overwrite: bool = False) -> Path:
    """Create ``run_dir``; refuse an existing non-empty one unless ``overwrite``, which deletes
    the old run's files.

    :raises ConfigError: see :func:`check_run_dir`
    """
    path = check_run_dir(run_dir, overwrite)
    if path.is_dir() and overwrite:
        for name in ("progress.csv", "summary.json", "model.zip", "evaluations.npz",
                     "learning_curve.png", "config.yaml", "normaliser.npz"):
            (path / name).unlink(missing_ok=True)
        for events in path.glob("events.out.tfevents.*"):
            events.unlink()
        shutil.rmtree(path / "checkpoints", ignore_errors=True)
        shutil.rmtree(path / FINAL_DIR, ignore_errors=True)
    path.mkdir(parents=True, exist_ok=True)
    return path


def episode_length(config: TrainConfig, evaluation: bool = False) -> dict[str, Any]:
    """``make_env`` kwargs for the resolved config's episode length."""
    steps = config.eval_episode_steps if evaluation else config.train_episode_steps
    return {"max_episode_steps": steps} if steps else {}


def build_agent(config: TrainConfig) -> Agent:
    """The agent of ``config`` on its env: :func:`gsrl.agent.make_agent` with the env id, which
    resolves the configuration (:func:`gsrl.resolve.resolve_config`) and takes the
    discretiser bounds, per-dimension K, step size and cell mode from the env preset."""
    return make_agent(config.env, config)


def make_eval_env(config: TrainConfig, agent: Agent | None = None,
                  env_kwargs: dict[str, Any] | None = None,
                  wrap: Callable[[gym.Env], gym.Env] | None = None,
                  n_envs: int = 1) -> VecEnv:
    """Evaluation VecEnv: the real target (the preset's evaluation goal), never wrapped by a
    goal proposer (only by the agent's ``eval_wrapper``, e.g. a planner, one per env); seeded
    apart from the training env and from other seeds' evaluation envs
    (:func:`~gsrl.sb3.callbacks.evaluation_seed`). With ``normalize``, a
    :class:`GoalVecNormalize` that does not learn (EvalCallback copies the training statistics
    into it before every evaluation).

    :param env_kwargs: extra :func:`make_env` kwargs, e.g. ``render_mode="rgb_array"``
    :param wrap: an outermost wrapper under the Monitor (the video recorder)
    :param n_envs: envs side by side (SB3's ``evaluate_policy`` splits the episodes among them
        and acts for all of them in one forward pass per step)"""

    def build() -> gym.Env:
        env = make_env(config.env, evaluation=True,
                       **{**episode_length(config, evaluation=True), **(env_kwargs or {})})
        if agent is not None and agent.eval_wrapper is not None:
            env = agent.eval_wrapper(env)
        if wrap is not None:
            env = wrap(env)
        return Monitor(env)

    env = DummyVecEnv([build] * n_envs)
    env.seed(evaluation_seed(config.seed, EVAL_STREAM))
    if config.normalize:
        return GoalVecNormalize(env, clip=config.normalize_clip, training=False)
    return env


def train(config: TrainConfig, run_dir: str | Path, overwrite: bool = False,
          echo: bool = True, resume: bool = False,
          announce: Callable[[], None] | None = None,
          on_checkpoint: Callable[[Path], None] | None = None) -> RunResult:
    """Train one run and write its directory (see module docstring).

    :param config: validated configuration (to resume: the run's own ``config.yaml``, with
        ``steps`` possibly raised to extend it)
    :param run_dir: directory for this run (created; refused if it holds a run)
    :param overwrite: replace an existing run in ``run_dir``
    :param echo: print one line per evaluation
    :param resume: continue the run in ``run_dir`` from its newest usable checkpoint
    :param announce: called once the configuration, the run directory (or the checkpoint to
        resume) and the agent are known to be good, just before anything is written: a
        "started" line printed there is never followed by a bad-input error
    :param on_checkpoint: called with each checkpoint directory right after it is written
    :raises ConfigError: bad config, a device this machine lacks (:func:`resolve_device`; the
        run records the device it trains on, ``auto`` resolved), or nothing to resume
    :raises RunLockedError: another live process trains in ``run_dir`` (a ConfigError)
    :raises RunStopped: SIGINT/SIGTERM arrived (a checkpoint was written first), a NaN/inf
        in an observation, reward, loss or parameter (named, with its step), or a write failed
        (disk full, permission denied: the path and the cause; earlier checkpoints are intact)
    """
    with RunLockSlot(run_dir) as lock:   # one writer per run directory
        return _train(config, run_dir, overwrite, echo, resume, announce, on_checkpoint, lock)


def _train(config: TrainConfig, run_dir: str | Path, overwrite: bool, echo: bool,
           resume: bool, announce: Callable[[], None] | None,
           on_checkpoint: Callable[[Path], None] | None, lock: RunLockSlot) -> RunResult:
    config = resolve_config(config)
    check_env_id(config.env)
    config = replace(config, device=resolve_device(config.device))
    ckpt = None
    if resume:
        path = Path(run_dir)
        if list_checkpoints(path):
            lock.acquire()   # before reading what another process may be writing
        try:
            ckpt = find_checkpoint(path, expect=run_identity(config))
        except CheckpointError as exc:
            raise ConfigError(str(exc)) from None
        if ckpt.step >= config.steps and not finishes_run(ckpt, config.steps, path):
            ckpt.close()
            raise ConfigError(f"the run in {str(path)!r} already has {ckpt.step} steps; give "
                              f"--steps larger than {ckpt.step} to extend it")
    else:
        path = check_run_dir(run_dir, overwrite=overwrite)
    th.set_num_threads(config.threads)

    agent = build_agent(config)   # bad settings fail here, before anything is written
    model, env = agent.model, agent.env
    config = agent.config
    lock.acquire()
    if announce is not None:
        announce()
    if ckpt is None:
        prepare_run_dir(path, overwrite=overwrite)
        _write_config(path, config)
        model.set_logger(configure(str(path), ["csv", "tensorboard"]))
    eval_envs = min(config.eval_envs, config.eval_episodes)
    eval_env = make_eval_env(config, agent, n_envs=eval_envs)

    def report(step: int, rate: float, seconds: float) -> None:
        if echo:
            print(f"[{config.env} {config.algo} seed {config.seed}] step {step:>8d}  "
                  f"eval success {rate:.2f}  ({seconds:.0f}s)", flush=True)

    reporter = EvalReporter(report)
    eval_cb = EvalCallback(eval_env, n_eval_episodes=config.eval_episodes,
                           eval_freq=config.eval_freq, log_path=str(path),
                           deterministic=True, callback_after_eval=reporter, verbose=0)
    stats_cb = EpisodeStatsCallback(agent.feed, agent.proposer,
                                    values=value_function(model, agent.reward_levels),
                                    gamma=config.gamma)
    maps_cb = MapSnapshotCallback(agent.feed, agent.proposer, path, config.map_episodes,
                                  config.env)
    named: dict[str, BaseCallback] = {"eval": eval_cb, "reporter": reporter, "stats": stats_cb,
                                      "maps": maps_cb}
    policy_cb = None
    # the evaluation plans: the policy alone beside it, unless eval_policy_alone is off
    if agent.eval_wrapper is not None and config.eval_policy_alone:
        policy_cb = PolicyEvalCallback(make_eval_env(config, n_envs=eval_envs),
                                       seed=config.seed,
                                       n_eval_episodes=config.eval_episodes,
                                       eval_freq=config.eval_freq, deterministic=True)
        named["eval_policy"] = policy_cb
    checkpointer = RunCheckpointer(path, config.checkpoint_every, agent, eval_env, named,
                                   meta=run_identity(config), keep=config.checkpoint_keep,
                                   final_window=_episode_steps(env), on_save=on_checkpoint)
    if ckpt is not None:
        pending = Logger(folder=None, output_formats=[])   # the checkpoint's undumped means
        model.set_logger(pending)
        try:
            restore_run(ckpt, agent, eval_env, named, checkpointer)
        except CheckpointError as exc:
            raise ConfigError(str(exc)) from None
        finally:
            ckpt.close()
        # only now that the checkpoint fits: a refused resume leaves the run's files as they were
        _write_config(path, config)
        model.set_logger(continued_logger(path, int(ckpt.state["csv_rows"]), ckpt.step,
                                          pending=pending))
        if echo:
            print(f"[{config.env} {config.algo} seed {config.seed}] resumed at step "
                  f"{model.num_timesteps} from {ckpt.path}", flush=True)
    for wrapper in _wrapper_chain(dummy_of(env).envs[0]):
        if isinstance(wrapper, FiniteCheckWrapper):
            wrapper.steps = int(model.num_timesteps)   # its messages count env steps
    selector = getattr(agent.proposer, "selector", None)
    # before the checkpointer: a checkpoint is never written after a non-finite update
    guard = FiniteLossCallback({"selector": selector.net} if selector is not None else None)
    on_main_thread = threading.current_thread() is threading.main_thread()
    if on_main_thread:
        checkpointer.install_signal_handlers()
    try:
        model.learn(total_timesteps=max(0, config.steps - model.num_timesteps),
                    callback=CallbackList([*([policy_cb] if policy_cb else []), eval_cb,
                                           stats_cb, maps_cb, guard, checkpointer]),
                    progress_bar=config.progress_bar, log_interval=4,
                    reset_num_timesteps=ckpt is None)
        if checkpointer.pending is not None:   # the last episode's state: lets --steps extend
            checkpointer.save()
    except NonFiniteError as exc:
        good = checkpointer.written[-1] if checkpointer.written else _newest_checkpoint(path)
        where = (f"the last good checkpoint is {good.name}; continue with: gsrl train "
                 f"--resume {path}") if good else "no checkpoint was written before it"
        raise RunStopped(f"{exc}; training stopped; {where}", exit_code=1) from None
    except OSError as exc:   # a checkpoint (or a log) could not be written
        if not isinstance(exc, RunWriteError) and exc.filename is None:
            raise
        raise RunStopped(stopped_by_write(exc, path, int(model.num_timesteps),
                                          _newest_checkpoint(path)), exit_code=1,
                         resumable=True) from None
    finally:
        if on_main_thread:
            checkpointer.restore_signal_handlers()
        env.close()
        eval_env.close()
        if policy_cb is not None:
            policy_cb.eval_env.close()
    seconds = checkpointer.elapsed()
    if checkpointer.signal is not None:
        last = checkpointer.written[-1] if checkpointer.written else None
        where = f"checkpoint {last.name} written" if last else "no checkpoint written"
        raise RunStopped(f"stopped by {signal_name(checkpointer.signal)} at step "
                         f"{model.num_timesteps}; {where}; continue with: gsrl train --resume "
                         f"{path}", exit_code=128 + int(checkpointer.signal))
    try:   # summary.json last: it marks the run finished
        save_final_model(path, model, run_identity(config), find_normaliser(env))
        summary = write_summary(path, config, seconds, int(model.num_timesteps))
    except OSError as exc:
        raise RunStopped(stopped_by_write(exc, path, int(model.num_timesteps),
                                          _newest_checkpoint(path)), exit_code=1,
                         resumable=True) from None
    return RunResult(path, model, summary)


def _wrapper_chain(env: gym.Env) -> list[gym.Env]:
    chain = [env]
    while isinstance(chain[-1], gym.Wrapper):
        chain.append(chain[-1].env)
    return chain


def _newest_checkpoint(path: Path) -> Path | None:
    found = list_checkpoints(path)
    return found[-1] if found else None


def _episode_steps(env: VecEnv) -> int:
    spec = dummy_of(env).envs[0].spec
    return int(spec.max_episode_steps) if spec and spec.max_episode_steps else 1000


def write_summary(path: Path, config: TrainConfig, seconds: float, timesteps: int
                  ) -> dict[str, Any]:
    """Write ``summary.json`` and ``learning_curve.png`` from ``progress.csv``."""
    progress = path / "progress.csv"
    steps, rates = read_eval_curve(progress) if progress.exists() else ([], [])
    summary: dict[str, Any] = {
        "env": config.env, "algo": config.algo, "backbone": config.backbone,
        "seed": config.seed, "total_timesteps": timesteps,
        "wall_clock_seconds": round(seconds, 3),
        "seconds_per_env_step": seconds / max(timesteps, 1),
        **curve_summary(np.asarray(steps), np.asarray(rates)),
    }
    if progress.exists():
        plot_learning_curve(progress, path / "learning_curve.png",
                            title=f"{config.env} / {config.algo} / seed {config.seed}")
    write_text_file(path / "summary.json", json.dumps(summary, indent=2))
    return summary
