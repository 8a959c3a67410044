"""Focal length and translation from 3D joints and their 2D positions (perspective-n-point with
an unknown focal length, the rotation known): the camera the lifted body implies.

Given pelvis-relative joints ``X`` (J, 3) in camera axes (m; the lifter's output: the root
rotation is in the camera frame), their pixels ``uv`` (J, 2) and the principal point ``c``,
a pinhole camera with focal ``f`` (px) and the pelvis at ``T`` (m) satisfies, per joint,

    f X + f Tx - (u - cx) Tz = (u - cx) Z,    f Y + f Ty - (v - cy) Tz = (v - cy) Z,

linear in ``(f, f Tx, f Ty, Tz)``: one least-squares solve. Perspective separates ``f`` from
``Tz`` only through the joints' depth spread (a body far away gives only f / Tz); a prior on
``Tz`` (``tz_prior`` (m) with weight ``prior_weight``, e.g. Tz from the joints' layout) and one on
``f`` (``f_prior`` (px) with ``f_weight``, e.g. a photo's usual lens) add the rows
``w s (Tz - Tz_prior) / Tz_prior = 0`` and ``w s (f - f_prior) / f_prior = 0``, where ``s``
is what a relative change of Tz (or f) moves the joint rows by, so they decide when the joints
cannot and a weight of 1 trusts a prior as much as all the joints' perspective together.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MIN_TZ = 0.05
"""A solution with the pelvis nearer than this (m), or a focal length <= 0, is no solution."""


@dataclass
class PnPCamera:
    """The solved camera: focal length ``f`` (px), pelvis ``T`` (3,) m in camera coordinates,
    and the RMS reprojection error (px) of the joints it was solved from."""

    f: float
    T: np.ndarray
    rms_px: float

    @property
    def tz(self) -> float:
        return float(self.T[2])


def solve_focal_translation(joints: np.ndarray, uv: np.ndarray, valid: np.ndarray,
                            principal_point: tuple[float, float], tz_prior: float | None = None,
                            prior_weight: float = 0.0, f_prior: float | None = None,
                            f_weight: float = 0.0) -> PnPCamera | None:
    """The camera of the docstring from the ``valid`` joints (at least 3), or None when the
    solve is degenerate or puts the body behind the camera."""
    valid = np.asarray(valid, bool)
    if valid.sum() < 3:
        return None
    X = np.asarray(joints, np.float64)[valid]
    d = np.asarray(uv, np.float64)[valid] - np.asarray(principal_point, np.float64)
    n = len(X)
    rows = np.zeros((2 * n, 4))
    rows[:n, 0], rows[:n, 1], rows[:n, 3] = X[:, 0], 1.0, -d[:, 0]
    rows[n:, 0], rows[n:, 2], rows[n:, 3] = X[:, 1], 1.0, -d[:, 1]
    rhs = np.concatenate([d[:, 0] * X[:, 2], d[:, 1] * X[:, 2]])
    sensitivity = np.sqrt(n) * np.abs(d).mean()  # of the joint rows to Tz (px), per metre
    if tz_prior is not None and prior_weight > 0:
        scale = prior_weight * sensitivity  # a relative change of Tz moves the rows by d Tz
        rows = np.vstack([rows, [0.0, 0.0, 0.0, scale]])
        rhs = np.append(rhs, scale * tz_prior)
    if f_prior is not None and f_weight > 0:
        scale = f_weight * np.sqrt(n) * np.abs(X[:, :2]).mean()  # a relative change of f moves them by f X
        rows = np.vstack([rows, [scale, 0.0, 0.0, 0.0]])
        rhs = np.append(rhs, scale * f_prior)
    solution, *_ = np.linalg.lstsq(rows, rhs, rcond=None)
    f, a, b, tz = solution
    if not (np.isfinite(solution).all() and f > 0 and tz > MIN_TZ):
        return None
    T = np.array([a / f, b / f, tz])
    return PnPCamera(float(f), T, reprojection_rms(X, d, f, T))


def reprojection_rms(X: np.ndarray, d: np.ndarray, f: float, T: np.ndarray) -> float:
    """RMS pixel distance between ``f (X + T)_xy / (X + T)_z`` and ``d`` (principal-point relative)."""
    P = X + T
    z = np.maximum(P[:, 2], 1e-6)
    return float(np.sqrt((((f * P[:, :2] / z[:, None]) - d) ** 2).sum(1).mean()))
