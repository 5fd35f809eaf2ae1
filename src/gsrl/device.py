"""The torch device of a run (config key ``device``): ``auto``, ``cpu``, ``cuda``, ``cuda:N`` or
``mps``, checked against this machine before a run writes anything.

SB3 alone falls back to the CPU when CUDA is asked for and absent; a run that asked for a GPU
should say it has none instead of training for hours on the CPU.
"""

from __future__ import annotations

import torch as th

from gsrl.config import ConfigError

__all__ = ["resolve_device"]


def resolve_device(device: str) -> str:
    """The device a run with ``device=...`` trains on: ``auto`` is ``cuda`` when torch finds a
    CUDA device, else ``cpu``; any other value is returned as given once this machine has it.

    :param device: the config's ``device`` (its value is validated by the config)
    :raises ConfigError: ``cuda`` or ``cuda:N`` without CUDA (or without device N), ``mps``
        without MPS; one line, naming what to use instead
    """
    name, _, index = device.partition(":")
    if device == "auto":
        return "cuda" if th.cuda.is_available() else "cpu"
    if name == "cuda":
        if not th.cuda.is_available():
            built = f"built with CUDA {th.version.cuda}" if th.version.cuda else "a CPU-only build"
            raise ConfigError(f"device={device!r}: torch finds no CUDA device on this machine "
                              f"(torch {th.__version__}, {built}); use device=cpu or "
                              "device=auto")
        count = th.cuda.device_count()
        if index and int(index) >= count:
            raise ConfigError(f"device={device!r}: this machine has {count} CUDA device(s), "
                              f"cuda:0 .. cuda:{count - 1}")
    if name == "mps" and not th.backends.mps.is_available():
        raise ConfigError(f"device={device!r}: torch finds no MPS device on this machine; use "
                          "device=cpu or device=auto")
    return device
