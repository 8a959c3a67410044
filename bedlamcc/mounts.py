"""Cameras worn on the body (``camera.mount: head``): the egocentric view of xR-EgoPose,
Mo2Cap2 and UnrealEgo, a camera on a cap's brim looking down at its wearer.

The mount is placed from the posed joints alone (world frame, Z up, metres): the head's up axis
``u`` is neck -> head; the torso's left axis ``l`` is right shoulder -> left shoulder, made
orthogonal to ``u``; its facing direction is ``f = l x u``. The camera sits at ``head +
forward_m f + up_m u`` and looks at the pelvis; its image rows (+y, OpenCV) point as close to
``f`` as they can, so the wearer's shoulders are at the top of the image and the feet below
them, as in those datasets. Where the camera would be closer to the skin than
``camera.min_clearance`` (a hand before the face), it moves on along ``f`` in 2 cm steps.
"""
from __future__ import annotations

import numpy as np

from bedlamcc.bodies import JOINT_NAMES, BodyMesh

CLEARANCE_STEP_M = 0.02
CLEARANCE_STEPS = 25
"""How far (25 x 2 cm) the mount may move forward to clear the skin."""


def _joint(mesh: BodyMesh, name: str) -> np.ndarray:
    return np.asarray(mesh.joints[JOINT_NAMES.index(name)], np.float64)


def head_frame(mesh: BodyMesh) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors (facing ``f``, up ``u``) of the wearer's head mount (module docstring)."""
    up = _joint(mesh, "head") - _joint(mesh, "neck")
    up /= np.linalg.norm(up)
    left = _joint(mesh, "left_shoulder") - _joint(mesh, "right_shoulder")
    left -= (left @ up) * up
    left /= np.linalg.norm(left)
    return np.cross(left, up), up


def mount_rotation(location: np.ndarray, target: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """World-to-camera rotation (OpenCV) looking from ``location`` at ``target`` with image rows
    (+y) as close to ``rows`` as possible."""
    forward = target - location
    forward /= np.linalg.norm(forward)
    down = rows - (rows @ forward) * forward
    down /= np.linalg.norm(down)
    return np.stack([np.cross(down, forward), down, forward])


def head_mount(cfg, mesh: BodyMesh, clearance) -> tuple[np.ndarray, np.ndarray, int]:
    """Camera centre (3,), world-to-camera rotation (3, 3) and the clearance steps taken, for
    ``cfg`` (a CameraConfig) on ``mesh``; ``clearance(point) -> m`` as in ``place_camera``.
    Raises RuntimeError when no step clears the skin."""
    facing, up = head_frame(mesh)
    mount = cfg.head_mount
    base = _joint(mesh, "head") + mount.forward_m * facing + mount.up_m * up
    for step in range(CLEARANCE_STEPS):
        location = base + step * CLEARANCE_STEP_M * facing
        if clearance(location) >= cfg.min_clearance:
            return location, mount_rotation(location, _joint(mesh, "pelvis"), facing), step
    raise RuntimeError(f"no head mount within {CLEARANCE_STEPS * CLEARANCE_STEP_M:.2f} m ahead of the head "
                       f"clears the body by {cfg.min_clearance} m")
