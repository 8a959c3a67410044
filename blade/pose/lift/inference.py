"""The lifter at inference: a checkpoint (stage base or control) loaded with its body model, then
meshes from one person's 2D joints and Tz. Outputs as :mod:`blade.pose.inference`'s: pelvis-
relative camera axes (m), float64 ``vertices`` (V, 3), ``joints`` (22, 3), ``shape``,
``rotations`` (22, 3, 3) (row 0 the root in the camera frame)."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from bedlamcc.skeleton import JOINT_NAMES
from blade.pose.inference import checkpoint_body_model
from blade.pose.lift.config import LiftTrainConfig
from blade.pose.lift.joints2d import lifter_input
from blade.pose.lift.task import LiftTask
from blade.training.checkpoint import load_trained_model


@dataclass
class LifterModel:
    """A loaded lifter in eval mode on the CPU, its config and its task bound to the body model."""

    network: nn.Module
    cfg: LiftTrainConfig
    task: LiftTask

    @property
    def body_model(self):
        return self.task.body_model

    @property
    def input_joints(self) -> np.ndarray:
        return np.array([name in self.cfg.model.input_joints for name in JOINT_NAMES])

    @torch.no_grad()
    def predict(self, uv: np.ndarray, valid: np.ndarray, tz: float) -> dict[str, np.ndarray]:
        """Meshes from (22, 2) px joints, (22,) validity and Tz (m)."""
        inputs = lifter_input(uv, np.asarray(valid, bool) & self.input_joints)
        batch = {"joints_2d": inputs["joints_2d"][None], "visibility": inputs["visibility"][None],
                 "tz_input": torch.tensor([tz], dtype=torch.float32)}
        out = self.task.forward(self.network, batch, torch.device("cpu"))
        return {name: out[name][0].double().numpy() for name in ("vertices", "joints", "shape", "rotations")}


def load_lifter_model(path: str | Path, body_model=None) -> LifterModel:
    """The lifter checkpoint ``path`` (its own Anny body model when ``body_model`` is None)."""
    task = LiftTask(checkpoint_body_model(Path(path), "lifter", body_model))
    network, cfg = load_trained_model(path, task)
    return LifterModel(network.eval(), cfg, task)
