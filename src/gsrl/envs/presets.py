"""Per-environment data for the trainer: episode lengths, evaluation settings, goal bounds.

Every registered gsrl id has one :class:`EnvPreset` in :data:`PRESETS`:

- ``PointMaze-{U,S,M,L}``: uniform training goals (the paper's setting), far-goal evaluation;
- ``PointMaze-{U,S,M,L}-Far``: the far goal for training too (hard exploration);
- ``GridMaze-{U,S,M,L}`` and ``GridMaze-{U,S,M,L}-Far``: the discrete twins.

With the ``mujoco`` extra installed (:func:`robotics_available`), :data:`ROBOTICS_PRESETS` adds
the paper's MuJoCo tasks (Sec. 4, F.1): ``AntMaze-U``, ``AntMaze-U-Far``, ``AntMaze-U-Obstacle``,
``FetchPush``, ``FetchPush-Obstacle``; and :func:`get_preset` accepts any other registered
Gymnasium-Robotics GoalEnv id (e.g. ``FetchReach-v4``), inferring its preset
(:mod:`gsrl.envs.robotics.generic`).

Episode lengths are the paper's (F.2): 200 steps for training, 500 for evaluation, for the
point mazes **and** the grid mazes (a grid step moves at most one cell, like a point step, and
the L grid maze's far goal is 126 steps away, so shorter episodes would make it unsolvable).

Use :func:`make_env` rather than ``gymnasium.make`` to get the right episode length and the
evaluation kwargs.
"""

from __future__ import annotations

import functools
import importlib.util
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym

from gsrl.envs.layouts import LAYOUTS, MazeLayout

__all__ = [
    "MAZE_FAMILIES",
    "PRESETS",
    "ROBOTICS_PRESETS",
    "EnvPreset",
    "available_presets",
    "builtin_preset",
    "custom_maze_id",
    "episode_steps",
    "get_preset",
    "make_env",
    "maze_preset",
    "register_custom_maze",
    "robotics_available",
]

TRAIN_EPISODE_STEPS = 200
EVAL_EPISODE_STEPS = 500


@dataclass(frozen=True)
class EnvPreset:
    """What the trainer needs to know about one env id.

    :param env_id: the Gymnasium id (registered by :mod:`gsrl.envs`).
    :param description: one line, shown by ``gsrl envs``.
    :param train_episode_steps: ``max_episode_steps`` of training episodes (paper F.2: 200).
    :param eval_episode_steps: ``max_episode_steps`` of evaluation episodes (paper F.2: 500).
    :param eval_kwargs: ``gymnasium.make`` kwargs for the evaluation env (e.g. the far goal).
    :param goal_low: lower goal-space bounds, for the GSRL discretiser.
    :param goal_high: upper goal-space bounds, for the GSRL discretiser.
    :param discrete_actions: whether the action space is ``Discrete`` (DQN backbone).
    :param max_step: largest change of a goal coordinate in one step (per axis); ``None``:
        unknown (``gsrl.max_degree=-1`` and MAP's distance floor need it).
    :param exact_cells: ``True`` when the goal space is a grid of integer cells and the
        bounds are chosen so that one discretiser bin per unit is exactly one cell
        (``goal_low = -0.5``, ``goal_high = W - 0.5``).
    :param bins: per-dimension K fixed by the env, ``0`` = the run's ``gsrl.bins``; ``()``:
        the run's K everywhere (e.g. ``(0, 0, 2)``: FetchPush's goal height is the table's, one
        bin for a resting cube and one for a tipped one).
    :param max_degree: ``|A|`` of Def. 1 for this env, used when the run's
        ``gsrl.max_degree`` is 0; same meaning as that key (0: ``3^d``; -1: the cells one
        step of ``max_step`` can reach, ``(2 ceil(max_step / bin width) + 1)`` per dimension).
    :param goal_dim: goal-space dimension (0: ``len(goal_low)``).
    :param entry_point: ``"module:Class"`` registered for this id (``""``: the env family's,
        :data:`ENTRY_POINTS`).
    :param kwargs: constructor kwargs registered for this id (with ``entry_point``).
    :param gym_id: the id registered with Gymnasium (``""``: ``env_id``). The MuJoCo tasks
        are registered as ``gsrl/<env_id>``: Gymnasium refuses an unversioned ``FetchPush``
        next to the library's ``FetchPush-v1``..``-v4``.
    :param generic: a Gymnasium-Robotics id gsrl did not write a preset for: its library
        defaults, inferred at run time; :func:`make_env` adds
        :class:`~gsrl.envs.robotics.generic.GoalEnvAdapter`. Goal bounds may be ``()``
        (unknown: the run's config must give them).
    :param recipe: the recipe family this env trains with (:data:`gsrl.envs.recipes.FAMILIES`:
        ``maze``, ``fetch``, ``ant``, ``generic``)
    """

    env_id: str
    description: str
    train_episode_steps: int
    eval_episode_steps: int
    eval_kwargs: dict[str, Any]
    goal_low: tuple[float, ...]
    goal_high: tuple[float, ...]
    discrete_actions: bool
    max_step: float | None
    exact_cells: bool
    bins: tuple[int, ...] = ()
    max_degree: int = 0
    goal_dim: int = 0
    entry_point: str = ""
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    gym_id: str = ""
    generic: bool = False
    recipe: str = "generic"

    def __post_init__(self) -> None:
        if self.goal_dim == 0:
            object.__setattr__(self, "goal_dim", len(self.goal_low))
        if not self.gym_id:
            object.__setattr__(self, "gym_id", self.env_id)


ENTRY_POINTS: dict[str, str] = {
    "PointMaze": "gsrl.envs.point_maze:PointMazeEnv",
    "GridMaze": "gsrl.envs.grid_maze:GridMazeEnv",
}
"""Lazy ``module:Class`` entry point of each env family (the id prefix)."""


def episode_steps(layout: MazeLayout) -> tuple[int, int]:
    """Training and evaluation episode lengths of a maze layout: the paper's 200 and 500
    (F.2), or more for a maze whose start-to-goal corridor is longer than the L maze's, at
    the L maze's steps per unit of corridor (200 / 150 and 500 / 150 of
    :attr:`~gsrl.envs.layouts.MazeLayout.cell_path_length`). Every built-in layout gets
    200 and 500.

    :param layout: a layout whose goal is reachable
    """
    path = layout.cell_path_length
    train = max(TRAIN_EPISODE_STEPS, math.ceil(path * TRAIN_EPISODE_STEPS / _L_PATH - 1e-9))
    evaluate = max(EVAL_EPISODE_STEPS, math.ceil(path * EVAL_EPISODE_STEPS / _L_PATH - 1e-9))
    return train, evaluate


_L_PATH = 150.0  # the L maze's cell path: the longest built-in corridor for 200/500 steps


def maze_preset(family: str, name: str, layout: MazeLayout, far: bool,
                custom: bool = False) -> EnvPreset:
    """The preset of one maze env: ``{family}-{name}`` (``-Far``: training on the far goal).

    Goal bounds, episode lengths (:func:`episode_steps`) and ``|A|`` (the run's, 3^d by
    default) follow from the layout; built-in and custom mazes share this code.

    :param family: ``"PointMaze"`` or ``"GridMaze"``
    :param name: the layout's name in the id
    :param layout: the layout
    :param far: train on the far goal (else uniform goals over free space)
    :param custom: a user's maze: made from the family's id with the layout object in
        ``kwargs`` (not registered with Gymnasium)
    """
    w, h = layout.width, layout.height
    size = f"{w:g}x{h:g}"
    train_goals = "far goal" if far else "uniform goals"
    env_id = f"{family}-{name}{'-Far' if far else ''}"
    train_steps, eval_steps = episode_steps(layout)
    extra: dict[str, Any] = {}
    if custom:  # made as gymnasium.make(family, layout=...): see make_env
        extra = {"gym_id": family,
                 "kwargs": {"layout": layout, "goal_mode": "far" if far else "uniform"}}
    if family == "PointMaze":
        far_goal = f"({layout.far_goal[0]:g}, {layout.far_goal[1]:g})"
        return EnvPreset(
            env_id=env_id,
            description=f"2D point, {size} {name}-maze, {train_goals} in training; test goal "
                        f"{far_goal}",
            train_episode_steps=train_steps,
            eval_episode_steps=eval_steps,
            eval_kwargs={"goal_mode": "far"},
            goal_low=(0.0, 0.0),
            goal_high=(float(w), float(h)),
            discrete_actions=False,
            max_step=1.0,
            exact_cells=False,
            recipe="maze",
            **extra,
        )
    gx, gy = int(layout.far_goal[0]), int(layout.far_goal[1])
    return EnvPreset(
        env_id=env_id,
        description=f"discrete {size} grid {name}-maze, 8 moves + stay, {train_goals} in "
                    f"training; test goal cell ({gx}, {gy})",
        train_episode_steps=train_steps,
        eval_episode_steps=eval_steps,
        eval_kwargs={"goal_mode": "far"},
        goal_low=(-0.5, -0.5),
        goal_high=(w - 0.5, h - 0.5),
        discrete_actions=True,
        max_step=1.0,
        exact_cells=True,
        recipe="grid",
        **extra,
    )


def _build_presets() -> dict[str, EnvPreset]:
    presets: dict[str, EnvPreset] = {}
    for name, layout in LAYOUTS.items():
        for family in ("PointMaze", "GridMaze"):
            for far in (False, True):
                preset = maze_preset(family, name, layout, far)
                presets[preset.env_id] = preset
    return presets


PRESETS: dict[str, EnvPreset] = _build_presets()
"""The presets of the built-in numpy envs (always available) by env id."""

_ANT = "gsrl.envs.robotics.ant_maze:AntMazeUEnv"
_ANT_DOC = ("Gymnasium-Robotics ant (MuJoCo) in the U-maze, interior [-2,10]^2, success < 2.5; "
            "test (0, 0) -> (0, 8)")
# an episode ends where the ant turns upside down (it cannot walk again), a terminal state the
# ant recipe values as absorbing (absorbing_terminals; docs/results/antmaze_anchor_schedule)
_ANT_KWARGS: dict[str, Any] = {"end_upside_down": "terminate"}
_ANT_COMMON: dict[str, Any] = {
    "train_episode_steps": TRAIN_EPISODE_STEPS,
    "eval_episode_steps": EVAL_EPISODE_STEPS,
    "eval_kwargs": {"goal_mode": "far", "start_mode": "fixed"},
    "goal_low": (-2.0, -2.0),
    "goal_high": (10.0, 10.0),
    "discrete_actions": False,
    # random actions move the torso at most 0.18 per 0.05 s step (measured with Gymnasium's
    # motors, gear 150; MAP's gear 30, the default, moves it less); a fast trained
    # gait (~6 m/s) 0.3. With K = 10, 20 or 30 bins of 1.2, 0.6 or 0.4: |A| = 3^2 = 9.
    "max_step": 0.3,
    "max_degree": -1,
    "exact_cells": False,
    "entry_point": _ANT,
    "recipe": "ant",
}
_FETCH_COMMON: dict[str, Any] = {
    "train_episode_steps": TRAIN_EPISODE_STEPS,
    "eval_episode_steps": EVAL_EPISODE_STEPS,
    "eval_kwargs": {},  # the task's own random goals (the paper evaluates the training task)
    # the cube's sampling square (+-0.15 m around the gripper's start (1.3631, 0.7491)) plus
    # 5 cm; height: two bins of 2 cm, the first centred on the resting cube (0.42489), the
    # second for a tipped cube; K bins in x and y. What the generic Fetch rule infers.
    "goal_low": (1.1631, 0.5491, 0.41489),
    "goal_high": (1.5631, 0.9491, 0.45489),
    "bins": (0, 0, 2),
    "discrete_actions": False,
    # the gripper moves at most 0.05 m per step; the pushed cube at most 0.03 (measured with
    # ScriptedPusher). K = 20: 2 cm bins, (2 * 2 + 1)^2 * 2 = 50 cells.
    "max_step": 0.03,
    "max_degree": -1,
    "exact_cells": False,
    "recipe": "fetch",
}

ROBOTICS_PRESETS: dict[str, EnvPreset] = {
    "AntMaze-U": EnvPreset(
        env_id="AntMaze-U", gym_id="gsrl/AntMaze-U",
        description=f"{_ANT_DOC}; uniform starts and goals in training",
        kwargs={"goal_mode": "uniform", "start_mode": "uniform", **_ANT_KWARGS}, **_ANT_COMMON),
    "AntMaze-U-Far": EnvPreset(
        env_id="AntMaze-U-Far", gym_id="gsrl/AntMaze-U-Far",
        description=f"{_ANT_DOC}; trains on the test task",
        kwargs={"goal_mode": "far", "start_mode": "fixed", **_ANT_KWARGS}, **_ANT_COMMON),
    "AntMaze-U-Obstacle": EnvPreset(
        env_id="AntMaze-U-Obstacle", gym_id="gsrl/AntMaze-U-Obstacle",
        description=f"{_ANT_DOC}; a 1x1 block in the connecting corridor; uniform training",
        kwargs={"goal_mode": "uniform", "start_mode": "uniform", "obstacle": True,
                **_ANT_KWARGS},
        **_ANT_COMMON),
    "FetchPush": EnvPreset(
        env_id="FetchPush", gym_id="gsrl/FetchPush",
        description="Gymnasium-Robotics FetchPush-v4 (MuJoCo): push a cube to a goal on the "
                    "table, success < 0.05 m; test: the same task, 500 steps",
        entry_point="gsrl.envs.robotics.fetch_push:FetchPushEnv", **_FETCH_COMMON),
    "FetchPush-Obstacle": EnvPreset(
        env_id="FetchPush-Obstacle", gym_id="gsrl/FetchPush-Obstacle",
        description="FetchPush with a static wall on the table between the cube and the goal",
        entry_point="gsrl.envs.robotics.fetch_push:FetchPushObstacleEnv",
        **{**_FETCH_COMMON, "recipe": "fetch_obstacle"}),
}
"""The paper's MuJoCo tasks (``mujoco`` extra), by env id; registered only when
:func:`robotics_available`."""


def robotics_available() -> bool:
    """Whether the ``mujoco`` extra (``gymnasium_robotics`` and ``mujoco``) is installed.

    Checked without importing either (``importlib.util.find_spec``).
    """
    return all(importlib.util.find_spec(m) is not None for m in ("gymnasium_robotics", "mujoco"))


def available_presets() -> dict[str, EnvPreset]:
    """:data:`PRESETS`, plus :data:`ROBOTICS_PRESETS` when :func:`robotics_available`."""
    if robotics_available():
        return {**PRESETS, **ROBOTICS_PRESETS}
    return dict(PRESETS)


@functools.lru_cache(maxsize=64)
def _generic_preset(env_id: str) -> EnvPreset:
    """A preset for a registered Gymnasium-Robotics GoalEnv id (makes the env once).

    :raises KeyError: not registered, not a GoalEnv, or it cannot be made
    """
    from gsrl.envs.robotics.generic import goal_env_summary

    try:
        info = goal_env_summary(env_id)
    except KeyError:
        raise
    except Exception as exc:  # not a GoalEnv, or the library cannot make it here
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise KeyError(f"{env_id}: {first}") from None
    steps = info["episode_steps"] or TRAIN_EPISODE_STEPS
    bounds = "inferred goal bounds" if info["goal_low"] else "goal bounds unknown"
    return EnvPreset(
        env_id=env_id,
        description=f"Gymnasium-Robotics {info['class_name']} as the library defines it "
                    f"({steps} steps, {bounds})",
        train_episode_steps=steps, eval_episode_steps=steps, eval_kwargs={},
        goal_low=info["goal_low"], goal_high=info["goal_high"],
        discrete_actions=info["discrete_actions"], max_step=None, exact_cells=False,
        bins=info["bins"], goal_dim=info["goal_dim"], generic=True)



MAZE_FAMILIES = tuple(ENTRY_POINTS)
"""The env families a custom maze can be used with."""

_CUSTOM: dict[str, EnvPreset] = {}  # custom maze presets registered in this process, by id


def custom_maze_id(env: str, layout: MazeLayout) -> str:
    """The id a custom maze trains under: ``{family}-{name}``, ``-Far`` for far-goal training.

    :param env: ``PointMaze``, ``PointMaze-Far``, ``GridMaze`` or ``GridMaze-Far``; or the
        custom id itself (``PointMaze-corridor``)
    :param layout: the maze (its name goes into the id)
    :raises ValueError: ``env`` is not one of these
    """
    family, _, rest = env.partition("-")
    far = rest.endswith("Far") and rest in ("Far", f"{layout.name}-Far")
    if family not in MAZE_FAMILIES or rest not in ("", "Far", layout.name, f"{layout.name}-Far"):
        allowed = ", ".join(f"{f}{s}" for f in MAZE_FAMILIES for s in ("", "-Far"))
        raise ValueError(f"a custom maze goes with env {allowed}, not {env!r}")
    return f"{family}-{layout.name}{'-Far' if far else ''}"


def register_custom_maze(env_id: str, layout: MazeLayout) -> EnvPreset:
    """Make a custom maze's id known to :func:`get_preset` and :func:`make_env` in this
    process (again with the same layout: a no-op; with another layout of the same name: the
    new one replaces it). Gymnasium's registry is not touched: :func:`make_env` makes the env
    as ``gymnasium.make(family, layout=layout)``.

    :param env_id: :func:`custom_maze_id` of the maze
    :param layout: the maze
    :raises ValueError: a malformed id, or a GridMaze with a fractional cell size
    """
    expected = custom_maze_id(env_id, layout)
    if expected != env_id:
        raise ValueError(f"{env_id!r} is not a custom maze id; use {expected!r}")
    family, far = env_id.split("-")[0], env_id.endswith("-Far")
    if family == "GridMaze":
        from gsrl.envs.custom_maze import check_grid_cell_size

        check_grid_cell_size(layout)
    known = _CUSTOM.get(env_id)
    if known is None or known.kwargs["layout"] != layout:
        known = _CUSTOM[env_id] = maze_preset(family, layout.name, layout, far, custom=True)
    return known


def registration_kwargs(env_id: str) -> dict[str, Any]:
    """Constructor kwargs registered for ``env_id`` (its layout and training goal mode).

    :param env_id: e.g. ``"PointMaze-U-Far"``.
    """
    parts = env_id.split("-")
    return {"layout": parts[1], "goal_mode": "far" if parts[-1] == "Far" else "uniform"}


def get_preset(env_id: str) -> EnvPreset:
    """The preset of an env id: a built-in one, one of the paper's MuJoCo tasks, or (with the
    ``mujoco`` extra) one inferred for any other registered Gymnasium-Robotics GoalEnv id.

    :param env_id: e.g. ``"PointMaze-U"``, ``"FetchPush"``, ``"FetchReach-v4"``.
    :raises KeyError: unknown id; the message lists the known ids (or why the id cannot be
        used: the ``mujoco`` extra is missing, the env is not a GoalEnv, ...).
    """
    if env_id in PRESETS:
        return PRESETS[env_id]
    if env_id in _CUSTOM:
        return _CUSTOM[env_id]
    family = env_id.split("-")[0]
    if family in MAZE_FAMILIES:  # not a Gymnasium-Robotics id, though "PointMaze" is registered
        raise KeyError(f"no gsrl preset for env id {env_id!r}; known ids: "
                       f"{', '.join(available_presets())} (a custom maze: --env {family} "
                       "--maze FILE, or the config key maze)")
    env_id = env_id.removeprefix("gsrl/")  # the MuJoCo tasks' Gymnasium ids
    available = robotics_available()
    if env_id in ROBOTICS_PRESETS:
        if available:
            return ROBOTICS_PRESETS[env_id]
        raise KeyError(f"{env_id} needs the mujoco extra (gymnasium-robotics and mujoco): "
                       "pip install 'gsrl[mujoco]'")
    if available:
        try:
            return _generic_preset(env_id)
        except KeyError as exc:
            if exc.args and exc.args[0] != env_id:  # registered, but unusable: say why
                raise KeyError(f"no gsrl preset for env id {exc.args[0]}") from None
    known = ", ".join(available_presets())
    hint = ("any registered Gymnasium-Robotics GoalEnv id also works" if available else
            "the mujoco extra adds the MuJoCo tasks and Gymnasium-Robotics ids")
    raise KeyError(f"no gsrl preset for env id {env_id!r}; known ids: {known} ({hint})")


def builtin_preset(gym_id: str) -> EnvPreset | None:
    """The preset whose Gymnasium id is ``gym_id`` (a built-in maze, or one of the paper's
    MuJoCo tasks with the ``mujoco`` extra), else ``None`` (any other env: no recipe of its own).

    :param gym_id: ``env.spec.id`` of a made env, e.g. ``"PointMaze-U-Far"``, ``"gsrl/FetchPush"``
    """
    for preset in available_presets().values():
        if preset.gym_id == gym_id:
            return preset
    return None


def make_env(
    env_id: str, *, evaluation: bool = False, seed: int | None = None, **kwargs: Any
) -> gym.Env:
    """Make a gsrl env with its preset's episode length (and evaluation kwargs).

    Calls ``gymnasium.make(env_id, max_episode_steps=..., **eval_kwargs, **kwargs)`` where the
    episode length is the preset's ``eval_episode_steps`` if ``evaluation`` else
    ``train_episode_steps``, and ``eval_kwargs`` is used only if ``evaluation``; ``kwargs``
    override both (including ``max_episode_steps``).

    :param env_id: an id :func:`get_preset` knows.
    :param evaluation: make the evaluation env (far goal, 500 steps).
    :param seed: if given, the env is reset once with ``seed`` and its action and observation
        spaces are seeded, so the following ``reset()`` calls are reproducible.
    :param kwargs: extra constructor kwargs, e.g. ``render_mode="rgb_array"``.
    :raises KeyError: unknown id.
    """
    preset = get_preset(env_id)
    # a custom maze: its layout (and training goal mode) go with the family's id
    make_kwargs: dict[str, Any] = dict(preset.kwargs) if env_id in _CUSTOM else {}
    if evaluation:
        make_kwargs.update(preset.eval_kwargs)
    make_kwargs.update(kwargs)
    steps = make_kwargs.pop(
        "max_episode_steps",
        preset.eval_episode_steps if evaluation else preset.train_episode_steps,
    )
    env = gym.make(preset.gym_id, max_episode_steps=steps, **make_kwargs)
    if preset.generic:  # get_preset has imported gymnasium_robotics: the id is registered
        from gsrl.envs.robotics.generic import GoalEnvAdapter

        env = GoalEnvAdapter(env)
    if seed is not None:
        env.reset(seed=seed)
        env.action_space.seed(seed)
        env.observation_space.seed(seed)
    return env
