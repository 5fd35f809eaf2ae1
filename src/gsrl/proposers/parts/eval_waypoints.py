"""``gsrl.eval_waypoints``: test-time planning on the graph (beyond the paper).

The evaluation env is wrapped in the training's :class:`~gsrl.sb3.wrappers.WaypointWrapper`
towards the real target, without reward relabelling (success stays the env's), on the run's
graph (read only): during training the live graph, in ``gsrl eval`` the final checkpoint's. As
MAP's ``map.eval_planner`` plans at test time. With ``patience`` > 0
(``gsrl.eval_waypoint_patience``) a waypoint not reached in that many steps ends the planning
for the episode: the policy then acts for the target itself.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from gsrl.proposers.parts.base import Part

if TYPE_CHECKING:
    import gymnasium as gym

    from gsrl.config import TrainConfig
    from gsrl.proposers.graph_feed import GraphFeed

__all__ = ["EvalWaypoints"]


class EvalWaypoints(Part):
    """An evaluation-env wrapper: waypoints towards the real target (module docstring).
    No state.

    :param hops: hops between waypoints (``gsrl.eval_waypoint_hops``), ``>= 1``
    :param patience: steps allowed per waypoint, 0 = no limit
    :param clearance: ``gsrl.eval_route_clearance``, the route's cost of a cell along a wall
    :param radius: ``gsrl.eval_route_clearance_radius``, in cells
    :param reach: ``gsrl.eval_waypoint_reach``, goal units (0: the graph rule)

    Each of the four is the training waypoints' key where nothing sets it
    (:data:`gsrl.config.EVAL_PLANNER_KEYS`).
    """

    key = "gsrl.eval_waypoints"
    plans_at_test_time = True

    def __init__(self, hops: int, patience: int = 0, clearance: float = 0.0, radius: int = 1,
                 reach: float = 0.0):
        if hops < 1 or patience < 0:
            raise ValueError(f"test-time waypoints need hops >= 1 and patience >= 0, got "
                             f"{hops} and {patience}")
        self.hops = int(hops)
        self.patience = int(patience)
        self.clearance = float(clearance)
        self.radius = int(radius)
        self.reach = float(reach)

    @classmethod
    def from_config(cls, config: TrainConfig) -> EvalWaypoints | None:
        g = config.gsrl
        if not g.eval_waypoints:
            return None
        return cls(g.eval_waypoint_hops, g.eval_waypoint_patience,
                   clearance=g.eval_route_clearance, radius=g.eval_route_clearance_radius,
                   reach=g.eval_waypoint_reach)

    def wrap_eval(self, env: gym.Env, feed: GraphFeed) -> gym.Env:
        from gsrl.sb3.wrappers import WaypointWrapper

        return WaypointWrapper(env, feed, self.hops, relabel_reward=False,
                               patience=self.patience, clearance=self.clearance,
                               radius=self.radius, reach=self.reach)
