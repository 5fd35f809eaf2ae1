"""Shared by the resume tests (``test_resume.py``, ``test_robotics_envs.py``)."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

from gsrl.sb3.checkpoint import list_checkpoints


def crash_after_first_checkpoint(full: Path, crashed: Path) -> None:
    """Copy the finished run ``full`` to ``crashed`` as if it had died after its first
    checkpoint: later checkpoints and the summary gone, the logs written since kept."""
    shutil.copytree(full, crashed)
    for later in list_checkpoints(crashed)[1:]:
        shutil.rmtree(later)
    (crashed / "summary.json").unlink()


def logged_rows(run: Path) -> list[dict[str, str]]:
    """progress.csv without the wall-clock columns."""
    with (run / "progress.csv").open(newline="") as f:
        return [{k: v for k, v in r.items() if not k.startswith("time/")}
                for r in csv.DictReader(f)]
