"""Beyond-the-paper pieces of the core (docs/implementation_details.md): the Good-Turing
certainty of the graph and the hop-radius curriculum, against hand-computed answers."""

from __future__ import annotations

import numpy as np
import pytest

from gsrl.core.certainty import GoodTuringCertainty
from gsrl.core.graph import TransitionGraph


def _gt(size: int = 9) -> TransitionGraph:
    return TransitionGraph("continuous", max_degree=size, certainty="good_turing")


def test_missing_mass_and_uncertainty_by_hand() -> None:
    g = _gt()
    g.add_node(0)
    assert g.missing_mass(0) == 1.0 and g.uncertainty(0) == 9 and g.in_boundary(0)
    g.add_transition(0, 0)  # n=1, n1=1: M = 1, unc = round(9) = 9
    assert g.missing_mass(0) == 1.0 and g.uncertainty(0) == 9
    g.add_transition(0, 0)  # successor 0 seen twice: n1=0 -> M = 0, off the boundary
    assert g.missing_mass(0) == 0.0 and g.uncertainty(0) == 0 and not g.in_boundary(0)
    g.add_transition(0, 1)  # n=3, n1=1: M = 1/3, unc = round(3) = 3, back on the boundary
    assert g.missing_mass(0) == pytest.approx(1 / 3) and g.uncertainty(0) == 3
    assert g.in_boundary(0) and g.certainty(0) == 6
    for _ in range(9):  # n=12, n1=1: 9/12 = 0.75 -> round half up 1
        g.add_transition(0, 0)
    assert g.uncertainty(0) == 1
    for _ in range(7):  # n=19, n1=1: 9/19 = 0.47 -> 0: new successors have become rare
        g.add_transition(0, 0)
    assert g.uncertainty(0) == 0 and not g.in_boundary(0)
    assert 0 not in g.boundary_array()


def test_a_cell_against_a_wall_leaves_the_boundary_only_with_good_turing() -> None:
    """A corner cell has 4 free successors (itself and 3 neighbours) of |A| = 9: its
    out-degree never reaches 9, so Def. 1 keeps it on the boundary forever (the trap of the
    issue); the Good-Turing estimate lets it go once every successor has been seen twice."""
    graphs = {m: TransitionGraph("continuous", max_degree=9, certainty=m)
              for m in ("degree", "good_turing")}
    for g in graphs.values():
        for _ in range(50):
            for v in (0, 1, 10, 11):
                g.add_transition(0, v)
    assert graphs["degree"].uncertainty(0) == 5 and graphs["degree"].in_boundary(0)
    assert graphs["good_turing"].uncertainty(0) == 0
    assert not graphs["good_turing"].in_boundary(0)
    # the unexplored neighbours stay on the boundary in both
    for g in graphs.values():
        assert {1, 10, 11} <= set(g.boundary)


def test_good_turing_discrete_mode_counts_successors_not_actions() -> None:
    g = TransitionGraph("discrete", n_actions=4, certainty="good_turing")
    g.add_transition(0, 1, action_key=0)
    g.add_transition(0, 1, action_key=1)  # two actions, one successor seen twice
    assert g.missing_mass(0) == 0.0 and not g.in_boundary(0)
    with pytest.raises(ValueError, match="good_turing"):
        TransitionGraph("discrete", n_actions=4).missing_mass(0)


def test_good_turing_state_round_trip_keeps_counts() -> None:
    g = _gt()
    rng = np.random.default_rng(0)
    for _ in range(300):
        u, v = (int(x) for x in rng.integers(0, 6, size=2))
        g.add_transition(u, v)
    h = TransitionGraph.from_state_dict(g.state_dict())
    assert h.certainty_mode == "good_turing"
    for u in g.nodes().tolist():
        assert h.missing_mass(u) == g.missing_mass(u)
        assert h.uncertainty(u) == g.uncertainty(u)
    np.testing.assert_array_equal(h.boundary_array(), g.boundary_array())
    h.add_transition(0, 99)  # and it goes on counting the same way
    g.add_transition(0, 99)
    assert h.uncertainty(0) == g.uncertainty(0)


def test_unknown_certainty_is_an_error() -> None:
    with pytest.raises(ValueError, match="certainty"):
        TransitionGraph("continuous", max_degree=9, certainty="visits")  # type: ignore[arg-type]


def test_the_estimator_alone_by_hand() -> None:
    """|A| = 4: transitions 0->1, 0->1, 0->2 give n = 3, n_1 = 1 (only 2 seen once): M = 1/3,
    uncertainty round(4/3) = 1; the estimator is what the graph shares."""
    est = GoodTuringCertainty()
    assert est.add(0, 1, 1, 4) == 4          # n = 1, n_1 = 1: M = 1
    assert est.add(0, 1, 1, 4) == 0          # 1 seen twice: n_1 = 0
    assert est.add(0, 2, 1, 4) == 1          # round(4 / 3) = 1
    assert (est.count(0, 1), est.count(0, 2), est.count(2, 0)) == (2, 1, 0)
    assert est.missing_mass(0) == pytest.approx(1 / 3) and est.missing_mass(9) == 1.0
    g = TransitionGraph("continuous", max_degree=4, certainty=est)
    g.add_transition(5, 6)
    assert est.count(5, 6) == 1 and g.uncertainty(5) == 4


def test_hop_cutoff_by_hand() -> None:
    from gsrl.core.curriculum import HopCutoff

    c = HopCutoff(initial=10, window=4, factor=1.5, floor=2)
    assert c.update() == 10
    for s in (1, 1, 1):
        c.record(s)
    assert c.update() == 10  # window not full yet
    c.record(0)  # 3/4 = 0.75 >= 0.7: H = ceil(15.0) = 15, outcomes cleared
    assert c.update() == 15 and len(c.outcomes) == 0
    for s in (1, 0, 0, 0):  # 0.25 <= 0.3: H = floor(15 / 1.5) = 10
        c.record(s)
    assert c.update() == 10
    for s in (1, 1, 0, 0):  # 0.5: unchanged, outcomes kept (a sliding window)
        c.record(s)
    assert c.update() == 10 and len(c.outcomes) == 4
    for _ in range(40):  # failures shrink it to the floor, never below
        c.record(0)
        c.update()
    assert c.radius == 2
    with pytest.raises(ValueError):
        HopCutoff(factor=1.0)
