"""The lifter as a task of the shared loop (:mod:`blade.training.loop`).

Model by ``stage``: ``base`` a fresh :class:`BaseLifter`; ``control`` a :class:`ControlLifter`
around the frozen base of ``base_checkpoint``. One parameter group, "lifter" (``optim.lr``).
Examples: :class:`blade.pose.lift.data.LiftStream`. Loss: BLADE's F^pose loss
(:func:`blade.pose.losses.pose_losses`, through the body model) plus :func:`reprojection_loss`,
logged as ``loss_shape``, ``loss_pose`` (rad), ``loss_joints``, ``loss_vertices`` (m) and
``loss_reproject`` (box-normalised units).

A task instance is bound to a run: ``LiftTask(body_model, cfg.loss, dataset, pool[, detected])``
streams and trains; ``LiftTask()`` only loads configs and builds models.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from bedlamcc.config.dataset import config_diff
from bedlamcc.errors import CheckpointError
from bedlamcc.skeleton import JOINT_NAMES
from blade.data.sources import SampleSource
from blade.pose.body_layer import BodyLayer, mesh_prediction, vertex_subset
from blade.pose.data import make_tz_input
from blade.pose.lift.config import (
    LiftLossConfig,
    LiftOptimConfig,
    LiftTrainConfig,
    load_lift_config,
    validate_lift_config,
)
from blade.pose.lift.data import JointsFrom, LiftStream
from blade.pose.lift.net import BaseLifter, ControlLifter
from blade.pose.losses import pose_losses
from blade.training.checkpoint import load_checkpoint

MIN_PROJECTION_DEPTH = 0.01
"""Predicted joints closer to the camera plane (m) are projected as if at this depth."""


def project(points: torch.Tensor, K: torch.Tensor) -> torch.Tensor:
    """(B, J, 3) camera-frame points (m), (B, 3, 3) K -> (B, J, 2) pixels."""
    z = points[..., 2:].clamp_min(MIN_PROJECTION_DEPTH)
    xy = points[..., :2] / z
    return xy * K[:, None, [0, 1], [0, 1]] + K[:, None, :2, 2]


def reprojection_loss(joints: torch.Tensor, batch: dict, device: torch.device) -> torch.Tensor:
    """Mean L1 (box-normalised) between the predicted pelvis-relative joints placed at the
    label T and projected with the label K, and the clean 2D joints, over the joints in the image."""
    K, T, box = (batch[k].to(device) for k in ("K", "T", "box"))
    uv = project(joints + T[:, None], K)
    predicted = (uv - box[:, None, :2]) / box[:, None, 2:]
    valid = batch["target_valid"].to(device).float()[..., None]
    error = (predicted - batch["target_2d"].to(device)).abs() * valid
    return error.sum() / valid.sum().clamp_min(1.0) / 2.0


def load_base(path: str | Path, cfg: LiftTrainConfig) -> BaseLifter:
    """The BaseLifter of a lifter checkpoint of stage base whose model config equals ``cfg.model``."""
    state = load_checkpoint(path, "lifter")
    theirs = validate_lift_config(state["config"], f"{path} config")
    if theirs.stage != "base":
        raise CheckpointError(f"base_checkpoint {path} is a {theirs.stage!r} lifter; a base must be of stage base")
    diffs = config_diff(theirs.model.model_dump(), cfg.model.model_dump())
    if diffs:
        raise CheckpointError(f"base_checkpoint {path}: its model differs from this config's: " + "; ".join(diffs))
    model = BaseLifter(cfg.model)
    model.load_state_dict(state["model"])
    return model


class LiftTask:
    """The lifter task (see the module docstring)."""

    name = "lifter"
    loss_parts: tuple[str, ...] = ("loss_shape", "loss_pose", "loss_joints", "loss_vertices", "loss_reproject")

    def __init__(self, body_model=None, loss: LiftLossConfig | None = None, dataset=None, pool=None,
                 detected=None):
        loss = loss or LiftLossConfig()
        self.body_model, self.dataset, self.pool, self.detected = body_model, dataset, pool, detected
        self.weights = {"shape": loss.w_shape, "pose": loss.w_pose, "joints": loss.w_joints,
                        "vertices": loss.w_vertices}
        self.w_reproject = loss.w_reproject
        self.vertex_index = None if body_model is None else \
            vertex_subset(len(body_model.vertex_part), loss.vertex_subset)
        self._layer: BodyLayer | None = None

    def load_config(self, config, overrides: list[str] | None = None) -> LiftTrainConfig:
        return load_lift_config(config, overrides)

    def validate_config(self, data: dict[str, Any], source: str) -> LiftTrainConfig:
        return validate_lift_config(data, source)

    def build_model(self, cfg: LiftTrainConfig, load_weights: bool) -> nn.Module:
        if cfg.stage == "base":
            return BaseLifter(cfg.model)
        base = load_base(cfg.base_checkpoint, cfg) if load_weights else BaseLifter(cfg.model)
        return ControlLifter(base, cfg.model)

    def param_groups(self, model: nn.Module, optim_cfg: LiftOptimConfig) -> list[dict]:
        params = [p for p in model.parameters() if p.requires_grad]
        return [{"name": "lifter", "params": params, "lr": optim_cfg.lr}] if params else []

    def make_stream(self, source: SampleSource, split: str, cfg: LiftTrainConfig, *, train: bool,
                    seed: int = 0, rank: int = 0, world_size: int = 1, start_batch: int = 0,
                    tz_source: str | None = None, joints_from: JointsFrom | None = None) -> LiftStream:
        if self.body_model is None:
            raise RuntimeError("LiftTask needs the body model to stream or train: LiftTask(body_model, ...)")
        tz = tz_source or (cfg.tz_source if cfg.uses_tz else "gt")
        return LiftStream(source, split, cfg.data, dataset=self.dataset, pool=self.pool,
                          body_model=self.body_model, vertex_index=self.vertex_index,
                          tz_input=make_tz_input(tz), train=train,
                          input_joints=np.array([name in cfg.model.input_joints for name in JOINT_NAMES]), seed=seed, rank=rank,
                          world_size=world_size, start_batch=start_batch, joints_from=joints_from,
                          detected=self.detected)

    def body_layer(self, device: torch.device) -> BodyLayer:
        if self._layer is None:
            self._layer = BodyLayer(self.body_model, self.vertex_index)
        return self._layer.to(device)

    def forward(self, model: nn.Module, batch: dict, device: torch.device) -> dict[str, torch.Tensor]:
        """Predicted ``shape``, ``rotations``, ``joints`` and ``vertices`` (float32) of a batch."""
        out = model(batch["joints_2d"].to(device), batch["visibility"].to(device), batch["tz_input"].to(device))
        return mesh_prediction(self.body_layer(device), out.shape, out.rotations)

    def step(self, model: nn.Module, batch: dict, device: torch.device) -> tuple[torch.Tensor, dict]:
        prediction = self.forward(model, batch, device)
        target = {k: batch[k].to(device) for k in ("shape", "rotations", "joints", "vertices")}
        total, parts = pose_losses(prediction, target, self.weights)
        reproject = reprojection_loss(prediction["joints"], batch, device)
        return total + self.w_reproject * reproject, {**parts, "loss_reproject": reproject.detach()}


LIFTER = LiftTask()
"""The registry's lifter task: configs and models only."""
