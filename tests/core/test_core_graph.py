"""Hand-built checks of the transition graph (Sec. 3.1, Def. 1, App. A, Alg. 1 line 11)."""

import time

import numpy as np
import pytest

from gsrl.core.graph import TransitionGraph


def _as_sets(g: TransitionGraph) -> tuple[set, set]:
    return set(g.boundary), set(g.boundary_array().tolist())


def test_continuous_certainty_is_out_degree_and_boundary_is_incremental() -> None:
    g = TransitionGraph("continuous", max_degree=2)
    assert g.action_space_size == 2
    assert g.add_transition(0, 1) is True
    assert (g.certainty(0), g.uncertainty(0)) == (1, 1)
    assert (g.certainty(1), g.uncertainty(1)) == (0, 2)
    assert g.boundary == {0, 1}
    assert g.add_transition(0, 1) is False  # repeated edge: nothing changes
    assert g.certainty(0) == 1 and g.n_edges == 1
    assert g.in_boundary(0)
    g.add_transition(0, 0)  # self-loop counts toward out-degree: cert(0) reaches |A| = 2
    assert g.certainty(0) == 2 and g.uncertainty(0) == 0
    assert not g.in_boundary(0)
    assert g.boundary == {1}
    g.add_transition(0, 2)  # beyond |A|: uncertainty stays clipped at 0
    assert g.certainty(0) == 3 and g.uncertainty(0) == 0
    assert _as_sets(g) == ({1, 2}, {1, 2})
    assert g.boundary_array().tolist() == [1, 2]
    assert (g.n_nodes, g.n_edges, g.n_boundary) == (3, 3, 2)
    assert g.out_neighbours(0).tolist() == [0, 1, 2]
    assert g.in_neighbours(0).tolist() == [0]
    assert g.in_neighbours(1).tolist() == [0]
    assert g.neighbourhood(1).tolist() == [0, 1]
    assert g.neighbourhood(0).tolist() == [0, 1, 2]
    assert g.nodes().tolist() == [0, 1, 2]
    assert g.edges().tolist() == [[0, 0], [0, 1], [0, 2]]
    assert g.actions_taken(0).size == 0


def test_discrete_certainty_counts_distinct_actions() -> None:
    g = TransitionGraph("discrete", n_actions=3)
    g.add_transition(0, 1, action_key=0)
    g.add_transition(0, 1, action_key=1)  # same edge, new action: cert 2
    assert g.certainty(0) == 2 and g.uncertainty(0) == 1 and g.in_boundary(0)
    assert g.n_edges == 1
    g.add_transition(0, 2, action_key=2)  # third distinct action: leaves the boundary
    assert g.certainty(0) == 3 and not g.in_boundary(0)
    g.add_transition(1, 1, action_key=0)
    g.add_transition(1, 0, action_key=0)  # out-degree 2 but one distinct action
    assert g.out_degree(1) == 2 and g.certainty(1) == 1 and g.uncertainty(1) == 2
    assert g.certainty(2) == 0 and g.uncertainty(2) == 3
    assert g.boundary == {1, 2}
    assert g.actions_taken(0).tolist() == [0, 1, 2]
    assert g.actions_taken(1).tolist() == [0]
    assert g.certainty_array(np.array([0, 1, 2])).tolist() == [3, 1, 0]
    assert g.uncertainty_array([0, 1, 2]).tolist() == [0, 2, 3]
    with pytest.raises(ValueError, match="action_key"):
        g.add_transition(2, 0)


def test_node_leaves_boundary_exactly_when_certainty_reaches_a() -> None:
    size_a = 5
    g = TransitionGraph("continuous", max_degree=size_a)
    for k in range(1, 8):
        g.add_transition(0, k)
        assert g.in_boundary(0) == (k < size_a), k


def test_constructor_validation() -> None:
    with pytest.raises(ValueError, match="mode"):
        TransitionGraph("hybrid", n_actions=3)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="n_actions"):
        TransitionGraph("discrete")
    with pytest.raises(ValueError, match="max_degree"):
        TransitionGraph("continuous", n_actions=4)
    with pytest.raises(ValueError, match="max_degree"):
        TransitionGraph("continuous", max_degree=0)


def test_unknown_nodes_raise_and_contains() -> None:
    g = TransitionGraph("continuous", max_degree=3)
    g.add_node(4)
    assert 4 in g and 5 not in g and len(g) == 1
    assert g.add_node(4) is False
    assert g.boundary == {4}
    for fn in (g.certainty, g.uncertainty, g.visit_count, g.out_neighbours, g.bfs_hops):
        with pytest.raises(KeyError):
            fn(5)


def test_visit_counts() -> None:
    g = TransitionGraph("continuous", max_degree=9)
    g.add_transition(0, 1)
    g.add_transition(1, 1)  # self-loop: +1 once
    g.add_transition(1, 2)
    assert [g.visit_count(u) for u in (0, 1, 2)] == [1, 3, 1]
    assert g.visit_counts(np.array([2, 0])).tolist() == [1, 1]


def test_bfs_and_shortest_path() -> None:
    # 0 -> 1 -> 2 -> 3, 0 -> 4 -> 3, 3 -> 0, 5 isolated.
    g = TransitionGraph("continuous", max_degree=9)
    for u, v in [(0, 1), (1, 2), (2, 3), (0, 4), (4, 3), (3, 0)]:
        g.add_transition(u, v)
    g.add_node(5)
    assert g.bfs_hops(0) == {0: 0, 1: 1, 4: 1, 2: 2, 3: 2}
    assert g.bfs_hops(0, max_hops=1) == {0: 0, 1: 1, 4: 1}
    assert g.bfs_hops(0, max_hops=0) == {0: 0}
    assert g.bfs_hops(2) == {2: 0, 3: 1, 0: 2, 1: 3, 4: 3}
    assert g.bfs_hops(5) == {5: 0}
    assert g.shortest_path(0, 3) == [0, 4, 3]
    assert g.shortest_path(1, 4) == [1, 2, 3, 0, 4]
    assert g.shortest_path(2, 2) == [2]
    assert g.shortest_path(0, 5) is None
    assert g.shortest_path(0, 99) is None
    assert g.shortest_path(99, 0) is None
    assert [lvl for lvl in g.bfs_levels(0)] == [{0}, {1, 4}, {2, 3}]


def test_shortest_path_ties_take_smallest_predecessor() -> None:
    g = TransitionGraph("continuous", max_degree=9)
    for u, v in [(0, 7), (0, 3), (7, 9), (3, 9)]:
        g.add_transition(u, v)
    assert g.shortest_path(0, 9) == [0, 3, 9]


def test_representatives_are_latest_and_grow() -> None:
    g = TransitionGraph("continuous", max_degree=9)
    o = lambda k: np.full(3, float(k))  # noqa: E731
    a = lambda k: np.array([k, -k], dtype=np.float64)  # noqa: E731
    with pytest.raises(ValueError, match="no representative"):
        g.representatives([0])
    g.add_transition(0, 1, obs=o(0), ag=a(0), obs_next=o(1), ag_next=a(1))
    g.add_transition(2, 1, obs_next=o(11), ag_next=a(11))  # later visit of cell 1 wins
    g.add_transition(0, 0, obs=o(5), ag=a(5), obs_next=o(6), ag_next=a(6))  # self-loop: next wins
    obs, ag = g.representatives(np.array([1, 0, 2]))
    np.testing.assert_array_equal(obs[:2], [o(11), o(6)])
    np.testing.assert_array_equal(ag[:2], [a(11), a(6)])
    assert np.isnan(obs[2]).all() and np.isnan(ag[2]).all()
    assert g.has_representative([1, 0, 2]).tolist() == [True, True, False]
    np.testing.assert_array_equal(g.representative_goal(1), a(11))
    # Grow well past the initial capacity: rows stay aligned with their nodes.
    for k in range(3, 300):
        g.add_transition(k - 1, k, obs_next=o(k), ag_next=a(k))
    nodes = np.array([299, 150, 3, 64, 65])
    obs, ag = g.representatives(nodes)
    np.testing.assert_array_equal(obs[:, 0], nodes)
    np.testing.assert_array_equal(ag[:, 1], -nodes)
    assert g.index_of(nodes).tolist() == [g.nodes().tolist().index(c) for c in nodes]


def test_episodes_recorded_per_node() -> None:
    g = TransitionGraph("continuous", max_degree=9)
    g.add_transition(0, 1, episode=7)
    g.add_transition(1, 2, episode=8)
    g.add_transition(2, 2, episode=8)
    assert g.episodes.episodes_of(1).tolist() == [7, 8]
    assert g.episodes.episodes_of(2).tolist() == [8]
    g.episodes.forget(7)
    assert g.episodes.episodes_of(0).tolist() == []
    assert g.episodes.cells_of(8).tolist() == [1, 2]


def _round_trip_equal(g: TransitionGraph) -> None:
    h = TransitionGraph.from_state_dict(g.state_dict())
    s, t = g.state_dict(), h.state_dict()
    assert s.keys() == t.keys()
    for k in s:
        if isinstance(s[k], dict):
            for kk in s[k]:
                np.testing.assert_array_equal(s[k][kk], t[k][kk])
        elif isinstance(s[k], np.ndarray):
            np.testing.assert_array_equal(s[k], t[k])
        else:
            assert s[k] == t[k]
    assert set(h.boundary) == set(g.boundary)
    assert (h.n_nodes, h.n_edges) == (g.n_nodes, g.n_edges)
    for u in g.nodes().tolist():
        assert h.certainty(u) == g.certainty(u)
        assert h.visit_count(u) == g.visit_count(u)
        assert h.out_neighbours(u).tolist() == g.out_neighbours(u).tolist()
        assert h.in_neighbours(u).tolist() == g.in_neighbours(u).tolist()


@pytest.mark.parametrize("mode", ["continuous", "discrete"])
def test_state_dict_round_trip(mode: str) -> None:
    rng = np.random.default_rng(0)
    g = TransitionGraph(mode, n_actions=4, max_degree=3)  # type: ignore[arg-type]
    _round_trip_equal(g)  # empty graph
    for t in range(300):
        u, v = rng.integers(0, 40, size=2)
        g.add_transition(
            u,
            v,
            action_key=int(rng.integers(4)),
            episode=t // 50,
            obs_next=rng.normal(size=5),
            ag_next=rng.normal(size=2),
        )
    _round_trip_equal(g)
    # every stored value is a plain array / list / scalar / None (no pickled objects)
    for value in g.state_dict().values():
        assert value is None or isinstance(value, (np.ndarray, dict, str, int))


def _grid_walk(n: int, size: int, seed: int) -> tuple[list[int], list[int]]:
    """A clipped random walk with 8 moves + stay on a size x size grid: cells and actions."""
    rng = np.random.default_rng(seed)
    acts = rng.integers(0, 9, size=n).tolist()
    x = y = size // 2
    cells = [x * size + y]
    for a in acts:
        x = min(max(x + a // 3 - 1, 0), size - 1)
        y = min(max(y + a % 3 - 1, 0), size - 1)
        cells.append(x * size + y)
    return cells, acts


@pytest.mark.parametrize("mode", ["continuous", "discrete"])
def test_200k_transitions_bounded_and_fast(mode: str) -> None:
    n, size = 200_000, 20
    cells, acts = _grid_walk(n, size, seed=1)
    g = TransitionGraph(mode, n_actions=9, max_degree=9)  # type: ignore[arg-type]
    t0 = time.perf_counter()
    for t in range(n):
        g.add_transition(cells[t], cells[t + 1], acts[t], episode=t // 200)
    elapsed = time.perf_counter() - t0
    print(f"{mode}: {elapsed / n * 1e6:.2f} us per add_transition")
    assert g.n_nodes <= size * size
    assert g.n_edges <= size * size * 9
    assert g.n_boundary <= g.n_nodes
    assert len(g.episodes) == n // 200
    if mode == "discrete":
        assert g.n_boundary == 0  # every cell has seen all 9 actions after 200k steps
    assert elapsed < 30.0  # very generous: ~1-3 us per transition on a quiet core


def test_index_of_gives_missing_nodes_the_index_asked_for() -> None:
    g = TransitionGraph("continuous", max_degree=2)
    g.add_transition(7, 3)
    g.add_transition(3, 9)
    np.testing.assert_array_equal(g.index_of([9, 7, 3]), [2, 0, 1])   # insertion order
    np.testing.assert_array_equal(g.index_of(np.array([3, 5, 9]), missing=-1), [1, -1, 2])
    assert g.index_of(np.zeros(0, dtype=np.int64)).shape == (0,)
    with pytest.raises(KeyError):
        g.index_of([5])
