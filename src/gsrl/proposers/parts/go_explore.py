"""``gsrl.go_explore``: explore past a behaviour goal once it is reached (beyond the paper).

MEGA's go-explore (:class:`~gsrl.baselines.mega.GoExploreWrapper`, reused): once the behaviour
goal has been reached ``n`` times in an episode, actions are uniformly random with an extra
probability ``min(1, p * n)`` (the model's ``extra_random_prob`` hook), so the rest of the
episode pushes past the frontier goal instead of sitting on it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from gsrl.proposers.parts.base import Part, add_random_prob

if TYPE_CHECKING:
    import gymnasium as gym
    from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

    from gsrl.baselines.mega import GoExploreWrapper
    from gsrl.config import TrainConfig
    from gsrl.sb3.wrappers import BehaviourGoalWrapper

__all__ = ["GoExplore"]


class GoExplore(Part):
    """A training-env wrapper and the model's extra random actions (module docstring).
    No state (the wrapper's count starts afresh at every reset).

    :param prob: ``p``, extra random-action probability per step at the reached goal, in
        ``(0, 1]``
    """

    key = "gsrl.go_explore"

    def __init__(self, prob: float):
        if not 0.0 < prob <= 1.0:
            raise ValueError(f"go_explore must be in (0, 1] to explore, got {prob}")
        self.prob = float(prob)
        self._wrapper: GoExploreWrapper | None = None

    @classmethod
    def from_config(cls, config: TrainConfig) -> GoExplore | None:
        return cls(config.gsrl.go_explore) if config.gsrl.go_explore > 0 else None

    def wrap_train(self, env: gym.Env, behaviour: BehaviourGoalWrapper) -> gym.Env:
        from gsrl.baselines.mega import GoExploreWrapper

        self._wrapper = GoExploreWrapper(env, self.prob)
        return self._wrapper

    def attach(self, model: OffPolicyAlgorithm) -> None:
        assert self._wrapper is not None, "wrap_train() must come first"
        add_random_prob(model, self._wrapper.random_prob)
