"""Run configuration: a typed schema of keys (:mod:`~gsrl.config.schema`), its sections
(:mod:`~gsrl.config.sections`, :mod:`~gsrl.config.baselines`), GSRL's methods and the paper's
ablations as data (:mod:`~gsrl.config.methods`), and building a configuration from a YAML file,
CLI flags and ``--set`` overrides (:mod:`~gsrl.config.loading`).

A configuration a user writes leaves some keys empty; :func:`gsrl.resolve.resolve_config` fills
them from the env's recipe and the GSRL method (``build_config`` does it for the CLI).
"""

from gsrl.config.baselines import CHERConfig, GoalGANConfig, MAPConfig, MEGAConfig
from gsrl.config.loading import (
    as_it_ran,
    build_config,
    config_help,
    load_yaml,
    parse_set_options,
    read_text_file,
    register_maze,
    resolve_maze,
    user_config,
)
from gsrl.config.methods import (
    ALGOS,
    BACKBONES,
    EVAL_PLANNER_KEYS,
    GSRL_DEFAULTS,
    METHODS,
    REMOVED_KEYS,
    VARIANT_METHOD,
    VARIANTS,
)
from gsrl.config.schema import (
    MAX_SEED,
    MAX_THREADS,
    UNSET,
    ConfigError,
    apply_overrides,
    key,
    section,
)
from gsrl.config.sections import DQNConfig, GSRLConfig, TrainConfig

__all__ = [
    "ALGOS",
    "BACKBONES",
    "EVAL_PLANNER_KEYS",
    "GSRL_DEFAULTS",
    "MAX_SEED",
    "MAX_THREADS",
    "METHODS",
    "REMOVED_KEYS",
    "UNSET",
    "VARIANTS",
    "VARIANT_METHOD",
    "CHERConfig",
    "ConfigError",
    "DQNConfig",
    "GSRLConfig",
    "GoalGANConfig",
    "MAPConfig",
    "MEGAConfig",
    "TrainConfig",
    "apply_overrides",
    "as_it_ran",
    "build_config",
    "config_help",
    "key",
    "load_yaml",
    "parse_set_options",
    "read_text_file",
    "register_maze",
    "resolve_maze",
    "section",
    "user_config",
]
