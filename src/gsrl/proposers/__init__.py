"""Goal proposers: each chooses the behaviour goal of a training episode (docs/design.md, "One
training episode").

HER's proposer returns the environment's own goal; GSRL, GoalGAN and MEGA choose their own.
"""

from gsrl.proposers.base import EnvGoalProposer, GoalProposer

__all__ = ["EnvGoalProposer", "GoalProposer"]
