"""`make bench`: every benchmark in turn, each printing its figures and its baseline ratio."""
from __future__ import annotations

import importlib

BENCHMARKS = (("bench_cli", []), ("bench_dry_run", []), ("bench_bodies", []), ("bench_body_layer", []), ("bench_pose", []),
              ("bench_camera", []), ("bench_evaluate", ["--quick"]), ("bench_tz", []), ("bench_render", []), ("bench_quality", ["--quick"]),
              ("bench_render_updates", []), ("bench_fixed_cost", []),
              ("bench_soak", ["--quick"]))
"""(module, its arguments): the soak and the render-quality sweep run their quick modes here; the
full ones are ``python -m benchmarks.bench_soak`` (1,000 samples, ~10 min on 2 cores) and
``python -m benchmarks.bench_quality`` (adds 512², ~2 h on 2 cores)."""


def main() -> None:
    for name, args in BENCHMARKS:
        print(f"\n=== benchmarks.{name} {' '.join(args)}", flush=True)
        importlib.import_module(f"benchmarks.{name}").main(args)


if __name__ == "__main__":
    main()
