"""MediaPipe's 33 pose landmarks (trained on real photos, shipped in its wheel) as the project's
22 SMPL-X joints, a 2D source for the lifter (:mod:`blade.pose.lift`).

Mapping (MediaPipe index -> joint): hips 23/24, knees 25/26, ankles 27/28, feet (foot index)
31/32, shoulders 11/12, elbows 13/14, wrists 15/16; pelvis the mid-hip, neck the mid-shoulder,
head the mid-ear (7/8). spine1-3 and the collars have no landmark and are never valid (the
lifter's ``model.input_joints`` leaves them out for every source alike). A landmark is valid when
its visibility exceeds ``VISIBILITY`` and it lies in the image; a mid-point needs both ends.
Pixels: centres on integers (``bedlamcc.visibility``); MediaPipe's normalised x, y become
``x W - 0.5``, ``y H - 0.5`` (:class:`blade.wild.person_mask.MediaPipeSegmenter`).
"""
from __future__ import annotations

import numpy as np

from bedlamcc.skeleton import JOINT_NAMES

VISIBILITY = 0.5
"""MediaPipe visibility above which a landmark counts as found."""

SINGLE = {"left_hip": 23, "right_hip": 24, "left_knee": 25, "right_knee": 26, "left_ankle": 27,
          "right_ankle": 28, "left_foot": 31, "right_foot": 32, "left_shoulder": 11, "right_shoulder": 12,
          "left_elbow": 13, "right_elbow": 14, "left_wrist": 15, "right_wrist": 16}
MIDPOINT = {"pelvis": (23, 24), "neck": (11, 12), "head": (7, 8)}
MAPPED_JOINTS = tuple(name for name in JOINT_NAMES if name in SINGLE or name in MIDPOINT)
"""The 17 joints MediaPipe gives (the lifter's default ``model.input_joints``)."""


def landmarks_to_joints(landmarks: np.ndarray | None, image_size: tuple[int, int]
                        ) -> tuple[np.ndarray, np.ndarray]:
    """(33, 3) px x, px y, visibility (or None: no person) -> (22, 2) px and (22,) valid."""
    uv, valid = np.zeros((len(JOINT_NAMES), 2)), np.zeros(len(JOINT_NAMES), bool)
    if landmarks is None:
        return uv, valid
    width, height = image_size
    points = np.asarray(landmarks, np.float64)
    found = (points[:, 2] > VISIBILITY) & (points[:, 0] >= -0.5) & (points[:, 0] < width - 0.5) \
        & (points[:, 1] >= -0.5) & (points[:, 1] < height - 0.5)
    for j, name in enumerate(JOINT_NAMES):
        if name in SINGLE:
            uv[j], valid[j] = points[SINGLE[name], :2], found[SINGLE[name]]
        elif name in MIDPOINT:
            a, b = MIDPOINT[name]
            uv[j], valid[j] = (points[a, :2] + points[b, :2]) / 2, found[a] and found[b]
    return uv, valid


class MediaPipeJoints:
    """``joints_from(sample) -> (uv, valid)`` on a decoded sample's ``rgb`` (a lifter 2D source)."""

    def __init__(self):
        from blade.wild.person_mask import MediaPipeSegmenter

        self.segmenter = MediaPipeSegmenter()

    def image_joints(self, rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        height, width = rgb.shape[:2]
        return landmarks_to_joints(self.segmenter(rgb).landmarks, (width, height))

    def __call__(self, sample: dict) -> tuple[np.ndarray, np.ndarray]:
        return self.image_joints(np.asarray(sample["rgb"]))


def label_joints(sample: dict) -> tuple[np.ndarray, np.ndarray]:
    """A rendered sample's own 2D joints: ``joints_2d`` and the joints in the image."""
    labels = sample["labels"]
    return np.asarray(labels.joints_2d, np.float64), np.asarray(labels.joints_in_image, bool)


JOINT_SOURCES = "gt | mediapipe | a heatmap-network checkpoint"


def joint_source(spec: str, option: str = "--joints", **detector_options):
    """``joints_from(sample) -> (uv, valid)`` named by ``spec``: ``gt`` (:func:`label_joints`),
    ``mediapipe`` (:class:`MediaPipeJoints`) or the path of a heatmap-network checkpoint
    (:class:`blade.keypoints.detector.KeypointDetector`, on the sample's mask, given
    ``detector_options``); ConfigError otherwise."""
    from pathlib import Path

    from bedlamcc.errors import ConfigError

    if spec == "gt":
        return label_joints
    if spec == "mediapipe":
        return MediaPipeJoints()
    if not Path(spec).is_file():
        raise ConfigError(f"{option} {spec!r}: use {JOINT_SOURCES} file")
    from blade.keypoints.detector import KeypointDetector

    return KeypointDetector(spec, **detector_options)
