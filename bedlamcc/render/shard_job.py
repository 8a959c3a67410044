"""What one render process does: render whole shards, sample by sample, with a helper thread (imports bpy).

The process keeps its body model and Blender scene between shards; the pool replaces the
process after ``render.restart_every`` samples so memory cannot creep.
"""
from __future__ import annotations

import time
from concurrent.futures import Executor, Future, ThreadPoolExecutor
from pathlib import Path

import numpy as np

from bedlamcc.annotate import make_labels
from bedlamcc.assets import list_hdris, list_textures
from bedlamcc.bodies import PART_NAMES, make_body_model
from bedlamcc.bodies.mesh import camera_clearance
from bedlamcc.config.dataset import ConfigError, DatasetConfig, config_sha256
from bedlamcc.errors import BedlamError
from bedlamcc.quiet import silenced
from bedlamcc.render.worker import BlenderRenderer, RenderedFile, read_rendered
from bedlamcc.shards import ShardPlan, ShardWriter, encode_sample
from bedlamcc.spec import make_spec, place_camera

_STATE: dict = {}
"""This process's body model, assets and renderer, for the config whose key is ``_STATE["key"]``."""


def quiet_stdout():
    """Silence Blender's per-render console lines (written by C code to fd 1)."""
    return silenced(1)


def process_state(cfg: DatasetConfig) -> dict:
    """Body model, HDRIs and renderer of this process for ``cfg``, built on first use and
    rebuilt whenever a task of another config reaches the same process (Ray reuses workers
    across tasks and runs), so a sample is never rendered under another config's scene."""
    key = config_sha256(cfg)
    if _STATE.get("key") == key:
        return _STATE
    if "renderer" in _STATE:
        _STATE["renderer"].close()
    _STATE.clear()
    body_model = make_body_model(cfg.body)
    hdris = list_hdris(cfg.lighting.hdri_dir)
    textures = list_textures(cfg.appearance.texture_dir)
    if textures and body_model.uv is None:
        raise ConfigError(f"appearance.texture_dir needs a body model with UVs; "
                          f"{body_model.name} has none (SMPL-X npz files carry no UV map)")
    rest = body_model.mesh(body_model.sample_body(np.random.default_rng(0)))
    with quiet_stdout():
        renderer = BlenderRenderer(cfg.render, body_model.faces, body_model.vertex_part,
                                   rest.vertices, PART_NAMES, hdris, body_model.uv, textures)
    _STATE.update(key=key, body_model=body_model, hdris=hdris, textures=textures,
                  renderer=renderer)
    return _STATE


def sample_spec(cfg: DatasetConfig, index: int, state: dict):
    """The spec of sample ``index`` (pure numpy, seeded by the sample)."""
    return make_spec(cfg, index, state["body_model"], sorted(state["hdris"]), sorted(state["textures"]))


def place_sample(cfg: DatasetConfig, spec, state: dict):
    """Posed body mesh and camera pose of a sample's spec (no rendering)."""
    body_model = state["body_model"]
    mesh = body_model.mesh(spec.body)
    pose = place_camera(cfg, spec.camera, mesh,
                        lambda point: camera_clearance(mesh, body_model.faces, point))
    return mesh, pose


def render_sample(cfg: DatasetConfig, spec, state: dict) -> tuple[str, dict, str, float]:
    """Key, encoded files, split and Cycles seconds of the sample of ``spec``, step by step."""
    mesh, pose = place_sample(cfg, spec, state)
    return finish_sample(cfg, spec, state, mesh, pose, render_placed(spec, state, mesh, pose))


def render_placed(spec, state: dict, mesh, pose, name: str = "render") -> RenderedFile:
    """Cycles' render of a placed sample into the EXR ``name`` (bpy: the main thread only)."""
    with quiet_stdout():
        return state["renderer"].render_file(mesh.vertices, pose.labels, spec.lighting,
                                             spec.appearance, spec.render_seed, name)


def finish_sample(cfg: DatasetConfig, spec, state: dict, mesh, pose,
                  rendered: RenderedFile) -> tuple[str, dict, str, float]:
    """Key, encoded files, split and Cycles seconds of a rendered sample: its images read back,
    its labels and their encoding (numpy, PIL and OpenEXR: no bpy, so any thread)."""
    images = read_rendered(rendered)
    labels = make_labels(cfg, spec, mesh, pose, images.seg, images.depth, state["renderer"].device)
    files = encode_sample(images.rgb, images.depth, images.seg, labels)
    return spec.key, files, spec.split, rendered.seconds


def render_order(cfg: DatasetConfig, specs: dict) -> list[int]:
    """The shard's sample indices in render order: grouped by HDRI with ``render.hdri_rotation:
    scene`` (each HDRI's importance map is then built once per shard), key order otherwise.
    The order changes no byte: every sample sets the whole scene and its own Cycles seed."""
    if cfg.render.hdri_rotation != "scene":
        return sorted(specs)
    return sorted(specs, key=lambda index: (specs[index].lighting["hdri"], index))


def _named(plan: ShardPlan, index: int, step, *args):
    """``step(*args)``, its errors naming the shard and sample (a BedlamError keeps its class)."""
    try:
        return step(*args)
    except BedlamError as error:  # the user's to fix: the same class, one line
        raise type(error)(f"{plan.name}, sample {index}: {error}") from None
    except Exception as error:
        raise RuntimeError(f"{plan.name}, sample {index}: {error}") from error


def render_in_turn(cfg: DatasetConfig, plan: ShardPlan, specs: dict, state: dict,
                   helper: Executor, progress=None) -> dict:
    """Render the shard's samples in :func:`render_order` on this thread while ``helper`` (one
    thread) places the next sample and reads back, labels and encodes the last one: Cycles
    releases the GIL while it renders, and its single-threaded parts (scene sync, BVH build,
    the EXR write) leave cores free. Every step is a pure function of its sample, so the bytes
    are those of rendering one sample after another (``helper`` may run tasks inline); torch
    (the posing) runs on ``helper`` alone, since its thread count is process-wide
    (``bedlamcc.threads``). Returns ``{index: (key, files, split, Cycles seconds)}``."""
    order = render_order(cfg, specs)
    if not order:
        return {}

    def place(index: int) -> Future:
        return helper.submit(_named, plan, index, place_sample, cfg, specs[index], state)

    finished, placed = {}, place(order[0])
    for position, index in enumerate(order):
        mesh, pose = placed.result()
        if position + 1 < len(order):
            placed = place(order[position + 1])
        rendered = _named(plan, index, render_placed, specs[index], state, mesh, pose, f"sample-{index}")
        if position:  # the last sample's error now, not at the shard's end (it is done by now)
            finished[order[position - 1]].result()
        finished[index] = helper.submit(_named, plan, index, finish_sample, cfg, specs[index], state,
                                        mesh, pose, rendered)
        if progress is not None:
            progress.put(1)
    return {index: future.result() for index, future in finished.items()}


class InlineExecutor(Executor):
    """An executor that runs each task when it is submitted, on the calling thread."""

    def submit(self, fn, /, *args, **kwargs) -> Future:
        future: Future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as error:
            future.set_exception(error)
        return future


def helper_executor(overlap: bool) -> Executor:
    """The helper of :func:`render_in_turn`: one thread, or (``overlap=False``) every step in
    turn on the calling thread."""
    return ThreadPoolExecutor(1, thread_name_prefix="bedlamcc-helper") if overlap else InlineExecutor()


def render_shard(cfg_data: dict, out_dir: str, plan: ShardPlan, progress=None,
                 overlap: bool = True) -> dict:
    """Render one shard (:func:`render_in_turn`; ``overlap=False`` runs every step on this
    thread, the baseline that tests compare bytes with) and write it atomically, in key order;
    returns its completion record plus timings. The encoded samples of the shard are held in
    memory until it is written (about 1.5 MB a sample at 512², so ``shard_size`` bounds it)."""
    cfg = DatasetConfig.model_validate(cfg_data)
    state = process_state(cfg)
    start = time.perf_counter()
    writer = ShardWriter(Path(out_dir) / "shards" / f"{plan.name}.tar", config_sha256=state["key"])
    try:
        specs = {index: _named(plan, index, sample_spec, cfg, index, state)
                 for index in range(plan.first, plan.first + plan.count)}
        with helper_executor(overlap) as helper:
            rendered = render_in_turn(cfg, plan, specs, state, helper, progress)
        for index in sorted(rendered):
            key, files, split, _ = rendered[index]
            writer.write(key, files, split)
    except BaseException:
        writer.abort()
        raise
    record = writer.close(plan.first)
    record["timing"] = {"wall_s": time.perf_counter() - start,
                        "render_s": sum(r[3] for r in rendered.values())}
    return record
