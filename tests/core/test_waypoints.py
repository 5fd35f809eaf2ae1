"""GraphRoute: waypoints down the graph's hop distance to a goal cell, by hand."""

from __future__ import annotations

import pytest

from gsrl.core.graph import TransitionGraph
from gsrl.core.waypoints import GraphRoute, clearance_costs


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


def test_advance_moves_the_aim_on_from_the_aim_itself() -> None:
    route = GraphRoute(_corridor(12), hops=3)
    route.start(0, 11)
    assert route.aim == 6
    assert route.advance() == 9                    # from 6, not from the agent: 6 -> 7 -> 8 -> 9
    assert route.advance() is None                 # 9 is 2 hops from 11: the goal itself
    assert route.advance() is None
    route.start(20, 11)                            # 20 -> 5 -> 6 -> 7: 7 hops to go
    assert route.aim == 7 and route.advance() == 10     # 7 is 4 hops away: 7 -> 8 -> 9 -> 10
    assert route.advance() is None
    # with costs the same rule as waypoint(): the goal once it lies within `hops` steps down
    route.start(0, 11, costs={7: 5.0})
    assert route.aim == 6 and route.advance() == 9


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


def test_clearance_costs_count_the_unmapped_neighbours_by_hand() -> None:
    """A 4 x 4 grid (id = 4 * row + column) mapped on row 1 and cell 0; weight 2."""
    costs = clearance_costs([0, 4, 5, 6, 7], (4, 4), 2.0)
    # cell 5 (1, 1): of its 8 neighbours 0, 4 and 6 are mapped -> 2 x 5/8
    # cell 0 (0, 0): 5 neighbours beyond the edge, of the 3 inside 4 and 5 mapped -> 2 x 6/8
    # cell 4 (1, 0): 3 beyond the edge, 0 and 5 mapped -> 2 x 6/8; cell 6 (1, 2): 5, 7 -> 6/8
    # cell 7 (1, 3): 3 beyond the edge, only 6 mapped -> 2 x 7/8
    assert costs == {0: 1.5, 4: 1.5, 5: 1.25, 6: 1.5, 7: 1.75}
    assert clearance_costs([0, 4, 5], (4, 4), 0.0) == {0: 0.0, 4: 0.0, 5: 0.0}
    assert clearance_costs([], (4, 4), 1.0) == {}
    with pytest.raises(ValueError, match=">= 0"):
        clearance_costs([0], (4, 4), -1.0)


def test_a_wider_clearance_box_is_cheapest_on_the_corridors_centre_line() -> None:
    """A corridor of 5 cells, 1-5 of a 7-cell line (0 and 6 walls); radius 2: the 4 cells
    within 2 of each."""
    costs = clearance_costs([1, 2, 3, 4, 5], (7,), 1.0, radius=2)
    # cell 1: -1 (beyond the edge), 0, 2, 3 -> 2 of 4 mapped; cell 2: 0, 1, 3, 4 -> 3 of 4;
    # cell 3: 1, 2, 4, 5 -> all mapped
    assert costs == {1: 0.5, 2: 0.25, 3: 0.0, 4: 0.25, 5: 0.5}
    # radius 1 in 1-D: the 2 neighbours; every inner cell has both mapped
    assert clearance_costs([1, 2, 3, 4, 5], (7,), 1.0) == {1: 0.5, 2: 0.0, 3: 0.0, 4: 0.0,
                                                           5: 0.5}
    with pytest.raises(ValueError, match="radius"):
        clearance_costs([1], (7,), 1.0, radius=0)


def test_costs_route_along_the_open_way_when_it_is_not_much_longer() -> None:
    """Two ways 0 -> 3: along a wall 0 -> 1 -> 2 -> 3 (3 hops, cells 1 and 2 cost 1 extra
    each) and in the open 0 -> 4 -> 5 -> 6 -> 3 (4 hops, free)."""
    g = TransitionGraph("continuous", max_degree=9)
    for u, v in [(0, 1), (1, 2), (2, 3), (0, 4), (4, 5), (5, 6), (6, 3)]:
        g.add_transition(u, v)
    plain = GraphRoute(g, hops=2)
    plain.start(0, 3)
    assert plain.to_goal[0] == 3 and plain.aim == 2          # the fewest hops: by the wall
    route = GraphRoute(g, hops=2)
    route.start(0, 3, {1: 1.0, 2: 1.0})
    # cost to 3: via the wall (1 + 1) + (1 + 1) + 1 = 5, in the open 1 + 1 + 1 + 1 = 4
    assert route.to_goal == {3: 0.0, 2: 1.0, 6: 1.0, 1: 3.0, 5: 2.0, 4: 3.0, 0: 4.0}
    assert route.aim == 5                                    # 2 hops along the open way
    assert route.waypoint(4) == 5                            # not yet there: kept
    assert route.waypoint(5) is None                         # 2 hops to go: the goal itself
    # a wall twice as costly the other way round: the wall's way again
    route.start(0, 3, {4: 3.0})
    assert route.aim == 2
