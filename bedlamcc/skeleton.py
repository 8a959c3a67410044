"""The skeleton and part tables every module shares (numpy only: importing it is cheap).

Joints: the 22 SMPL-X body joints in SMPL-X order; parts: those joints plus the two hands.
Frames: see ``bedlamcc.bodies.base`` (``SMPLX_TO_BODY`` turns SMPL-X's y-up body frame into
the z-up body frame).
"""
from __future__ import annotations

import numpy as np

JOINT_NAMES: tuple[str, ...] = (
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2",
    "left_ankle", "right_ankle", "spine3", "left_foot", "right_foot", "neck",
    "left_collar", "right_collar", "head", "left_shoulder", "right_shoulder",
    "left_elbow", "right_elbow", "left_wrist", "right_wrist",
)
"""The 22 SMPL-X body joints, in SMPL-X order."""

JOINT_PARENTS: tuple[int, ...] = (
    -1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19,
)
"""Parent index of each ``JOINT_NAMES`` joint in the SMPL-X kinematic tree (-1: root)."""

SPINE_CHAIN: tuple[str, ...] = ("pelvis", "spine1", "spine2", "spine3", "neck", "head")
"""Joints the camera may look at (SMPL-X joints 0, 3, 6, 9, 12, 15)."""

PART_NAMES: tuple[str, ...] = JOINT_NAMES + ("left_hand", "right_hand")
"""The 24 body parts (ids 0..23): a vertex's part is that of its largest skinning weight."""

SMPLX_TO_BODY = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
"""Rotation from the SMPL-X body frame (y up, z forward) to the body frame (z up, -y forward)."""
