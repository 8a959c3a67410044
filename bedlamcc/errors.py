"""The project's domain errors: bad input phrased for the user, one line each.

Every error a user can cause with a file, a key or a value derives from ``BedlamError``; both
CLIs (``bedlamcc`` and ``blade``) catch exactly this base and print its message as one line
with exit code 2. Anything else is a bug and keeps its traceback. The classes also derive from
the built-in exception their callers caught before (``ValueError``, ``FileNotFoundError``) so
that library code written against those keeps working.
"""
from __future__ import annotations


class BedlamError(Exception):
    """Base of every user-facing error (message: the file or key, the problem, the fix)."""

    exit_code = 2  # what the command lines exit with


class Interrupted(BedlamError):
    """The user stopped a run (Ctrl-C); the message says what was kept and how to resume."""

    exit_code = 130  # the shell's code for a SIGINT


class ConfigError(BedlamError, ValueError):
    """A configuration problem, phrased for the user (key, value, what is allowed)."""


class ShardError(BedlamError, ValueError):
    """A shard or sample that cannot be read (names the shard, the member and the problem)."""


class LabelError(BedlamError, ValueError):
    """A label file that does not match the schema (names the field and the problem)."""


class ModelFileError(BedlamError, ValueError):
    """A body-model file that is not one (names the path and what is wrong)."""


class ModelFileNotFoundError(BedlamError, FileNotFoundError):
    """No body-model file where the config says (names the path and where to get one)."""


class MotionFileError(BedlamError, ValueError):
    """A motion file in no known format (names the file and the keys found)."""


class CheckpointError(BedlamError, ValueError):
    """A checkpoint that cannot be used (names the file and why: unreadable, not ours, other task)."""


class DatasetError(BedlamError, ValueError):
    """A dataset folder that cannot serve the request (no such split, no samples, no manifest)."""


class OutputError(BedlamError, OSError):
    """An output that cannot be written (names the folder, the reason: no space, read-only, and
    what was kept)."""


class RenderError(BedlamError, RuntimeError):
    """A render setting this machine cannot honour (e.g. ``render.device: gpu`` without a GPU)."""
