"""F^pose at inference, the one way every command runs it (``blade evaluate``, ``predict``, the
reference predictions): a checkpoint loaded and checked against the body model it is scored with,
then meshes for one image and its Tz.

Outputs are pelvis-relative in camera axes (OpenCV: x right, y down, z forward), metres, float64:
``vertices`` (V, 3), ``joints`` (22, 3); ``shape`` (D,); ``rotations`` (22, 3, 3), row 0 the root
in the camera frame. One image at a time: kernels differ with the batch size in the last float32
bits, and a resumed evaluation must score exactly as an uninterrupted one.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from bedlamcc.bodies import BodyConfig, make_body_model
from blade.pose.config import PoseTrainConfig, require_body_model
from blade.pose.data import letterbox
from blade.pose.task import PoseTask
from blade.training.checkpoint import load_checkpoint, load_trained_model


@dataclass
class PoseModel:
    """A loaded F^pose: the network in eval mode on ``device``, its config, and its task bound to
    the body model the meshes are made with."""

    network: nn.Module
    cfg: PoseTrainConfig
    task: PoseTask
    device: torch.device

    @property
    def body_model(self):
        return self.task.body_model

    @torch.no_grad()
    def predict(self, rgb: np.ndarray, tz: float) -> dict[str, np.ndarray]:
        """Meshes for an (H, W, 3) uint8 image given Tz (m): see the module docstring."""
        image = letterbox(rgb, self.cfg.model.image_size)[0][None]
        batch = {"image": image, "tz_input": torch.tensor([tz], dtype=torch.float32)}
        out = self.task.forward(self.network, batch, self.device)
        return {"vertices": out["vertices"][0].double().cpu().numpy(),
                "joints": out["joints"][0].double().cpu().numpy(),
                "shape": out["shape"][0].double().cpu().numpy(),
                "rotations": out["rotations"][0].double().cpu().numpy()}


def checkpoint_body_model(path: Path, task: str, body_model=None):
    """The body model a ``task`` checkpoint's meshes are made with: ``body_model`` (the dataset's,
    checked with :func:`require_body_model`), or when None the checkpoint's own, which needs no
    user file only for Anny (an SMPL-X checkpoint needs the dataset's, from your licensed file)."""
    theirs = load_checkpoint(path, task)["config"]["model"].get("body_model")
    if body_model is None:
        require_body_model(path, theirs, "anny", "without a dataset blade builds only")
        return make_body_model(BodyConfig())
    require_body_model(path, theirs, body_model.name)
    return body_model


def load_pose_model(path: str | Path, device: torch.device, body_model=None) -> PoseModel:
    """The pose checkpoint ``path`` on ``device``; ``body_model`` as :func:`checkpoint_body_model`."""
    path = Path(path)
    task = PoseTask(checkpoint_body_model(path, "pose", body_model))
    network, cfg = load_trained_model(path, task)
    return PoseModel(network.eval().to(device), cfg, task, device)
