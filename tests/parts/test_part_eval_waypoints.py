"""gsrl.eval_waypoints: test-time planning on the graph, through the parts' evaluation
wrapper."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from gsrl.config import build_config
from gsrl.envs.presets import make_env
from gsrl.proposers.graph_feed import GraphFeed
from gsrl.proposers.parts import build_parts, parts_eval_wrapper
from gsrl.proposers.parts.eval_waypoints import EvalWaypoints
from gsrl.sb3.wrappers import WaypointWrapper


def test_the_evaluation_env_sees_waypoints_towards_the_real_target(
        u_far_feed: Callable[[np.ndarray], GraphFeed]) -> None:
    first = make_env("PointMaze-U-Far").reset(seed=0)[0]
    start, target = first["achieved_goal"].astype(np.float64), first["desired_goal"]
    feed = u_far_feed(start)
    wrap = parts_eval_wrapper([EvalWaypoints(4, patience=3)], feed)
    assert wrap is not None
    env = wrap(make_env("PointMaze-U-Far"))
    assert isinstance(env, WaypointWrapper) and not env.relabel_reward and env.patience == 3
    obs, _ = env.reset(seed=0)
    assert not np.allclose(obs["desired_goal"], target)            # a waypoint
    _, reward, _, _, info = env.step(np.zeros(2, np.float32))
    assert reward == -1.0 and info["is_success"] == 0.0            # the env's own, unchanged


def test_only_parts_that_plan_give_an_evaluation_wrapper() -> None:
    default = build_parts(build_config(sets=["env=PointMaze-U-Far"]))
    assert [type(p) for p in default if p.plans_at_test_time] == [EvalWaypoints]
    off = build_parts(build_config(sets=["env=PointMaze-U-Far", "gsrl.eval_waypoints=false"]))
    assert parts_eval_wrapper(off, None) is None  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="hops"):
        EvalWaypoints(0)
