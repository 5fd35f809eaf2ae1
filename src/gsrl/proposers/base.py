"""The goal-proposer interface (mrl's template: the base owns bookkeeping, subclasses choose).

A proposer is asked once per training episode, at ``reset()``, for the episode's
*behaviour goal*: the goal the agent is conditioned on and rewarded for while it acts
(GSRL's ``g_e``, Alg. 1 line 4). It is never the evaluation target: evaluation envs are not
wrapped. The proposer learns about finished episodes through :meth:`GoalProposer.episode_end`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

ValueFunction = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
"""``V(observations (n, obs_dim), achieved_goals (n, goal_dim), goals (n, goal_dim)) -> (n,)``:
the agent's value of being in the stored state for ``goals``, one batched pass."""


class GoalProposer:
    """Base class: keeps the value function and the current episode's goals.

    Subclasses override :meth:`choose`; the default (this class) proposes the env's own
    desired goal, which is exactly HER's behaviour.
    """

    name = "env"

    def __init__(self) -> None:
        self.value_fn: ValueFunction | None = None
        self.behaviour_goal: np.ndarray | None = None
        self.target_goal: np.ndarray | None = None

    def set_value_function(self, value_fn: ValueFunction) -> None:
        """Inject the agent's value function once the model exists (docs/design.md, "One
        training episode").

        :param value_fn: batched ``V(obs, goal)``
        """
        self.value_fn = value_fn

    def propose(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        """Return the behaviour goal for the episode that starts with ``observation``.

        :param observation: the env's reset observation; ``desired_goal`` is the real target
        :return: behaviour goal, same shape and dtype as ``desired_goal``
        """
        self.target_goal = np.array(observation["desired_goal"], copy=True)
        goal = np.asarray(self.choose(observation), dtype=self.target_goal.dtype)
        if goal.shape != self.target_goal.shape:
            raise ValueError(f"{type(self).__name__} proposed a goal of shape {goal.shape}, "
                             f"expected {self.target_goal.shape}")
        self.behaviour_goal = goal
        return goal.copy()

    def choose(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        """Choose the behaviour goal (override). The default is the env's own goal.

        :param observation: the reset observation
        """
        return observation["desired_goal"]

    def episode_end(self, info: dict[str, Any]) -> None:
        """Called by the wrapper when a training episode ends (override to learn from it).

        :param info: the last step's info (``is_success`` for the behaviour goal,
            ``target_success`` for the real target)
        """


class EnvGoalProposer(GoalProposer):
    """HER's proposer: the behaviour goal is the environment's desired goal."""

    name = "her"
