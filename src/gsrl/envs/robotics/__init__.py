"""The paper's MuJoCo tasks on Gymnasium-Robotics (the ``mujoco`` extra: ``pip install
'gsrl[mujoco]'``): AntMaze U-maze (with and without an obstacle) and FetchPush (with and without
a wall), plus any other Gymnasium-Robotics GoalEnv by its id (:mod:`gsrl.envs.robotics.generic`).

Importing this package imports MuJoCo. The ids are registered by :mod:`gsrl.envs` (lazily, with
``"module:Class"`` entry points) only when ``gymnasium_robotics`` and ``mujoco`` are installed, so
the core package never needs them.

Offscreen rendering: MuJoCo picks its OpenGL backend from ``MUJOCO_GL`` when it is first
imported. On a machine without a display (no ``DISPLAY``) and without ``MUJOCO_GL`` set, this
package sets ``MUJOCO_GL=egl`` before importing MuJoCo, so ``render_mode="rgb_array"`` works
headless (measured on the project machine: EGL works, OSMesa is not installed); when no
``libEGL`` is found but ``libOSMesa`` is, it sets ``MUJOCO_GL=osmesa`` (software rendering).
"""

from __future__ import annotations

import contextlib
import io
import os
from ctypes.util import find_library
from types import ModuleType


def headless_gl_backend() -> str:
    """The ``MUJOCO_GL`` backend for a machine without a display: ``"egl"`` (the GPU driver's
    or Mesa's libEGL), else ``"osmesa"`` when only libOSMesa is installed, else ``"egl"``
    (whose error at the first render names the missing library)."""
    if find_library("EGL") is None and find_library("OSMesa") is not None:
        return "osmesa"
    return "egl"


if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = headless_gl_backend()

__all__ = ["headless_gl_backend", "import_gymnasium_robotics"]


def import_gymnasium_robotics() -> ModuleType:
    """Import ``gymnasium_robotics`` (which registers its ids with Gymnasium) and return it.

    Its import prints a notice about the Adroit hand envs' rewards to stderr
    (``farama_notifications``); it is swallowed here so that a CLI error stays one line. The
    notice concerns only the ``AdroitHand*`` ids.
    """
    with contextlib.redirect_stderr(io.StringIO()):
        import gymnasium_robotics
    return gymnasium_robotics


import_gymnasium_robotics()  # before the env modules import it (loudly)
