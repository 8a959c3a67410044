"""The dataset's body model as a differentiable layer in F^pose's output frame.

``BodyLayer(shape, rotations)`` poses a ``bedlamcc.bodies`` model with (B, 22, 3, 3) rotation
matrices whose row 0 is the root orientation in the camera frame (SMPL-X convention, see
``blade.pose.targets``) and returns pelvis-relative vertices and joints in camera axes
(metres). The body models work in the body frame (z up), which is SMPL-X's frame turned by
``SMPLX_TO_BODY`` (C); posing with a camera-frame root therefore gives ``C @ X_cam`` and the
layer turns the result back with C^T.

``vertex_index`` (optional) keeps a fixed subset of the vertices in the output (the loss's
``vertex_subset``); joints always use the whole body.
"""
from __future__ import annotations

import numpy as np
import torch
from torch import nn

from bedlamcc.bodies.base import SMPLX_TO_BODY, BodyModel
from blade.geometry.rotations import sixd_to_rotmat


def vertex_subset(num_vertices: int, count: int | None) -> np.ndarray | None:
    """``count`` vertex indices spread evenly over the model's vertex order (None: all)."""
    if count is None or count >= num_vertices:
        return None
    return np.unique(np.linspace(0, num_vertices - 1, count).round().astype(np.int64))


class BodyLayer(nn.Module):
    """Differentiable posing (see the module docstring). Not part of any network's state: it
    holds the body model's large buffers, which are rebuilt from the dataset's config."""

    def __init__(self, body_model: BodyModel, vertex_index: np.ndarray | None = None):
        super().__init__()
        self.body_model = body_model.requires_grad_(False)
        self.register_buffer("from_body", torch.tensor(SMPLX_TO_BODY, dtype=torch.float32),
                             persistent=False)
        index = None if vertex_index is None else torch.as_tensor(vertex_index, dtype=torch.long)
        self.register_buffer("vertex_index", index, persistent=False)

    def forward(self, shape: torch.Tensor, rotations: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor]:
        """(B, S) shape, (B, 22, 3, 3) rotations -> (B, V', 3) vertices, (B, 22, 3) joints,
        pelvis-relative, camera axes, metres, float32."""
        vertices, joints = self.body_model.pose_rotmat(shape.float(), rotations.float(), self.vertex_index)
        pelvis = joints[:, :1]
        # row vectors: C^T x  ==  x @ C
        return (vertices - pelvis) @ self.from_body, (joints - pelvis) @ self.from_body

    def from_6d(self, shape: torch.Tensor, sixd: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``forward`` with (B, 22, 6) 6D rotations (``blade.geometry.rotations``)."""
        return self(shape, sixd_to_rotmat(sixd))


def mesh_prediction(layer: BodyLayer, shape: torch.Tensor, rotations: torch.Tensor) -> dict[str, torch.Tensor]:
    """A network's ``shape`` (B, S) and ``rotations`` (B, 22, 3, 3) posed through ``layer`` in
    float32 whatever the autocast: ``shape``, ``rotations``, ``joints``, ``vertices``."""
    with torch.autocast(shape.device.type, enabled=False):
        vertices, joints = layer(shape.float(), rotations.float())
    return {"shape": shape.float(), "rotations": rotations.float(), "joints": joints, "vertices": vertices}
