"""gsrl.last_candidate=boundary: s_last a candidate only while on the boundary."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from gsrl.core.groups import best_in_group
from gsrl.core.ranking import Verdict
from gsrl.proposers.parts import Choice
from gsrl.proposers.parts.last_candidate import LastOnBoundary

MakeChoice = Callable[..., Choice]


def _best(choice, verdict: Verdict | None) -> int:
    return best_in_group(choice.group, choice.nodes, choice.values,
                         [] if verdict is None else [verdict])


def test_s_last_off_the_boundary_is_dropped(make_choice: MakeChoice) -> None:
    # values: s_last = cell 5 is the best (0), then cell 3 (-1); group [1, 3] + s_last
    choice = make_choice([-4, -3, -2, -1, -2, 0], [1, 3, 5], s_last=5)
    part = LastOnBoundary()
    assert choice.graph.in_boundary(5)
    assert part.verdict(choice) is None and _best(choice, None) == 5   # on the boundary
    for v in range(6):                     # cell 5 leaves the boundary: 9 distinct successors
        choice.graph.add_transition(5, 10 + v)
    choice.graph.add_transition(5, 20)
    choice.graph.add_transition(5, 21)
    choice.graph.add_transition(5, 22)
    assert not choice.graph.in_boundary(5)
    verdict = part.verdict(choice)
    assert verdict is not None
    np.testing.assert_array_equal(verdict.keep, [True] * 5 + [False])
    assert _best(choice, verdict) == 3                 # the best of the others


def test_a_group_of_s_last_alone_still_yields_it(make_choice: MakeChoice) -> None:
    choice = make_choice([0] * 6, [2], s_last=2)
    for v in range(9):
        choice.graph.add_transition(2, 30 + v)
    assert not choice.graph.in_boundary(2)
    assert LastOnBoundary().verdict(choice) is None
    assert _best(choice, None) == 2
