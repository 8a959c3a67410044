"""The small default checkpoints shipped with the package, used when ``blade predict`` or
``Predictor`` are given none: ``tz.pt`` (F^Tz) and ``pose.pt`` (the image F^pose), always;
``lifter.pt`` (F^pose on 2D joints), ``tzjoints.pt`` (Tz from the joints' layout) and
``keypoints.pt`` (the heatmap network), where shipped.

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


DEFAULT = "default"
"""What an optional model argument says to take the shipped file (``none`` or None: no model)."""


def optional_checkpoint(value: str | Path | None, task: str) -> Path | None:
    """``value`` as a path; ``"default"`` the shipped ``task.pt`` (None when not shipped);
    None or ``"none"`` no model."""
    if value is None or str(value) == "none":
        return None
    if str(value) == DEFAULT:
        path = DEFAULT_DIR / f"{task}.pt"
        return path if path.is_file() else None
    return Path(value)
