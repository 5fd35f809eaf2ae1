"""AntMaze U in the paper's (MAP's) frame, on Gymnasium-Robotics' ``AntMaze_UMaze-v5``.

The paper's AntMaze (Sec. 4, App. F.1; Fig. 5b) is MAP's (Huang et al. 2019, ``AntMaze-v1``):
an ant in a U-maze of 4 x 4 cells whose interior is ``[-2, 10]^2``, starts and goals uniform over
it, success within 2.5, 200 steps per training episode and 500 per test episode from ``(0, 0)``
to the far end of the U, ``(0, 8)``. Gymnasium-Robotics' ``AntMaze_UMaze-v5`` has the same maze
(``U_MAZE``, ``maze_size_scaling=4``) centred on the origin, interior ``[-6, 6]^2``; this module
subclasses it and only changes what the paper sets differently. Every difference from the
paper's ant is listed in ``docs/implementation_details.md``.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import xml.etree.ElementTree as ET
from typing import Any, ClassVar

import numpy as np
from gymnasium.envs.mujoco.ant_v5 import AntEnv
from gymnasium.utils.ezpickle import EzPickle
from gymnasium_robotics.envs.maze.ant_maze_v5 import AntMazeEnv
from gymnasium_robotics.envs.maze.maps import U_MAZE

from gsrl.envs._common import GoalRewardMixin

__all__ = [
    "FAR_GOAL",
    "INTERIOR",
    "MOTOR_GEAR",
    "OBSTACLE",
    "OFFSET",
    "START",
    "AntMazeUEnv",
    "torso_up_z",
]

OFFSET = np.array([4.0, 4.0])
"""Paper frame = Gymnasium-Robotics frame + ``OFFSET``: the start cell's centre, ``(-4, -4)``
in Gymnasium's U-maze, becomes ``(0, 0)``."""

INTERIOR = (-2.0, -2.0, 10.0, 10.0)
"""``(x0, y0, x1, y1)`` of the maze interior in the paper frame (App. F.1: a 12 x 12 maze)."""

START = (0.0, 0.0)
"""The evaluation start (and the ``-Far`` twin's training start), paper frame."""

FAR_GOAL = (0.0, 8.0)
"""The evaluation goal at the far end of the U (MAP's ``AntMazeTest-v1``), paper frame."""

MOTOR_GEAR = 30.0
"""Gear of the ant's 8 motors: MAP's ant (the paper's) applies torques of +-30; Gymnasium's ant
has gear 150, with which uniformly random actions turn the ant upside down in 90% of 200-step
episodes (0% with 30; measured, ``docs/implementation_details.md``), and an upside-down ant in
a maze that never ends its episodes cannot walk again."""

FRAME_SKIP = 5
"""MuJoCo steps of 0.01 s per env step: Gymnasium's 5, so one action lasts 0.05 s. MAP's ant
(HIRO's: timestep 0.02 s, frame skip 5) holds an action for 0.1 s; with 10 here HER's learnt
policy turned the ant upside down in 50-75% of its training episodes after 110k steps, where
with 5 it had flipped in none by 249k (it began to at ~280k, as its gait got faster;
``docs/implementation_details.md``)."""

OBSTACLE = (7.5, 3.5, 8.5, 4.5)
"""The 1 x 1 block of ``AntMaze-U-Obstacle`` (App. F.1), ``(x0, y0, x1, y1)`` in the paper
frame: the middle of the U's connecting corridor ``x in [6, 10], y in [2, 6]``, leaving 1.5 on
either side (the ant's legs span about 1.6)."""


def torso_up_z(quaternion: np.ndarray) -> float:
    """The world-z component of the torso's up axis for its orientation quaternion
    ``(w, x, y, z)`` (MuJoCo's order): ``1 - 2 (x^2 + y^2)``; below 0 the ant is upside down."""
    _, x, y, _ = (float(q) for q in quaternion)
    return 1.0 - 2.0 * (x * x + y * y)


_WALL_HALF_HEIGHT = 1.0  # Gymnasium's maze walls: maze_height / 2 * scaling = 0.5 / 2 * 4
_Rect = tuple[float, float, float, float]


def _wall_rectangles() -> list[_Rect]:
    """Wall cells of ``U_MAZE`` (border included) as paper-frame rectangles."""
    scaling, rows, cols = 4.0, len(U_MAZE), len(U_MAZE[0])
    rects = []
    for i, row in enumerate(U_MAZE):
        for j, cell in enumerate(row):
            if cell == 1:
                # Maze.cell_rowcol_to_xy: x = (j + .5) s - W s / 2, y = H s / 2 - (i + .5) s
                x = (j + 0.5) * scaling - cols * scaling / 2 + OFFSET[0]
                y = rows * scaling / 2 - (i + 0.5) * scaling + OFFSET[1]
                rects.append((x - scaling / 2, y - scaling / 2, x + scaling / 2, y + scaling / 2))
    return rects


def _write_obstacle_xml(directory: str) -> str:
    """A copy of Gymnasium's ``ant.xml`` with the obstacle as a static box geom (no joint).

    Gymnasium-Robotics' ``Maze.make_maze`` then adds the maze walls to this copy. The geom is
    placed in Gymnasium's frame (``OBSTACLE - OFFSET``) with the walls' height.
    """
    ant_xml = os.path.join(os.path.dirname(sys.modules[AntEnv.__module__].__file__ or ""),
                           "assets", "ant.xml")
    tree = ET.parse(ant_xml)
    worldbody = tree.find(".//worldbody")
    assert worldbody is not None, f"{ant_xml} has no worldbody"
    x0, y0, x1, y1 = OBSTACLE
    cx, cy = (x0 + x1) / 2 - OFFSET[0], (y0 + y1) / 2 - OFFSET[1]
    ET.SubElement(worldbody, "geom", name="obstacle", type="box", material="",
                  pos=f"{cx} {cy} {_WALL_HALF_HEIGHT}",
                  size=f"{(x1 - x0) / 2} {(y1 - y0) / 2} {_WALL_HALF_HEIGHT}",
                  contype="1", conaffinity="1", rgba="0.45 0.28 0.12 1")
    path = os.path.join(directory, "ant_with_obstacle.xml")
    tree.write(path)
    return path


class AntMazeUEnv(GoalRewardMixin, AntMazeEnv):
    """Gymnasium-Robotics' ant in the U-maze, in the paper's frame and with its task settings.

    ## Description

    ``AntMaze_UMaze-v5`` (``include_cfrc_ext_in_observation=False``) with coordinates shifted by
    :data:`OFFSET` so the interior is ``[-2, 10]^2`` (the paper's and MAP's frame): the U's
    bottom corridor is ``y in [-2, 2]``, its connecting corridor ``x in [6, 10]`` and its top
    corridor ``y in [6, 10]``; the wall between is ``x in [-2, 6], y in [2, 6]``. With
    ``obstacle=True`` a static 1 x 1 block (:data:`OBSTACLE`) stands in the connecting corridor,
    added as a geom to a generated copy of Gymnasium's ant XML (the maze's cells are 4 x 4, so it
    cannot be a maze cell). Physics and ant are the library's, but for the motors' gear:
    :data:`MOTOR_GEAR` (MAP's ant: torques of +-30), not Gymnasium's 150. A step lasts 0.05 s
    (:data:`FRAME_SKIP`, Gymnasium's; MAP's lasts 0.1 s).

    ## Action Space

    ``Box(-1, 1, (8,), float32)``: torques of the 8 hinge joints, times ``motor_gear``.

    ## Observation Space

    ``Dict`` of float64 ``Box``es (unbounded, as the library's):

    - ``observation`` (27): the torso height and orientation, 8 joint angles, and all 14
      velocities (Gymnasium's ``qpos[2:]`` and ``qvel``; the x, y position is the goal);
    - ``achieved_goal`` (2): the torso's ``(x, y)`` in the paper frame;
    - ``desired_goal`` (2): the goal in the paper frame.

    ## Rewards

    Sparse: ``0.0`` if ``||achieved_goal - desired_goal|| < distance_threshold`` (2.5, MAP's;
    the library's is 0.45) else ``-1.0`` (the library's sparse reward is 0/1; -1/0 is the HER
    convention all gsrl envs follow). ``info["is_success"]`` (and the library's
    ``info["success"]``) is the same test.

    ## Starting State

    ``start_mode="uniform"``: uniform over the free interior at least ``start_clearance`` (1.0:
    the library's own clearance) from every wall and the obstacle, so the ant's legs never start
    inside a wall. ``start_mode="fixed"``: :data:`START` plus uniform noise in
    ``[-start_noise, start_noise]^2``. Goals: ``goal_mode="uniform"`` is uniform over the free
    interior (never inside a wall or the obstacle), ``"far"`` is :data:`FAR_GOAL`.
    ``reset(options={"start": (x, y), "goal": (x, y)})`` fixes either (paper frame; must be in
    free space).

    ## Episode End

    Never terminated (the library's ``continuing_task=True``; the goal does not move when
    reached, ``reset_target=False``); truncated by ``TimeLimit`` (200 training / 500 evaluation
    steps, see :mod:`gsrl.envs.presets`). ``end_upside_down`` ends an episode at the step that
    leaves the torso upside down (:func:`torso_up_z` below 0), from which the ant cannot walk
    again (Gymnasium's own ``Ant`` terminates such "unhealthy" episodes, there by torso
    height): ``"truncate"`` truncates it (the value bootstraps from the upside-down state),
    ``"terminate"`` terminates it (also through :meth:`compute_terminated`, which behaviour
    goals re-ask), for a learner that values a terminal state as absorbing (the config key
    ``absorbing_terminals``: the reward of that state forever, which the ant recipe sets);
    ``"never"`` (the class's default) goes on. The ``AntMaze-*`` presets pass ``"terminate"``.
    ``info["upside_down"]`` says whether the torso is upside down after every step.

    ## Arguments

    :param goal_mode: ``"uniform"`` or ``"far"``.
    :param start_mode: ``"uniform"`` or ``"fixed"``.
    :param obstacle: add the 1 x 1 block in the connecting corridor.
    :param distance_threshold: success radius (2.5).
    :param start_noise: half-width of the uniform noise around :data:`START` (fixed starts).
    :param start_clearance: distance kept between uniform starts and walls / obstacle.
    :param motor_gear: the gear of the 8 motors (torque = action x gear); :data:`MOTOR_GEAR`
        (MAP's), Gymnasium's ant has 150.
    :param frame_skip: MuJoCo steps of 0.01 s per env step; :data:`FRAME_SKIP` (Gymnasium's,
        0.05 s); 10 gives MAP's 0.1 s.
    :param end_upside_down: ``"never"``, ``"truncate"`` or ``"terminate"`` the episode when
        the torso turns upside down (see Episode End).
    :param render_mode: ``None``, ``"rgb_array"``, ``"depth_array"`` or ``"human"``.
    :param ant_kwargs: passed to Gymnasium's ``AntEnv`` (e.g. ``width``, ``height``).
    """

    GOAL_MODES: ClassVar[tuple[str, ...]] = ("uniform", "far")
    START_MODES: ClassVar[tuple[str, ...]] = ("uniform", "fixed")
    END_UPSIDE_DOWN: ClassVar[tuple[str, ...]] = ("never", "truncate", "terminate")

    def __init__(self, goal_mode: str = "uniform", start_mode: str = "uniform",
                 obstacle: bool = False, distance_threshold: float = 2.5,
                 start_noise: float = 0.5, start_clearance: float = 1.0,
                 motor_gear: float = MOTOR_GEAR, frame_skip: int = FRAME_SKIP,
                 end_upside_down: str = "never", render_mode: str | None = None,
                 **ant_kwargs: Any) -> None:
        if goal_mode not in self.GOAL_MODES:
            raise ValueError(f"goal_mode must be one of {self.GOAL_MODES}, got {goal_mode!r}")
        if start_mode not in self.START_MODES:
            raise ValueError(f"start_mode must be one of {self.START_MODES}, got {start_mode!r}")
        if distance_threshold <= 0:
            raise ValueError(f"distance_threshold must be > 0, got {distance_threshold}")
        if start_noise < 0 or start_clearance < 0:
            raise ValueError(f"start_noise and start_clearance must be >= 0, got {start_noise} "
                             f"and {start_clearance}")
        if not motor_gear > 0:
            raise ValueError(f"motor_gear must be > 0, got {motor_gear}")
        if int(frame_skip) != frame_skip or frame_skip < 1:
            raise ValueError(f"frame_skip must be an integer >= 1, got {frame_skip}")
        if end_upside_down not in self.END_UPSIDE_DOWN:
            raise ValueError(f"end_upside_down must be one of {self.END_UPSIDE_DOWN}, got "
                             f"{end_upside_down!r}")
        self.goal_mode = goal_mode
        self.start_mode = start_mode
        self.obstacle = bool(obstacle)
        self.distance_threshold = float(distance_threshold)
        self.start_noise = float(start_noise)
        self.start_clearance = float(start_clearance)
        self.end_upside_down = end_upside_down
        self._rects: list[_Rect] = _wall_rectangles() + ([OBSTACLE] if self.obstacle else [])
        self._pending: dict[str, np.ndarray | None] = {"start": None, "goal": None}
        with tempfile.TemporaryDirectory(prefix="gsrl-antmaze-") as tmp:
            xml = _write_obstacle_xml(tmp) if self.obstacle else None
            super().__init__(render_mode=render_mode, maze_map=U_MAZE, reward_type="sparse",
                             continuing_task=True, reset_target=False, xml_file=xml,
                             include_cfrc_ext_in_observation=False,
                             frame_skip=int(frame_skip), **ant_kwargs)
        # Maze.make_maze leaves its generated XML in the temp directory's parent; the model is
        # loaded, so remove it instead of leaving one file per env behind.
        with contextlib.suppress(OSError):
            os.remove(self.tmp_xml_file_path)
        self.motor_gear = float(motor_gear)
        self.ant_env.model.actuator_gear[:, 0] = self.motor_gear
        # the library's class-level render_fps (50) is not the ant's: one frame per step of dt
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.ant_env.dt)}
        EzPickle.__init__(self, goal_mode=goal_mode, start_mode=start_mode, obstacle=obstacle,
                          distance_threshold=distance_threshold, start_noise=start_noise,
                          start_clearance=start_clearance, motor_gear=motor_gear,
                          frame_skip=frame_skip, end_upside_down=end_upside_down,
                          render_mode=render_mode, **ant_kwargs)

    # ------------------------------------------------------------------ geometry
    def wall_rectangles(self) -> list[_Rect]:
        """Walls (border cells included) and, with ``obstacle=True``, the obstacle, as
        ``(x0, y0, x1, y1)`` in the paper frame."""
        return list(self._rects)

    def is_free(self, point: np.ndarray | tuple[float, float], clearance: float = 0.0) -> bool:
        """Whether ``point`` lies in the interior at least ``clearance`` from every wall (walls
        are closed: a point on a wall's face, or on the seam of two wall cells, is not free).

        :param point: ``(x, y)`` in the paper frame.
        :param clearance: distance to keep from walls, the obstacle and the interior's border.
        """
        x, y = float(point[0]), float(point[1])
        x0, y0, x1, y1 = INTERIOR
        c = clearance
        if not (x0 + c < x < x1 - c and y0 + c < y < y1 - c):
            return False
        return all(not (r[0] - c <= x <= r[2] + c and r[1] - c <= y <= r[3] + c)
                   for r in self._rects)

    def _sample_free(self, clearance: float) -> np.ndarray:
        low, high = np.array(INTERIOR[:2]), np.array(INTERIOR[2:])
        for _ in range(10_000):
            p = self.np_random.uniform(low, high)
            if self.is_free(p, clearance):
                return p
        raise RuntimeError("could not sample a free position")  # pragma: no cover

    def _option_point(self, options: dict[str, Any], key: str) -> np.ndarray | None:
        if options.get(key) is None:
            return None
        p = np.asarray(options[key], dtype=np.float64).reshape(2)
        if not self.is_free(p):
            raise ValueError(f"options[{key!r}]={p.tolist()} is not in free space")
        return p

    # ------------------------------------------------------------------ library hooks
    def generate_target_goal(self) -> np.ndarray:
        """The episode's goal, paper frame (the library keeps ``self.goal`` in our frame)."""
        if self._pending["goal"] is not None:
            return self._pending["goal"].copy()
        if self.goal_mode == "far":
            return np.array(FAR_GOAL, dtype=np.float64)
        return self._sample_free(0.0)

    def generate_reset_pos(self) -> np.ndarray:
        """The episode's start, in Gymnasium's frame (the library writes it into ``qpos``)."""
        start = self._pending["start"]
        if start is None:
            if self.start_mode == "fixed":
                noise = self.np_random.uniform(-self.start_noise, self.start_noise, size=2)
                start = np.array(START) + noise
            else:
                start = self._sample_free(self.start_clearance)
        return start - OFFSET

    def add_xy_position_noise(self, xy_pos: np.ndarray) -> np.ndarray:
        """No extra noise: starts and goals are sampled by the two methods above."""
        return xy_pos

    def update_target_site_pos(self) -> None:
        """Move the red target sphere to the goal (converted to Gymnasium's frame)."""
        self.ant_env.model.site_pos[self.target_site_id] = np.append(
            self.goal - OFFSET, self.maze.maze_height / 2 * self.maze.maze_size_scaling)

    def _get_obs(self, ant_obs: np.ndarray) -> dict[str, np.ndarray]:
        obs = super()._get_obs(ant_obs)
        obs["achieved_goal"] = obs["achieved_goal"] + OFFSET
        return obs

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start an episode (see Starting State).

        :param seed: seeds ``self.np_random``.
        :param options: optional ``{"start": (x, y), "goal": (x, y)}``, paper frame.
        :return: ``(obs, info)`` with ``info["is_success"]``.
        """
        options = options or {}
        self._pending = {"start": self._option_point(options, "start"),
                         "goal": self._option_point(options, "goal")}
        try:
            obs, info = super().reset(seed=seed)
        finally:
            self._pending = {"start": None, "goal": None}
        return obs, self._with_success(obs, info)

    def step(self, action: np.ndarray
             ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """One step of the library's ant (reward from :meth:`compute_reward`, radius 2.5).

        :return: ``(obs, reward, terminated, truncated, info)``: both ``False`` (the
            ``TimeLimit`` truncates) but at the step that leaves the torso upside down with
            ``end_upside_down`` ``"truncate"`` / ``"terminate"``.
        """
        obs, reward, terminated, truncated, info = super().step(action)
        info["upside_down"] = torso_up_z(self.ant_env.data.qpos[3:7]) < 0.0
        terminated = bool(terminated) or self.compute_terminated(
            obs["achieved_goal"], obs["desired_goal"], info)
        truncated = bool(truncated) or (self.end_upside_down == "truncate"
                                        and info["upside_down"])
        return obs, float(reward), terminated, truncated, self._with_success(obs, info)

    def compute_terminated(self, achieved_goal: np.ndarray, desired_goal: np.ndarray,
                           info: dict[str, Any]) -> bool:
        """Never for a goal (a continuing task); with ``end_upside_down="terminate"`` when the
        step's ``info["upside_down"]``, whatever the goal."""
        return bool(super().compute_terminated(achieved_goal, desired_goal, info)) or (
            self.end_upside_down == "terminate" and bool(info.get("upside_down", False)))

    def _with_success(self, obs: dict[str, np.ndarray], info: dict[str, Any]
                      ) -> dict[str, Any]:
        success = float(self.compute_success(obs["achieved_goal"], obs["desired_goal"]))
        info["success"] = bool(success)
        info["is_success"] = success
        for key, axis in (("x_position", 0), ("y_position", 1)):  # the ant's, paper frame
            if key in info:
                info[key] = float(info[key]) + float(OFFSET[axis])
        return info
