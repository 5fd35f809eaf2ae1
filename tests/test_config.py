"""Config building and validation: defaults are the paper's F.3 settings; bad input is a
one-line ConfigError naming the key."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import yaml

from gsrl.config import (
    ConfigError,
    TrainConfig,
    apply_overrides,
    build_config,
    config_help,
    parse_set_options,
)
from gsrl.envs.presets import robotics_available


def test_defaults_are_paper_f3_settings() -> None:
    """The paper recipe (and the mazes' default recipe) is App. F.3's update schedule; the
    point mazes' default discounts at 0.995, the paper recipe and the grid mazes at 0.98."""
    c = build_config(None, ["recipe=paper"])
    assert dataclasses.replace(c, recipe="default", gamma=0.995) == build_config()
    assert (c.gamma, build_config(None, ["env=GridMaze-U"]).gamma) == (0.98, 0.98)
    assert c.net_arch == (256, 256, 256)
    assert c.learning_rate == 5e-4
    assert c.tau == pytest.approx(1 - 0.98)
    assert c.batch_size == 256
    assert c.action_noise == 0.2 and c.random_action_prob == 0.2
    assert c.gradient_steps == 50
    assert 1 - 1 / (c.n_sampled_goal + 1) == pytest.approx(0.8)  # HER replay probability


def test_overrides_are_typed_and_nested() -> None:
    c = apply_overrides(TrainConfig(), {"steps": "2_000", "gamma": "0.9", "net_arch": "64,64",
                                        "progress_bar": "false",
                                        "dqn.exploration_fraction": "0.5"})
    assert c.steps == 2000 and isinstance(c.steps, int)
    assert c.gamma == 0.9
    assert c.net_arch == (64, 64)
    assert c.progress_bar is False
    assert c.dqn.exploration_fraction == 0.5
    assert TrainConfig().dqn.exploration_fraction == 0.3  # defaults untouched


def test_yaml_then_flags_then_sets(tmp_path) -> None:
    f = tmp_path / "c.yaml"
    f.write_text("steps: 500\nseed: 3\ndqn:\n  target_update_interval: 7\n")
    c = build_config(f, ["seed=4"], steps=600, env=None)
    assert (c.steps, c.seed, c.dqn.target_update_interval) == (600, 4, 7)


@pytest.mark.parametrize(("sets", "needle"), [
    (["stepz=3"], "unknown config key 'stepz'"),
    (["steps=abc"], "steps='abc' must be an integer"),
    (["steps=-5"], "steps=-5 is out of range"),
    (["steps=1.5"], "must be an integer"),
    (["gamma=1.5"], "gamma=1.5 is out of range"),
    (["learning_rate=0"], "learning_rate=0.0 is out of range"),
    (["learning_rate=nan"], "finite"),
    (["random_action_prob=2"], "random_action_prob=2.0"),
    (["algo=foo"], "algo='foo' is not allowed"),
    (["backbone=ppo"], "backbone='ppo' is not allowed"),
    (["progress_bar=maybe"], "must be true or false"),
    (["dqn=3"], "dqn is a section"),
    (["dqn.nope=3"], "unknown config key 'dqn.nope'"),
    (["steps.x=3"], "has no sub-keys"),
    (["novalue"], "expected key=value"),
    (["net_arch=0,5"], "net_arch"),
])
def test_bad_values_raise_one_line_errors(sets: list[str], needle: str) -> None:
    with pytest.raises(ConfigError) as info:
        build_config(None, sets)
    message = str(info.value)
    assert needle in message
    assert "\n" not in message


def test_malformed_yaml_and_missing_file(tmp_path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("steps: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        build_config(bad)
    listy = tmp_path / "list.yaml"
    listy.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="must hold a mapping"):
        build_config(listy)
    with pytest.raises(ConfigError, match="does not exist"):
        build_config(tmp_path / "missing.yaml")


def test_round_trip_through_dict() -> None:
    c = apply_overrides(TrainConfig(), {"seed": 9, "net_arch": [32]})
    assert apply_overrides(TrainConfig(), c.to_dict()) == c   # empty keys stay empty
    resolved = build_config(None, ["seed=9"])
    assert apply_overrides(TrainConfig(), resolved.to_dict()) == resolved


def test_config_help_documents_every_key() -> None:
    rows = config_help()
    keys = {k for k, _, _ in rows}
    assert {"steps", "learning_rate", "dqn.exploration_fraction"} <= keys
    assert all(doc for _, _, doc in rows), [k for k, _, d in rows if not d]


def test_parse_set_options() -> None:
    assert parse_set_options(["a=1", " b.c = x=y "]) == {"a": "1", "b.c": "x=y"}


def test_example_configs_build_and_fetchpush_is_two_workers_throughput() -> None:
    examples = Path(__file__).resolve().parents[1] / "examples" / "configs"
    files = sorted(examples.glob("*.yaml"))
    assert files, f"no example configs in {examples}"
    for f in files:   # every key known, every value valid (ConfigError otherwise)
        build_config(f)
    paper = build_config(examples / "paper.yaml", env="PointMaze-U-Far")
    assert (paper.recipe, paper.gsrl.certainty, paper.gsrl.waypoint_hops) == ("paper", "degree", 0)
    c = build_config(None, ["env=FetchPush"]) if robotics_available() else None
    if c is None:
        return
    # FetchPush's recipe is two MPI workers of the HER code: per 4 episodes of 50 steps, 40
    # updates of 2 x 256 samples and the target networks moved once with polyak 0.95
    assert c.gradient_steps * c.batch_size / c.train_episode_steps == pytest.approx(
        40 * 2 * 256 / (4 * 50))
    assert c.target_update == "phase"
    assert (1 - c.tau) ** 4 == pytest.approx(0.95, abs=0.002)
    assert c.eval_episode_steps == c.train_episode_steps == 50


@pytest.mark.parametrize(("sets", "message"), [
    (["gsrl.novelty=0.5"], "gsrl.novelty was removed (no measured gain, "
                           "docs/results/archive/mechanisms_dev_2seeds; the default ranks goals "
                           "by gsrl.depth and drops missed ones with gsrl.give_up)"),
    (["gsrl.explored_quantile=0.5"], "gsrl.explored_quantile was removed (no measured gain, "
                                     "never in a default; the default ranks goals by "
                                     "gsrl.depth and drops missed ones with gsrl.give_up)"),
    (["gsrl.reach=value"], "gsrl.reach=value was removed (no measured gain, "
                           "docs/results/archive/mechanisms_dev_2seeds; use gsrl.reach=hops, or "
                           "--algo mega for MEGA's own value cutoff)"),
])
def test_a_removed_key_says_so_and_what_to_use(sets: list[str], message: str) -> None:
    with pytest.raises(ConfigError) as err:
        build_config(None, sets)
    assert str(err.value) == message and "\n" not in message


def test_an_older_runs_config_file_with_the_removed_keys_off_still_loads(tmp_path) -> None:
    """The config.yaml of a run made before the removal holds the removed keys at what every
    run does now (novelty 0, explored_quantile 1): read, and ignored."""
    data = TrainConfig(env="PointMaze-U").to_dict()
    data["gsrl"].update(novelty=0.0, explored_quantile=1.0)
    path = tmp_path / "config.yaml"
    path.write_text(yaml.safe_dump(data))
    assert build_config(path).gsrl == build_config(None, ["env=PointMaze-U"]).gsrl
    data["gsrl"]["novelty"] = 1.0                           # a run that used it: refused
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"^gsrl\.novelty was removed"):
        build_config(path)
