"""What a generate run will cost: a time and disk estimate from a measured render rate
(``bedlamcc generate --dry-run`` measures one; large real runs print the estimate line after
their first shard). What the run would render is ``bedlamcc.plan``.

Two measurements: :func:`quick_rate` times a sample at 1/8 and 1/4 of the config's width and
height and extrapolates linearly in the pixel count (a fixed part per sample plus a part per
pixel: path tracing, denoising and encoding all scale with the pixels), in about ten seconds
whatever the resolution; :func:`measure_rate` renders whole samples at the config's size.

Rates are per render worker: ``seconds_per_sample`` is wall time of one worker, so a dataset
costs ``num_samples × seconds_per_sample`` worker-seconds however it is split.
"""
from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

from bedlamcc.config.dataset import DatasetConfig
from bedlamcc.executors import run_local
from bedlamcc.shards import decode_sample, iter_raw_samples, plan_shards

LARGE_RUN = 1000
"""Runs of more samples than this print the estimate line once their first shard is done."""


@dataclass
class RenderRate:
    """A measured render rate of one worker on this machine."""

    seconds_per_sample: float  # wall time per sample, s
    bytes_per_sample: float  # shard bytes on disk per sample (tar headers included)
    samples: int  # how many samples the rate was measured on
    source: str  # where it was measured, for the printed line
    device: str | None = None  # the Cycles device the measured render used


def rate_from_records(records: list[dict], out_dir: Path, source: str) -> RenderRate:
    """A rate from shard completion records (their ``timing.wall_s`` excludes the worker's
    scene set-up) and the shards' sizes on disk."""
    count = sum(r["count"] for r in records)
    seconds = sum(r["timing"]["wall_s"] for r in records)
    size = sum((Path(out_dir) / r["path"]).stat().st_size for r in records)
    return RenderRate(seconds / count, size / count, count, source)


def measure_rate(cfg: DatasetConfig, samples: int = 3) -> RenderRate:
    """Render the first ``samples`` samples of ``cfg`` (one per shard, on one worker process)
    into a temp folder and time every one after the first (the first pays Cycles' warm-up)."""
    samples = max(2, samples)
    trial = cfg.model_copy(update={"num_samples": samples, "shard_size": 1})
    with tempfile.TemporaryDirectory(prefix="bedlamcc-estimate-") as folder:
        (Path(folder) / "shards").mkdir()
        plans = plan_shards(samples, 1)
        records = sorted(run_local(trial, Path(folder), plans, 1, False), key=lambda r: r["first_index"])
        rate = rate_from_records(records[1:], Path(folder),
                                 f"measured here on {samples - 1} sample(s) after a first one")
        first = decode_sample(next(iter_raw_samples(Path(folder) / records[0]["path"])))
        rate.device = first["labels"].render.get("device")
    return rate


QUICK_SCALE = 1 / 8
"""The quick measurement renders at 1/8 and 1/4 of the config's width and height ..."""
QUICK_MIN_SIDE = 16
"""... px, or, for small images, with the shorter side at 16 and 32 px (two distinct sizes)."""


def quick_sizes(resolution: list[int] | tuple[int, int]) -> list[tuple[int, int]]:
    """The two ``(width, height)`` the quick measurement renders for ``resolution``, in the
    config's aspect ratio."""
    width, height = resolution
    small = max(QUICK_SCALE, QUICK_MIN_SIDE / min(width, height))
    return [(max(1, round(width * s)), max(1, round(height * s))) for s in (small, 2 * small)]


def extrapolate(rows: list[dict], key: str, pixels: int) -> float:
    """The line through two measured ``(pixels, rows[i][key])`` points, at ``pixels``, with
    neither its intercept nor its slope below zero (timing noise cannot make a sample free)."""
    (p1, y1), (p2, y2) = ((r["pixels"], r[key]) for r in rows)
    slope = max(0.0, (y2 - y1) / (p2 - p1)) if p2 != p1 else 0.0
    intercept = max(0.0, y1 - slope * p1)
    return intercept + slope * pixels


QUICK_SAMPLES = 2
"""Samples timed at each size by the quick measurement (after an untimed first one)."""


def quick_rate(cfg: DatasetConfig, samples: int = QUICK_SAMPLES) -> RenderRate:
    """The rate of ``cfg`` extrapolated from ``samples`` samples rendered at each of
    :func:`quick_sizes` in one render process (see the module docstring): time linearly in
    the pixel count; image bytes in proportion to it from the larger size (an upper bound:
    larger images compress better), label bytes as measured."""
    from bedlamcc.executors import run_timing

    sizes = quick_sizes(cfg.render.resolution)
    rows = run_timing(cfg, sizes, samples)
    pixels = cfg.render.resolution[0] * cfg.render.resolution[1]
    larger = rows["rows"][-1]
    size = larger["image_bytes"] * pixels / larger["pixels"] + larger["label_bytes"]
    shown = " and ".join(f"{w}x{h}" for w, h in sizes)
    return RenderRate(extrapolate(rows["rows"], "wall_s", pixels), size, samples * len(sizes),
                      f"extrapolated from {samples} samples timed at {shown} px here "
                      f"(--measure full renders at {cfg.render.resolution[0]}x{cfg.render.resolution[1]})",
                      rows["device"])


def duration_text(seconds: float) -> str:
    """``42 s``, ``12.5 min``, ``3.2 h`` or ``530 days``."""
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.1f} min"
    if seconds < 2 * 86400:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:,.0f} days" if seconds >= 100 * 86400 else f"{seconds / 86400:.1f} days"


def bytes_text(size: float) -> str:
    """Decimal units: ``490 KB``, ``1.0 TB``."""
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("KB", 1e3)):
        if size >= scale:
            return f"{size / scale:.3g} {unit}"
    return f"{size:.0f} B"


def estimate_line(num_samples: int, rate: RenderRate, workers: int = 1) -> str:
    """One line: worker time (and worker-days), wall time on ``workers``, disk, and where the
    rate came from."""
    total = num_samples * rate.seconds_per_sample
    work = (f"{total / 86400:,.0f} worker-days" if total >= 2 * 86400
            else f"{duration_text(total)} of worker time")
    wall = (f"; {duration_text(total / workers)} on {workers} workers with their own cores"
            if workers > 1 else "")
    return (f"estimate for {num_samples:,} samples: {rate.seconds_per_sample:.3g} s/sample per "
            f"worker -> {work}{wall}; "
            f"{bytes_text(num_samples * rate.bytes_per_sample)} on disk "
            f"({bytes_text(rate.bytes_per_sample)}/sample); rate {rate.source}")


def busy_note() -> str | None:
    """A warning when other work shares this machine's cores (the measured rate is then slower
    than an idle machine's), else None."""
    load, cores = os.getloadavg()[0], os.cpu_count() or 1
    if load <= cores:
        return None
    return (f"note: this machine is busy (load {load:.1f} on {cores} cores), so the measured rate "
            f"is slower than an idle machine's")


def first_shard_announcer(num_samples: int, out_dir: Path, workers: int, say):
    """A callback for each finished shard record that, for a run of more than ``LARGE_RUN``
    samples, calls ``say(estimate line)`` once, from the first shard's measured rate."""
    state = {"done": num_samples <= LARGE_RUN}

    def on_record(record: dict) -> None:
        if not state["done"]:
            state["done"] = True
            rate = rate_from_records([record], out_dir, f"of this run's first shard ({record['count']} samples)")
            say(estimate_line(num_samples, rate, workers))

    return on_record
