"""replay_goal_report: the share of replayed goals at the target and on its route, by hand."""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import pytest

from gsrl.core.discretiser import UniformDiscretiser
from gsrl.core.graph import TransitionGraph
from gsrl.core.replay_goals import replay_goal_report

# a 3 x 3 grid of unit cells, id = 3 * ix + iy:   iy=2 | 2 5 8 <- target (2.5, 2.5)
#                                                 iy=1 | 1 4 7
#                                                 iy=0 | 0 3 6     start (0.5, 0.5): cell 0
PHI = UniformDiscretiser([0, 0], [3, 3], 3)
ROUTE = [0, 3, 6, 7, 8]   # start -> right -> right -> up -> up (the target's cell)
GOALS = np.array([
    [2.2, 2.9], [2.5, 2.5], [2.99, 2.01],   # cell 8, the target's: 3 goals
    [0.1, 0.1], [1.7, 0.3],                  # cells 0 and 3: on the route, 2 more
    [0.5, 2.5], [1.5, 1.5], [0.5, 1.5],      # cells 2, 4, 1: off the route
])


def test_eight_goals_three_at_the_target_five_on_the_route() -> None:
    cells = PHI(GOALS)
    np.testing.assert_array_equal(cells, [8, 8, 8, 0, 3, 2, 4, 1])
    r = replay_goal_report(cells, int(PHI(np.array([2.5, 2.5]))), ROUTE)
    assert r == {"replay/target_goal_share": 3 / 8, "replay/route_goal_share": 5 / 8}


def test_the_route_is_the_graphs_shortest_path() -> None:
    # the route above and a longer detour 0 -> 1 -> 2 -> 5 -> 4 -> 7 -> 8 through cell 2
    graph = TransitionGraph("continuous", max_degree=9)
    for path in (ROUTE, [0, 1, 2, 5, 4, 7, 8]):
        for u, v in pairwise(path):
            graph.add_transition(u, v)
    route = graph.shortest_path(0, 8)
    assert route == ROUTE
    r = replay_goal_report(PHI(GOALS), 8, route)
    assert r["replay/route_goal_share"] == 5 / 8


def test_no_route_no_route_share_and_bad_input() -> None:
    assert replay_goal_report(np.array([8, 1]), 8, None) == {"replay/target_goal_share": 0.5}
    assert replay_goal_report(np.array([4]), 4, [4]) == {          # start in the target's cell
        "replay/target_goal_share": 1.0, "replay/route_goal_share": 1.0}
    for bad in (np.zeros(0, np.int64), np.zeros((2, 2), np.int64)):
        with pytest.raises(ValueError, match="non-empty 1-D"):
            replay_goal_report(bad, 8, ROUTE)
