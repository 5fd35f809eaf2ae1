"""Run directories in a storage location every node can reach (``gsrl compare --backend ray
--storage PATH_OR_URI``), so a Ray task lost with its node resumes from its newest checkpoint.

**Where.** Any filesystem :mod:`pyarrow.fs` opens with ``pyarrow.fs.FileSystem.from_uri`` (what
Ray Train's and Tune's ``storage_path`` take): a path every node mounts at the same place (NFS,
a cluster filesystem; a relative path is made absolute on the driver), ``file:///...``,
``s3://bucket/prefix``, ``gs://bucket/prefix``, ``hdfs://...``, ``abfs://...``. Credentials
come from the usual places of each filesystem (environment, instance metadata).
:func:`open_storage` checks on the driver that the location can be written, read and deleted,
before any run starts.

**Layout.** One directory per run, ``STORAGE/<run name>/``, holding the files of its run
directory (:mod:`gsrl.train`: ``config.yaml``, ``progress.csv``, ``train.log``, TensorBoard
events, ``evaluations.npz``, ``maps/``, ``checkpoints/step_N/``, at the end ``model.zip`` and
``summary.json``) and the sweep's ``spec.json``. Use one storage location per sweep, as one
``--out``: run names repeat between sweeps.

**Sync rules** (every state a reader can see is usable):

- *push* (a task, after each checkpoint and at the end) mirrors the node's run directory:
  first the logs and other files, each written under a ``.part`` name and moved into place
  (a rename on a filesystem, whole objects on an object store); then the checkpoints storage
  does not hold yet, each with its ``manifest.json`` last, so a checkpoint whose upload was cut
  off has no manifest and is never pulled, and the ``progress.csv`` rows a checkpoint counts
  are already there; then it deletes what the node no longer has (checkpoints older than
  ``checkpoint_keep``); ``summary.json`` last, which marks the run finished.
- *pull* (a task, on start or retry) copies the run's files and its complete checkpoints to the
  node; :func:`gsrl.train.train` resumes from the newest one that verifies against its
  manifest's SHA-256s, as after a crash of a local run.
- *collect* (the driver, as each run ends) copies everything but ``checkpoints/`` into
  ``OUT/runs/<run>/``, so ``gsrl plot OUT``, ``gsrl eval`` and the summary read it as usual;
  the checkpoints stay in storage.

**Attempts.** Ray may retry a task whose first attempt is still alive (its node was cut off,
not dead), and two sweeps may share a storage location. Each attempt therefore claims the run
first (:meth:`RunStorage.claim`): ``attempt.json`` gets the next attempt number, the host and
the pid. Every push checks it (at the start, before each checkpoint's manifest, before it
deletes anything and before ``summary.json``) and the manifests it uploads carry its attempt
number: an attempt that finds a later one in storage stops (:class:`SupersededError`) instead
of overwriting the later attempt's uploads, and a manifest from a later attempt is never
replaced. On its node, each attempt trains in its own directory (:func:`node_run_dir`).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import socket
import tempfile
import uuid
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from gsrl.config import ConfigError
from gsrl.experiments.runner import RunJob, RunOutcome, init_worker, run_job
from gsrl.run_lock import LOCK_FILE, acquire, holder_of

__all__ = ["RunStorage", "SupersededError", "open_storage", "run_job_stored"]

CHECKPOINTS = "checkpoints"
MANIFEST = "manifest.json"
SUMMARY = "summary.json"
SPEC = "spec.json"
ATTEMPT = "attempt.json"
"""which attempt of the run owns its storage directory (never copied to a node or the driver)"""
PART = ".part"
"""suffix of a file being uploaded (moved to its name when complete; never read)"""
_CHUNK = 1 << 20


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _checkpoint_of(rel: str) -> str | None:
    """``checkpoints/step_N`` for a path inside a checkpoint directory, else ``None``."""
    parts = rel.split("/")
    if len(parts) >= 3 and parts[0] == CHECKPOINTS and parts[1].startswith("step_") \
            and not parts[1].endswith(".tmp"):
        return f"{parts[0]}/{parts[1]}"
    return None


class SupersededError(RuntimeError):
    """A later attempt of the run has claimed its storage directory: this one must stop."""


def _local_files(local: Path) -> dict[str, Path]:
    """Relative POSIX path -> file, for every file of a local run directory (``.tmp``
    directories, which a crash or a failed write may leave, and the lock file excluded)."""
    out = {}
    for path in sorted(local.rglob("*")):
        rel = path.relative_to(local).as_posix()
        if not path.is_file() or rel in (LOCK_FILE, ATTEMPT) or \
                any(part.endswith(".tmp") for part in rel.split("/")[:-1]):
            continue
        if not (rel.startswith(f"{CHECKPOINTS}/") and _checkpoint_of(rel) is None):
            out[rel] = path
    return out


def _attempt_in(manifest: str | None) -> int:
    """The attempt number a stored manifest carries (0: none, e.g. an older gsrl's)."""
    try:
        return int(json.loads(manifest or "{}").get("attempt", 0))
    except (ValueError, TypeError, AttributeError):
        return 0


@dataclass
class RunStorage:
    """A storage location opened with :func:`open_storage`.

    :param uri: the location as tasks receive it (absolute for a plain path)
    :param fs: its :class:`pyarrow.fs.FileSystem`
    :param root: the location's path inside ``fs``
    """

    uri: str
    fs: Any
    root: str

    # ------------------------------------------------------------------ reading
    def run_path(self, name: str, rel: str = "") -> str:
        """The storage path of run ``name`` (or of ``rel`` inside it)."""
        base = f"{self.root.rstrip('/')}/{name}"
        return f"{base}/{rel}" if rel else base

    def index(self) -> dict[str, dict[str, int]]:
        """Every run directory in storage: run name -> {relative path: size} (one listing)."""
        import pyarrow.fs as pafs

        root = self.root.rstrip("/")
        out: dict[str, dict[str, int]] = {}
        selector = pafs.FileSelector(root, recursive=True, allow_not_found=True)
        for info in self.fs.get_file_info(selector):
            if info.type != pafs.FileType.File or info.path.endswith(PART):
                continue
            name, _, rel = info.path[len(root) + 1:].partition("/")
            if rel:
                out.setdefault(name, {})[rel] = int(info.size or 0)
        return out

    def files(self, name: str) -> dict[str, int]:
        """Relative path -> size of every file of run ``name`` in storage."""
        import pyarrow.fs as pafs

        base = self.run_path(name)
        selector = pafs.FileSelector(base, recursive=True, allow_not_found=True)
        return {info.path[len(base) + 1:]: int(info.size or 0)
                for info in self.fs.get_file_info(selector)
                if info.type == pafs.FileType.File and not info.path.endswith(PART)}

    @staticmethod
    def complete_checkpoints(files: dict[str, int] | set[str]) -> list[str]:
        """The checkpoint directories (``checkpoints/step_N``) whose manifest is there,
        oldest first."""
        return sorted({c for rel in files if (c := _checkpoint_of(rel)) is not None
                       and rel == f"{c}/{MANIFEST}"})

    @classmethod
    def status(cls, files: dict[str, int]) -> str:
        """``finished`` (``summary.json``), ``failed`` (``error.txt``), ``unfinished`` (a
        complete checkpoint) or ``empty``, from :meth:`files` of one run."""
        if SUMMARY in files:
            return "finished"
        if "error.txt" in files:
            return "failed"
        return "unfinished" if cls.complete_checkpoints(files) else "empty"

    def read_text(self, name: str, rel: str) -> str | None:
        """A small file of run ``name``; ``None`` when it is not there."""
        try:
            with self.fs.open_input_stream(self.run_path(name, rel), compression=None) as f:
                return bytes(f.read()).decode()
        except FileNotFoundError:
            return None

    def recorded_config(self, name: str) -> dict[str, Any] | None:
        """The configuration in run ``name``'s ``spec.json`` in storage, if any."""
        text = self.read_text(name, SPEC)
        if text is None:
            return None
        try:
            return json.loads(text).get("config") or None
        except (json.JSONDecodeError, AttributeError):
            return None

    def attempt_record(self, name: str) -> dict[str, Any]:
        """Run ``name``'s ``attempt.json``: ``{"attempt": n, "host": ..., "pid": ...}``
        (``{"attempt": 0}`` when no attempt has claimed it)."""
        text = self.read_text(name, ATTEMPT)
        try:
            record = json.loads(text) if text else {}
            record["attempt"] = int(record.get("attempt", 0))
        except (ValueError, TypeError, AttributeError):
            record = {"attempt": 0}
        return dict(record)

    def check_attempt(self, name: str, attempt: int | None) -> None:
        """:raises SupersededError: a later attempt than ``attempt`` claimed run ``name``"""
        if attempt is None:
            return
        record = self.attempt_record(name)
        if record["attempt"] > attempt:
            raise SupersededError(
                f"attempt {attempt} of {name} stops: attempt {record['attempt']} (pid "
                f"{record.get('pid', '?')} on host {record.get('host', '?')}) has taken the run "
                f"over in {self.uri}; not overwriting its files")

    # ------------------------------------------------------------------ writing
    def claim(self, name: str) -> int:
        """Make this process the newest attempt of run ``name`` (see the module docstring).

        :return: its attempt number (1 for the first)
        """
        for _ in range(10):
            attempt = self.attempt_record(name)["attempt"] + 1
            token = uuid.uuid4().hex
            self.write_text(name, ATTEMPT, json.dumps(
                {"attempt": attempt, "host": socket.gethostname(), "pid": os.getpid(),
                 "token": token}))
            if self.attempt_record(name).get("token") == token:   # not claimed beside us
                return attempt
        raise SupersededError(f"could not claim {name} in {self.uri}: other attempts keep "
                              "claiming it")

    def _upload(self, source: Path, target: str, atomic: bool) -> None:
        parent = target.rpartition("/")[0]
        if parent:
            self.fs.create_dir(parent, recursive=True)
        dest = target + PART if atomic else target
        with source.open("rb") as src, \
                self.fs.open_output_stream(dest, compression=None) as out:
            shutil.copyfileobj(src, out, _CHUNK)
        if atomic:
            self.fs.move(dest, target)

    def write_text(self, name: str, rel: str, text: str) -> None:
        """Write one small file of run ``name`` (whole or not at all)."""
        target = self.run_path(name, rel)
        self.fs.create_dir(target.rpartition("/")[0], recursive=True)
        with self.fs.open_output_stream(target + PART, compression=None) as out:
            out.write(text.encode())
        self.fs.move(target + PART, target)

    def remove(self, name: str) -> None:
        """Delete run ``name`` from storage (nothing if it is not there)."""
        import pyarrow.fs as pafs

        path = self.run_path(name)
        if self.fs.get_file_info(path).type != pafs.FileType.NotFound:
            self.fs.delete_dir(path)

    def push(self, name: str, local: Path, attempt: int | None = None) -> None:
        """Mirror the local run directory ``local`` into storage (the module's sync rules).

        :param attempt: this task's attempt (:meth:`claim`); ``None``: no attempt checks
        :raises SupersededError: a later attempt claimed the run (nothing more is written)
        """
        local = Path(local)
        self.check_attempt(name, attempt)
        mine = _local_files(local)
        theirs = self.files(name)
        checkpoints = self.complete_checkpoints(set(mine))
        for rel, path in mine.items():   # 1. logs and the other small files
            if _checkpoint_of(rel) is None and rel != SUMMARY:
                self._upload(path, self.run_path(name, rel), atomic=True)
        for ckpt in checkpoints:         # 2. new checkpoints, manifest last
            manifest = (local / ckpt / MANIFEST).read_text()
            if attempt is not None:
                manifest = json.dumps({**json.loads(manifest), "attempt": attempt}, indent=2)
            if f"{ckpt}/{MANIFEST}" in theirs:
                stored = self.read_text(name, f"{ckpt}/{MANIFEST}")
                if _same_manifest(stored, manifest):
                    continue
                if attempt is not None and _attempt_in(stored) > attempt:
                    raise SupersededError(f"attempt {attempt} of {name} stops: {ckpt} in "
                                          f"{self.uri} is from attempt {_attempt_in(stored)}")
                self.fs.delete_file(self.run_path(name, f"{ckpt}/{MANIFEST}"))
            inside = [rel for rel in mine if rel.startswith(f"{ckpt}/")]
            for rel in sorted(inside, key=lambda r: r.endswith(f"/{MANIFEST}")):
                # the big files as they come (never read without a manifest), the manifest
                # whole: once it is there, the checkpoint is complete
                if rel.endswith(f"/{MANIFEST}"):
                    self.check_attempt(name, attempt)
                    self.write_text(name, rel, manifest)
                else:
                    self._upload(mine[rel], self.run_path(name, rel), atomic=False)
        self.check_attempt(name, attempt)
        stale_dirs = {c for rel in theirs if (c := _checkpoint_of(rel)) is not None} \
            - {_checkpoint_of(rel) for rel in mine}
        for ckpt in sorted(stale_dirs):  # 3. what the node no longer has
            self.fs.delete_dir(self.run_path(name, ckpt))
        for rel in theirs:
            if rel not in mine and rel not in (SPEC, ATTEMPT) and \
                    _checkpoint_of(rel) not in stale_dirs:
                self.fs.delete_file(self.run_path(name, rel))
        if SUMMARY in mine:              # 4. the run is finished
            self.check_attempt(name, attempt)
            self._upload(mine[SUMMARY], self.run_path(name, SUMMARY), atomic=True)

    def pull(self, name: str, local: Path, checkpoints: bool = True) -> list[str]:
        """Copy run ``name`` from storage into ``local`` (created; files there are replaced).

        :param checkpoints: also the complete checkpoints (incomplete ones never)
        :return: the checkpoint directories copied, oldest first
        """
        local = Path(local)
        files = self.files(name)
        complete = self.complete_checkpoints(files) if checkpoints else []
        for rel in sorted(files):
            ckpt = _checkpoint_of(rel)
            if rel in (ATTEMPT, LOCK_FILE) or \
                    (rel.startswith(f"{CHECKPOINTS}/") and ckpt not in complete):
                continue
            target = local / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            with self.fs.open_input_stream(self.run_path(name, rel), compression=None) as src, \
                    open(target, "wb") as out:
                shutil.copyfileobj(src, out, _CHUNK)
        return complete

    def collect(self, name: str, out_dir: Path) -> None:
        """The driver's copy of a run that ended: everything but its checkpoints."""
        self.pull(name, out_dir, checkpoints=False)


def _same_manifest(stored: str | None, mine: str) -> bool:
    """The same checkpoint (files and hashes), whichever attempt uploaded it."""
    try:
        a, b = json.loads(stored or "null"), json.loads(mine)
    except ValueError:
        return False
    if not isinstance(a, dict) or not isinstance(b, dict):
        return False
    a.pop("attempt", None)
    b.pop("attempt", None)
    return a == b


def open_storage(location: str, check: bool = True) -> RunStorage:
    """Open ``--storage PATH_OR_URI`` (see the module docstring).

    :param location: a path (made absolute) or a URI ``pyarrow.fs.FileSystem.from_uri`` takes
    :param check: write, read back and delete a probe file there
    :raises ConfigError: pyarrow missing, an unknown scheme, or a location that cannot be
        written (one line)
    """
    text = str(location).strip()
    if not text:
        raise ConfigError("--storage: give a path or a URI (e.g. /shared/gsrl or s3://bucket/gsrl)")
    try:
        import pyarrow.fs as pafs
    except ImportError:
        raise ConfigError("--storage needs pyarrow: pip install 'gsrl[ray]' (or pip install "
                          "pyarrow)") from None
    uri = text if "://" in text else str(Path(text).expanduser().resolve())
    if uri.startswith("mock://"):
        raise ConfigError(f"--storage {text!r}: pyarrow's mock filesystem lives in one process; "
                          "Ray's workers cannot reach it")
    try:
        fs, root = pafs.FileSystem.from_uri(uri)
    except Exception as exc:  # ArrowInvalid (unknown scheme), OSError (no such bucket, ...)
        raise ConfigError(f"--storage {text!r}: {_first_line(exc)} (give a path or a URI of a "
                          "filesystem pyarrow supports: file://, s3://, gs://, hdfs://, "
                          "abfs://)") from None
    store = RunStorage(uri, fs, root.rstrip("/") or "/")
    if check:
        probe = f"{store.root.rstrip('/')}/.gsrl-probe-{uuid.uuid4().hex}"
        try:
            fs.create_dir(store.root, recursive=True)
            with fs.open_output_stream(probe, compression=None) as out:
                out.write(b"gsrl")
            with fs.open_input_stream(probe, compression=None) as f:
                if bytes(f.read()) != b"gsrl":
                    raise OSError("a probe file read back differently")
            fs.delete_file(probe)
        except Exception as exc:
            raise ConfigError(f"--storage {text!r}: cannot write there: "
                              f"{_first_line(exc)}") from None
    return store


# ---------------------------------------------------------------------------- the Ray task
def node_run_dir(uri: str, name: str, attempt: int = 0) -> Path:
    """Where an attempt of a task keeps its run on its node: ``.../<run>/attempt_<n>``, fixed
    per (storage, run, attempt). A retry on the same node deletes what dead attempts left
    there (:func:`_clear_dead_attempts`) instead of piling up temporary dirs, and never the
    directory of an attempt that still runs."""
    key = hashlib.sha1(uri.encode()).hexdigest()[:12]
    return Path(tempfile.gettempdir()) / "gsrl-ray" / key / name / f"attempt_{attempt}"


def _clear_dead_attempts(local: Path) -> None:
    """Delete the sibling attempt directories of ``local`` that no live process holds."""
    for other in local.parent.iterdir() if local.parent.is_dir() else []:
        if other != local and other.is_dir() and holder_of(other) is None:
            shutil.rmtree(other, ignore_errors=True)


def _drop_final_checkpoints(local: Path, steps: int, complete: list[str]) -> list[str]:
    """A checkpoint at ``steps`` (written just before the end, by an attempt that died before
    its summary) cannot be resumed to the same budget: use the one before it, if any."""
    keep = list(complete)
    while len(keep) > 1 and int(keep[-1].rsplit("_", 1)[1]) >= steps:
        shutil.rmtree(local / keep.pop(), ignore_errors=True)
    return keep


def run_job_stored(job: RunJob, uri: str) -> RunOutcome:
    """One Ray task of a sweep with ``--storage``: pull the run from storage, train it on this
    node (resuming from its newest checkpoint there, if any), push it after each checkpoint
    and at the end. Never raises for a failing run (its ``error.txt`` is pushed too); an
    error of the storage itself raises (the task fails, the driver records it).

    :param job: the run (``job.run_dir`` is the driver's; the task trains in
        :func:`node_run_dir`)
    :param uri: the storage location (:attr:`RunStorage.uri`)
    """
    init_worker(int(job.config.get("threads", 1)))
    store = open_storage(uri, check=False)
    attempt = store.claim(job.name)   # from now on, earlier attempts' pushes are refused
    local = node_run_dir(uri, job.name, attempt)
    _clear_dead_attempts(local)
    shutil.rmtree(local, ignore_errors=True)
    lock = acquire(local)   # a later attempt on this node leaves this directory alone
    superseded: list[str] = []
    try:
        complete = store.pull(job.name, local)
        if (local / SUMMARY).is_file():   # an earlier attempt finished, then its node died
            summary = json.loads((local / SUMMARY).read_text())
            return RunOutcome(job.name, "finished", float(summary.get("wall_clock_seconds", 0)),
                              summary=summary)
        complete = _drop_final_checkpoints(local, int(job.config["steps"]), complete)
        where = (f"resuming from {complete[-1].rsplit('/', 1)[1]} in {uri}" if complete
                 else f"syncing to {uri}")
        with open(local / "train.log", "a") as log:
            log.write(f"gsrl: task on {socket.gethostname()}, pid {os.getpid()}; {where} "
                      f"(attempt {attempt})\n")

        def sync(_checkpoint: Path) -> None:
            try:
                store.push(job.name, local, attempt)
            except SupersededError as exc:   # stop training: the run belongs to a later one
                superseded.append(str(exc))
                raise
            except Exception as exc:  # storage hiccup: keep training, the next push retries
                print(f"gsrl: warning: could not copy the run to {uri}: {_first_line(exc)}",
                      flush=True)

        outcome = run_job(replace(job, run_dir=str(local), resume=bool(complete)),
                          on_checkpoint=sync)
        if superseded:
            return RunOutcome(job.name, "held", outcome.seconds, error=superseded[0])
        try:
            return _push_outcome(store, job, local, attempt, outcome)
        except SupersededError as exc:
            return RunOutcome(job.name, "held", outcome.seconds, error=str(exc))
    finally:
        lock.release()
        shutil.rmtree(local, ignore_errors=True)


def _push_outcome(store: RunStorage, job: RunJob, local: Path, attempt: int,
                  outcome: RunOutcome) -> RunOutcome:
    """The last push of an attempt that ran to its end (or was stopped by a signal).

    :raises SupersededError: a later attempt claimed the run meanwhile
    """
    if outcome.signal is not None:
        # SIGTERM/SIGINT (a node being drained, Ray stopping the worker): train wrote a
        # checkpoint at the episode's end and stopped. Storage keeps the run resumable
        # (no error.txt), then the signal does what it would have done without train's
        # handler: Ray's own ends the worker, so Ray retries the task, which resumes
        (local / "error.txt").unlink(missing_ok=True)
        store.push(job.name, local, attempt)
        os.kill(os.getpid(), outcome.signal)
        return outcome
    store.push(job.name, local, attempt)
    return outcome
