"""Group division and group features on a hand-built graph (Sec. 3.1, Fig. 3, App. C)."""

import numpy as np
import pytest

from gsrl.core.graph import TransitionGraph
from gsrl.core.groups import (
    GROUP_FEATURE_NAMES,
    N_GROUP_FEATURES,
    best_in_group,
    divide_boundary,
    divide_by_neighbours,
    divide_by_uncertainty,
    group_candidates,
    group_features,
)

# Fig. 8 (App. C) style graph, continuous mode with |A| = 2. Out-edges:
#   s0 -> s1, s2     s1 -> s3, s4     s2 -> s4, s5     s3 -> s6, s7
#   s4 -> s7, s0     s5 -> s2         s6 -> (none)     s7 -> s3, s4
# Every node has out-degree 2 except s5 (1, uncertainty 1) and s6 (0, uncertainty 2), so the
# boundary is {s5, s6} as in Fig. 8(b); s_last = s7 (red in Fig. 8(a)) is not on it.
EDGES = [
    (0, 1),
    (0, 2),
    (1, 3),
    (1, 4),
    (2, 4),
    (2, 5),
    (3, 6),
    (3, 7),
    (4, 7),
    (4, 0),
    (5, 2),
    (7, 3),
    (7, 4),
]


@pytest.fixture
def fig8() -> TransitionGraph:
    g = TransitionGraph("continuous", max_degree=2)
    for u, v in EDGES:
        g.add_transition(u, v)
    return g


def _lists(groups: list[np.ndarray]) -> list[list[int]]:
    for c in groups:
        assert c.dtype == np.int64
    return [c.tolist() for c in groups]


def test_boundary_of_fig8(fig8: TransitionGraph) -> None:
    assert fig8.boundary_array().tolist() == [5, 6]


def test_uncertain_groups(fig8: TransitionGraph) -> None:
    # C_1 = uncertainty 1 = {s5}; C_2 = uncertainty 2 = {s6}; C_3 = rest = {}; + s_last everywhere.
    assert _lists(divide_by_uncertainty(fig8, 3, s_last=7)) == [[5, 7], [6, 7], [7]]
    # UNCERT2: C_1 = {s5}, C_2 = rest (uncertainty >= 2) = {s6}.
    assert _lists(divide_by_uncertainty(fig8, 2, s_last=7)) == [[5, 7], [6, 7]]
    # NOGroup: the whole boundary plus s_last.
    assert _lists(divide_by_uncertainty(fig8, 1, s_last=7)) == [[5, 6, 7]]
    assert _lists(divide_boundary(fig8, "uncertain", 4, 7)) == [[5, 7], [6, 7], [7], [7]]


def test_neighbour_groups(fig8: TransitionGraph) -> None:
    # BFS from s7: hop 1 = {s3, s4}, hop 2 = {s6, s0}, hop 3 = {s1, s2}, hop 4 = {s5}.
    assert _lists(divide_by_neighbours(fig8, 3, s_last=7)) == [[7], [6, 7], [5, 7]]
    assert _lists(divide_by_neighbours(fig8, 2, s_last=7)) == [[7], [5, 6, 7]]
    assert _lists(divide_by_neighbours(fig8, 1, s_last=7)) == [[5, 6, 7]]
    assert _lists(divide_by_neighbours(fig8, 5, s_last=7)) == [[7], [6, 7], [7], [5, 7], [7]]
    # From s0: hop 1 = {s1, s2}, hop 2 = {s3, s4, s5}, hop 3 = {s6, s7}.
    assert _lists(divide_boundary(fig8, "neighbour", 3, 0)) == [[0], [5, 0], [6, 0]]


def test_s_last_on_the_boundary_is_only_the_appended_element(fig8: TransitionGraph) -> None:
    # s5 is on the boundary (hop 0 of itself): it is taken out of the partition.
    assert _lists(divide_by_uncertainty(fig8, 3, s_last=5)) == [[5], [6, 5], [5]]
    # BFS from s5: hop 1 = {s2}, hop 2 = {s4}, hop 3 = {s7, s0}, hop 4 = {s3, s1}, hop 5 = {s6}.
    assert _lists(divide_by_neighbours(fig8, 3, s_last=5)) == [[5], [5], [6, 5]]


@pytest.mark.parametrize("mode", ["uncertain", "neighbour"])
@pytest.mark.parametrize("n_groups", [1, 2, 3, 4])
@pytest.mark.parametrize("s_last", [0, 5, 6, 7])
def test_partition_invariants(fig8: TransitionGraph, mode: str, n_groups: int, s_last: int) -> None:
    groups = divide_boundary(fig8, mode, n_groups, s_last)  # type: ignore[arg-type]
    assert len(groups) == n_groups
    rests = []
    for c in groups:
        assert c[-1] == s_last  # s_last in every group, appended last
        rest = c[:-1].tolist()
        assert s_last not in rest and rest == sorted(rest)
        rests.append(set(rest))
    for i in range(n_groups):
        for j in range(i + 1, n_groups):
            assert not rests[i] & rests[j]  # disjoint apart from s_last
    assert set().union(*rests) | {s_last} == set(fig8.boundary) | {s_last}


def test_bigger_random_graph_invariants() -> None:
    rng = np.random.default_rng(3)
    g = TransitionGraph("continuous", max_degree=6)
    for _ in range(400):
        u, v = rng.integers(0, 60, size=2)
        g.add_transition(u, v)
    for mode in ("uncertain", "neighbour"):
        groups = divide_boundary(g, mode, 3, 0)  # type: ignore[arg-type]
        union = np.concatenate([c[:-1] for c in groups])
        assert np.unique(union).size == union.size
        assert set(union.tolist()) | {0} == set(g.boundary) | {0}


def test_validation(fig8: TransitionGraph) -> None:
    with pytest.raises(ValueError, match="mode"):
        divide_boundary(fig8, "random", 3, 7)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="n_groups"):
        divide_boundary(fig8, "uncertain", 0, 7)
    with pytest.raises(ValueError, match="s_last=42"):
        divide_boundary(fig8, "neighbour", 3, 42)


def test_candidates_and_best_in_group(fig8: TransitionGraph) -> None:
    groups = divide_by_uncertainty(fig8, 3, s_last=7)
    nodes = group_candidates(groups)
    assert nodes.tolist() == [5, 6, 7]
    values = np.array([1.0, 3.0, 2.0])  # V(s5), V(s6), V(s7)
    assert [best_in_group(c, nodes, values) for c in groups] == [7, 6, 7]  # Eq. (4)
    # ties go to the boundary node (first in group order); non-finite values are skipped
    assert best_in_group(groups[0], nodes, np.array([2.0, 3.0, 2.0])) == 5
    assert best_in_group(groups[1], nodes, np.array([1.0, -np.inf, 2.0])) == 7
    assert best_in_group(groups[1], nodes, np.array([1.0, np.nan, np.nan])) == 7
    with pytest.raises(ValueError, match="missing"):
        best_in_group(np.array([4, 7]), nodes, values)


def test_group_features_hand_computed(fig8: TransitionGraph) -> None:
    # Visits (edges touching a node, each added once): s5 = 2, s6 = 1, s7 = 4.
    # Hops from s_last = s7: s5 = 4, s6 = 2, s7 = 0. Hops from start = s0: s5 = 2, s6 = 3, s7 = 3.
    groups = divide_by_uncertainty(fig8, 3, s_last=7)  # [[5, 7], [6, 7], [7]]
    values = np.array([1.0, 3.0, 2.0])  # aligned with group_candidates: [5, 6, 7]
    feats = group_features(groups, fig8, values, s_last=7, start=0, hop_cap=4)
    assert feats.shape == (3, N_GROUP_FEATURES) == (3, len(GROUP_FEATURE_NAMES))
    expected = np.array(
        [
            # log|C|, mean unc, max unc, max V, mean V, hops last, hops start, log(1+visits), n/N
            [np.log(2), 0.25, 0.5, 2.0, 1.5, (4 + 0) / 2 / 4, (2 + 3) / 2 / 4, np.log(4.0), 1 / 3],
            [np.log(2), 0.5, 1.0, 3.0, 2.5, (2 + 0) / 2 / 4, (3 + 3) / 2 / 4, np.log(3.5), 2 / 3],
            [0.0, 0.0, 0.0, 2.0, 2.0, 0.0, 3 / 4, np.log(5.0), 1.0],
        ]
    )
    np.testing.assert_allclose(feats, expected)
    # hop clipping: with cap 2, s5 (4 hops from s7) counts as 2.
    feats2 = group_features(groups, fig8, values, s_last=7, start=0, hop_cap=2)
    assert feats2[0, 5] == pytest.approx((2 + 0) / 2 / 2)
    # unreachable counts as the cap: nothing is reachable from s6 except itself.
    feats3 = group_features(groups, fig8, values, s_last=7, start=6, hop_cap=4)
    assert feats3[:, 6].tolist() == [1.0, 0.5, 1.0]
    # precomputed BFS results give the same features
    feats4 = group_features(
        groups,
        fig8,
        values,
        7,
        0,
        hop_cap=4,
        hops_from_last=fig8.bfs_hops(7),
        hops_from_start=fig8.bfs_hops(0),
    )
    np.testing.assert_allclose(feats4, feats)
    with pytest.raises(ValueError, match="shape"):
        group_features(groups, fig8, values[:2], s_last=7, start=0)
