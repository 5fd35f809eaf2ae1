"""Hand-built maps for the parts' tests: a corridor of cells 0 .. 5 (1-D goals, one cell per
unit) walked once from cell 0, so every cell is on the boundary (|A| = 9) and cell ``c`` is
``c`` hops from the start; and PointMaze-U-Far's graph after one walk around the U."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from gsrl.core.discretiser import UniformDiscretiser
from gsrl.core.graph import TransitionGraph
from gsrl.proposers.graph_feed import GraphFeed
from gsrl.proposers.parts import Choice
from maze_walks import u_far_walked_feed

PHI = UniformDiscretiser([0.0], [6.0], 6)     # goal x -> cell floor(x)


@pytest.fixture
def corridor() -> TransitionGraph:
    g = TransitionGraph("continuous", max_degree=9)
    g.add_node(0, np.zeros(1), np.array([0.5]))
    for c in range(5):
        g.add_transition(c, c + 1, obs_next=np.array([c + 1.5]), ag_next=np.array([c + 1.5]))
    return g


MakeChoice = Callable[..., Choice]


@pytest.fixture
def make_choice(corridor: TransitionGraph) -> MakeChoice:
    """``make_choice(values, group, s_last=5, target=5.5)``: a goal choice on the corridor,
    every cell a candidate."""

    def make(values: list[float], group: list[int], s_last: int = 5,
             target: float = 5.5) -> Choice:
        return Choice(corridor, PHI, np.arange(6), np.asarray(values, dtype=np.float64),
                      np.asarray(group, dtype=np.int64), s_last, 0, np.array([target]))

    return make


@pytest.fixture
def u_far_feed() -> Callable[[np.ndarray], GraphFeed]:
    """``u_far_feed(start)``: a graph feed on PointMaze-U-Far's 15 x 15 cells that recorded one
    walk around the U from ``start``: along y = 2.5, up x = 12.5, back along y = 12.5 (the
    far end, next to the target)."""

    return u_far_walked_feed
