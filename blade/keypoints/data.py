"""Heatmap-network examples: the person crop of a rendered sample and its joints' heatmaps.

One example: ``image`` (3, S, S) in [0, 1], the box of the person mask x ``bbox_scale``
(:func:`blade.data.crops.person_box`; jittered, mirrored, rotated (:func:`rotate_crop`) and
photometrically augmented in training); ``heatmaps`` (22, h, h) with h = S / stride: a unit Gaussian of ``sigma`` heatmap
px at each target joint, 0 for the others; ``valid`` (22,) the target joints (in the image,
:attr:`bedlamcc.labels.SampleLabels.joints_in_image`, occluded ones included, and inside the
crop); ``joints`` (22, 2) crop px; ``box`` (x0, y0, side) image px; ``tz`` (m).
Crop pixel u of an S-px crop is image point ``x0 + (u + 0.5) side / S - 0.5``
(:mod:`blade.data.crops`); heatmap pixel p is crop point ``(p + 0.5) stride - 0.5``.
"""
from __future__ import annotations

import math

import numpy as np
import torch
import torch.nn.functional as F

from bedlamcc.skeleton import JOINT_NAMES
from blade.data.augment import photometric_augment, uniform
from blade.data.crops import CropBox, crop_resize, jittered_box, person_box
from blade.data.stream import ExampleStream

FLIP_PERMUTATION = [JOINT_NAMES.index(n.replace("left", "#").replace("right", "left").replace("#", "right"))
                    for n in JOINT_NAMES]
"""Joint order of a mirrored image: each left joint takes its right twin's place and back."""


def image_to_crop(uv: np.ndarray, box: CropBox, size: int) -> np.ndarray:
    """(J, 2) image px -> crop px."""
    return (np.asarray(uv, np.float64) + 0.5 - (box.x0, box.y0)) * size / box.side - 0.5


def crop_to_image(uv: np.ndarray, box: CropBox, size: int) -> np.ndarray:
    """(J, 2) crop px -> image px."""
    return (np.asarray(uv, np.float64) + 0.5) * box.side / size - 0.5 + (box.x0, box.y0)


def rotate_crop(image: torch.Tensor, joints: np.ndarray, degrees: float) -> tuple[torch.Tensor, np.ndarray]:
    """Rotate a (C, S, S) crop and its (J, 2) crop-px joints by ``degrees`` counter-clockwise as
    seen in the image, about the crop's centre ((S - 1) / 2, (S - 1) / 2); bilinear, zeros where
    the rotated crop has no source pixel."""
    size = image.shape[-1]
    a = math.radians(degrees)
    cos, sin = math.cos(a), math.sin(a)
    # output pixel (x, y) samples input point R^-1 (x - c, y - c) + c; in y-down image axes a
    # counter-clockwise turn is x' = c + cos dx + sin dy, y' = c - sin dx + cos dy
    theta = torch.tensor([[cos, -sin, 0.0], [sin, cos, 0.0]], dtype=torch.float32)[None]
    grid = F.affine_grid(theta, [1, image.shape[0], size, size], align_corners=False)
    rotated = F.grid_sample(image[None], grid, mode="bilinear", padding_mode="zeros", align_corners=False)[0]
    centre = (size - 1) / 2
    d = np.asarray(joints, np.float64) - centre
    turned = np.stack([centre + cos * d[:, 0] + sin * d[:, 1], centre - sin * d[:, 0] + cos * d[:, 1]], -1)
    return rotated, turned


def gaussian_heatmaps(joints: np.ndarray, valid: np.ndarray, size: int, stride: int, sigma: float) -> torch.Tensor:
    """(J, h, h) float32 targets for crop-px ``joints`` (J, 2), h = size // stride."""
    h = size // stride
    centres = (np.asarray(joints, np.float64) + 0.5) / stride - 0.5
    grid = np.arange(h, dtype=np.float64)
    gx = np.exp(-((grid[None, :] - centres[:, :1]) ** 2) / (2 * sigma**2))
    gy = np.exp(-((grid[None, :] - centres[:, 1:]) ** 2) / (2 * sigma**2))
    maps = gy[:, :, None] * gx[:, None, :] * np.asarray(valid, np.float64)[:, None, None]
    return torch.from_numpy(maps.astype(np.float32))


class KeypointStream(ExampleStream):
    """Heatmap-network batches (see the module docstring)."""

    def __init__(self, *args, model_cfg, **kwargs):
        super().__init__(*args, **kwargs)
        self.model_cfg = model_cfg

    @property
    def augments(self) -> bool:
        return self.cfg.augment.enabled or self.cfg.crop_jitter.enabled or self.cfg.rotation.max_deg > 0

    def example(self, sample: dict, gen: torch.Generator | None) -> dict:
        cfg, size = self.cfg, self.model_cfg.crop_size
        labels = sample["labels"]
        box = person_box(sample["seg"], cfg.bbox_scale)
        jitter = cfg.crop_jitter if gen is not None and cfg.crop_jitter.enabled else None
        if jitter is not None:
            box = jittered_box(box, person_box(sample["seg"], 1.0).side, jitter, gen)
        image = crop_resize(sample["rgb"], box, size)
        joints = image_to_crop(labels.joints_2d, box, size)
        valid = np.asarray(labels.joints_in_image, bool) & (joints >= -0.5).all(1) & (joints < size - 0.5).all(1)
        if jitter is not None and uniform(gen, 0, 1) < jitter.flip:
            image = torch.flip(image, dims=[-1])
            joints = np.stack([size - 1 - joints[:, 0], joints[:, 1]], -1)[FLIP_PERMUTATION]
            valid = valid[FLIP_PERMUTATION]
        if gen is not None and cfg.rotation.max_deg > 0 and uniform(gen, 0, 1) < cfg.rotation.probability:
            image, joints = rotate_crop(image, joints, uniform(gen, -cfg.rotation.max_deg, cfg.rotation.max_deg))
            valid = valid & (joints >= -0.5).all(1) & (joints < size - 0.5).all(1)
        if gen is not None and cfg.augment.enabled:
            image = photometric_augment(image, cfg.augment, gen)
        return {"key": sample["key"], "image": image,
                "heatmaps": gaussian_heatmaps(joints, valid, size, self.model_cfg.stride, cfg.sigma),
                "valid": torch.from_numpy(valid), "joints": torch.from_numpy(joints.astype(np.float32)),
                "box": torch.tensor([box.x0, box.y0, box.side], dtype=torch.float32),
                "tz": torch.tensor(float(labels.tz), dtype=torch.float32)}
