"""Anny backend: the free Anny body model (PyPI ``anny``) posed with SMPL-X-convention poses.

Anny's frame is the body frame already (x: body's left, y: backward, z: up, metres). Its rig
has 104 bones; the 22 SMPL-X joints map onto them by name (``ANNY_BONES``). A mapped bone
takes its joint's rotation, every other bone (twist, toe, finger, eye bones, the lower
spine05 and spine03, neck02/03, shoulder01) keeps its reference orientation relative to its
parent (Anny's fixed reference, within a few degrees of any body's rest orientation), so a
SMPL-X joint's rotation moves everything Anny hangs below that bone. The joint
position is the mapped bone's head (the mean of the five toe bases for the foot joints); the
pelvis is the root bone's head, midway between the hips.

Posing uses Anny's ``local-ref`` parameterisation, where each bone's delta is a rotation
relative to its rest pose in world-aligned axes, i.e. SMPL's convention up to the frame
change ``SMPLX_TO_BODY`` and the rest pose: SMPL-X rests in a T-pose, Anny in an A-pose with
bent elbows. The arm joints therefore carry rest offsets Q (the rotation taking the T-pose
segment direction, +-x, onto Anny's rest segment direction, measured on Anny's template body)
and a joint with parent p gets ``D = Q_p R Q^T``, so that each segment reaches the same world
direction as SMPL-X's would under the same pose.

Parts: a bone's part is that of the nearest mapped bone up its chain, the finger and
metacarpal bones being the hand parts; a vertex takes the part of its largest-weight bone.
``uv`` is face-corner (F, 3, 2) from Anny's texture coordinates.
"""

from __future__ import annotations

import contextlib
import functools

import numpy as np
import roma
import torch

from bedlamcc.bodies.base import JOINT_NAMES, JOINT_PARENTS, PART_NAMES, SMPLX_TO_BODY, BodyModel
from bedlamcc.config.body import AnnyConfig

_TOES = ("toe1-1", "toe2-1", "toe3-1", "toe4-1", "toe5-1")


def _sided(side: str) -> dict[str, tuple[str, ...]]:
    s = side[0].upper()
    return {f"{side}_hip": (f"upperleg01.{s}",), f"{side}_knee": (f"lowerleg01.{s}",),
            f"{side}_ankle": (f"foot.{s}",), f"{side}_foot": tuple(f"{t}.{s}" for t in _TOES),
            f"{side}_collar": (f"clavicle.{s}",), f"{side}_shoulder": (f"upperarm01.{s}",),
            f"{side}_elbow": (f"lowerarm01.{s}",), f"{side}_wrist": (f"wrist.{s}",)}


ANNY_BONES: dict[str, tuple[str, ...]] = {
    "pelvis": ("root",), "spine1": ("spine04",), "spine2": ("spine02",), "spine3": ("spine01",),
    "neck": ("neck01",), "head": ("head",), **_sided("left"), **_sided("right"),
}
"""SMPL-X joint -> the Anny bones that take its rotation (and whose heads give its position)."""

# Arm segments with a rest offset: joint -> (bone at the segment's far end, T-pose direction).
_ARM_SEGMENTS = {
    f"{side}_{joint}": (f"{far}.{side[0].upper()}", sign)
    for side, sign in (("left", 1.0), ("right", -1.0))
    for joint, far in (("shoulder", "lowerarm01"), ("elbow", "wrist"), ("wrist", "finger3-1"))
}


@functools.lru_cache(maxsize=1)
def load_anny() -> torch.nn.Module:
    """The Anny model (default rig and triangulated topology), float32, built once per
    process. The first construction on a machine builds Anny's cache (~800 MB) under
    ``ANNY_CACHE_DIR`` (default ~/.cache/anny; bedlamcc.bodies.anny_cache makes that seconds
    rather than ~100 s); later ones load it in under a second.

    Skinning is Anny's dense linear blend skinning in torch (``"lbs"``), not its default NVIDIA
    Warp kernel: the same vertices to 2.4e-7 m and as fast for one mesh (10 ms), 7 % slower for
    a training batch (64 bodies, 1,024 vertices, forward and backward: 75 against 70 ms), but a
    process no longer imports Warp (0.5-0.7 s at every start of a render worker or CLI),
    compiles its kernel on a fresh machine (3.7 s) or prints Warp's banner and its CUDA-driver
    warning."""
    import anny

    from bedlamcc.bodies.anny_cache import faster_blend_shapes

    with faster_blend_shapes():  # only a first use builds blend shapes: in seconds, not ~100 s
        return anny.Anny(pose_parameterization="local-ref", skinning_method="lbs").to(torch.float32).eval()


def _bone_parts(labels: list[str], parents: list[int]) -> np.ndarray:
    """Part id of every Anny bone (see the module docstring)."""
    mapped = {bone: JOINT_NAMES.index(j) for j, bones in ANNY_BONES.items() for bone in bones}
    hand = {"wrist.L": PART_NAMES.index("left_hand"), "wrist.R": PART_NAMES.index("right_hand")}
    parts = np.zeros(len(labels), np.uint8)
    for b, label in enumerate(labels):
        chain = b
        while labels[chain] not in mapped:
            chain = parents[chain]
        ancestor = labels[chain]
        parts[b] = hand[ancestor] if ancestor in hand and chain != b else mapped[ancestor]
    return parts


def _min_rotation(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """(..., 3, 3) smallest rotations taking unit vectors ``a`` onto unit vectors ``b``."""
    axis = torch.linalg.cross(a, b)
    angle = torch.atan2(axis.norm(dim=-1), (a * b).sum(-1))
    return roma.rotvec_to_rotmat(axis / axis.norm(dim=-1, keepdim=True).clamp_min(1e-12)
                                 * angle[..., None])


PER_VERTEX_TABLES = (("template_vertices", 0), ("blendshapes", 1), ("vertex_bone_weights", 0),
                     ("vertex_bone_indices", 0), ("dense_vertex_bone_weights", 0))
"""Anny's per-vertex buffers and their vertex axis: what a vertex subset cuts (those the
instance has: the dense weight table exists where Anny's ``lbs`` is dense, as in 0.6.2)."""


class AnnyBodyModel(BodyModel):
    """Anny bodies with phenotypes from ``AnnyConfig`` and poses from ``pose_source``.
    ``forward`` takes (B, 6) phenotypes in ``phenotype_labels`` order."""

    name = "anny"

    def __init__(self, cfg: AnnyConfig, pose_source) -> None:
        super().__init__(pose_source)
        self.cfg = cfg
        self.anny = load_anny()
        labels, parents = list(self.anny.bone_labels), list(self.anny.bone_parents)
        self.phenotype_labels = tuple(self.anny.phenotype_labels)
        self.bone_count = len(labels)
        faces = self.anny.faces
        if faces.shape[1] != 3:
            faces = self.anny.get_triangular_faces()
        self.faces = faces.cpu().numpy().astype(np.int32)
        self.uv = self.anny.texture_coordinates[self.anny.face_texture_coordinate_indices] \
            .cpu().numpy().astype(np.float32)
        weights = self.anny.vertex_bone_weights.cpu().numpy()
        bones = self.anny.vertex_bone_indices.cpu().numpy()
        dominant = bones[np.arange(len(bones)), weights.argmax(1)]
        self.vertex_part = _bone_parts(labels, parents)[dominant]
        self._init_bone_tables(labels)
        self._subset_key, self._subset = None, {}

    def _init_bone_tables(self, labels: list[str]) -> None:
        """Index tables from joints to bones, the joint-averaging matrix and rest offsets."""
        pairs = [(j, labels.index(bone)) for j, name in enumerate(JOINT_NAMES)
                 for bone in ANNY_BONES[name]]
        joint_of_bone, bone_index = (torch.tensor(x) for x in zip(*pairs))
        self.register_buffer("joint_of_bone", joint_of_bone, persistent=False)
        self.register_buffer("bone_index", bone_index, persistent=False)
        average = torch.zeros(22, self.bone_count)
        average[joint_of_bone, bone_index] = 1.0
        self.register_buffer("joint_average", average / average.sum(1, keepdim=True),
                             persistent=False)
        heads = self.anny.template_bone_heads.float()
        offsets = torch.eye(3).repeat(22, 1, 1)
        for joint, (far, sign) in _ARM_SEGMENTS.items():
            near = heads[labels.index(ANNY_BONES[joint][0])]
            direction = heads[labels.index(far)] - near
            offsets[JOINT_NAMES.index(joint)] = _min_rotation(
                torch.tensor([sign, 0.0, 0.0]), direction / direction.norm())
        self.register_buffer("rest_offsets", offsets, persistent=False)
        self.register_buffer("smplx_to_body", torch.tensor(SMPLX_TO_BODY, dtype=torch.float32),
                             persistent=False)
        self.register_buffer("parent_index", torch.tensor([max(p, 0) for p in JOINT_PARENTS]),
                             persistent=False)

    def sample_shape(self, rng: np.random.Generator) -> tuple[str, dict]:
        cfg = self.cfg
        female = bool(rng.random() < cfg.female_probability)
        spread = rng.uniform(0.0, cfg.gender_spread)
        shape = {}
        for label in self.phenotype_labels:
            if label == "gender":
                shape[label] = float(1.0 - spread if female else spread)
            else:
                shape[label] = float(rng.uniform(*getattr(cfg, label)))
        return ("female" if female else "male"), shape

    def shape_tensor(self, shapes: list[dict]) -> torch.Tensor:
        return torch.tensor([[s[label] for label in self.phenotype_labels] for s in shapes],
                            dtype=torch.float32)

    def bone_deltas(self, rotations: torch.Tensor) -> torch.Tensor:
        """(B, 104, 4, 4) Anny ``local-ref`` deltas for a (B, 22, 3, 3) SMPL-X pose given as
        rotation matrices."""
        c = self.smplx_to_body
        rot = c @ rotations @ c.T
        q = self.rest_offsets  # the root counts as its own parent; its offset is the identity
        rot = q[self.parent_index] @ rot @ q.transpose(-1, -2)
        deltas = torch.eye(4, dtype=rot.dtype, device=rot.device).repeat(
            len(rot), self.bone_count, 1, 1)
        deltas[:, self.bone_index, :3, :3] = rot[:, self.joint_of_bone]
        return deltas

    def forward(self, shape: torch.Tensor, pose: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.pose_rotmat(shape, roma.rotvec_to_rotmat(pose))

    def pose_rotmat(self, shape: torch.Tensor, rotations: torch.Tensor,
                    vertex_index: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """With ``vertex_index``, Anny blends and skins only those vertices (its bones have
        blend shapes of their own, so the joints do not need the others): at 1,024 of the
        13,718 vertices a training step's body model costs about a fifth."""
        deltas = self.bone_deltas(rotations)
        with self._only_vertices(vertex_index):
            out = self.anny(pose_parameters=deltas, phenotype_kwargs=shape)
        joints = self.joint_average @ out["bone_poses"][:, :, :3, 3]
        return out["vertices"], joints

    @contextlib.contextmanager
    def _only_vertices(self, vertex_index: torch.Tensor | None):
        """Anny's per-vertex tables cut to ``vertex_index`` for the duration (nothing if None)."""
        if vertex_index is None:
            yield
            return
        anny = self.anny
        originals = {name: getattr(anny, name) for name, _ in PER_VERTEX_TABLES if hasattr(anny, name)}
        key = (vertex_index.data_ptr(), len(vertex_index), str(vertex_index.device))
        if self._subset_key != key:
            self._subset = {name: originals[name].index_select(axis, vertex_index.to(originals[name].device))
                            for name, axis in PER_VERTEX_TABLES if name in originals}
            self._subset_key = key
        try:
            for name, table in self._subset.items():
                setattr(anny, name, table)
            yield
        finally:
            for name, table in originals.items():
                setattr(anny, name, table)
