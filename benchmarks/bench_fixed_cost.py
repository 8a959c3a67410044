"""The fixed cost of a sample in the shard loop, with the helper thread and without it (the
baseline), measured in the same run, at the paper preset.

    python -m benchmarks.bench_fixed_cost [--resolution 256] [--count 8] [--repeats 2]

The loop is ``bedlamcc.render.shard_job.render_in_turn`` as ``generate`` runs it: the samples'
specs, placing, Cycles, the EXR read back, labels and encoding. ``overlap`` gives placing the
next sample and finishing the last to a helper thread while Cycles renders; ``in turn`` runs
every step on one thread. Each mode renders ``count`` samples of one HDRI (a shard renders its
samples grouped by HDRI) at 1 and 4 samples per pixel without denoising and at the paper
preset's own setting, the modes alternating, ``repeats`` times. A sample's fixed cost is the
intercept of the loop's wall time over samples per pixel, t(1) - (t(4) - t(1)) / 3, plus the
HDRI's importance map times the maps a paper shard builds per sample
(``bench_quality.hdri_switches_per_sample``); its share is that over the wall time at the paper
setting (goal: <= 5 % at 256²). Everything a sample costs beyond tracing is in it: Cycles'
per-render set-up, scene sync and EXR write, and whatever of our own steps the helper does not
hide. Medians over the repeats.
"""
from __future__ import annotations

import argparse
import statistics
import time

from benchmarks.bench_quality import (
    DEFAULT_WORLD_MAP,
    SampleRenderer,
    hdri_switches_per_sample,
    load_render,
    one_hdri_samples,
    paper_config,
)

ONE_SPP, FOUR_SPP = {"samples": 1, "denoise": False}, {"samples": 4, "denoise": False}
MODES = {"in turn": False, "overlap": True}


def loop_seconds(renderer: SampleRenderer, indices: list[int], render: dict, overlap: bool,
                 untimed: int) -> float:
    """Wall seconds per sample of the shard loop over ``indices`` at the render setting
    ``render``, after an untimed render of sample ``untimed`` (which sets it)."""
    from bedlamcc.render.shard_job import helper_executor, render_in_turn, sample_spec
    from bedlamcc.shards import ShardPlan

    renderer.render(untimed, render)
    start = time.perf_counter()
    specs = {index: sample_spec(renderer.cfg, index, renderer.state) for index in indices}
    with helper_executor(overlap) as helper:
        render_in_turn(renderer.cfg, ShardPlan(0, indices[0], len(indices)), specs, renderer.state, helper)
    return (time.perf_counter() - start) / len(indices)


def map_seconds(renderer: SampleRenderer, sample: int, other: int) -> float:
    """The importance map's build: a 1-spp render of ``sample`` after one under another HDRI,
    less the same render after one under its own (medians of two)."""
    after_other, after_own = [], []
    for _ in range(2):
        renderer.render(other, ONE_SPP)
        after_other.append(renderer.render(sample, ONE_SPP)[1])
        after_own.append(renderer.render(sample, ONE_SPP)[1])
    return max(0.0, statistics.median(after_other) - statistics.median(after_own))


def measure(resolution: int, count: int, repeats: int) -> dict:
    """Per mode: medians of t(1), t(4) and the paper setting's wall seconds per sample, the
    fixed cost per sample and its share."""
    paper = load_render("paper")
    renderer = SampleRenderer(paper_config(resolution, paper.get("world_map_resolution", DEFAULT_WORLD_MAP)))
    group, other = one_hdri_samples(renderer, count + 1)
    maps = map_seconds(renderer, group[0], other) * hdri_switches_per_sample(
        renderer.cfg, len(renderer.state["hdris"]))
    times = {mode: {"1": [], "4": [], "paper": []} for mode in MODES}
    for _ in range(repeats):
        for mode, overlap in MODES.items():
            for name, render in (("1", ONE_SPP), ("4", FOUR_SPP), ("paper", paper)):
                times[mode][name].append(loop_seconds(renderer, group[:count], render, overlap, group[-1]))
    rows = {}
    for mode, measured in times.items():
        t1, t4, wall = (statistics.median(measured[k]) for k in ("1", "4", "paper"))
        fixed = max(0.0, t1 - (t4 - t1) / 3) + maps
        rows[mode] = {"t1_s": t1, "t4_s": t4, "wall_s": wall, "fixed_s": fixed, "share": fixed / wall,
                      "walls": measured["paper"]}
    return {"resolution": resolution, "count": count, "repeats": repeats, "map_per_sample_s": maps, "rows": rows}


def report(result: dict) -> str:
    lines = [f"shard loop at {result['resolution']}², paper preset, {result['count']} samples of one HDRI, "
             f"medians of {result['repeats']} (importance map {result['map_per_sample_s'] * 1000:.1f} ms/sample)",
             "mode      t(1 spp)  t(4 spp)  wall(paper)  fixed     share   (goal <= 5 %)"]
    for mode, r in result["rows"].items():
        lines.append(f"{mode:9s} {r['t1_s']:.3f} s   {r['t4_s']:.3f} s   {r['wall_s']:.3f} s      "
                     f"{r['fixed_s']:.3f} s  {100 * r['share']:.1f} %   (walls {min(r['walls']):.3f}-{max(r['walls']):.3f} s)")
    base, new = result["rows"]["in turn"], result["rows"]["overlap"]
    lines.append(f"overlap vs in turn: wall {base['wall_s'] / new['wall_s']:.3f}x faster, "
                 f"fixed cost {new['fixed_s'] / max(base['fixed_s'], 1e-9):.2f}x")
    return "\n".join(lines)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", type=int, default=256)
    parser.add_argument("--count", type=int, default=8, help="samples per loop")
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args(argv)
    print(report(measure(args.resolution, args.count, args.repeats)))


if __name__ == "__main__":
    main()
