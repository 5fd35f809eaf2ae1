"""Checkpoint and resume a whole training run (``--checkpoint-every``, ``--resume``).

What a checkpoint holds (docs/design.md, "The packages": "everything a run needs to continue"):

- the SB3 model: networks, optimisers, counters (steps, updates, episodes, DQN's calls),
  the episode-statistics windows (:func:`gsrl.sb3.checkpoint.capture_model`);
- the replay buffer's filled rows and what a subclass adds: GSRL's episode index of related
  experience, CHER's counters (:func:`gsrl.sb3.checkpoint.capture_buffer`);
- the goal proposer with everything it refers to: the transition graph and its episode index,
  the selector (network, optimiser, label buffer, epsilon), GoalGAN's GAN and goal replay,
  MEGA's cutoff, MAP's planners (:mod:`gsrl.state`);
- the input normaliser's running statistics (:mod:`gsrl.sb3.normalize`), as the episode's
  end saw them;
- the random states: Python's, numpy's and torch's global generators, the training and
  evaluation envs' generators, the action space's, every generator of the pieces above;
- the callbacks' counters and histories (evaluations so far, episodes, map snapshots written)
  and the logger: the means accumulated since the last dump and how many ``progress.csv`` rows
  belong to the checkpoint.

**When.** Checkpoints are taken between two episodes: the proposer, graph and env random state
are captured when an episode ends, before SB3's VecEnv resets the env (which already asks the
proposer for the next behaviour goal; :class:`gsrl.sb3.wrappers.EpisodeEndHook`), and written,
together with the model and buffer, after that episode's gradient steps, at the start of the
next rollout. A resumed run rebuilds everything from ``config.yaml``, restores this state and
replays the reset, so it continues as the uninterrupted run would have (measured in the tests:
identical ``progress.csv`` apart from wall-clock columns).
"""

from __future__ import annotations

import random
import signal
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3 import HerReplayBuffer
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback
from stable_baselines3.common.vec_env import VecEnv

from gsrl import state as tree_state
from gsrl.agent import Agent
from gsrl.baselines.map import PlannerWrapper
from gsrl.run_files import RunWriteError
from gsrl.sb3.callbacks import EpisodeStatsCallback, EvalReporter
from gsrl.sb3.checkpoint import (
    Checkpoint,
    CheckpointError,
    capture_buffer,
    capture_model,
    restore_buffer,
    restore_model,
    write_checkpoint,
)
from gsrl.sb3.log_formats import count_csv_rows
from gsrl.sb3.map_callback import MapSnapshotCallback
from gsrl.sb3.normalize import dummy_of, find_normaliser, normaliser_state, set_normaliser_state

__all__ = ["RunCheckpointer", "finishes_run", "restore_run", "signal_name", "stop_pending"]

_HANDLING: list[RunCheckpointer] = []   # the checkpointer whose signal handlers are installed


def stop_pending() -> bool:
    """Whether a run in this process has already been asked to stop by SIGINT/SIGTERM (so a
    further signal would stop it at once, without its checkpoint)."""
    return any(c.signal is not None for c in _HANDLING)

_BUFFER_SHARED = ("feed",)   # buffer attributes restored with the proposer, not the buffer


def _wrappers(env: gym.Env) -> Iterator[gym.Env]:
    while True:
        yield env
        if not isinstance(env, gym.Wrapper):
            return
        env = env.env


def _planners(vec_env: VecEnv) -> list[Any]:
    return [w.planner for e in dummy_of(vec_env).envs for w in _wrappers(e)
            if isinstance(w, PlannerWrapper)]


def _env_rngs(vec_env: VecEnv) -> list[np.random.Generator]:
    return [e.unwrapped.np_random for e in dummy_of(vec_env).envs]


def _normaliser(vec_env: VecEnv) -> dict[str, np.ndarray] | None:
    norm = find_normaliser(vec_env)
    return None if norm is None else normaliser_state(norm)


def _global_rngs() -> dict[str, Any]:
    return {"python": random.getstate(), "numpy": np.random.get_state(),  # noqa: NPY002
            "torch": th.get_rng_state()}


def _set_global_rngs(rngs: dict[str, Any]) -> None:
    version, internal, gauss = rngs["python"]
    random.setstate((version, tuple(internal), gauss))
    name, keys, pos, has_gauss, cached = rngs["numpy"]
    np.random.set_state((name, np.asarray(keys, dtype=np.uint32), int(pos),  # noqa: NPY002
                         int(has_gauss), float(cached)))
    th.set_rng_state(rngs["torch"])



def _plain_rows(rows: list[Any]) -> list[list[Any]]:
    """Evaluation rows (one list per evaluation) as JSON-ready Python numbers."""
    return [np.asarray(row).tolist() for row in rows]

class _Parts:
    """The objects of one run a checkpoint covers."""

    def __init__(self, agent: Agent, eval_env: VecEnv,
                 callbacks: dict[str, BaseCallback]):
        self.agent = agent
        self.eval_env = eval_env
        self.callbacks = callbacks

    # the proposer side, captured between episodes ------------------------------------
    def between_episodes(self) -> dict[str, Any]:
        model = self.agent.model
        return {"proposer": self.agent.proposer, "feed": self.agent.feed,
                "train_planners": _planners(self.agent.env),
                "train_env_rngs": _env_rngs(self.agent.env),
                "action_space_rng": model.action_space.np_random,
                # the statistics before the reset that follows (which adds its observation)
                "normaliser": _normaliser(self.agent.env),
                # the networks as the proposer sees them at the reset: before the gradient
                # steps on the episode that just ended
                "policy": model.policy}

    # the rest, captured when the checkpoint is written ----------------------------------
    def callback_state(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for name, cb in self.callbacks.items():
            entry: dict[str, Any] = {"n_calls": cb.n_calls}
            if isinstance(cb, EvalCallback):
                # rows as plain Python numbers (library envs report numpy scalars, e.g.
                # FetchPush's float32 is_success, which JSON cannot hold)
                entry.update(results=_plain_rows(cb.evaluations_results),
                             timesteps=[int(t) for t in cb.evaluations_timesteps],
                             length=_plain_rows(cb.evaluations_length),
                             successes=_plain_rows(cb.evaluations_successes),
                             best=float(cb.best_mean_reward), last=float(cb.last_mean_reward))
            elif isinstance(cb, (EpisodeStatsCallback, MapSnapshotCallback)):
                entry["episodes"] = cb.episodes
                if isinstance(cb, MapSnapshotCallback):
                    entry["saved"] = [str(p) for p in cb.saved]
            elif isinstance(cb, EvalReporter):
                entry["history"] = [list(h) for h in cb.history]
            out[name] = entry
        return out

    def set_callback_state(self, saved: dict[str, Any]) -> None:
        for name, cb in self.callbacks.items():
            if name not in saved:
                raise CheckpointError(f"checkpoint has no state of callback {name!r}")
            entry = saved[name]
            cb.n_calls = int(entry["n_calls"])
            if isinstance(cb, EvalCallback):
                cb.evaluations_results = [list(r) for r in entry["results"]]
                cb.evaluations_timesteps = [int(t) for t in entry["timesteps"]]
                cb.evaluations_length = [list(r) for r in entry["length"]]
                cb.evaluations_successes = [list(r) for r in entry["successes"]]
                cb.best_mean_reward = float(entry["best"])
                cb.last_mean_reward = float(entry["last"])
            elif isinstance(cb, (EpisodeStatsCallback, MapSnapshotCallback)):
                cb.episodes = int(entry["episodes"])
                if isinstance(cb, MapSnapshotCallback):
                    cb.saved = [Path(p) for p in entry["saved"]]
            elif isinstance(cb, EvalReporter):
                cb.history = [(int(s), float(r)) for s, r in entry["history"]]


class RunCheckpointer(BaseCallback):
    """Write a checkpoint every ``every`` env steps (at the next episode boundary), and a last
    one when SIGINT or SIGTERM arrives, after which training stops.

    :param run_dir: the run directory (checkpoints go to ``run_dir/checkpoints``)
    :param every: env steps between checkpoints (0: only on a signal)
    :param agent: the run's agent
    :param eval_env: the evaluation VecEnv (its random state is saved)
    :param callbacks: the run's other callbacks by name (their counters are saved)
    :param meta: manifest entries that identify the run (env, algo, backbone, seed)
    :param elapsed: training seconds before this process (resumed runs)
    :param keep: checkpoints kept on disk
    :param final_window: env steps before the end of training from which every episode end is
        captured, so a checkpoint of the final state can be written after ``learn`` (lets a
        finished run be extended with ``--resume --steps``); 0: none
    :param on_save: called with each checkpoint directory once it is written (the Ray backend
        copies the run to its ``--storage`` there: the logs are flushed and consistent with it)
    """

    def __init__(self, run_dir: Path, every: int, agent: Agent, eval_env: VecEnv,
                 callbacks: dict[str, BaseCallback], meta: dict[str, Any],
                 elapsed: float = 0.0, keep: int = 2, final_window: int = 0,
                 on_save: Callable[[Path], None] | None = None):
        super().__init__()
        assert agent.episode_end is not None, "the agent's training env has no EpisodeEndHook"
        self.run_dir = Path(run_dir)
        self.every = int(every)
        self.parts = _Parts(agent, eval_env, callbacks)
        self.meta = dict(meta)
        self.elapsed_before = float(elapsed)
        self.keep = int(keep)
        self.final_window = int(final_window)
        self.on_save = on_save
        self.hook = agent.episode_end
        self.next_due = self.every if self.every > 0 else None
        self.pending: tuple[Any, dict[str, np.ndarray], dict[str, Any]] | None = None
        self.signal: int | None = None
        self.stop = False
        self.written: list[Path] = []
        self._t0 = time.perf_counter()
        self._old_handlers: dict[int, Any] = {}

    # ---------------------------------------------------------------- signals
    def install_signal_handlers(self) -> None:
        """SIGINT/SIGTERM: finish the episode, checkpoint, stop. A second one stops at once."""

        def handler(signum: int, frame: Any) -> None:
            if self.signal is not None:   # second signal: give up waiting
                self.restore_signal_handlers()
                raise KeyboardInterrupt
            self.signal = signum
            self._arm()

        for sig in (signal.SIGINT, signal.SIGTERM):
            self._old_handlers[sig] = signal.signal(sig, handler)
        _HANDLING.append(self)

    def restore_signal_handlers(self) -> None:
        for sig, old in self._old_handlers.items():
            signal.signal(sig, old)
        self._old_handlers = {}
        if self in _HANDLING:
            _HANDLING.remove(self)

    # ---------------------------------------------------------------- SB3 hooks
    def elapsed(self) -> float:
        """Training seconds of this run, all processes together."""
        return self.elapsed_before + time.perf_counter() - self._t0

    def _arm(self) -> None:
        if self.pending is None and self.hook.callback is None:
            self.hook.callback = self._between_episodes

    def _between_episodes(self) -> None:
        buffer = self.parts.agent.model.replay_buffer
        assert isinstance(buffer, HerReplayBuffer)
        # the buffer as the reset sees it: the episode's last transition is stored after it
        seen = {"pos": int(buffer.pos), "full": bool(buffer.full),
                "row": {k: v[buffer.pos].copy() for k, v in buffer.observations.items()}}
        parts = {**self.parts.between_episodes(), "rngs": _global_rngs(), "buffer_seen": seen}
        self.pending = tree_state.capture(parts, prefix="episode")

    def _on_step(self) -> bool:
        if self.stop:
            return False
        if self.next_due is not None and self.num_timesteps >= self.next_due:
            self._arm()
        return True

    def _on_rollout_start(self) -> None:
        if self.pending is not None:
            self.save()
            if self.signal is not None:
                self.stop = True
                return
        remaining = int(self.model._total_timesteps) - int(self.num_timesteps)
        if self.final_window > 0 and remaining <= self.final_window:
            self._arm()

    # ---------------------------------------------------------------- writing
    def save(self) -> Path:
        """Write the pending between-episodes capture with the model, buffer and the rest."""
        assert self.pending is not None
        model = self.parts.agent.model
        buffer = model.replay_buffer
        assert isinstance(buffer, HerReplayBuffer)
        episode_tree, arrays, tensors = self.pending
        model_json, model_torch = capture_model(model)
        buffer_json, buffer_arrays, extra = capture_buffer(buffer)
        for name in _BUFFER_SHARED:
            extra.pop(name, None)
        logger = model.logger
        rest = {"buffer_extra": extra,
                "eval_planners": _planners(self.parts.eval_env),
                "eval_env_rngs": _env_rngs(self.parts.eval_env),
                "logger": {"values": dict(logger.name_to_value),
                           "counts": dict(logger.name_to_count),
                           "excluded": dict(logger.name_to_excluded)},
                "rngs": _global_rngs()}
        rest_tree, rest_arrays, rest_tensors = tree_state.capture(rest, prefix="run")
        step = int(model.num_timesteps)
        next_due = self.next_due
        if next_due is not None:   # the next one due after this, as a resume must see it
            while next_due <= step:
                next_due += self.every
        state = {"model": model_json, "buffer": buffer_json, "episode": episode_tree,
                 "run": rest_tree, "callbacks": self.parts.callback_state(),
                 "checkpointer": {"next_due": next_due},
                 "csv_rows": count_csv_rows(self.run_dir / "progress.csv"),
                 "elapsed": self.elapsed(),
                 # the budget of the learn() call that wrote it (see finishes_run)
                 "target_steps": int(getattr(model, "_total_timesteps", 0))}
        all_arrays = {**arrays, **buffer_arrays, **rest_arrays}
        all_tensors = {"model": model_torch, "episode": tensors, "run": rest_tensors}
        try:
            path = write_checkpoint(self.run_dir, step, self.meta, state, all_arrays,
                                    all_tensors, keep=self.keep)
        except OSError as exc:   # the checkpoints written before are untouched
            raise RunWriteError(f"checkpoint step_{step:010d}",
                                self.run_dir / "checkpoints" / f"step_{step:010d}", exc
                                ) from None
        self.written.append(path)
        self.pending = None
        self.next_due = next_due
        if self.on_save is not None:
            self.on_save(path)
        return path


def restore_run(ckpt: Checkpoint, agent: Agent, eval_env: VecEnv,
                callbacks: dict[str, BaseCallback], checkpointer: RunCheckpointer | None
                ) -> dict[str, Any]:
    """Restore a checkpoint into a run rebuilt from the same config (before ``learn``).

    :return: the checkpoint's ``state.json`` (``csv_rows``, ``elapsed``, ...)
    :raises CheckpointError: the checkpoint does not fit the rebuilt run
    """
    state, arrays, tensors = ckpt.state, ckpt.arrays, ckpt.tensors
    model = agent.model
    buffer = model.replay_buffer
    assert isinstance(buffer, HerReplayBuffer)
    parts = _Parts(agent, eval_env, callbacks)
    try:
        restore_buffer(buffer, state["buffer"], arrays)
        # between-episodes part: proposer, graph, selector, planners, env random states, and
        # the networks before that episode's gradient steps
        episode = tree_state.restore(state["episode"], arrays, tensors["episode"],
                                     into=parts.between_episodes(), prefix="episode")
        rest_into = {"buffer_extra": dict(vars(buffer)),
                     "eval_planners": _planners(eval_env),
                     "eval_env_rngs": _env_rngs(eval_env), "logger": None, "rngs": None}
        rest = tree_state.restore(state["run"], arrays, tensors["run"], into=rest_into,
                                  prefix="run")
    except (KeyError, ValueError, RuntimeError) as exc:
        raise CheckpointError(f"checkpoint {ckpt.path.name} does not fit this run: {exc}"
                              ) from None
    # replay the reset that followed the checkpointed episode: the proposer chooses the next
    # behaviour goal with the restored generators and the networks it saw then
    for vec in (agent.env, eval_env):
        dummy_of(vec)._reset_seeds()
    norm = find_normaliser(agent.env)
    if (norm is None) != (episode.get("normaliser") is None):
        raise CheckpointError(f"checkpoint {ckpt.path.name} does not fit this run: it was "
                              f"written {'with' if norm is None else 'without'} the input "
                              "normaliser (normalize)")
    if norm is not None:
        try:
            set_normaliser_state(norm, episode["normaliser"])
        except ValueError as exc:
            raise CheckpointError(f"checkpoint {ckpt.path.name} does not fit this run: {exc}"
                                  ) from None
    _set_global_rngs(episode["rngs"])
    seen = episode["buffer_seen"]
    pos, full = buffer.pos, buffer.full
    newest = {k: v[seen["pos"]].copy() for k, v in buffer.observations.items()}
    buffer.pos, buffer.full = seen["pos"], seen["full"]
    for k, v in buffer.observations.items():
        v[seen["pos"]] = seen["row"][k]
    model._last_obs = agent.env.reset()  # type: ignore[assignment]
    if norm is not None:   # what SB3's _setup_learn sets after its own reset
        model._last_original_obs = norm.get_original_obs()
    for k, v in buffer.observations.items():
        v[seen["pos"]] = newest[k]
    buffer.pos, buffer.full = pos, full
    model._last_episode_starts = np.ones((agent.env.num_envs,), dtype=bool)
    try:
        restore_model(model, state["model"], tensors["model"])   # after the gradient steps
    except (KeyError, ValueError, RuntimeError) as exc:
        raise CheckpointError(f"checkpoint {ckpt.path.name} does not fit this run: {exc}"
                              ) from None
    for name, value in rest["buffer_extra"].items():
        setattr(buffer, name, value)
    parts.set_callback_state(state["callbacks"])
    logger = model.logger
    logger.name_to_value.clear()
    logger.name_to_value.update(rest["logger"]["values"])
    logger.name_to_count.clear()
    logger.name_to_count.update(rest["logger"]["counts"])
    logger.name_to_excluded.clear()
    logger.name_to_excluded.update(rest["logger"]["excluded"])
    if checkpointer is not None:
        checkpointer.next_due = state["checkpointer"]["next_due"]
        checkpointer.elapsed_before = float(state["elapsed"])
    _set_global_rngs(rest["rngs"])
    return state


def finishes_run(ckpt: Checkpoint, steps: int, run_dir: Path) -> bool:
    """Whether resuming ``ckpt`` to ``steps`` only has the final files to write: the run has
    no ``summary.json`` and ``ckpt`` was written at the end of training to that budget (its
    final save failed, e.g. on a full disk, or the process died during it)."""
    return (not (Path(run_dir) / "summary.json").is_file()
            and ckpt.step >= steps == int(ckpt.state.get("target_steps", -1)))


def signal_name(signum: int) -> str:
    """``SIGINT`` / ``SIGTERM`` for messages."""
    return signal.Signals(signum).name
