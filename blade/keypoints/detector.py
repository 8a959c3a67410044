"""The trained heatmap network as a 2D source: ``(uv, valid, confidence)`` of the 22 joints of
the person in an image, given the person's mask (its box x ``data.bbox_scale`` is the crop).

``uv`` (22, 2) image px (centres on integers); ``confidence`` (22,) the heatmap peaks;
``valid`` = confidence > ``threshold`` (:data:`THRESHOLD` unless given; choose it on a
validation split, ``blade eval-keypoints`` reports detection rates). With ``flip_test`` the
heatmaps are the mean of the crop's and of its mirror image's (mirrored back, left and right
joints swapped), as pose networks are commonly tested.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from blade.data.crops import crop_resize, person_box
from blade.keypoints.data import FLIP_PERMUTATION, crop_to_image
from blade.keypoints.net import decode
from blade.keypoints.task import KEYPOINTS
from blade.training.checkpoint import load_trained_model

THRESHOLD = 0.3
"""Heatmap peak above which a joint counts as found."""
FLIP_TEST = True
"""Whether the detector averages the heatmaps of the crop and its mirror image by default."""


class KeypointDetector:
    """A heatmap checkpoint on the CPU; ``__call__(sample)`` serves a decoded shard sample (its
    label mask), :meth:`image_joints` any image and mask."""

    def __init__(self, checkpoint: str | Path, threshold: float = THRESHOLD, flip_test: bool = FLIP_TEST):
        self.path = Path(checkpoint)
        model, self.cfg = load_trained_model(self.path, KEYPOINTS)
        self.model, self.threshold, self.flip_test = model.eval(), threshold, flip_test
        self.__name__ = f"heatmap:{self.path.name}"

    def heatmaps(self, crops: torch.Tensor) -> torch.Tensor:
        """(B, 22, h, h) heatmaps of (B, 3, S, S) crops (see the module docstring)."""
        maps = self.model(crops)
        if self.flip_test:
            mirrored = torch.flip(self.model(torch.flip(crops, dims=[-1])), dims=[-1])
            maps = 0.5 * (maps + mirrored[:, FLIP_PERMUTATION])
        return maps

    @torch.no_grad()
    def image_joints(self, rgb: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        size = self.cfg.model.crop_size
        box = person_box(np.asarray(mask), self.cfg.data.bbox_scale)
        crop = crop_resize(np.asarray(rgb), box, size)[None]
        joints, confidence = decode(self.heatmaps(crop), self.cfg.model.stride)
        confidence = confidence[0].double().numpy()
        return crop_to_image(joints[0].double().numpy(), box, size), confidence > self.threshold, confidence

    def __call__(self, sample: dict) -> tuple[np.ndarray, np.ndarray]:
        uv, valid, _ = self.image_joints(sample["rgb"], sample["seg"])
        return uv, valid
