"""The lifter's input: 2D joints and their validity, normalised to the joints' own box, and
the corruption that makes drawn joints err the way detected ones do.

Convention: ``uv`` (22, 2) pixels (centres on integers, ``bedlamcc.visibility``), ``valid``
(22,) bool (a joint the 2D source gives; invalid rows are ignored whatever they hold). The box
is that of the valid joints: centre ``c`` (2,) and size ``s`` = the larger side (px, at least
:data:`MIN_BOX_PX`). Normalised joints are ``(uv - c) / s`` (so within [-0.5, 0.5]) and 0 where
invalid. No intrinsics enter: the same input comes from a render and from a photo of unknown
focal length.
"""
from __future__ import annotations

import numpy as np
import torch
from pydantic import Field

from bedlamcc.config.base import Strict
from bedlamcc.skeleton import JOINT_NAMES
from blade.keypoints.joints import SOURCE_JOINTS, twin_pairs  # noqa: F401  (SOURCE_JOINTS re-exported)

MIN_BOX_PX = 1.0
"""Smallest box side (px): one valid joint, or all on one point, still normalises."""

LIMBS: tuple[tuple[str, ...], ...] = tuple(
    tuple(f"{side}_{joint}" for joint in chain) for side in ("left", "right")
    for chain in (("elbow", "wrist"), ("knee", "ankle", "foot")))
"""Chains a detector loses together (an arm below the shoulder, a leg below the hip)."""
LIMB_INDEX = [np.array([JOINT_NAMES.index(name) for name in limb]) for limb in LIMBS]
TWIN_PAIRS = twin_pairs(JOINT_NAMES)
"""(P, 2) indices in ``JOINT_NAMES`` of each left joint and its right twin."""


class JointNoiseConfig(Strict):
    """How training corrupts the 2D joints (per example, drawn from its generator): Gaussian
    jitter with a standard deviation drawn in [0, ``jitter``] x the box size; each joint
    dropped with a probability drawn in [0, ``drop``]; with probability ``limb_drop`` one whole
    limb (:data:`LIMBS`) dropped; each joint, with a probability drawn in [0, ``outlier``],
    displaced by ``outlier_size`` x the box in a random direction (a joint found on the wrong
    limb); with probability ``frame``, a photographer's framing: the joints below a line drawn
    at U(0.25, 1) of the box's height from its top are dropped (a portrait cut at the chest or
    the waist at any distance, where the generator's renders are cut only at close range); each
    left/right twin pair of joints (:data:`TWIN_PAIRS`) exchanged with a probability drawn in
    [0, ``swap``] (a detector confusing left and right). Drawing each level per example mixes
    clean and badly detected inputs. The defaults follow the heatmap network's errors on
    cpu-study-val (median 6 % of the box, 12 % of joints off by more than 20 %, recall 82 %;
    ``docs/results/lifter.md``); ``frame`` and ``swap`` are 0 unless set."""

    jitter: float = Field(0.06, ge=0, le=0.5)
    drop: float = Field(0.25, ge=0, le=1)
    limb_drop: float = Field(0.15, ge=0, le=1)
    outlier: float = Field(0.2, ge=0, le=1)
    outlier_size: float = Field(0.3, ge=0, le=2)
    frame: float = Field(0.0, ge=0, le=1)
    swap: float = Field(0.0, ge=0, le=1)


def joint_box(uv: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """(3,) float: centre x, centre y and size (px) of the valid joints' box; (0, 0, 1) if none."""
    if not valid.any():
        return np.array([0.0, 0.0, 1.0])
    points = np.asarray(uv, np.float64)[valid]
    low, high = points.min(0), points.max(0)
    return np.array([*(low + high) / 2, max(float((high - low).max()), MIN_BOX_PX)])


def normalise(uv: np.ndarray, valid: np.ndarray, box: np.ndarray) -> np.ndarray:
    """(22, 2) float32 box-normalised joints, 0 where invalid."""
    out = (np.asarray(uv, np.float64) - box[:2]) / box[2]
    return np.where(valid[:, None], out, 0.0).astype(np.float32)


def corrupt(uv: np.ndarray, valid: np.ndarray, cfg: JointNoiseConfig, rng: np.random.Generator
            ) -> tuple[np.ndarray, np.ndarray]:
    """(uv, valid) as a detector might give them (see :class:`JointNoiseConfig`)."""
    uv, valid = np.asarray(uv, np.float64).copy(), np.asarray(valid, bool).copy()
    size = joint_box(uv, valid)[2]
    uv += rng.normal(0.0, rng.uniform(0.0, cfg.jitter) * size, uv.shape)
    outliers = rng.random(len(uv)) < rng.uniform(0.0, cfg.outlier)
    angle = rng.uniform(0.0, 2 * np.pi, len(uv))
    uv[outliers] += (cfg.outlier_size * size * np.stack([np.cos(angle), np.sin(angle)], -1))[outliers]
    if cfg.swap > 0:
        pairs = TWIN_PAIRS[rng.random(len(TWIN_PAIRS)) < rng.uniform(0.0, cfg.swap)]
        uv[pairs] = uv[pairs[:, ::-1]]
        valid[pairs] = valid[pairs[:, ::-1]]
    valid &= rng.random(len(uv)) >= rng.uniform(0.0, cfg.drop)
    if rng.random() < cfg.limb_drop:
        valid[LIMB_INDEX[int(rng.integers(len(LIMB_INDEX)))]] = False
    if cfg.frame > 0 and rng.random() < cfg.frame and valid.any():
        top, bottom = uv[valid, 1].min(), uv[valid, 1].max()
        valid &= uv[:, 1] <= top + rng.uniform(0.25, 1.0) * (bottom - top)
    return uv, valid


def lifter_input(uv: np.ndarray, valid: np.ndarray) -> dict[str, torch.Tensor]:
    """``joints_2d`` (22, 2) normalised, ``visibility`` (22,) float 0/1 and ``box`` (3,) px."""
    valid = np.asarray(valid, bool)
    box = joint_box(uv, valid)
    return {"joints_2d": torch.from_numpy(normalise(uv, valid, box)),
            "visibility": torch.from_numpy(valid.astype(np.float32)),
            "box": torch.tensor(box, dtype=torch.float32)}
