"""`make bench`: every benchmark in turn, each printing its figures and its baseline ratio."""
from __future__ import annotations

import importlib

BENCHMARKS = (("bench_cli", []), ("bench_bodies", []), ("bench_body_layer", []), ("bench_pose", []),
              ("bench_camera", []), ("bench_evaluate", ["--quick"]), ("bench_tz", []), ("bench_render", []), ("bench_soak", ["--quick"]))
"""(module, its arguments): the soak runs its quick mode here; the full one is
``python -m benchmarks.bench_soak`` (1,000 samples, ~10 min on 2 cores)."""


def main() -> None:
    for name, args in BENCHMARKS:
        print(f"\n=== benchmarks.{name} {' '.join(args)}", flush=True)
        importlib.import_module(f"benchmarks.{name}").main(args)


if __name__ == "__main__":
    main()
