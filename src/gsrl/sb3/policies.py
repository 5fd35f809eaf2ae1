"""SB3's goal-conditioned (``MultiInputPolicy``) policies without a per-step module walk.

SB3's ``BasePolicy.predict`` calls ``set_training_mode(False)`` on every call, which visits
every submodule of the actor and critic (``nn.Module.train``). Acting and evaluation call
``predict`` once per env step, and on a 3 x 256 DDPG policy that walk measured 16% of a
``gsrl[route]`` run's wall-clock (33 s of 208 s, profiled on PointMaze-S-Far), more than the
forward passes of evaluation. :class:`ModeCacheMixin` skips the walk when the policy is already
in the requested mode. The networks have no dropout or batch norm, so the mode changes no
number: runs are identical with or without it (the same-seed and golden tests).
"""

from __future__ import annotations

from stable_baselines3.dqn.policies import MultiInputPolicy as DQNMultiInputPolicy
from stable_baselines3.sac.policies import MultiInputPolicy as SACMultiInputPolicy
from stable_baselines3.td3.policies import MultiInputPolicy as TD3MultiInputPolicy


class ModeCacheMixin:
    """``set_training_mode`` does nothing when the policy is already in that mode.

    The mode is ``nn.Module.training`` of the policy itself, which SB3's
    ``set_training_mode`` and torch's ``train()`` / ``eval()`` both set, so it cannot go stale.
    """

    training: bool

    def set_training_mode(self, mode: bool) -> None:
        if self.training == mode:
            return
        super().set_training_mode(mode)  # type: ignore[misc]


class TD3GoalPolicy(ModeCacheMixin, TD3MultiInputPolicy):
    """DDPG's and TD3's ``MultiInputPolicy`` (SB3's DDPG uses TD3's policies)."""


class SACGoalPolicy(ModeCacheMixin, SACMultiInputPolicy):
    """SAC's ``MultiInputPolicy``."""


class DQNGoalPolicy(ModeCacheMixin, DQNMultiInputPolicy):
    """DQN's ``MultiInputPolicy``."""
