"""Render cost per unit of image quality: Cycles seconds per image against the error from a
converged reference, for each render setting family, at 128² and 256² (and 512² unless --quick).

    python -m benchmarks.bench_quality [--quick] [--resolutions 512] [--samples N] [--skip-costs]
        [--references-only --threads 1] [--only SETTING ...] [--out out/bench_quality]

Samples: a fixed set of the paper distribution, half near (camera closer than 1.2 m) and half
far, each under another HDRI and pose. Settings: RenderConfig's defaults (4 bounces, a 256²
world importance map, no adaptive sampling, OIDN high quality) but for the knobs each names.
Reference: each sample at ``--reference-spp`` (1,024) samples per pixel, 8 bounces, a 1,024²
world map, denoised by OpenImageDenoise, rendered with another Cycles seed than the
settings under test (a shared seed would make a 64-spp image the first 64 samples of its own
reference), cached under ``--out``/cache; the noise left in it is measured as the PSNR between
two references of one sample with different seeds ("reference ceiling").

Quality of a setting: PSNR (dB) of the stored 8-bit sRGB image against the reference on the
person (the reference's mask) and on the whole image, and SSIM (scikit-image) on both. Seconds:
Cycles' own render call (scene sync, path tracing, denoising, EXR write), each render preceded
by another sample's, so the body mesh is uploaded every time as in ``generate``.

Also measured: the fixed cost per sample at 128, 256 and 512 px (everything outside Cycles'
render call: sampling, placing, labels, encoding; and Cycles' own fixed part, the intercept of
its time over samples per pixel, with its whole 1-spp time as an upper bound) as a share of
the sample's wall time at the paper preset's setting, and the throughput of ``generate`` for
the baseline, the paper preset and the cheapest setting of the baseline's quality (one worker
x all threads; the last also as 2 workers x 1 thread). What the fixed part is made of:
``benchmarks.bench_render_updates``.

Writes results.json (after each resolution, so an interrupted run keeps what it measured),
quality_RES.png (the curves), samples_RES.png (person crops of one near sample) and prints the
tables, the paper preset's speed-up against the 64-spp + denoise (256² world map) setting it
replaced (the baseline, measured in the same run) and the cheapest settings that reach the
``--target-db`` and the baseline's quality.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

OUT = Path("out/bench_quality")
RESOLUTIONS = (128, 256, 512)
BASELINE = "spp + denoise: 64"
"""The paper preset's setting before this benchmark retuned it (64 spp, OIDN high quality)."""
PAPER_CANDIDATES = (*(f"spp + fast-prefilter denoise, 1024² map: {n}" for n in (12, 16, 20, 24)),
                    *(f"spp + denoise, 1024² map: {n}" for n in (16, 24)))
"""The settings around the 35 dB target at 512² that chose the paper preset on 4 samples
(``--resolutions 512 --samples 4 --only ...``; docs/results/render-quality.md); the last is the paper preset
between the two retunings, measured as the preset's own row in that run."""


@dataclass(frozen=True)
class Setting:
    """One render setting: a family name (one line on the plot), a label, ``render.*`` overrides."""

    family: str
    label: str
    render: dict = field(default_factory=dict)

    @property
    def name(self) -> str:
        return f"{self.family}: {self.label}"


def setting_families(quick: bool) -> list[Setting]:
    """Every setting measured: samples per pixel with and without denoising, then one knob at a
    time around 16 spp + denoise (64 spp for adaptive sampling's upper bound)."""
    denoised = {"denoise": True, "samples": 16}
    spp_plain = (8, 32, 128) if quick else (4, 8, 16, 32, 64, 128, 256)
    spp_denoised = (4, 8, 16, 32, 64) if quick else (4, 8, 16, 32, 64, 128)
    settings = [Setting("spp", str(n), {"samples": n, "denoise": False}) for n in spp_plain]
    settings += [Setting("spp + denoise", str(n), {"samples": n, "denoise": True}) for n in spp_denoised]
    settings += [Setting("denoiser at 16 spp", f"{key}={value}", {**denoised, key: value})
                 for key, value in (("denoise_quality", "balanced"), ("denoise_quality", "fast"),
                                    ("denoise_prefilter", "fast"), ("denoise_prefilter", "none"),
                                    ("denoise_passes", "albedo"), ("denoise_passes", "rgb"))]
    settings += [Setting("adaptive, max 64 spp + denoise", f"threshold {t}",
                         {"samples": 64, "denoise": True, "adaptive_threshold": t})
                 for t in (0.02, 0.05, 0.1)]
    settings += [Setting("bounces at 16 spp + denoise", str(b), {**denoised, "max_bounces": b})
                 for b in (1, 2, 8)]
    settings += [Setting("world map at 16 spp + denoise", str(m), {**denoised, "world_map_resolution": m})
                 for m in (64, 1024, 2048)]
    big_map = {"denoise": True, "world_map_resolution": 1024}
    settings += [Setting("spp + denoise, 1024² map", str(n), {**big_map, "samples": n})
                 for n in (8, 16, 24, 32, 64)]
    fast_spp = (4, 8, 16) if quick else (4, 8, 12, 16, 20, 24)
    settings += [Setting("spp + fast-prefilter denoise, 1024² map", str(n),
                         {**big_map, "samples": n, "denoise_prefilter": "fast"}) for n in fast_spp]
    return settings


def chosen_settings(quick: bool, only: list[str] | None) -> list[Setting]:
    """The settings a run measures: every family's (``quick``: fewer), or with ``only`` just
    those named (``family: label`` of the full list) and the baseline; presets are added by
    the caller. An unknown name raises ``SystemExit`` listing the known ones."""
    if not only:
        return setting_families(quick)
    known = {s.name: s for s in setting_families(False)}
    unknown = [name for name in only if name not in known]
    if unknown:
        raise SystemExit(f"error: --only: unknown setting {unknown[0]!r}; known: " + "; ".join(known))
    return [known[name] for name in dict.fromkeys([BASELINE, *only])]


def preset_settings() -> list[Setting]:
    """The presets' own render settings (resolution aside), as rows of the table."""
    return [Setting("preset", preset, load_render(preset)) for preset in ("paper", "quickstart")]


def load_render(preset: str) -> dict:
    """A preset's render block without resolution, device and threads (set per measurement)."""
    from bedlamcc.config.dataset import load_config

    return load_config(preset).render.model_dump(exclude={"resolution", "device", "threads"})


# --- the scene -------------------------------------------------------------------------------


def paper_config(resolution: int, world_map: int, threads: int = 0):
    """The paper preset at ``resolution``² on the CPU with a ``world_map``² importance map and
    ``threads`` render threads (0: all cores)."""
    from bedlamcc.config.dataset import load_config

    return load_config("paper", [f"render.resolution=[{resolution}, {resolution}]", "render.device=cpu",
                                 f"render.world_map_resolution={world_map}", f"render.threads={threads}"])


def world_map(setting: Setting) -> int:
    """The world importance map side a setting renders with (pixels)."""
    return setting.render.get("world_map_resolution", DEFAULT_WORLD_MAP)


def pick_samples(cfg, state, count: int) -> list[int]:
    """The first ``count // 2`` near and ``count - count // 2`` far samples of ``cfg``, each
    under an HDRI not yet taken (so several HDRIs and bodies are covered)."""
    from bedlamcc.render.shard_job import sample_spec

    wanted = {True: count // 2, False: count - count // 2}
    chosen: list[int] = []
    hdris: set[str] = set()
    for index in range(10_000):
        spec = sample_spec(cfg, index, state)
        if wanted[spec.camera.is_near] and spec.lighting["hdri"] not in hdris:
            chosen.append(index)
            hdris.add(spec.lighting["hdri"])
            wanted[spec.camera.is_near] -= 1
        if not any(wanted.values()):
            return chosen
    raise RuntimeError("could not find the near and far samples asked for")


class SampleRenderer:
    """Renders chosen samples of one config under any render setting, in one Blender scene.

    Its world importance map size is fixed when it is built: Cycles fixes the map's size when a
    process first renders the world, so changing ``world_map_resolution`` on a live scene
    changes nothing (measured: identical images), and a benchmark that did so would credit
    every later setting with the first map's quality."""

    def __init__(self, cfg):
        from bedlamcc.render.shard_job import process_state

        self.cfg = cfg
        self.state = process_state(cfg)
        self.placed: dict[int, tuple] = {}

    def place(self, index: int):
        from bedlamcc.render.shard_job import place_sample, sample_spec

        if index not in self.placed:
            spec = sample_spec(self.cfg, index, self.state)
            self.placed[index] = (spec, *place_sample(self.cfg, spec, self.state))
        return self.placed[index]

    def render(self, index: int, render: dict, seed_offset: int = 0):
        """(images, Cycles seconds) of sample ``index`` with ``render`` overrides."""
        from bedlamcc.config.dataset import RenderConfig
        from bedlamcc.render.scene import apply_render_settings
        from bedlamcc.render.shard_job import quiet_stdout

        base = RenderConfig(resolution=self.cfg.render.resolution, device="cpu", threads=self.cfg.render.threads,
                            world_map_resolution=self.cfg.render.world_map_resolution).model_dump()
        settings = RenderConfig.model_validate({**base, **render})
        if settings.world_map_resolution != self.cfg.render.world_map_resolution:
            raise ValueError("world_map_resolution is fixed per SampleRenderer (see its docstring)")
        renderer = self.state["renderer"]
        apply_render_settings(renderer.handles.scene, settings)
        spec, mesh, pose = self.place(index)
        with quiet_stdout():
            return renderer.render(mesh.vertices, pose.labels, spec.lighting, spec.appearance,
                                   spec.render_seed + seed_offset)


# --- the reference and the quality measures --------------------------------------------------

DEFAULT_WORLD_MAP = 256
"""RenderConfig's default importance map side, under every setting that names none."""
REFERENCE = {"denoise": True, "max_bounces": 8, "world_map_resolution": 1024}
"""The reference's render settings besides its samples per pixel (the rest: RenderConfig's
defaults, OIDN high quality with accurate prefilter on albedo + normal guides)."""
REFERENCE_SEED_OFFSET = 1_000_003
CEILING_SEED_OFFSET = 2_000_006


def reference(renderer: SampleRenderer, index: int, spp: int, cache: Path,
              seed_offset: int = REFERENCE_SEED_OFFSET) -> dict:
    """The converged image of sample ``index``: rgb (H,W,3) uint8 and person mask, cached."""
    import bpy

    from bedlamcc.config.dataset import config_record

    render = {**REFERENCE, "samples": spp}
    if renderer.cfg.render.world_map_resolution != REFERENCE["world_map_resolution"]:
        raise ValueError("references need a SampleRenderer built with the reference's world map")
    scene = {k: v for k, v in config_record(renderer.cfg).items() if k not in ("render", "num_samples")}
    scene_code = sorted(p.read_bytes() for p in Path(__file__).parents[1].glob("bedlamcc/render/*.py"))
    key = json.dumps([bpy.app.version_string, scene, renderer.cfg.render.resolution, render, index,
                      seed_offset, hashlib.sha256(b"".join(scene_code)).hexdigest()], sort_keys=True)
    path = cache / f"ref-{hashlib.sha256(key.encode()).hexdigest()[:16]}.npz"
    if path.is_file():
        with np.load(path) as stored:
            return {"rgb": stored["rgb"], "mask": stored["mask"], "seconds": float(stored["seconds"])}
    images, seconds = renderer.render(index, render, seed_offset)
    cache.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, rgb=images.rgb, mask=images.seg > 0, seconds=seconds)
    return {"rgb": images.rgb, "mask": images.seg > 0, "seconds": seconds}


def psnr(image: np.ndarray, ref: np.ndarray, mask: np.ndarray | None = None) -> float:
    """PSNR (dB) of 8-bit images over the pixels of ``mask`` (all pixels when None)."""
    diff = image.astype(np.float64) - ref.astype(np.float64)
    squared = (diff ** 2).mean(axis=-1)
    mse = squared[mask].mean() if mask is not None else squared.mean()
    return float("inf") if mse == 0 else float(10.0 * np.log10(255.0 ** 2 / mse))


def ssim(image: np.ndarray, ref: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Mean SSIM (scikit-image, 7x7 window, over colour) on ``mask``'s pixels or all."""
    from skimage.metrics import structural_similarity

    _, full = structural_similarity(image, ref, channel_axis=2, data_range=255, full=True)
    local = full.mean(axis=-1)
    return float(local[mask].mean() if mask is not None else local.mean())


def quality(image: np.ndarray, ref: dict) -> dict:
    """PSNR and SSIM of ``image`` against the reference, on the person and on the whole image."""
    return {"psnr_person": psnr(image, ref["rgb"], ref["mask"]), "psnr_image": psnr(image, ref["rgb"]),
            "ssim_person": ssim(image, ref["rgb"], ref["mask"]), "ssim_image": ssim(image, ref["rgb"])}


# --- the sweeps ------------------------------------------------------------------------------


def sweep(renderer: SampleRenderer, indices: list[int], refs: dict, settings: list[Setting],
          progress, keep: int | None = None) -> tuple[list[dict], dict]:
    """Every setting on every sample: rows of mean seconds and mean quality per setting, and
    each setting's (image, seconds) of sample ``keep``."""
    rows, kept = [], {}
    for setting in settings:
        per_sample = []
        for index in indices:
            images, seconds = renderer.render(index, setting.render)
            per_sample.append({"seconds": seconds, **quality(images.rgb, refs[index])})
            if index == keep:
                kept[setting.name] = (images.rgb, seconds)
            progress.update(1)
        means = {key: float(np.mean([s[key] for s in per_sample])) for key in per_sample[0]}
        rows.append({"family": setting.family, "label": setting.label, "name": setting.name,
                     "render": setting.render, **means,
                     "psnr_person_min": float(min(s["psnr_person"] for s in per_sample))})
    return rows, kept


def one_hdri_samples(renderer: "SampleRenderer", count: int) -> tuple[list[int], int]:
    """The first ``count`` sample indices under sample 0's HDRI (consecutive samples of a shard
    as ``generate`` renders them: ``render_order`` groups a shard's samples by HDRI), and the
    first sample under another HDRI."""
    from bedlamcc.render.shard_job import sample_spec

    hdri = [sample_spec(renderer.cfg, i, renderer.state).lighting["hdri"] for i in range(40 * count)]
    group = [i for i, name in enumerate(hdri) if name == hdri[0]][:count]
    if len(group) < count or len(set(hdri)) < 2:
        raise RuntimeError(f"fewer than {count} samples under one HDRI among the first {len(hdri)}")
    return group, next(i for i, name in enumerate(hdri) if name != hdri[0])


def hdri_switches_per_sample(cfg, hdris: int) -> float:
    """Importance-map builds per sample of a shard grouped by HDRI: each HDRI drawn in a shard
    builds its map once, and a shard of n samples drawn uniformly from K HDRIs draws
    K (1 - (1 - 1/K)^n) of them on average. None with ``render.hdri_rotation: hdri``, where
    every sample turns the HDRI and so rebuilds its map in the timed renders themselves."""
    n = cfg.shard_size
    return hdris * (1 - (1 - 1 / hdris) ** n) / n if cfg.render.hdri_rotation == "scene" else 0.0


def fixed_costs(resolution: int, render: dict, count: int = 6) -> dict:
    """Seconds per sample outside Cycles' render call, Cycles' own fixed part and its time at
    ``render``, and their shares of a sample's wall time, rendering ``count`` samples of one
    HDRI in turn as a shard does (each render follows another sample's, so the body, camera,
    appearance and sun are synced every time), each setting after an untimed render (which
    absorbs the change of setting). Outside Cycles: placing, reading the EXR Cycles wrote back
    into images, labels and encoding.

    Cycles' fixed part (scene sync, mesh upload and BVH build, film and EXR write) is the
    intercept of its time over samples per pixel, without denoising: t(1) - (t(4) - t(1)) / 3,
    plus the HDRI's importance map (the extra time of a 1-spp render after a change of HDRI)
    times the maps a shard builds per sample (``hdri_switches_per_sample``). Its time at 1
    spp, which also traces one sample, is kept as an upper bound."""
    from bedlamcc.annotate import make_labels
    from bedlamcc.shards import encode_sample

    renderer = SampleRenderer(paper_config(resolution, render.get("world_map_resolution", DEFAULT_WORLD_MAP)))
    group, other = one_hdri_samples(renderer, count + 1)
    one_spp, four_spp = {"samples": 1, "denoise": False}, {"samples": 4, "denoise": False}

    def timed(setting: dict) -> list[float]:
        renderer.render(group[-1], setting)  # untimed: the change of setting
        return [renderer.render(index, setting)[1] for index in group[:count]]

    ones, four = timed(one_spp), float(np.mean(timed(four_spp)))
    after_switch = []
    for _ in range(2):  # sample group[0] again, now after a sample of another HDRI: the pair
        renderer.render(other, one_spp)  # differs by the map's build alone (same sample, same spp)
        after_switch.append(renderer.render(group[0], one_spp)[1])
    switch, one = float(np.median(after_switch)) - ones[0], float(np.mean(ones))
    switches = hdri_switches_per_sample(renderer.cfg, len(renderer.state["hdris"]))
    renderer.render(group[-1], render)
    outside, full = [], []
    for index in group[:count]:
        renderer.placed.pop(index, None)  # timed anew: a worker places each sample once
        start = time.perf_counter()
        spec, mesh, pose = renderer.place(index)
        placing = time.perf_counter() - start
        start = time.perf_counter()
        images, seconds = renderer.render(index, render)
        reading = time.perf_counter() - start - seconds
        start = time.perf_counter()
        labels = make_labels(renderer.cfg, spec, mesh, pose, images.seg, images.depth, renderer.state["renderer"].device)
        encode_sample(images.rgb, images.depth, images.seg, labels)
        outside.append(placing + reading + time.perf_counter() - start)
        full.append(seconds)
    maps = max(0.0, switch) * switches
    out, cycles = float(np.mean(outside)), float(np.mean(full)) + maps
    fixed = max(0.0, one - (four - one) / 3) + maps
    wall = out + cycles
    return {"resolution": resolution, "outside_cycles_s": out, "cycles_fixed_s": fixed,
            "hdri_map_s": switch if switches else None,  # mode hdri: every timed render built it
            "hdri_map_per_sample_s": maps, "cycles_1spp_s": one + maps, "cycles_s": cycles, "wall_s": wall,
            "outside_share": out / wall, "fixed_share": (out + fixed) / wall, "fixed_share_upper": (out + one + maps) / wall}


def generate_throughput(resolution: int, settings: dict[str, dict], samples: int) -> list[dict]:
    """Steady samples/s of ``generate`` on the paper preset at ``resolution`` (process start-up
    excluded): each named render setting with 1 worker x all threads, and the last one also
    with 2 workers x 1 thread."""
    import tempfile

    from bedlamcc.config.dataset import load_config
    from bedlamcc.generation import generate

    runs = [(name, render, 1, 0) for name, render in settings.items()]
    runs.append((*list(settings.items())[-1], 2, 1))
    rows = []
    for name, render, workers, threads in runs:
        overrides = [f"num_samples={samples}", f"shard_size={max(1, samples // workers)}",
                     f"render.resolution=[{resolution}, {resolution}]", "render.device=cpu",
                     *(f"render.{k}={json.dumps(v)}" for k, v in render.items()), f"render.threads={threads}"]
        with tempfile.TemporaryDirectory() as tmp:
            summary = generate(load_config("paper", overrides), Path(tmp) / "d", workers=workers,
                               show_progress=False)
        rows.append({"setting": name, "workers": workers, "threads": threads or "all",
                     "samples_per_s": samples * workers / summary.worker_s})
    return rows


# --- the report ------------------------------------------------------------------------------


def cheapest_meeting(rows: list[dict], target_db: float) -> dict | None:
    """The fastest setting whose mean person PSNR reaches ``target_db`` (presets excluded)."""
    meeting = [r for r in rows if r["family"] != "preset" and r["psnr_person"] >= target_db]
    return min(meeting, key=lambda r: r["seconds"]) if meeting else None


def plot_curves(rows: list[dict], resolution: int, target_db: float, path: Path) -> None:
    """Seconds per image (log) against person PSNR, one line per family, presets as stars."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FormatStrFormatter

    fig, ax = plt.subplots(figsize=(8.5, 5.2))
    families = list(dict.fromkeys(r["family"] for r in rows if r["family"] != "preset"))
    for family in families:
        points = sorted((r for r in rows if r["family"] == family), key=lambda r: r["seconds"])
        ax.plot([p["seconds"] for p in points], [p["psnr_person"] for p in points], "o-", label=family)
        for p in points:
            ax.annotate(p["label"].split("=")[-1], (p["seconds"], p["psnr_person"]), fontsize=7,
                        xytext=(3, 3), textcoords="offset points")
    for r in (r for r in rows if r["family"] == "preset"):
        ax.plot(r["seconds"], r["psnr_person"], "k*", markersize=13)
        ax.annotate(f"{r['label']} preset", (r["seconds"], r["psnr_person"]), xytext=(6, -12),
                    textcoords="offset points", fontsize=9)
    ax.axhline(target_db, color="grey", linestyle=":", label=f"target {target_db:g} dB")
    ax.set_xscale("log")
    for axis_formatter in (ax.xaxis.set_major_formatter, ax.xaxis.set_minor_formatter):
        axis_formatter(FormatStrFormatter("%g"))  # plain seconds, not 6x10^0
    ax.set_xlabel("Cycles seconds per image (CPU, 2 cores)")
    ax.set_ylabel("PSNR on the person vs reference (dB)")
    ax.set_title(f"Render cost against quality, {resolution}² paper samples")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def crop_box(mask: np.ndarray, margin: float = 0.15) -> tuple[slice, slice]:
    """Row and column slices around ``mask``'s pixels, widened by ``margin`` of its larger side."""
    rows, cols = np.nonzero(mask)
    if not len(rows):
        return slice(None), slice(None)
    h, w = mask.shape
    pad = int(margin * max(np.ptp(rows), np.ptp(cols))) + 2
    return (slice(max(0, rows.min() - pad), min(h, rows.max() + pad)),
            slice(max(0, cols.min() - pad), min(w, cols.max() + pad)))


def plot_samples(ref: dict, shown: dict[str, tuple[np.ndarray, float]], path: Path) -> None:
    """The person crop of one sample: the reference, then each setting with its PSNR."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    box = crop_box(ref["mask"])
    fig, axes = plt.subplots(1, len(shown) + 1, figsize=(2.6 * (len(shown) + 1), 3.5))
    axes[0].imshow(ref["rgb"][box])
    axes[0].set_title("reference", fontsize=9)
    for ax, (name, (rgb, seconds)) in zip(axes[1:], shown.items()):
        ax.imshow(rgb[box])
        ax.set_title(f"{name}\n{seconds:.2f} s, {psnr(rgb, ref['rgb'], ref['mask']):.1f} dB", fontsize=8)
    for ax in axes:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def print_table(rows: list[dict], resolution: int) -> None:
    print(f"\n{resolution}²: setting | Cycles s/image | PSNR person (min) | PSNR image | SSIM person | SSIM image")
    for r in rows:
        print(f"  {r['name']:<46} {r['seconds']:7.2f}  {r['psnr_person']:6.2f} ({r['psnr_person_min']:5.2f})"
              f"  {r['psnr_image']:6.2f}  {r['ssim_person']:.4f}  {r['ssim_image']:.4f}")


def measure_resolution(resolution: int, count: int, args, progress) -> dict | None:
    """References, ceiling and every setting's row at one resolution (None with
    ``--references-only``: the references are cached and nothing is timed)."""
    renderer = SampleRenderer(paper_config(resolution, REFERENCE["world_map_resolution"], args.threads))
    indices = pick_samples(renderer.cfg, renderer.state, count)
    near = next(i for i in indices if renderer.place(i)[0].camera.is_near)
    cache = args.out / "cache"
    refs = {}
    for index in indices:
        refs[index] = reference(renderer, index, args.reference_spp, cache)
        progress.update(1)
    second = reference(renderer, indices[0], args.reference_spp, cache, CEILING_SEED_OFFSET)
    progress.update(1)
    if args.references_only:
        return None
    settings = [*chosen_settings(args.quick, args.only), *preset_settings()]
    rows, kept = {}, {}
    for size in dict.fromkeys(world_map(s) for s in settings):  # one scene per map size
        if renderer.cfg.render.world_map_resolution != size:
            renderer = SampleRenderer(paper_config(resolution, size, args.threads))
        group = [s for s in settings if world_map(s) == size]
        group_rows, group_kept = sweep(renderer, indices, refs, group, progress, keep=near)
        rows.update((r["name"], r) for r in group_rows)
        kept.update(group_kept)
    rows = [rows[s.name] for s in settings]
    plot_curves(rows, resolution, args.target_db, args.out / f"quality_{resolution}.png")
    shown = [s.name for s in settings if s.name in (BASELINE, "spp: 32") or s.family == "preset"]
    plot_samples(refs[near], {name: kept[name] for name in shown}, args.out / f"samples_{resolution}.png")
    return {"resolution": resolution, "samples": indices,
            "reference": {"spp": args.reference_spp, **REFERENCE,
                          "seconds_per_image": float(np.mean([r["seconds"] for r in refs.values()])),
                          "ceiling_psnr_person": psnr(second["rgb"], refs[indices[0]]["rgb"], refs[indices[0]]["mask"]),
                          "ceiling_psnr_image": psnr(second["rgb"], refs[indices[0]]["rgb"])},
            "rows": rows}


def summarise(result: dict, target_db: float) -> list[str]:
    rows = {r["name"]: r for r in result["rows"]}
    baseline, paper = rows[BASELINE], rows["preset: paper"]
    best = cheapest_meeting(result["rows"], target_db)
    ref = result["reference"]
    lines = [f"{result['resolution']}²: reference {ref['spp']} spp + OIDN, {ref['seconds_per_image']:.1f} s/image; "
             f"two references of one sample agree to {ref['ceiling_psnr_person']:.1f} dB on the person "
             f"({ref['ceiling_psnr_image']:.1f} dB whole image)",
             f"  paper preset {paper['seconds']:.2f} s, {paper['psnr_person']:.2f} dB against the {BASELINE} "
             f"baseline {baseline['seconds']:.2f} s, {baseline['psnr_person']:.2f} dB: "
             f"{baseline['seconds'] / paper['seconds']:.2f}x faster, {paper['psnr_person'] - baseline['psnr_person']:+.2f} dB"]
    equal = cheapest_meeting(result["rows"], baseline["psnr_person"])
    for goal, row in ((f"{target_db:g} dB", best), (f"the baseline's {baseline['psnr_person']:.2f} dB", equal)):
        lines.append(f"  cheapest setting with person PSNR >= {goal}: " + (
            f"{row['name']} ({row['seconds']:.2f} s, {row['psnr_person']:.2f} dB, "
            f"{baseline['seconds'] / row['seconds']:.2f}x the baseline's speed)" if row else "none"))
    return lines


def main(argv=None) -> None:
    from tqdm import tqdm

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="128² and 256² only, 4 samples, fewer settings (~20 min on 2 cores)")
    parser.add_argument("--samples", type=int, default=None, help="samples per resolution (default 4 quick, 6)")
    parser.add_argument("--resolutions", type=int, nargs="+", choices=RESOLUTIONS, default=None,
                        help="image sides to measure (default 128 256, and 512 unless --quick)")
    parser.add_argument("--skip-costs", action="store_true",
                        help="measure quality only: no fixed costs, no generate throughput")
    parser.add_argument("--references-only", action="store_true",
                        help="render and cache the references, time nothing (e.g. beside other work)")
    parser.add_argument("--threads", type=int, default=0, help="Cycles threads (0: all cores; timings assume all)")
    parser.add_argument("--only", nargs="+", metavar="SETTING", default=None,
                        help="measure only these settings ('family: label', e.g. 'spp + denoise: 16'), "
                             "the baseline and the presets (default: all)")
    parser.add_argument("--reference-spp", type=int, default=1024)
    parser.add_argument("--target-db", type=float, default=35.0, help="quality target, PSNR on the person")
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    count = args.samples or (4 if args.quick else 6)
    resolutions = args.resolutions or ((128, 256) if args.quick else RESOLUTIONS)
    settings = chosen_settings(args.quick, args.only)
    renders = count * (1 if args.references_only else len(settings) + 3) + 1
    results = {"quick": args.quick, "target_db": args.target_db, "resolutions": []}

    def save() -> None:  # after each stage: an interrupted run keeps what it measured
        (args.out / "results.json").write_text(json.dumps(results, indent=1))

    with tqdm(total=len(resolutions) * renders, desc="renders", unit="render") as progress:
        for resolution in resolutions:
            measured = measure_resolution(resolution, count, args, progress)
            if measured is not None:
                results["resolutions"].append(measured)
                save()
    if args.references_only:
        print(f"references cached in {args.out / 'cache'}")
        return
    if not args.skip_costs:
        results.update(measure_costs(results))
        save()
    for result in results["resolutions"]:
        print_table(result["rows"], result["resolution"])
        print("\n".join(summarise(result, args.target_db)))
    if not args.skip_costs:
        print_costs(results)
    print(f"\nwrote {args.out}/results.json, quality_*.png, samples_*.png")


def measure_costs(results: dict) -> dict:
    """Fixed costs at every resolution, the baseline's 512² sample and ``generate``'s throughput
    at 256² for the baseline, the paper preset and the cheapest setting of the baseline's
    quality (at 256², or the first resolution measured)."""
    paper_render = load_render("paper")
    baseline = next(s.render for s in setting_families(True) if s.name == BASELINE)
    at = next((r for r in results["resolutions"] if r["resolution"] == 256), results["resolutions"][0])
    base_db = next(r["psnr_person"] for r in at["rows"] if r["name"] == BASELINE)
    equal = cheapest_meeting(at["rows"], base_db)
    return {"fixed_costs": [fixed_costs(r, paper_render) for r in RESOLUTIONS],
            "baseline_512": fixed_costs(512, baseline),
            "generate": generate_throughput(256, {BASELINE: baseline, "paper preset": paper_render,
                                                  f"{equal['name']} (equal quality)": equal["render"]}, 4)}


def print_costs(results: dict) -> None:
    print("\nfixed cost per sample at the paper preset's setting, every step in turn (where it goes; "
          "the shard loop with its helper thread, the goal's measure: python -m benchmarks.bench_fixed_cost)")
    for c in results["fixed_costs"]:
        print(f"  {c['resolution']}²: wall {c['wall_s']:.2f} s; outside Cycles {c['outside_cycles_s']:.3f} s "
              f"({100 * c['outside_share']:.1f} %); with Cycles' fixed part {c['cycles_fixed_s']:.2f} s "
              f"({100 * c['fixed_share']:.1f} %); with its whole 1-spp time {c['cycles_1spp_s']:.2f} s "
              f"({100 * c['fixed_share_upper']:.1f} %, an upper bound)")
    before, after = results["baseline_512"], results["fixed_costs"][-1]
    print(f"512², one worker on 2 cores: {BASELINE} {1 / before['wall_s']:.4f} samples/s, paper preset "
          f"{1 / after['wall_s']:.4f} samples/s ({before['wall_s'] / after['wall_s']:.2f}x)")
    print("generate at 256², 2 cores:")
    for g in results["generate"]:
        print(f"  {g['setting']}, {g['workers']} worker(s) x {g['threads']} thread(s): "
              f"{g['samples_per_s']:.3f} samples/s")


if __name__ == "__main__":
    main()
