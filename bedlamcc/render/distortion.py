"""Brown-Conrady lens distortion for Cycles, which has no such camera: render a larger pinhole
image with ``camera.lens.oversample`` times the focal length in pixels, then resample it at the undistorted
position of every output pixel (the approach of BlenderProc's lens distortion).

For an output pixel ``(u, v)`` with normalised coordinates ``x_d = (u - cx) / f``, ``y_d = (v -
cy) / f``, :func:`bedlamcc.lens.undistort` gives the ray's pinhole coordinates ``(x, y)``; the
pinhole render, centred on the same principal point and grown by whole pixels on each side until
every such ray falls inside it, is read there: the RGB passes bilinearly (in linear light,
before the view transform), the depth and index passes at the nearest pixel (one surface's
value, never a blend). Depth stays planar. numpy and scipy only (no bpy).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import map_coordinates

from bedlamcc.errors import ConfigError
from bedlamcc.lens import distort, undistort

MARGIN_PX = 2
"""Rows and columns of the pinhole render beyond the outermost ray an output pixel reads."""
FOLD_TOLERANCE_PX = 1e-3
"""Largest re-distortion error of an undistorted pixel; beyond it the model folds the image over."""


@dataclass(frozen=True)
class Overscan:
    """The pinhole render of one distorted sample: its size (px), its pixels per output pixel
    ``scale`` and, for every output pixel, where its centre lies in that render (``rows``,
    ``cols``: (H, W) float px)."""

    width: int
    height: int
    rows: np.ndarray
    cols: np.ndarray
    scale: int = 1  # render px per output px (camera.lens.oversample)


def overscan(K, image_size, coefficients, scale: int = 3) -> Overscan:
    """The pinhole render that output ``image_size`` (W, H) with intrinsics ``K`` and
    Brown-Conrady ``coefficients`` (k1, k2, p1, p2, k3) is resampled from, at ``scale`` render
    pixels per output pixel: the nearest render pixel of an output pixel's ray is within half a
    render pixel, so mask edges move by up to ``1 / (2 scale)`` of an output pixel (an odd scale
    puts the undistorted image centre's pixels on render pixel centres). Raises ConfigError when
    the distortion folds the image over at this focal length (no one-to-one undistortion)."""
    K = np.asarray(K, np.float64)
    width, height = image_size
    u, v = np.meshgrid(np.arange(width, dtype=np.float64), np.arange(height, dtype=np.float64))
    xd, yd = (u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1]
    x, y = undistort(xd, yd, coefficients)
    back_x, back_y = distort(x, y, coefficients)
    error = float(np.nanmax(np.hypot(back_x - xd, back_y - yd))) * K[0, 0] if np.isfinite(x).all() else math.inf
    if not error <= FOLD_TOLERANCE_PX:
        raise ConfigError(f"camera.lens.distortion {list(coefficients)} folds the image over at f = "
                          f"{K[0, 0]:.0f} px on {width}x{height} (no pixel-to-ray inverse near the edge): "
                          "use smaller coefficients or a longer focal length")
    cols, rows = scale * K[0, 0] * x, scale * K[1, 1] * y  # offsets from the principal point, render px
    grow_x = max(0, math.ceil(np.abs(cols).max() + MARGIN_PX - (scale * width - 1) / 2))
    grow_y = max(0, math.ceil(np.abs(rows).max() + MARGIN_PX - (scale * height - 1) / 2))
    render_w, render_h = scale * width + 2 * grow_x, scale * height + 2 * grow_y
    return Overscan(render_w, render_h, rows + (render_h - 1) / 2, cols + (render_w - 1) / 2, scale)


def resample(channels: dict[str, np.ndarray], plan: Overscan) -> dict[str, np.ndarray]:
    """The output image's passes from the pinhole render's (each (plan.height, plan.width)):
    ``...Combined.*`` bilinearly, every other pass at the nearest pixel."""
    where = np.stack([plan.rows, plan.cols])
    return {name: map_coordinates(np.asarray(pixels), where, order=1 if ".Combined." in f".{name}" else 0,
                                  mode="nearest").astype(np.asarray(pixels).dtype)
            for name, pixels in channels.items()}
