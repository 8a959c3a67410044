"""Scratch folders of a generate run's render workers, removed however the run ends.

Blender makes a ``blender_*`` folder in TMPDIR per process and the renderer its
``bedlamcc-render-*`` folder; a worker killed by the pool (``terminate``, Ctrl-C, an error)
never removes them. So the run makes one folder, ``TMPDIR/bedlamcc-run-HOST-PID``; each worker
points TMPDIR (and TMP, TEMP, ``tempfile.tempdir``) at its own ``worker-PID`` inside it before
importing bpy; the run removes the whole folder when it ends, and a run started later removes
those of runs whose process no longer exists (SIGKILL, power loss). A Ray worker, which no run
starts, makes such a folder of its own (:func:`enter_process_scratch`).
"""
from __future__ import annotations

import atexit
import os
import re
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from bedlamcc.atomic import owner_is_dead, owner_tag

PREFIX = "bedlamcc-run-"
_RUN = re.compile(rf"^{PREFIX}(?P<host>.+)-(?P<pid>[0-9]+)$")
TEMP_VARIABLES = ("TMPDIR", "TMP", "TEMP")


def sweep_dead_runs(base: Path | None = None) -> list[Path]:
    """Remove the scratch folders in ``base`` (default: the temp folder) of dead runs."""
    base = Path(base or tempfile.gettempdir())
    stale = [p for p in base.glob(f"{PREFIX}*")
             if (m := _RUN.match(p.name)) and owner_is_dead(m["host"], int(m["pid"]))]
    for path in stale:
        shutil.rmtree(path, ignore_errors=True)
    return stale


@contextmanager
def run_scratch() -> Iterator[Path]:
    """This run's scratch folder (created; removed with everything in it on exit)."""
    sweep_dead_runs()
    root = Path(tempfile.gettempdir()) / f"{PREFIX}{owner_tag()}"
    root.mkdir(exist_ok=True)
    try:
        yield root
    finally:
        shutil.rmtree(root, ignore_errors=True)


def enter_worker_scratch(root: str | Path) -> Path:
    """In a worker, before bpy is imported: make ``root/worker-PID`` this process's temp folder
    (removed again when the process exits normally; the run removes ``root`` in any case)."""
    return _own_temp_folder(Path(root) / f"worker-{os.getpid()}")


def enter_process_scratch() -> Path:
    """In a render process that no run started (a Ray worker), before bpy is imported: make
    ``TMPDIR/bedlamcc-run-HOST-PID`` this process's temp folder, once. It is removed when the
    process exits normally and, once the process is gone otherwise (Ray kills its idle workers
    at shutdown), by any later run's :func:`sweep_dead_runs`."""
    current = Path(tempfile.gettempdir())
    if _RUN.match(current.name):
        return current
    return _own_temp_folder(current / f"{PREFIX}{owner_tag()}")


def _own_temp_folder(folder: Path) -> Path:
    """``folder``, created, as this process's temp folder until it exits, which removes it."""
    folder.mkdir(parents=True, exist_ok=True)
    _point_temp_at(str(folder))
    atexit.register(shutil.rmtree, folder, True)
    return folder


def _point_temp_at(folder: str | None) -> None:
    """``folder`` as this process's temp folder (TMPDIR, TMP, TEMP, ``tempfile.tempdir``), which
    the processes it starts inherit."""
    os.environ.update(dict.fromkeys(TEMP_VARIABLES, folder))
    tempfile.tempdir = folder


# A multiprocessing child (a dataloader worker) passes tensors through a socket at
# TEMP/pymp-XXXXXXXX/listener-XXXXXXXX; an AF_UNIX path longer than this fails in the child and
# its parent waits forever.
_SOCKET_TAIL = len("/pymp-XXXXXXXX/listener-XXXXXXXX")
_SOCKET_PATH_MAX = 107


@contextmanager
def temp_folder(folder: Path) -> Iterator[None]:
    """``folder`` as the temp folder of the processes started in the block, forked or spawned
    (the dataloader's workers, whose multiprocessing ``pymp-*`` folders a SIGKILL would otherwise
    leave in TMPDIR); restored afterwards. Nothing changes where their sockets would not fit in
    ``folder`` (a deep TMPDIR, a long host name)."""
    if len(os.fsencode(folder)) + _SOCKET_TAIL > _SOCKET_PATH_MAX:
        yield
        return
    saved, saved_tempdir = {name: os.environ.get(name) for name in TEMP_VARIABLES}, tempfile.tempdir
    _point_temp_at(str(folder))
    try:
        yield
    finally:
        tempfile.tempdir = saved_tempdir
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value
