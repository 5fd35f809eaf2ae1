"""Numpy core of GSRL: discretiser, transition graph, groups, hindsight labels, episode index.

These modules import numpy only (no torch, SB3 or Gymnasium), so they are cheap to test with
hand-computed answers. Paper references (Sec., Eq., Def., Alg. 1 lines) are to "Explore with
Dynamic Map: Graph Structured Reinforcement Learning".
"""

from gsrl.core.discretiser import UniformDiscretiser
from gsrl.core.episode_index import EpisodeIndex
from gsrl.core.graph import TransitionGraph
from gsrl.core.groups import (
    GROUP_FEATURE_NAMES,
    N_GROUP_FEATURES,
    best_in_group,
    divide_boundary,
    divide_by_neighbours,
    divide_by_uncertainty,
    group_candidates,
    group_features,
)
from gsrl.core.hindsight import group_label, highest_value_node, hindsight_optimal_goal

__all__ = [
    "GROUP_FEATURE_NAMES",
    "N_GROUP_FEATURES",
    "EpisodeIndex",
    "TransitionGraph",
    "UniformDiscretiser",
    "best_in_group",
    "divide_boundary",
    "divide_by_neighbours",
    "divide_by_uncertainty",
    "group_candidates",
    "group_features",
    "group_label",
    "highest_value_node",
    "hindsight_optimal_goal",
]
