"""The base scene, built by code (bpy): world HDRI, sun, camera, shadow-catcher ground, body.

``build_base_scene`` starts from an empty factory scene, so the result depends only on this
file and the render config. ``bedlamcc scene --out base.blend`` saves it for opening in
Blender. Object names: "body" (pass index 1), "ground", "camera", "sun".
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import bpy
import numpy as np

from bedlamcc.config.dataset import RenderConfig
from bedlamcc.errors import RenderError
from bedlamcc.render.materials import build_part_materials

BODY_PASS_INDEX = 1
GROUND_SIZE_M = 400.0


@dataclass
class SceneHandles:
    """The datablocks the worker updates per sample."""

    scene: bpy.types.Scene
    body: bpy.types.Object
    camera: bpy.types.Object
    sun: bpy.types.Object
    environment: bpy.types.ShaderNodeTexEnvironment
    mapping: bpy.types.ShaderNodeMapping
    background: bpy.types.ShaderNodeBackground
    materials: dict
    device: str


DENOISE_PASSES = {"rgb": "RGB", "albedo": "RGB_ALBEDO", "albedo_normal": "RGB_ALBEDO_NORMAL"}
"""render.denoise_passes -> Cycles' denoising_input_passes (the guide passes OIDN is given)."""


def apply_render_settings(scene: bpy.types.Scene, cfg: RenderConfig) -> None:
    """Set every Cycles knob of ``cfg`` on ``scene`` (and its world's importance map); safe to
    call again on a built scene, which is how ``benchmarks.bench_quality`` sweeps settings."""
    width, height = cfg.resolution
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    cycles = scene.cycles
    cycles.samples = cfg.samples
    cycles.use_adaptive_sampling = cfg.adaptive_threshold > 0
    if cfg.adaptive_threshold > 0:
        cycles.adaptive_threshold = cfg.adaptive_threshold
        cycles.adaptive_min_samples = cfg.adaptive_min_samples
    cycles.use_denoising = cfg.denoise
    cycles.denoiser = "OPENIMAGEDENOISE"
    cycles.denoising_quality = cfg.denoise_quality.upper()
    cycles.denoising_prefilter = cfg.denoise_prefilter.upper()
    cycles.denoising_input_passes = DENOISE_PASSES[cfg.denoise_passes]
    cycles.max_bounces = cfg.max_bounces
    cycles.caustics_reflective = cycles.caustics_refractive = False
    cycles.sample_clamp_indirect = 5.0  # no fireflies from the bright HDRIs at low spp
    if cfg.threads:
        scene.render.threads_mode, scene.render.threads = "FIXED", cfg.threads
    else:
        scene.render.threads_mode = "AUTO"
    if scene.world is not None:
        scene.world.cycles.sampling_method = "MANUAL"  # size read at the first render, then fixed
        scene.world.cycles.sample_map_resolution = cfg.world_map_resolution


def _configure_cycles(scene: bpy.types.Scene, cfg: RenderConfig) -> str:
    scene.render.engine = "CYCLES"
    scene.render.use_persistent_data = True  # keep Cycles data between renders of a worker
    scene.view_settings.view_transform = "Standard"
    settings = scene.render.image_settings
    settings.media_type, settings.file_format = "MULTI_LAYER_IMAGE", "OPEN_EXR_MULTILAYER"
    settings.color_depth, settings.exr_codec = "32", "ZIP"
    layer = scene.view_layers[0]
    layer.use_pass_z = layer.use_pass_object_index = layer.use_pass_material_index = True
    return select_device(scene, cfg.device)


def select_device(scene: bpy.types.Scene, wanted: str) -> str:
    """Cycles device: 'gpu' requires OptiX/CUDA/HIP/oneAPI/Metal, 'auto' takes one if present."""
    scene.cycles.device = "CPU"
    if wanted == "cpu":
        return "CPU"
    preferences = bpy.context.preferences.addons["cycles"].preferences
    for backend in ("OPTIX", "CUDA", "HIP", "ONEAPI", "METAL"):
        try:
            preferences.compute_device_type = backend
        except TypeError:
            continue
        gpus = [d for d in preferences.get_devices_for_type(backend) if d.type != "CPU"]
        if gpus:
            for device in gpus:
                device.use = True
            scene.cycles.device = "GPU"
            return backend
    if wanted == "gpu":
        raise RenderError("render.device is 'gpu' but Cycles finds no GPU (OptiX/CUDA/HIP/oneAPI/Metal)")
    return "CPU"


def _make_world(scene: bpy.types.Scene):
    world = bpy.data.worlds.new("sky")
    scene.world = world
    tree = world.node_tree
    tree.nodes.clear()
    coords = tree.nodes.new("ShaderNodeTexCoord")
    mapping = tree.nodes.new("ShaderNodeMapping")
    environment = tree.nodes.new("ShaderNodeTexEnvironment")
    background = tree.nodes.new("ShaderNodeBackground")
    output = tree.nodes.new("ShaderNodeOutputWorld")
    tree.links.new(coords.outputs["Generated"], mapping.inputs["Vector"])
    tree.links.new(mapping.outputs["Vector"], environment.inputs["Vector"])
    tree.links.new(environment.outputs["Color"], background.inputs["Color"])
    tree.links.new(background.outputs["Background"], output.inputs["Surface"])
    return environment, mapping, background


def _make_object(scene, name: str, data) -> bpy.types.Object:
    obj = bpy.data.objects.new(name, data)
    scene.collection.objects.link(obj)
    return obj


def _make_ground(scene: bpy.types.Scene) -> bpy.types.Object:
    """A shadow catcher at z = 0: invisible itself, it keeps the body's shadows on the HDRI."""
    half = GROUND_SIZE_M / 2
    mesh = bpy.data.meshes.new("ground")
    mesh.from_pydata([(-half, -half, 0), (half, -half, 0), (half, half, 0), (-half, half, 0)],
                     [], [(0, 1, 2, 3)])
    ground = _make_object(scene, "ground", mesh)
    ground.is_shadow_catcher = True
    return ground


def _fill_triangles(mesh, vertices: np.ndarray, faces: np.ndarray) -> None:
    """What ``mesh.from_pydata(vertices, [], faces)`` makes of (F, 3) triangles (edges from the
    faces, flat-shaded as from_pydata leaves a mesh; the caller sets its shading), from numpy
    buffers: from_pydata's lists of tuples cost a worker 0.2 s for Anny's 14k vertices and 27k
    faces."""
    faces = np.asarray(faces, np.int32)
    if faces.ndim != 2 or faces.shape[1] != 3:
        raise ValueError(f"faces must be (F, 3) triangles, got shape {faces.shape}")
    mesh.vertices.add(len(vertices))
    mesh.loops.add(faces.size)
    mesh.polygons.add(len(faces))
    mesh.vertices.foreach_set("co", np.asarray(vertices, np.float32).ravel())
    mesh.polygons.foreach_set("loop_start", np.arange(0, faces.size, 3, dtype=np.int32))
    mesh.polygons.foreach_set("vertices", faces.ravel())
    mesh.shade_flat()
    mesh.update(calc_edges=True)


def _make_body(scene, vertices: np.ndarray, faces: np.ndarray, face_part: np.ndarray,
               part_names: tuple[str, ...], uv: np.ndarray | None):
    """The body mesh with the label topology; material slot = part id, smooth shading,
    face-corner UVs (F, 3, 2) when the model has them."""
    mesh = bpy.data.meshes.new("body")
    _fill_triangles(mesh, vertices, faces)
    if uv is not None:
        mesh.uv_layers.new(name="UVMap").data.foreach_set("uv", np.asarray(uv, np.float32).ravel())
    materials = build_part_materials(mesh, part_names)
    mesh.polygons.foreach_set("material_index", face_part.astype(np.int32))
    mesh.polygons.foreach_set("use_smooth", np.ones(len(faces), dtype=bool))
    mesh.update()
    body = _make_object(scene, "body", mesh)
    body.pass_index = BODY_PASS_INDEX
    return body, materials


def build_base_scene(cfg: RenderConfig, vertices: np.ndarray, faces: np.ndarray,
                     face_part: np.ndarray, part_names: tuple[str, ...],
                     uv: np.ndarray | None = None) -> SceneHandles:
    """Reset Blender to an empty scene and build the base scene around a rest-pose body."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    device = _configure_cycles(scene, cfg)
    environment, mapping, background = _make_world(scene)
    apply_render_settings(scene, cfg)
    camera_data = bpy.data.cameras.new("camera")
    camera_data.sensor_fit = "AUTO"
    camera_data.clip_start, camera_data.clip_end = 0.01, 1000.0
    camera = _make_object(scene, "camera", camera_data)
    scene.camera = camera
    sun = _make_object(scene, "sun", bpy.data.lights.new("sun", "SUN"))
    sun.data.angle = np.radians(1.0)
    _make_ground(scene)
    body, materials = _make_body(scene, vertices, faces, face_part, part_names, uv)
    return SceneHandles(scene, body, camera, sun, environment, mapping, background, materials, device)


def save_blend(path: Path) -> None:
    """Save the current scene as a .blend a user can open in Blender."""
    bpy.ops.wm.save_as_mainfile(filepath=str(Path(path).resolve()), compress=True)
