"""Body-model throughput: posed, world-placed meshes per second, for each backend.

Measures ``BodyModel.meshes`` on a batch of 64 sampled bodies against the baseline of 64
``BodyModel.mesh`` calls (batch 1 in a loop), in the same run, and prints both rates and their
ratio; also the rate of ``sample_body`` (procedural poses with the self-intersection test), and
the cost of determinism: one-body posing as generation does it (``LABEL_THREADS`` = 1 thread,
bitwise stable) against the same forward with torch's default thread count.
SMPL-X runs on the synthetic SMPL-X-format test humanoid unless ``--smplx-model`` names a real
file (the synthetic one has ~660 vertices against SMPL-X's 10,475, so it is far faster).

    python -m benchmarks.bench_bodies [--smplx-model SMPLX_NEUTRAL.npz] [--repeats 3]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from bedlamcc.bodies import BodyConfig, make_body_model
from bedlamcc.bodies.base import place_in_world
from bedlamcc.bodies.synthetic_smplx import write_synthetic_smplx
from bedlamcc.threads import LABEL_THREADS, torch_threads

BATCH = 64


def best_seconds(fn, repeats: int) -> float:
    """Fastest of ``repeats`` timed calls of ``fn`` (after one warm-up call)."""
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def bench_model(label: str, model, repeats: int) -> None:
    """Print sampling, batched and looped posing rates of one body model."""
    rngs = [np.random.default_rng(seed) for seed in range(BATCH)]
    sample_s = best_seconds(lambda: [model.sample_body(np.random.default_rng(s)) for s in range(BATCH)],
                            repeats)
    bodies = [model.sample_body(rng) for rng in rngs]
    batched_s = best_seconds(lambda: model.meshes(bodies), repeats)
    looped_s = best_seconds(lambda: [model.mesh(body) for body in bodies], repeats)
    default_threads = torch.get_num_threads()

    @torch.no_grad()
    def free_threads(body):
        with torch_threads(default_threads):
            pose = torch.as_tensor(body.pose[None], dtype=torch.float32)
            v, j = model(model.shape_tensor([body.shape]), pose)
            return place_in_world(v, j, torch.tensor([body.yaw], dtype=torch.float32))

    free_s = best_seconds(lambda: [free_threads(body) for body in bodies], repeats)
    vertices = len(model.vertex_part)
    print(f"{label:<28} V={vertices:>6}  sample_body {BATCH / sample_s:8.1f} bodies/s | "
          f"meshes(batch {BATCH}) {BATCH / batched_s:8.1f} bodies/s | "
          f"mesh() x{BATCH} loop {BATCH / looped_s:8.1f} bodies/s | "
          f"batched/loop x{looped_s / batched_s:.2f}")
    print(f"{'':<28} one body: {1000 * looped_s / BATCH:.1f} ms on {LABEL_THREADS} thread "
          f"(labels) vs {1000 * free_s / BATCH:.1f} ms on {default_threads} threads: "
          f"cost of determinism x{looped_s / free_s:.2f}")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--smplx-model", type=Path, help="SMPL-X npz (default: synthetic)")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads, CPU")
    bench_model("anny", make_body_model(BodyConfig()), args.repeats)
    with tempfile.TemporaryDirectory() as tmp:
        path = args.smplx_model or write_synthetic_smplx(Path(tmp) / "SMPLX_NEUTRAL.npz")
        label = "smplx" if args.smplx_model else "smplx (synthetic file)"
        model = make_body_model(BodyConfig(model="smplx", smplx={"model_path": path}))
        bench_model(label, model, args.repeats)


if __name__ == "__main__":
    main()
