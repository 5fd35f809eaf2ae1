"""Building a configuration from what the user gives: defaults, then a YAML file, then CLI
flags, then ``--set key=value`` overrides (dotted keys for sections: ``--set
dqn.exploration_fraction=0.3``); every step is validated, and a bad key or value raises
:class:`~gsrl.config.schema.ConfigError` with a one-line message naming the key, the value and
what is allowed."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import yaml

from gsrl.config.methods import EVAL_PLANNER_KEYS, GSRL_DEFAULTS
from gsrl.config.schema import ConfigError, apply_overrides, schema_rows
from gsrl.config.sections import GSRLConfig, TrainConfig


def parse_set_options(items: list[str]) -> dict[str, str]:
    """Parse ``["a=1", "b.c=x"]`` into ``{"a": "1", "b.c": "x"}``.

    :raises ConfigError: an item without ``=``
    """
    result: dict[str, str] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise ConfigError(f"--set {item!r}: expected key=value")
        result[name.strip()] = value.strip()
    return result


def read_text_file(path: Path, what: str, error: type[Exception] = ConfigError) -> str:
    """The UTF-8 text of ``path``; a missing, unreadable or non-UTF-8 file raises ``error``
    with a one-line message naming ``what`` (e.g. ``"config file"``)."""
    if not path.is_file():
        raise error(f"{what} {str(path)!r} does not exist")
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{what} {str(path)!r} is not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise error(f"{what} {str(path)!r} cannot be read: {exc.strerror}") from None


def load_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML mapping of config keys.

    :raises ConfigError: missing file, malformed YAML, or not a mapping
    """
    p = Path(path)
    text = read_text_file(p, "config file", ConfigError)
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ConfigError(f"config file {str(p)!r} is not valid YAML: {first}") from None
    except RecursionError:
        raise ConfigError(f"config file {str(p)!r} is not valid YAML: nested too deeply"
                          ) from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"config file {str(p)!r} must hold a mapping of keys, "
                          f"not {type(data).__name__}")
    return data


def as_it_ran(recorded: dict[str, Any]) -> dict[str, Any]:
    """A run's recorded configuration (its ``config.yaml``, or ``spec.json``'s ``config``)
    completed as the run ran, for reading a record that an older gsrl wrote: a record without
    the test-time planner's own keys (``gsrl.eval_waypoint_hops``, ...) planned with its
    training waypoints' keys, so each missing one takes its twin's recorded value
    (:data:`~gsrl.config.methods.EVAL_PLANNER_KEYS`), or the twin's default where the record
    lacks even that. Without this, such a run would take today's env recipe for those keys.

    :return: a copy; every other key as recorded
    """
    out = dict(recorded)
    gsrl = out.get("gsrl")
    if isinstance(gsrl, dict):
        gsrl = out["gsrl"] = dict(gsrl)
        defaults = GSRLConfig()
        for own, trained in EVAL_PLANNER_KEYS.items():
            value = gsrl.get(trained, getattr(defaults, trained))
            if own not in gsrl and value is not None:
                gsrl[own] = value
    return out


def user_config(file: str | Path | None = None, sets: list[str] | None = None, *,
                record: bool = False, **fields: Any) -> TrainConfig:
    """What the user set, layered as :func:`build_config` does, with every key the user left
    out still empty (not resolved against the env); a ``maze`` is read and ``env`` set to its
    id (:func:`resolve_maze`). With ``record``, ``file`` is a run's ``config.yaml``, read
    :func:`as_it_ran`.

    :raises ConfigError: a bad key or value, a malformed file or maze
    """
    config = TrainConfig()
    if file is not None:
        data = load_yaml(file)
        config = apply_overrides(config, as_it_ran(data) if record else data)
    explicit = {k: v for k, v in fields.items() if v is not None}
    if explicit:
        config = apply_overrides(config, explicit)
    if sets:
        config = apply_overrides(config, parse_set_options(sets))
    return resolve_maze(config).validate()


def build_config(file: str | Path | None = None, sets: list[str] | None = None, *,
                 record: bool = False, **fields: Any) -> TrainConfig:
    """Defaults, then the YAML ``file``, then explicit ``fields`` (CLI flags), then ``sets``;
    then the keys left empty are filled from the GSRL method and variant and the env's recipe
    (:func:`gsrl.resolve.resolve_config`, the path every run takes).

    :param file: optional YAML config file
    :param sets: ``key=value`` strings (``--set``)
    :param record: ``file`` is a run's ``config.yaml``, read :func:`as_it_ran` (a resume)
    :param fields: explicit values (``None`` values are ignored)
    :return: the validated, resolved :class:`TrainConfig`
    :raises ConfigError: a bad key or value, a malformed file, an unknown env
    """
    from gsrl.resolve import resolve_config

    return resolve_config(user_config(file, sets, record=record, **fields))


def resolve_maze(config: TrainConfig) -> TrainConfig:
    """``config`` with its ``maze`` read (a file path becomes the maze text) and ``env`` the
    maze's id, ``{family}-{name}`` or ``{family}-{name}-Far`` (:func:`gsrl.envs.presets.
    custom_maze_id`); unchanged without a maze.

    :raises ConfigError: a malformed maze (one line, with the row and column), or an env that
        is not a maze family
    """
    if not config.maze:
        return config
    from gsrl.envs.custom_maze import MazeError, load_maze, maze_text
    from gsrl.envs.presets import custom_maze_id

    try:
        layout = load_maze(config.maze)
        env = custom_maze_id(config.env, layout)
    except (MazeError, ValueError) as exc:
        raise ConfigError(str(exc)) from None
    return dataclasses.replace(config, env=env, maze=maze_text(layout))


def register_maze(config: TrainConfig) -> None:
    """Register ``config.maze`` as ``config.env`` for :func:`gsrl.envs.presets.get_preset`
    in this process (:func:`gsrl.resolve.resolve_config` calls it).

    :raises ConfigError: a malformed maze, or ``env`` is not the maze's id
    """
    from gsrl.envs.custom_maze import MazeError, load_maze
    from gsrl.envs.presets import custom_maze_id, register_custom_maze

    try:
        layout = load_maze(config.maze)
        expected = custom_maze_id(config.env, layout)
        if expected != config.env:
            raise ConfigError(f"env={config.env!r} with maze {layout.name!r}: the env id of a "
                              f"custom maze is {expected!r} (build_config and gsrl set it)")
        register_custom_maze(config.env, layout)
    except (MazeError, ValueError) as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(str(exc)) from None


def config_help() -> list[tuple[str, str, str]]:
    """``(key, default, help)`` for every config key (``(recipe)``: the env's recipe sets it,
    ``gsrl envs ENV`` shows it; a GSRL key shows the default method's value)."""
    def shown(name: str, _value: Any) -> str:
        short = name.removeprefix("gsrl.")
        if short in GSRL_DEFAULTS:
            return repr(GSRL_DEFAULTS[short])
        if name == "gsrl.method":
            return "'default'"
        return "(recipe)"

    return schema_rows(TrainConfig(), "", shown)
