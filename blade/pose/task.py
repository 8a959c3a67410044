"""F^pose as a task of the shared loop: body shape and pose from the whole image, given Tz.

Model (:mod:`blade.pose.net`) by ``stage``: ``base`` a fresh PoseRegressor (backbone
weights from ``model.backbone.pretrained`` when set); ``finetune`` a PoseRegressor initialised
from ``base_checkpoint``, every weight trained; ``control`` a ControlPoseNet around the frozen
PoseRegressor of ``base_checkpoint``. Parameter groups: "head" (``optim.lr_head``: the head, or
in the control stage the Tz MLPs and the zero MLP) then "backbone" (``optim.lr_backbone``: the
backbone, or the control stage's copy). Examples: :class:`blade.pose.data.PoseStream`. Loss:
:func:`blade.pose.losses.pose_losses` through the dataset's body model (:class:`BodyLayer`, float32
whatever the autocast), logged as ``loss_shape``, ``loss_pose`` (rad), ``loss_joints``,
``loss_vertices`` (m).

A task instance is bound to a run: ``PoseTask(body_model, cfg.loss)`` with the dataset's body
model (:func:`blade.pose.train.train_pose` builds it) streams and trains; ``PoseTask()``
without one only loads configs and builds models (:func:`blade.training.checkpoint.load_trained_model`).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
from torch import nn

from bedlamcc.config.dataset import config_diff
from bedlamcc.errors import CheckpointError
from blade.data.sources import SampleSource
from blade.pose.body_layer import BodyLayer, mesh_prediction, vertex_subset
from blade.pose.config import (
    PoseLossConfig,
    PoseModelConfig,
    PoseOptimConfig,
    PoseTrainConfig,
    load_pose_config,
    require_body_model,
    validate_pose_config,
)
from blade.pose.data import PoseStream, make_tz_input
from blade.pose.losses import pose_losses
from blade.pose.net import ControlPoseNet, PoseRegressor
from blade.training.checkpoint import load_checkpoint

BASE_STAGES = ("base", "finetune")


def load_base(path: str | Path, model_cfg: PoseModelConfig):
    """The PoseRegressor of a pose checkpoint of stage base or finetune, whose model config
    equals ``model_cfg`` (CheckpointError naming what differs otherwise)."""
    state = load_checkpoint(path, "pose")
    theirs = validate_pose_config(state["config"], f"{path} config")
    if theirs.stage not in BASE_STAGES:
        raise CheckpointError(f"base_checkpoint {path} is a {theirs.stage!r} checkpoint; a base "
                              f"must be a pose checkpoint of stage base or finetune")
    require_body_model(f"base_checkpoint {path}", theirs.model.body_model, model_cfg.body_model)
    diffs = config_diff(theirs.model.model_dump(), model_cfg.model_dump())
    if diffs:
        raise CheckpointError(f"base_checkpoint {path}: its model differs from this config's "
                              f"(set model.* as in the base): " + "; ".join(diffs))
    model = PoseRegressor(model_cfg)
    model.load_state_dict(state["model"])
    return model


class PoseTask:
    """The F^pose task (see the module docstring)."""

    name = "pose"
    loss_parts: tuple[str, ...] = ("loss_shape", "loss_pose", "loss_joints", "loss_vertices")

    def __init__(self, body_model=None, loss: PoseLossConfig | None = None):
        loss = loss or PoseLossConfig()
        self.body_model = body_model
        self.weights = {"shape": loss.w_shape, "pose": loss.w_pose, "joints": loss.w_joints,
                        "vertices": loss.w_vertices}
        self.vertex_index = None if body_model is None else \
            vertex_subset(len(body_model.vertex_part), loss.vertex_subset)
        self._layer: BodyLayer | None = None

    # --- config and model ---------------------------------------------------------------------

    def load_config(self, config: str | Path | dict | PoseTrainConfig,
                    overrides: list[str] | None = None) -> PoseTrainConfig:
        return load_pose_config(config, overrides)

    def validate_config(self, data: dict[str, Any], source: str) -> PoseTrainConfig:
        return validate_pose_config(data, source)

    def build_model(self, cfg: PoseTrainConfig, load_weights: bool) -> nn.Module:
        if cfg.stage == "base":
            model = PoseRegressor(cfg.model)
            if load_weights and cfg.model.backbone.pretrained:
                model.backbone.load_pretrained(cfg.model.backbone.pretrained)
            return model
        base = load_base(cfg.base_checkpoint, cfg.model) if load_weights else PoseRegressor(cfg.model)
        return base if cfg.stage == "finetune" else ControlPoseNet(base, cfg.model)

    def param_groups(self, model: nn.Module, optim_cfg: PoseOptimConfig) -> list[dict]:
        backbone_module = model.copy if hasattr(model, "copy") else model.backbone
        backbone = [p for p in backbone_module.parameters() if p.requires_grad]
        ids = {id(p) for p in backbone_module.parameters()}
        head = [p for p in model.parameters() if id(p) not in ids and p.requires_grad]
        groups = [{"name": "head", "params": head, "lr": optim_cfg.lr_head},
                  {"name": "backbone", "params": backbone, "lr": optim_cfg.lr_backbone}]
        return [g for g in groups if g["params"]]

    # --- data and step ------------------------------------------------------------------------

    def _require_body(self) -> None:
        if self.body_model is None:
            raise RuntimeError("PoseTask needs the dataset's body model to stream or train: "
                               "PoseTask(body_model)")

    def make_stream(self, source: SampleSource, split: str, cfg: PoseTrainConfig, *, train: bool,
                    seed: int = 0, rank: int = 0, world_size: int = 1, start_batch: int = 0) -> PoseStream:
        self._require_body()
        tz_source = cfg.tz_source if cfg.uses_tz else "gt"
        return PoseStream(source, split, cfg.data, image_size=cfg.model.image_size,
                          body_model=self.body_model, vertex_index=self.vertex_index,
                          tz_input=make_tz_input(tz_source), noisy=tz_source.startswith("noisy:"),
                          train=train, seed=seed, rank=rank, world_size=world_size, start_batch=start_batch)

    def body_layer(self, device: torch.device) -> BodyLayer:
        """The dataset's body model as a layer on ``device`` (built once)."""
        self._require_body()
        if self._layer is None:
            self._layer = BodyLayer(self.body_model, self.vertex_index)
        return self._layer.to(device)

    def forward(self, model: nn.Module, batch: dict, device: torch.device) -> dict[str, torch.Tensor]:
        """Predicted ``shape``, ``rotations``, ``joints`` and ``vertices`` (float32) of a batch."""
        out = model(batch["image"].to(device, non_blocking=True), batch["tz_input"].to(device))
        return mesh_prediction(self.body_layer(device), out.shape, out.rotations)

    def step(self, model: nn.Module, batch: dict, device: torch.device) -> tuple[torch.Tensor, dict]:
        prediction = self.forward(model, batch, device)
        target = {k: batch[k].to(device) for k in ("shape", "rotations", "joints", "vertices")}
        return pose_losses(prediction, target, self.weights)


POSE = PoseTask()
"""The registry's pose task: configs and models only (training uses ``PoseTask(body_model, loss)``)."""
