"""gsrl.reach=hops: candidates within H hops of the start, the nearest when none is."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from gsrl.core.curriculum import HopCutoff
from gsrl.core.groups import best_in_group
from gsrl.proposers.parts import Choice
from gsrl.proposers.parts.reach import HopReach

MakeChoice = Callable[..., Choice]


def _best(part: HopReach, choice) -> int:
    return best_in_group(choice.group, choice.nodes, choice.values, [part.verdict(choice)])


def test_within_the_radius_by_value_beyond_it_by_hops(make_choice: MakeChoice) -> None:
    # hops from the start = the cell id; values rise with depth: cell 5 is the best
    choice = make_choice([-5, -4, -3, -2, -1, 0], [1, 2, 4, 5])
    part = HopReach(HopCutoff(initial=2, floor=1))
    verdict = part.verdict(choice)
    np.testing.assert_array_equal(verdict.keep, [True, True, True, False, False, False])
    np.testing.assert_array_equal(verdict.order, [0, -1, -2, -3, -4, -5])
    assert choice.stats == {"goal/cutoff": -2.0, "goal/reachable": 0.5}
    assert _best(part, choice) == 2                    # within 2 hops: 1 and 2, V(2) > V(1)
    # none within the radius in this group: the nearest, 4 (4 hops), whatever its value
    choice = make_choice([-5, -4, -3, -2, -9, 0], [4, 5])
    assert _best(part, choice) == 4


def test_a_cell_without_a_path_from_the_start_ranks_last(make_choice: MakeChoice) -> None:
    choice = make_choice([-5, -4, -3, -2, -1, 0], [5])
    choice.graph.add_node(9, np.zeros(1), np.array([9.5]))    # no transition leads there
    choice.nodes = np.array([0, 1, 2, 3, 4, 5, 9])
    choice.values = np.array([-5, -4, -3, -2, -1, 0, 5.0])
    choice.group = np.array([9, 5])
    verdict = HopReach(HopCutoff(initial=1, floor=1)).verdict(choice)
    assert verdict.order[-1] == -np.inf
    assert best_in_group(choice.group, choice.nodes, choice.values, [verdict]) == 5


def test_the_radius_follows_the_chosen_goals_outcomes(make_choice: MakeChoice) -> None:
    part = HopReach(HopCutoff(initial=2, floor=1, window=2))
    part.episode_end(True, 3)
    part.episode_end(False, None)                      # pursued the target: not counted
    part.episode_end(True, 4)
    choice = make_choice([0] * 6, [5])
    part.verdict(choice)
    assert choice.stats["goal/cutoff"] == -3.0         # 2/2 reached: ceil(2 * 1.5) = 3
    restored = HopReach(HopCutoff(initial=2, floor=1, window=2))
    restored.set_state(part.get_state())
    assert restored.cutoff.radius == 3
