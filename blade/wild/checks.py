"""Plausibility checks of a prediction on a photo: what a user should not take on trust.

Each check is ``{"name", "ok", "value", "limit", "message"}`` (JSON-ready); ``message`` says in one
line what failed and why it matters. The checks:

- ``mesh_in_front``: the share of mesh vertices closer to the camera plane than
  :data:`MIN_VERTEX_DEPTH_M` (behind or through the camera) is at most :data:`MAX_BEHIND_SHARE`.
- ``field_of_view``: the horizontal field of view ``2 atan(W / 2f)`` lies within
  :data:`FOV_RANGE_DEG` (what real lenses make, fisheyes aside).
- ``tz_in_range``: Tz lies within :data:`TZ_RANGE_M`, the distances the models were trained on.
- ``joints_on_mesh``: where a 2D source gave joints (MediaPipe's or the heatmap network's),
  their median distance to the fitted mesh's projected joints is at most
  :data:`MAX_JOINT_MISS` of the person box's longer side.
"""
from __future__ import annotations

import math

import numpy as np

MIN_VERTEX_DEPTH_M = 0.01
MAX_BEHIND_SHARE = 0.001
FOV_RANGE_DEG = (5.0, 120.0)
TZ_RANGE_M = (0.25, 10.0)
MAX_JOINT_MISS = 0.15


def _check(name: str, ok: bool, value: float, limit, message: str) -> dict:
    return {"name": name, "ok": bool(ok), "value": float(value), "limit": limit, "message": "" if ok else message}


def mesh_in_front(vertices_cam: np.ndarray) -> dict:
    share = float((np.asarray(vertices_cam)[:, 2] < MIN_VERTEX_DEPTH_M).mean())
    return _check("mesh_in_front", share <= MAX_BEHIND_SHARE, share, MAX_BEHIND_SHARE,
                  f"{100 * share:.1f} % of the mesh lies behind or through the camera: Tz or the pose is wrong")


def field_of_view(f_px: float, width: int) -> dict:
    fov = math.degrees(2 * math.atan(width / (2 * f_px)))
    low, high = FOV_RANGE_DEG
    return _check("field_of_view", low <= fov <= high, fov, list(FOV_RANGE_DEG),
                  f"a {fov:.0f} degree horizontal field of view (f = {f_px:.0f} px on {width} px) is no "
                  f"ordinary lens: the focal length is likely wrong")


def tz_in_range(tz: float) -> dict:
    low, high = TZ_RANGE_M
    return _check("tz_in_range", low <= tz <= high, tz, list(TZ_RANGE_M),
                  f"Tz {tz:.2f} m is outside the {low:g}-{high:g} m the models were trained on")


def joints_on_mesh(joints_2d: np.ndarray, source_uv: np.ndarray, source_valid: np.ndarray,
                   mask: np.ndarray) -> dict | None:
    """None when no 2D source gave joints."""
    valid = np.asarray(source_valid, bool)
    if not valid.any():
        return None
    rows, cols = np.flatnonzero(mask.any(1)), np.flatnonzero(mask.any(0))
    side = max(rows[-1] - rows[0] + 1, cols[-1] - cols[0] + 1) if rows.size else max(mask.shape)
    miss = float(np.median(np.linalg.norm(np.asarray(joints_2d)[valid] - np.asarray(source_uv)[valid], axis=1)) / side)
    return _check("joints_on_mesh", miss <= MAX_JOINT_MISS, miss, MAX_JOINT_MISS,
                  f"the fitted mesh's joints miss the detected 2D joints by {100 * miss:.0f} % of the person "
                  f"box (median): the pose does not match the photo")


def run_checks(prediction, source_uv: np.ndarray | None = None, source_valid: np.ndarray | None = None) -> list[dict]:
    """Every check of one prediction (``source_*`` in the original photo's pixels)."""
    checks = [mesh_in_front(prediction.vertices_cam), field_of_view(prediction.f_px, prediction.image_size[0]),
              tz_in_range(prediction.tz)]
    if source_uv is not None:
        joints = joints_on_mesh(prediction.joints_2d, source_uv, source_valid, prediction.mask)
        if joints is not None:
            checks.append(joints)
    return checks
