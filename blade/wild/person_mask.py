"""Person masks for photographs: MediaPipe Pose's segmentation, thresholded, as in the paper.

MediaPipe (``pip install '.[wild]'``, version 0.10.21, which ships its models inside the wheel:
nothing is downloaded) runs BlazePose with ``enable_segmentation``; the mask is its
segmentation confidence above ``THRESHOLD``, kept to one connected component: the one holding
most of the visible landmarks (MediaPipe Pose finds one person), else the one under the most
confident pixels. The other people (``PersonMask.others``, left out) are the faces MediaPipe's
full-range face detector finds beyond one, or the other mask components at least
:data:`OTHER_PERSON_SHARE` of the kept one's size, whichever count is larger (BlazePose segments
only the person it tracks). Its 33 landmarks come back too (pixels, with visibility).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bedlamcc.errors import ConfigError
from bedlamcc.quiet import silenced

THRESHOLD = 0.5
"""Segmentation confidence above which a pixel belongs to the person."""
OTHER_PERSON_SHARE = 0.2
"""A left-out component this large against the kept one (in pixels) is another person."""
FACE_CONFIDENCE = 0.5
"""Face-detection score from which a face counts as a person."""
VISIBLE = 0.5
"""Landmark visibility from which a landmark picks its component."""


@dataclass
class PersonMask:
    """``mask`` (H, W) bool; ``landmarks`` (33, 3) px x, px y, visibility, or None; ``others``
    the other people (person-sized components) left out of the mask."""

    mask: np.ndarray
    landmarks: np.ndarray | None = None
    others: int = 0


def _quiet_stderr():
    """MediaPipe's C++ logging writes to fd 2 on every call: keep the console to our own lines."""
    return silenced(2)


class MediaPipeSegmenter:
    """MediaPipe Pose with segmentation, built once and used for many images."""

    def __init__(self, model_complexity: int = 1):
        try:
            with _quiet_stderr():
                from mediapipe.python.solutions import face_detection, pose
        except ImportError:
            raise ConfigError("person masks need MediaPipe: pip install 'bedlamcc[wild]' "
                              "(or give --mask)") from None
        with _quiet_stderr():
            self._pose = pose.Pose(static_image_mode=True, enable_segmentation=True,
                                   model_complexity=model_complexity)
            self._faces = face_detection.FaceDetection(model_selection=1, min_detection_confidence=FACE_CONFIDENCE)

    def __call__(self, rgb: np.ndarray) -> PersonMask:
        """The person in an (H, W, 3) uint8 image; an empty mask when MediaPipe finds none."""
        with _quiet_stderr():
            result = self._pose.process(np.ascontiguousarray(rgb))
        height, width = rgb.shape[:2]
        if result.segmentation_mask is None:
            return PersonMask(np.zeros((height, width), bool))
        landmarks = None
        if result.pose_landmarks is not None:
            landmarks = np.array([[p.x * width - 0.5, p.y * height - 0.5, p.visibility]
                                  for p in result.pose_landmarks.landmark])
        mask, others = person_component(result.segmentation_mask, landmarks)
        return PersonMask(mask, landmarks, max(others, self.faces(rgb) - 1))

    def faces(self, rgb: np.ndarray) -> int:
        """How many faces MediaPipe's full-range face detector finds in the image."""
        with _quiet_stderr():
            found = self._faces.process(np.ascontiguousarray(rgb)).detections
        return len(found or [])

    def close(self) -> None:
        self._pose.close()
        self._faces.close()


def person_component(confidence: np.ndarray, landmarks: np.ndarray | None = None,
                     threshold: float = THRESHOLD) -> tuple[np.ndarray, int]:
    """(the kept 8-connected component of ``confidence > threshold``, the number of other
    person-sized components): the component holding most visible ``landmarks`` (px), else the
    one under the most confident pixel."""
    from scipy import ndimage

    mask = confidence > threshold
    labels, count = ndimage.label(mask, structure=np.ones((3, 3)))
    if count <= 1:
        return mask, 0
    keep = labels[np.unravel_index(np.argmax(np.where(mask, confidence, -1)), mask.shape)]
    if landmarks is not None:
        seen = landmarks[landmarks[:, 2] >= VISIBLE, :2].round().astype(int)
        inside = (seen[:, 0] >= 0) & (seen[:, 0] < mask.shape[1]) & (seen[:, 1] >= 0) & (seen[:, 1] < mask.shape[0])
        hits = np.bincount(labels[seen[inside, 1], seen[inside, 0]], minlength=count + 1)[1:]
        if hits.max() > 0:
            keep = int(np.argmax(hits)) + 1
    sizes = np.bincount(labels.ravel(), minlength=count + 1)[1:]
    others = int(((sizes >= OTHER_PERSON_SHARE * sizes[keep - 1]) & (np.arange(1, count + 1) != keep)).sum())
    return labels == keep, others
