"""Related experience index (Eq. 7, Alg. 1 line 13), incl. circular-buffer wrap-around."""

import numpy as np

from gsrl.core.episode_index import EpisodeIndex
from gsrl.core.graph import TransitionGraph


def test_add_query_forget() -> None:
    idx = EpisodeIndex()
    idx.add_episode(3, [1, 2, 2, 5])
    idx.add_episode(1, np.array([2, 7]))
    idx.add(4, 9)
    assert len(idx) == 3 and 3 in idx and 2 not in idx
    assert idx.episode_ids().tolist() == [1, 3, 4]
    assert idx.episodes_of(2).tolist() == [1, 3]
    assert idx.cells_of(3).tolist() == [1, 2, 5]
    assert idx.episodes_touching([5, 7]).tolist() == [1, 3]
    assert idx.episodes_touching(np.array([100])).tolist() == []
    assert idx.episodes_touching([]).dtype == np.int64
    assert idx.forget(3) is True
    assert idx.forget(3) is False  # unknown: no-op
    assert idx.episodes_of(2).tolist() == [1]
    assert idx.episodes_of(5).tolist() == []
    assert idx.episodes_touching([1, 2, 5, 7, 9]).tolist() == [1, 4]
    idx.add_episode(1, {8})  # merges; any iterable of ints
    assert idx.cells_of(1).tolist() == [2, 7, 8]


def test_wrap_around_of_a_circular_buffer() -> None:
    capacity = 3
    idx = EpisodeIndex()
    for e in range(12):
        if e >= capacity:
            assert idx.forget(e - capacity)  # episode e - C leaves the buffer when e arrives
        idx.add_episode(e, [e % 4, 100 + e])
        alive = list(range(max(0, e - capacity + 1), e + 1))
        assert len(idx) == len(alive)
        assert idx.episode_ids().tolist() == alive
        everything = list(range(4)) + [100 + k for k in range(12)]
        assert idx.episodes_touching(everything).tolist() == alive
        for k in range(e + 1):
            got = idx.episodes_of(100 + k).tolist()
            assert got == ([k] if k in alive else [])
        # no stale entries: the index only holds cells of live episodes
        state = idx.state_dict()
        assert set(state["cells"].tolist()) == {c for k in alive for c in (k % 4, 100 + k)}


def test_related_episodes_use_the_one_hop_neighbourhood() -> None:
    g = TransitionGraph("continuous", max_degree=4)
    for u, v in [(0, 1), (1, 2), (2, 3)]:
        g.add_transition(u, v)
    g.add_node(5)
    idx = EpisodeIndex()
    idx.add_episode(10, [0])
    idx.add_episode(11, [2])
    idx.add_episode(12, [5])
    idx.add_episode(13, [99])
    assert idx.related_episodes(g, [1]).tolist() == [10, 11]  # N^1(1) = {0, 1, 2}
    assert idx.related_episodes(g, np.array([3])).tolist() == [11]  # N^1(3) = {2, 3}
    assert idx.related_episodes(g, [5]).tolist() == [12]
    assert idx.related_episodes(g, [99]).tolist() == [13]  # unknown to the graph: itself only
    assert idx.related_episodes(g, [0, 3]).tolist() == [10, 11]
    assert idx.related_episodes(g, []).tolist() == []
    # the graph's own index, filled by add_transition(episode=...)
    g.add_transition(3, 4, episode=20)
    assert g.episodes.related_episodes(g, [2]).tolist() == [20]


def test_state_dict_round_trip() -> None:
    idx = EpisodeIndex()
    idx.add_episode(5, [3, 1])
    idx.add_episode(2, [1, 4])
    idx.add_episode(9, [])
    state = idx.state_dict()
    assert state["episodes"].tolist() == [2, 5, 9]
    assert state["cell_ptr"].tolist() == [0, 2, 4, 4]
    assert state["cells"].tolist() == [1, 4, 1, 3]
    back = EpisodeIndex.from_state_dict(state)
    assert len(back) == 3
    for c in (1, 3, 4):
        assert back.episodes_of(c).tolist() == idx.episodes_of(c).tolist()
    assert EpisodeIndex.from_state_dict(EpisodeIndex().state_dict()).episode_ids().size == 0
