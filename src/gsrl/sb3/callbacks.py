"""SB3 callbacks: per-episode goal statistics and evaluation reporting."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback

from gsrl.core.replay_goals import replay_goal_report
from gsrl.core.route_values import route_value_report
from gsrl.proposers.base import GoalProposer, ValueFunction
from gsrl.proposers.graph_feed import GraphFeed
from gsrl.sb3.her_buffer import GoalHerReplayBuffer

EVAL_STREAM = 1
"""stream id of the main evaluation env's seed (:func:`evaluation_seed`)"""
POLICY_EVAL_STREAM = 2
"""stream id of :class:`PolicyEvalCallback`'s seeds"""


def evaluation_seed(run_seed: int, stream: int, *keys: int) -> int:
    """The base seed of an evaluation VecEnv (SB3 seeds its env ``i`` with ``base + i``):
    32 bits drawn from ``numpy.random.SeedSequence([run_seed, stream, *keys])``.

    Drawn rather than offset: with ``base = run_seed + const`` the 10 evaluation envs of seeds
    ``s`` and ``s + 1`` (``base + 0 .. 9``) would share 9 seeds, i.e. play 9 of their 10 test
    episodes on the same tasks, so the seeds' evaluations would not be independent.

    :param run_seed: the run's seed
    :param stream: which evaluation (:data:`EVAL_STREAM`, :data:`POLICY_EVAL_STREAM`)
    :param keys: more integers that must give another base (e.g. the evaluation's step)
    """
    ints = [int(run_seed), int(stream), *(int(k) for k in keys)]
    if min(ints) < 0:
        raise ValueError(f"evaluation_seed needs non-negative integers, got {ints}")
    return int(np.random.SeedSequence(ints).generate_state(1, np.uint32)[0])


class EpisodeStatsCallback(BaseCallback):
    """Log, per finished training episode (averaged between dumps):

    - ``goal/reached``: the behaviour goal was reached at the last step;
    - ``goal/reached_any``: it was reached at some step; ``goal/reached_at``: the first such
      step (mean over the episodes that reached it);
    - ``goal/distance_to_target``: straight-line distance from the behaviour goal to the real
      target; ``goal/graph_distance_to_target``, ``goal/is_s_last``, ``goal/on_boundary``:
      where the goal lay on the map when it was chosen
      (:meth:`~gsrl.proposers.graph_feed.GraphFeed.goal_report`);
    - ``graph/new_nodes``: graph nodes the episode discovered;
    - ``rollout/target_success``: the real target was reached at the last step;
    - ``rollout/episodes``: episodes so far;
    - ``graph/nodes``, ``graph/edges``, ``graph/boundary`` from the graph feed (App. F.5);
    - the proposer's per-episode figures (GSRL: ``goal/group``, ``goal/selector_hit``,
      ``goal/selector_loss``, ...);
    - ``related/episodes``: episodes related to the last update phase's anchors (GSRL);
    - ``rollout/pursued_target_success``: real-target success of the episodes whose behaviour
      goal was the real target (every HER episode; GSRL's ``gsrl.target_share`` episodes);
    - ``rollout/target_reached_any`` and ``rollout/pursued_target_reached_any``: the same two
      with the real target reached at *some* step (an episode that reaches it and drifts off
      with exploration noise, or goes exploring beyond it, counts);
    - with ``values``: ``route/hops``, ``route/value_start``, ``route/value_bound``,
      ``route/value_rise``: the critic's value of the episode's real target along the map's
      shortest route to it from the start cell (that of the episode the VecEnv has just
      reset), when the target's cell is on the map (:mod:`gsrl.core.route_values`);
    - ``replay/target_goal_share``, ``replay/route_goal_share``: of the desired goals the
      critic was trained on in the last update phase (the batches after the previous
      episode, relabelled goals included:
      :meth:`~gsrl.sb3.her_buffer.GoalHerReplayBuffer.phase_goals`), the share whose cell is
      the episode's real target's, and the share on the map's shortest route to it from the
      start cell (the same route as ``route/``; logged when there is one)
      (:mod:`gsrl.core.replay_goals`).

    Reads the infos written by :class:`gsrl.sb3.wrappers.BehaviourGoalWrapper`.

    :param feed: the run's graph feed (``None``: no graph statistics)
    :param proposer: the run's goal proposer (its ``stats`` dict is logged, if any)
    :param values: the critic's value function (:func:`gsrl.sb3.agents.value_function`);
        ``None``: no ``route/`` figures
    :param gamma: the discount, for ``route/value_bound``
    """

    def __init__(self, feed: GraphFeed | None = None, proposer: GoalProposer | None = None,
                 values: ValueFunction | None = None, gamma: float = 0.98) -> None:
        super().__init__()
        self.episodes = 0
        self.feed = feed
        self.proposer = proposer
        self.values = values
        self.gamma = float(gamma)

    def _on_step(self) -> bool:
        dones = self.locals["dones"]
        infos = self.locals["infos"]
        for i in np.flatnonzero(dones):
            info = infos[i]
            self.episodes += 1
            self.logger.record_mean("goal/reached", float(info.get("is_success", 0.0)))
            reached_at = info.get("behaviour_goal_reached_at")
            if reached_at is not None:
                self.logger.record_mean("goal/reached_any", float(reached_at > 0))
                if reached_at > 0:
                    self.logger.record_mean("goal/reached_at", float(reached_at))
            for key, value in info.get("goal_report", {}).items():
                if np.isfinite(value):   # a mean over the goals it is known for
                    self.logger.record_mean(key, value)
            target_success = float(info.get("target_success", info.get("is_success", 0.0)))
            self.logger.record_mean("rollout/target_success", target_success)
            target_reached_at = info.get("target_reached_at")
            reached_any = None if target_reached_at is None else float(target_reached_at > 0)
            if reached_any is not None:
                self.logger.record_mean("rollout/target_reached_any", reached_any)
            if info.get("pursued_target"):
                self.logger.record_mean("rollout/pursued_target_success", target_success)
                if reached_any is not None:
                    self.logger.record_mean("rollout/pursued_target_reached_any", reached_any)
            if self.feed is not None and "target_goal" in info:
                target = np.asarray(info["target_goal"], dtype=np.float64)
                route = self.feed.route_cells(target)   # one BFS for both reports
                if self.values is not None:
                    self._record_route(target, route)
                self._record_replay(target, route)
            if "behaviour_goal" in info and "target_goal" in info:
                d = float(np.linalg.norm(np.asarray(info["behaviour_goal"])
                                         - np.asarray(info["target_goal"])))
                self.logger.record_mean("goal/distance_to_target", d)
            self.logger.record("rollout/episodes", self.episodes)
            if self.feed is not None:
                for key, value in self.feed.stats().items():
                    if key == "graph/new_nodes":   # per episode: a mean between dumps
                        self.logger.record_mean(key, value)
                    else:
                        self.logger.record(key, value)
            for key, value in getattr(self.proposer, "stats", {}).items():
                self.logger.record_mean(key, value)
            buffer = getattr(self.model, "replay_buffer", None)
            related = getattr(buffer, "last_related_episodes", None)
            if related is not None:
                self.logger.record_mean("related/episodes", float(related))
        return True

    def _record_replay(self, target: np.ndarray, route: list[int] | None) -> None:
        assert self.feed is not None
        buffer = getattr(self.model, "replay_buffer", None)
        if not isinstance(buffer, GoalHerReplayBuffer):
            return
        goals = buffer.phase_goals()
        if len(goals) == 0:   # no update phase yet (learning_starts)
            return
        phi = self.feed.discretiser
        report = replay_goal_report(np.asarray(phi(goals)),
                                    int(phi(target.reshape(-1))), route)
        for key, value in report.items():
            self.logger.record_mean(key, value)

    def _record_route(self, target: np.ndarray, cells: list[int] | None) -> None:
        assert self.feed is not None and self.values is not None
        route = self.feed.route_points(cells)
        if route is None:
            return
        obs, ag = route
        values = self.values(obs, ag, np.repeat(target.reshape(1, -1), len(ag), axis=0))
        if np.all(np.isfinite(values)):
            for key, value in route_value_report(values, self.gamma).items():
                self.logger.record_mean(key, value)


class EvalReporter(BaseCallback):
    """Runs after each evaluation of an :class:`EvalCallback` (``callback_after_eval``):
    keeps the history of ``(env steps, success rate)`` and reports it to ``report``.

    :param report: called with ``(timesteps, success_rate, seconds since start)``
    """

    def __init__(self, report: Callable[[int, float, float], None] | None = None):
        super().__init__()
        self.report = report
        self.history: list[tuple[int, float]] = []
        self._start = time.perf_counter()

    def _on_step(self) -> bool:
        parent = self.parent
        assert isinstance(parent, EvalCallback)
        successes = parent.evaluations_successes[-1] if parent.evaluations_successes else []
        rate = float(np.mean(successes)) if len(successes) else float("nan")
        self.history.append((int(self.num_timesteps), rate))
        if self.report is not None:
            self.report(int(self.num_timesteps), rate, time.perf_counter() - self._start)
        return True


POLICY_PREFIX = "eval_policy/"
"""Log prefix of :class:`PolicyEvalCallback`'s figures (``eval_policy/success_rate``, ...)."""


class _RenamedLogger:
    """The figures an :class:`EvalCallback` records, under ``eval_policy/`` instead of
    ``eval/``, into the run's logger; its ``dump`` is left to the main evaluation."""

    def __init__(self, logger: Any):
        self._logger = logger

    def record(self, key: str, value: Any, exclude: Any = None) -> None:
        if key.startswith("eval/"):
            key = POLICY_PREFIX + key[len("eval/"):]
        self._logger.record(key, value, exclude)

    def dump(self, step: int = 0) -> None:
        """The main evaluation, right after this one, writes the row."""


class PolicyEvalCallback(EvalCallback):
    """Evaluate the policy alone, beside an evaluation that plans at test time.

    A run whose evaluation env plans (MAP's ``map.eval_planner``, GSRL's
    ``gsrl.eval_waypoints``) reports ``eval/success_rate`` *with* the planner; this callback
    plays the same number of episodes on the plain evaluation env at the same steps and logs
    ``eval_policy/success_rate`` (and ``mean_reward``, ``mean_ep_length``) in the same
    ``progress.csv`` row, so the policy's own progress is never hidden by the planner. Put it
    *before* the main :class:`EvalCallback` in the callback list.

    Its env is reseeded with ``evaluation_seed(seed, POLICY_EVAL_STREAM, n_calls)`` before
    each evaluation, so its episodes are a function of the run's seed, the model and the step
    only: it needs no random state in checkpoints and draws nothing from training's random
    streams (acting is deterministic).

    :param seed: the run's seed
    """

    def __init__(self, eval_env: Any, seed: int, **kwargs: Any):
        super().__init__(eval_env, log_path=None, verbose=0, **kwargs)
        self.seed = int(seed)

    @property
    def logger(self) -> Any:
        return _RenamedLogger(self.model.logger)

    def _on_step(self) -> bool:
        if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
            self.eval_env.seed(evaluation_seed(self.seed, POLICY_EVAL_STREAM, self.n_calls))
        return super()._on_step()
