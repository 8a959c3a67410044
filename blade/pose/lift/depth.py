"""Tz from the 2D joints alone: the pelvis depth that the joints' layout shows through
perspective (a near body's near parts look large, its far parts small), with no image and no
intrinsics, so the input is the same on a render and on a photo of unknown lens.

Input: the lifter's (:mod:`blade.pose.lift.joints2d`: the 17 source joints normalised to their
own box, and their visibility); the box's size and place in the image are left out on purpose:
the generator's dolly zoom ties focal length to distance, which a photo's lens does not, so
only the layout carries over. Output: Tz (m) as ``exp`` of the head. Loss: L1 on log Tz (a
relative error, the same weight to every depth band). Trained on bodies and cameras drawn from
the generator's samplers with the 2D joints corrupted as the heatmap network errs, like the
lifter (:mod:`blade.pose.lift.train`); task ``tzjoints`` on the shared loop.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch
from pydantic import Field, field_validator
from torch import nn

from bedlamcc.config.base import Strict
from bedlamcc.skeleton import JOINT_NAMES
from blade.keypoints.joints import SOURCE_JOINTS
from blade.pose.lift.config import LiftDataConfig, LiftOptimConfig, known_joints
from blade.pose.lift.joints2d import lifter_input
from blade.pose.lift.net import LiftTrunk, input_features
from blade.pose.lift.task import LiftTask
from blade.training.run_config import RunConfig, load_run_config, validate_run_config


class TzJointsModelConfig(Strict):
    """Trunk width and depth (residual MLP blocks), dropout, the joints given (as the lifter's)."""

    width: int = Field(256, gt=0)
    blocks: int = Field(3, gt=0)
    dropout: float = Field(0.0, ge=0, lt=1)
    input_joints: list[str] = Field(default_factory=lambda: list(SOURCE_JOINTS))

    _known_joints = field_validator("input_joints")(classmethod(lambda cls, value: known_joints(value)))


class TzJointsTrainConfig(RunConfig):
    """One training run of the joints' Tz network (drawn examples: ``data`` as the lifter's)."""

    name: str = "tzjoints"
    model: TzJointsModelConfig = Field(default_factory=TzJointsModelConfig)
    data: LiftDataConfig = Field(default_factory=LiftDataConfig)
    optim: LiftOptimConfig = Field(default_factory=LiftOptimConfig)

    @property
    def uses_tz(self) -> bool:
        return False  # the stream's Tz input is not used


class JointsTzNet(nn.Module):
    """``forward(joints_2d (B, 22, 2), visibility (B, 22)) -> log Tz (B,)`` (Tz in m);
    ``tz(...)`` the same as metres."""

    def __init__(self, cfg: TzJointsModelConfig):
        super().__init__()
        self.trunk = LiftTrunk(cfg.width, cfg.blocks, cfg.dropout)
        self.head = nn.Linear(cfg.width, 1)
        mask = torch.tensor([name in cfg.input_joints for name in JOINT_NAMES], dtype=torch.float32)
        self.register_buffer("joint_mask", mask, persistent=False)

    def forward(self, joints_2d: torch.Tensor, visibility: torch.Tensor) -> torch.Tensor:
        return self.head(self.trunk(input_features(joints_2d, visibility, self.joint_mask))).squeeze(-1)

    def tz(self, joints_2d: torch.Tensor, visibility: torch.Tensor) -> torch.Tensor:
        return self(joints_2d, visibility).exp()


class TzJointsTask(LiftTask):
    """Task ``tzjoints``: the lifter's stream, :class:`JointsTzNet`, L1 on log Tz."""

    name = "tzjoints"
    loss_parts: tuple[str, ...] = ("loss_log_tz",)

    def load_config(self, config, overrides: list[str] | None = None) -> TzJointsTrainConfig:
        return load_run_config(TzJointsTrainConfig, config, overrides)

    def validate_config(self, data: dict[str, Any], source: str) -> TzJointsTrainConfig:
        return validate_run_config(TzJointsTrainConfig, data, source)

    def build_model(self, cfg: TzJointsTrainConfig, load_weights: bool) -> nn.Module:
        return JointsTzNet(cfg.model)

    def step(self, model: nn.Module, batch: dict, device: torch.device) -> tuple[torch.Tensor, dict]:
        log_tz = model(batch["joints_2d"].to(device), batch["visibility"].to(device)).float()
        loss = (log_tz - batch["tz"].to(device).log()).abs().mean()
        return loss, {"loss_log_tz": loss.detach()}


TZ_JOINTS = TzJointsTask()
"""The registry's task: configs and models only (training binds a body model and a pool)."""


def joints_tz(model: JointsTzNet, uv: np.ndarray, valid: np.ndarray) -> float:
    """Tz (m) of ``model`` on one person's (22, 2) px joints and (22,) validity."""
    inputs = lifter_input(uv, np.asarray(valid, bool))
    with torch.no_grad():
        return float(model.tz(inputs["joints_2d"][None], inputs["visibility"][None])[0])


def load_tz_joints(path: str | Path) -> JointsTzNet:
    """The trained network of a ``tzjoints`` checkpoint, in eval mode on the CPU."""
    from blade.training.checkpoint import load_trained_model

    model, _ = load_trained_model(path, TZ_JOINTS)
    return model.eval()
