"""One writer per run directory: the lock a training process holds on its run.

The lock is ``RUN_DIR/run.lock``, locked with ``fcntl.flock(LOCK_EX | LOCK_NB)`` for as long as
a process trains there (:func:`gsrl.train.train`) or a sweep prepares the run, and holding one
JSON line naming the holder: host, pid, start time, command. Another process that wants the
run is refused with one line naming that holder (:class:`RunLockedError`, a
:class:`~gsrl.config.ConfigError`: exit 2 from the CLI); a sweep skips the run instead.

The operating system releases a flock when its process ends, however it ends (``kill -9``, an
OOM kill, a crash), so a lock nobody holds is free whatever the file says. A holder that ends
normally empties the file; a file that still names a holder when its lock is free was left by
a process that died, and whoever takes the lock over says so in one line (stderr). The file is
never deleted: deleting a lock file another process has open would let a third process lock a
new file of the same name.

The lock is per process and re-entrant: code that holds a run's lock (a sweep worker) can call
:func:`gsrl.train.train`, which takes it again, on the same run. On a filesystem without
``flock`` (some network and FUSE filesystems refuse it), the file's content decides: a live pid
on this host, or any process on another host (which cannot be checked from here), holds it.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import socket
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gsrl.config import ConfigError

__all__ = ["LOCK_FILE", "Holder", "RunLock", "RunLockSlot", "RunLockedError", "acquire",
           "check_free", "holder_of"]

LOCK_FILE = "run.lock"
# flock refused by the filesystem (EBADF: an NFS lock through a read-only descriptor)
_NO_FLOCK = {errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS, errno.EINVAL, errno.EBADF}
_HELD: dict[str, RunLock] = {}   # real path of the run directory -> this process's lock


@dataclass(frozen=True)
class Holder:
    """The process a lock file names."""

    host: str
    pid: int
    since: str = ""

    def describe(self) -> str:
        if self.pid <= 0:
            return "another process (it has not written its name yet)"
        since = f", since {self.since}" if self.since else ""
        return f"pid {self.pid} on host {self.host}{since}"

    @property
    def here(self) -> bool:
        return self.host == socket.gethostname()

    def alive(self) -> bool:
        """Whether the process still runs (``True`` when that cannot be checked: another
        host)."""
        if not self.here or self.pid <= 0:
            return True
        try:
            os.kill(self.pid, 0)
        except ProcessLookupError:
            return False
        except PermissionError:   # another user's process
            return True
        return True


class RunLockedError(ConfigError):
    """Another live process holds the run directory's lock."""

    def __init__(self, run_dir: str | Path, holder: Holder, fallback: bool = False):
        hint = (f"; if that process is gone, delete {str(Path(run_dir) / LOCK_FILE)!r}"
                if fallback and not holder.here else "")
        super().__init__(f"run directory {str(run_dir)!r} is in use by {holder.describe()}: "
                         f"one process trains a run at a time; wait for it to end or stop it"
                         f"{hint}")
        self.run_dir = Path(run_dir)
        self.holder = holder


def _parse(text: str) -> Holder | None:
    try:
        data = json.loads(text)
        return Holder(str(data["host"]), int(data["pid"]), str(data.get("since", "")))
    except (ValueError, KeyError, TypeError):
        return None


def _read(fd: int) -> str:
    try:
        return os.pread(fd, 4096, 0).decode(errors="replace").strip()
    except OSError:
        return ""


def _key(run_dir: Path) -> str:
    return os.path.realpath(run_dir)


def _try_flock(fd: int) -> bool | None:
    """``True``: locked; ``False``: another process holds it; ``None``: no flock here."""
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    except OSError as exc:
        if exc.errno in _NO_FLOCK:
            return None
        raise
    return True


def holder_of(run_dir: str | Path) -> Holder | None:
    """The live process that holds ``run_dir``'s lock, ``None`` when it is free (or held by
    this process). Creates nothing."""
    path = Path(run_dir) / LOCK_FILE
    if _key(Path(run_dir)) in _HELD:
        return None
    try:
        try:
            fd = os.open(path, os.O_RDWR)
        except PermissionError:   # a run of another user: reading is enough
            fd = os.open(path, os.O_RDONLY)
    except OSError:
        return None   # none, or unreadable: acquire() says why it cannot take it
    try:
        got = _try_flock(fd)
        if got:
            fcntl.flock(fd, fcntl.LOCK_UN)
            return None
        text = _read(fd)
        if got is None:   # no flock on this filesystem: the content decides
            holder = _parse(text)
            return holder if holder is not None and holder.alive() else None
        for _ in range(20):   # the holder writes its name right after it locks
            if text:
                break
            time.sleep(0.01)
            text = _read(fd)
        return _parse(text) or Holder("", 0)
    finally:
        os.close(fd)


def check_free(run_dir: str | Path) -> None:
    """:raises RunLockedError: another live process holds ``run_dir``'s lock"""
    holder = holder_of(run_dir)
    if holder is not None:
        raise RunLockedError(run_dir, holder)


def _notice(message: str) -> None:
    print(f"gsrl: {message}", file=sys.stderr, flush=True)


class RunLock:
    """A held lock (:func:`acquire`); :meth:`release` once, or use it as a context manager."""

    def __init__(self, run_dir: Path, fd: int | None):
        self.run_dir = run_dir
        self._fd = fd
        self._count = 1

    def release(self) -> None:
        """Give the lock up (the last of this process's nested holds empties the file)."""
        self._count -= 1
        if self._count > 0 or self._fd is None:
            return
        _HELD.pop(_key(self.run_dir), None)
        fd, self._fd = self._fd, None
        try:
            os.ftruncate(fd, 0)
        except OSError:
            pass
        finally:
            os.close(fd)   # closing releases the flock

    def __enter__(self) -> RunLock:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.release()


def acquire(run_dir: str | Path, notice: Any = _notice) -> RunLock:
    """Lock ``run_dir`` (created if missing) for this process.

    :param notice: called with one line when a lock left by a dead process is taken over
    :raises RunLockedError: another live process holds it
    """
    run = Path(run_dir)
    held = _HELD.get(_key(run))
    if held is not None:
        held._count += 1
        return held
    try:
        run.mkdir(parents=True, exist_ok=True)
        fd = os.open(run / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise ConfigError(f"cannot take the lock of run directory {str(run)!r} "
                          f"({str(run / LOCK_FILE)!r}): {exc.strerror or exc}") from None
    try:
        got = _try_flock(fd)
        left = _parse(_read(fd))
        if got is False:
            raise RunLockedError(run, holder_of(run) or left or Holder("", 0))
        if got is None and left is not None and left.alive() and \
                (left.pid != os.getpid() or not left.here):
            raise RunLockedError(run, left, fallback=True)
        me = {"host": socket.gethostname(), "pid": os.getpid(),
              "since": time.strftime("%Y-%m-%d %H:%M:%S"), "command": " ".join(sys.argv)[:300]}
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps(me) + "\n").encode(), 0)
        os.fsync(fd)
    except BaseException:
        os.close(fd)
        raise
    if left is not None and notice is not None:
        why = "that process is gone" if left.here and not left.alive() else \
            "no process holds it any more"
        notice(f"taking over the lock of {str(run)!r} left by {left.describe()} ({why})")
    lock = RunLock(run, fd)
    _HELD[_key(run)] = lock
    return lock


class RunLockSlot:
    """A lock taken when :meth:`acquire` is first called and released when the ``with`` block
    ends (however it ends): :func:`gsrl.train.train` takes its run's lock once the run is known
    to be good, just before it writes."""

    def __init__(self, run_dir: str | Path):
        self.run_dir = Path(run_dir)
        self.lock: RunLock | None = None

    def acquire(self) -> None:
        if self.lock is None:
            self.lock = acquire(self.run_dir)

    def __enter__(self) -> RunLockSlot:
        return self

    def __exit__(self, *exc: Any) -> None:
        if self.lock is not None:
            self.lock.release()
            self.lock = None
