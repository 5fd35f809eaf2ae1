"""gsrl.stuck_explore: after k missed episodes in a row the model acts at random, more so with
every further miss, until a behaviour goal is reached."""

from __future__ import annotations

import dataclasses

import pytest

from gsrl import state as tree_state
from gsrl.config import build_config
from gsrl.proposers.parts import build_parts
from gsrl.proposers.parts.base import add_random_prob
from gsrl.proposers.parts.go_explore import GoExplore
from gsrl.proposers.parts.stuck_explore import StuckExplore


class _Model:
    extra_random_prob = None


def test_the_extra_random_probability_by_hand() -> None:
    part = StuckExplore(3)
    model = _Model()
    part.attach(model)  # type: ignore[arg-type]
    probs = []
    for reached in (False, False, False, False, False, False, True, False):
        part.episode_end(reached, goal_cell=4)
        probs.append(model.extra_random_prob())
    # misses 1, 2: nothing; 3: 1/3; 4: 2/3; 5, 6: fully random; reached: 0; a new miss: 0
    assert probs == pytest.approx([0, 0, 1 / 3, 2 / 3, 1, 1, 0, 0])


def test_one_miss_suffices_with_k_1_and_any_reached_goal_ends_it() -> None:
    part = StuckExplore(1)
    part.episode_end(False, None)         # an episode that pursued another goal counts too
    assert part.random_prob() == 1.0
    part.episode_end(True, None)
    assert part.random_prob() == 0.0


def test_it_adds_to_go_explore_capped_at_one() -> None:
    model = _Model()
    add_random_prob(model, lambda: 0.3)  # type: ignore[arg-type]   # go-explore, attached first
    part = StuckExplore(2)
    part.attach(model)  # type: ignore[arg-type]
    for _ in range(2):
        part.episode_end(False, 1)
    assert model.extra_random_prob() == pytest.approx(0.3 + 0.5)
    part.episode_end(False, 1)
    assert model.extra_random_prob() == 1.0


def test_the_config_key_switches_it_on_after_go_explore_and_checkpoints_its_count() -> None:
    kinds = [type(p) for p in build_parts(build_config(
        sets=["env=PointMaze-U-Far", "gsrl.stuck_explore=4"]))]
    assert kinds.index(StuckExplore) == kinds.index(GoExplore) + 1
    assert StuckExplore not in [type(p) for p in build_parts(build_config(
        sets=["env=PointMaze-U-Far"]))]
    part = StuckExplore(4)
    for _ in range(5):
        part.episode_end(False, 2)
    tree, arrays, tensors = tree_state.capture([part])
    again = StuckExplore(4)
    tree_state.restore(tree, arrays, tensors, into=[again])
    assert again.misses == 5 and again.random_prob() == pytest.approx(0.5)
    with pytest.raises(ValueError, match="stuck_explore"):
        StuckExplore(0)


def test_a_built_agent_acts_at_random_once_stuck() -> None:
    """Through make_agent: the DDPG model's random-action share follows the part's count."""
    from gsrl.agent import make_agent
    from gsrl.config import TrainConfig

    agent = make_agent("PointMaze-U-Far", TrainConfig(
        steps=1000, buffer_size=2000, net_arch=(8,), progress_bar=False, threads=1,
        gsrl=dataclasses.replace(TrainConfig().gsrl, stuck_explore=2, go_explore=0.0)))
    part = next(p for p in agent.proposer.parts if isinstance(p, StuckExplore))
    assert agent.model.extra_random_prob() == 0.0   # type: ignore[attr-defined]
    for _ in range(3):
        part.episode_end(False, None)
    assert agent.model.extra_random_prob() == 1.0   # type: ignore[attr-defined]
