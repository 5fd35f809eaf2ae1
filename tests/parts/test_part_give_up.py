"""gsrl.give_up: a cell missed k episodes in a row ranks below every other candidate."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from gsrl.config import ConfigError, build_config
from gsrl.core.groups import best_in_group
from gsrl.proposers.parts import Choice, build_parts
from gsrl.proposers.parts.give_up import GiveUp

MakeChoice = Callable[..., Choice]


def _best(part: GiveUp, choice) -> int:
    return best_in_group(choice.group, choice.nodes, choice.values, [part.verdict(choice)])


def test_missed_k_times_in_a_row_until_reached(make_choice: MakeChoice) -> None:
    part = GiveUp(2)
    choice = make_choice([-5, -4, -3, -2, -1, 0], [2, 3, 4, 5])
    assert _best(part, choice) == 5 and choice.stats["goal/given_up"] == 0.0
    part.episode_end(False, 5)
    assert _best(part, choice) == 5                    # one miss: still the best
    part.episode_end(False, 5)
    assert part.misses == {5: 2}
    assert _best(part, choice) == 4 and choice.stats["goal/given_up"] == 1.0
    part.episode_end(False, 4)
    part.episode_end(False, 4)
    part.episode_end(False, 3)
    assert _best(part, choice) == 3                    # 4 and 5 given up; 3 missed once
    part.episode_end(True, 5)                          # 5 reached (by chance): cleared
    assert part.misses == {4: 2, 3: 1} and _best(part, choice) == 5
    part.episode_end(False, None)                      # pursued another goal: not counted
    assert part.misses == {4: 2, 3: 1}


def test_every_candidate_given_up_ranks_by_exact_score(make_choice: MakeChoice) -> None:
    part = GiveUp(1)
    part.misses = {2: 1, 3: 1}
    choice = make_choice([0, 0, -12.34567, -12.34566, 0, 0], [2, 3])
    assert _best(part, choice) == 3                    # the higher score, not the first


def test_state_and_settings() -> None:
    part = GiveUp(3)
    part.misses[7] = 2
    state = part.get_state()
    other = GiveUp(3)
    other.set_state(state)
    assert other.misses == {7: 2} and other.misses is not part.misses
    with pytest.raises(ValueError, match="give_up"):
        GiveUp(0)
    assert not any(isinstance(p, GiveUp) for p in build_parts(
        build_config(sets=["env=PointMaze-U", "gsrl.give_up=0"])))
    with pytest.raises(ConfigError, match=r"gsrl\.give_up"):
        build_config(sets=["env=PointMaze-U", "gsrl.give_up=-1"])
    np.testing.assert_array_equal([p.k for p in build_parts(build_config(
        sets=["env=PointMaze-U"])) if isinstance(p, GiveUp)], [3])
