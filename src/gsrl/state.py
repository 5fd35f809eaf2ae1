"""Pickle-free snapshots of gsrl's own objects, for checkpoints.

:func:`capture` turns an object graph into three parts that load without executing code:

- a JSON tree (numbers, strings, lists, tagged dicts) describing the structure;
- numpy arrays (saved with ``np.savez``, loaded with ``allow_pickle=False``);
- torch tensors and state dicts (saved with ``torch.save``, loaded with
  ``torch.load(weights_only=True)``).

:func:`restore` writes such a snapshot back **into** an object built the same way (the run is
rebuilt from its config first, then its state is restored), so wiring that the constructor sets
up (the critic as a value function, shared references, envs) is kept, and only state changes.
Attributes holding functions, methods or classes are wiring and are skipped; a class can list
more attribute names to skip in ``_checkpoint_exclude``. An object that says what its state
is, with ``get_state()`` and ``set_state(state)`` (GSRL's parts, :mod:`gsrl.proposers.parts`),
is saved as exactly that and restored by ``set_state`` into the rebuilt object. Objects of
classes outside ``gsrl`` (other than the types handled below) are refused with the attribute
path, so a snapshot never silently misses state; and an object is restored only from a
snapshot that holds every attribute of state the rebuilt object has (a checkpoint of an
older gsrl that kept its state elsewhere is refused, not half restored).

Handled: ``None``, ``bool``, ``int``, ``float``, ``str``, numpy scalars and arrays, ``list``,
``tuple``, ``set``, ``frozenset``, ``deque``, ``dict``, ``pathlib.Path``,
``numpy.random.Generator``, ``torch.Tensor``, ``torch.Generator``, ``torch.nn.Module`` and
``torch.optim.Optimizer`` (by state dict), dataclasses and plain objects of ``gsrl`` classes.
A second reference to an object already captured is stored as a reference, so shared objects
(the graph feed seen by the proposer and by the buffer) are captured once.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import importlib
import types
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
import torch as th

__all__ = ["StateError", "capture", "restore"]

_ALLOWED_MODULE_PREFIX = "gsrl."


class StateError(ValueError):
    """A snapshot could not be taken or restored (the message names the attribute path)."""


def _excluded(obj: Any) -> frozenset[str]:
    names: set[str] = set()
    for cls in type(obj).__mro__:
        names.update(getattr(cls, "_checkpoint_exclude", ()))
    return frozenset(names)


def _is_wiring(value: Any) -> bool:
    """Functions, bound methods, partials and classes: set up by the constructor, not state."""
    return isinstance(value, (types.FunctionType, types.MethodType, types.BuiltinFunctionType,
                              functools.partial, type))


def _stateful(obj: Any) -> bool:
    """``obj`` says what its state is (``get_state()`` / ``set_state(state)``)."""
    cls = type(obj)
    return callable(getattr(cls, "get_state", None)) and callable(getattr(cls, "set_state", None))


def _attributes(obj: Any) -> dict[str, Any]:
    if dataclasses.is_dataclass(obj) and not hasattr(obj, "__dict__"):
        return {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)}
    return dict(vars(obj))


class _Capture:
    def __init__(self) -> None:
        self.arrays: dict[str, np.ndarray] = {}
        self.tensors: dict[str, Any] = {}
        self.seen: dict[int, str] = {}
        self.keep_alive: list[Any] = []

    def __call__(self, obj: Any, path: str) -> Any:
        if obj is None or isinstance(obj, (bool, int, float, str)):
            return obj
        if isinstance(obj, np.generic):
            return {"__np__": obj.dtype.str, "v": obj.item()}
        if isinstance(obj, np.ndarray):
            if obj.dtype == object:
                raise StateError(f"{path}: object arrays cannot be saved without pickle")
            self.arrays[path] = np.array(obj, copy=True)
            return {"__nd__": path}
        if isinstance(obj, Path):
            return {"__path__": str(obj)}
        ref = self.seen.get(id(obj))
        if ref is not None:
            return {"__ref__": ref}
        self.seen[id(obj)] = path
        self.keep_alive.append(obj)   # ids stay unique while capturing
        if isinstance(obj, list):
            return [self(v, f"{path}.{i}") for i, v in enumerate(obj)]
        if isinstance(obj, tuple):
            return {"__tuple__": [self(v, f"{path}.{i}") for i, v in enumerate(obj)]}
        if isinstance(obj, (set, frozenset)):
            items = sorted(obj, key=lambda v: (type(v).__name__, v))
            return {"__set__": [self(v, f"{path}.{i}") for i, v in enumerate(items)],
                    "frozen": isinstance(obj, frozenset)}
        if isinstance(obj, deque):
            return {"__deque__": [self(v, f"{path}.{i}") for i, v in enumerate(obj)],
                    "maxlen": obj.maxlen}
        if isinstance(obj, dict):
            return {"__dict__": [[self(k, f"{path}.k{i}"), self(v, f"{path}.v{i}")]
                                 for i, (k, v) in enumerate(obj.items())]}
        if isinstance(obj, np.random.Generator):
            return {"__rng__": obj.bit_generator.state}
        if isinstance(obj, th.Tensor):
            self.tensors[path] = obj.detach().clone()
            return {"__tensor__": path}
        if isinstance(obj, th.Generator):
            self.tensors[path] = obj.get_state().clone()
            return {"__tgen__": path}
        if isinstance(obj, (th.nn.Module, th.optim.Optimizer)):
            # a deep copy: state_dict() shares the live tensors, which later steps change
            self.tensors[path] = copy.deepcopy(obj.state_dict())
            return {"__module__" if isinstance(obj, th.nn.Module) else "__optim__": path}
        cls = type(obj)
        qualname = f"{cls.__module__}:{cls.__qualname__}"
        if not cls.__module__.startswith(_ALLOWED_MODULE_PREFIX):
            raise StateError(f"{path}: cannot snapshot an object of type {qualname}")
        if _stateful(obj):
            return {"__state__": qualname, "state": self(obj.get_state(), f"{path}.state")}
        skip = _excluded(obj)
        attrs = {name: self(value, f"{path}.{name}")
                 for name, value in _attributes(obj).items()
                 if name not in skip and not _is_wiring(value)}
        return {"__obj__": qualname, "attrs": attrs}


def capture(obj: Any, prefix: str = "root") -> tuple[Any, dict[str, np.ndarray], dict[str, Any]]:
    """Snapshot ``obj``.

    :param prefix: name of the root in attribute paths (and array/tensor keys)
    :return: ``(tree, arrays, tensors)``: a JSON-serialisable tree, the numpy arrays and the
        torch objects it refers to by key (copies: later changes to ``obj`` don't affect them)
    :raises StateError: an attribute of a type that cannot be saved without pickle
    """
    cap = _Capture()
    tree = cap(obj, prefix)
    return tree, cap.arrays, cap.tensors


def _qualname(obj: Any) -> str:
    return f"{type(obj).__module__}:{type(obj).__qualname__}"


def _resolve_class(qualname: str) -> type:
    module, _, name = qualname.partition(":")
    if not module.startswith(_ALLOWED_MODULE_PREFIX):
        raise StateError(f"refusing to build an object of type {qualname} from a snapshot")
    obj: Any = importlib.import_module(module)
    for part in name.split("."):
        obj = getattr(obj, part)
    if not isinstance(obj, type):
        raise StateError(f"{qualname} is not a class")
    return obj


class _Restore:
    def __init__(self, arrays: Any, tensors: dict[str, Any]) -> None:
        self.arrays = arrays
        self.tensors = tensors
        self.made: dict[str, Any] = {}

    def _tensor(self, key: str) -> Any:
        if key not in self.tensors:
            raise StateError(f"snapshot misses torch entry {key!r}")
        return self.tensors[key]

    def __call__(self, tree: Any, into: Any, path: str) -> Any:
        if tree is None or isinstance(tree, (bool, int, float, str)):
            return tree
        if isinstance(tree, list):
            old = into if isinstance(into, list) and len(into) == len(tree) else [None] * len(tree)
            out: Any = [self(v, o, f"{path}.{i}") for i, (v, o) in enumerate(zip(tree, old,
                                                                                   strict=True))]
            self.made[path] = out
            return out
        if not isinstance(tree, dict):
            raise StateError(f"{path}: malformed snapshot entry {type(tree).__name__}")
        if "__np__" in tree:
            return np.dtype(tree["__np__"]).type(tree["v"])
        if "__nd__" in tree:
            key = tree["__nd__"]
            if key not in self.arrays:
                raise StateError(f"snapshot misses array {key!r}")
            return np.array(self.arrays[key], copy=True)
        if "__path__" in tree:
            return Path(tree["__path__"])
        if "__ref__" in tree:
            ref = tree["__ref__"]
            if ref not in self.made:
                raise StateError(f"{path}: reference to {ref!r} before it was restored")
            return self.made[ref]
        out = self._container(tree, into, path)
        self.made[path] = out
        return out

    def _container(self, tree: dict[str, Any], into: Any, path: str) -> Any:
        if "__tuple__" in tree:
            return tuple(self(v, None, f"{path}.{i}") for i, v in enumerate(tree["__tuple__"]))
        if "__set__" in tree:
            items = [self(v, None, f"{path}.{i}") for i, v in enumerate(tree["__set__"])]
            return frozenset(items) if tree.get("frozen") else set(items)
        if "__deque__" in tree:
            return deque((self(v, None, f"{path}.{i}") for i, v in enumerate(tree["__deque__"])),
                         maxlen=tree["maxlen"])
        if "__dict__" in tree:
            out: dict[Any, Any] = {}
            for i, (k, v) in enumerate(tree["__dict__"]):
                key = self(k, None, f"{path}.k{i}")
                old = into.get(key) if isinstance(into, dict) else None
                out[key] = self(v, old, f"{path}.v{i}")
            return out
        if "__rng__" in tree:
            state = tree["__rng__"]
            rng = into if isinstance(into, np.random.Generator) else np.random.Generator(
                getattr(np.random, state["bit_generator"])())
            rng.bit_generator.state = state
            return rng
        if "__tensor__" in tree:
            value = self._tensor(tree["__tensor__"])
            if isinstance(into, th.Tensor) and into.shape == value.shape:
                with th.no_grad():
                    into.copy_(value)
                return into
            return value.clone()
        if "__tgen__" in tree:
            gen = into if isinstance(into, th.Generator) else th.Generator()
            gen.set_state(self._tensor(tree["__tgen__"]))
            return gen
        if "__module__" in tree or "__optim__" in tree:
            key = tree.get("__module__") or tree["__optim__"]
            kind = th.nn.Module if "__module__" in tree else th.optim.Optimizer
            if not isinstance(into, kind):
                raise StateError(f"{path}: the rebuilt object has no {kind.__name__} to load into")
            into.load_state_dict(self._tensor(key))
            return into
        if "__state__" in tree:
            if into is None or _qualname(into) != tree["__state__"]:
                raise StateError(f"{path}: the rebuilt run has no {tree['__state__']} to "
                                 "restore into")
            self.made[path] = into
            into.set_state(self(tree["state"], into.get_state(), f"{path}.state"))
            return into
        if "__obj__" in tree:
            if into is not None and _qualname(into) == tree["__obj__"]:
                obj = into
            else:
                obj = object.__new__(_resolve_class(tree["__obj__"]))
            self.made[path] = obj   # children may refer back to it
            current = _attributes(obj) if obj is into else {}
            skip = _excluded(obj)
            missing = sorted(name for name, value in current.items()
                             if name not in tree["attrs"] and name not in skip
                             and not _is_wiring(value))
            if missing:
                raise StateError(f"{path}: the snapshot holds no {', '.join(missing)} (written "
                                 "by another version of gsrl?)")
            for name, sub in tree["attrs"].items():
                value = self(sub, current.get(name), f"{path}.{name}")
                object.__setattr__(obj, name, value)
            return obj
        raise StateError(f"{path}: unknown snapshot entry with keys {sorted(tree)}")


def restore(tree: Any, arrays: Any, tensors: dict[str, Any], into: Any = None,
            prefix: str = "root") -> Any:
    """Write a snapshot back, into ``into`` where possible (objects, modules, optimisers,
    generators are updated in place; containers and arrays are replaced).

    :param arrays: mapping of array keys (a dict, or an open ``np.load`` archive)
    :param tensors: the torch entries
    :param into: the rebuilt object (``None``: build new objects of the snapshot's gsrl classes)
    :return: the restored object (``into`` itself for objects of the same class)
    :raises StateError: malformed snapshot, missing entries, or a class outside gsrl
    """
    return _Restore(arrays, tensors)(tree, into, prefix)
