"""gsrl.target_share: the real target itself on a share of episodes once it is on the map."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from gsrl import state as tree_state
from gsrl.proposers.parts import Choice
from gsrl.proposers.parts.target_share import TargetShare

MakeChoice = Callable[..., Choice]


def test_only_once_the_targets_cell_is_a_node(make_choice: MakeChoice) -> None:
    part = TargetShare(0.5, seed=3)
    unknown = make_choice([0] * 6, [5], target=5.5)
    unknown.graph = type(unknown.graph)("continuous", max_degree=9)   # an empty map
    unknown.graph.add_node(0, np.zeros(1), np.array([0.5]))
    for _ in range(20):
        assert part.chosen(unknown) is None
    assert unknown.stats == {"goal/target_known": 0.0, "goal/target_pursued": 0.0}
    draws = np.random.default_rng(3)                   # no draw was made so far
    known = make_choice([0] * 6, [5], target=5.5)      # cell 5 is on the corridor
    for _ in range(50):
        goal = part.chosen(known)
        pursued = bool(draws.random() < 0.5)
        assert known.stats["goal/target_pursued"] == float(pursued)
        if pursued:
            np.testing.assert_array_equal(goal, [5.5])
        else:
            assert goal is None


def test_state_is_the_generator() -> None:
    part = TargetShare(0.3, seed=0)
    part.rng.random()
    other = TargetShare(0.3, seed=99)
    tree, arrays, tensors = tree_state.capture(part)      # as a checkpoint saves it
    tree_state.restore(tree, arrays, tensors, into=other)
    assert other.rng is not part.rng and other.rng.random() == part.rng.random()
    with pytest.raises(ValueError, match="target_share"):
        TargetShare(1.5)


def test_before_the_target_is_mapped_with_its_own_share(make_choice: MakeChoice) -> None:
    """``unmapped`` is the probability while g*'s cell is no node, ``share`` once it is; each
    episode makes one draw from the part's generator."""
    part = TargetShare(0.5, seed=4, unmapped=0.25)
    unknown = make_choice([0] * 6, [5], target=5.5)
    unknown.graph = type(unknown.graph)("continuous", max_degree=9)
    unknown.graph.add_node(0, np.zeros(1), np.array([0.5]))
    known = make_choice([0] * 6, [5], target=5.5)
    draws = np.random.default_rng(4)
    for choice, share in [(unknown, 0.25)] * 40 + [(known, 0.5)] * 40:
        goal = part.chosen(choice)
        pursued = bool(draws.random() < share)
        assert choice.stats == {"goal/target_known": float(choice is known),
                                "goal/target_pursued": float(pursued)}
        assert (goal is not None) == pursued
    with pytest.raises(ValueError, match="target_share_unmapped"):
        TargetShare(0.5, unmapped=-0.1)


def test_the_config_builds_the_part_for_either_share() -> None:
    from gsrl.config.loading import build_config

    def part(*sets: str) -> TargetShare | None:
        return TargetShare.from_config(build_config(sets=["algo=gsrl", *sets]).validate())

    default = part()
    assert default is not None and (default.share, default.unmapped) == (0.5, 0.0)
    assert part("gsrl.method=paper") is None
    early = part("gsrl.method=paper", "gsrl.target_share_unmapped=1.0")
    assert early is not None and (early.share, early.unmapped) == (0.0, 1.0)
