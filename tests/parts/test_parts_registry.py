"""The list of parts: what each configuration switches on, in which order, and the parts'
own state through a checkpoint's snapshot."""

from __future__ import annotations

import dataclasses

import pytest

from gsrl import state as tree_state
from gsrl.config import ConfigError, GSRLConfig, build_config
from gsrl.proposers.parts import PARTS, build_parts
from gsrl.proposers.parts.certainty import GoodTuring
from gsrl.proposers.parts.depth import Depth
from gsrl.proposers.parts.eval_waypoints import EvalWaypoints
from gsrl.proposers.parts.give_up import GiveUp
from gsrl.proposers.parts.go_explore import GoExplore
from gsrl.proposers.parts.last_candidate import LastOnBoundary
from gsrl.proposers.parts.reach import HopReach
from gsrl.proposers.parts.target_share import TargetShare
from gsrl.proposers.parts.waypoints import Waypoints


def _kinds(*sets: str) -> list[type]:
    return [type(p) for p in build_parts(build_config(sets=["env=PointMaze-U-Far", *sets]))]


def test_the_default_the_paper_and_the_hop_curriculum() -> None:
    assert _kinds() == [GoodTuring, LastOnBoundary, GiveUp, Depth, TargetShare, Waypoints,
                        GoExplore, EvalWaypoints]
    assert _kinds("gsrl.method=paper") == [] == _kinds("gsrl.variant=paper")
    assert _kinds("gsrl.reach=hops", "gsrl.depth=0") == [
        GoodTuring, LastOnBoundary, GiveUp, HopReach, TargetShare, Waypoints, GoExplore,
        EvalWaypoints]
    assert _kinds("gsrl.method=paper", "gsrl.reach=hops", "gsrl.go_explore=0.1") == [
        HopReach, GoExplore]


def test_every_part_names_a_gsrl_key() -> None:
    keys = {f"gsrl.{f.name}" for f in dataclasses.fields(GSRLConfig)}
    assert all(cls.key in keys for cls in PARTS)
    assert len({cls for cls in PARTS}) == len(PARTS)


def test_a_part_that_refuses_its_settings_is_a_config_error(monkeypatch) -> None:
    def refuse(self: Depth, weight: float) -> None:
        raise ValueError("depth says no")

    config = build_config(sets=["env=PointMaze-U-Far"])
    monkeypatch.setattr(Depth, "__init__", refuse)
    with pytest.raises(ConfigError, match=r"^gsrl\.depth: depth says no$"):
        build_parts(config)


def test_each_part_restores_its_own_state_from_a_snapshot() -> None:
    config = build_config(sets=["env=PointMaze-U-Far", "gsrl.reach=hops"])
    parts = build_parts(config)
    give_up = next(p for p in parts if isinstance(p, GiveUp))
    reach = next(p for p in parts if isinstance(p, HopReach))
    share = next(p for p in parts if isinstance(p, TargetShare))
    give_up.misses = {4: 1, 9: 3}
    reach.cutoff.record(1.0)
    reach.cutoff.radius = 17
    share.rng.random()
    tree, arrays, tensors = tree_state.capture(parts)
    rebuilt = build_parts(config)
    tree_state.restore(tree, arrays, tensors, into=rebuilt)
    got = {type(p): p for p in rebuilt}
    assert got[GiveUp].misses == {4: 1, 9: 3}
    assert got[HopReach].cutoff.radius == 17 and list(got[HopReach].cutoff.outcomes) == [1.0]
    assert got[TargetShare].rng.random() == share.rng.random()
    # a run built with other parts cannot take this snapshot
    with pytest.raises(tree_state.StateError):
        tree_state.restore(tree, arrays, tensors, into=build_parts(build_config(
            sets=["env=PointMaze-U-Far"])))
