"""gsrl.certainty=good_turing: the part hands the graph its Good-Turing estimator."""

from __future__ import annotations

from gsrl.config import build_config
from gsrl.core.graph import TransitionGraph
from gsrl.proposers.parts import build_parts, graph_certainty
from gsrl.proposers.parts.certainty import GoodTuring


def test_on_and_off_by_its_key() -> None:
    assert isinstance(GoodTuring.from_config(build_config(sets=["env=PointMaze-U"])), GoodTuring)
    off = build_config(sets=["env=PointMaze-U", "gsrl.certainty=degree"])
    assert GoodTuring.from_config(off) is None
    assert graph_certainty(build_parts(off)) is None


def test_a_wall_cell_leaves_the_boundary_with_the_parts_estimator() -> None:
    """A cell with 4 free successors of |A| = 9, each taken twice: Def. 1 keeps it on the
    boundary (uncertainty 9 - 4 = 5), the estimator lets it go (no successor seen once)."""
    part = GoodTuring()
    graphs = {"degree": TransitionGraph("continuous", max_degree=9),
              "part": TransitionGraph("continuous", max_degree=9, certainty=part.certainty())}
    for g in graphs.values():
        for v in (0, 1, 10, 11) * 2:
            g.add_transition(0, v)
    assert graphs["degree"].uncertainty(0) == 5 and graphs["degree"].in_boundary(0)
    assert graphs["part"].uncertainty(0) == 0 and not graphs["part"].in_boundary(0)
    assert part.certainty().count(0, 10) == 2          # the graph counts into the part's
    assert part.get_state() == {}                      # the counts are the graph's state
