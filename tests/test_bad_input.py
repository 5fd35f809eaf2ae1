"""Bad input gets one clear error.

Hypothesis generates bad keys, bad values for every config key (through ``--set`` strings,
YAML files, explicit fields and configs built in Python) and bad YAML documents; every one
must raise :class:`ConfigError` whose message is one line naming the key and what is allowed,
never another exception. A few subprocess runs of ``gsrl train`` check the command's side:
exit code 2, one ``gsrl: error:`` line on stderr, no traceback, an existing run untouched.

The allowed ranges below are this test's own statement of the spec (the field docs), not read
from the implementation, so a check that goes missing or gets too strict fails here.
"""

from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys
import typing
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import yaml
from gymnasium import spaces
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from cli_helpers import gsrl_here
from gsrl.config import ConfigError, TrainConfig, build_config, config_help
from gsrl.envs.presets import PRESETS
from gsrl.envs.recipes import EPISODE_KEYS

# ----------------------------------------------------------------------------- the spec

INF = math.inf
# key: (low, low_open, high, high_open); None = unbounded on that side
RANGES: dict[str, tuple[float | None, bool, float | None, bool]] = {
    "steps": (1, False, None, False), "seed": (0, False, 2**32 - 1, False),
    "learning_rate": (0, True, None, False), "batch_size": (1, False, None, False),
    "gamma": (0, True, 1, False), "tau": (0, True, 1, False),
    "buffer_size": (1, False, None, False), "learning_starts": (0, False, None, False),
    "gradient_steps": (-1, False, None, False), "action_noise": (0, False, None, False),
    "random_action_prob": (0, False, 1, False), "n_sampled_goal": (1, False, None, False),
    "eval_freq": (1, False, None, False), "eval_episodes": (1, False, None, False),
    "threads": (1, False, 1024, False), "checkpoint_every": (0, False, None, False),
    "checkpoint_keep": (1, False, None, False), "eval_envs": (1, False, None, False),
    "train_episode_steps": (0, False, None, False), "eval_episode_steps": (0, False, None, False),
    "normalize_clip": (0, True, None, False), "action_l2": (0, False, None, False),
    "action_preact_l2": (0, False, None, False),
    "action_preact_margin": (0, False, None, False),
    "dqn.exploration_fraction": (0, False, 1, False),
    "dqn.exploration_initial_eps": (0, False, 1, False),
    "dqn.exploration_final_eps": (0, False, 1, False),
    "dqn.target_update_interval": (1, False, None, False),
    "gsrl.bins": (2, False, None, False), "gsrl.n_groups": (1, False, None, False),
    "gsrl.max_degree": (-1, False, None, False), "gsrl.related_fraction": (0, False, 1, False),
    "gsrl.go_explore": (0, False, 1, False), "gsrl.reach_hops": (1, False, None, False),
    "gsrl.target_share": (0, False, 1, False), "gsrl.give_up": (0, False, None, False),
    "gsrl.target_share_unmapped": (0, False, 1, False), "target_relabel": (0, False, 1, False),
    "value_bound_slack": (0, False, None, False), "reward_radius": (0, False, None, False),
    "behaviour_radius": (0, False, None, False),
    "imitation": (0, False, None, False),
    "gsrl.stuck_explore": (0, False, None, False),
    "gsrl.depth": (0, False, None, False),
    "gsrl.waypoint_hops": (0, False, None, False),
    "gsrl.eval_waypoint_patience": (0, False, None, False),
    "gsrl.route_clearance": (0, False, None, False),
    "gsrl.route_clearance_radius": (1, False, None, False),
    "gsrl.waypoint_reach": (0, False, None, False),
    "gsrl.eval_waypoint_hops": (0, False, None, False),
    "gsrl.eval_route_clearance": (0, False, None, False),
    "gsrl.eval_route_clearance_radius": (1, False, None, False),
    "gsrl.eval_waypoint_reach": (0, False, None, False),
    "gsrl.selector_lr": (0, True, None, False), "gsrl.selector_l2": (0, False, None, False),
    "gsrl.selector_embed_dim": (1, False, None, False),
    "gsrl.selector_hidden": (1, False, None, False),
    "gsrl.selector_buffer": (1, False, None, False),
    "gsrl.selector_batch": (1, False, None, False),
    "gsrl.selector_steps": (0, False, None, False),
    "gsrl.epsilon_labels": (1, False, None, False),
    "cher.candidate_factor": (1, False, None, False), "cher.subset_size": (0, False, None, False),
    "cher.lambda_start": (0, False, None, False), "cher.lambda_growth": (0, False, None, False),
    "goalgan.r_min": (0, False, 1, False), "goalgan.r_max": (0, False, 1, False),
    "goalgan.new_goals": (1, False, None, False), "goalgan.old_goals": (0, False, None, False),
    "goalgan.attempts": (1, False, None, False), "goalgan.goal_noise": (0, False, None, False),
    "goalgan.collection_eps": (0, False, None, False),
    "goalgan.noise_size": (1, False, None, False), "goalgan.lr": (0, True, None, False),
    "goalgan.batch_size": (1, False, None, False), "goalgan.outer_iters": (1, False, None, False),
    "goalgan.discriminator_iters": (0, False, None, False),
    "goalgan.generator_iters": (0, False, None, False),
    "goalgan.pretrain_samples": (1, False, None, False),
    "goalgan.pretrain_outer_iters": (1, False, None, False),
    "goalgan.label_rounds": (1, False, None, False), "goalgan.wide_rounds": (1, False, None, False),
    "goalgan.wide_noise": (0, False, None, False),
    "map.n_landmarks": (1, False, None, False), "map.initial_samples": (1, False, None, False),
    "map.edge_cutoff": (0, True, None, False), "map.far_threshold": (0, False, None, False),
    "map.heat": (0, False, None, False), "map.replan_every": (1, False, None, False),
    "map.saved_pool": (1, False, None, False),
    "mega.candidates": (1, False, None, False), "mega.kde_samples": (1, False, None, False),
    "mega.bandwidth": (0, True, None, False), "mega.initial_cutoff": (None, False, 0, False),
    "mega.cutoff_low": (0, False, 1, False), "mega.cutoff_high": (0, False, 1, False),
    "mega.cutoff_window": (1, False, None, False), "mega.go_explore": (0, False, 1, False),
}
# keys whose in-range values can still clash with another key's default (checked apart)
CROSS = {"goalgan.r_min", "goalgan.r_max", "map.n_landmarks", "map.initial_samples",
         "mega.cutoff_low", "mega.cutoff_high",
         "gsrl.waypoint_hops"}  # waypoint_hops >= 1 while gsrl.eval_waypoints (the default)
LAYERS = {"net_arch", "goalgan.generator_layers", "goalgan.discriminator_layers"}  # >= 1 each
EPISODE_LISTS = {"map_episodes"}  # items >= 1, may be empty
BOUNDS = {"goal_low", "goal_high"}  # finite, paired, low < high per dimension; may be empty
CHOICES = {
    "algo": ("her", "gsrl", "cher", "goalgan", "map", "mega"),
    "backbone": ("auto", "ddpg", "td3", "sac", "dqn"),
    "goal_selection_strategy": ("future", "final", "episode"),
    "target_update": ("step", "phase"), "input_scale": ("none", "bounds"),
    "value_bound": ("none", "map"), "imitation_filter": ("q", "none"),
    "action_preact_when": ("always", "collapsed"),
    "recipe": ("default", "paper"), "gsrl.method": ("default", "paper"),
    "gsrl.variant": ("", "NOGroup", "UNCERT2", "UNCERT3", "UNCERT4", "NEIGH3", "DISCRETE10",
                     "DISCRETE20", "DISCRETE30", "ALL", "RELATED", "paper", "deep"),
    "gsrl.group_mode": ("uncertain", "neighbour"), "gsrl.related_anchor": ("last", "episode"),
    "gsrl.certainty": ("degree", "good_turing"), "gsrl.last_candidate": ("always", "boundary"),
    "gsrl.reach": ("none", "hops"),
    "cher.proximity": ("desired", "achieved"),
    "goalgan.label_reached": ("any", "last"), "goalgan.pretrain": ("uniform", "warmup"),
    "device": ("auto", "cpu", "cuda", "cuda:0", "cuda:3", "mps"),
}
BOOLS = {"graph_stats", "progress_bar", "map.distance_floor", "map.eval_planner",
         "gsrl.eval_waypoints", "gsrl.waypoints_to_target", "gsrl.target_route",
         "goalgan.train_without_goid",
         "map.train_planner", "normalize", "target_clip", "eval_policy_alone",
         "absorbing_terminals"}
FREE_TEXT = {"env", "maze"}  # env: checked against the env registry (check_env_id), not by
# validate(); maze: a file or maze text, checked by gsrl.envs.custom_maze (test_custom_maze.py)
TRUE_WORDS = {"true", "yes", "1", "on", "false", "no", "0", "off"}

SECTIONS = tuple(name for name, tp in typing.get_type_hints(TrainConfig).items()
                 if dataclasses.is_dataclass(tp))


def _unset(key: str) -> bool:
    """The key's default is empty (resolved from the env's recipe or the GSRL method)."""
    obj: Any = TrainConfig()
    *path, leaf = key.split(".")
    for part in path:
        obj = getattr(obj, part)
    return getattr(obj, leaf) is None
KEYS = [k for k, _, _ in config_help()]


# keys that may be left empty (None / "none" / "null": the env's recipe or the GSRL method fills
# them when the configuration is resolved)
OPTIONAL = {key for key, default, _ in config_help()
            if default == "(recipe)" or (key.startswith("gsrl.") and _unset(key))}
NONE_WORDS = ("none", "null")


def leaf_type(key: str) -> Any:
    """The key's type; for an optional key (``X | None``) its non-None type ``X``."""
    obj: Any = TrainConfig
    *path, leaf = key.split(".")
    for part in path:
        obj = typing.get_type_hints(obj)[part]
    tp = typing.get_type_hints(obj)[leaf]
    if key in OPTIONAL and type(None) in typing.get_args(tp):
        (tp,) = [a for a in typing.get_args(tp) if a is not type(None)]
    return tp


def test_every_config_key_has_a_stated_rule() -> None:
    """A new config field must get a range (or choice list) here and in validate()."""
    stated = set(RANGES) | LAYERS | EPISODE_LISTS | BOUNDS | set(CHOICES) | BOOLS | FREE_TEXT
    assert set(KEYS) == stated, (set(KEYS) - stated, stated - set(KEYS))


# ----------------------------------------------------------------------------- channels

def nest(key: str, value: Any) -> dict[str, Any]:
    head, _, rest = key.partition(".")
    return {head: nest(rest, value)} if rest else {key: value}


def via_set(key: str, value: Any) -> None:
    build_config(None, [f"{key}={value}"])


def via_yaml(key: str, value: Any, where: Path) -> None:
    where.write_text(yaml.safe_dump(nest(key, value)))
    build_config(where)


def via_python(key: str, value: Any) -> None:
    """A config built in Python, bypassing the coercion of ``apply_overrides``."""
    head, _, leaf = key.partition(".")
    config = TrainConfig()
    if leaf:
        section = dataclasses.replace(getattr(config, head))
        setattr(section, leaf, value)
        setattr(config, head, section)
    else:
        setattr(config, head, value)
    config.validate()


def error_of(call: Any, *args: Any) -> str:
    """Run ``call``; it must raise ConfigError (nothing else) with a one-line message."""
    with pytest.raises(ConfigError) as info:
        call(*args)
    assert type(info.value) is ConfigError
    message = str(info.value)
    assert message and "\n" not in message and "\r" not in message, repr(message)
    assert "Traceback" not in message
    return message


@pytest.fixture(scope="module")
def yaml_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("yaml") / "config.yaml"


FAST = settings(max_examples=150, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture])

# ----------------------------------------------------------------------------- bad values

# never parse as numbers: Python's float() words (inf, nan, infinity) all contain a or f
words = st.from_regex(r"[g-zG-Z_][g-zG-Z0-9_ ]{0,10}", fullmatch=True).filter(
    lambda s: s.strip().lower() not in TRUE_WORDS and s.strip() != "")
non_finite_text = st.sampled_from(["nan", "NaN", "inf", "-inf", "Infinity", "1e999", "-1e999"])
non_finite = st.sampled_from([math.nan, INF, -INF])
non_integer = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e12,
                        max_value=1e12).filter(lambda x: not float(x).is_integer())
containers = st.one_of(st.lists(st.integers(1, 5), min_size=1, max_size=3),
                       st.dictionaries(st.sampled_from("abc"), st.integers(), min_size=1,
                                       max_size=2))


def out_of_range(key: str) -> st.SearchStrategy[Any]:
    low, low_open, high, high_open = RANGES[key]
    is_int = leaf_type(key) is int
    options: list[st.SearchStrategy[Any]] = []
    if low is not None:
        if is_int:
            top = int(low) - (0 if low_open else 1)
            options.append(st.integers(max_value=top, min_value=top - 10**9))
        else:
            options.append(st.floats(max_value=low, exclude_max=not low_open, min_value=-1e300))
    if high is not None:
        if is_int:
            bottom = int(high) + (0 if high_open else 1)
            options.append(st.integers(min_value=bottom, max_value=bottom + 10**9))
        else:
            options.append(st.floats(min_value=high, exclude_min=not high_open, max_value=1e300))
    # the open ends themselves (gamma=0, learning_rate=0): the likeliest off-by-one
    options += [st.just(float(b)) for b, is_open in ((low, low_open), (high, high_open))
                if b is not None and is_open]
    if is_int:
        options.append(st.sampled_from([2**63, -(2**63) - 5, 10**30]))  # beyond int64
        if low is not None:
            options.append(st.integers(max_value=-(2**63) - 1, min_value=-(2**70)))
    return st.one_of(options)


def in_range(key: str) -> st.SearchStrategy[Any]:
    low, low_open, high, high_open = RANGES[key]
    if leaf_type(key) is int:
        lo = None if low is None else int(low) + (1 if low_open else 0)
        hi = None if high is None else int(high) - (1 if high_open else 0)
        return st.integers(min_value=lo if lo is not None else -10**6,
                           max_value=hi if hi is not None else (lo or 0) + 10**9)
    return st.floats(min_value=-1e6 if low is None else low, exclude_min=low_open,
                     max_value=1e6 if high is None else high, exclude_max=high_open,
                     allow_nan=False, allow_infinity=False)


def bad_text(key: str, tp: Any) -> st.SearchStrategy[str]:
    """Bad ``--set`` values (always strings) for a key of type ``tp``."""
    if key in OPTIONAL:
        return _bad_text(key, tp).filter(lambda s: s.strip().lower() not in NONE_WORDS)
    return _bad_text(key, tp)


def _bad_text(key: str, tp: Any) -> st.SearchStrategy[str]:
    if key in CHOICES:
        return st.text(max_size=12).filter(
            lambda s: s.strip() not in CHOICES[key] and not (
                key == "device" and s.strip().startswith("cuda:")
                and s.strip()[5:].isdigit()))
    if tp is bool:
        return st.one_of(words, st.integers(2, 99).map(str), st.just("-1"))
    if key in LAYERS:
        return st.one_of(words, st.just(""), st.just("[]"), st.just("64,0"), st.just("-3"),
                         non_integer.map(repr))
    if key in EPISODE_LISTS:
        return st.one_of(words, st.just("10,0"), st.just("-1"), non_integer.map(repr))
    if key in BOUNDS:  # the other bound stays empty: any non-empty value is unpaired
        return st.one_of(words, non_finite_text, st.just("1,abc"), st.just("0,nan"),
                         st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=3).map(
                             lambda xs: ",".join(map(repr, xs))))
    if tp is int:
        return st.one_of(words, non_finite_text, non_integer.map(repr), st.just(""),
                         out_of_range(key).map(str))
    assert tp is float, key
    return st.one_of(words, non_finite_text, st.just(""), st.just("1,2"),
                     out_of_range(key).map(repr))


def bad_object(key: str, tp: Any) -> st.SearchStrategy[Any]:
    """Bad YAML / Python values for a key of type ``tp``."""
    if key in OPTIONAL:
        return _bad_object(key, tp).filter(
            lambda v: v is not None and not (isinstance(v, str)
                                             and v.strip().lower() in NONE_WORDS))
    return _bad_object(key, tp)


def _bad_object(key: str, tp: Any) -> st.SearchStrategy[Any]:
    common = st.one_of(st.none(), containers)
    if key in CHOICES:
        return st.one_of(common, st.integers(), st.booleans(),
                         st.text(max_size=12).filter(lambda s: s not in CHOICES[key]
                                                     and not s.startswith("cuda:")))
    if tp is bool:
        return st.one_of(common, st.integers(), words, st.floats())
    if key in BOUNDS:
        items = st.one_of(words, non_finite, st.none(), st.booleans())
        return st.one_of(st.lists(items, min_size=1, max_size=3).map(lambda xs: [*xs, 1.0]),
                         words, st.dictionaries(st.just("a"), st.integers(), min_size=1),
                         st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=3))
    if key in LAYERS or key in EPISODE_LISTS:
        items = st.one_of(st.integers(max_value=0), non_integer, st.booleans(), words,
                          st.lists(st.integers(), min_size=1, max_size=2))
        lists = st.lists(items, min_size=1, max_size=3).map(lambda xs: [*xs, 8])
        extra = [st.just([])] if key in LAYERS else []
        return st.one_of(lists, words, st.dictionaries(st.just("a"), st.integers(), min_size=1),
                         st.integers(), *extra)
    if tp is int:
        return st.one_of(common, words, non_integer, non_finite, st.booleans(),
                         out_of_range(key))
    return st.one_of(common, words, non_finite, st.booleans(), out_of_range(key))


BAD_VALUE_KEYS = [k for k in KEYS if k not in FREE_TEXT]


def names_key(message: str, key: str) -> bool:
    """The message starts with the bad key (an unpaired bound may name both bounds)."""
    return message.startswith(f"{key}=") or (key in BOUNDS and message.startswith("goal_low="))


@FAST
@given(data=st.data())
def test_bad_set_values_are_one_line_errors_naming_the_key(data: st.DataObject) -> None:
    key = data.draw(st.sampled_from(BAD_VALUE_KEYS))
    value = data.draw(bad_text(key, leaf_type(key)))
    message = error_of(via_set, key, value)
    assert names_key(message, key), message
    assert any(w in message for w in ("must be", "allowed", "need ", "are >=")), message


@FAST
@given(data=st.data())
def test_bad_yaml_and_python_values_are_one_line_errors(data: st.DataObject,
                                                        yaml_file: Path) -> None:
    key = data.draw(st.sampled_from(BAD_VALUE_KEYS))
    value = data.draw(bad_object(key, leaf_type(key)))
    channel = data.draw(st.sampled_from(["yaml", "python"]))
    message = (error_of(via_yaml, key, value, yaml_file) if channel == "yaml"
               else error_of(via_python, key, value))
    assert names_key(message, key), message
    assert any(w in message for w in ("must be", "allowed", "need ", "are >=")), message


@FAST
@given(data=st.data())
def test_out_of_range_values_name_the_allowed_range(data: st.DataObject) -> None:
    key = data.draw(st.sampled_from(sorted(RANGES)))
    value = data.draw(out_of_range(key))
    message = error_of(via_set, key, repr(value) if isinstance(value, float) else str(value))
    assert message.startswith(f"{key}=") and "is out of range; allowed:" in message, message


@settings(max_examples=100, deadline=None)
@given(data=st.data())
def test_in_range_values_are_accepted(data: st.DataObject) -> None:
    """The other side: validate() is not stricter than the spec."""
    key = data.draw(st.sampled_from(sorted(set(RANGES) - CROSS)))
    value = data.draw(in_range(key))
    config = build_config(None, [f"{key}={value!r}"])
    got = config
    for part in key.split("."):
        got = getattr(got, part)
    if key in EPISODE_KEYS and value == 0:   # 0: the env preset's episode length, resolved
        value = getattr(PRESETS[config.env], key)
    assert got == pytest.approx(value)


@pytest.mark.parametrize("sets", [
    ["gamma=1"], ["gamma=1e-9"], ["tau=1"], ["gsrl.bins=2"], ["gsrl.n_groups=1"],
    ["gsrl.related_fraction=0"], ["gsrl.related_fraction=1"], ["gsrl.max_degree=-1"],
    ["seed=0"], ["seed=4294967295"], ["threads=1024"], ["learning_starts=0"],
    ["random_action_prob=1"], ["mega.initial_cutoff=0"], ["device=cuda:1"], ["device=auto"],
    ["map_episodes="], ["goalgan.r_min=0.9"], ["map.n_landmarks=500"],
    ["goalgan.r_min=1", "goalgan.r_max=1"], ["checkpoint_every=0"],
])
def test_boundary_values_are_accepted(sets: list[str]) -> None:
    build_config(None, sets)


@pytest.mark.parametrize(("sets", "needle"), [
    (["gamma=0"], "gamma=0.0 is out of range; allowed: in (0.0, 1.0]"),
    (["seed=4294967296"], "seed=4294967296 is out of range; allowed: in [0, 4294967295]"),
    (["threads=20000"], "threads=20000 is out of range; allowed: in [1, 1024]"),
    (["device=gpu"], "device='gpu' is not allowed; choose one of: auto, cpu, cuda, cuda:N, mps"),
    (["buffer_size=1e20"], "buffer_size=100000000000000000000 is out of range; allowed: a "
                           "64-bit integer"),
    (["goalgan.r_min=0.95"], "goalgan.r_min=0.95 must be <= goalgan.r_max=0.9"),
    (["mega.cutoff_low=0.7"], "mega.cutoff_low=0.7 must be < mega.cutoff_high=0.7"),
    (["map.n_landmarks=501"], "map.n_landmarks=501 must be <= map.initial_samples=500"),
    (["learning_rate=nan"], "learning_rate='nan' must be a finite number"),
    (["gsrl.related_fraction=inf"], "gsrl.related_fraction='inf' must be a finite number"),
    (["goal_low=0,0", "goal_high=1"], "goal_low=[0.0, 0.0] and goal_high=[1.0] need the same "
                                      "number of values"),
    (["goal_low=0,2", "goal_high=1,2"], "goal_low=[0.0, 2.0] must be < goal_high=[1.0, 2.0] "
                                        "(finite) in every dimension"),
    (["goal_low=0,-inf", "goal_high=1,2"], "goal_low='-inf' must be a finite number"),
])
def test_checks_added_for_issue_7(sets: list[str], needle: str) -> None:
    assert error_of(build_config, None, sets) == needle


def test_python_configs_are_type_checked() -> None:
    assert error_of(lambda: TrainConfig(steps="10").validate()) == "steps='10' must be an integer"  # type: ignore[arg-type]
    assert error_of(lambda: TrainConfig(gamma=np.float32("nan")).validate()).startswith(
        "gamma=np.float32(nan) must be a finite number")
    assert "must be a section" in error_of(lambda: TrainConfig(gsrl=3).validate())  # type: ignore[arg-type]
    # a multi-line repr is shown on one line
    assert error_of(lambda: TrainConfig(seed=np.zeros((3, 3))).validate()).startswith(  # type: ignore[arg-type]
        "seed=array([[0., 0., 0.], [0., 0., 0.],")
    TrainConfig(steps=np.int64(5), learning_rate=np.float32(1e-3), net_arch=[8]).validate()  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- bad keys

KNOWN_TOP = {k.split(".")[0] for k in KEYS}
identifiers = st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{0,14}", fullmatch=True)


@FAST
@given(data=st.data())
def test_unknown_keys_are_named_with_the_known_ones(data: st.DataObject,
                                                    yaml_file: Path) -> None:
    kind = data.draw(st.sampled_from(["top", "section", "leaf-sub", "section-value", "odd"]))
    if kind == "top":
        key = data.draw(identifiers.filter(lambda k: k not in KNOWN_TOP))
        needle = f"unknown config key {key!r}; known keys: "
    elif kind == "section":
        section = data.draw(st.sampled_from(SECTIONS))
        known = {k.split(".")[1] for k in KEYS if k.startswith(section + ".")}
        sub = data.draw(identifiers.filter(lambda k: k not in known))
        key = f"{section}.{sub}"
        needle = f"unknown config key {key!r}; known keys: "
    elif kind == "leaf-sub":
        leaf = data.draw(st.sampled_from([k for k in KEYS if "." not in k]))
        key = f"{leaf}.{data.draw(identifiers)}"
        needle = f"{leaf} has no sub-keys"
    elif kind == "section-value":
        key = data.draw(st.sampled_from(SECTIONS))
        needle = f"{key} is a section; set its keys"
    else:  # anything without '=': spaces, dots, unicode
        key = data.draw(st.text(min_size=1, max_size=12).filter(
            lambda k: "=" not in k and k.strip() and k.strip().split(".")[0] not in KNOWN_TOP))
        needle = "unknown config key "
    channel = data.draw(st.sampled_from(["set", "yaml", "fields"]))
    assume(channel != "fields" or key not in ("file", "sets"))  # build_config's own params
    if channel == "set":
        message = error_of(build_config, None, [f"{key}=1"])
    elif channel == "yaml":
        yaml_file.write_text(yaml.safe_dump({key: 1}))
        message = error_of(build_config, yaml_file)
    else:
        message = error_of(lambda: build_config(**{key: 1}))
    assert needle in message, message


@FAST
@given(key=st.one_of(st.integers(), st.floats(allow_nan=False), st.booleans(), st.none()),
       nested=st.booleans())
def test_yaml_keys_that_are_not_strings(yaml_file: Path, key: Any, nested: bool) -> None:
    doc = {"gsrl": {key: 1}} if nested else {key: 1}
    yaml_file.write_text(yaml.safe_dump(doc))
    message = error_of(build_config, yaml_file)
    assert message.endswith("keys must be strings") and repr(key) in message, message


@pytest.mark.parametrize("item", ["novalue", "=3", " =3", ""])
def test_set_items_without_a_key(item: str) -> None:
    assert error_of(build_config, None, [item]) == f"--set {item!r}: expected key=value"


# ----------------------------------------------------------------------------- bad documents

@FAST
@given(text=st.text(max_size=60))
def test_random_yaml_documents(yaml_file: Path, text: str) -> None:
    """Any text is either an empty/valid config or a one-line ConfigError."""
    yaml_file.write_text(text, encoding="utf-8")
    try:
        parsed = yaml.safe_load(text)
    except (yaml.YAMLError, RecursionError):
        parsed = "unparsable"
    # a mapping using a known key may be valid, or fail on that key's value: not this test's
    assume(not (isinstance(parsed, dict) and any(isinstance(k, str) and
                                                 k.split(".")[0] in KNOWN_TOP for k in parsed)))
    if parsed is None or parsed == {}:
        build_config(yaml_file)
        return
    message = error_of(build_config, yaml_file)
    assert str(yaml_file) in message or "keys" in message, message


@FAST
@given(doc=st.one_of(st.lists(st.integers(), min_size=0, max_size=3), st.integers(),
                     st.floats(), st.text(min_size=1, max_size=10).filter(
                         lambda s: yaml.safe_load(yaml.safe_dump(s)) == s), st.booleans()))
def test_yaml_that_is_not_a_mapping(yaml_file: Path, doc: Any) -> None:
    yaml_file.write_text(yaml.safe_dump(doc))
    message = error_of(build_config, yaml_file)
    assert message.startswith(f"config file {str(yaml_file)!r} must hold a mapping of keys, "
                              "not "), message


@pytest.mark.parametrize("text", [
    "steps: [1, 2", "steps: 1\n\tseed: 2", "a: b: c", "steps: *nope", "\x00steps: 1",
    "!!python/object/apply:os.system ['true']", "- steps: 1\nseed: 2", "{steps: 1",
])
def test_malformed_yaml(yaml_file: Path, text: str) -> None:
    yaml_file.write_text(text)
    assert error_of(build_config, yaml_file).startswith(
        f"config file {str(yaml_file)!r} is not valid YAML: ")


def test_missing_config_file(tmp_path: Path) -> None:
    assert error_of(build_config, tmp_path / "nope.yaml") == (
        f"config file {str(tmp_path / 'nope.yaml')!r} does not exist")


@settings(max_examples=20, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(blob=st.one_of(
    st.binary(min_size=1, max_size=40).filter(lambda b: not _is_utf8(b)),
    st.integers(400, 1100).map(lambda n: ("[" * n).encode())))   # >= ~1000: "nested too deeply"
def test_unreadable_yaml_files(yaml_file: Path, blob: bytes) -> None:
    yaml_file.write_bytes(blob)
    assert error_of(build_config, yaml_file).startswith(f"config file {str(yaml_file)!r} ")


def _is_utf8(blob: bytes) -> bool:
    try:
        blob.decode("utf-8")
    except UnicodeDecodeError:
        return False
    return True


# ----------------------------------------------------------------------------- envs

@settings(max_examples=50, deadline=None)
@given(env_id=st.text(max_size=20).filter(lambda s: s not in PRESETS))
def test_unknown_env_ids_list_the_known_ones(env_id: str) -> None:
    from gsrl.train import check_env_id

    message = error_of(check_env_id, env_id)
    assert repr(env_id) in message and "known ids: PointMaze-U" in message, message


class UnboundedGoalEnv(gym.Env):
    """A GoalEnv whose achieved_goal space has no bounds (the discretiser needs some)."""

    def __init__(self) -> None:
        box = spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float32)
        self.observation_space = spaces.Dict({"observation": box, "achieved_goal": box,
                                              "desired_goal": box})
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)

    def compute_reward(self, achieved_goal: Any, desired_goal: Any, info: Any) -> Any:
        return -(np.linalg.norm(achieved_goal - desired_goal, axis=-1) > 0.5)


class NoRewardGoalEnv(UnboundedGoalEnv):
    compute_reward = None  # type: ignore[assignment]


def test_envs_the_agent_cannot_use() -> None:
    from gsrl.agent import make_agent

    config = TrainConfig(algo="gsrl", net_arch=(8,), buffer_size=1000)
    assert error_of(make_agent, gym.make("CartPole-v1"), config) == (
        "env 'CartPole-v1' is not a GoalEnv: its observation must be a Dict with keys "
        "observation, achieved_goal, desired_goal")
    assert error_of(make_agent, NoRewardGoalEnv(), config) == (
        "env 'NoRewardGoalEnv' is not a GoalEnv: it has no compute_reward()")
    assert "give the discretiser bounds (goal_low/goal_high)" in error_of(
        make_agent, UnboundedGoalEnv(), config)


# ----------------------------------------------------------------------------- the command

GSRL = [sys.executable, "-m", "gsrl.cli"]
ENV = {**os.environ, "PYTHONWARNINGS": "ignore"}


@pytest.fixture()
def existing_run(tmp_path: Path) -> Path:
    """A run directory as `gsrl train` leaves it (contents faked: only bytes matter here)."""
    run = tmp_path / "PointMaze-U__her__0"
    (run / "checkpoints" / "step_0000001000").mkdir(parents=True)
    files = {"config.yaml": "env: PointMaze-U\nalgo: her\n", "summary.json": '{"x": 1}\n',
             "progress.csv": "time/total_timesteps,eval/success_rate\n1000,0.5\n",
             "checkpoints/step_0000001000/state.json": "{}\n"}
    for name, text in files.items():
        (run / name).write_text(text)
    (run / "model.zip").write_bytes(bytes(range(256)) * 4)
    return run


def snapshot(run: Path) -> dict[str, tuple[bytes, int]]:
    return {str(p.relative_to(run)): (p.read_bytes(), p.stat().st_mtime_ns)
            for p in sorted(run.rglob("*")) if p.is_file()}


def bad_yaml(tmp: Path, name: str, content: bytes) -> str:
    path = tmp / name
    path.write_bytes(content)
    return str(path)


CLI_CASES = {
    "nan-learning-rate": lambda tmp: ["--set", "learning_rate=nan"],
    "list-config": lambda tmp: ["--config", bad_yaml(tmp, "list.yaml", b"- steps: 10\n")],
    "not-a-goal-env": lambda tmp: ["--env", "CartPole-v1"],
    "overwrite-bins": lambda tmp: ["--overwrite", "--set", "gsrl.bins=1"],
    "overwrite-bad-backbone": lambda tmp: ["--overwrite", "--set", "backbone=dqn"],
    "typer-usage-error": lambda tmp: ["--steps", "abc"],
    "non-utf8-config": lambda tmp: ["--config", bad_yaml(tmp, "bin.yaml", b"steps: \xff\xfe\n")],
}


def _check_refused(p: subprocess.CompletedProcess[str], run: Path,
                   before: dict[str, tuple[bytes, int]]) -> None:
    assert p.returncode == 2, (p.stdout, p.stderr)
    assert "Traceback" not in p.stderr
    lines = p.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("gsrl: error: "), p.stderr
    assert p.stdout == "", f"announced a run, then refused it: {p.stdout}"
    assert snapshot(run) == before, "the existing run directory was changed"


@pytest.mark.parametrize("case", sorted(CLI_CASES))
def test_gsrl_train_bad_input(case: str, existing_run: Path, tmp_path: Path,
                              capsys: pytest.CaptureFixture[str]) -> None:
    before = snapshot(existing_run)
    p = gsrl_here(capsys, "train", "--run-dir", str(existing_run), "--no-progress",
                  *CLI_CASES[case](tmp_path))
    _check_refused(p, existing_run, before)


@pytest.mark.parametrize("case", ["not-a-goal-env", "typer-usage-error"])
def test_gsrl_train_bad_input_through_a_process(case: str, existing_run: Path,
                                               tmp_path: Path) -> None:
    """Two of the cases through the installed entry point, in a new process."""
    before = snapshot(existing_run)
    p = subprocess.run([*GSRL, "train", "--run-dir", str(existing_run), "--no-progress",
                        *CLI_CASES[case](tmp_path)],
                       capture_output=True, text=True, timeout=300, env=ENV)
    _check_refused(p, existing_run, before)
