"""The body model's fixed topology as stored with a dataset (``topology.npz``)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from bedlamcc.bodies import JOINT_NAMES, PART_NAMES


def face_parts(faces: np.ndarray, vertex_part: np.ndarray) -> np.ndarray:
    """Part id per triangle: the part two or three of its vertices share, else its first
    vertex's part."""
    parts = np.asarray(vertex_part)[np.asarray(faces)]
    return np.where(parts[:, 1] == parts[:, 2], parts[:, 1], parts[:, 0]).astype(np.int32)


def save_topology(path: Path, body_model) -> None:
    """faces (F,3) int32, vertex_part (V,) uint8, joint_names, part_names, model name."""
    np.savez(path, faces=np.asarray(body_model.faces, np.int32),
             vertex_part=np.asarray(body_model.vertex_part, np.uint8),
             joint_names=np.array(JOINT_NAMES), part_names=np.array(PART_NAMES),
             model=np.array(body_model.name))
