"""The flip-test table of docs/results/lifter.md: the heatmap network with and without its flip
test, at a few peak thresholds, scored as a 2D source and through what rests on it (the
lifter's body, Tz from the joints' layout, the PnP camera), all with the shipped models.

    .venv/bin/python tools/flip_test_study.py data/cpu-study-val val data/cpu-study --out runs/flip-test-val

DATA SPLIT: where to score (choose on a validation split); TRAIN: the dataset whose train split
gives the mean body and the constant. Prints one Markdown row per setting; each setting's
reports go to ``--out``/SETTING.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from blade.data.sources import ShardSource, samples_of
from blade.evaluation.depth import eval_depth
from blade.keypoints.detector import KeypointDetector
from blade.keypoints.evaluate import source_errors, summary
from blade.models.default import DEFAULT_DIR
from blade.pose.lift.evaluate import eval_lifter

SETTINGS = ((False, 0.3), (True, 0.3), (True, 0.2), (True, 0.15))
"""(flip test, peak threshold) pairs."""


def row(data: str, split: str, train: str, out: Path, flip_test: bool, threshold: float) -> str:
    keypoints = DEFAULT_DIR / "keypoints.pt"
    detector = KeypointDetector(keypoints, threshold=threshold, flip_test=flip_test)
    samples = list(samples_of(ShardSource(data), split, None))
    points = summary(source_errors(detector, samples, "2D joints"), np.ones(len(samples), bool))
    lifted = eval_lifter(DEFAULT_DIR / "lifter.pt", data, split, out / "lifter", joints="heatmap",
                         joints_from=detector, train_source=ShardSource(train))["rows"]["base (no Tz)"]["all"]
    depth = eval_depth(data, split, out / "depth", image_tz=str(DEFAULT_DIR / "tz.pt"),
                       joints_tz_path=str(DEFAULT_DIR / "tzjoints.pt"), joints=str(keypoints),
                       lifter=str(DEFAULT_DIR / "lifter.pt"), train_data=train, joints_from=detector)["rows"]
    tz = {name: r["all"]["E_1/Tz"]["mean"] for name, r in depth.items()}
    return (f"| {'flip test' if flip_test else 'no flip test'}, threshold {threshold} | {points['PCK@10']:.1f} | "
            f"{points['error_box']:.2f} | {lifted['PA-MPJPE']['mean']:.1f} / {lifted['MPJPE']['mean']:.1f} | "
            f"{tz['joints Tz']:.3f} | {tz['PnP + Tz prior']:.3f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("data")
    parser.add_argument("split")
    parser.add_argument("train")
    parser.add_argument("--out", type=Path, default=Path("runs/flip-test"))
    args = parser.parse_args()
    lines = [f"| {args.split} | PCK@10 | median error, % of box | shipped lifter PA-MPJPE / MPJPE (mm) | "
             "joints' Tz E_1/Tz | PnP + Tz prior E_1/Tz |", "|---|---|---|---|---|---|"]
    for flip_test, threshold in SETTINGS:
        lines.append(row(args.data, args.split, args.train, args.out / f"flip{int(flip_test)}-{threshold}",
                         flip_test, threshold))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
