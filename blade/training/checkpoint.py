"""Training checkpoints: atomic writes, checked reads, discovery and pruning, RNG state, and
the trained model of a checkpoint (for evaluation and inference alike).

A run folder keeps ``checkpoints/step_{step:08d}.pt``; each file is written to a temporary name,
flushed to disk and renamed, so a crash never leaves a truncated checkpoint under a real name.
Files hold only tensors and plain Python values and are read with ``weights_only=True``.
Contents (format version 2, docs/CONTRACTS.md): ``format_version``, ``task`` ("tz", "pose"),
``step``, ``model``, ``optimizer``, ``scheduler``, ``config``, ``rng`` (one state per rank),
``world_size``. Version 1 files (no ``format_version`` / ``task``) are F^Tz checkpoints. Model
files written by ``blade export`` (:mod:`blade.export`: weights only, fp16 or int8 by
:mod:`blade.training.weights`, with
``provenance``) load the same way, widened to float32.
Anything unusable raises ``CheckpointError`` naming the file.
"""
from __future__ import annotations

import random
import re
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

from bedlamcc.atomic import atomic_open
from bedlamcc.errors import CheckpointError
from blade.training.weights import expand_weights

if TYPE_CHECKING:
    from torch import nn

    from blade.training.task import Task

CHECKPOINT_DIR = "checkpoints"
CHECKPOINT_NAME = re.compile(r"^step_(\d{8})\.pt$")
FORMAT_VERSION = 2
LEGACY_TASK = "tz"  # the task of version-1 checkpoints, written before tasks existed
REQUIRED_KEYS = ("step", "model", "config")


def checkpoint_path(run_dir: str | Path, step: int) -> Path:
    """Where the checkpoint of ``step`` goes: ``RUN/checkpoints/step_{step:08d}.pt``."""
    return Path(run_dir) / CHECKPOINT_DIR / f"step_{step:08d}.pt"


def save_checkpoint(path: str | Path, state: dict) -> None:
    """``torch.save`` written atomically (``bedlamcc.atomic``)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(path) as handle:
        torch.save(state, handle)


def _first_line(error: BaseException, limit: int = 160) -> str:
    text = (str(error).strip().splitlines() or [type(error).__name__])[0]
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _torch_load(path: Path) -> Any:
    """``torch.load(weights_only=True)`` with every way a file can be unreadable as CheckpointError."""
    if path.is_dir():
        hint = f"; its newest checkpoint is {latest_checkpoint(path)}" if latest_checkpoint(path) else ""
        raise CheckpointError(f"{path} is a folder, not a checkpoint file (give checkpoints/step_N.pt){hint}")
    if not path.is_file():
        raise CheckpointError(f"{path}: no such checkpoint file")
    if path.stat().st_size == 0:
        raise CheckpointError(f"{path}: empty file, not a checkpoint")
    try:
        with warnings.catch_warnings():  # e.g. "pickle protocol 4" on files that then fail: noise
            warnings.simplefilter("ignore")
            return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as error:  # torch raises RuntimeError, UnpicklingError, EOFError, ... for bad files
        raise CheckpointError(f"{path}: not a readable PyTorch checkpoint (truncated or another format): "
                              f"{_first_line(error)}") from None


def load_checkpoint(path: str | Path, task: str | None = None) -> dict:
    """A checkpoint's contents (tensors on the CPU), checked to be one of ours.

    ``task``: the task the caller needs; a checkpoint of another task is refused. Version-1
    checkpoints are read as task "tz" (their ``task`` and ``format_version`` keys are filled in)."""
    path = Path(path)
    state = _torch_load(path)
    if not isinstance(state, dict) or any(key not in state for key in REQUIRED_KEYS):
        found = sorted(map(str, state))[:8] if isinstance(state, dict) else type(state).__name__
        raise CheckpointError(f"{path}: a PyTorch file but not a blade checkpoint "
                              f"(needs keys {list(REQUIRED_KEYS)}, found {found})")
    if not isinstance(state["model"], dict) or not isinstance(state["config"], dict):
        raise CheckpointError(f"{path}: not a blade checkpoint ('model' and 'config' must be mappings)")
    version = state.setdefault("format_version", 1)
    if not isinstance(version, int) or version > FORMAT_VERSION:
        raise CheckpointError(f"{path}: checkpoint format {version!r} is newer than this blade's "
                              f"({FORMAT_VERSION}); update blade")
    theirs = state.setdefault("task", LEGACY_TASK)
    if task is not None and theirs != task:
        raise CheckpointError(f"{path} is a {theirs!r} checkpoint, but this command needs a {task!r} checkpoint")
    return expand_weights(state)


def load_trained_model(path: str | Path, task: "Task") -> tuple["nn.Module", Any]:
    """The trained model of a ``task`` checkpoint (CPU, eval mode) and its training config."""
    state = load_checkpoint(path, task.name)
    cfg = task.validate_config(state["config"], source=f"{path} config")
    model = task.build_model(cfg, load_weights=False)
    try:
        model.load_state_dict(state["model"])
    except RuntimeError as error:
        raise CheckpointError(f"{path}: its weights do not fit the {task.name!r} model of its own config: "
                              f"{_first_line(error)}") from None
    return model.eval(), cfg


def list_checkpoints(run_dir: str | Path) -> list[Path]:
    """The run's checkpoints, oldest step first."""
    folder = Path(run_dir) / CHECKPOINT_DIR
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.iterdir() if CHECKPOINT_NAME.match(p.name))


def latest_checkpoint(run_dir: str | Path) -> Path | None:
    """The newest ``checkpoints/step_*.pt`` of a run folder, or None."""
    found = list_checkpoints(run_dir)
    return found[-1] if found else None


def prune_checkpoints(run_dir: str | Path, keep: int) -> None:
    """Delete all but the ``keep`` newest checkpoints."""
    for path in list_checkpoints(run_dir)[:-keep]:
        path.unlink()


def seed_rngs(seed: int) -> None:
    """Seed Python's, NumPy's and torch's global generators (what ``rng_state`` captures): a
    run's checkpoints then hold the same RNG states whether it ran straight or was resumed."""
    random.seed(seed)
    np.random.seed(seed % 2**32)
    torch.manual_seed(seed)


def rng_state() -> dict:
    """State of Python's, NumPy's and torch's (CPU and CUDA) global generators."""
    kind, keys, pos, has_gauss, gauss = np.random.get_state()
    state = {"python": random.getstate(),
             "numpy": [kind, torch.from_numpy(keys.astype(np.int64)), pos, has_gauss, gauss],
             "torch": torch.get_rng_state()}
    if torch.cuda.is_available():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def set_rng_state(state: dict) -> None:
    """Restore what ``rng_state`` captured (CUDA only where both sides have it)."""
    random.setstate(state["python"])
    kind, keys, pos, has_gauss, gauss = state["numpy"]
    np.random.set_state((kind, keys.numpy().astype(np.uint32), pos, has_gauss, gauss))
    torch.set_rng_state(state["torch"])
    if "cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])
