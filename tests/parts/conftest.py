"""A tiny hand-built map for the parts' tests: a corridor of cells 0 .. 5 (1-D goals, one
cell per unit) walked once from cell 0, so every cell is on the boundary (|A| = 9) and cell
``c`` is ``c`` hops from the start."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from gsrl.core.discretiser import UniformDiscretiser
from gsrl.core.graph import TransitionGraph
from gsrl.proposers.parts import Choice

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
