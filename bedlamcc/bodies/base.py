"""Joint and part tables, the body sample/mesh records and the body-model interface.

Frames (all metres, right-handed):

- SMPL-X body frame: x to the body's left, y up, z forward (where the face looks).
- Body frame (what ``BodyModel.forward`` returns): x to the body's left, y backward, z up,
  so the body faces -Y; it is the SMPL-X body frame turned by ``SMPLX_TO_BODY`` and is
  also Anny's native frame. The origin is the model's own (not grounded).
- World (Blender's, Z up): the body frame turned by ``yaw`` about Z, then shifted so that
  the pelvis is at x = y = 0 and the lowest vertex on z = 0. With yaw = 0 the body faces -Y
  (Blender's front view); in general it faces ``R_z(yaw) @ (0, -1, 0)``.

Poses are SMPL-X's: (22, 3) axis-angle vectors in radians, one per ``JOINT_NAMES`` joint,
each the joint's rotation relative to its parent in the rest pose, expressed in the SMPL-X
body frame's axes; row 0 is the pelvis's (global) orientation relative to upright.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np
import torch

from bedlamcc.skeleton import (  # noqa: F401  (re-exported)
    JOINT_NAMES,
    JOINT_PARENTS,
    PART_NAMES,
    SMPLX_TO_BODY,
    SPINE_CHAIN,
)
from bedlamcc.threads import LABEL_THREADS, torch_threads


@dataclass
class BodySample:
    """Everything random about one body (JSON-serialisable through ``to_dict``).

    model: backend name ("anny" or "smplx"). gender: "male", "female" or "neutral".
    shape: Anny phenotype values in [0, 1] by name, or {"betas": [...]} for SMPL-X.
    pose: (22, 3) float axis-angle, radians, SMPL-X convention (see the module docstring).
    archetype: procedural pose archetype, or "motion". yaw: radians about world Z.
    motion: {"file": str, "frame": int} for motion-file poses, else None.
    """

    model: str
    gender: str
    shape: dict
    pose: np.ndarray
    archetype: str
    yaw: float
    motion: dict | None = None

    def to_dict(self) -> dict:
        """Plain-JSON form (the pose as nested lists)."""
        return {"model": self.model, "gender": self.gender, "shape": self.shape,
                "pose": np.asarray(self.pose, float).tolist(), "archetype": self.archetype,
                "yaw": float(self.yaw), "motion": self.motion}

    @classmethod
    def from_dict(cls, data: dict) -> "BodySample":
        """Inverse of ``to_dict``."""
        return cls(**{**data, "pose": np.asarray(data["pose"], np.float64).reshape(22, 3)})


@dataclass
class BodyMesh:
    """One posed body placed in the world (Z up, metres).

    vertices: (V, 3) float32, lowest vertex on z = 0, pelvis at x = y = 0.
    joints: (22, 3) float32, ``JOINT_NAMES`` order, same frame.
    """

    vertices: np.ndarray
    joints: np.ndarray


def place_in_world(vertices: torch.Tensor, joints: torch.Tensor,
                   yaw: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Turn body-frame (B, V, 3) vertices and (B, 22, 3) joints by ``yaw`` (B,) radians about
    Z, then shift them so each pelvis is at x = y = 0 and each lowest vertex at z = 0."""
    cos, sin = torch.cos(yaw), torch.sin(yaw)
    zero, one = torch.zeros_like(yaw), torch.ones_like(yaw)
    rot_t = torch.stack([cos, sin, zero, -sin, cos, zero, zero, zero, one], -1).view(-1, 3, 3)
    vertices, joints = vertices @ rot_t, joints @ rot_t
    shift = torch.cat([joints[:, :1, :2], vertices[:, :, 2:].amin(1, keepdim=True)], -1)
    return vertices - shift, joints - shift


class BodyModel(torch.nn.Module, abc.ABC):
    """A body model: samples bodies and poses them in the world.

    Attributes set by each backend:
        name: "anny" or "smplx".
        faces: (F, 3) int32 triangles.
        vertex_part: (V,) uint8 part id in [0, 24) (``PART_NAMES``), from the bone with the
            largest skinning weight.
        uv: face-corner texture coordinates (F, 3, 2) float32 (u right, v up, in [0, 1]),
            or None when the model has none.
    """

    name: str
    faces: np.ndarray
    vertex_part: np.ndarray
    uv: np.ndarray | None

    def __init__(self, pose_source) -> None:
        super().__init__()
        self.pose_source = pose_source
        self.notes: list[str] = []  # one-line remarks for the user (e.g. capped shape space)

    @abc.abstractmethod
    def sample_shape(self, rng: np.random.Generator) -> tuple[str, dict]:
        """(gender, shape dict) drawn from ``rng`` (see ``BodySample.shape``)."""

    @abc.abstractmethod
    def shape_tensor(self, shapes: list[dict]) -> torch.Tensor:
        """(B, S) float32 shape parameters for ``forward`` from ``BodySample.shape`` dicts."""

    @abc.abstractmethod
    def forward(self, shape: torch.Tensor, pose: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Batched posing: (B, S) shape and (B, 22, 3) SMPL-X axis-angle pose (radians) ->
        (B, V, 3) vertices and (B, 22, 3) joints, float32, in the body frame."""

    @abc.abstractmethod
    def pose_rotmat(self, shape: torch.Tensor, rotations: torch.Tensor,
                    vertex_index: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """``forward`` with the pose as (B, 22, 3, 3) rotation matrices (the axis-angle pose's
        ``roma.rotvec_to_rotmat``, same convention): differentiable in ``shape`` and
        ``rotations``, for training (no axis-angle round trip, which is ill-conditioned near pi).
        ``vertex_index`` (long, V'): return only those vertices (a backend may then skip the
        work of the others); the joints are the same either way."""

    @property
    def device(self) -> torch.device:
        return next(self.buffers()).device

    def sample_body(self, rng: np.random.Generator) -> BodySample:
        """A random body (shape, then pose, then yaw): a pure function of ``rng``."""
        gender, shape = self.sample_shape(rng)
        pose, archetype, motion = self.pose_source.sample(rng)
        yaw = float(rng.uniform(0.0, 2.0 * np.pi))
        return BodySample(self.name, gender, shape, pose, archetype, yaw, motion)

    @torch.no_grad()
    def meshes(self, bodies: list[BodySample]) -> list[BodyMesh]:
        """Posed, world-placed meshes of ``bodies``, computed in one batch with
        ``LABEL_THREADS`` intra-op threads. A batch agrees with one-by-one posing to ~1e-6 m
        (not bitwise: kernels differ with the batch size); labels use ``mesh``."""
        device = self.device
        pose = torch.as_tensor(np.stack([b.pose for b in bodies]), dtype=torch.float32,
                               device=device)
        yaw = torch.tensor([b.yaw for b in bodies], dtype=torch.float32, device=device)
        with torch_threads(LABEL_THREADS):
            vertices, joints = self(self.shape_tensor([b.shape for b in bodies]).to(device), pose)
            vertices, joints = place_in_world(vertices, joints, yaw)
        return [BodyMesh(v.cpu().numpy(), j.cpu().numpy()) for v, j in zip(vertices, joints)]

    def mesh(self, body: BodySample) -> BodyMesh:
        """Posed, world-placed mesh of one body: bitwise a function of ``body`` on one
        machine, whatever the process's thread count (posing runs on ``LABEL_THREADS``)."""
        return self.meshes([body])[0]

