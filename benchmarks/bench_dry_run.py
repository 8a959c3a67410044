"""``bedlamcc generate --dry-run`` on the paper preset: the quick measurement (the default, goal
<= 10 s) against the full one (3 samples at 512²), wall time and the estimates they print.

    python -m benchmarks.bench_dry_run [--config paper]

Both run as a user runs them (a fresh ``bedlamcc`` process each); the ratio of their wall times
is the figure. Both time samples 1 and 2 (the quick one at 64² and 128², the full one at 512²), so
the ratio of their estimates is the extrapolation's error; ``--per-sample`` times samples 0-2 at
64², 128², 256² and 512² in one process (medians of 3) and prints each sample's extrapolated and
measured time at 512².
"""
from __future__ import annotations

import argparse
import re
import statistics
import subprocess
import sys
import tempfile
import time

GOAL_S = 10.0


def dry_run(config: str, measure: str) -> tuple[float, str]:
    """Wall seconds and the estimate line of one ``bedlamcc generate --dry-run --measure M``."""
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        done = subprocess.run([sys.executable, "-m", "bedlamcc.cli", "generate", "--config", config, "--out",
                               f"{folder}/d", "--dry-run", "--measure", measure],
                              check=True, capture_output=True, text=True)
        seconds = time.perf_counter() - start
    line = next(line for line in done.stdout.splitlines() if line.startswith("estimate"))
    return seconds, line


def per_sample(config: str) -> None:
    """Each of samples 0-2 timed at four sizes (median of 3); the line through the two
    smallest at the config's size."""
    from bedlamcc.config.dataset import load_config
    from bedlamcc.estimate import extrapolate
    from bedlamcc.render import timing
    from bedlamcc.render.shard_job import process_state

    cfg = load_config(config)
    width, height = cfg.render.resolution
    sizes = [(width // k, height // k) for k in (8, 4, 2, 1)]
    for index in range(3):
        rows = []
        for w, h in sizes:
            sized = timing.resized(cfg, w, h)
            state = process_state(sized)
            timing.time_sample(sized, state, index)  # untimed
            walls = [timing.time_sample(sized, state, index)["wall_s"] for _ in range(3)]
            rows.append({"pixels": w * h, "wall_s": statistics.median(walls)})
        guess = extrapolate(rows[:2], "wall_s", width * height)
        print(f"sample {index}: measured {rows[-1]['wall_s']:.2f} s at {width}x{height}, extrapolated from "
              f"{sizes[0][0]}² and {sizes[1][0]}² {guess:.2f} s ({guess / rows[-1]['wall_s']:.2f}x)")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="paper", help="dataset preset")
    parser.add_argument("--per-sample", action="store_true", help="also check the extrapolation sample by sample")
    args = parser.parse_args(argv)
    quick, quick_line = dry_run(args.config, "quick")
    full, full_line = dry_run(args.config, "full")
    rate = lambda line: float(re.search(r"([0-9.]+) s/sample", line).group(1))  # noqa: E731
    print(f"--measure quick: {quick:5.1f} s ({quick / GOAL_S:.2f}x the {GOAL_S:g} s goal), {rate(quick_line):.2f} s/sample")
    print(f"--measure full:  {full:5.1f} s, {rate(full_line):.2f} s/sample")
    print(f"quick / full wall time: {quick / full:.2f}x")
    if args.per_sample:
        per_sample(args.config)


if __name__ == "__main__":
    main()
