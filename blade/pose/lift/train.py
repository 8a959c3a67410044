"""Training of the lifter on drawn examples: the dataset config's body model, a pool of bodies
(built once per run folder and kept there as ``body_pool.npz``, so a resumed run reuses it),
then the shared loop (:mod:`blade.training.loop`; run folder and resume rules there)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from bedlamcc.bodies import make_body_model
from bedlamcc.config.dataset import load_config
from bedlamcc.folders import ensure_folder
from blade.pose.body_layer import vertex_subset
from blade.pose.lift.config import LiftTrainConfig, validate_lift_config
from blade.pose.lift.draws import PoolSource, build_pool
from blade.pose.lift.task import LiftTask
from blade.pose.train import bind_body_model
from blade.training.loop import TrainSummary, train

POOL_FILE = "body_pool.npz"


def train_lifter(config: str | Path | LiftTrainConfig | dict, out_dir: str | Path,
                 overrides: list[str] | None = None) -> TrainSummary:
    """Train (or resume) the lifter into ``out_dir``; returns the loop's summary."""
    cfg = LiftTask().load_config(config, overrides)
    dataset = load_config(cfg.data.dataset)
    body_model = make_body_model(dataset.body)
    cfg = bind_body_model(cfg, body_model, validate_lift_config)
    task = LiftTask(body_model, cfg.loss, dataset)
    run_dir = ensure_folder(out_dir, "--out")
    index = vertex_subset(len(body_model.vertex_part), cfg.loss.vertex_subset)
    if index is None:
        index = np.arange(len(body_model.vertex_part))
    task.pool = build_pool(dataset, body_model, cfg.data.pool_size, cfg.data.pool_seed, index,
                           cache=run_dir / POOL_FILE)
    return train(task, cfg, PoolSource(task.pool, cfg.data.train_split), run_dir)
