"""gsrl.depth: the score gains w * hops(s_0 -> g)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from gsrl.core.groups import best_in_group
from gsrl.proposers.parts import Choice
from gsrl.proposers.parts.depth import Depth

MakeChoice = Callable[..., Choice]


def test_the_score_term_by_hand(make_choice: MakeChoice) -> None:
    # V = -|c - 2|: cell 2 is the best by value; with w the score of cell c is
    # -|c - 2| + w c: w = 0.5 -> [-2, -0.5, 1, 0.5, 0, -0.5]; w = 2 -> [-2, 1, 4, 5, 6, 7]
    values = [-2, -1, 0, -1, -2, -3]
    choice = make_choice(values, [0, 1, 2, 3, 4, 5])
    np.testing.assert_allclose(Depth(0.5).score(choice, choice.values),
                               [-2, -0.5, 1, 0.5, 0, -0.5])
    deep = Depth(2.0).score(choice, choice.values)
    np.testing.assert_allclose(deep, [-2, 1, 4, 5, 6, 7])
    choice.cell = best_in_group(choice.group, choice.nodes, deep)
    Depth(2.0).chosen(choice)
    assert choice.cell == 5 and choice.stats["goal/depth"] == 5.0


def test_no_path_counts_zero_hops(make_choice: MakeChoice) -> None:
    choice = make_choice([0] * 6, [5])
    choice.graph.add_node(9, np.zeros(1), np.array([9.5]))
    choice.nodes = np.array([0, 1, 2, 3, 4, 5, 9])
    choice.values = np.zeros(7)
    np.testing.assert_allclose(Depth(1.0).score(choice, choice.values), [0, 1, 2, 3, 4, 5, 0])
    with pytest.raises(ValueError, match="depth"):
        Depth(-0.1)
