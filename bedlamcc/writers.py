"""One writer per shard of a dataset folder: a ``generate`` run registers itself, with its shard
range and config, in ``OUT/.writers/HOST-PID.json`` before it touches the folder.

A second run on the same ``--out`` whose shards overlap a live writer's, or that asks for
another config, is refused with one line naming the holder (host, pid, shards, start time) and
what to do. Runs on disjoint shard ranges of the same config (``--slice``, ``--shard-range``, e
.g. a SLURM array) write side by side as before; Ray workers write under their driver's entry.
The entry of a process that no longer exists on this machine (a SIGKILL, a lost job) is stale
and taken over; a process of another machine cannot be checked, so its entry names the file to
delete once that run is known to be gone. Registration itself is serialised by ``flock`` on
``OUT/.writers/.guard`` (two runs started at the same instant cannot both pass).
"""
from __future__ import annotations

import errno
import fcntl
import json
import os
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

from bedlamcc.atomic import HOST, atomic_write_json, owner_is_dead, proc_stat
from bedlamcc.errors import BedlamError

FOLDER = ".writers"


def _pid_namespace() -> str | None:
    try:
        return os.readlink("/proc/self/ns/pid")
    except OSError:
        return None


PID_NAMESPACE = _pid_namespace()
"""This process's pid namespace (Linux), recorded so that containers sharing a host name do not
take each other's live entries for dead ones."""


class WriterLockError(BedlamError, RuntimeError):
    """Another live run writes the same shards of this folder (names it and what to do)."""


@dataclass(frozen=True)
class Writer:
    """A run registered as a writer: where it runs, its shards [first, stop), its config."""

    host: str
    pid: int
    shards: tuple[int, int]
    config_sha256: str
    started: str
    process_start: int | None = None  # the pid's start time (clock ticks), None if unknown
    pid_ns: str | None = None  # the pid namespace it runs in (containers share host names)

    def overlaps(self, shards: tuple[int, int]) -> bool:
        return self.shards[0] < shards[1] and shards[0] < self.shards[1]

    def is_gone(self) -> bool:
        """Whether the process is known to have ended (a reused pid counts as ended); a process
        of another pid namespace (another container of this host) cannot be checked."""
        if self.pid_ns is not None and self.pid_ns != PID_NAMESPACE:
            return False
        if owner_is_dead(self.host, self.pid):
            return True
        return (self.host == HOST and self.process_start is not None
                and process_start_ticks(self.pid) not in (None, self.process_start))

    def describe(self) -> str:
        return (f"pid {self.pid} on {self.host} (shards {self.shards[0]}:{self.shards[1]}, "
                f"started {self.started})")


def process_start_ticks(pid: int) -> int | None:
    """When process ``pid`` started, in clock ticks since boot (Linux, field 22), else None."""
    fields = proc_stat(pid)
    return int(fields[19]) if fields else None


def read_writer(path: Path) -> Writer | None:
    """The entry in ``path``, or None when it is unreadable (a half-written entry of a killed
    run: entries are written atomically, so only a foreign file can be one)."""
    try:
        data = json.loads(path.read_text())
        return Writer(str(data["host"]), int(data["pid"]), tuple(data["shards"]), str(data["config_sha256"]),
                      str(data["started"]), data.get("process_start"), data.get("pid_ns"))
    except (OSError, ValueError, KeyError, TypeError):
        return None


def conflict(other: Writer, shards: tuple[int, int], config_sha256: str, path: Path) -> str | None:
    """Why ``other`` stops a run of ``shards`` and ``config_sha256``, or None when they coexist."""
    if other.config_sha256 != config_sha256:
        problem = "with another config"
    elif other.overlaps(shards):
        problem = "the same shards"
    else:
        return None
    advice = ("wait for it to end or stop it, or use another --out" if other.host == HOST else
              f"wait for it to end; if that run is gone, delete {path}")
    return f"{path.parent.parent} is being written, {problem}, by {other.describe()}; {advice}"


@contextmanager
def registered_writer(out_dir: Path, shards: tuple[int, int], config_sha256: str) -> Iterator[Path]:
    """Register this process as the writer of ``shards`` of ``out_dir`` for the block
    (WriterLockError when a live run conflicts; stale entries are removed). OSError when the
    folder cannot be written (the caller decides what a read-only folder means)."""
    folder = Path(out_dir) / FOLDER
    folder.mkdir(exist_ok=True)
    mine = folder / f"{HOST}-{os.getpid()}.json"
    with open(folder / ".guard", "a") as guard:
        locked = lock(guard)
        try:
            check_writers(folder, mine, shards, config_sha256)
            atomic_write_json(mine, {"host": HOST, "pid": os.getpid(), "shards": list(shards),
                                     "config_sha256": config_sha256, "started": time.strftime("%Y-%m-%d %H:%M:%S"),
                                     "process_start": process_start_ticks(os.getpid()), "pid_ns": PID_NAMESPACE})
        finally:
            if locked:
                fcntl.flock(guard, fcntl.LOCK_UN)
    try:
        yield mine
    finally:
        mine.unlink(missing_ok=True)


NO_LOCKS = (errno.ENOLCK, errno.ENOSYS, errno.EOPNOTSUPP)
"""flock's errors on file systems without locks (NFS with nolock, Lustre without -o flock)."""


def lock(guard) -> bool:
    """flock ``guard`` exclusively; False (registration unguarded, entries still checked) where
    the file system has no locks."""
    try:
        fcntl.flock(guard, fcntl.LOCK_EX)
    except OSError as error:
        if error.errno not in NO_LOCKS:
            raise
        return False
    return True


def check_writers(folder: Path, mine: Path, shards: tuple[int, int], config_sha256: str) -> None:
    """Remove the stale entries of ``folder``; WriterLockError for the first live conflict."""
    for path in sorted(folder.glob("*.json")):
        if path == mine:
            continue
        other = read_writer(path)
        if other is None or other.is_gone():
            path.unlink(missing_ok=True)  # a dead run's entry: taken over
            continue
        reason = conflict(other, shards, config_sha256, path)
        if reason:
            raise WriterLockError(reason)
