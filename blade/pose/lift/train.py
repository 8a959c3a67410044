"""Training on drawn examples (the lifter, and Tz from the joints): the dataset config's body
model, a pool of bodies (built once per run folder and kept there as ``body_pool.npz``, so a
resumed run reuses it), with ``data.detected`` detected renders beside them (kept as
``detected.npz``, :mod:`blade.pose.lift.detected`), then the shared loop
(:mod:`blade.training.loop`; run folder and resume rules there)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from bedlamcc.bodies import make_body_model
from bedlamcc.config.dataset import load_config
from bedlamcc.folders import ensure_folder
from blade.pose.lift.config import LiftLossConfig, LiftTrainConfig, validate_lift_config
from blade.pose.lift.depth import TZ_JOINTS, TzJointsTask, TzJointsTrainConfig
from blade.pose.lift.detected import DetectedSource, MixedSource, build_detected_set
from blade.pose.lift.draws import PoolSource, build_pool
from blade.pose.lift.task import LiftTask
from blade.pose.train import bind_body_model
from blade.training.loop import TrainSummary, train

POOL_FILE = "body_pool.npz"
DETECTED_FILE = "detected.npz"
CLEARANCE_VERTICES = 1024
"""Vertices a pool keeps per body when the task has no vertex loss: enough for the camera's
clearance to the skin (as the lifter's ``lifter-cpu`` pool, so the two can share one)."""


def train_lifter(config: str | Path | LiftTrainConfig | dict, out_dir: str | Path,
                 overrides: list[str] | None = None) -> TrainSummary:
    """Train (or resume) the lifter into ``out_dir``; returns the loop's summary."""
    cfg = LiftTask().load_config(config, overrides)
    dataset = load_config(cfg.data.dataset)
    body_model = make_body_model(dataset.body)
    cfg = bind_body_model(cfg, body_model, validate_lift_config)
    return train_on_draws(LiftTask(body_model, cfg.loss, dataset), cfg, out_dir)


def train_tz_joints(config: str | Path | TzJointsTrainConfig | dict, out_dir: str | Path,
                    overrides: list[str] | None = None) -> TrainSummary:
    """Train (or resume) the joints' Tz network (:mod:`blade.pose.lift.depth`) into ``out_dir``."""
    cfg = TZ_JOINTS.load_config(config, overrides)
    dataset = load_config(cfg.data.dataset)
    task = TzJointsTask(make_body_model(dataset.body), LiftLossConfig(vertex_subset=CLEARANCE_VERTICES), dataset)
    return train_on_draws(task, cfg, out_dir)


def train_on_draws(task: LiftTask, cfg, out_dir: str | Path) -> TrainSummary:
    """Build (or read) the run's detected renders, if any, and body pool for ``task`` (bound to
    a body model and a dataset config; kept in ``data.pool_file``, else the run folder) and
    train it on the loop."""
    run_dir = ensure_folder(out_dir, "--out")
    index = task.vertex_index if task.vertex_index is not None else np.arange(len(task.body_model.vertex_part))
    detected = detected_source(task, cfg, run_dir, index) if cfg.data.detected is not None else None
    task.pool = build_pool(task.dataset, task.body_model, cfg.data.pool_size, cfg.data.pool_seed, index,
                           cache=kept_file(cfg.data.pool_file, run_dir / POOL_FILE, "data.pool_file"))
    source = PoolSource(task.pool, cfg.data.train_split)
    if detected is not None:
        source = MixedSource([(source, 1), (detected, cfg.data.detected.repeat)])
    return train(task, cfg, source, run_dir)


def detected_source(task: LiftTask, cfg, run_dir: Path, index: np.ndarray) -> DetectedSource:
    """The detected renders of ``cfg.data.detected`` (built or read from ``data.detected.file``,
    else the run folder's :data:`DETECTED_FILE`), bound to ``task``, as a source of its train split."""
    detected = cfg.data.detected
    task.detected = build_detected_set(detected.data, detected.split, detected.keypoints, task.body_model, index,
                                       task.dataset.body,
                                       kept_file(detected.file, run_dir / DETECTED_FILE, "data.detected.file"))
    return DetectedSource(task.detected, cfg.data.train_split)


def kept_file(given: str | None, default: Path, key: str) -> Path:
    """Where a run keeps a built file: config ``key``'s path ``given``, else ``default`` in the
    run folder; its folder is created (a one-line error naming ``key`` where it cannot be)."""
    path = Path(given) if given else default
    return ensure_folder(path.parent, f"{key}'s folder") / path.name
