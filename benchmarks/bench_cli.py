"""Start-up time of the command lines: ``blade --help`` and ``bedlamcc --help`` (goal < 1 s)
against a bare Python.

    python -m benchmarks.bench_cli [--runs 5]

Each figure is the median wall time of fresh processes (``python -m blade.cli --help`` and its
subcommands); ``python -c pass`` is the floor and ``import torch`` what the parsers must avoid.
Before the parsers moved into ``blade/cli.py`` with lazy imports, ``blade --help`` took 6.4 s
on the 2-core development machine; after, 0.1 s. ``bedlamcc --help`` took 3.6 s (a config import
pulled torch and scipy); after lazy body-model imports, 0.3 s.
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

COMMANDS = {
    "python -c pass": ["-c", "pass"],
    "python -c 'import torch'": ["-c", "import torch"],
    "blade --help": ["-m", "blade.cli", "--help"],
    "blade train-tz --help": ["-m", "blade.cli", "train-tz", "--help"],
    "blade eval-tz --help": ["-m", "blade.cli", "eval-tz", "--help"],
    "bedlamcc --help": ["-m", "bedlamcc.cli", "--help"],
    "bedlamcc generate --help": ["-m", "bedlamcc.cli", "generate", "--help"],
}
GOAL_S = 1.0


def wall_time(args: list[str], runs: int) -> float:
    """Median seconds of ``runs`` fresh ``python ARGS`` processes."""
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        subprocess.run([sys.executable, *args], check=True, stdout=subprocess.DEVNULL)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="processes per command (median)")
    args = parser.parse_args(argv)
    for name, command in COMMANDS.items():
        seconds = wall_time(command, args.runs)
        verdict = "" if not name.startswith(("blade", "bedlamcc")) else f"  ({seconds / GOAL_S:.2f}x the {GOAL_S:g} s goal)"
        print(f"{name:28s} {seconds:6.3f} s{verdict}")


if __name__ == "__main__":
    main()
