"""One resolution path: (the user's settings, the env) -> the complete configuration that runs.

A :class:`~gsrl.config.TrainConfig` as a user writes it leaves keys empty (``None``): the
recipe keys (:data:`gsrl.envs.recipes.RECIPE_KEYS`: episode lengths, update ratio, batch,
learning rate, polyak and target update, exploration noise, step budget, evaluation and
checkpoint frequency, the backbone's normaliser / target clipping / action L2) and the GSRL keys
a ``gsrl.variant`` may set. :func:`resolve_config` fills every one of them, in this order:

1. what the user set (config file, CLI flags, ``--set``, or the dataclass in Python);
2. the GSRL ablation setting named by ``gsrl.variant`` (:data:`gsrl.config.VARIANTS`), then,
   for a GSRL run of the default method, the env family's GSRL keys
   (:attr:`gsrl.envs.recipes.RecipeFamily.gsrl`), then the GSRL method's keys
   (``gsrl.method``, :data:`gsrl.config.METHODS`), then :data:`gsrl.config.GSRL_DEFAULTS`; a
   test-time planner key left empty (:data:`gsrl.config.EVAL_PLANNER_KEYS`) takes its
   training key's value;
3. the env's recipe (``recipe``: ``default`` or ``paper``, :mod:`gsrl.envs.recipes`), then
   :data:`gsrl.envs.recipes.BASE`; episode lengths the recipe leaves out are the env preset's;
4. what only the env knows: ``backbone=auto`` becomes ``ddpg`` or ``dqn`` by its action space,
   ``gsrl.max_degree=0`` the preset's ``|A|`` rule, empty goal bounds the preset's.

``gsrl train`` / ``compare`` / ``reproduce`` (through :func:`gsrl.config.build_config`),
:func:`gsrl.train.train` and :func:`gsrl.agent.make_agent` all call it, so the same settings
give the same run whichever way they come in, and ``config.yaml`` records the resolved values.
Resolving a resolved configuration changes nothing.
"""

from __future__ import annotations

from typing import Any

from gsrl.config import (
    EVAL_PLANNER_KEYS,
    GSRL_DEFAULTS,
    METHODS,
    ConfigError,
    TrainConfig,
    apply_overrides,
)
from gsrl.envs.presets import EnvPreset, get_preset
from gsrl.envs.recipes import BASE, EPISODE_KEYS, FAMILIES, RECIPE_KEYS, recipe

__all__ = ["env_preset", "is_resolved", "resolve_config", "unset_keys"]


def env_preset(config: TrainConfig) -> EnvPreset:
    """The preset of ``config.env`` (a custom ``maze`` is registered first).

    :raises ConfigError: unknown env id (one line listing the known ones)
    """
    if config.maze:
        from gsrl.config import register_maze

        register_maze(config)
    try:
        return get_preset(config.env)
    except KeyError as exc:
        raise ConfigError(str(exc.args[0]) if exc.args else f"unknown env {config.env!r}"
                          ) from None


def resolve_config(config: TrainConfig, preset: EnvPreset | None = None, *,
                   discrete_actions: bool | None = None) -> TrainConfig:
    """The complete configuration ``config`` runs as on its env (see the module docstring).

    :param config: a configuration whose empty keys are to be filled
    :param preset: the env's preset (default: ``config.env``'s); ``None`` with
        ``discrete_actions`` given: an env gsrl has no preset for (an env object given to
        :func:`gsrl.agent.make_agent`), which gets the ``generic`` recipe
    :param discrete_actions: the env's action space is ``Discrete`` (only without a preset)
    :raises ConfigError: a bad value, an unknown env, or goal bounds that do not fit the env
    """
    config = config.validate()
    if preset is None and discrete_actions is None:
        preset = env_preset(config)
    family = preset.recipe if preset is not None else "generic"
    settings = recipe(family, config.recipe)
    fill: dict[str, Any] = {}
    for key in RECIPE_KEYS:
        value = getattr(config, key)
        if key in EPISODE_KEYS and value == 0:   # a config.yaml that predates resolution
            value = None
        if value is not None:
            continue
        if key in settings:
            fill[key] = settings[key]
        elif key in EPISODE_KEYS:
            if preset is not None:
                fill[key] = (preset.train_episode_steps if key == "train_episode_steps"
                             else preset.eval_episode_steps)
        else:
            fill[key] = BASE[key]
    method = config.gsrl.method_of()
    # the family's GSRL keys are its test-time planner's: other algorithms do not plan with them
    own = FAMILIES[family].gsrl if method == "default" and config.algo == "gsrl" else {}
    layers = (config.gsrl.variant_keys(), own, METHODS[method], GSRL_DEFAULTS)
    gsrl: dict[str, Any] = {
        key: next(layer[key] for layer in layers if key in layer)
        for key in GSRL_DEFAULTS if getattr(config.gsrl, key) is None}
    for key, train_key in EVAL_PLANNER_KEYS.items():
        if getattr(config.gsrl, key) is None:
            trained = gsrl.get(train_key, getattr(config.gsrl, train_key))
            gsrl[key] = next((layer[key] for layer in layers if key in layer), trained)
    if config.gsrl.method is None:
        gsrl["method"] = method
    if preset is not None:
        if config.gsrl.max_degree == 0 and preset.max_degree != 0:
            gsrl["max_degree"] = preset.max_degree
        if config.goal_low and len(config.goal_low) != preset.goal_dim:
            raise ConfigError(f"goal_low/goal_high have {len(config.goal_low)} values; the "
                              f"goals of {config.env} have {preset.goal_dim}")
        needs_bounds = config.algo in ("gsrl", "goalgan") or config.graph_stats
        if needs_bounds and not (config.goal_low or preset.goal_low):
            hint = "" if config.algo in ("gsrl", "goalgan") else " (or --set graph_stats=false)"
            raise ConfigError(f"gsrl cannot infer the goal-space bounds of {config.env} for "
                              f"the discretiser; give them: --set goal_low=... --set "
                              f"goal_high=... ({preset.goal_dim} numbers each){hint}")
        if not config.goal_low and preset.goal_low:
            fill["goal_low"], fill["goal_high"] = preset.goal_low, preset.goal_high
        discrete_actions = preset.discrete_actions
    if config.backbone == "auto" and discrete_actions is not None:
        fill["backbone"] = "dqn" if discrete_actions else "ddpg"
    if gsrl:
        fill["gsrl"] = gsrl
    resolved = apply_overrides(config, fill) if fill else config
    return resolved.validate()


def unset_keys(config: TrainConfig) -> list[str]:
    """The dotted keys of ``config`` still empty (``None``) that resolution fills."""
    keys = [k for k in RECIPE_KEYS if getattr(config, k) is None]
    keys += [f"gsrl.{k}" for k in (*GSRL_DEFAULTS, *EVAL_PLANNER_KEYS, "method")
             if getattr(config.gsrl, k) is None]
    return keys


def is_resolved(config: TrainConfig) -> bool:
    """Whether ``config`` has no empty key left (it is what a run records in config.yaml)."""
    return not unset_keys(config) and config.backbone != "auto"
