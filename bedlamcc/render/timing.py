"""What one sample costs at a few image sizes, measured in a render process (imports bpy): the
quick measurement of ``bedlamcc generate --dry-run`` (``bedlamcc.estimate.quick_rate``
extrapolates it to the config's own size).

A sample is timed with every step a shard spends on it, one after another
(:func:`bedlamcc.render.shard_job.render_sample`): its spec (body, pose, camera, lighting draws),
placing, the Cycles render, labels and encoding; ``generate`` places the next sample and
finishes the last while Cycles renders (``render_in_turn``), so it can be that much faster. One scene serves
every size (only its resolution changes; a new scene's first sync would bias the larger size);
the config's first sample renders once untimed (Cycles' kernels and first sync: what a worker
pays once), then every size renders samples 1..N timed, whose means are kept: samples differ by 2x in cost (a person filling the frame costs
more than one far away), so several are needed, and the same ones at every size.
"""
from __future__ import annotations

import statistics
import time

from bedlamcc.config.dataset import DatasetConfig
from bedlamcc.render.shard_job import process_state, render_sample, sample_spec

TAR_BYTES_PER_FILE = 1024
"""A tar member's header and padding, on average (512 B header, half a 512 B block of padding)."""


IMAGE_FILES = ("png", "depth.exr", "seg.png")
"""The sample's members whose size grows with the image (the labels' do not)."""


def resized(cfg: DatasetConfig, width: int, height: int) -> DatasetConfig:
    """``cfg`` with its render resolution set to ``width`` x ``height`` px, nothing else changed."""
    render = cfg.render.model_copy(update={"resolution": (int(width), int(height))})
    return cfg.model_copy(update={"render": render})


def time_sample(cfg: DatasetConfig, state: dict, index: int) -> dict:
    """Wall and Cycles seconds of sample ``index`` of ``cfg``, and its shard bytes: those of
    its image files and those of its labels (tar headers included)."""
    start = time.perf_counter()
    spec = sample_spec(cfg, index, state)
    _, files, _, cycles = render_sample(cfg, spec, state)
    wall = time.perf_counter() - start
    sizes = {name: len(data) + TAR_BYTES_PER_FILE for name, data in files.items()}
    image = sum(sizes[name] for name in IMAGE_FILES)
    return {"wall_s": wall, "cycles_s": cycles, "image_bytes": image, "label_bytes": sum(sizes.values()) - image}


def time_sizes(cfg_data: dict, sizes: list[tuple[int, int]], samples: int = 3) -> dict:
    """For each ``(width, height)`` in ``sizes``: the mean wall and Cycles seconds and bytes of
    samples ``1..samples`` of the config ``cfg_data`` (a config record) rendered at that size.
    Returns ``{"rows": [{"pixels", "wall_s", "cycles_s", "image_bytes", "label_bytes"}, ...],
    "device": Cycles' device}``."""
    cfg = DatasetConfig.model_validate(cfg_data)
    state = process_state(resized(cfg, *sizes[0]))
    scene = state["renderer"].handles.scene
    rows = []
    for width, height in sizes:
        sized = resized(cfg, width, height)
        scene.render.resolution_x, scene.render.resolution_y = width, height  # one scene, every size
        if not rows:
            time_sample(sized, state, 0)  # untimed: Cycles' kernels and its first scene sync
        timed = [time_sample(sized, state, index) for index in range(1, samples + 1)]
        rows.append({"pixels": width * height, **{key: statistics.fmean(t[key] for t in timed) for key in timed[0]}})
    return {"rows": rows, "device": state["renderer"].device}
