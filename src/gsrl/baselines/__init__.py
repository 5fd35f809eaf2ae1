"""The paper's baselines and MEGA, on the same SB3 backbone as GSRL (one module per method).

- :mod:`gsrl.baselines.cher`: CHER (Fang et al. 2019), a HER buffer with curriculum selection;
- :mod:`gsrl.baselines.goalgan`: GoalGAN (Florensa et al. 2018), a goal proposer;
- :mod:`gsrl.baselines.map`: MAP (Huang et al. 2019), a landmark planner (env wrapper);
- :mod:`gsrl.baselines.mega`: MEGA (Pitis et al. 2020), a goal proposer.
"""

from gsrl.baselines.cher import CHERReplayBuffer
from gsrl.baselines.goalgan import LSGAN, GoalGANProposer
from gsrl.baselines.map import LandmarkPlanner, PlannerWrapper
from gsrl.baselines.mega import AdaptiveCutoff, MEGAProposer

__all__ = ["LSGAN", "AdaptiveCutoff", "CHERReplayBuffer", "GoalGANProposer", "LandmarkPlanner",
           "MEGAProposer", "PlannerWrapper"]
