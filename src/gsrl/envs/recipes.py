"""Training recipes: the settings under which each built-in env is trained, as data.

RL Zoo ships its tuned hyper-parameters per env (``hyperparams/her.yml``); gsrl does the same.
Every env preset names a recipe *family* (:attr:`gsrl.envs.presets.EnvPreset.recipe`), and each
family has two recipes:

- ``default``: the settings measured to learn on that family here (what ``gsrl train --env X``
  runs with nothing else given);
- ``paper``: the paper's App. F.2/F.3 settings (200-step training and 500-step evaluation
  episodes, 50 updates of batch 256 per episode, Adam 5e-4, polyak 0.98 after every update,
  random actions 0.2), kept so that a reproduction can show both.

A recipe is a mapping of :class:`~gsrl.config.TrainConfig` keys. A user's config file or
``--set`` overrides it key by key; keys a recipe leaves out come from :data:`BASE`, and the
episode lengths a recipe leaves out are the env preset's (F.2's 200 / 500, longer for a custom
maze with a longer corridor). A family may also set keys of the default GSRL method
(:attr:`RecipeFamily.gsrl`: AntMaze's test-time planner), which GSRL runs of the default
method take (the paper's method and the other algorithms do not plan with them).
:func:`gsrl.resolve.resolve_config` applies all of this.

Each family also carries its measured result, one line, shown by ``gsrl envs``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

__all__ = ["BASE", "FAMILIES", "RECIPE_KEYS", "RECIPE_NAMES", "RecipeFamily", "recipe"]

PAPER_UPDATES: Mapping[str, Any] = MappingProxyType({
    "gradient_steps": 50,        # F.3: 50 batches after each trajectory
    "batch_size": 256,           # F.3
    "learning_rate": 5e-4,       # F.3: Adam 5e-4
    "tau": 0.02,                 # F.3: polyak 0.98 ...
    "target_update": "step",     # ... after every gradient step (SB3's update)
    "random_action_prob": 0.2,   # F.3
    "action_noise": 0.2,         # F.3: Gaussian 0.2
    "gamma": 0.98,               # the HER benchmark's
})
"""The paper's update schedule and exploration noise (App. F.3)."""

HER_BACKBONE: Mapping[str, Any] = MappingProxyType({
    "normalize": True, "target_clip": True, "action_l2": 1.0})
"""The HER benchmark's input normaliser, TD-target clipping and action L2 penalty."""

PLAIN_BACKBONE: Mapping[str, Any] = MappingProxyType({
    "normalize": False, "target_clip": False, "action_l2": 0.0})
"""SB3's plain DDPG: raw inputs, no TD-target clipping, no action penalty."""

GOAL_JUDGING: Mapping[str, Any] = MappingProxyType({
    "reward_radius": 0.0, "behaviour_radius": 0.0, "absorbing_terminals": False})
"""The env's own reward radius and success test, and SB3's terminal value (0)."""

BASE: Mapping[str, Any] = MappingProxyType({
    **PAPER_UPDATES, **HER_BACKBONE, **GOAL_JUDGING,
    "steps": 100_000, "eval_freq": 5000, "checkpoint_every": 10_000,
})
"""Every recipe key's value where a recipe does not set it (and for an env without a recipe
of its own: any other Gymnasium-Robotics GoalEnv id, or an env object given to
:func:`gsrl.agent.make_agent`)."""

EPISODE_KEYS = ("train_episode_steps", "eval_episode_steps")
"""Recipe keys whose fallback is the env preset's value, not :data:`BASE`."""

RECIPE_KEYS: tuple[str, ...] = (*BASE, *EPISODE_KEYS)
"""The :class:`~gsrl.config.TrainConfig` keys a recipe sets: unset (``None``) in a config until
it is resolved."""

RECIPE_NAMES = ("default", "paper")
"""The recipes of every family (the config key ``recipe``)."""


@dataclass(frozen=True)
class RecipeFamily:
    """The recipes of one kind of env and what they were measured to do.

    :param name: the family's name (an :class:`~gsrl.envs.presets.EnvPreset` names it)
    :param default: the settings measured to learn here (keys of :data:`RECIPE_KEYS`)
    :param paper: the paper's settings (App. F.2/F.3)
    :param result: the default recipe's measured result, one line with its results folder
    :param gsrl: keys of ``gsrl.method=default`` on this family, taken by GSRL runs (under
        either recipe; a user's ``gsrl.*`` value and a ``gsrl.variant``'s override them;
        ``gsrl.method=paper`` and the other algorithms ignore them)
    """

    name: str
    default: Mapping[str, Any]
    paper: Mapping[str, Any]
    result: str
    gsrl: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))

    def __post_init__(self) -> None:
        for which in (self.default, self.paper):
            unknown = set(which) - set(RECIPE_KEYS)
            if unknown:
                raise ValueError(f"recipe {self.name}: not recipe keys: {sorted(unknown)}")


# The mazes: the paper's updates on SB3's plain DDPG (DQN for the grid mazes), raw inputs
# (docs/results/backbone_ufar). The point mazes' default discounts at 0.995 = 1 - 1/200, the
# training episode's length, where the HER benchmark's 0.98 is 1 - 1/50 for its 50-step Fetch
# episodes: on the far-goal point mazes it is HER's best backbone and GSRL's policy alone
# follows the route sooner (docs/results/maze_backbone, "The discount"). The grid mazes'
# (DQN) discount has not been measured and stays 0.98.
_MAZE = {**PAPER_UPDATES, **PLAIN_BACKBONE,
         "steps": 100_000, "eval_freq": 5000, "checkpoint_every": 10_000}
_POINT_MAZE = {**_MAZE, "gamma": 0.995}

# FetchPush with the HER code's settings at two MPI workers' sample throughput, in one process
# (docs/results/fetchpush_her_recipe_500k, docs/results/fetchpush_gsrl_vs_her_500k,
# docs/results/fetchpush_default_command_2seeds).
_FETCH = {
    "train_episode_steps": 50,   # the env's own episode length (F.2: 200)
    "eval_episode_steps": 50,    # success at the last of 50 steps (F.2: 500)
    "gradient_steps": 10,        # per 50-step episode (2 workers: 40 updates per 4 episodes) ...
    "batch_size": 512,           # ... each averaging 2 x 256 samples
    "learning_rate": 1e-3,       # Adam 1e-3, as the HER code (F.3: 5e-4)
    "tau": 0.0125,               # (1 - 0.0125)^4 ~ 0.95: the HER code's polyak once per 4 episodes
    "target_update": "phase",    # the target networks move once per episode, after its updates
    "random_action_prob": 0.3,   # the HER code's (F.3: 0.2)
    "action_noise": 0.2,
    "gamma": 0.98,
    **HER_BACKBONE,
    "steps": 500_000,
    "eval_freq": 25_000,
    "checkpoint_every": 50_000,
}

# The paper's F.3 updates with the fetch recipe's backbone and budget (both Fetch families).
_FETCH_PAPER = {**PAPER_UPDATES, **HER_BACKBONE,
                "steps": 500_000, "eval_freq": 25_000, "checkpoint_every": 50_000}

# FetchPush-Obstacle: the fetch recipe with 100-step episodes. The cube must go around the
# wall: ScriptedPusher, which knows the way, first succeeds at steps 43-71 (7 of 10 seeded
# episodes; 3 never) and is successful at step 50 in only 4 of 10, at step 100 in 6. The
# updates per env step stay the fetch recipe's (20 per 100-step episode).
_FETCH_OBSTACLE = {
    **_FETCH,
    "train_episode_steps": 100,
    "eval_episode_steps": 100,
    "gradient_steps": 20,
}

# AntMaze with the update schedule of MAP's and PIG's AntMaze scripts (one update of batch 128
# per env step, Adam 2e-4, gamma 0.99, polyak 0.99 every 3 updates, no action L2) and their
# reward radius (0.1, success within 2.5), on the HER benchmark's normaliser and clipping.
# The env's AntMaze presets terminate an episode where the ant turns upside down, valued as
# absorbing (docs/results/antmaze_anchor_schedule); GSRL's behaviour goals are judged within
# 0.5 (about one map cell), since the 2.5 success radius holds a motionless ant's whole map.
_ANT = {
    "gradient_steps": -1,        # one per env step of the episode (200 per full episode)
    "batch_size": 128,
    "learning_rate": 2e-4,
    "tau": 0.0033,               # ~ polyak 0.99 every 3 updates, after every update
    "target_update": "step",
    "random_action_prob": 0.2,
    "action_noise": 0.2,
    "gamma": 0.99,
    "normalize": True, "target_clip": True, "action_l2": 0.0,
    "reward_radius": 0.1,
    "behaviour_radius": 0.5,
    "absorbing_terminals": True,
    "steps": 1_000_000,
    "eval_freq": 50_000,
    "checkpoint_every": 50_000,
}

# GSRL's test-time planner on AntMaze (training's waypoints stay the default method's): the
# map's route kept off the wall (a cell costs up to 4 extra hops by the free cells within 3
# cells of it), waypoints 3 hops apart, each fixed and passed once the ant is within 1.0 of it,
# and no patience limit. On GSRL seed 0's 1M model it reaches the far goal in 0.60 of 40
# episodes, the default planner (8 hops, the graph rule, patience 25) in 0.00; chosen on its
# 800k checkpoint (docs/results/antmaze_anchor_schedule, "at 800k", "at 1M").
_ANT_PLANNER = {
    "eval_waypoint_hops": 3,
    "eval_route_clearance": 4.0,
    "eval_route_clearance_radius": 3,
    "eval_waypoint_reach": 1.0,
    "eval_waypoint_patience": 0,
}

# The paper's F.3 updates; the env still ends an episode where the ant turns upside down, so
# the terminal value stays absorbing.
_ANT_PAPER = {**BASE, "absorbing_terminals": True}

FAMILIES: Mapping[str, RecipeFamily] = MappingProxyType({
    "maze": RecipeFamily(
        "maze", default=_POINT_MAZE, paper=_MAZE,
        result="PointMaze-U, 5 seeds: GSRL 0.9 at 5k steps with planning, 12.5k with the policy "
               "alone, HER 12.5k; gamma 0.995 also the best of those measured for HER on "
               "U-Far, S-Far and M-Far (docs/results/maze_backbone, \"The discount\")"),
    "grid": RecipeFamily(
        "grid", default=_MAZE, paper=_MAZE,
        result="not measured (the point mazes' recipe at gamma 0.98, on DQN)"),
    "fetch": RecipeFamily(
        "fetch", default=_FETCH,
        paper=_FETCH_PAPER,
        result="FetchPush: 0.5 eval success at 250k / 475k (HER) and 150k / 175k (GSRL's policy "
               "alone), 2/2 seeds, `gsrl train --env FetchPush` with nothing else; the paper "
               "recipe stays at chance for 500k (docs/results/fetchpush_default_command_2seeds)"),
    "fetch_obstacle": RecipeFamily(
        "fetch_obstacle", default=_FETCH_OBSTACLE,
        paper=_FETCH_PAPER,
        result="not measured to learn: HER and GSRL at 0.0 at every evaluation to 500k "
               "(seed 0 each); GSRL moves the cube in 24% of its episodes, HER in 1.5% "
               "(docs/results/fetchpush_obstacle)"),
    "ant": RecipeFamily(
        "ant", default=_ANT, paper=_ANT_PAPER, gsrl=_ANT_PLANNER,
        result="AntMaze-U's far task, 2 seeds x 1M: GSRL with this family's test-time planner "
               "reaches 0.5 at 850k (seed 1) and by 1M (seed 0), its final models 0.68 and "
               "0.60 in 40 episodes; its policy alone never; HER never (0.0 at every "
               "evaluation to 1M; its policy with hand-placed waypoints 0.42-0.60) "
               "(docs/results/antmaze_u_seed1_checkpoints, docs/results/"
               "antmaze_anchor_schedule; the planner evaluated post hoc: a run recorded "
               "without its keys: `gsrl eval RUN --set gsrl.eval_route_clearance=4 --set "
               "gsrl.eval_route_clearance_radius=3 --set gsrl.eval_waypoint_reach=1 --set "
               "gsrl.eval_waypoint_hops=3 --set gsrl.eval_waypoint_patience=0`); "
               "AntMaze-U-Obstacle, 1 seed x 1M: neither learns it (0.0; the ant passes the "
               "block in 9 of 10,185 training episodes, docs/results/"
               "antmaze_u_obstacle_seed0); AntMaze-U-Far not measured to 1M; the paper recipe: "
               "nothing moves at 70k (docs/results/antmaze_ufar_partial)"),
    "generic": RecipeFamily(
        "generic", default=BASE, paper=BASE,
        result="not measured (the paper's updates with the HER benchmark's backbone)"),
})
"""Every recipe family by name."""


def recipe(family: str, name: str) -> Mapping[str, Any]:
    """The settings of recipe ``name`` (``default`` or ``paper``) of ``family``.

    :raises KeyError: unknown family or recipe name
    """
    fam = FAMILIES[family]
    if name not in RECIPE_NAMES:
        raise KeyError(name)
    return fam.default if name == "default" else fam.paper
