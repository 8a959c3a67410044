"""Make docs/img/near_far.png: real renders of a near (Tz ≈ 0.4 m) and a far (Tz ≈ 5 m)
sample with their depth map, part mask and projected-mesh overlay.

    .venv/bin/python tools/make_render_figure.py [--out docs/img/near_far.png]
"""
from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from bedlamcc.config import load_config  # noqa: E402
from bedlamcc.generate import generate  # noqa: E402
from bedlamcc.preview import draw_tile  # noqa: E402
from bedlamcc.shards import iter_samples, load_topology  # noqa: E402

CASES = {"near": 0.4, "far": 5.0}


def render_case(distance: float, out: Path, count: int) -> Path:
    overrides = [f"num_samples={count}", f"shard_size={count}", "render.resolution=[256, 256]",
                 "render.samples=32", "camera.distance.kind=uniform",
                 f"camera.distance.uniform=[{distance}, {distance + 1e-3}]", f"seed={int(distance * 10)}"]
    generate(load_config("quickstart", overrides), out, show_progress=True)
    return out


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/img/near_far.png")
    parser.add_argument("--work", default="out/figures")
    parser.add_argument("--per-case", type=int, default=2)
    args = parser.parse_args(argv)
    rows = []
    for name, distance in CASES.items():
        folder = render_case(distance, Path(args.work) / name, args.per_case)
        faces = load_topology(folder)["faces"]
        rows += [(sample, faces) for sample in iter_samples(folder)]
    fig, axes = plt.subplots(len(rows), 4, figsize=(12, 3 * len(rows)), squeeze=False)
    for (sample, faces), ax in zip(rows, axes):
        ax[0].imshow(sample["rgb"])
        ax[0].set_title(f"RGB  Tz {sample['labels'].tz:.2f} m", fontsize=9)
        depth = np.where(sample["depth"] > 0, sample["depth"], np.nan)
        ax[1].imshow(depth, cmap="viridis")
        ax[1].set_title(f"depth {np.nanmin(depth):.2f}–{np.nanmax(depth):.2f} m", fontsize=9)
        ax[2].imshow(sample["seg"], cmap="tab20", interpolation="nearest", vmin=0, vmax=24)
        ax[2].set_title("body parts", fontsize=9)
        draw_tile(ax[3], sample, faces)
        ax[3].set_title("projected label mesh", fontsize=9)
        for a in ax[:3]:
            a.axis("off")
    fig.tight_layout()
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=80)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
