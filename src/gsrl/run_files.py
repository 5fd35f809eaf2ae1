"""Writing a run's files so that a failed write loses nothing.

Every file a run rewrites whole (``model.zip``, ``normaliser.npz``, ``summary.json``) is written
to a temporary name beside it and renamed into place (:func:`replace_file`): a write cut off by
a full disk or a permission error leaves the previous file as it was. Checkpoints and the final
model are directories written the same way (:func:`gsrl.sb3.checkpoint.write_snapshot`).

A write that fails while training stops the run with one line naming the path and the cause
(:class:`RunWriteError`, :func:`stopped_by_write`); the checkpoints written before it and
``progress.csv`` are left as they were, so ``gsrl train --resume`` continues from the newest
checkpoint once the cause is fixed.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO

__all__ = ["RunWriteError", "replace_file", "stopped_by_write", "write_text_file"]


class RunWriteError(OSError):
    """A run's file could not be written.

    :param what: what was being written (``checkpoint step_0000001000``, ``model.zip``, ...)
    :param cause: the :class:`OSError` raised by the write
    """

    def __init__(self, what: str, path: Path, cause: OSError):
        super().__init__(cause.errno, cause.strerror or str(cause))
        self.what = what
        self.path = Path(path)
        self.cause = cause


def describe_os_error(exc: OSError) -> str:
    """``No space left on device`` (``[Errno 28]``), from an OSError with or without errno."""
    if exc.strerror:
        return f"{exc.strerror} (errno {exc.errno})" if exc.errno else exc.strerror
    return str(exc) or type(exc).__name__


@contextmanager
def replace_file(path: str | Path) -> Iterator[IO[bytes]]:
    """A binary file to write ``path``'s new content to: renamed over ``path`` when the block
    ends without an error, deleted (``path`` untouched) when it raises."""
    target = Path(path)
    tmp = target.with_name(f".{target.name}.partial")
    try:
        with open(tmp, "wb") as out:
            yield out
            out.flush()
            os.fsync(out.fileno())
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text_file(path: str | Path, text: str) -> None:
    """Write a text file whole or not at all (:func:`replace_file`)."""
    with replace_file(path) as out:
        out.write(text.encode())


def stopped_by_write(exc: OSError, run_dir: Path, step: int, newest: Path | None) -> str:
    """The one line of a run stopped by a failed write: the path, the cause, what is kept and
    how to continue.

    :param exc: a :class:`RunWriteError`, or an :class:`OSError` with a file name
    :param newest: the newest complete checkpoint, if any
    """
    if isinstance(exc, RunWriteError):
        what, cause = f"{exc.what} ({exc.path})", exc.cause
    else:
        what, cause = str(exc.filename), exc
    kept = (f"checkpoint {newest.name} and progress.csv are intact; once the cause is fixed, "
            f"continue with: gsrl train --resume {run_dir}") if newest is not None else \
        "no checkpoint had been written (train with --checkpoint-every N to keep one)"
    return (f"could not write {what}: {describe_os_error(cause)}; the run stopped at step "
            f"{step}; {kept}")
