"""``bedlamcc preview DIR --out grid.png``: a contact sheet of real samples.

Each tile is the rendered RGB with the label mesh's projected outline (from the stored K, R, t)
and the 2D skeleton drawn over it, and Tz and f printed on it, like the paper's 5 × 5 figure.
A misaligned outline is a convention bug you can see.
"""
from __future__ import annotations

import itertools
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from tqdm import tqdm  # noqa: E402

from bedlamcc.bodies import JOINT_PARENTS  # noqa: E402
from bedlamcc.errors import DatasetError  # noqa: E402
from bedlamcc.inspect.verify import projected_mask  # noqa: E402
from bedlamcc.shards import iter_samples, load_manifest, load_topology  # noqa: E402


def draw_skeleton(ax, labels) -> None:
    """Bones between joints in front of the camera (a joint behind it has a mirrored
    ``joints_2d``); visible joints as dots, occluded ones as rings."""
    joints, in_front = labels.joints_2d, labels.joints_in_front
    for child, parent in enumerate(JOINT_PARENTS):
        if parent >= 0 and in_front[child] and in_front[parent]:
            ax.plot(*joints[[parent, child]].T, color="#ffcc00", linewidth=0.8)
    valid = labels.joints_valid_2d
    occluded = labels.joints_in_image & ~valid
    ax.scatter(*joints[valid].T, s=6, color="#ffcc00", zorder=3, linewidths=0)
    ax.scatter(*joints[occluded].T, s=8, facecolors="none", edgecolors="#ff5533", zorder=3,
               linewidths=0.6)


def lens_text(labels) -> str:
    """``f 8.9 mm`` for a pinhole sample; the model and field of view for a fisheye."""
    lens = labels.lens
    if lens.is_pinhole:
        return f"f {labels.camera.f_mm:.1f} mm"
    if not lens.is_fisheye:
        return f"f {labels.camera.f_mm:.1f} mm, k1 {lens.distortion[0]:g}"
    return f"{lens.model.replace('fisheye_', 'fisheye ')} {lens.fov_deg:.0f}°"


def draw_tile(ax, sample: dict, faces: np.ndarray) -> None:
    labels = sample["labels"]
    ax.imshow(sample["rgb"])
    ax.contour(projected_mask(labels, faces), levels=[0.5], colors="#00ff66", linewidths=0.8)
    draw_skeleton(ax, labels)
    ax.set_xlim(-0.5, labels.image_size[0] - 0.5)
    ax.set_ylim(labels.image_size[1] - 0.5, -0.5)
    ax.text(2, 2, f"{labels.key} {labels.split}\nTz {labels.tz:.2f} m\n{lens_text(labels)}",
            color="white", fontsize=6, va="top",
            bbox={"facecolor": "black", "alpha": 0.5, "pad": 1, "linewidth": 0})
    ax.axis("off")


def split_size(manifest: dict, split: str | None) -> int:
    """Samples of ``split`` (all when None) by the manifest."""
    return manifest["num_samples"] if split is None else manifest["splits"].get(split, 0)


def write_preview(dataset_dir: Path, out: Path, split: str | None = None, count: int = 25,
                  show_progress: bool = False) -> Path:
    """Draw the first ``count`` samples (of ``split``) into a square-ish grid PNG."""
    found = itertools.islice(iter_samples(dataset_dir, split), count)
    total = min(count, split_size(load_manifest(dataset_dir), split))
    samples = list(tqdm(found, total=total, unit="sample", desc="read samples", disable=not show_progress))
    if not samples:
        raise DatasetError(f"{dataset_dir} has no samples{f' in split {split}' if split else ''}")
    faces = load_topology(dataset_dir)["faces"]
    cols = math.ceil(math.sqrt(len(samples)))
    rows = math.ceil(len(samples) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(2.2 * cols, 2.2 * rows), squeeze=False)
    for ax, sample in itertools.zip_longest(axes.flat, samples):
        if sample is None:
            ax.axis("off")
        else:
            draw_tile(ax, sample, faces)
    fig.subplots_adjust(0.01, 0.01, 0.99, 0.99, 0.03, 0.03)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out
