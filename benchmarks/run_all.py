"""`make bench`: every benchmark in turn, each printing its figures and its baseline ratio."""
from __future__ import annotations

import importlib

BENCHMARKS = ("bench_cli", "bench_bodies", "bench_body_layer", "bench_pose", "bench_camera", "bench_tz", "bench_render")


def main() -> None:
    for name in BENCHMARKS:
        print(f"\n=== benchmarks.{name}", flush=True)
        importlib.import_module(f"benchmarks.{name}").main([])


if __name__ == "__main__":
    main()
