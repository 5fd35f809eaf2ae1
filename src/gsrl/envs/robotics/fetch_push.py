"""FetchPush and FetchPush with a wall (the paper's Fig. 5c-d), on Gymnasium-Robotics'
``FetchPush-v4``.

``FetchPush`` is the library's task unchanged (success within 0.05 m, -1/0 rewards); gsrl only
adds ``compute_success``, ``info["is_success"]`` at reset and reset options. ``FetchPush-Obstacle``
adds a static wall on the table between the object's and the goal's sampling regions
(:class:`FetchPushObstacleEnv`). :class:`ScriptedPusher` is a hand-written pushing policy used to
check that the tasks are solvable by pushing (tests and ``docs/implementation_details.md``).
"""

from __future__ import annotations

import os
import tempfile
import xml.etree.ElementTree as ET
from typing import Any

import gymnasium_robotics.envs as robotics_envs
import numpy as np
from gymnasium.utils.ezpickle import EzPickle
from gymnasium_robotics.envs.fetch.push import MujocoFetchPushEnv

__all__ = [
    "GOAL_REGION",
    "GRIPPER_XY",
    "OBJECT_HALF_SIZE",
    "OBJECT_REGION",
    "WALL_CENTRE",
    "WALL_HALF_SIZE",
    "FetchPushEnv",
    "FetchPushObstacleEnv",
    "ScriptedPusher",
]

FETCH_ASSETS = os.path.join(os.path.dirname(robotics_envs.__file__), "assets", "fetch")

GRIPPER_XY = (1.3631, 0.7491)
"""The gripper's initial ``(x, y)`` after the library's setup (Gymnasium-Robotics 1.4.2), the
centre of FetchPush's object and goal sampling squares (``+-0.15`` m)."""

OBJECT_HALF_SIZE = 0.025
"""Half the side of the pushed cube (``push.xml``)."""

WALL_CENTRE = (GRIPPER_XY[0], GRIPPER_XY[1] - 0.06, 0.425)
"""Centre of FetchPush-Obstacle's wall: 6 cm in front of the gripper's start (towards lower
``y``), standing on the table (top surface ``z = 0.4``)."""

WALL_HALF_SIZE = (0.12, 0.015, 0.025)
"""Half extents of the wall: 24 cm long along ``x``, 3 cm thick, 5 cm high: as high as the cube,
which therefore cannot be pushed over it, and 2 cm below the gripper body at its start height
(the gripper can also be lifted over it)."""

WALL_SOLREF = "0.004 1"
WALL_SOLIMP = "0.99 0.999 0.001"
"""Contact softness of the wall (MuJoCo ``solref``/``solimp``, used for its contacts through
``priority="1"``). With MuJoCo's defaults the cube, squeezed by the gripper's stiff mocap weld,
sinks 3.4 cm into a wall; with these it stays within a few millimetres (measured in the tests)."""

OBJECT_REGION = ((-0.10, -0.16), (0.10, -0.105))
"""``((dx_lo, dy_lo), (dx_hi, dy_hi))`` of the cube's initial position relative to
:data:`GRIPPER_XY` in FetchPush-Obstacle: behind the wall, within its length, 5 mm clear of it."""

GOAL_REGION = ((-0.15, 0.0), (0.15, 0.15))
"""The goal's sampling region relative to :data:`GRIPPER_XY` in FetchPush-Obstacle: the other
side of the wall (a cube at the goal is 2 cm clear of it), on the table."""


class FetchPushEnv(MujocoFetchPushEnv):
    """Gymnasium-Robotics' ``FetchPush-v4``, with gsrl's goal-env conveniences.

    ## Description

    The library's task: push a 5 cm cube on a table to a goal with the 7-DoF Fetch arm, gripper
    locked closed. Everything (physics, observation, actions, goal sampling, reward) is the
    library's; this subclass adds :meth:`compute_success` (used to judge behaviour goals),
    ``info["is_success"]`` at reset too, reset options, and returns rewards as ``float``.

    ## Action Space

    ``Box(-1, 1, (4,), float32)``: gripper displacement ``(dx, dy, dz)`` times 0.05 m, and an
    (unused, gripper locked) finger command.

    ## Observation Space

    ``observation`` (25): gripper and cube positions, relative position, finger state, cube
    rotation and velocities, gripper velocity; ``achieved_goal`` (3): the cube's position;
    ``desired_goal`` (3): the goal. Float64, unbounded (the library's).

    ## Rewards

    ``-1`` if ``||achieved_goal - desired_goal|| > 0.05`` else ``0`` (the library's sparse
    reward); ``info["is_success"]`` is ``1.0`` when the distance is below 0.05.

    ## Starting State

    The library's: the cube uniform within ``+-0.15`` m of the gripper's start (at least 0.1 m
    from it), the goal uniform within ``+-0.15`` m, on the table. ``reset(options={"object":
    (x, y), "goal": (x, y, z)})`` fixes either.

    ## Episode End

    Never terminated; truncated by ``TimeLimit`` (paper F.2: 200 training / 500 evaluation steps;
    the library's default is 50).

    ## Arguments

    :param kwargs: passed to the library (``reward_type``, ``render_mode``, ``width``, ...).
    """

    def __init__(self, **kwargs: Any) -> None:
        self._options: dict[str, Any] = {}
        super().__init__(**kwargs)

    def compute_success(self, achieved_goal: np.ndarray, desired_goal: np.ndarray
                        ) -> float | np.ndarray:
        """``1.0`` where ``||achieved_goal - desired_goal|| < 0.05`` else ``0.0`` (vectorised)."""
        success = self._is_success(np.asarray(achieved_goal), np.asarray(desired_goal))
        return float(success) if np.ndim(success) == 0 else np.asarray(success, np.float64)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Reset; ``options`` may fix ``"object"`` ``(x, y)`` and ``"goal"`` ``(x, y, z)``.

        :return: ``(obs, info)`` with ``info["is_success"]``.
        """
        self._options = dict(options or {})
        try:
            obs, info = super().reset(seed=seed)
        finally:
            self._options = {}
        info = dict(info)
        info["is_success"] = self.compute_success(obs["achieved_goal"], obs["desired_goal"])
        return obs, info

    def step(self, action: np.ndarray
             ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """The library's step, with the reward as a Python ``float`` (the library returns a
        numpy ``float32``, which SB3's env checker rejects); the value is unchanged."""
        obs, reward, terminated, truncated, info = super().step(action)
        return obs, float(reward), terminated, truncated, info

    def _sample_object_xy(self) -> np.ndarray | None:
        """The cube's initial ``(x, y)``; ``None`` keeps the library's sample."""
        return None

    def _reset_sim(self) -> bool:
        ok = bool(super()._reset_sim())  # the library's reset and cube sample
        xy = self._options.get("object")
        xy = self._sample_object_xy() if xy is None else np.asarray(xy, np.float64).reshape(2)
        if xy is not None:
            qpos = self._utils.get_joint_qpos(self.model, self.data, "object0:joint")
            qpos[:2] = xy
            self._utils.set_joint_qpos(self.model, self.data, "object0:joint", qpos)
            self._mujoco.mj_forward(self.model, self.data)
        return ok

    def _sample_goal(self) -> np.ndarray:
        goal = self._options.get("goal")
        if goal is not None:
            return np.asarray(goal, dtype=np.float64).reshape(3).copy()
        return super()._sample_goal()


def _write_wall_xml(directory: str) -> str:
    """A copy of the library's ``push.xml`` with the wall, and absolute asset paths.

    The copy lives in another directory, so the mesh and texture directories and the included
    files are rewritten to absolute paths into the installed package's assets.
    """
    tree = ET.parse(os.path.join(FETCH_ASSETS, "push.xml"))
    root = tree.getroot()
    compiler = root.find("compiler")
    assert compiler is not None, "push.xml has no <compiler>"
    for key in ("meshdir", "texturedir"):
        value = compiler.get(key)
        if value is not None:
            compiler.set(key, os.path.normpath(os.path.join(FETCH_ASSETS, value)))
    for include in root.iter("include"):
        include.set("file", os.path.join(FETCH_ASSETS, include.get("file", "")))
    worldbody = root.find("worldbody")
    assert worldbody is not None, "push.xml has no <worldbody>"
    # A geom of the world body: no joint, so nothing can move it.
    ET.SubElement(worldbody, "geom", name="obstacle0", type="box", condim="3", priority="1",
                  solref=WALL_SOLREF, solimp=WALL_SOLIMP,
                  pos=" ".join(str(v) for v in WALL_CENTRE),
                  size=" ".join(str(v) for v in WALL_HALF_SIZE), rgba="0.55 0.35 0.17 1")
    path = os.path.join(directory, "push_with_wall.xml")
    tree.write(path)
    return path


class FetchPushObstacleEnv(FetchPushEnv):
    """FetchPush with a static wall on the table between the cube and the goal (Fig. 5d).

    ## Description

    :class:`FetchPushEnv` whose model is a generated copy of the library's ``push.xml`` with one
    more geom: a 24 x 3 x 5 cm box (:data:`WALL_CENTRE`, :data:`WALL_HALF_SIZE`) in the world
    body (no joint: it cannot move), with stiff contacts (:data:`WALL_SOLIMP`). The cube starts
    on one side of it (:data:`OBJECT_REGION`, within the wall's length), the goal lies on the
    other side (:data:`GOAL_REGION`), on the table, so the cube must be pushed around one end of
    the wall. Neither region overlaps the wall (a cube at any start or goal is at least 5 mm
    clear of it); the gripper starts 4.5 cm from it, its body 2 cm above it.
    :class:`ScriptedPusher` solves 7 of 10 seeded episodes (the tests check at least 5), so
    the goals are reachable by pushing.

    Action and observation spaces, rewards, success and episode end are FetchPush's.

    :param kwargs: passed to the library (``reward_type``, ``render_mode``, ``width``, ...).
    :raises RuntimeError: the library's gripper start moved (a Gymnasium-Robotics change), so
        the wall would no longer sit between the regions.
    """

    def __init__(self, **kwargs: Any) -> None:
        with tempfile.TemporaryDirectory(prefix="gsrl-fetchpush-") as tmp:
            self._wall_xml = _write_wall_xml(tmp)
            super().__init__(**kwargs)
        EzPickle.__init__(self, **kwargs)
        gripper = np.asarray(self.initial_gripper_xpos[:2])
        if np.max(np.abs(gripper - np.array(GRIPPER_XY))) > 0.005:
            raise RuntimeError(f"the gripper starts at {gripper.tolist()}, not {GRIPPER_XY}: "
                               "FetchPush-Obstacle's layout assumes Gymnasium-Robotics 1.4.2")

    def _initialize_simulation(self) -> None:
        self.fullpath = self._wall_xml  # load the copy with the wall instead of push.xml
        super()._initialize_simulation()

    def _sample_in(self, region: tuple[tuple[float, float], tuple[float, float]]
                   ) -> np.ndarray:
        (dx0, dy0), (dx1, dy1) = region
        offset = self.np_random.uniform((dx0, dy0), (dx1, dy1))
        return np.array(GRIPPER_XY) + offset

    def _sample_object_xy(self) -> np.ndarray:
        # The library's rule too: at least 0.1 m from the gripper's start.
        for _ in range(1000):
            xy = self._sample_in(OBJECT_REGION)
            if np.linalg.norm(xy - np.array(GRIPPER_XY)) >= 0.1:
                return xy
        raise RuntimeError("could not sample the cube's start")  # pragma: no cover

    def _sample_goal(self) -> np.ndarray:
        if self._options.get("goal") is not None:
            return super()._sample_goal()
        return np.array([*self._sample_in(GOAL_REGION), self.height_offset])


class ScriptedPusher:
    """A hand-written pushing policy: push the cube through a list of waypoints to the goal.

    For each waypoint the gripper moves (lifted above cube and wall) to a point behind the cube
    on the line from waypoint to cube, lowers to the cube's height and pushes towards the
    waypoint; when the cube is within ``tolerance`` of it, the next waypoint follows. With
    ``wall=True`` the path goes around the nearer end of :data:`WALL_CENTRE`'s wall when the
    straight line would cross it. Not a learning method: a reachability check.

    :param wall: route around FetchPush-Obstacle's wall.
    :param tolerance: distance at which a waypoint counts as reached (m).
    """

    LIFT_Z = 0.50  # above the cube's and the wall's tops (0.45)
    BEHIND = OBJECT_HALF_SIZE + 0.025  # gripper stand-off behind the cube's centre

    def __init__(self, wall: bool = False, tolerance: float = 0.02) -> None:
        self.wall = wall
        self.tolerance = tolerance
        self._waypoints: list[np.ndarray] = []

    def reset(self, obs: dict[str, np.ndarray]) -> None:
        """Plan the waypoints of a new episode from its first observation."""
        cube, goal = obs["achieved_goal"][:2], obs["desired_goal"][:2]
        self._waypoints = [*self._detour(cube, goal), goal.copy()]

    def _detour(self, cube: np.ndarray, goal: np.ndarray) -> list[np.ndarray]:
        if not self.wall:
            return []
        wx, wy, _ = WALL_CENTRE
        half = WALL_HALF_SIZE[0] + OBJECT_HALF_SIZE + 0.03
        if (cube[1] - wy) * (goal[1] - wy) > 0:
            return []  # same side of the wall
        side = 1.0 if cube[0] + goal[0] >= 2 * wx else -1.0
        x = wx + side * half
        return [np.array([x, cube[1]]), np.array([x, wy + np.sign(goal[1] - wy) * 0.07])]

    def __call__(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """The action for ``obs`` (call :meth:`reset` at each episode start)."""
        grip, cube = obs["observation"][:3], obs["achieved_goal"]
        while len(self._waypoints) > 1 and \
                np.linalg.norm(self._waypoints[0] - cube[:2]) < self.tolerance:
            self._waypoints.pop(0)
        d = self._waypoints[0] - cube[:2]
        dist = float(np.linalg.norm(d))
        if dist < 0.005:
            return np.zeros(4, dtype=np.float32)
        u = d / dist
        behind = cube[:2] - u * self.BEHIND
        if self._pushing(grip, cube, u):  # lined up: push along u, slower near the waypoint
            target = np.array([*(behind + u * min(dist, 0.03)), cube[2]])
        elif np.linalg.norm(grip[:2] - behind) > 0.015:  # travel above cube and wall
            if grip[2] < self.LIFT_Z - 0.02:
                target = np.array([grip[0], grip[1], self.LIFT_Z])
            else:
                target = np.array([behind[0], behind[1], self.LIFT_Z])
        else:  # above the stand-off point: descend to the cube's height
            target = np.array([behind[0], behind[1], cube[2]])
        action = np.clip((target - grip) / 0.05, -1.0, 1.0)
        return np.array([*action, 0.0], dtype=np.float32)

    def _pushing(self, grip: np.ndarray, cube: np.ndarray, u: np.ndarray) -> bool:
        """Whether the gripper is low, just behind the cube and lined up with the push."""
        rel = cube[:2] - grip[:2]
        along = float(rel @ u)
        across = abs(float(rel[0] * u[1] - rel[1] * u[0]))
        return abs(grip[2] - cube[2]) < 0.02 and 0.0 < along < 0.07 and across < 0.015
