"""Training of F^pose: the pose task (:mod:`blade.pose.task`) on the shared loop.

``train_pose`` reads the dataset's body model from its manifest, writes its name and shape
length into ``model.body_model`` / ``model.shape_dim`` (so every checkpoint names its body
model, and a base checkpoint or config made for another body model is refused), and trains.
Run folder and resume rules: :mod:`blade.training.loop`.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from bedlamcc import shards
from bedlamcc.bodies import BodyConfig, make_body_model
from bedlamcc.errors import DatasetError
from blade.data.sources import SampleSource, ShardSource, dataset_folders
from blade.pose.config import PoseTrainConfig, validate_pose_config
from blade.pose.task import PoseTask
from blade.training.loop import TrainSummary, train


def dataset_body_model(data_dir: str | Path | Sequence[str | Path]):
    """The body model a dataset was rendered with (from ``manifest.json``'s config); of several
    folders, the one they all share (their pose samplers may differ; DatasetError if their body
    models do)."""
    return make_body_model(shared_body_config(data_dir))


def shared_body_config(data_dir: str | Path | Sequence[str | Path]) -> BodyConfig:
    """The body config of the first folder, once every folder's body model is the same
    (:func:`body_model_key`; DatasetError naming the folder otherwise)."""
    folders = dataset_folders(data_dir)
    configs = []
    for folder in folders:
        body = shards.load_manifest(folder).get("config", {}).get("body")
        if body is None:
            raise DatasetError(f"{folder}/manifest.json records no body config")
        configs.append(BodyConfig.model_validate(body))
    for folder, cfg in zip(folders[1:], configs[1:]):
        if body_model_key(cfg) != body_model_key(configs[0]):
            raise DatasetError(f"{folder} was rendered with another body model than {folders[0]} "
                               f"({body_model_key(cfg)} vs {body_model_key(configs[0])}): give datasets of one body model")
    return configs[0]


def body_model_key(cfg: BodyConfig) -> tuple:
    """What makes two body configs one model to train on: the backend and, for SMPL-X, its model
    file, gender and shape length (not the distributions that shapes and poses are drawn from)."""
    if cfg.model == "smplx":
        return cfg.model, str(cfg.smplx.model_path), cfg.smplx.gender, cfg.smplx.num_betas
    return (cfg.model,)


def shape_dim(body_model) -> int:
    """Length of the body model's shape vector (6 Anny phenotypes, or the SMPL-X betas)."""
    _, shape = body_model.sample_shape(np.random.default_rng(0))
    return int(body_model.shape_tensor([shape]).shape[1])


def bind_body_model(cfg, body_model, validate=validate_pose_config):
    """``cfg`` with ``model.body_model`` and ``model.shape_dim`` of ``body_model`` filled in
    (DatasetError if the config already names different ones), validated by ``validate``
    (the task's config validator: F^pose's by default, or the lifter's)."""
    wanted = {"body_model": body_model.name, "shape_dim": shape_dim(body_model)}
    for key, value in wanted.items():
        given = getattr(cfg.model, key)
        if given is not None and given != value:
            raise DatasetError(f"model.{key} is {given!r} but the dataset's body model gives {value!r}")
    data = cfg.model_dump()
    data["model"].update(wanted)
    return validate(data, "training config")


def train_pose(config: str | Path | PoseTrainConfig | dict, data_dir: str | Path | None,
               out_dir: str | Path, overrides: list[str] | None = None, *,
               source: SampleSource | None = None, body_model=None) -> TrainSummary:
    """Train (or resume) F^pose into ``out_dir``; returns the loop's summary.

    ``source`` and ``body_model`` replace the dataset folder (in-memory samples in tests)."""
    cfg = PoseTask().load_config(config, overrides)
    body_model = body_model or dataset_body_model(data_dir)
    cfg = bind_body_model(cfg, body_model)
    return train(PoseTask(body_model, cfg.loss), cfg, source or ShardSource(data_dir), out_dir)
