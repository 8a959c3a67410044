"""The small default checkpoints shipped with the package (``tz.pt``, ``pose.pt``), used when
``blade predict`` or ``Predictor`` get no ``--tz`` / ``--pose``.

They are demonstrations, trained on two CPU cores on our own synthetic renders with the
README's commands; ``PROVENANCE.md`` beside them records each one's command, config, dataset
seed, code version and test-split metrics. Replace them with your own checkpoints for accuracy.
"""
from __future__ import annotations

from pathlib import Path

from bedlamcc.errors import CheckpointError

DEFAULT_DIR = Path(__file__).resolve().parent


def default_checkpoint(task: str) -> Path:
    """The shipped checkpoint of ``task`` ("tz" or "pose"); CheckpointError when absent."""
    path = DEFAULT_DIR / f"{task}.pt"
    if not path.is_file():
        raise CheckpointError(f"no default {task} checkpoint shipped at {path}: pass --{task} "
                              f"CHECKPOINT (train one with `blade train-{task}`)")
    return path
