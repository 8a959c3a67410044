"""How often each 2D source confuses left and right, by which way the body faces the camera (the
left/right table of docs/results/lifter.md); also a check of the labels' convention, since
MediaPipe, trained on real photos, knows a person's left from the face.

    .venv/bin/python tools/left_right_study.py data/cpu-study test     # ~2 min

Facing: the cosine between the body's forward direction (left x up, from the label joints in
the camera frame: hips and shoulders for left, pelvis to neck for up) and the direction from the
pelvis to the camera; > 0.5 faces the camera, < -0.5 faces away, between is a side view.
Swapped: :func:`blade.keypoints.evaluate.swapped_share` over the samples of each facing group.
"""
from __future__ import annotations

import argparse

import numpy as np

from bedlamcc.skeleton import JOINT_NAMES
from blade.data.sources import ShardSource
from blade.keypoints.detector import KeypointDetector
from blade.keypoints.evaluate import samples_of, source_errors, swapped_share
from blade.models.default import DEFAULT_DIR
from blade.wild.landmarks import MediaPipeJoints

FACING = (("facing the camera", 0.5, 1.0), ("side view", -0.5, 0.5), ("facing away", -1.0, -0.5))


def facing_cosine(joints_cam: np.ndarray) -> float:
    """Cosine between the body's forward direction and the pelvis-to-camera direction."""
    at = {name: joints_cam[i] for i, name in enumerate(JOINT_NAMES)}
    left = at["left_hip"] - at["right_hip"] + at["left_shoulder"] - at["right_shoulder"]
    forward = np.cross(left, at["neck"] - at["pelvis"])
    to_camera = -at["pelvis"]
    return float(forward @ to_camera / (np.linalg.norm(forward) * np.linalg.norm(to_camera)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("data")
    parser.add_argument("split")
    parser.add_argument("--keypoints", default=str(DEFAULT_DIR / "keypoints.pt"), help="heatmap-network checkpoint")
    args = parser.parse_args()
    samples = list(samples_of(ShardSource(args.data), args.split, None))
    cosine = np.array([facing_cosine(s["labels"].joints_cam) for s in samples])
    groups = [(name, (cosine > low) & (cosine <= high)) for name, low, high in FACING]
    print(f"| source (swapped %, {args.split}) | all | " + " | ".join(f"{n} ({m.sum()})" for n, m in groups) + " |")
    print("|---|---|" + "---|" * len(groups))
    for name, source in (("heatmap network", KeypointDetector(args.keypoints)), ("MediaPipe", MediaPipeJoints())):
        errors = source_errors(source, samples, name)
        shares = [swapped_share(errors, np.ones(len(samples), bool)), *(swapped_share(errors, m) for _, m in groups)]
        print(f"| {name} | " + " | ".join("–" if s is None else f"{s:.1f}" for s in shares) + " |")


if __name__ == "__main__":
    main()
