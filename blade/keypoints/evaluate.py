"""How well 2D sources find the 22 joints on a rendered split (the label ``joints_2d`` of the joints
in the image, occluded ones included, are the truth).

Per source and band of true Tz: ``found_person`` (% of samples with at least
:data:`MIN_JOINTS_FOR_PERSON` joints given), ``recall`` (% of true joints given), ``error_px``
(median pixel error of the joints given and true), ``error_box`` (the same over the person
box's longer side, %), ``PCK@5`` / ``PCK@10`` (% of true joints given within 5 / 10 % of the
box side; a joint not given counts as a miss), ``swapped`` (% of left/right twin pairs, both
given and true and at least :data:`SWAP_MIN_GAP` of the box apart, whose two predictions lie
nearer each other's truth than their own, summed: left and right confused). Only joints every
source can give (:data:`blade.keypoints.joints.SOURCE_JOINTS`) are scored.
"""
from __future__ import annotations

from typing import Callable

import numpy as np
from tqdm import tqdm

from bedlamcc.skeleton import JOINT_NAMES
from blade.data.crops import person_box
from blade.data.sources import SampleSource, samples_of
from blade.keypoints.data import FLIP_PERMUTATION
from blade.keypoints.joints import SOURCE_JOINTS, twin_pairs
from blade.metrics import band_masks

MIN_JOINTS_FOR_PERSON = 6
SCORED_INDEX = np.array([JOINT_NAMES.index(n) for n in SOURCE_JOINTS])
TWIN_PAIRS = twin_pairs(SOURCE_JOINTS)
"""(P, 2) positions in ``SOURCE_JOINTS`` of each left joint and its right twin."""
SWAP_MIN_GAP = 0.1
"""Twins nearer each other than this (x the box side; a side view) are not scored for swaps."""


def source_errors(joints_from: Callable, samples: list[dict], desc: str) -> dict[str, np.ndarray]:
    """Per sample (N,) and joint (N, J): ``given``, ``true``, ``error_px``, ``twin_error_px`` (to
    the truth of the joint's left/right twin; its own for the middle joints), ``twin_gap_px``
    (between the joint's truth and its twin's), ``box`` (px)."""
    given, true, error, twin_error, twin_gap, box = [], [], [], [], [], []
    for sample in tqdm(samples, desc=desc, unit="image", dynamic_ncols=True):
        labels = sample["labels"]
        uv, valid = joints_from(sample)
        truth = np.asarray(labels.joints_in_image, bool)
        given.append(np.asarray(valid, bool)[SCORED_INDEX])
        true.append(truth[SCORED_INDEX])
        uv = np.asarray(uv, np.float64)
        error.append(np.linalg.norm(uv - labels.joints_2d, axis=1)[SCORED_INDEX])
        twin_error.append(np.linalg.norm(uv - labels.joints_2d[FLIP_PERMUTATION], axis=1)[SCORED_INDEX])
        twin_gap.append(np.linalg.norm(labels.joints_2d - labels.joints_2d[FLIP_PERMUTATION], axis=1)[SCORED_INDEX])
        box.append(person_box(sample["seg"], 1.0).side)
    return {"given": np.array(given), "true": np.array(true), "error_px": np.array(error),
            "twin_error_px": np.array(twin_error), "twin_gap_px": np.array(twin_gap), "box": np.array(box, float)}


def swapped_share(errors: dict[str, np.ndarray], mask: np.ndarray) -> float | None:
    """% of the twin pairs of the samples in ``mask`` (both given and true, :data:`SWAP_MIN_GAP`
    apart) that are left/right swapped."""
    scored = (errors["given"] & errors["true"])[mask]
    apart = errors["twin_gap_px"][mask] >= SWAP_MIN_GAP * errors["box"][mask, None]
    own, twin = errors["error_px"][mask], errors["twin_error_px"][mask]
    left, right = TWIN_PAIRS.T
    both = scored[:, left] & scored[:, right] & apart[:, left]
    swapped = (twin[:, left] + twin[:, right]) < (own[:, left] + own[:, right])
    return float(100 * (swapped & both).sum() / both.sum()) if both.any() else None


def summary(errors: dict[str, np.ndarray], mask: np.ndarray) -> dict:
    """The module docstring's numbers over the samples in ``mask``."""
    if not mask.any():
        return {"n": 0}
    g, t, e, b = (errors[k][mask] for k in ("given", "true", "error_px", "box"))
    scored = g & t
    rel = e / b[:, None]
    pck = lambda tol: float(100 * ((rel < tol) & scored).sum() / max(t.sum(), 1))  # noqa: E731
    return {"n": int(mask.sum()), "found_person": float(100 * (g.sum(1) >= MIN_JOINTS_FOR_PERSON).mean()),
            "recall": float(100 * scored.sum() / max(t.sum(), 1)),
            "error_px": float(np.median(e[scored])) if scored.any() else None,
            "error_box": float(100 * np.median(rel[scored])) if scored.any() else None,
            "PCK@5": pck(0.05), "PCK@10": pck(0.10), "swapped": swapped_share(errors, mask)}


def eval_sources(sources: dict[str, Callable], source: SampleSource, split: str, limit: int | None = None) -> dict:
    """``{"rows": {source: {band: summary}}, "num_samples"}`` for each named 2D source."""
    samples = list(samples_of(source, split, limit))
    tz = np.array([float(s["labels"].tz) for s in samples])
    masks = {"all": np.ones(len(samples), bool), **band_masks(tz)}
    rows = {}
    for name, joints_from in sources.items():
        errors = source_errors(joints_from, samples, name)
        rows[name] = {band: summary(errors, mask) for band, mask in masks.items()}
    return {"split": split, "num_samples": len(samples), "rows": rows}


def markdown(report: dict) -> str:
    from blade.report import markdown_table

    lines = [f"# 2D joints on split `{report['split']}` ({report['num_samples']} samples)\n",
             "Joints in the image (occluded included) are the truth; PCK tolerance in % of the person box side.\n"]
    for metric in ("PCK@10", "found_person", "recall", "error_box", "swapped"):
        bands = list(next(iter(report["rows"].values())))
        rows = [[name, *(table[b].get(metric) for b in bands)] for name, table in report["rows"].items()]
        lines += [f"## {metric}\n", markdown_table(["source", *bands], rows, 3), ""]
    return "\n".join(lines)
