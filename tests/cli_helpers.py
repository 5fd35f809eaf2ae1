"""Run the ``gsrl`` command inside the test process: its :func:`gsrl.cli.main` with the
arguments in ``sys.argv``, the exit code and both streams as a user gets them.

A new Python process costs seconds (interpreter, typer, yaml, often torch) before the command
reads its first argument, so the many bad-input checks call ``main()`` here; a few tests in
``test_cli.py`` and ``test_bad_input.py`` keep a real subprocess for the entry point itself.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from gsrl.cli import main


def gsrl_here(capsys: pytest.CaptureFixture[str], *args: str
              ) -> subprocess.CompletedProcess[str]:
    """``gsrl ARGS`` through :func:`gsrl.cli.main` in this process, returned as
    ``subprocess.run(..., capture_output=True, text=True)`` would return it."""
    capsys.readouterr()   # earlier output is not the command's
    argv = sys.argv
    sys.argv = ["gsrl", *args]
    try:
        main()
        code = 0
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    finally:
        sys.argv = argv
    out = capsys.readouterr()
    return subprocess.CompletedProcess(["gsrl", *args], code, out.out, out.err)
