"""Renderer throughput: samples/s of `generate` at 256² and 512² with 32 samples per pixel,
and the overhead ratio (worker wall time per sample) / (Cycles render time per sample),
both measured in the same run. Goal: ratio <= 1.15 (<= 1.05 with a fisheye lens).

    python -m benchmarks.bench_render [--samples N] [--lens fisheye_equisolid] [--resolutions 256]
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from bedlamcc.config.dataset import load_config
from bedlamcc.generation import generate


def measure(resolution: int, num_samples: int, spp: int, lens: str = "pinhole") -> dict:
    overrides = [f"num_samples={num_samples}", f"shard_size={num_samples}",
                 f"render.resolution=[{resolution}, {resolution}]", f"render.samples={spp}",
                 f"camera.lens.model={lens}"]
    with tempfile.TemporaryDirectory() as tmp:
        summary = generate(load_config("quickstart", overrides), Path(tmp) / "d", show_progress=False)
    per_sample_wall = summary.worker_s / num_samples
    per_sample_render = summary.render_s / num_samples
    return {"resolution": resolution, "samples_per_s": 1.0 / per_sample_wall,
            "wall_s_per_sample": per_sample_wall, "cycles_s_per_sample": per_sample_render,
            "overhead_ratio": per_sample_wall / per_sample_render,
            "startup_s": summary.wall_s - summary.worker_s}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=4)
    parser.add_argument("--spp", type=int, default=32)
    parser.add_argument("--lens", default="pinhole", help="camera.lens.model (e.g. fisheye_equisolid)")
    parser.add_argument("--resolutions", type=int, nargs="+", default=[256, 512])
    args = parser.parse_args(argv)
    print(f"render benchmark: {args.samples} samples each, {args.spp} spp, lens {args.lens}, Cycles CPU")
    for resolution in args.resolutions:
        row = measure(resolution, args.samples, args.spp, args.lens)
        print(f"  {resolution}²: {row['samples_per_s']:.3f} samples/s "
              f"(worker {row['wall_s_per_sample']:.2f} s/sample, Cycles alone "
              f"{row['cycles_s_per_sample']:.2f} s/sample, overhead ratio {row['overhead_ratio']:.3f}, "
              f"goal <= 1.15; process start-up {row['startup_s']:.1f} s once)")


if __name__ == "__main__":
    main()
