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

__all__ = ["RunStorage", "open_storage", "run_job_stored"]

CHECKPOINTS = "checkpoints"
MANIFEST = "manifest.json"
SUMMARY = "summary.json"
SPEC = "spec.json"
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


def _local_files(local: Path) -> dict[str, Path]:
    """Relative POSIX path -> file, for every file of a local run directory (``.tmp``
    checkpoint directories, which a crash may leave, excluded)."""
    out = {}
    for path in sorted(local.rglob("*")):
        rel = path.relative_to(local).as_posix()
        if path.is_file() and not (rel.startswith(f"{CHECKPOINTS}/")
                                   and _checkpoint_of(rel) is None):
            out[rel] = path
    return out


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

    # ------------------------------------------------------------------ writing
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

    def push(self, name: str, local: Path) -> None:
        """Mirror the local run directory ``local`` into storage (the module's sync rules)."""
        local = Path(local)
        mine = _local_files(local)
        theirs = self.files(name)
        checkpoints = self.complete_checkpoints(set(mine))
        for rel, path in mine.items():   # 1. logs and the other small files
            if _checkpoint_of(rel) is None and rel != SUMMARY:
                self._upload(path, self.run_path(name, rel), atomic=True)
        for ckpt in checkpoints:         # 2. new checkpoints, manifest last
            manifest = (local / ckpt / MANIFEST).read_text()
            if f"{ckpt}/{MANIFEST}" in theirs:
                if self.read_text(name, f"{ckpt}/{MANIFEST}") == manifest:
                    continue
                self.fs.delete_file(self.run_path(name, f"{ckpt}/{MANIFEST}"))
            inside = [rel for rel in mine if rel.startswith(f"{ckpt}/")]
            for rel in sorted(inside, key=lambda r: r.endswith(f"/{MANIFEST}")):
                # the big files as they come (never read without a manifest), the manifest
                # whole: once it is there, the checkpoint is complete
                self._upload(mine[rel], self.run_path(name, rel),
                             atomic=rel.endswith(f"/{MANIFEST}"))
        stale_dirs = {c for rel in theirs if (c := _checkpoint_of(rel)) is not None} \
            - {_checkpoint_of(rel) for rel in mine}
        for ckpt in sorted(stale_dirs):  # 3. what the node no longer has
            self.fs.delete_dir(self.run_path(name, ckpt))
        for rel in theirs:
            if rel not in mine and rel != SPEC and _checkpoint_of(rel) not in stale_dirs:
                self.fs.delete_file(self.run_path(name, rel))
        if SUMMARY in mine:              # 4. the run is finished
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
            if rel.startswith(f"{CHECKPOINTS}/") and ckpt not in complete:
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
def node_run_dir(uri: str, name: str) -> Path:
    """Where a task keeps its run on its node: fixed per (storage, run), so a retry on the
    same node replaces what a killed attempt left instead of piling up temporary dirs."""
    key = hashlib.sha1(uri.encode()).hexdigest()[:12]
    return Path(tempfile.gettempdir()) / "gsrl-ray" / key / name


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
    local = node_run_dir(uri, job.name)
    shutil.rmtree(local, ignore_errors=True)
    local.mkdir(parents=True)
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
            log.write(f"gsrl: task on {socket.gethostname()}, pid {os.getpid()}; {where}\n")

        def sync(_checkpoint: Path) -> None:
            try:
                store.push(job.name, local)
            except Exception as exc:  # storage hiccup: keep training, the next push retries
                print(f"gsrl: warning: could not copy the run to {uri}: {_first_line(exc)}",
                      flush=True)

        outcome = run_job(replace(job, run_dir=str(local), resume=bool(complete)),
                          on_checkpoint=sync)
        if outcome.signal is not None:
            # SIGTERM/SIGINT (a node being drained, Ray stopping the worker): train wrote a
            # checkpoint at the episode's end and stopped. Storage keeps the run resumable
            # (no error.txt), then the signal does what it would have done without train's
            # handler: Ray's own ends the worker, so Ray retries the task, which resumes
            (local / "error.txt").unlink(missing_ok=True)
            store.push(job.name, local)
            os.kill(os.getpid(), outcome.signal)
            return outcome
        store.push(job.name, local)
        return outcome
    finally:
        shutil.rmtree(local, ignore_errors=True)
