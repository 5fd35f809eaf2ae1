"""The configuration schema: typed dataclass fields with their help and allowed range as metadata,
and one generic validator and converter that read them.

A key is declared once, with everything about it::

    learning_rate: float = key(UNSET, gt=0.0, help="Adam learning rate of actor and critic")
    algo: Literal["her", "gsrl"] = key("gsrl", help="method")

The annotation is the type (``Literal`` for a choice, ``tuple[int, ...]`` for a list), the
metadata the help line and the range (``ge``/``gt``/``le``/``lt``; ``item_ge`` and
``nonempty`` for lists; ``check`` for a rule of its own). :func:`validate` checks every field of
a dataclass and its sections against them, then calls the dataclass's ``check()`` for rules that
tie several keys together. Every error is a :class:`ConfigError` with one line naming the key,
the value and what is allowed.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import types
import typing
from collections.abc import Callable
from typing import Any, Literal, get_args, get_origin


class ConfigError(ValueError):
    """A configuration key or value is not allowed (the message is one line)."""


UNSET: Any = None
"""The default of a key that :func:`gsrl.resolve.resolve_config` fills in (the env's recipe,
the GSRL method and variant): ``None`` until resolved, as OmegaConf's ``MISSING``. Typed as the
key's type, since every consumer of a configuration gets it resolved."""

MAX_SEED = 2**32 - 1
"""largest seed numpy's legacy global seeding (and so SB3) accepts"""
MAX_THREADS = 1024
"""more torch threads than any CPU has cores (torch itself overflows at 2**31)"""
_INT64 = 2**63 - 1


def key(default: Any, *, help: str, ge: float | None = None, gt: float | None = None,
        le: float | None = None, lt: float | None = None, item_ge: float | None = None,
        nonempty: bool = False, check: Callable[[str, Any], None] | None = None) -> Any:
    """A config key: a dataclass field whose metadata hold its help and allowed range.

    :param default: the default value (:data:`UNSET`: resolved from the env's recipe or the
        GSRL method); lists are given as tuples
    :param help: one line for ``gsrl config``
    :param ge: value >= ge (``gt``: >, ``le``: <=, ``lt``: <)
    :param item_ge: every item of a list >= this
    :param nonempty: a list needs at least one item
    :param check: ``check(dotted_key, value)`` raising :class:`ConfigError`: a rule of its own
    """
    meta = {"help": help, "ge": ge, "gt": gt, "le": le, "lt": lt, "item_ge": item_ge,
            "nonempty": nonempty, "check": check}
    return dataclasses.field(default=default, metadata=meta)


def section(factory: Callable[[], Any], help: str) -> Any:
    """A nested section of keys (``--set gsrl.bins=10``)."""
    return dataclasses.field(default_factory=factory, metadata={"help": help})


# --------------------------------------------------------------------------- validation

def validate(obj: Any, prefix: str = "") -> None:
    """Check every field of the dataclass ``obj`` (and its sections): its type, then its range
    from the field's metadata; then ``obj.check()`` if it has one. Empty (:data:`UNSET`) keys
    are not checked.

    :raises ConfigError: the first bad value, in one line
    """
    hints = typing.get_type_hints(type(obj))
    for f in dataclasses.fields(obj):
        name, value, tp = f"{prefix}{f.name}", getattr(obj, f.name), hints[f.name]
        if dataclasses.is_dataclass(tp):
            assert isinstance(tp, type)
            if not isinstance(value, tp):
                raise ConfigError(f"{name}={show(value)} must be a section of keys "
                                  f"({tp.__name__})")
            validate(value, f"{name}.")
            continue
        if value is None and f.default is UNSET:   # empty: resolved later
            continue
        check_type(name, value, tp)
        _check_metadata(name, value, f.metadata)
    own = getattr(obj, "check", None)
    if callable(own):
        own()


def _check_metadata(name: str, value: Any, meta: typing.Mapping[str, Any]) -> None:
    if value is None:
        return
    if isinstance(value, (tuple, list)):   # a list: a config built in Python
        if meta.get("nonempty") and not value:
            raise ConfigError(f"{name}={list(value)}: need one or more values")
        if meta.get("item_ge") is not None and any(v < meta["item_ge"] for v in value):
            raise ConfigError(f"{name}={list(value)}: every value must be >= {meta['item_ge']}")
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        check_range(name, value, low=_first(meta, "ge", "gt"), high=_first(meta, "le", "lt"),
                    low_open=meta.get("gt") is not None, high_open=meta.get("lt") is not None)
    if meta.get("check") is not None:
        meta["check"](name, value)


def _first(meta: typing.Mapping[str, Any], a: str, b: str) -> float | None:
    return meta.get(a) if meta.get(a) is not None else meta.get(b)


def show(value: Any) -> str:
    """``repr(value)`` on one line, shortened: for error messages."""
    text = " ".join(repr(value).split())
    return text if len(text) <= 60 else text[:57] + "..."


def check_choice(name: str, value: Any, allowed: tuple[Any, ...]) -> None:
    """:raises ConfigError: ``value`` is not one of ``allowed``"""
    if value not in allowed:
        raise ConfigError(f"{name}={value!r} is not allowed; choose one of: "
                          f"{', '.join(map(str, allowed))}")


def check_range(name: str, value: float, low: float | None = None, high: float | None = None,
                low_open: bool = False, high_open: bool = False) -> None:
    """:raises ConfigError: ``value`` is not finite or outside ``[low, high]`` (open ends with
    ``low_open`` / ``high_open``)"""
    if isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(f"{name}={value} must be a finite number")
    bad_low = low is not None and (value <= low if low_open else value < low)
    bad_high = high is not None and (value >= high if high_open else value > high)
    if bad_low or bad_high:
        lo = "" if low is None else ("(" if low_open else "[") + f"{low}"
        hi = "" if high is None else f"{high}" + (")" if high_open else "]")
        if low is not None and high is not None:
            allowed = f"in {lo}, {hi}"
        elif low is not None:
            allowed = f"{'>' if low_open else '>='} {low}"
        else:
            allowed = f"{'<' if high_open else '<='} {high}"
        raise ConfigError(f"{name}={value} is out of range; allowed: {allowed}")


def check_type(name: str, value: Any, tp: Any) -> None:
    """One value against one annotation (int, float, str, bool, tuple[X, ...], X | None,
    Literal[...]); floats must be finite and integers fit in int64.

    :raises ConfigError: the value does not have that type
    """
    origin = get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in get_args(tp) if a is not type(None)]
        if value is None and len(args) < len(get_args(tp)):
            return
        first: ConfigError | None = None
        for arg in args:
            try:
                check_type(name, value, arg)
                return
            except ConfigError as exc:
                first = first or exc
        assert first is not None
        raise first
    if origin is Literal:
        check_choice(name, value, get_args(tp))
    elif origin is tuple:
        if not isinstance(value, (tuple, list)):
            raise ConfigError(f"{name}={show(value)} must be a list")
        for item in value:
            check_type(name, item, get_args(tp)[0])
    elif tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{name}={show(value)} must be true or false")
    elif tp is int:
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            raise ConfigError(f"{name}={show(value)} must be an integer")
        if not -_INT64 <= int(value) <= _INT64:
            raise ConfigError(f"{name}={show(value)} is out of range; allowed: a 64-bit integer")
    elif tp is float:
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise ConfigError(f"{name}={show(value)} must be a number")
        if not math.isfinite(float(value)):
            raise ConfigError(f"{name}={show(value)} must be a finite number")
    elif tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{name}={show(value)} must be a string")


# --------------------------------------------------------------------------- conversion

def coerce(name: str, value: Any, tp: Any) -> Any:
    """Convert ``value`` (from YAML or a ``--set`` string) to type ``tp``.

    :raises ConfigError: it cannot be
    """
    origin = get_origin(tp)
    if origin is Literal:
        check_choice(name, value, get_args(tp))
        return value
    if origin in (typing.Union, types.UnionType):
        args = [a for a in get_args(tp) if a is not type(None)]
        if value is None or (isinstance(value, str) and value.lower() in ("none", "null")):
            return None
        return coerce(name, value, args[0])
    if origin is tuple:
        (item_tp, *_rest) = get_args(tp)
        if isinstance(value, str):
            text = value.strip().strip("[]()")
            items: list[Any] = [v for v in text.replace(",", " ").split() if v]
        elif isinstance(value, (list, tuple)):
            items = list(value)
        else:
            raise ConfigError(f"{name}={value!r} must be a list")
        return tuple(coerce(name, v, item_tp) for v in items)
    if tp is bool:
        return _to_bool(name, value)
    if tp is int:
        return _to_int(name, value)
    if tp is float:
        if isinstance(value, bool):
            raise ConfigError(f"{name}={value!r} must be a number")
        try:
            result = float(value)
        except (TypeError, ValueError):
            raise ConfigError(f"{name}={value!r} must be a number") from None
        if not math.isfinite(result):
            raise ConfigError(f"{name}={value!r} must be a finite number")
        return result
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{name}={value!r} must be a string")
        return value
    raise ConfigError(f"{name}: unsupported type {tp}")  # pragma: no cover - programming error


def _to_bool(name: str, value: Any) -> bool:
    if isinstance(value, bool):
        return value
    if isinstance(value, str) and value.lower() in ("true", "yes", "1", "on"):
        return True
    if isinstance(value, str) and value.lower() in ("false", "no", "0", "off"):
        return False
    raise ConfigError(f"{name}={value!r} must be true or false")


def _to_int(name: str, value: Any) -> int:
    if isinstance(value, bool):
        raise ConfigError(f"{name}={value!r} must be an integer")
    if isinstance(value, int):
        return value
    if isinstance(value, float) and value.is_integer():
        return int(value)
    if isinstance(value, str):
        try:
            as_float = float(value.replace("_", ""))
        except ValueError:
            raise ConfigError(f"{name}={value!r} must be an integer") from None
        if as_float.is_integer():
            return int(as_float)
    raise ConfigError(f"{name}={value!r} must be an integer")


def apply_overrides(config: Any, overrides: dict[str, Any], prefix: str = "") -> Any:
    """Return a copy of dataclass ``config`` with ``overrides`` (possibly nested dicts or dotted
    keys) applied and type-checked; ``None`` for a key whose default is :data:`UNSET` leaves it
    empty. Keys removed from gsrl are refused, or ignored at their old off value
    (:data:`gsrl.config.methods.REMOVED_KEYS`).

    :param config: a dataclass instance (e.g. :class:`~gsrl.config.TrainConfig`)
    :param overrides: ``{"steps": 1000, "dqn.exploration_fraction": "0.2"}`` or nested dicts
    :param prefix: dotted path of ``config`` inside the root config (for error messages)
    :raises ConfigError: unknown key or value of the wrong type
    """
    from gsrl.config.methods import check_removed_value, removed_key

    types_ = typing.get_type_hints(type(config))
    unset_ok = {f.name: f.default is UNSET for f in dataclasses.fields(config)}
    changes: dict[str, Any] = {}
    nested: dict[str, dict[str, Any]] = {}
    for raw_key, value in overrides.items():
        if not isinstance(raw_key, str):
            raise ConfigError(f"{prefix}{raw_key!r}: keys must be strings")
        head, _, rest = raw_key.partition(".")
        full = f"{prefix}{head}"
        if head not in types_:
            if removed_key(f"{prefix}{raw_key}", value):
                continue   # a removed key at its old off value: what the code does now
            known = ", ".join(sorted(types_))
            raise ConfigError(f"unknown config key {full!r}; known keys: {known}")
        tp = types_[head]
        if dataclasses.is_dataclass(tp):
            if rest:
                nested.setdefault(head, {})[rest] = value
            elif isinstance(value, dict):
                nested.setdefault(head, {}).update(value)
            else:
                raise ConfigError(f"{full} is a section; set its keys, e.g. {full}.<key>=...")
        elif rest:
            raise ConfigError(f"unknown config key {prefix}{raw_key!r}: {full} has no sub-keys")
        elif value is None and unset_ok[head]:   # empty: left to resolution
            changes[head] = None
        else:
            check_removed_value(full, value)
            changes[head] = coerce(full, value, tp)
    for head, sub in nested.items():
        changes[head] = apply_overrides(getattr(config, head), sub, prefix=f"{prefix}{head}.")
    return dataclasses.replace(config, **changes)


def plain(value: Any) -> Any:
    """``value`` with tuples as lists (nested), for YAML and JSON."""
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    return value


def schema_rows(obj: Any, prefix: str = "",
                shown: Callable[[str, Any], str] | None = None) -> list[tuple[str, str, str]]:
    """``(dotted key, default, help)`` of every key of the dataclass ``obj``, from the fields'
    metadata; ``shown(key, default)`` formats an empty default."""
    rows: list[tuple[str, str, str]] = []
    for f in dataclasses.fields(obj):
        name, value = f"{prefix}{f.name}", getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            rows += schema_rows(value, f"{name}.", shown)
            continue
        text = shown(name, value) if (value is None and shown is not None) else repr(plain(value))
        rows.append((name, text, f.metadata.get("help", "")))
    return rows
