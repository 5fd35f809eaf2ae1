"""Hindsight optimal goal of Def. 2 on the paper's Fig. 4 / Fig. 10 example (Alg. 1 line 17)."""

import numpy as np
import pytest

from gsrl.core.graph import TransitionGraph
from gsrl.core.groups import divide_by_uncertainty
from gsrl.core.hindsight import group_label, highest_value_node, hindsight_optimal_goal

# G_0^e (Fig. 4(b)), continuous mode with |A| = 2:
#   s0 -> s1, s2    s1 -> s3, s4    s2 -> s4, s5    s3 -> s6, s7    s4 -> s7
# Boundary dG_0^e = {s4 (out-degree 1), s5, s6, s7 (out-degree 0)}.
EPISODE_E = [(0, 1), (0, 2), (1, 3), (1, 4), (2, 4), (2, 5), (3, 6), (3, 7), (4, 7)]
# Episode e reaches s9 through s6 (and also wanders s7 -> s8 -> s9): G_0^{e+1} (Fig. 4(c)).
EPISODE_E_TRAJECTORY = [(0, 1), (1, 3), (3, 6), (6, 9), (9, 8), (3, 7), (7, 8), (8, 9)]


def _graph(edges: list[tuple[int, int]]) -> TransitionGraph:
    g = TransitionGraph("continuous", max_degree=2)
    for u, v in edges:
        g.add_transition(u, v)
    return g


def test_fig4_gives_s6() -> None:
    g_e = _graph(EPISODE_E)
    boundary_prev = g_e.boundary_array()  # snapshot at the start of episode e
    assert boundary_prev.tolist() == [4, 5, 6, 7]
    g_next = _graph(EPISODE_E + EPISODE_E_TRAJECTORY)
    nodes = g_next.nodes()
    values = np.where(nodes == 9, 10.0, nodes.astype(float))  # s9 has the highest value
    target = highest_value_node(nodes, values)
    assert target == 9
    assert g_next.shortest_path(0, 9) == [0, 1, 3, 6, 9]  # P_{e+1} of Fig. 4(d)
    assert hindsight_optimal_goal(g_next, 0, target, boundary_prev) == 6
    # the same with a set snapshot, and with Def. 2's literal "nodes of G_0^e"
    assert hindsight_optimal_goal(g_next, 0, 9, set(boundary_prev.tolist())) == 6
    assert hindsight_optimal_goal(g_next, 0, 9, g_e.nodes()) == 6
    # the label: every group of episode e containing s6
    groups = divide_by_uncertainty(g_e, 3, s_last=7)  # [[4, 7], [5, 6, 7], [7]]
    assert [c.tolist() for c in groups] == [[4, 7], [5, 6, 7], [7]]
    label = group_label(groups, 6)
    assert label.dtype == np.float32
    assert label.tolist() == [0.0, 1.0, 0.0]
    assert group_label(groups, 7).tolist() == [1.0, 1.0, 1.0]  # s_last is in every group
    assert group_label(groups, 42).tolist() == [0.0, 0.0, 0.0]


def test_fig10_fully_explored_terminal_is_the_goal() -> None:
    # Fig. 10(a): on the full graph the optimal goal is the terminal state s10 itself
    # when s10 was already on the previous boundary.
    edges = EPISODE_E + EPISODE_E_TRAJECTORY + [(9, 10)]
    g = _graph(edges)
    assert g.shortest_path(0, 10) == [0, 1, 3, 6, 9, 10]
    assert hindsight_optimal_goal(g, 0, 10, g.boundary_array()) == 10


def test_no_path_gives_none() -> None:
    g_e = _graph(EPISODE_E)
    g_next = _graph(EPISODE_E + EPISODE_E_TRAJECTORY + [(11, 12)])  # s12 unreachable from s0
    assert hindsight_optimal_goal(g_next, 0, 12, g_e.boundary_array()) is None
    assert hindsight_optimal_goal(g_next, 0, 99, g_e.boundary_array()) is None  # unknown target
    assert hindsight_optimal_goal(g_next, 99, 9, g_e.boundary_array()) is None  # unknown start


def test_no_intersection_gives_none_and_start_can_be_the_goal() -> None:
    g_e = _graph(EPISODE_E)
    g_next = _graph(EPISODE_E + EPISODE_E_TRAJECTORY)
    assert hindsight_optimal_goal(g_next, 0, 9, np.array([5, 7])) is None
    assert hindsight_optimal_goal(g_next, 0, 9, []) is None
    assert hindsight_optimal_goal(g_next, 6, 6, g_e.boundary_array()) == 6  # path [s6]


def test_highest_value_node() -> None:
    nodes = np.array([3, 1, 2])
    assert highest_value_node(nodes, np.array([0.5, 2.0, 2.0])) == 1  # first on ties
    assert highest_value_node(nodes, np.array([np.nan, -np.inf, 0.1])) == 2
    assert highest_value_node(nodes, np.array([np.nan, np.nan, np.nan])) is None
    with pytest.raises(ValueError, match="shape"):
        highest_value_node(nodes, np.zeros(2))
