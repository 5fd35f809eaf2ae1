"""Build a GSRL (or HER) agent for any Gymnasium GoalEnv: the public entry point.

>>> from gsrl.agent import make_agent                                  # doctest: +SKIP
>>> from gsrl.config import TrainConfig
>>> agent = make_agent(lambda: gym.make("PointMaze-U-Far"), TrainConfig(algo="gsrl"),
...                    goal_low=[0, 0], goal_high=[15, 15], max_step=1.0)
>>> agent.model.learn(20_000)

The pieces are wired as docs/design.md ("One training episode") says: the env is wrapped by a
:class:`~gsrl.sb3.wrappers.BehaviourGoalWrapper` whose goal proposer picks each episode's
behaviour goal and whose :class:`~gsrl.proposers.graph_feed.GraphFeed` grows the transition
graph; the SB3 model (DDPG/TD3/SAC or DQN) uses a HER replay buffer (GSRL: the related-
experience subclass); the proposer gets the model's critic as its value function.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3 import HerReplayBuffer
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from gsrl.baselines._buffer import buffer_source
from gsrl.baselines.cher import CHERReplayBuffer
from gsrl.baselines.goalgan import LSGAN, GoalGANProposer
from gsrl.baselines.map import LandmarkPlanner, PlannerWrapper, planner_from_config, pool_hook
from gsrl.baselines.mega import AdaptiveCutoff, GoExploreWrapper, MEGAProposer
from gsrl.config import ConfigError, TrainConfig
from gsrl.core.certainty import GoodTuringCertainty
from gsrl.core.discretiser import UniformDiscretiser
from gsrl.core.graph import TransitionGraph
from gsrl.core.groups import N_GROUP_FEATURES
from gsrl.envs.presets import EnvPreset, builtin_preset, get_preset, make_env
from gsrl.proposers.base import EnvGoalProposer, GoalProposer
from gsrl.proposers.graph_feed import GraphFeed
from gsrl.proposers.gsrl import GSRLProposer
from gsrl.proposers.parts import Part, build_parts, graph_certainty, parts_eval_wrapper
from gsrl.sb3.agents import make_model, resolve_backbone, value_function
from gsrl.sb3.buffers import RelatedHerReplayBuffer
from gsrl.sb3.guards import FiniteCheckWrapper
from gsrl.sb3.her_buffer import GoalHerReplayBuffer
from gsrl.sb3.her_update import sparse_reward_levels
from gsrl.sb3.map_bound import MapValueBound
from gsrl.sb3.normalize import GoalVecNormalize
from gsrl.sb3.wrappers import BehaviourGoalWrapper, EpisodeEndHook, radius_success
from gsrl.selector import GroupSelector


@dataclass
class Agent:
    """A ready-to-learn agent: the SB3 model and the GSRL pieces around it."""

    model: OffPolicyAlgorithm
    proposer: GoalProposer
    feed: GraphFeed | None
    env: VecEnv
    """the training VecEnv: a DummyVecEnv, inside a GoalVecNormalize with ``normalize``"""
    eval_wrapper: Callable[[gym.Env], gym.Env] | None = None
    """wraps the evaluation env (e.g. a planner that sets subgoals); None: evaluate as is"""
    episode_end: EpisodeEndHook | None = None
    """the training env's outermost gsrl wrapper (checkpoints between episodes)"""
    base_env: gym.Env | None = None
    """the unwrapped training env (its random state is checkpointed)"""
    reward_levels: tuple[float, float] = (-1.0, 0.0)
    """``(failure, success)`` rewards of the env (TD-target bounds, value conversion)"""
    config: TrainConfig = field(default_factory=TrainConfig)
    """the resolved configuration the agent was built with (:func:`make_agent`)"""


def check_goal_env(env: gym.Env) -> None:
    """:raises ConfigError: ``env`` is not a goal-conditioned env (a Dict observation with
    ``observation``, ``achieved_goal`` and ``desired_goal``, and ``compute_reward``)"""
    space = env.observation_space
    keys = ("observation", "achieved_goal", "desired_goal")
    name = env.spec.id if env.spec is not None else type(env.unwrapped).__name__
    if not isinstance(space, spaces.Dict) or any(k not in space.spaces for k in keys):
        raise ConfigError(f"env {name!r} is not a GoalEnv: its observation must be a Dict with "
                          f"keys {', '.join(keys)}")
    if not callable(getattr(env.unwrapped, "compute_reward", None)):
        raise ConfigError(f"env {name!r} is not a GoalEnv: it has no compute_reward()")


def goal_bounds(env: gym.Env, goal_low: Sequence[float] | None = None,
                goal_high: Sequence[float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Goal-space bounds for the discretiser: given explicitly, else the env's finite
    ``achieved_goal`` observation bounds.

    :raises ConfigError: no bounds given and the env's are infinite
    """
    space = env.observation_space
    if not isinstance(space, spaces.Dict) or "achieved_goal" not in space.spaces:
        raise ConfigError("the env is not a GoalEnv (no 'achieved_goal' in a Dict observation)")
    box = space.spaces["achieved_goal"]
    assert isinstance(box, spaces.Box)
    if goal_low is not None and goal_high is not None:
        low, high = np.asarray(goal_low, np.float64), np.asarray(goal_high, np.float64)
        if low.shape != box.shape or high.shape != box.shape:
            raise ConfigError(f"goal bounds of shape {low.shape} and {high.shape} for goals of "
                              f"shape {box.shape}")
        return low, high
    low, high = np.asarray(box.low, np.float64), np.asarray(box.high, np.float64)
    if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
        raise ConfigError("the env's achieved_goal space is unbounded; give the discretiser "
                          "bounds (goal_low/goal_high) explicitly")
    return low, high


def make_feed(config: TrainConfig, env: gym.Env, goal_low: Sequence[float] | None = None,
              goal_high: Sequence[float] | None = None, max_step: float | None = None,
              exact_cells: bool = False, bins: Sequence[int] = (),
              certainty: GoodTuringCertainty | None = None) -> GraphFeed:
    """The discretiser ``phi`` (K = ``gsrl.bins`` per dimension; one bin per cell for
    ``exact_cells``) and an empty transition graph with Def. 1's ``|A|``.

    :param max_step: largest per-axis goal change in one step (continuous ``|A|``)
    :param bins: per-dimension K fixed by the env (0: ``gsrl.bins``); empty: none fixed
    :param certainty: the graph's certainty estimator (a part's,
        :func:`gsrl.proposers.parts.graph_certainty`); ``None``: Def. 1's
    """
    low, high = goal_bounds(env, goal_low, goal_high)
    if exact_cells:
        k: Any = np.rint(high - low).astype(np.int64)
    elif bins:
        if len(bins) != len(low):
            raise ConfigError(f"the env fixes K for {len(bins)} goal dimensions, its goals "
                              f"have {len(low)}")
        k = np.array([config.gsrl.bins if b == 0 else b for b in bins], dtype=np.int64)
    else:
        k = config.gsrl.bins
    try:
        phi = UniformDiscretiser(low, high, k)
    except ValueError as exc:
        raise ConfigError(f"discretiser: {exc}") from None
    rule: Literal["degree"] | GoodTuringCertainty = "degree" if certainty is None else certainty
    if isinstance(env.action_space, spaces.Discrete):
        graph = TransitionGraph("discrete", n_actions=int(env.action_space.n), certainty=rule)
        return GraphFeed(phi, graph, discrete_actions=True)
    degree = config.gsrl.max_degree
    if degree == 0:
        degree = 3 ** phi.dim
    elif degree == -1:
        if max_step is None:
            raise ConfigError("gsrl.max_degree=-1 needs the env's max_step (largest goal "
                              "change per step); give gsrl.max_degree explicitly instead")
        degree = phi.max_degree(max_step)
    return GraphFeed(phi, TransitionGraph("continuous", max_degree=degree, certainty=rule),
                     discrete_actions=False)


def make_agent(env: str | gym.Env | Callable[[], gym.Env], config: TrainConfig, *,
               goal_low: Sequence[float] | None = None,
               goal_high: Sequence[float] | None = None, max_step: float | None = None,
               exact_cells: bool | None = None, bins: Sequence[int] | None = None) -> Agent:
    """Build the agent of ``config.algo`` on a goal env: ``gsrl``, ``her``, or a baseline
    (``cher``: CHER's buffer; ``goalgan``, ``mega``: their goal proposers; ``map``: HER
    training and MAP's landmark planner on the evaluation env, and on the training env with
    ``map.train_planner``). Every method runs on discrete (DQN) and continuous actions.

    The configuration is resolved first (:func:`gsrl.resolve.resolve_config`): with an env id,
    exactly as ``gsrl train --env ID`` resolves it (the env's recipe, the GSRL variant, the
    env preset's goal bounds, ``|A|``, K and step size); with an env object of a built-in id
    the same, with the env's own episode length; with any other env, the ``generic`` recipe
    and the env's own bounds. :attr:`Agent.config` is what was resolved.

    :param env: a gsrl env id (``"PointMaze-U-Far"``, ``"FetchPush"``, see ``gsrl envs``), a
        Gymnasium GoalEnv, or a function making one (used for one training env)
    :param config: the run configuration (its empty keys are resolved)
    :param goal_low: discretiser bounds (default: the env preset's, else the env's
        ``achieved_goal`` space)
    :param goal_high: see ``goal_low``
    :param max_step: largest per-axis goal change per step, for continuous ``|A|`` and MAP's
        distance floor (``map.distance_floor``; default: the preset's; no floor when None)
    :param exact_cells: one discretiser bin per unit cell (grid envs; GoalGAN's goals are
        then whole cells); default: the preset's
    :param bins: per-dimension K fixed by the env, 0 = ``gsrl.bins`` (e.g. ``(0, 0, 2)``);
        default: the preset's
    :raises ConfigError: a bad setting, an env that is not a GoalEnv, or an env object whose
        episode length is not the resolved ``train_episode_steps``
    """
    from gsrl.resolve import resolve_config

    if isinstance(env, str):
        config = resolve_config(dataclasses.replace(config, env=env))
        base: Any = make_env(config.env, max_episode_steps=config.train_episode_steps)
        preset: EnvPreset | None = get_preset(config.env)
    else:
        base = env() if callable(env) and not isinstance(env, gym.Env) else env
        if not isinstance(base, gym.Env):
            raise ConfigError(f"make_agent needs a gymnasium.Env or an env id, got "
                              f"{type(base).__name__}")
        config, preset = _resolve_for_env(config, base)
    check_goal_env(base)
    if preset is not None:
        goal_low = goal_low if goal_low is not None else (config.goal_low or None)
        goal_high = goal_high if goal_high is not None else (config.goal_high or None)
        max_step = max_step if max_step is not None else preset.max_step
        exact_cells = preset.exact_cells if exact_cells is None else exact_cells
        bins = preset.bins if bins is None else bins
    horizon = base.spec.max_episode_steps if base.spec is not None else None
    if horizon and config.buffer_size <= horizon:
        raise ConfigError(f"buffer_size={config.buffer_size}: the replay buffer must hold more "
                          f"than one episode (allowed: > {horizon})")
    return _build(base, config, goal_low, goal_high, max_step, bool(exact_cells), bins or ())


def _resolve_for_env(config: TrainConfig, env: gym.Env) -> tuple[TrainConfig, EnvPreset | None]:
    """``config`` resolved for an env object: by its preset when its id is a built-in one
    (the env's own episode length must be the recipe's), else with the generic recipe."""
    from gsrl.resolve import resolve_config

    horizon = env.spec.max_episode_steps if env.spec is not None else None
    preset = builtin_preset(env.spec.id) if env.spec is not None else None
    if preset is None:
        steps = config.train_episode_steps or horizon or 200
        config = dataclasses.replace(
            config, train_episode_steps=steps,
            eval_episode_steps=config.eval_episode_steps or steps)
        discrete = isinstance(env.action_space, spaces.Discrete)
        return resolve_config(config, None, discrete_actions=discrete), None
    config = resolve_config(dataclasses.replace(config, env=preset.env_id), preset)
    if horizon and horizon != config.train_episode_steps:
        raise ConfigError(f"{preset.env_id} trains {config.train_episode_steps}-step episodes "
                          f"(its recipe), the env given has {horizon}: pass the env id "
                          f"{preset.env_id!r} to make_agent, or set train_episode_steps="
                          f"{horizon}")
    return config, preset


def _build(base: gym.Env, config: TrainConfig, goal_low: Sequence[float] | None,
           goal_high: Sequence[float] | None, max_step: float | None, exact_cells: bool,
           bins: Sequence[int]) -> Agent:
    """The agent of a resolved ``config`` on the env ``base`` (see :func:`make_agent`)."""
    want_graph = config.algo == "gsrl" or config.graph_stats or config.value_bound == "map"
    # GSRL's mechanisms beyond the paper; the certainty part shapes any run's graph
    parts = build_parts(config)
    feed = make_feed(config, base, goal_low, goal_high, max_step, exact_cells, bins,
                     graph_certainty(parts)) if want_graph else None
    gsrl_parts: list[Part] = parts if config.algo == "gsrl" else []
    proposer: GoalProposer
    buffer_class: type[HerReplayBuffer] = GoalHerReplayBuffer
    buffer_kwargs: dict[str, Any] = {}
    if config.algo == "gsrl":
        assert feed is not None
        g = config.gsrl
        selector = GroupSelector(N_GROUP_FEATURES, embed_dim=g.selector_embed_dim,
                                 hidden=g.selector_hidden, lr=g.selector_lr, l2=g.selector_l2,
                                 buffer_size=g.selector_buffer, batch_size=g.selector_batch,
                                 eps_decay_labels=g.epsilon_labels, seed=config.seed)
        mode: Literal["uncertain", "neighbour"] = (
            "neighbour" if g.group_mode == "neighbour" else "uncertain")
        proposer = GSRLProposer(feed, selector, mode, g.n_groups, g.selector_steps, gsrl_parts)
        buffer_class = RelatedHerReplayBuffer
        buffer_kwargs = {"feed": feed, "related_fraction": g.related_fraction,
                         "related_anchor": g.related_anchor}
    elif config.algo == "cher":
        proposer = EnvGoalProposer()
        c = config.cher
        buffer_class = CHERReplayBuffer
        buffer_kwargs = {"candidate_factor": c.candidate_factor, "subset_size": c.subset_size,
                         "lambda_start": c.lambda_start, "lambda_growth": c.lambda_growth,
                         "proximity": c.proximity}
    elif config.algo == "mega":
        e = config.mega
        horizon = base.spec.max_episode_steps if base.spec and base.spec.max_episode_steps \
            else 200
        cutoff = AdaptiveCutoff(e.initial_cutoff, config.gamma, int(horizon), e.cutoff_low,
                                e.cutoff_high, e.cutoff_window)
        proposer = MEGAProposer(cutoff, e.candidates, e.kde_samples, e.bandwidth,
                                seed=config.seed + 1)
    elif config.algo == "goalgan":
        proposer = _goalgan_proposer(config, base, goal_low, goal_high, exact_cells)
    else:  # her, map: the env's own goals
        proposer = EnvGoalProposer()
    planner = planner_from_config(config, seed_offset=2, max_step=max_step) \
        if config.algo == "map" else None

    go_explore: list[GoExploreWrapper] = []
    hooks: list[EpisodeEndHook] = []

    def build_train_env() -> gym.Env:
        # NaN/inf in observations or rewards stop the run before the graph or buffer see them
        behaviour = BehaviourGoalWrapper(
            FiniteCheckWrapper(base), proposer, feed,
            success=radius_success(config.behaviour_radius) if config.behaviour_radius > 0
            else None)
        env: gym.Env = behaviour
        if planner is not None and config.map.train_planner:
            env = PlannerWrapper(env, planner, config.map.replan_every, relabel_reward=True)
        for part in gsrl_parts:  # GSRL beyond the paper: waypoints, go-explore
            env = part.wrap_train(env, behaviour)
        if isinstance(proposer, MEGAProposer) and config.mega.go_explore > 0:
            env = GoExploreWrapper(env, config.mega.go_explore, proposer.report_reached)
            proposer.outcomes_from_wrapper = True  # success = reached at any step (mrl)
            go_explore.append(env)
        hooks.append(EpisodeEndHook(env))
        return Monitor(hooks[-1])

    vec_env: VecEnv = DummyVecEnv([build_train_env])
    try:
        resolve_backbone(config, vec_env.action_space)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    if config.normalize:   # HER's input normaliser; the graph and proposers stay raw (inside)
        vec_env = GoalVecNormalize(vec_env, clip=config.normalize_clip)
    if config.reward_radius > 0:   # the training reward's own radius (success keeps its own)
        if not hasattr(base.unwrapped, "reward_threshold"):
            raise ConfigError(f"reward_radius={config.reward_radius}: the env "
                              f"{type(base.unwrapped).__name__} has no reward_threshold")
        base.unwrapped.reward_threshold = float(config.reward_radius)  # type: ignore[attr-defined]
    if getattr(base.unwrapped, "end_upside_down", "never") == "terminate" \
            and not config.absorbing_terminals:
        raise ConfigError(f"{type(base.unwrapped).__name__} terminates an episode where the "
                          "ant turns upside down (end_upside_down='terminate'), which needs "
                          "absorbing_terminals=true (DDPG/TD3): SB3's target values a terminal "
                          "state at 0, the best value of -1/0 rewards")
    levels = sparse_reward_levels(base)
    if config.value_bound == "map":   # the map's bound on the critic's targets, any method
        assert feed is not None
        if not issubclass(buffer_class, GoalHerReplayBuffer):
            raise ConfigError(f"value_bound=map needs a GoalHerReplayBuffer, not "
                              f"{buffer_class.__name__}")
        buffer_kwargs["value_bound"] = MapValueBound(feed, config.gamma,
                                                     config.value_bound_slack, levels)
    try:
        model = make_model(config, vec_env, buffer_class, buffer_kwargs,
                           reward_levels=levels)
    except MemoryError as exc:
        raise ConfigError(f"buffer_size={config.buffer_size}: cannot allocate the replay "
                          f"buffer ({exc or 'out of memory'})") from None
    # verbose=0 logs nowhere; without a logger of its own SB3's learn() would still make an
    # empty /tmp/SB3-<time> directory per call (`gsrl train` sets its run directory's logger)
    model.set_logger(Logger(folder=None, output_formats=[]))
    if go_explore:  # MEGA: random actions once the behaviour goal has been reached
        model.extra_random_prob = go_explore[0].random_prob  # type: ignore[attr-defined]
    for part in gsrl_parts:  # GSRL's go-explore: the same
        part.attach(model)
    value_fn = value_function(model, levels)
    proposer.set_value_function(value_fn)
    buffer = model.replay_buffer
    assert isinstance(buffer, HerReplayBuffer)
    if isinstance(proposer, (MEGAProposer, GoalGANProposer)):
        proposer.set_state_source(buffer_source(buffer))
    eval_wrapper: Callable[[gym.Env], gym.Env] | None = None
    if planner is not None:
        planner.value_fn = value_fn
        planner.source = buffer_source(buffer)
        # the pool of states the planner needs at `gsrl eval`, saved in model.zip
        model.before_save = [pool_hook(buffer,  # type: ignore[attr-defined]
                                       config.map.saved_pool, config.seed)]
        if config.map.eval_planner:
            eval_wrapper = map_eval_wrapper(config, planner)
    if gsrl_parts:  # GSRL beyond the paper: test-time planning on the training graph
        assert feed is not None
        eval_wrapper = parts_eval_wrapper(gsrl_parts, feed)
    return Agent(model, proposer, feed, vec_env, eval_wrapper, hooks[0], base, levels,
                 config)


def map_eval_wrapper(config: TrainConfig, planner: LandmarkPlanner
                     ) -> Callable[[gym.Env], gym.Env]:
    """MAP's test-time planning: wrap an evaluation env so the policy sees the planner's
    subgoals while success and reward stay those of the real target.

    The evaluation planner shares the training planner's critic and states but has its own
    generator, so evaluation does not perturb training's random stream; each evaluation env
    (``eval_envs``) gets its own planner and generator.
    """
    built = itertools.count()

    def wrap(env: gym.Env) -> gym.Env:
        own = planner_from_config(config, planner.value_fn, planner.source,
                                  seed_offset=3 + 1000 * next(built), max_step=planner.max_step)
        return PlannerWrapper(env, own, config.map.replan_every, relabel_reward=False)

    return wrap


def _goalgan_proposer(config: TrainConfig, env: gym.Env, goal_low: Sequence[float] | None,
                      goal_high: Sequence[float] | None, exact_cells: bool) -> GoalGANProposer:
    gg = config.goalgan
    low, high = goal_bounds(env, goal_low, goal_high)
    if exact_cells:  # grid envs: bounds are cell edges (-0.5, W - 0.5); goals are cell centres
        low, high = np.ceil(low), np.floor(high)
    gan = LSGAN(len(low), gg.noise_size, gg.generator_layers, gg.discriminator_layers, gg.lr,
                gg.batch_size, seed=config.seed + 4)
    return GoalGANProposer(low, high, gan, gg.new_goals, gg.old_goals, gg.attempts, gg.r_min,
                           gg.r_max, gg.goal_noise, gg.collection_eps,
                           (gg.outer_iters, gg.discriminator_iters, gg.generator_iters),
                           gg.pretrain_samples, pretrain=gg.pretrain,
                           pretrain_after=min(gg.pretrain_samples, config.learning_starts),
                           pretrain_iters=(gg.pretrain_outer_iters, gg.discriminator_iters,
                                           gg.generator_iters),
                           label_reached=gg.label_reached, label_rounds=gg.label_rounds,
                           wide_noise=gg.wide_noise, wide_rounds=gg.wide_rounds,
                           train_without_goid=gg.train_without_goid,
                           round_goals=exact_cells, seed=config.seed + 5)
