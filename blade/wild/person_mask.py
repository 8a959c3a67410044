"""Person masks for photographs: MediaPipe Pose's segmentation, thresholded, as in the paper.

MediaPipe (``pip install '.[wild]'``, version 0.10.21, which ships its models inside the wheel:
nothing is downloaded) runs BlazePose with ``enable_segmentation``; the mask is its
segmentation confidence above ``THRESHOLD``, kept to the connected component under the most
confident pixels. Its 33 landmarks come back too (pixels, with visibility), for the overlay.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bedlamcc.errors import ConfigError
from bedlamcc.quiet import silenced

THRESHOLD = 0.5
"""Segmentation confidence above which a pixel belongs to the person."""


@dataclass
class PersonMask:
    """``mask`` (H, W) bool; ``landmarks`` (33, 3) px x, px y, visibility, or None."""

    mask: np.ndarray
    landmarks: np.ndarray | None = None


def _quiet_stderr():
    """MediaPipe's C++ logging writes to fd 2 on every call: keep the console to our own lines."""
    return silenced(2)


class MediaPipeSegmenter:
    """MediaPipe Pose with segmentation, built once and used for many images."""

    def __init__(self, model_complexity: int = 1):
        try:
            with _quiet_stderr():
                from mediapipe.python.solutions import pose
        except ImportError:
            raise ConfigError("person masks need MediaPipe: pip install 'bedlamcc[wild]' "
                              "(or give --mask)") from None
        with _quiet_stderr():
            self._pose = pose.Pose(static_image_mode=True, enable_segmentation=True,
                                   model_complexity=model_complexity)

    def __call__(self, rgb: np.ndarray) -> PersonMask:
        """The person in an (H, W, 3) uint8 image; an empty mask when MediaPipe finds none."""
        with _quiet_stderr():
            result = self._pose.process(np.ascontiguousarray(rgb))
        height, width = rgb.shape[:2]
        if result.segmentation_mask is None:
            return PersonMask(np.zeros((height, width), bool))
        mask = largest_confident_component(result.segmentation_mask)
        landmarks = None
        if result.pose_landmarks is not None:
            landmarks = np.array([[p.x * width - 0.5, p.y * height - 0.5, p.visibility]
                                  for p in result.pose_landmarks.landmark])
        return PersonMask(mask, landmarks)

    def close(self) -> None:
        self._pose.close()


def largest_confident_component(confidence: np.ndarray, threshold: float = THRESHOLD) -> np.ndarray:
    """Pixels above ``threshold`` in the 8-connected component holding the highest confidence."""
    from scipy import ndimage

    mask = confidence > threshold
    labels, count = ndimage.label(mask, structure=np.ones((3, 3)))
    if count <= 1:
        return mask
    peak = labels[np.unravel_index(np.argmax(np.where(mask, confidence, -1)), mask.shape)]
    return labels == peak
