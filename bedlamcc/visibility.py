"""Per-joint visibility flags of a sample: in front of the camera, inside the image, not occluded.

Conventions (camera: OpenCV; pixels: centres on integer coordinates, so the image covers
[-0.5, W - 0.5) x [-0.5, H - 0.5)):

- ``in_front``: the joint's camera depth z > ``MIN_DEPTH_M``. Joints behind the camera still
  have a ``joints_2d`` entry (the pinhole formula mirrors them into the image): never use it.
- ``in_image``: ``in_front`` and the projection lies inside the image.
- ``visible``: ``in_image`` and not occluded. Joints sit inside the body, so the rendered
  surface always lies in front of them; a joint counts as occluded only when the surface at its
  pixel belongs to another body part than the joint's own, its parent's or its children's
  (a hand counts as the wrist's child) *and* lies more than ``OCCLUSION_TOLERANCE_M`` in front
  of the joint. Background at the pixel (depth 0) is not an occluder.
"""
from __future__ import annotations

import numpy as np

from bedlamcc.skeleton import JOINT_NAMES, JOINT_PARENTS, PART_NAMES

MIN_DEPTH_M = 0.01
"""Joints closer to the camera plane than this (metres) count as behind it."""

OCCLUSION_TOLERANCE_M = 0.10
"""How far (metres) a surface of an unrelated part may lie in front of a joint before it hides it."""


def joint_neighbourhoods(parents: tuple[int, ...], part_names: tuple[str, ...],
                         joint_names: tuple[str, ...]) -> list[set[int]]:
    """Part ids that may cover each joint without hiding it: its own, its parent's, its
    children's, and the hand of a wrist."""
    near = [{j} for j in range(len(parents))]
    for child, parent in enumerate(parents):
        if parent >= 0:
            near[child].add(parent)
            near[parent].add(child)
    for side in ("left", "right"):
        near[joint_names.index(f"{side}_wrist")].add(part_names.index(f"{side}_hand"))
    return near


NEIGHBOURHOODS = joint_neighbourhoods(JOINT_PARENTS, PART_NAMES, JOINT_NAMES)
"""``joint_neighbourhoods`` of the project's skeleton and part tables."""


def joint_flags(joints_cam: np.ndarray, joints_2d: np.ndarray, image_size, depth: np.ndarray,
                seg: np.ndarray, neighbourhoods: list[set[int]] = NEIGHBOURHOODS, lens=None
                ) -> dict[str, np.ndarray]:
    """``{"in_front", "in_image", "visible"}``, each (J,) bool, for joints (J, 3) in camera
    coordinates (m) and their projections (J, 2) px, against the rendered depth (H, W) metres
    (0 off the person) and segmentation (H, W) (0 background, part id + 1).

    Under a fisheye ``lens`` (bedlamcc.lens; None: the pinhole) ``in_front`` means inside the
    lens's field and more than ``MIN_DEPTH_M`` from the camera, and depths are distances along
    the ray, as its depth pass measures them."""
    width, height = image_size
    points = np.asarray(joints_cam, np.float64)
    uv = np.asarray(joints_2d, np.float64)
    if lens is None or lens.is_pinhole:
        z = points[:, 2]
        in_front = z > MIN_DEPTH_M
    else:
        from bedlamcc.lens import depth_along, project

        z = depth_along(points, lens)
        in_front = project(points, lens, np.eye(3), image_size)[1] & (z > MIN_DEPTH_M)
    inside = (uv[:, 0] >= -0.5) & (uv[:, 0] < width - 0.5) & (uv[:, 1] >= -0.5) & (uv[:, 1] < height - 0.5)
    in_image = in_front & inside
    visible = in_image.copy()
    for j in np.flatnonzero(in_image):
        col, row = (int(np.floor(v + 0.5)) for v in uv[j])
        surface, part = float(depth[row, col]), int(seg[row, col]) - 1
        hidden = surface > 0 and part >= 0 and part not in neighbourhoods[j] \
            and surface < z[j] - OCCLUSION_TOLERANCE_M
        visible[j] = not hidden
    return {"in_front": in_front, "in_image": in_image, "visible": visible}
