"""Evaluation metrics of BLADE (paper Sec. 4), batched over a leading axis B.

Inputs are numpy arrays or torch tensors; outputs are float64 torch tensors of shape (B,) (one
value per sample; average them for a table).  Lengths are in metres in, and in the unit named by
each function out.  Joint sets: the 22 SMPL-X body joints of ``bedlamcc.bodies.JOINT_NAMES``
(pelvis first), or any set whose root (pelvis) index is given.  Camera quantities follow
docs/CONTRACTS.md: ``T`` the pelvis in camera coordinates (OpenCV), ``Tz = T[2]``, ``f`` in px.

The hard mask rasterisers used to score cameras (:func:`rasterize_mask`,
:func:`rasterize_parts`) live in :mod:`blade.geometry.rasterize` and are re-exported here.
"""

from __future__ import annotations

import numpy as np
import torch

from blade.geometry.rasterize import rasterize_mask, rasterize_parts

__all__ = [
    "depth_error",
    "inverse_depth_error",
    "translation_xy_error",
    "focal_error",
    "procrustes_align",
    "mpjpe",
    "pa_mpjpe",
    "pve",
    "mask_iou_percent",
    "part_iou",
    "rasterize_mask",
    "rasterize_parts",
]


def _t(x):
    return torch.as_tensor(x, dtype=torch.float64)


def depth_error(tz, tz_gt):
    """E_Tz = |Tz - Tz_gt| (m); tz, tz_gt (B,) pelvis depths in m."""
    return (_t(tz) - _t(tz_gt)).abs()


def inverse_depth_error(tz, tz_gt):
    """E_1/Tz = |1/Tz - 1/Tz_gt| (1/m); tz, tz_gt (B,) m."""
    return (1.0 / _t(tz) - 1.0 / _t(tz_gt)).abs()


def translation_xy_error(T, T_gt):
    """E_Txy = ||Txy - Txy_gt||_2 (m); T, T_gt (B, 3) pelvis positions in camera coordinates."""
    return (_t(T)[..., :2] - _t(T_gt)[..., :2]).norm(dim=-1)


def focal_error(f, f_gt):
    """E_f = 100 |f - f_gt| / f_gt in percent (as the paper reports it); f, f_gt (B,) px (or any
    common unit)."""
    f_gt = _t(f_gt)
    return 100.0 * (_t(f) - f_gt).abs() / f_gt


def procrustes_align(X, Y):
    """Similarity-align X to Y per sample: ``argmin_{s, R, t} sum ||s R x_i + t - y_i||^2``.

    X, Y (B, N, 3).  Umeyama's closed form (SVD of the cross-covariance, reflection excluded).
    Returns the aligned X (B, N, 3).
    """
    X, Y = _t(X), _t(Y)
    mx, my = X.mean(dim=1, keepdim=True), Y.mean(dim=1, keepdim=True)
    X0, Y0 = X - mx, Y - my
    U, S, Vh = torch.linalg.svd(X0.transpose(1, 2) @ Y0)
    d = torch.sign(torch.linalg.det(Vh.transpose(1, 2) @ U.transpose(1, 2)))
    D = torch.ones_like(S)
    D[:, -1] = d
    R = Vh.transpose(1, 2) @ torch.diag_embed(D) @ U.transpose(1, 2)
    s = (S * D).sum(dim=1) / X0.pow(2).sum(dim=(1, 2))
    return s[:, None, None] * X0 @ R.transpose(1, 2) + my


def _mean_distance_mm(A, B):
    return 1000.0 * (A - B).norm(dim=-1).mean(dim=-1)


def mpjpe(joints, joints_gt, root=0):
    """MPJPE (mm): mean joint distance after subtracting each skeleton's root (pelvis) joint.

    joints, joints_gt (B, J, 3) m; root the pelvis index (0 for ``JOINT_NAMES``).
    """
    J, G = _t(joints), _t(joints_gt)
    return _mean_distance_mm(J - J[:, root : root + 1], G - G[:, root : root + 1])


def pa_mpjpe(joints, joints_gt):
    """PA-MPJPE (mm): mean joint distance after per-sample Procrustes similarity alignment
    (scale, rotation, translation) of the prediction to the ground truth; joints (B, J, 3) m."""
    G = _t(joints_gt)
    return _mean_distance_mm(procrustes_align(joints, G), G)


def pve(vertices, vertices_gt, pelvis, pelvis_gt):
    """PVE (mm): mean vertex distance, each mesh relative to its own pelvis.

    vertices, vertices_gt (B, V, 3) m (same topology); pelvis, pelvis_gt (B, 3) m.
    """
    return _mean_distance_mm(_t(vertices) - _t(pelvis)[:, None], _t(vertices_gt) - _t(pelvis_gt)[:, None])


def mask_iou_percent(pred, gt):
    """Person-mask IoU (percent, 0..100) = |pred & gt| / |pred | gt|; pred, gt (..., H, W) bool.

    Two empty masks score 100.  mIoU is the mean over samples.
    """
    pred, gt = torch.as_tensor(pred, dtype=torch.bool), torch.as_tensor(gt, dtype=torch.bool)
    inter = (pred & gt).sum(dim=(-2, -1)).double()
    union = (pred | gt).sum(dim=(-2, -1)).double()
    return torch.where(union > 0, 100.0 * inter / union.clamp_min(1), torch.full_like(union, 100.0))


def part_iou(pred, gt, n_parts=24):
    """Body-part IoU (percent, 0..100) per sample, the per-sample term of P-mIoU.

    pred, gt (B, H, W) integer part maps: 0 background, ``part + 1`` on the body (1..n_parts).
    For each sample, the IoU of every part ``k = 1..n_parts`` whose union
    ``|pred == k| + |gt == k| - |pred == k & gt == k|`` is non-empty is computed, and these IoUs
    are averaged with equal weight (parts absent from both maps are skipped; background is never
    scored).  P-mIoU is the mean of this value over samples.
    """
    pred = torch.as_tensor(np.array(pred, dtype=np.int64)).flatten(1)  # copies read-only inputs
    gt = torch.as_tensor(np.array(gt, dtype=np.int64)).flatten(1)
    B, n = len(pred), n_parts + 1
    offset = n * torch.arange(B)[:, None]

    def count(labels):
        return torch.bincount((labels + offset).flatten(), minlength=B * n).view(B, n)[:, 1:].double()

    inter = count(torch.where(pred == gt, gt, torch.zeros_like(gt)))
    union = count(pred) + count(gt) - inter
    present = union > 0
    iou = torch.where(present, inter / union.clamp_min(1), torch.zeros_like(union))
    return 100.0 * iou.sum(dim=1) / present.sum(dim=1).clamp_min(1)


DEPTH_BANDS = ((0.1, 0.3), (0.3, 0.6), (0.6, 1.2), (1.2, 3.0), (3.0, 10.0))
"""Bands of true Tz (m) that every report splits its errors by (the last includes 10 m)."""


def band_masks(tz_gt: np.ndarray) -> dict[str, np.ndarray]:
    """Boolean masks of the samples in each depth band (plus "all"), keyed "lo-hi" in metres."""
    masks = {"all": np.ones_like(tz_gt, dtype=bool)}
    for low, high in DEPTH_BANDS:
        upper = tz_gt <= high if high == DEPTH_BANDS[-1][1] else tz_gt < high
        masks[f"{low:g}-{high:g}"] = (tz_gt >= low) & upper
    return masks
