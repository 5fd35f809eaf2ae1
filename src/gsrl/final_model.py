"""A run's final model, written and read without pickle.

``gsrl train`` ends by writing ``RUN_DIR/model/``, a snapshot in the checkpoint format of
:mod:`gsrl.sb3.checkpoint`, written atomically (a ``.tmp`` directory renamed into place) and
verified on load against its manifest's SHA-256s:

- ``torch.pt``: the networks' and optimisers' state dicts and SB3's extra tensors
  (:func:`~gsrl.sb3.checkpoint.capture_model`), read with ``torch.load(weights_only=True)``;
- ``arrays.npz``: the input normaliser's statistics (``normalize``) and MAP's pool of stored
  states for its test-time planner, read with ``allow_pickle=False``;
- ``state.json``: the model's counters; ``manifest.json``: env, algorithm, backbone, seed, step.

To act, gsrl rebuilds the agent from the run's ``config.yaml`` (:func:`gsrl.train.build_agent`,
with a one-episode replay buffer: evaluation needs none) and loads the policy's weights into
it (:func:`restore_policy`): the observation and action spaces come from the env, the settings
from the config, nothing from the run is unpickled.

``model.zip`` (SB3's format) is still written beside it for SB3 users. Its ``data`` entry
holds cloudpickled objects (``lr_schedule``, the spaces, ...), which SB3's ``load`` unpickles:
that runs whatever code the file's author put there. gsrl reads it only for a run that has no
``model/`` (made by an older gsrl) and only when asked to (``gsrl eval --trust-pickle``,
``trust_pickle=True``); without that, such a run is refused with :func:`pickle_refused`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gsrl.config import ConfigError
from gsrl.run_files import RunWriteError, replace_file

__all__ = ["FINAL_DIR", "TRUST_PICKLE_HELP", "FinalModel", "pickle_refused", "read_final_model",
           "restore_policy", "save_final_model"]

FINAL_DIR = "model"
"""the final model's directory in a run directory"""
_NORMALISER = "normaliser."
_POOL = "pool."

TRUST_PICKLE_HELP = ("load the SB3 model.zip of a run that has no pickle-free model/ (written "
                     "by an older gsrl): SB3 unpickles parts of that file, which runs any code "
                     "its author put in it; use only for runs you made or trust")


@dataclass
class FinalModel:
    """A verified ``model/`` directory, read into memory."""

    path: Path
    manifest: dict[str, Any]
    state: dict[str, Any]
    arrays: dict[str, np.ndarray]
    tensors: dict[str, Any]

    @property
    def normaliser(self) -> dict[str, np.ndarray] | None:
        """The input normaliser's statistics, ``None`` when the run had none."""
        out = {k[len(_NORMALISER):]: v for k, v in self.arrays.items()
               if k.startswith(_NORMALISER)}
        return out or None

    @property
    def pool(self) -> dict[str, np.ndarray] | None:
        """MAP's saved pool of states (``observation``, ``achieved_goal``), if any."""
        out = {k[len(_POOL):]: v for k, v in self.arrays.items() if k.startswith(_POOL)}
        return out or None


def save_final_model(run_dir: str | Path, model: Any, meta: dict[str, Any],
                     normaliser: Any = None) -> Path:
    """Write ``model/`` (see the module docstring), then ``normaliser.npz`` and SB3's
    ``model.zip`` beside it, each atomically.

    :param model: the trained SB3 model (its ``before_save`` hooks run once: MAP's pool)
    :param meta: manifest entries that identify the run (env, algo, backbone, seed)
    :param normaliser: the training env's :class:`~gsrl.sb3.normalize.GoalVecNormalize`
    :raises RunWriteError: a write failed (the files written before it are whole)
    :return: the ``model/`` directory
    """
    from gsrl.baselines.map import POOL_ATTRIBUTE
    from gsrl.sb3.checkpoint import capture_model, write_snapshot
    from gsrl.sb3.normalize import NORMALISER_FILE, normaliser_state

    run = Path(run_dir)
    hooks = list(getattr(model, "before_save", ()))
    for hook in hooks:
        hook(model)
    json_state, torch_state = capture_model(model)
    arrays: dict[str, np.ndarray] = {}
    stats = normaliser_state(normaliser) if normaliser is not None else {}
    arrays.update({f"{_NORMALISER}{k}": v for k, v in stats.items()})
    pool = getattr(model, POOL_ATTRIBUTE, None)
    if isinstance(pool, dict):
        arrays.update({f"{_POOL}{k}": np.asarray(v) for k, v in pool.items()})
    final = run / FINAL_DIR
    step = int(model.num_timesteps)
    try:
        write_snapshot(final, {"step": step, **meta, "contents": "final model"},
                       {"model": json_state}, arrays, {"model": torch_state})
    except OSError as exc:
        raise RunWriteError("the final model", final, exc) from None
    if stats:
        target = run / NORMALISER_FILE
        try:
            with replace_file(target) as out:
                np.savez(out, **stats)  # type: ignore[arg-type]
        except OSError as exc:
            raise RunWriteError(NORMALISER_FILE, target, exc) from None
    target = run / "model.zip"
    had_hooks = "before_save" in vars(model)
    model.before_save = []   # the pool above, not a new draw
    try:
        with replace_file(target) as out:
            model.save(out)
    except OSError as exc:
        raise RunWriteError("model.zip", target, exc) from None
    finally:
        if had_hooks:
            model.before_save = hooks
        else:
            del model.before_save
    return final


def read_final_model(run_dir: str | Path) -> FinalModel | None:
    """Read and verify ``RUN_DIR/model/``; ``None`` when the run has none.

    :raises ConfigError: it is torn, damaged or of another format (one line)
    """
    from gsrl.sb3.checkpoint import CheckpointError, load_checkpoint

    path = Path(run_dir) / FINAL_DIR
    if not path.is_dir():
        return None
    try:
        snap = load_checkpoint(path)
    except CheckpointError as exc:
        raise ConfigError(f"the final model {str(path)!r} cannot be used: {exc}") from None
    try:
        arrays = {k: np.array(snap.arrays[k]) for k in snap.arrays.files}
    finally:
        snap.close()
    return FinalModel(path, snap.manifest, snap.state, arrays, snap.tensors)


def restore_policy(model: Any, final: FinalModel) -> None:
    """Load the final model's policy weights (and counters, MAP's pool) into ``model``, an
    agent's model rebuilt from the run's config.

    :raises ConfigError: the weights do not fit the rebuilt networks
    """
    from gsrl.baselines.map import POOL_ATTRIBUTE

    try:
        params = final.tensors["model"]["params"]
        model.set_parameters({"policy": params["policy"]}, exact_match=False,
                             device=model.device)
    except (KeyError, RuntimeError, ValueError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ConfigError(f"the final model {str(final.path)!r} does not fit the networks "
                          f"its config.yaml builds: {first}") from None
    model.num_timesteps = int(final.state.get("model", {}).get("num_timesteps", 0))
    pool = final.pool
    if pool is not None:
        setattr(model, POOL_ATTRIBUTE, pool)


def pickle_refused(run_dir: str | Path) -> ConfigError:
    """The one-line refusal of a run whose only model is SB3's ``model.zip``."""
    return ConfigError(f"{str(run_dir)!r} has no pickle-free final model (model/), only SB3's "
                       "model.zip (an older gsrl), and loading that unpickles it, which runs "
                       "any code stored in the file; if you trust who wrote it, pass "
                       "--trust-pickle (Python: trust_pickle=True)")
