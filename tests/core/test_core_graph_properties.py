"""Property tests: incremental graph bookkeeping equals a from-scratch recomputation."""

import itertools
from collections import defaultdict

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from gsrl.core.graph import TransitionGraph
from gsrl.core.groups import divide_boundary

transitions = st.lists(
    st.tuples(st.integers(0, 7), st.integers(0, 7), st.integers(0, 3)), max_size=60
)


@settings(max_examples=150, deadline=None)
@given(
    seq=transitions,
    mode=st.sampled_from(["discrete", "continuous"]),
    size_a=st.integers(1, 5),
)
def test_incremental_equals_from_scratch(seq: list, mode: str, size_a: int) -> None:
    g = TransitionGraph(mode, n_actions=size_a, max_degree=size_a)  # type: ignore[arg-type]
    for u, v, a in seq:
        g.add_transition(u, v, action_key=a)

    nodes = {x for u, v, _ in seq for x in (u, v)}
    edges = {(u, v) for u, v, _ in seq}
    taken: dict[int, set] = defaultdict(set)
    for u, v, a in seq:
        taken[u].add(a if mode == "discrete" else v)
    cert = {u: len(taken[u]) for u in nodes}
    boundary = {u for u in nodes if max(size_a - cert[u], 0) > 0}

    assert g.n_nodes == len(nodes)
    assert set(g.nodes().tolist()) == nodes
    assert g.n_edges == len(edges)
    assert {tuple(e) for e in g.edges().tolist()} == edges
    assert set(g.boundary) == boundary
    assert g.boundary_array().tolist() == sorted(boundary)
    for u in nodes:
        assert g.certainty(u) == cert[u]
        assert g.uncertainty(u) == max(size_a - cert[u], 0)
        assert g.out_neighbours(u).tolist() == sorted(v for x, v in edges if x == u)
        assert g.in_neighbours(u).tolist() == sorted(x for x, v in edges if v == u)
    # round trip keeps everything
    h = TransitionGraph.from_state_dict(g.state_dict())
    assert set(h.boundary) == boundary and h.n_edges == len(edges)
    # group partition invariants on arbitrary graphs
    if nodes:
        s_last = min(nodes)
        for gm in ("uncertain", "neighbour"):
            groups = divide_boundary(g, gm, 3, s_last)  # type: ignore[arg-type]
            rest = np.concatenate([c[:-1] for c in groups])
            assert all(c[-1] == s_last for c in groups)
            assert np.unique(rest).size == rest.size
            assert set(rest.tolist()) | {s_last} == boundary | {s_last}


@settings(max_examples=100, deadline=None)
@given(seq=transitions, src=st.integers(0, 7), dst=st.integers(0, 7))
def test_shortest_path_is_a_shortest_walk(seq: list, src: int, dst: int) -> None:
    g = TransitionGraph("continuous", max_degree=9)
    for u, v, _ in seq:
        g.add_transition(u, v)
    path = g.shortest_path(src, dst)
    if src not in g or dst not in g:
        assert path is None
        return
    hops = g.bfs_hops(src)
    if dst not in hops:
        assert path is None
        return
    assert path is not None
    assert path[0] == src and path[-1] == dst and len(path) == hops[dst] + 1
    for a, b in itertools.pairwise(path):
        assert b in g.out_neighbours(a).tolist()
