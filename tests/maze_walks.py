"""Hand-made maps and goals shared by the waypoint tests (``tests/parts``, ``test_wrappers.py``,
``test_gsrl_proposer.py``)."""

from __future__ import annotations

import numpy as np

from gsrl.core.discretiser import UniformDiscretiser
from gsrl.core.graph import TransitionGraph
from gsrl.proposers.base import GoalProposer
from gsrl.proposers.graph_feed import GraphFeed


class FixedGoal(GoalProposer):
    """Proposes the same behaviour goal every episode."""

    def __init__(self, goal: np.ndarray) -> None:
        super().__init__()
        self.goal = goal

    def choose(self, observation):
        return self.goal.astype(observation["desired_goal"].dtype)


def u_far_walked_feed(start: np.ndarray) -> GraphFeed:
    """A graph feed on PointMaze-U-Far's 15 x 15 cells that recorded one walk around the U from
    ``start``: along y = 2.5, up x = 12.5, back along y = 12.5 (the far end, next to the
    target)."""
    feed = GraphFeed(UniformDiscretiser([0, 0], [15, 15], 15),
                     TransitionGraph("continuous", max_degree=9), discrete_actions=False)
    route = [start] + [np.array([x + 0.5, 2.5]) for x in range(int(start[0]) + 1, 13)] \
        + [np.array([12.5, y + 0.5]) for y in range(3, 13)] \
        + [np.array([x + 0.5, 12.5]) for x in range(11, 1, -1)]
    feed.start_episode({"observation": route[0], "achieved_goal": route[0]})
    for p in route[1:]:
        feed.step(np.zeros(2), {"observation": p, "achieved_goal": p})
    return feed
