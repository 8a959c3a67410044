"""Regenerate every picture in docs/img from the current code (``make figures``).

Renders its own small data (the quickstart preset: 48 samples at 128 px, plus 4 near/far
renders) into ``--work`` (resumable: a second run re-renders nothing) and writes:

    near_far.png              tools/make_render_figure.py (near and far renders)
    preview_quickstart.png    bedlamcc preview DATA --split test --n 12
    stats_distributions.png   bedlamcc stats DATA (distributions.png)
    stats_tz_cdf.png          bedlamcc stats DATA (tz_cdf.png)
    camera_overlays.png       blade solve-camera --data DATA --split test --tz gt --limit 4
    bodies_anny.png           tools/make_body_grid.py
    bodies_smplx.png          tools/make_body_grid.py (synthetic SMPL-X-format test humanoid)
    poses_64.png              tools/make_body_grid.py (64 label meshes of the paper pose space)
    tz_scatter.png            blade eval-tz, only with --tz-checkpoint and --tz-data (the README's
                              comes from the 21-min CPU training run on cpu-study)
    astronaut_overlay.png     blade predict on scikit-image's astronaut with the shipped default models
    egocentric.png            bedlamcc preview of 9 samples of the egocentric preset (128², 4 spp)
    pose_overlays.png         blade eval-pose (with --pose-checkpoint and --pose-data)
    pose_vs_tz.png            the same evaluation
    render_quality.png        python -m benchmarks.bench_quality --quick, only with --render-quality
    render_samples.png        (~15 min on 2 cores; references cached in out/bench_quality)
    render_quality_512.png    the 512² re-check of the paper preset's candidates on 4 samples, only
                              with --render-quality-512 (~10 min; ~80 more without the references
                              cached in out/bench_quality_512)

PNGs over ``MAX_BYTES`` are re-saved with a 256-colour palette (octree, dithered: smooth
colour maps stay smooth).

    .venv/bin/python tools/make_figures.py [--out docs/img] [--work out/figures]
"""
from __future__ import annotations

import argparse
import itertools
import shutil
import sys
from pathlib import Path

from PIL import Image

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

MAX_BYTES = 300_000


def shrink_png(path: Path, limit: int = MAX_BYTES) -> int:
    """Re-save ``path`` with an adaptive 256-colour palette if it is over ``limit`` bytes;
    returns its final size."""
    if path.stat().st_size > limit:
        image = Image.open(path).convert("RGB")
        image.quantize(256, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.FLOYDSTEINBERG).save(
            path, optimize=True)
    return path.stat().st_size


def quickstart_data(work: Path) -> Path:
    """The quickstart dataset (rendered once, then kept)."""
    from bedlamcc.config.dataset import load_config
    from bedlamcc.generation import generate

    folder = work / "quickstart"
    print(generate(load_config("quickstart"), folder, workers=1, show_progress=True).text())
    return folder


def dataset_figures(data: Path, work: Path, out: Path) -> list[Path]:
    """Preview sheet and the stats plots of ``data``."""
    from bedlamcc.inspect.preview import write_preview
    from bedlamcc.inspect.stats import dataset_stats

    stats = dataset_stats(data, work / "stats")
    copies = {"distributions.png": "stats_distributions.png", "tz_cdf.png": "stats_tz_cdf.png"}
    written = [Path(shutil.copyfile(stats.out_dir / a, out / b)) for a, b in copies.items()]
    written.append(write_preview(data, out / "preview_quickstart.png", split="test", count=12))
    return written


def camera_figure(data: Path, work: Path, out: Path, count: int = 4) -> Path:
    """Solved cameras (GT Tz) of the first test samples against the heuristic ones."""
    from bedlamcc.shards import iter_samples, load_topology
    from blade.camera.evaluate import solve_dataset, write_report

    topology = load_topology(data)
    samples = itertools.islice(iter_samples(data, "test"), count)
    results = solve_dataset(samples, topology["faces"], topology["vertex_part"], tz_source="gt",
                            n_overlays=count)
    write_report(results, work / "camera")
    return Path(shutil.copyfile(work / "camera" / "camera_overlays.png", out / "camera_overlays.png"))


def tz_figure(checkpoint: Path, data: Path, work: Path, out: Path) -> Path:
    """F^Tz predicted vs label Tz on the test split of ``data``."""
    from blade.tz.evaluate import eval_tz

    eval_tz(checkpoint, data, "test", work / "eval")
    return Path(shutil.copyfile(work / "eval" / "tz_scatter.png", out / "tz_scatter.png"))


def astronaut_figure(work: Path, out: Path) -> Path:
    """``blade predict`` with the shipped defaults on scikit-image's astronaut photograph."""
    from skimage import data as skimage_data

    from blade.wild.run import predict_photos

    photo = work / "photos" / "astronaut.png"
    photo.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(skimage_data.astronaut()).save(photo)
    if predict_photos([str(photo)], work / "predict", tz=None, pose=None, masks=None, device="cpu"):
        raise SystemExit("blade predict failed on the astronaut")
    return Path(shutil.copyfile(work / "predict" / "astronaut_overlay.png", out / "astronaut_overlay.png"))


def pose_figures(checkpoint: Path, data: Path, work: Path, out: Path) -> list[Path]:
    """F^pose on the test split of ``data``: its overlays and its errors against Tz."""
    from blade.pose.evaluate import eval_pose

    eval_pose(checkpoint, data, "test", work / "eval-pose")
    return [Path(shutil.copyfile(work / "eval-pose" / name, out / name))
            for name in ("pose_overlays.png", "pose_vs_tz.png")]


def render_quality_figures(out: Path) -> list[Path]:
    """Render cost against quality at 256² (the quick mode of benchmarks.bench_quality, in its
    own folder, so its cached references serve both commands)."""
    from benchmarks import bench_quality

    bench_quality.main(["--quick"])
    copies = {"quality_256.png": "render_quality.png", "samples_256.png": "render_samples.png"}
    return [Path(shutil.copyfile(bench_quality.OUT / a, out / b)) for a, b in copies.items()]


def egocentric_figure(work: Path, out: Path) -> Path:
    """``bedlamcc preview`` of 9 samples of the ``egocentric`` preset at 128², 4 spp."""
    from bedlamcc.config.dataset import load_config
    from bedlamcc.generation import generate
    from bedlamcc.inspect.preview import write_preview

    data = work / "egocentric"
    generate(load_config("egocentric", ["num_samples=9", "shard_size=9", "render.resolution=[128, 128]",
                                        "render.samples=4"]), data, show_progress=False)
    return write_preview(data, out / "egocentric.png", count=9)


def render_quality_512_figure(out: Path) -> Path:
    """The paper preset's candidates at 512² on 4 samples (benchmarks.bench_quality's
    PAPER_CANDIDATES, the baseline and the presets)."""
    from benchmarks import bench_quality

    folder = Path("out/bench_quality_512")
    bench_quality.main(["--quick", "--resolutions", "512", "--samples", "4", "--skip-costs",
                        "--out", str(folder), "--only", *bench_quality.PAPER_CANDIDATES])
    return Path(shutil.copyfile(folder / "quality_512.png", out / "render_quality_512.png"))


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/img"), help="where the PNGs go")
    parser.add_argument("--work", type=Path, default=Path("out/figures"), help="renders and reports")
    parser.add_argument("--tz-checkpoint", type=Path, help="F^Tz checkpoint for tz_scatter.png")
    parser.add_argument("--tz-data", type=Path, help="dataset for tz_scatter.png (e.g. out/cpu-study)")
    parser.add_argument("--pose-checkpoint", type=Path, help="F^pose checkpoint for pose_overlays.png")
    parser.add_argument("--pose-data", type=Path, help="dataset for pose_overlays.png (e.g. out/cpu-study)")
    parser.add_argument("--render-quality", action="store_true",
                        help="also run the render quality benchmark for render_quality.png")
    parser.add_argument("--render-quality-512", action="store_true",
                        help="also re-check the paper preset's candidates at 512² for render_quality_512.png")
    args = parser.parse_args(argv)
    import make_body_grid
    import make_render_figure

    args.out.mkdir(parents=True, exist_ok=True)
    data = quickstart_data(args.work)
    written = [make_render_figure.main(["--out", str(args.out / "near_far.png"),
                                        "--work", str(args.work / "near_far")])]
    written += dataset_figures(data, args.work, args.out)
    written.append(camera_figure(data, args.work, args.out))
    make_body_grid.main(["--out", str(args.out)])
    written += [args.out / "bodies_anny.png", args.out / "bodies_smplx.png", args.out / "poses_64.png"]
    written.append(astronaut_figure(args.work, args.out))
    written.append(egocentric_figure(args.work, args.out))
    if args.tz_checkpoint and args.tz_data:
        written.append(tz_figure(args.tz_checkpoint, args.tz_data, args.work, args.out))
    if args.pose_checkpoint and args.pose_data:
        written += pose_figures(args.pose_checkpoint, args.pose_data, args.work, args.out)
    if args.render_quality:
        written += render_quality_figures(args.out)
    if args.render_quality_512:
        written.append(render_quality_512_figure(args.out))
    for path in written:
        print(f"{path}: {shrink_png(path) / 1000:.0f} KB")


if __name__ == "__main__":
    main()
