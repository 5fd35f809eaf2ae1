"""The checks of a run's input that need neither torch nor an env: the run directory's name
and whether it can be used, and whether an env id has a preset.

``gsrl train`` runs them before it imports the training stack, so bad input is a one-line
error at once (and :func:`gsrl.train.train` runs them again for Python callers).
"""

from __future__ import annotations

from datetime import datetime
from pathlib import Path

from gsrl.config import ConfigError, TrainConfig
from gsrl.envs.presets import get_preset
from gsrl.run_lock import LOCK_FILE, check_free

__all__ = ["check_env_id", "check_run_dir", "default_run_dir"]


def default_run_dir(config: TrainConfig, out: str | Path = "runs") -> Path:
    """CleanRL-style name ``{out}/{env}__{algo}__{seed}__{YYYYmmdd-HHMMSS}``."""
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    return Path(out) / f"{config.env}__{config.algo}__{config.seed}__{stamp}"


def check_run_dir(run_dir: str | Path, overwrite: bool = False) -> Path:
    """Refuse a run directory that can't be used, writing nothing.

    :raises ConfigError: it exists and is not a directory, another live process trains in it
        (:class:`~gsrl.run_lock.RunLockedError`, naming it), or it holds files (without
        ``overwrite``; a lock file alone does not count)
    """
    path = Path(run_dir)
    if path.exists() and not path.is_dir():
        raise ConfigError(f"run directory {str(path)!r} exists and is not a directory")
    check_free(path)
    if path.is_dir() and any(p.name != LOCK_FILE for p in path.iterdir()) and not overwrite:
        raise ConfigError(f"run directory {str(path)!r} already holds a run; "
                          "use --overwrite to replace it or --resume to continue it")
    return path


def check_env_id(env_id: str) -> None:
    """:raises ConfigError: ``env_id`` has no preset (lists the known ids)"""
    try:
        get_preset(env_id)
    except KeyError as exc:
        raise ConfigError(str(exc.args[0]) if exc.args else f"unknown env {env_id!r}") from None
