"""GraphRoute: waypoints down the graph's hop distance to a goal cell, by hand."""

from __future__ import annotations

import pytest

from gsrl.core.graph import TransitionGraph
from gsrl.core.waypoints import GraphRoute


def _corridor(n: int) -> TransitionGraph:
    """Cells 0 <-> 1 <-> ... <-> n-1, plus a one-way shortcut 0 -> 20 -> 5."""
    g = TransitionGraph("continuous", max_degree=9)
    for u in range(n - 1):
        g.add_transition(u, u + 1)
        g.add_transition(u + 1, u)
    g.add_transition(0, 20)
    g.add_transition(20, 5)
    return g


def test_hops_to_a_cell_follow_out_edges() -> None:
    g = _corridor(12)
    hops = g.bfs_hops_to(11)
    # 0 -> 20 -> 5 -> ... -> 11: 8 hops; 1 -> 0 -> 20 -> 5 (9) ties 1 -> 2 -> ... (10): 9
    assert hops[11] == 0 and hops[5] == 6 and hops[20] == 7 and hops[0] == 8
    assert hops[1] == 9 and hops[4] == 7
    g.add_node(40)
    assert 40 not in hops and 40 not in g.bfs_hops_to(11)
    with pytest.raises(KeyError):
        g.bfs_hops_to(99)


def test_waypoints_lead_down_the_field_and_move_on_only_once_reached() -> None:
    route = GraphRoute(_corridor(12), hops=3)
    route.start(0, 11)
    assert route.aim == 6                          # 0 -> 20 -> 5 -> 6 (hops to 11: 8 -> 5)
    assert route.waypoint(20) == 6                 # 7 hops to go, the aim is at 5: kept
    assert route.waypoint(5) == 6
    assert route.waypoint(6) == 9                  # reached: 3 further, 6 -> 7 -> 8 -> 9
    assert route.waypoint(3) == 9                  # off the shortest path, farther: kept
    assert route.waypoint(9) is None               # 2 hops to go: the goal itself
    assert route.waypoint(10) is None
    assert route.waypoint(2) == 5                  # strayed 9 hops away: aim again


def test_cells_outside_the_field_keep_the_aim_and_no_route_means_the_goal() -> None:
    g = _corridor(12)
    route = GraphRoute(g, hops=3)
    route.start(0, 11)
    g.add_transition(6, 30)                        # discovered during the episode
    assert route.waypoint(30) == 6
    g.add_node(40)                                 # known, but no transition leads there
    route.start(0, 40)
    assert route.waypoint(0) is None
    route.start(0, None)                           # goal cell unknown
    assert route.waypoint(3) is None
    with pytest.raises(ValueError, match="hops"):
        GraphRoute(g, hops=0)
