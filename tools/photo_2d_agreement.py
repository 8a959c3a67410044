"""How the heatmap network's 2D joints (trained on renders only) agree with MediaPipe's (trained on
real photos) on scikit-image's photographs of people: a check of the renders-to-photos gap of the
2D source that ``blade predict`` falls back on where MediaPipe finds no joints.

    .venv/bin/python tools/photo_2d_agreement.py [KEYPOINTS.pt ...]     # seconds

Per photo and network: of the joints MediaPipe gives (visibility > 0.5), the share the network
also gives and the share within 10 % of MediaPipe's person box (the mask's box, longer side) of
MediaPipe's; the median distance in % of that box. MediaPipe is the reference here, not the
truth (its own error on photos is a few % of the box).
"""
from __future__ import annotations

import argparse

import numpy as np

from blade.data.crops import person_box
from blade.keypoints.detector import KeypointDetector
from blade.models.default import DEFAULT_DIR
from blade.wild.landmarks import landmarks_to_joints
from blade.wild.person_mask import MediaPipeSegmenter

PHOTOS = ("astronaut", "camera")
"""scikit-image's photographs showing a person (``camera``: the cameraman, grey, as RGB)."""


def photo(name: str) -> np.ndarray:
    from skimage import data

    image = getattr(data, name)()
    return np.repeat(image[..., None], 3, axis=2) if image.ndim == 2 else image


def agreement(detector: KeypointDetector, rgb: np.ndarray, segmenter: MediaPipeSegmenter) -> str:
    person = segmenter(rgb)
    reference, given = landmarks_to_joints(person.landmarks, (rgb.shape[1], rgb.shape[0]))
    uv, valid, _ = detector.image_joints(rgb, person.mask)
    side = person_box(person.mask, 1.0).side
    distance = np.linalg.norm(uv - reference, axis=1) / side
    both = given & valid
    within = 100 * (both & (distance < 0.10)).sum() / max(given.sum(), 1)
    median = 100 * np.median(distance[both]) if both.any() else float("nan")
    return f"{given.sum()} | {100 * both.sum() / max(given.sum(), 1):.0f} | {within:.0f} | {median:.1f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("keypoints", nargs="*", default=[str(DEFAULT_DIR / "keypoints.pt")])
    args = parser.parse_args()
    segmenter = MediaPipeSegmenter()
    detectors = {path: KeypointDetector(path) for path in args.keypoints}  # each network loaded once
    print("| photo | heatmap network | MediaPipe's joints | also given % | within 10 % of the box % | median distance, % of box |")
    print("|---|---|---|---|---|---|")
    for name in PHOTOS:
        rgb = photo(name)
        for path, detector in detectors.items():
            print(f"| {name} | {path} | {agreement(detector, rgb, segmenter)} |")
    segmenter.close()


if __name__ == "__main__":
    main()
