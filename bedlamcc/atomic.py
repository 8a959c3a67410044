"""Atomic file writes: a temporary name beside the target, fsync, then a rename; and the
sweeping of temporaries that killed processes left behind.

A crash (or SIGKILL) mid-write never leaves a truncated file under the real name; at worst a
``.NAME.tmp-HOST-PID`` file of the dead process remains beside it (shards in progress:
``.NAME.partial-HOST-PID``), which ``sweep_stale`` removes on the next run. The owner tag
``HOST-PID`` names the machine, so a run never removes the files of a live process on another
machine writing into the same shared folder.
"""
from __future__ import annotations

import json
import os
import re
import socket
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import BinaryIO, Iterator

HOST = re.sub(r"[^A-Za-z0-9_.-]", "_", socket.gethostname()) or "host"
_OWNED = re.compile(r"^\..+\.(tmp|partial)-(?P<host>.+)-(?P<pid>[0-9]+)$")
_LEGACY = re.compile(r"^\..+\.(tmp(?P<pid>[0-9]+)|partial)$")  # names of older versions


def owner_tag() -> str:
    """``HOST-PID`` of this process: what temporary names carry."""
    return f"{HOST}-{os.getpid()}"


def temp_path(path: str | Path, kind: str = "tmp") -> Path:
    """The hidden temporary name of ``path`` for this process (``kind``: tmp or partial)."""
    path = Path(path)
    return path.with_name(f".{path.name}.{kind}-{owner_tag()}")


def pid_alive(pid: int) -> bool:
    """Whether process ``pid`` exists on this machine and is not a zombie (dead, not yet reaped:
    e.g. a Ray worker orphaned by its lost node, until an init that reaps slowly, or never,
    collects it)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass  # it exists, owned by someone else
    return not _is_zombie(pid)


def proc_stat(pid: int) -> list[str] | None:
    """The fields of ``/proc/PID/stat`` after the command name (field 3, the state, first), or
    None where there is no /proc (macOS) or the process is gone."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()
    except OSError:
        return None


def _is_zombie(pid: int) -> bool:
    fields = proc_stat(pid)
    return fields is not None and fields[:1] == ["Z"]


def owner_is_dead(host: str, pid: int) -> bool:
    """Whether the process ``pid`` of machine ``host`` is known to be gone (only this machine's
    processes can be checked; another machine's count as alive)."""
    return host == HOST and not pid_alive(pid)


def is_stale(name: str) -> bool:
    """Whether a file named ``name`` is a temporary of a dead process (or of an older version:
    ``.NAME.tmpPID`` of a dead pid, ``.NAME.partial``)."""
    match = _OWNED.match(name)
    if match:
        return owner_is_dead(match["host"], int(match["pid"]))
    legacy = _LEGACY.match(name)
    if legacy:
        return legacy["pid"] is None or not pid_alive(int(legacy["pid"]))
    return False


def sweep_stale(folder: str | Path) -> list[Path]:
    """Remove the stale temporaries (``is_stale``) directly inside ``folder``; returns them."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    removed = [p for p in folder.iterdir() if p.name.startswith(".") and is_stale(p.name) and p.is_file()]
    for path in removed:
        path.unlink(missing_ok=True)
    return removed


@contextmanager
def atomic_open(path: str | Path) -> Iterator[BinaryIO]:
    """A binary handle whose content replaces ``path`` when the block ends without error."""
    path = Path(path)
    tmp = temp_path(path)
    try:
        with open(tmp, "wb") as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    finally:
        with suppress(OSError):  # best effort: a read-only folder must not hide the first error
            tmp.unlink(missing_ok=True)


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_open(path) as handle:
        handle.write(data)


def write_if_changed(path: str | Path, data: bytes) -> bool:
    """Write ``data`` to ``path`` atomically unless the file already holds exactly it (a re-run
    on a complete dataset writes nothing); returns whether it wrote."""
    path = Path(path)
    try:
        if path.stat().st_size == len(data) and path.read_bytes() == data:
            return False
    except OSError:
        pass
    atomic_write_bytes(path, data)
    return True


def atomic_write_json(path: str | Path, data: dict) -> None:
    """Write ``data`` as indented, key-sorted JSON atomically (nothing when the file holds it)."""
    write_if_changed(path, (json.dumps(data, indent=1, sort_keys=True) + "\n").encode())
