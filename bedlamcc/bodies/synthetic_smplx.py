"""A synthetic model file in SMPL-X's npz format, for tests and demos without the licensed one.

The humanoid is a tube per joint (55 joints, SMPL-X's kinematic tree and joint order) laid
along ``poses.REST_JOINTS`` plus made-up jaw, eye and finger joints; each tube is skinned to
its joint alone, the joint regressor averages the tube's first ring (so it returns the joint
positions exactly), shape direction 0 scales the body, the other shape and all pose
directions are small random arrays. About 660 vertices; every SMPL-X npz key that ``smplx``
reads is present with SMPL-X's shapes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bedlamcc.bodies.base import JOINT_NAMES, JOINT_PARENTS
from bedlamcc.bodies.poses import REST_JOINTS

_FINGERS = ("index", "middle", "pinky", "ring", "thumb")  # SMPL-X's order
# Finger base offset from the wrist (left hand, metres) and the finger's forward spread.
_FINGER_BASE = {"index": (0.09, 0.025), "middle": (0.095, 0.008), "pinky": (0.08, -0.028),
                "ring": (0.09, -0.01), "thumb": (0.03, 0.04)}
_RING = 6


def _joints() -> tuple[list[str], list[int], np.ndarray]:
    """Names, parents and (55, 3) rest positions of the synthetic SMPL-X skeleton."""
    names, parents = list(JOINT_NAMES), list(JOINT_PARENTS)
    head = names.index("head")
    positions = list(REST_JOINTS)
    for name, offset in (("jaw", (0.0, 0.02, 0.06)), ("left_eye", (0.03, 0.08, 0.08)),
                         ("right_eye", (-0.03, 0.08, 0.08))):
        names.append(name)
        parents.append(head)
        positions.append(REST_JOINTS[head] + offset)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        wrist = names.index(f"{side}_wrist")
        for finger in _FINGERS:
            reach, spread = _FINGER_BASE[finger]
            for k in range(3):
                names.append(f"{side}_{finger}{k + 1}")
                parents.append(wrist if k == 0 else len(names) - 2)
                positions.append(REST_JOINTS[wrist] + (sign * (reach + 0.025 * k), 0.0, spread))
    return names, parents, np.array(positions)


def _segment_end(j: int, names: list[str], parents: list[int], positions: np.ndarray):
    """Far end of joint ``j``'s tube: its main child, or a tip beyond a leaf joint."""
    main_child = {"pelvis": "spine1", "spine3": "neck", "left_wrist": "left_middle1",
                  "right_wrist": "right_middle1"}
    children = [c for c, p in enumerate(parents) if p == j]
    if names[j] in main_child:
        return positions[names.index(main_child[names[j]])]
    if names[j] == "head":
        return positions[j] + (0.0, 0.2, 0.0)
    if len(children) == 1:
        return positions[children[0]]
    bone = positions[j] - positions[parents[j]]
    return positions[j] + bone / np.linalg.norm(bone) * max(0.5 * np.linalg.norm(bone), 0.02)


def _radius(name: str) -> float:
    table = {"pelvis": 0.11, "spine": 0.11, "neck": 0.05, "head": 0.08, "collar": 0.04,
             "shoulder": 0.045, "elbow": 0.04, "wrist": 0.035, "hip": 0.07, "knee": 0.05,
             "ankle": 0.04, "foot": 0.03, "jaw": 0.03, "eye": 0.012}
    return next((r for key, r in table.items() if key in name), 0.008)


def _tube(start: np.ndarray, end: np.ndarray, radius: float) -> np.ndarray:
    """(2 * _RING, 3) vertices: a ring around ``start`` then one around ``end``."""
    axis = (end - start) / np.linalg.norm(end - start)
    helper = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u)
    w = np.cross(axis, u)
    angles = np.linspace(0.0, 2.0 * np.pi, _RING, endpoint=False)
    ring = radius * (np.cos(angles)[:, None] * u + np.sin(angles)[:, None] * w)
    return np.concatenate([start + ring, end + ring])


def _tube_faces(base: int) -> list[tuple[int, int, int]]:
    """Side and cap triangles of the tube whose vertices start at ``base``."""
    faces = []
    for k in range(_RING):
        a, b = base + k, base + (k + 1) % _RING
        faces += [(a, b, b + _RING), (a, b + _RING, a + _RING)]
    for k in range(1, _RING - 1):
        faces += [(base, base + k + 1, base + k),
                  (base + _RING, base + _RING + k, base + _RING + k + 1)]
    return faces


def write_synthetic_smplx(path: str | Path, seed: int = 0) -> Path:
    """Write the synthetic SMPL-X npz to ``path`` (deterministic for a seed); returns it."""
    rng = np.random.default_rng(seed)
    names, parents, joints = _joints()
    n_joints, per = len(names), 2 * _RING
    vertices, faces = [], []
    for j, name in enumerate(names):
        vertices.append(_tube(joints[j], _segment_end(j, names, parents, joints), _radius(name)))
        faces += _tube_faces(j * per)
    v_template = np.concatenate(vertices)
    n_vertices = len(v_template)
    owner = np.repeat(np.arange(n_joints), per)
    weights = np.eye(n_joints)[owner]
    regressor = np.zeros((n_joints, n_vertices))
    for j in range(n_joints):
        regressor[j, j * per:j * per + _RING] = 1.0 / _RING
    shapedirs = rng.normal(0.0, 0.003, (n_vertices, 3, 20))
    shapedirs[:, :, 0] = 0.05 * v_template
    bary = rng.uniform(0.1, 1.0, (51, 3))
    np.savez(
        path, v_template=v_template, f=np.array(faces, np.uint32), J_regressor=regressor,
        weights=weights, kintree_table=np.array([[2**32 - 1] + parents[1:], range(n_joints)],
                                                 np.int64),
        shapedirs=shapedirs, posedirs=rng.normal(0.0, 1e-4, (n_vertices, 3, 9 * (n_joints - 1))),
        hands_componentsl=np.linalg.qr(rng.normal(size=(45, 45)))[0],
        hands_componentsr=np.linalg.qr(rng.normal(size=(45, 45)))[0],
        hands_meanl=rng.normal(0.0, 0.1, 45), hands_meanr=rng.normal(0.0, 0.1, 45),
        lmk_faces_idx=rng.integers(0, len(faces), 51),
        lmk_bary_coords=bary / bary.sum(1, keepdims=True))
    return Path(path)
