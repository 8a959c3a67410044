"""``bedlamcc`` command line: generate, config, verify, stats, preview, images, merge, scene.

Every command reports bad input as one clear line (exit code 2) instead of a traceback.
"""
from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from bedlamcc.cli_base import (
    HelpFormatter,
    OneLineParser,
    add_examples,
    fraction,
    non_negative_int,
    package_version,
    positive_int,
    run_command,
)
from bedlamcc.config.presets import SPLITS, dataset_preset_names
from bedlamcc.errors import ConfigError


def load_config(name_or_path, overrides):
    """``bedlamcc.config.dataset.load_config``, imported on use so that ``--help`` stays instant."""
    from bedlamcc.config.dataset import load_config as load

    return load(name_or_path, overrides)


def _config_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", required=True, help=f"preset name ({', '.join(dataset_preset_names())}) "
                        "or a YAML file")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a config key, e.g. camera.distance.near_fraction=0.9")


def _terminate_as_interrupt(signum, frame):
    """SIGTERM handler: stop like Ctrl-C (workers stopped, temporaries removed, one line)."""
    raise KeyboardInterrupt


def cmd_generate(args) -> int:
    from bedlamcc.generation import generate, parse_shard_range, parse_slice, slice_of
    from bedlamcc.shards import plan_shards

    signal.signal(signal.SIGTERM, _terminate_as_interrupt)  # e.g. a SLURM job's end: as Ctrl-C
    overrides = list(args.overrides)
    if args.num_samples is not None:
        overrides.append(f"num_samples={args.num_samples}")
    cfg = load_config(args.config, overrides)
    if args.dry_run:
        return dry_run(cfg, Path(args.out), args.workers, args.measure)
    shard_range = parse_shard_range(args.shard_range)
    if args.slice:
        index, count = parse_slice(args.slice)
        shard_range = slice_of(index, count, len(plan_shards(cfg.num_samples, cfg.shard_size)))
    summary = generate(cfg, Path(args.out), workers=args.workers, shard_range=shard_range,
                       show_progress=not args.quiet, executor=args.executor, address=args.address)
    print(summary.text())
    return 0


MEASURES = ("quick", "full", "none")
"""``--dry-run --measure``: quick (1/8 and 1/4 size, extrapolated), full (3 samples at the
config's size), none (the plan only)."""


def dry_run(cfg, out: Path, workers: int, measure: str) -> int:
    """Print the plan and, unless ``measure`` is ``none``, a time and disk estimate."""
    from bedlamcc.estimate import busy_note, estimate_line, measure_rate, quick_rate, quick_sizes
    from bedlamcc.plan import plan_text

    print(plan_text(cfg, out), flush=True)
    if measure == "none":
        return 0
    if measure == "quick":
        shown = " and ".join(f"{w}x{h}" for w, h in quick_sizes(cfg.render.resolution))
        print(f"measuring: timing samples of this config at {shown} px in a temp folder ...", flush=True)
        rate = quick_rate(cfg)
    else:
        print("measuring: rendering 3 samples of this config in a temp folder ...", flush=True)
        rate = measure_rate(cfg, 3)
    print(f"  measured render used device {rate.device}")
    print(estimate_line(cfg.num_samples, rate, workers))
    if busy_note():
        print(busy_note())
    return 0


def cmd_config(args) -> int:
    from bedlamcc.config.doc import annotated_yaml

    cfg = load_config(args.config, args.overrides)
    header = (f"bedlamcc dataset config: {args.config}"
              + "".join(f" --set {o}" for o in args.overrides)
              + "\nResolved (every key, defaults included); comments give meaning and units.\n"
              "Save it, edit it and pass it back: bedlamcc generate --config FILE.yaml ...")
    print(annotated_yaml(cfg, header), end="")
    return 0


def cmd_verify(args) -> int:
    from bedlamcc.inspect.verify import verify_dataset

    report = verify_dataset(dataset_of(args), mask_every=args.mask_every, min_iou=args.min_iou)
    print(report.text())
    return 0 if report.ok else 1


def cmd_stats(args) -> int:
    from bedlamcc.inspect.stats import dataset_stats

    result = dataset_stats(dataset_of(args), Path(args.out), show_progress=True)
    print(result.text())
    return 0


def cmd_preview(args) -> int:
    from bedlamcc.inspect.preview import write_preview

    path = write_preview(dataset_of(args), Path(args.out), split=args.split, count=args.n,
                         show_progress=True)
    print(f"wrote {path}")
    return 0


def cmd_images(args) -> int:
    from bedlamcc.inspect.image_export import export_images

    count = export_images(dataset_of(args), Path(args.out), split=args.split, limit=args.limit,
                          masks=Path(args.masks) if args.masks else None)
    print(f"wrote {count} images to {args.out}" + (f" and their person masks to {args.masks}" if args.masks else ""))
    return 0


def cmd_merge(args) -> int:
    from bedlamcc.merge import merge_datasets

    parts = list(args.parts)
    out = args.out or (parts.pop(0) if parts else None)  # a bare first folder: the older spelling
    if out is None:
        raise ConfigError("--out DIR is required: the dataset folder to complete")
    manifest = merge_datasets(Path(out), [Path(p) for p in parts])
    print(f"merged {manifest['num_samples']} samples in {len(manifest['shards'])} shards: "
          f"{out}/manifest.json")
    return 0


def cmd_scene(args) -> int:
    from bedlamcc.render.save_scene import save_base_scene

    save_base_scene(load_config(args.config, args.overrides), Path(args.out))
    print(f"wrote {args.out}")
    return 0


def _add_dataset(parser: argparse.ArgumentParser) -> None:
    """``--data DIR``, the dataset folder, as in every blade command (a bare DIR still parses)."""
    parser.add_argument("--data", dest="dataset", default=None, metavar="DIR",
                        help="dataset folder (bedlamcc generate --out)")
    parser.add_argument("dataset_positional", nargs="?", default=None, help=argparse.SUPPRESS)


def dataset_of(args: argparse.Namespace) -> Path:
    """The dataset folder of ``--data DIR`` (or the older bare DIR); ConfigError without one."""
    given = {value for value in (args.dataset, args.dataset_positional) if value is not None}
    if len(given) != 1:
        raise ConfigError("--data DIR is required once: the dataset folder (bedlamcc generate --out)"
                          if not given else f"two dataset folders given: {' and '.join(sorted(given))}")
    return Path(given.pop())


EXAMPLES = {
    "generate": ("bedlamcc generate --config quickstart --out out/quick --workers 2",
                 "bedlamcc generate --config paper --out out/paper --dry-run",
                 "bedlamcc generate --config paper --out /shared/paper --slice $SLURM_ARRAY_TASK_ID/100"),
    "config": ("bedlamcc config paper > my.yaml",),
    "verify": ("bedlamcc verify --data out/quick",),
    "stats": ("bedlamcc stats --data out/quick --out out/quick-stats",),
    "preview": ("bedlamcc preview --data out/quick --split test --n 12 --out preview.png",),
    "images": ("bedlamcc images --data out/quick --split test --out out/photos --masks out/masks",),
    "merge": ("bedlamcc merge --out /shared/paper",),
    "scene": ("bedlamcc scene --config quickstart --out scene.blend",),
}
"""One or more command lines per command, shown at the end of its --help."""


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="bedlamcc", description=__doc__.splitlines()[0].replace("``", ""),
                           formatter_class=HelpFormatter)
    parser.add_argument("--version", action="version", version=f"%(prog)s {package_version()}")
    sub = parser.add_subparsers(dest="command", required=True)

    def command(name: str, help_text: str) -> argparse.ArgumentParser:
        parser = sub.add_parser(name, help=help_text, description=help_text, formatter_class=HelpFormatter)
        add_examples(parser, *EXAMPLES[name])
        return parser

    gen = command("generate", "render a dataset into shards (resumable; --dry-run: plan and estimate only)")
    _config_args(gen)
    gen.add_argument("--out", required=True, help="dataset folder")
    gen.add_argument("--num-samples", type=positive_int, help="shortcut for --set num_samples=N (default: the config's)")
    gen.add_argument("--workers", type=positive_int, default=1, help="local render processes")
    gen.add_argument("--shard-range", help="render shards START:STOP only (then bedlamcc merge)")
    gen.add_argument("--slice", help="render slice INDEX/COUNT of the shards (e.g. $SLURM_ARRAY_TASK_ID/100)")
    gen.add_argument("--executor", choices=("local", "ray"), default="local",
                     help="where shards render: local processes or a Ray cluster")
    gen.add_argument("--address", default=None, help="Ray cluster address (executor ray)")
    gen.add_argument("--quiet", action="store_true", help="no progress bar: print only the summary")
    gen.add_argument("--dry-run", action="store_true", help="render nothing: print the plan "
                     "(samples per split, shards, render settings, what --out holds) and a time "
                     "and disk estimate")
    gen.add_argument("--measure", choices=MEASURES, default="quick", help="with --dry-run: how the "
                     "rate is measured: quick (samples at 1/8 and 1/4 of the size, extrapolated; "
                     "about 10 s), full (3 samples at the config's size, the first untimed), none "
                     "(the plan only)")
    gen.set_defaults(func=cmd_generate)

    con = command("config", "print a preset's resolved config as YAML, every key commented")
    con.add_argument("config", help=f"preset name ({', '.join(dataset_preset_names())}) or a YAML file")
    con.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                     help="override a config key, e.g. render.samples=16")
    con.set_defaults(func=cmd_config)

    ver = command("verify", "check shards against the manifest and labels")
    _add_dataset(ver)
    ver.add_argument("--mask-every", type=non_negative_int, default=10,
                     help="compare the mask with the projected mesh on every N-th sample (0: none; "
                          "the cheap mask, box and depth checks run on every sample)")
    ver.add_argument("--min-iou", type=fraction, default=0.95, help="mask vs projected mesh IoU threshold")
    ver.set_defaults(func=cmd_verify)

    sta = command("stats", "distribution plots and KS agreement with the config")
    _add_dataset(sta)
    sta.add_argument("--out", required=True, help="folder for stats.json and PNG plots")
    sta.set_defaults(func=cmd_stats)

    pre = command("preview", "contact sheet of samples with the mesh overlaid")
    _add_dataset(pre)
    pre.add_argument("--out", required=True, help="PNG file")
    pre.add_argument("--split", default=None, choices=SPLITS, help="only samples of this split (default: all)")
    pre.add_argument("--n", type=positive_int, default=25, help="number of samples")
    pre.set_defaults(func=cmd_preview)

    ima = command("images", "rendered samples as PNG files (and person masks), e.g. for blade predict")
    _add_dataset(ima)
    ima.add_argument("--out", required=True, help="folder for KEY.png")
    ima.add_argument("--split", default="test", choices=SPLITS, help="which split")
    ima.add_argument("--limit", type=positive_int, default=None, help="only the first N samples")
    ima.add_argument("--masks", default=None, metavar="FOLDER", help="also write KEY.png person masks here")
    ima.set_defaults(func=cmd_images)

    mer = command("merge", "aggregate sliced runs into one manifest")
    mer.add_argument("--out", default=None, metavar="DIR", help="dataset folder to complete")
    mer.add_argument("parts", nargs="*", metavar="PART", help="other output folders whose shards to move in")
    mer.set_defaults(func=cmd_merge)

    sce = command("scene", "save the base Blender scene as a .blend")
    _config_args(sce)
    sce.add_argument("--out", required=True, help=".blend file")
    sce.set_defaults(func=cmd_scene)
    return parser


def main(argv: list[str] | None = None) -> int:
    return run_command(build_parser().parse_args(argv), "bedlamcc")


if __name__ == "__main__":
    sys.exit(main())
