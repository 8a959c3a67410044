"""``blade solve-camera``: solve f and T on a split, against the heuristic cameras."""
from __future__ import annotations

import argparse
import itertools
from pathlib import Path

from bedlamcc.errors import ConfigError
from bedlamcc.shards import iter_samples, load_topology
from blade.solve_camera import solve_dataset, write_report


def add_solve_camera_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--data", required=True, help="dataset folder (bedlamcc generate --out)")
    parser.add_argument("--split", default="test", choices=("train", "val", "test"))
    parser.add_argument("--tz", default="gt", help="gt | noisy:SIGMA (relative, e.g. noisy:0.1) | "
                        "a F^Tz checkpoint file")
    parser.add_argument("--out", default=None, help="report folder (default DATA/camera-SPLIT-TZ)")
    parser.add_argument("--limit", type=int, default=None, help="solve only the first N samples")


def tz_source_of(text: str):
    """'gt', 'noisy:S' or a checkpoint path turned into the solver's Tz source."""
    if text == "gt" or text.startswith("noisy:"):
        return text
    if not Path(text).is_file():
        raise ConfigError(f"--tz {text!r} is neither gt, noisy:SIGMA nor a checkpoint file")
    from blade.predict import tz_predictor
    return tz_predictor(text)


def run_solve_camera(args: argparse.Namespace) -> int:
    data = Path(args.data)
    tz_source = tz_source_of(args.tz)
    topology = load_topology(data)
    samples = itertools.islice(iter_samples(data, args.split), args.limit)
    results = solve_dataset(samples, topology["faces"], topology["vertex_part"], tz_source=tz_source)
    label = args.tz.replace(":", "").replace("/", "_") if not Path(args.tz).is_file() else "checkpoint"
    out = Path(args.out) if args.out else data / f"camera-{args.split}-{label}"
    paths = write_report(results, out)
    print((out / "camera_report.md").read_text())
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0
