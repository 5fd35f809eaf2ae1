"""Checkpoint files: SB3 model and replay-buffer state, written atomically, read back safely.

A checkpoint is a directory ``RUN_DIR/checkpoints/step_{N:010d}/`` with

- ``state.json``: the JSON part of every snapshot (:mod:`gsrl.state` trees, counters);
- ``arrays.npz``: numpy arrays (the filled part of the replay buffer, graph arrays, ...),
  loaded with ``allow_pickle=False``;
- ``torch.pt``: state dicts of the networks and optimisers and RNG tensors, loaded with
  ``torch.load(weights_only=True)``;
- ``manifest.json``: written last; format version, env, algorithm, step, and the size and
  SHA-256 of each file above.

It is written into ``step_{N}.tmp`` and renamed into place (``os.replace`` of a directory is
atomic on POSIX), so a crash while writing leaves a ``.tmp`` directory that is never read. On
load, a checkpoint whose manifest is missing or whose files don't match it (a torn or damaged
checkpoint) is skipped with a warning and the previous one is used. Nothing in a checkpoint is
unpickled.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import warnings
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from stable_baselines3 import HerReplayBuffer
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

__all__ = ["FORMAT_VERSION", "Checkpoint", "CheckpointError", "capture_buffer",
           "capture_model", "find_checkpoint", "list_checkpoints", "load_checkpoint",
           "restore_buffer", "restore_model", "write_checkpoint", "write_snapshot"]

FORMAT_VERSION = 1
CHECKPOINT_DIR = "checkpoints"
_FILES = ("state.json", "arrays.npz", "torch.pt")

# HerReplayBuffer attributes saved explicitly (arrays: filled rows only) or rebuilt from config
_BUFFER_ARRAYS = ("actions", "rewards", "dones", "timeouts", "ep_start", "ep_length")
_BUFFER_DICT_ARRAYS = ("observations", "next_observations")
_BUFFER_BASE_ATTRS = frozenset({
    *_BUFFER_ARRAYS, *_BUFFER_DICT_ARRAYS, "buffer_size", "observation_space", "action_space",
    "obs_shape", "action_dim", "pos", "full", "device", "n_envs", "optimize_memory_usage",
    "handle_timeout_termination", "env", "copy_info_dict", "goal_selection_strategy",
    "n_sampled_goal", "her_ratio", "infos", "_current_ep_start",
    "_valid_cache",   # GoalHerReplayBuffer's valid indices, recomputed from ep_length
    "target_goals",   # GoalHerReplayBuffer's own targets (target_relabel > 0): filled rows only
})


class CheckpointError(RuntimeError):
    """No usable checkpoint, or one that does not belong to this run."""


# ---------------------------------------------------------------------------- model
def capture_model(model: OffPolicyAlgorithm) -> tuple[dict[str, Any], dict[str, Any]]:
    """Networks, optimisers (state dicts) and the counters SB3 keeps between ``learn`` calls.

    :return: ``(json_state, torch_state)``
    """
    torch_state: dict[str, Any] = {"params": model.get_parameters()}
    for name in model._get_torch_save_params()[1]:   # SAC's log_ent_coef / ent_coef_tensor
        torch_state[f"var.{name}"] = getattr(model, name).detach().clone()
    json_state = {
        "num_timesteps": int(model.num_timesteps),
        "n_updates": int(getattr(model, "_n_updates", 0)),
        "episode_num": int(model._episode_num),
        "n_calls": int(getattr(model, "_n_calls", 0)),
        "progress_remaining": float(model._current_progress_remaining),
        "exploration_rate": float(getattr(model, "exploration_rate", 0.0)),
        "ep_info_buffer": [dict(e) for e in (model.ep_info_buffer or [])],
        "ep_success_buffer": [float(s) for s in (model.ep_success_buffer or [])],
    }
    return json_state, torch_state


def restore_model(model: OffPolicyAlgorithm, json_state: dict[str, Any],
                  torch_state: dict[str, Any]) -> None:
    """Load :func:`capture_model`'s state into a model built from the same config."""
    model.set_parameters(torch_state["params"], exact_match=True, device=model.device)
    for name in model._get_torch_save_params()[1]:
        with th.no_grad():
            getattr(model, name).copy_(torch_state[f"var.{name}"])
    model.num_timesteps = int(json_state["num_timesteps"])
    if hasattr(model, "_n_updates"):
        model._n_updates = int(json_state["n_updates"])
    model._episode_num = int(json_state["episode_num"])
    if hasattr(model, "_n_calls"):
        model._n_calls = int(json_state["n_calls"])
    model._current_progress_remaining = float(json_state["progress_remaining"])
    if hasattr(model, "exploration_rate"):
        model.exploration_rate = float(json_state["exploration_rate"])
    # _setup_learn keeps these buffers when learn() continues (reset_num_timesteps=False)
    model.ep_info_buffer = deque(json_state["ep_info_buffer"], maxlen=model._stats_window_size)
    model.ep_success_buffer = deque(json_state["ep_success_buffer"],
                                    maxlen=model._stats_window_size)


# ---------------------------------------------------------------------------- buffer
def capture_buffer(buffer: HerReplayBuffer) -> tuple[dict[str, Any], dict[str, np.ndarray],
                                                     dict[str, Any]]:
    """The filled part of SB3's HER buffer, and the attributes a subclass adds (GSRL's related-
    experience index, CHER's counters) for :func:`gsrl.state.capture`.

    :return: ``(json_state, arrays, extra_attributes)``
    """
    n = buffer.buffer_size if buffer.full else buffer.pos
    arrays: dict[str, np.ndarray] = {}
    for name in _BUFFER_ARRAYS:
        arrays[f"buffer.{name}"] = np.array(getattr(buffer, name)[:n], copy=True)
    for name in _BUFFER_DICT_ARRAYS:
        for key, value in getattr(buffer, name).items():
            arrays[f"buffer.{name}.{key}"] = np.array(value[:n], copy=True)
    arrays["buffer._current_ep_start"] = buffer._current_ep_start.copy()
    if getattr(buffer, "target_goals", None) is not None:
        arrays["buffer.target_goals"] = np.array(buffer.target_goals[:n], copy=True)
    json_state = {"pos": int(buffer.pos), "full": bool(buffer.full), "rows": int(n),
                  "buffer_size": int(buffer.buffer_size), "class": type(buffer).__name__}
    extra = {k: v for k, v in vars(buffer).items() if k not in _BUFFER_BASE_ATTRS}
    return json_state, arrays, extra


def restore_buffer(buffer: HerReplayBuffer, json_state: dict[str, Any], arrays: Any) -> None:
    """Write :func:`capture_buffer`'s arrays back into a buffer built from the same config.

    :raises CheckpointError: the buffer's size or class differs from the saved one
    """
    if json_state["buffer_size"] != buffer.buffer_size or \
            json_state["class"] != type(buffer).__name__:
        raise CheckpointError(
            f"checkpoint holds a {json_state['class']} of size {json_state['buffer_size']}, "
            f"this run builds a {type(buffer).__name__} of size {buffer.buffer_size}")
    n = int(json_state["rows"])
    for name in _BUFFER_ARRAYS:
        getattr(buffer, name)[:n] = arrays[f"buffer.{name}"]
    for name in _BUFFER_DICT_ARRAYS:
        for key, value in getattr(buffer, name).items():
            value[:n] = arrays[f"buffer.{name}.{key}"]
    buffer._current_ep_start[:] = arrays["buffer._current_ep_start"]
    if getattr(buffer, "target_goals", None) is not None:
        buffer.target_goals[:n] = arrays["buffer.target_goals"]
    if hasattr(buffer, "_valid_cache"):
        buffer._valid_cache = None
    buffer.pos = int(json_state["pos"])
    buffer.full = bool(json_state["full"])


# ---------------------------------------------------------------------------- files
@dataclass
class Checkpoint:
    """A verified checkpoint on disk (arrays are loaded lazily from ``arrays.npz``)."""

    path: Path
    manifest: dict[str, Any]
    state: dict[str, Any]
    arrays: Any
    tensors: dict[str, Any]

    @property
    def step(self) -> int:
        return int(self.manifest["step"])

    def close(self) -> None:
        close = getattr(self.arrays, "close", None)
        if close is not None:
            close()


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def _fsync_file(path: Path) -> None:
    with path.open("rb") as f:
        os.fsync(f.fileno())


def write_snapshot(final: Path, meta: dict[str, Any], state: dict[str, Any],
                   arrays: dict[str, np.ndarray], tensors: dict[str, Any]) -> Path:
    """Write one snapshot directory ``final`` (a checkpoint, or a run's final model) atomically:
    into ``{final}.tmp``, then renamed into place; a failed write removes the ``.tmp``
    directory and leaves what was at ``final`` as it was.

    :param meta: manifest entries (``env``, ``algo``, ``step``, ...)
    :raises OSError: the write failed (disk full, permission denied, ...)
    :return: ``final``
    """
    final = Path(final)
    tmp = final.with_name(f"{final.name}.tmp")
    old = final.with_name(f"{final.name}.old.tmp")   # ".tmp": never read as a snapshot
    shutil.rmtree(tmp, ignore_errors=True)
    try:
        tmp.mkdir(parents=True)
        (tmp / "state.json").write_text(json.dumps(state, allow_nan=True))
        np.savez(tmp / "arrays.npz", **arrays)  # type: ignore[arg-type]
        th.save(tensors, tmp / "torch.pt")
        files = {}
        for name in _FILES:
            _fsync_file(tmp / name)
            files[name] = {"bytes": (tmp / name).stat().st_size, "sha256": _sha256(tmp / name)}
        manifest = {"format": FORMAT_VERSION, **meta, "files": files}
        (tmp / "manifest.json").write_text(json.dumps(manifest, indent=2))
        _fsync_file(tmp / "manifest.json")
        if final.exists():   # moved aside, not deleted, until the new one is in place
            shutil.rmtree(old, ignore_errors=True)
            os.replace(final, old)
        os.replace(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        if old.exists() and not final.exists():
            os.replace(old, final)
        raise
    shutil.rmtree(old, ignore_errors=True)
    fd = os.open(final.parent, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
    return final


def write_checkpoint(run_dir: Path, step: int, meta: dict[str, Any], state: dict[str, Any],
                     arrays: dict[str, np.ndarray], tensors: dict[str, Any],
                     keep: int = 2) -> Path:
    """Write one checkpoint atomically (:func:`write_snapshot`) and keep only the newest
    ``keep``; older ones are deleted only once the new one is in place.

    :param meta: identifies the run (``env``, ``algo``, ...): stored in the manifest and checked
        on resume
    :raises OSError: the write failed; the checkpoints written before are untouched
    :return: the checkpoint directory
    """
    root = Path(run_dir) / CHECKPOINT_DIR
    root.mkdir(parents=True, exist_ok=True)
    final = write_snapshot(root / f"step_{step:010d}", {"step": int(step), **meta}, state,
                           arrays, tensors)
    for old in list_checkpoints(run_dir)[:-keep] if keep > 0 else []:
        shutil.rmtree(old, ignore_errors=True)
    return final


def list_checkpoints(run_dir: Path) -> list[Path]:
    """Complete-looking checkpoint directories of a run, oldest first (``.tmp`` ignored)."""
    root = Path(run_dir) / CHECKPOINT_DIR
    if not root.is_dir():
        return []
    return sorted(p for p in root.iterdir()
                  if p.is_dir() and p.name.startswith("step_") and not p.name.endswith(".tmp"))


def _verify(path: Path) -> dict[str, Any]:
    manifest_path = path / "manifest.json"
    if not manifest_path.is_file():
        raise CheckpointError("no manifest (the write did not finish)")
    try:
        manifest = json.loads(manifest_path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CheckpointError(f"unreadable manifest: {exc}") from None
    if manifest.get("format") != FORMAT_VERSION:
        raise CheckpointError(f"checkpoint format {manifest.get('format')!r}, "
                              f"this gsrl reads format {FORMAT_VERSION}")
    for name in _FILES:
        want = manifest.get("files", {}).get(name)
        f = path / name
        if want is None or not f.is_file():
            raise CheckpointError(f"{name} is missing")
        if f.stat().st_size != want["bytes"] or _sha256(f) != want["sha256"]:
            raise CheckpointError(f"{name} does not match the manifest (torn or damaged)")
    return manifest


def load_checkpoint(path: Path) -> Checkpoint:
    """Verify and open one checkpoint directory.

    :raises CheckpointError: torn, damaged or of another format
    """
    manifest = _verify(path)
    try:
        state = json.loads((path / "state.json").read_text())
        arrays = np.load(path / "arrays.npz", allow_pickle=False)
        tensors = th.load(path / "torch.pt", weights_only=True, map_location="cpu")
    except Exception as exc:
        raise CheckpointError(f"cannot read {path.name}: {exc}") from None
    return Checkpoint(path, manifest, state, arrays, tensors)


def find_checkpoint(run_dir: Path, expect: dict[str, Any] | None = None) -> Checkpoint:
    """The newest usable checkpoint of a run; torn or damaged ones are skipped with a warning.

    :param expect: manifest entries that must match (e.g. ``{"env": ..., "algo": ...}``): a
        checkpoint of another env or algorithm is refused
    :raises CheckpointError: no usable checkpoint, or one that belongs to another run
    """
    candidates = list_checkpoints(run_dir)
    if not candidates:
        raise CheckpointError(f"{str(run_dir)!r} has no checkpoint to resume from "
                              f"(train with --checkpoint-every N)")
    problems = []
    for path in reversed(candidates):
        try:
            ckpt = load_checkpoint(path)
        except CheckpointError as exc:
            warnings.warn(f"skipping checkpoint {path.name}: {exc}", stacklevel=2)
            problems.append(f"{path.name}: {exc}")
            continue
        for key, value in (expect or {}).items():
            if ckpt.manifest.get(key) != value:
                ckpt.close()
                raise CheckpointError(
                    f"checkpoint {path.name} is for {key}={ckpt.manifest.get(key)!r}, "
                    f"this run has {key}={value!r}; refusing to resume from it")
        return ckpt
    raise CheckpointError("no usable checkpoint: " + "; ".join(problems))
