"""Camera-frame training targets of F^pose from a sample's labels.

Labels store the pose in the body frame (SMPL-X axis-angle, ``bedlamcc.bodies.base``), the
body's yaw about world Z and the camera's world-to-camera rotation R. A body-frame point p
reaches the camera as ``R @ R_z(yaw) @ p + const`` (the world placement adds a shift, which
pelvis-relative quantities remove), so:

- root orientation in the camera frame (SMPL-X convention, i.e. what SMPL-X's
  ``global_orient`` would be for a body posed directly in camera coordinates):
  ``R_root_cam = R @ R_z(yaw) @ SMPLX_TO_BODY @ rotmat(pose[0])``;
- the 21 other rotations are parent-relative and do not change;
- joints (22, 3) and vertices (V, 3): pelvis-relative, camera axes, metres:
  ``R @ (X_world - pelvis_world)`` (= ``joints_cam - T`` for the joints).

``blade.pose.body_layer.BodyLayer`` poses the body model with these rotations and gives back the
same joints and vertices (tested to 1e-5 m).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import roma
import torch

from bedlamcc.bodies.base import SMPLX_TO_BODY
from bedlamcc.errors import DatasetError
from bedlamcc.labels import SampleLabels


@dataclass
class PoseTargets:
    """One sample's targets (float32 tensors; a leading batch axis once collated).

    rotations: (22, 3, 3); row 0 the root orientation in the camera frame, rows 1..21 the
        SMPL-X parent-relative joint rotations. shape: (S,) the body model's shape vector
        (Anny phenotypes in ``phenotype_labels`` order, or SMPL-X betas).
    joints: (22, 3), vertices: (V, 3): pelvis-relative, camera axes (OpenCV), metres.
    """

    rotations: torch.Tensor
    shape: torch.Tensor
    joints: torch.Tensor
    vertices: torch.Tensor

    def as_dict(self) -> dict[str, torch.Tensor]:
        return {"rotations": self.rotations, "shape": self.shape, "joints": self.joints,
                "vertices": self.vertices}


def yaw_rotation(yaw: float) -> np.ndarray:
    """R_z(yaw): the body frame's turn about world Z (radians), ``bedlamcc.bodies.place_in_world``."""
    cos, sin = np.cos(yaw), np.sin(yaw)
    return np.array([[cos, -sin, 0.0], [sin, cos, 0.0], [0.0, 0.0, 1.0]])


def body_to_camera(labels: SampleLabels) -> np.ndarray:
    """(3, 3) rotation taking body-frame directions to camera-frame ones: R @ R_z(yaw)."""
    return labels.R @ yaw_rotation(float(labels.body["yaw"]))


def camera_rotations(labels: SampleLabels) -> np.ndarray:
    """(22, 3, 3) float64 rotations: root in the camera frame, then the 21 body joints."""
    return rotations_in_camera(labels.R, float(labels.body["yaw"]), labels.body["pose"])


def rotations_in_camera(R: np.ndarray, yaw: float, pose) -> np.ndarray:
    """:func:`camera_rotations` from the world-to-camera rotation ``R`` (3, 3), the body's
    ``yaw`` (radians) and its (22, 3) SMPL-X axis-angle ``pose``."""
    pose = torch.as_tensor(np.asarray(pose, np.float64).reshape(22, 3))
    rotations = roma.rotvec_to_rotmat(pose).numpy()
    rotations[0] = np.asarray(R, np.float64) @ yaw_rotation(yaw) @ SMPLX_TO_BODY @ rotations[0]
    return rotations


def pelvis_relative_camera(points_world: np.ndarray, labels: SampleLabels) -> np.ndarray:
    """(N, 3) world points -> pelvis-relative camera-axis coordinates (m), float64."""
    return relative_to(points_world, labels.joints_world[0], labels.R)


def relative_to(points_world: np.ndarray, pelvis_world: np.ndarray, R: np.ndarray) -> np.ndarray:
    """(N, 3) world points -> coordinates relative to ``pelvis_world`` in camera axes (m)."""
    return (np.asarray(points_world, np.float64) - np.asarray(pelvis_world, np.float64)) @ np.asarray(R).T


def check_body_model(labels: SampleLabels, body_model) -> None:
    """DatasetError unless the sample was made with ``body_model``'s kind of body."""
    model = labels.body.get("model")
    if model != body_model.name:
        raise DatasetError(f"sample {labels.key} was rendered with body model {model!r}, "
                           f"but training uses {body_model.name!r}")


def pose_targets(labels: SampleLabels, body_model, vertex_index: np.ndarray | None = None
                 ) -> PoseTargets:
    """Camera-frame targets of one sample; ``vertex_index`` keeps only those vertices."""
    check_body_model(labels, body_model)
    vertices = np.asarray(labels.vertices_world)
    if vertex_index is not None:
        vertices = vertices[vertex_index]
    return PoseTargets(
        rotations=torch.as_tensor(camera_rotations(labels), dtype=torch.float32),
        shape=body_model.shape_tensor([labels.body["shape"]])[0],
        joints=torch.as_tensor(pelvis_relative_camera(labels.joints_world, labels),
                               dtype=torch.float32),
        vertices=torch.as_tensor(pelvis_relative_camera(vertices, labels), dtype=torch.float32))
