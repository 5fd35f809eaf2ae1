"""``gsrl.waypoint_hops``: reach a far behaviour goal along the graph, a waypoint every ``k``
hops (beyond the paper).

While the behaviour goal's cell is more than ``k`` graph hops away, the policy is shown a
waypoint instead: the cell ``k`` hops down the graph's hop distance to the goal cell, as its
representative achieved goal, with the reward recomputed for it
(:class:`~gsrl.sb3.wrappers.WaypointWrapper` on the training env,
:class:`~gsrl.core.waypoints.GraphRoute`). ``info["is_success"]`` stays the behaviour goal's.
With ``to_target=False`` (``gsrl.waypoints_to_target``) an episode that pursues the real target
itself gets no waypoints; with ``store_target=True`` (``gsrl.target_route``) it gets them, and its
transitions are stored for the real target (its goal and reward) rather than for the waypoints
the policy saw. Landmark planners (MAP, SoRB) do the same over sampled states.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from gsrl.proposers.parts.base import Part

if TYPE_CHECKING:
    import gymnasium as gym

    from gsrl.config import TrainConfig
    from gsrl.sb3.wrappers import BehaviourGoalWrapper

__all__ = ["Waypoints"]


class Waypoints(Part):
    """A training-env wrapper: waypoints along the graph (module docstring). No state (the
    wrapper plans afresh at every reset).

    :param hops: ``k``, hops between waypoints, ``>= 1``
    :param to_target: also give waypoints when the behaviour goal is the real target
    :param store_target: give them then, and store those episodes for the real target
    :param clearance: ``gsrl.route_clearance``, the route's cost of a cell along a wall
    :param radius: ``gsrl.route_clearance_radius``, in cells
    :param reach: ``gsrl.waypoint_reach``, goal units (0: the graph rule)
    """

    key = "gsrl.waypoint_hops"

    def __init__(self, hops: int, to_target: bool = True, store_target: bool = False,
                 clearance: float = 0.0, radius: int = 1, reach: float = 0.0):
        if hops < 1:
            raise ValueError(f"waypoint_hops must be >= 1 to give waypoints, got {hops}")
        self.clearance = float(clearance)
        self.radius = int(radius)
        self.reach = float(reach)
        self.hops = int(hops)
        self.to_target = bool(to_target)
        self.store_target = bool(store_target)

    @classmethod
    def from_config(cls, config: TrainConfig) -> Waypoints | None:
        g = config.gsrl
        if g.waypoint_hops < 1:
            return None
        return cls(g.waypoint_hops, g.waypoints_to_target, store_target=g.target_route,
                   clearance=g.route_clearance, radius=g.route_clearance_radius,
                   reach=g.waypoint_reach)

    def wrap_train(self, env: gym.Env, behaviour: BehaviourGoalWrapper) -> gym.Env:
        from gsrl.sb3.wrappers import WaypointWrapper

        assert behaviour.feed is not None, "waypoints need the graph feed"
        return WaypointWrapper(env, behaviour.feed, self.hops, to_target=self.to_target,
                               behaviour=behaviour, store_target=self.store_target,
                               clearance=self.clearance, radius=self.radius,
                               reach=self.reach)
