"""How often each 2D source confuses left and right, by which way the body faces the camera (the
left/right table of docs/results/lifter.md); also a check of the labels' convention, since
MediaPipe, trained on real photos, knows a person's left from the face.

    .venv/bin/python tools/left_right_study.py data/cpu-study test     # ~2 min

Facing: the cosine between the body's forward direction (left x up, from the label joints in
the camera frame: hips and shoulders for left, pelvis to neck for up) and the direction from the
pelvis to the camera; > 0.5 faces the camera, < -0.5 faces away, between is a side view.
Swapped: :func:`blade.keypoints.evaluate.swapped_share` over the samples of each facing group.

With ``--train TRAIN`` (the dataset whose train split gives the mean body), also what each kind of
the heatmap network's error costs the shipped lifter: its PA-MPJPE / MPJPE on those 2D joints as
they are and with one kind of error corrected from the labels (:data:`FIXES`, oracles), and on
the label joints (~1 min more).
"""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Callable

import numpy as np

from bedlamcc.skeleton import JOINT_NAMES
from blade.data.crops import person_box
from blade.data.sources import ShardSource, samples_of
from blade.keypoints.detector import KeypointDetector
from blade.keypoints.evaluate import SCORED_INDEX, source_errors, swapped_share
from blade.keypoints.joints import SOURCE_JOINTS
from blade.models.default import DEFAULT_DIR
from blade.pose.lift.data import per_sample
from blade.pose.lift.evaluate import MEAN_BODY, eval_lifter
from blade.pose.lift.joints2d import TWIN_PAIRS
from blade.wild.landmarks import MediaPipeJoints

FACING = (("facing the camera", 0.5, 1.0), ("side view", -0.5, 0.5), ("facing away", -1.0, -0.5))


def facing_cosine(joints_cam: np.ndarray) -> float:
    """Cosine between the body's forward direction and the pelvis-to-camera direction."""
    at = {name: joints_cam[i] for i, name in enumerate(JOINT_NAMES)}
    left = at["left_hip"] - at["right_hip"] + at["left_shoulder"] - at["right_shoulder"]
    forward = np.cross(left, at["neck"] - at["pelvis"])
    to_camera = -at["pelvis"]
    return float(forward @ to_camera / (np.linalg.norm(forward) * np.linalg.norm(to_camera)))


FIXES = (("as they are", ()), ("swaps undone", ("swaps",)), ("outliers on their label", ("outliers",)),
         ("missing joints given at their label", ("missing",)), ("every joint given at its label", ("jitter", "outliers")))
"""The lifter rows' oracles: which of the heatmap network's errors the labels correct."""
OUTLIER = 0.2
"""A joint this far from its label (x the person box's side) is an outlier (12 % of them on val)."""


def corrected(joints_from: Callable, fixes: tuple[str, ...]) -> Callable:
    """``joints_from`` with some of its errors corrected from the labels (an oracle): ``swaps``
    exchanges back each twin pair (both given, in the image) whose predictions lie nearer, summed,
    to each other's label than to their own; ``outliers`` puts each joint beyond :data:`OUTLIER`
    on its label, ``jitter`` each joint within it; ``missing`` gives each joint in the image that
    the source missed, at its label."""
    def fixed(sample: dict) -> tuple[np.ndarray, np.ndarray]:
        uv, valid = (np.array(a) for a in joints_from(sample))
        truth, in_image = sample["labels"].joints_2d, np.asarray(sample["labels"].joints_in_image, bool)
        if "swaps" in fixes:
            twins = TWIN_PAIRS[:, ::-1]
            own = np.linalg.norm(uv[TWIN_PAIRS] - truth[TWIN_PAIRS], axis=2).sum(1)
            crossed = np.linalg.norm(uv[TWIN_PAIRS] - truth[twins], axis=2).sum(1)
            swapped = TWIN_PAIRS[(valid & in_image)[TWIN_PAIRS].all(1) & (crossed < own)]
            uv[swapped] = uv[swapped[:, ::-1]]
        far = np.linalg.norm(uv - truth, axis=1) > OUTLIER * person_box(sample["seg"], 1.0).side
        put = valid & in_image & (("outliers" in fixes and far) | ("jitter" in fixes and ~far))
        if "missing" in fixes:
            put |= ~valid & in_image
            valid = valid | in_image
        uv[put] = truth[put]
        return uv, valid
    return fixed


def lifter_rows(data: str, split: str, train: str, detector: Callable, out: Path) -> list[str]:
    """One Markdown row per 2D source: the shipped lifter's base on the whole split."""
    rows = []
    sources = [(f"heatmap network, {name}", corrected(detector, fixes)) for name, fixes in FIXES]
    for name, joints_from in (*sources, ("label joints", None)):
        report = eval_lifter(DEFAULT_DIR / "lifter.pt", data, split, out / name.replace(" ", "-").replace(",", ""),
                             joints=name, joints_from=joints_from, train_source=ShardSource(train))
        row, constant = report["rows"]["base (no Tz)"]["all"], report["rows"][MEAN_BODY]["all"]
        rows.append(f"| {name} | {row['PA-MPJPE']['mean']:.1f} | {row['MPJPE']['mean']:.1f} |")
    rows.append(f"| mean body | {constant['PA-MPJPE']['mean']:.1f} | {constant['MPJPE']['mean']:.1f} |")
    return [f"| shipped lifter's base on ({split}) | PA-MPJPE (mm) | MPJPE (mm) |", "|---|---|---|", *rows]


def joint_recall(errors: dict[str, np.ndarray], visible: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """Per source joint: % of its appearances in the image that the source gives, over all of
    them, the unoccluded (``visible``, (N, J)) and the occluded ones; and the occluded share (%)
    of the appearances it misses."""
    true, given = errors["true"], errors["given"]
    share = lambda hit, of: 100 * (hit & of).sum(0) / np.maximum(of.sum(0), 1)  # noqa: E731
    return [("recall %", share(given, true)), ("recall % of the visible", share(given, true & visible)),
            ("recall % of the occluded", share(given, true & ~visible)),
            ("occluded % of the misses", share(~visible, true & ~given))]


def swap_rows(samples: list[dict], split: str, detector: Callable) -> tuple[list[str], np.ndarray]:
    """The swapped-% table by facing, and the heatmap network's recall per source joint."""
    cosine = np.array([facing_cosine(s["labels"].joints_cam) for s in samples])
    groups = [(name, (cosine > low) & (cosine <= high)) for name, low, high in FACING]
    lines = [f"| source (swapped %, {split}) | all | " + " | ".join(f"{n} ({m.sum()})" for n, m in groups) + " |",
             "|---|---|" + "---|" * len(groups)]
    for name, source in (("heatmap network", detector), ("MediaPipe", MediaPipeJoints())):
        errors = source_errors(source, samples, name)
        shares = [swapped_share(errors, np.ones(len(samples), bool)), *(swapped_share(errors, m) for _, m in groups)]
        lines.append(f"| {name} | " + " | ".join("–" if s is None else f"{s:.1f}" for s in shares) + " |")
        if source is detector:
            visible = np.array([np.asarray(s["labels"].joints_visible, bool)[SCORED_INDEX] for s in samples])
            recall = joint_recall(errors, visible)
    return lines, recall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("data")
    parser.add_argument("split")
    parser.add_argument("--keypoints", default=str(DEFAULT_DIR / "keypoints.pt"), help="heatmap-network checkpoint")
    parser.add_argument("--train", help="also score the shipped lifter; TRAIN's train split gives the mean body")
    parser.add_argument("--out", type=Path, default=Path("runs/left-right"), help="the lifter's reports")
    args = parser.parse_args()
    samples = list(samples_of(ShardSource(args.data), args.split, None))
    detector = per_sample(KeypointDetector(args.keypoints))  # each image detected once for every table
    lines, recall = swap_rows(samples, args.split, detector)
    if args.train:
        lines += ["", *lifter_rows(args.data, args.split, args.train, detector, args.out)]
    lines += ["", f"| heatmap network ({args.split}) | " + " | ".join(SOURCE_JOINTS) + " |",
              "|---|" + "---|" * len(SOURCE_JOINTS),
              *(f"| {name} | " + " | ".join(f"{r:.0f}" for r in row) + " |" for name, row in recall)]
    print("\n".join(lines))


if __name__ == "__main__":
    main()
