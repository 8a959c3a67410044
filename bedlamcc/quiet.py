"""Silencing what compiled libraries print on a file descriptor (Blender on fd 1, MediaPipe's
C++ logging on fd 2): Python's ``redirect_stdout`` cannot reach writes made below Python."""
from __future__ import annotations

import contextlib
import os
from typing import Iterator


@contextlib.contextmanager
def silenced(fd: int) -> Iterator[None]:
    """Send everything written to file descriptor ``fd`` inside the block to /dev/null."""
    saved = os.dup(fd)
    with open(os.devnull, "wb") as devnull:
        os.dup2(devnull.fileno(), fd)
        try:
            yield
        finally:
            os.dup2(saved, fd)
            os.close(saved)
