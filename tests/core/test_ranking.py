"""Ranking goal candidates: filters first, then the score (gsrl.core.ranking), on hand-made
candidate sets, and Eq. (4) with filters (best_in_group)."""

from __future__ import annotations

import numpy as np
import pytest

from gsrl.core.groups import best_in_group
from gsrl.core.ranking import Verdict, rank

T, F = True, False


def test_the_score_alone_is_eq4_ties_in_candidate_order() -> None:
    assert rank(np.array([5.0, 9.0, 7.0, 9.0])).tolist() == [1, 3, 2, 0]
    # non-finite scores rank last, as -inf
    assert rank(np.array([np.nan, -np.inf, -3.0])).tolist() == [2, 0, 1]


def test_the_module_docstring_example() -> None:
    scores = np.array([5.0, 9.0, 7.0, 8.0])
    keep = np.array([T, F, T, F])
    assert rank(scores, [Verdict(keep)]).tolist() == [2, 0, 1, 3]
    assert rank(scores, [Verdict(keep, order=np.array([0.0, -3.0, 0.0, -1.0]))]).tolist() \
        == [2, 0, 3, 1]


def test_verdicts_rank_in_priority_order_before_any_score() -> None:
    """Five candidates, scores 50 > 40 > 30 > 20 > 10. Filter A (first) drops 0 and 1, filter B
    drops 0, 2 and 3: kept by both: 4; kept by A only: 2, 3 (by score); dropped by A: 1 (kept
    by B) before 0."""
    scores = np.array([50.0, 40.0, 30.0, 20.0, 10.0])
    a = Verdict(np.array([F, F, T, T, T]))
    b = Verdict(np.array([F, T, F, F, T]))
    assert rank(scores, [a, b]).tolist() == [4, 2, 3, 1, 0]
    # the other priority: kept by B first (1 before 4), then by A (2, 3), then 0
    assert rank(scores, [b, a]).tolist() == [4, 1, 2, 3, 0]


def test_a_verdicts_order_replaces_the_score_of_the_candidates_it_drops() -> None:
    """The reach filter's shape: dropped candidates by reachability (-hops), the score only
    among the kept; equal reachability keeps candidate order, whatever the score."""
    scores = np.array([1.0, 50.0, 2.0, 100.0, 60.0])
    hops = np.array([1.0, 5.0, 2.0, 5.0, np.inf])
    reach = Verdict(hops <= 2, order=-hops)
    assert rank(scores, [reach]).tolist() == [2, 0, 1, 3, 4]
    # under a filter of higher priority without an order, its drop keeps the reach order
    give_up = Verdict(np.array([T, F, T, T, T]))
    assert rank(scores, [give_up, reach]).tolist() == [2, 0, 3, 4, 1]


def test_exact_scores_among_dropped_candidates() -> None:
    """Scores closer than the rounding of a penalty constant (-1e12 + s rounds s to ~1e-4)
    still rank by their exact values."""
    scores = np.array([-12.34567, -12.34566, 0.0])
    assert -1e12 + scores[0] == -1e12 + scores[1]    # what a penalty would have compared
    dropped = Verdict(np.array([F, F, T]))
    assert rank(scores, [dropped]).tolist() == [2, 1, 0]


def test_a_verdict_of_the_wrong_size_is_an_error() -> None:
    with pytest.raises(ValueError, match="verdict"):
        rank(np.zeros(3), [Verdict(np.array([T, F]))])


def test_best_in_group_takes_the_verdicts_on_every_candidate() -> None:
    nodes = np.array([1, 2, 7, 9])                 # every group's candidates, sorted
    values = np.array([-5.0, -3.0, -1.0, 0.0])
    group = np.array([1, 2, 7])                    # 7 is the appended s_last, the best
    assert best_in_group(group, nodes, values) == 7
    without_last = Verdict(nodes != 7)
    assert best_in_group(group, nodes, values, [without_last]) == 2
    # the verdict on node 9 (not in the group) does not matter
    assert best_in_group(group, nodes, values, [Verdict(np.array([T, T, F, F]))]) == 2
    # no finite value: s_last, as Eq. (4) reads
    assert best_in_group(group, nodes, np.full(4, np.nan), [without_last]) == 7
