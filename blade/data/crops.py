"""Square person crops.

Conventions: crop boxes are squares ``(x0, y0, side)`` in integer pixels of the original image,
pixel centres on integers (docs/CONTRACTS.md): crop pixel (u, v) of an S x S crop covers image
point ``(x0 + (u + 0.5) * side / S - 0.5, y0 + (v + 0.5) * side / S - 0.5)``. Area outside the
image is zero. Crops do not change depth, so Tz (m) is the label as stored; f (px) and K refer
to the original image.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
from pydantic import Field

from bedlamcc.config.base import Strict
from blade.data.augment import uniform

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)
"""Per-channel normalisation of [0, 1] RGB that every image network applies inside."""


class CropJitterConfig(Strict):
    """Geometric jitter of training crops, each leaving Tz unchanged: the box side times
    ``1 + U(-scale, scale)`` (never below the mask box), its centre moved by ``U(-shift, shift)``
    box sides in x and y, and a horizontal mirror with probability ``flip``."""

    enabled: bool = False
    scale: float = Field(0.1, ge=0, lt=1)
    shift: float = Field(0.0, ge=0, le=0.5)
    flip: float = Field(0.5, ge=0, le=1)


@dataclass(frozen=True)
class CropBox:
    """Square crop: top-left corner (x0, y0) and side, integer pixels of the original image."""

    x0: int
    y0: int
    side: int


def person_box(seg: np.ndarray, scale: float) -> CropBox:
    """Square box centred on the person mask's box (seg > 0), side = scale × its longer side.

    The box always contains the whole mask. With no person visible, the centred square that
    covers the whole image is used."""
    rows, cols = np.flatnonzero(seg.any(axis=1)), np.flatnonzero(seg.any(axis=0))
    if rows.size == 0:
        rows, cols = np.array([0, seg.shape[0] - 1]), np.array([0, seg.shape[1] - 1])
        scale = 1.0
    y_lo, y_hi, x_lo, x_hi = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1  # pixel edges
    side = max(1, math.ceil(scale * max(x_hi - x_lo, y_hi - y_lo)))
    return CropBox(math.floor((x_lo + x_hi - side) / 2 + 0.5), math.floor((y_lo + y_hi - side) / 2 + 0.5), side)


def crop_resize(image: np.ndarray, box: CropBox, size: int) -> torch.Tensor:
    """Crop (H, W, C) uint8 or float image to ``box`` (zeros outside), resize to (C, size, size).

    uint8 is scaled to [0, 1]; resizing is bilinear with antialiasing."""
    height, width = image.shape[:2]
    canvas = np.zeros((box.side, box.side, image.shape[2]), dtype=image.dtype)
    xa, xb = max(box.x0, 0), min(box.x0 + box.side, width)
    ya, yb = max(box.y0, 0), min(box.y0 + box.side, height)
    if xa < xb and ya < yb:
        canvas[ya - box.y0:yb - box.y0, xa - box.x0:xb - box.x0] = image[ya:yb, xa:xb]
    pixels = torch.from_numpy(canvas).permute(2, 0, 1)[None].float()
    if image.dtype == np.uint8:
        pixels = pixels / 255.0
    return F.interpolate(pixels, size=(size, size), mode="bilinear", antialias=True, align_corners=False)[0]


def jittered_box(box: CropBox, mask_side: int, jitter, gen: torch.Generator) -> CropBox:
    """``box`` scaled by ``1 + U(-jitter.scale, jitter.scale)`` about its centre (never smaller
    than ``mask_side``) and moved by ``U(-jitter.shift, jitter.shift)`` sides in x and y."""
    side = max(mask_side, round(box.side * (1.0 + uniform(gen, -jitter.scale, jitter.scale))))
    cx = box.x0 + box.side / 2 + uniform(gen, -jitter.shift, jitter.shift) * side
    cy = box.y0 + box.side / 2 + uniform(gen, -jitter.shift, jitter.shift) * side
    return CropBox(math.floor(cx - side / 2 + 0.5), math.floor(cy - side / 2 + 0.5), side)

