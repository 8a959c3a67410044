"""``bedlamcc verify DIR``: is the dataset what its manifest says, sample by sample?

Checks, per shard listed in the manifest: the file exists, its sha256 and sample count match,
it was made from the manifest's config; every sample has exactly its five files (no more),
decodes, validates against the label schema, has the key of its index range (a repeated key
is named) and the split the manifest counts, carries joint flags that agree with its arrays
and rendered passes, and passes the cheap pixel checks (``pixel_problems``: a person mask
exactly where the labels have a box, the box is the mask's, depth > 0 exactly on the mask);
and on every ``mask_every``-th sample, the rendered person mask agrees with the label mesh
projected with the stored K, R, t (IoU >= ``min_iou``). Every problem is reported with its
shard and sample.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from bedlamcc.annotate import mask_bbox
from bedlamcc.errors import BedlamError
from bedlamcc.raster import rasterize_mask
from bedlamcc.shards import (
    SAMPLE_EXTENSIONS,
    ShardError,
    decode_sample,
    file_sha256,
    iter_raw_samples,
    load_manifest,
    load_topology,
    sample_key,
)
from bedlamcc.visibility import joint_flags


@dataclass
class VerifyReport:
    """Problems found (each names its shard and sample) and what was checked."""

    problems: list[str] = field(default_factory=list)
    shards_checked: int = 0
    samples_checked: int = 0
    masks_checked: int = 0
    mask_ious: list[float] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems

    def text(self) -> str:
        head = (f"checked {self.shards_checked} shard(s), {self.samples_checked} sample(s), "
                f"{self.masks_checked} mask(s)")
        if self.mask_ious:
            head += f" (mask IoU min {min(self.mask_ious):.3f}, mean {np.mean(self.mask_ious):.3f})"
        if self.ok:
            return head + ": OK"
        return head + f": {len(self.problems)} problem(s)\n  " + "\n  ".join(self.problems)


def projected_mask(labels, faces: np.ndarray) -> np.ndarray:
    """The label mesh rasterised with the stored camera and lens (bool (H, W))."""
    width, height = labels.image_size
    return rasterize_mask(labels.vertices_cam(), faces, labels.K, height, width, labels.lens)


def mask_iou_fraction(a: np.ndarray, b: np.ndarray) -> float:
    union = np.logical_or(a, b).sum()
    return float(np.logical_and(a, b).sum() / union) if union else 1.0


def flag_problems(sample: dict) -> list[str]:
    """Joint flags that disagree with the sample's own arrays and rendered passes."""
    labels = sample["labels"]
    if labels.joints_visible is None:  # schema 1.0: no flags stored
        return []
    expected = joint_flags(labels.joints_cam, labels.joints_2d, labels.image_size,
                           sample["depth"], sample["seg"], lens=labels.lens)
    return [f"{name} disagrees with the arrays and passes at joints "
            f"{np.flatnonzero(np.asarray(getattr(labels, name)) != expected[flag]).tolist()}"
            for name, flag in (("joints_in_front", "in_front"), ("joints_in_image", "in_image"),
                               ("joints_visible", "visible"))
            if not np.array_equal(getattr(labels, name), expected[flag])]


def pixel_problems(sample: dict) -> list[str]:
    """Cheap checks run on every sample: the labels' bbox [x0, y0, x1, y1] (px, exclusive end)
    is the box of the person mask (seg > 0), None exactly when the mask is empty; the depth
    (m) is finite, > 0 on the mask and 0 off it."""
    mask, depth, box = sample["seg"] > 0, sample["depth"], sample["labels"].bbox
    problems = []
    mask_box = mask_bbox(mask)
    if (list(box) if box is not None else None) != mask_box:
        problems.append(f"bbox {box} is not the person mask's box {mask_box}"
                        + (" (the mask is empty)" if mask_box is None else ""))
    if not np.isfinite(depth).all():
        problems.append(f"depth has {int((~np.isfinite(depth)).sum())} non-finite pixel(s)")
    positive = depth > 0
    if not np.array_equal(positive, mask):
        problems.append(f"depth > 0 on {int((positive & ~mask).sum())} pixel(s) off the mask and "
                        f"not > 0 on {int((mask & ~positive).sum())} of the mask's {int(mask.sum())}")
    return problems


def member_problems(raw: dict) -> list[str]:
    """Files of the sample beyond its five (``{key}.txt``, ...)."""
    extra = sorted(set(raw) - {"__key__", *SAMPLE_EXTENSIONS})
    key = raw.get("__key__")
    return [f"unexpected file(s) {[f'{key}.{ext}' for ext in extra]}"] if extra else []


def check_sample(raw: dict, shard: dict, report: VerifyReport, faces,
                 check_mask: bool, min_iou: float) -> str | None:
    """Check one raw sample's content; returns its split (None if it could not be decoded)."""
    where = f"{shard['path']} sample {raw.get('__key__')}"
    report.problems += [f"{where}: {problem}" for problem in member_problems(raw)]
    try:
        sample = decode_sample(raw)
    except ShardError as error:
        report.problems.append(f"{shard['path']}: {error}")
        return None
    for problem in flag_problems(sample) + pixel_problems(sample):
        report.problems.append(f"{where}: {problem}")
    if check_mask and sample["labels"].bbox is not None:
        iou = mask_iou_fraction(sample["seg"] > 0, projected_mask(sample["labels"], faces))
        report.masks_checked += 1
        report.mask_ious.append(iou)
        if iou < min_iou:
            report.problems.append(f"{where}: rendered mask vs projected mesh IoU {iou:.3f} < {min_iou}")
    return sample["labels"].split


def key_problem(key: str | None, shard: dict, position: int, first_position: dict[str, int],
                report: VerifyReport) -> None:
    """Report a key repeated in the shard (naming where it first was) or out of its place."""
    expected = sample_key(shard["first_index"] + position)
    where = f"{shard['path']} sample {key}"
    if key in first_position:
        report.problems.append(f"{where}: duplicate key {key} at position {position} (first at "
                               f"position {first_position[key]}; expected {expected} here)")
    elif key != expected:
        report.problems.append(f"{where}: expected key {expected} at position {position}")
    first_position.setdefault(key, position)


def check_shard(dataset_dir: Path, shard: dict, report: VerifyReport, faces, mask_every: int,
                min_iou: float, config_hash: str | None) -> None:
    path = Path(dataset_dir) / shard["path"]
    if not path.is_file():
        report.problems.append(f"{shard['path']}: missing")
        return
    if file_sha256(path) != shard["sha256"]:
        report.problems.append(f"{shard['path']}: sha256 does not match the manifest")
    if shard.get("config_sha256") != config_hash:
        report.problems.append(f"{shard['path']}: made from config {shard.get('config_sha256')}, "
                               f"the manifest's is {config_hash}")
    splits: dict[str, int] = {}
    first_position: dict[str, int] = {}
    count = 0
    try:
        for position, raw in enumerate(iter_raw_samples(path)):
            key_problem(raw.get("__key__"), shard, position, first_position, report)
            check_mask = mask_every > 0 and (shard["first_index"] + position) % mask_every == 0
            split = check_sample(raw, shard, report, faces, check_mask, min_iou)
            if split is not None:
                splits[split] = splits.get(split, 0) + 1
            count += 1
    except ShardError as error:
        report.problems.append(str(error))
    report.shards_checked += 1
    report.samples_checked += count
    if count != shard["count"]:
        report.problems.append(f"{shard['path']}: {count} sample(s), manifest says {shard['count']}")
    if splits != shard["splits"] and count == shard["count"]:
        report.problems.append(f"{shard['path']}: split counts {splits} differ from manifest {shard['splits']}")


def verify_dataset(dataset_dir: Path, mask_every: int = 10, min_iou: float = 0.95,
                   show_progress: bool = True) -> VerifyReport:
    """Run every check on the dataset; never raises for bad data, reports it instead."""
    report = VerifyReport()
    try:
        manifest = load_manifest(dataset_dir)
        faces = load_topology(dataset_dir)["faces"] if mask_every > 0 else None
    except BedlamError as error:
        report.problems.append(str(error))
        return report
    total = sum(s["count"] for s in manifest["shards"])
    with tqdm(total=total, unit="sample", disable=not show_progress, desc="verify") as bar:
        for shard in manifest["shards"]:
            check_shard(Path(dataset_dir), shard, report, faces, mask_every, min_iou,
                        manifest.get("config_sha256"))
            bar.update(shard["count"])
    if total != manifest["num_samples"]:
        report.problems.append(f"manifest: shards hold {total} samples, num_samples says {manifest['num_samples']}")
    return report
