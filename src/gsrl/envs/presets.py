"""Per-environment data for the trainer: episode lengths, evaluation settings, goal bounds.

Every registered gsrl id has one :class:`EnvPreset` in :data:`PRESETS`:

- ``PointMaze-{U,S,M,L}``: uniform training goals (the paper's setting), far-goal evaluation;
- ``PointMaze-{U,S,M,L}-Far``: the far goal for training too (hard exploration);
- ``GridMaze-{U,S,M,L}`` and ``GridMaze-{U,S,M,L}-Far``: the discrete twins.

Episode lengths are the paper's (F.2): 200 steps for training, 500 for evaluation, for the
point mazes **and** the grid mazes (a grid step moves at most one cell, like a point step, and
the L grid maze's far goal is 126 steps away, so shorter episodes would make it unsolvable).

Use :func:`make_env` rather than ``gymnasium.make`` to get the right episode length and the
evaluation kwargs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym

from gsrl.envs.layouts import LAYOUTS

__all__ = ["PRESETS", "EnvPreset", "get_preset", "make_env"]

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
    :param max_step: largest change of a goal coordinate in one step (per axis).
    :param exact_cells: ``True`` when the goal space is a grid of integer cells and the
        bounds are chosen so that one discretiser bin per unit is exactly one cell
        (``goal_low = -0.5``, ``goal_high = W - 0.5``).
    """

    env_id: str
    description: str
    train_episode_steps: int
    eval_episode_steps: int
    eval_kwargs: dict[str, Any]
    goal_low: tuple[float, ...]
    goal_high: tuple[float, ...]
    discrete_actions: bool
    max_step: float
    exact_cells: bool


def _build_presets() -> dict[str, EnvPreset]:
    presets: dict[str, EnvPreset] = {}
    for name, layout in LAYOUTS.items():
        w, h = layout.width, layout.height
        far = f"({layout.far_goal[0]:g}, {layout.far_goal[1]:g})"
        size = f"{w:g}x{h:g}"
        for suffix, train_goals in (("", "uniform goals"), ("-Far", "far goal")):
            env_id = f"PointMaze-{name}{suffix}"
            presets[env_id] = EnvPreset(
                env_id=env_id,
                description=(
                    f"2D point, {size} {name}-maze, {train_goals} in training; test goal {far}"
                ),
                train_episode_steps=TRAIN_EPISODE_STEPS,
                eval_episode_steps=EVAL_EPISODE_STEPS,
                eval_kwargs={"goal_mode": "far"},
                goal_low=(0.0, 0.0),
                goal_high=(float(w), float(h)),
                discrete_actions=False,
                max_step=1.0,
                exact_cells=False,
            )
        gx, gy = int(layout.far_goal[0]), int(layout.far_goal[1])
        for suffix, train_goals in (("", "uniform goals"), ("-Far", "far goal")):
            env_id = f"GridMaze-{name}{suffix}"
            presets[env_id] = EnvPreset(
                env_id=env_id,
                description=(
                    f"discrete {size} grid {name}-maze, 8 moves + stay, {train_goals} in "
                    f"training; test goal cell ({gx}, {gy})"
                ),
                train_episode_steps=TRAIN_EPISODE_STEPS,
                eval_episode_steps=EVAL_EPISODE_STEPS,
                eval_kwargs={"goal_mode": "far"},
                goal_low=(-0.5, -0.5),
                goal_high=(w - 0.5, h - 0.5),
                discrete_actions=True,
                max_step=1.0,
                exact_cells=True,
            )
    return presets


PRESETS: dict[str, EnvPreset] = _build_presets()
"""All presets by env id."""

ENTRY_POINTS: dict[str, str] = {
    "PointMaze": "gsrl.envs.point_maze:PointMazeEnv",
    "GridMaze": "gsrl.envs.grid_maze:GridMazeEnv",
}
"""Lazy ``module:Class`` entry point of each env family (the id prefix)."""


def registration_kwargs(env_id: str) -> dict[str, Any]:
    """Constructor kwargs registered for ``env_id`` (its layout and training goal mode).

    :param env_id: e.g. ``"PointMaze-U-Far"``.
    """
    parts = env_id.split("-")
    return {"layout": parts[1], "goal_mode": "far" if parts[-1] == "Far" else "uniform"}


def get_preset(env_id: str) -> EnvPreset:
    """The preset of a registered gsrl env id.

    :param env_id: e.g. ``"PointMaze-U"``.
    :raises KeyError: unknown id; the message lists the known ids.
    """
    try:
        return PRESETS[env_id]
    except KeyError:
        known = ", ".join(PRESETS)
        raise KeyError(f"no gsrl preset for env id {env_id!r}; known ids: {known}") from None


def make_env(
    env_id: str, *, evaluation: bool = False, seed: int | None = None, **kwargs: Any
) -> gym.Env:
    """Make a gsrl env with its preset's episode length (and evaluation kwargs).

    Calls ``gymnasium.make(env_id, max_episode_steps=..., **eval_kwargs, **kwargs)`` where the
    episode length is the preset's ``eval_episode_steps`` if ``evaluation`` else
    ``train_episode_steps``, and ``eval_kwargs`` is used only if ``evaluation``; ``kwargs``
    override both (including ``max_episode_steps``).

    :param env_id: a key of :data:`PRESETS`.
    :param evaluation: make the evaluation env (far goal, 500 steps).
    :param seed: if given, the env is reset once with ``seed`` and its action and observation
        spaces are seeded, so the following ``reset()`` calls are reproducible.
    :param kwargs: extra constructor kwargs, e.g. ``render_mode="rgb_array"``.
    :raises KeyError: unknown id.
    """
    preset = get_preset(env_id)
    make_kwargs: dict[str, Any] = dict(preset.eval_kwargs) if evaluation else {}
    make_kwargs.update(kwargs)
    steps = make_kwargs.pop(
        "max_episode_steps",
        preset.eval_episode_steps if evaluation else preset.train_episode_steps,
    )
    env = gym.make(env_id, max_episode_steps=steps, **make_kwargs)
    if seed is not None:
        env.reset(seed=seed)
        env.action_space.seed(seed)
        env.observation_space.seed(seed)
    return env
