"""Build a GSRL (or HER) agent for any Gymnasium GoalEnv: the public entry point.

>>> from gsrl.agent import make_agent                                  # doctest: +SKIP
>>> from gsrl.config import TrainConfig
>>> agent = make_agent(lambda: gym.make("PointMaze-U-Far"), TrainConfig(algo="gsrl"),
...                    goal_low=[0, 0], goal_high=[15, 15], max_step=1.0)
>>> agent.model.learn(20_000)

The pieces are wired as DESIGN.md §3 says: the env is wrapped by a
:class:`~gsrl.sb3.wrappers.BehaviourGoalWrapper` whose goal proposer picks each episode's
behaviour goal and whose :class:`~gsrl.proposers.graph_feed.GraphFeed` grows the transition
graph; the SB3 model (DDPG/TD3/SAC or DQN) uses a HER replay buffer (GSRL: the related-
experience subclass); the proposer gets the model's critic as its value function.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3 import HerReplayBuffer
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.vec_env import DummyVecEnv

from gsrl.config import ConfigError, TrainConfig
from gsrl.core.discretiser import UniformDiscretiser
from gsrl.core.graph import TransitionGraph
from gsrl.core.groups import N_GROUP_FEATURES
from gsrl.proposers.base import EnvGoalProposer, GoalProposer
from gsrl.proposers.graph_feed import GraphFeed
from gsrl.proposers.gsrl import GSRLProposer
from gsrl.sb3.agents import make_model, resolve_backbone, value_function
from gsrl.sb3.buffers import RelatedHerReplayBuffer
from gsrl.sb3.wrappers import BehaviourGoalWrapper
from gsrl.selector import GroupSelector


@dataclass
class Agent:
    """A ready-to-learn agent: the SB3 model and the GSRL pieces around it."""

    model: OffPolicyAlgorithm
    proposer: GoalProposer
    feed: GraphFeed | None
    env: DummyVecEnv
    eval_wrapper: Callable[[gym.Env], gym.Env] | None = None
    """wraps the evaluation env (e.g. a planner that sets subgoals); None: evaluate as is"""


def goal_bounds(env: gym.Env, goal_low: Sequence[float] | None = None,
                goal_high: Sequence[float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Goal-space bounds for the discretiser: given explicitly, else the env's finite
    ``achieved_goal`` observation bounds.

    :raises ConfigError: no bounds given and the env's are infinite
    """
    if goal_low is not None and goal_high is not None:
        return np.asarray(goal_low, dtype=np.float64), np.asarray(goal_high, dtype=np.float64)
    space = env.observation_space
    if not isinstance(space, spaces.Dict) or "achieved_goal" not in space.spaces:
        raise ConfigError("the env is not a GoalEnv (no 'achieved_goal' in a Dict observation)")
    box = space.spaces["achieved_goal"]
    assert isinstance(box, spaces.Box)
    low, high = np.asarray(box.low, np.float64), np.asarray(box.high, np.float64)
    if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
        raise ConfigError("the env's achieved_goal space is unbounded; give the discretiser "
                          "bounds (goal_low/goal_high) explicitly")
    return low, high


def make_feed(config: TrainConfig, env: gym.Env, goal_low: Sequence[float] | None = None,
              goal_high: Sequence[float] | None = None, max_step: float | None = None,
              exact_cells: bool = False) -> GraphFeed:
    """The discretiser ``phi`` (K = ``gsrl.bins`` per dimension; one bin per cell for
    ``exact_cells``) and an empty transition graph with Def. 1's ``|A|``.

    :param max_step: largest per-axis goal change in one step (continuous ``|A|``)
    """
    low, high = goal_bounds(env, goal_low, goal_high)
    if exact_cells:
        bins: Any = np.rint(high - low).astype(np.int64)
    else:
        bins = config.gsrl.bins
    try:
        phi = UniformDiscretiser(low, high, bins)
    except ValueError as exc:
        raise ConfigError(f"discretiser: {exc}") from None
    if isinstance(env.action_space, spaces.Discrete):
        graph = TransitionGraph("discrete", n_actions=int(env.action_space.n))
        return GraphFeed(phi, graph, discrete_actions=True)
    degree = config.gsrl.max_degree
    if degree == 0:
        degree = 3 ** phi.dim
    elif degree == -1:
        if max_step is None:
            raise ConfigError("gsrl.max_degree=-1 needs the env's max_step (largest goal "
                              "change per step); give gsrl.max_degree explicitly instead")
        degree = phi.max_degree(max_step)
    return GraphFeed(phi, TransitionGraph("continuous", max_degree=degree),
                     discrete_actions=False)


def make_agent(env: gym.Env | Callable[[], gym.Env], config: TrainConfig, *,
               goal_low: Sequence[float] | None = None,
               goal_high: Sequence[float] | None = None, max_step: float | None = None,
               exact_cells: bool = False) -> Agent:
    """Build the agent of ``config.algo`` (``gsrl`` or ``her``) on a goal env.

    :param env: a Gymnasium GoalEnv, or a function making one (used for one training env)
    :param config: the run configuration
    :param goal_low: discretiser bounds (default: the env's ``achieved_goal`` space)
    :param goal_high: see ``goal_low``
    :param max_step: largest per-axis goal change per step, for continuous ``|A|``
    :param exact_cells: one discretiser bin per unit cell (grid envs)
    """
    config.validate()
    base = env() if callable(env) and not isinstance(env, gym.Env) else env
    assert isinstance(base, gym.Env)
    want_graph = config.algo == "gsrl" or config.graph_stats
    feed = make_feed(config, base, goal_low, goal_high, max_step, exact_cells) \
        if want_graph else None
    proposer: GoalProposer
    buffer_class: type[HerReplayBuffer] = HerReplayBuffer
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
        proposer = GSRLProposer(feed, selector, mode, g.n_groups, g.selector_steps)
        buffer_class = RelatedHerReplayBuffer
        buffer_kwargs = {"feed": feed, "related_fraction": g.related_fraction,
                         "related_anchor": g.related_anchor}
    else:
        proposer = EnvGoalProposer()
    vec_env = DummyVecEnv([lambda: Monitor(BehaviourGoalWrapper(base, proposer, feed))])
    try:
        resolve_backbone(config, vec_env.action_space)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    model = make_model(config, vec_env, buffer_class, buffer_kwargs)
    proposer.set_value_function(value_function(model))
    return Agent(model, proposer, feed, vec_env)
