"""The Blender render worker: one base scene per process, updated in place per sample (bpy).

The body mesh keeps the label topology; per sample only its vertex positions change, so the
rendered geometry is exactly the label mesh. Cycles' seed comes from the sample's seed, so
re-rendering a sample gives the same image.

With ``render.hdri_rotation: scene`` Blender's scene frame is the label world turned by the
sample's HDRI rotation ``a`` about Z (``X_blender = Rz(a) X_world``): body, camera and sun are
turned, the HDRI stays still, and an HDRI strength ``s`` becomes an exposure ``s`` (the linear
RGB read back is multiplied by it) with the sun's energy divided by ``s``. The camera then sees what it sees with the HDRI turned by ``a``
and scaled by ``s`` (the ground is the plane z = 0 either way), while the world's nodes never
change between samples of one HDRI (but for a strength of 0, which only the background can
show), so Cycles keeps its importance map. Cycles' indirect-light clamp (5, in scene units) then
acts on light scaled by 1 / s: with the default strengths 0.6-1.4 it clamps at 3-8.3 of the
image's units instead of 5, a firefly limit moved, not a colour change.
"""
from __future__ import annotations

import os
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import bpy
import mathutils
import numpy as np

from bedlamcc.config.dataset import RenderConfig
from bedlamcc.labels import CameraLabels
from bedlamcc.lens import BROWN_CONRADY, CYCLES_PANORAMA_TYPES, Lens
from bedlamcc.render.distortion import Overscan, overscan, resample
from bedlamcc.render.materials import apply_appearance
from bedlamcc.render.passes import RenderedImages, images_from_channels, read_exr_channels
from bedlamcc.render.scene import build_base_scene
from bedlamcc.sampling import sun_direction
from bedlamcc.topology import face_parts

OPENCV_TO_BLENDER_CAMERA = np.diag([1.0, -1.0, -1.0])


def blender_camera_matrix(R: np.ndarray, location: np.ndarray) -> mathutils.Matrix:
    """Camera-to-world matrix of a Blender camera (looks down its -Z, +Y up) equal to the
    OpenCV camera with world-to-camera rotation R at ``location``."""
    matrix = np.eye(4)
    matrix[:3, :3] = np.asarray(R).T @ OPENCV_TO_BLENDER_CAMERA
    matrix[:3, 3] = location
    return mathutils.Matrix(matrix.tolist())


class BlenderRenderer:
    """Renders samples of one body topology with Cycles."""

    def __init__(self, cfg: RenderConfig, faces: np.ndarray, vertex_part: np.ndarray,
                 rest_vertices: np.ndarray, part_names: tuple[str, ...],
                 hdri_paths: dict[str, Path], uv: np.ndarray | None = None,
                 texture_paths: dict[str, Path] | None = None):
        self.part_names = part_names
        self.size = tuple(cfg.resolution)
        self.hdri_paths = hdri_paths
        self.texture_paths = texture_paths or {}
        self.handles = build_base_scene(cfg, rest_vertices, faces,
                                        face_parts(faces, vertex_part), part_names, uv)
        self._tmp = tempfile.TemporaryDirectory(prefix="bedlamcc-render-")
        self.device = self.handles.device
        self.hdri_rotation = cfg.hdri_rotation
        self._turn = np.eye(3)

    def set_body(self, vertices: np.ndarray) -> None:
        """Body vertices (V, 3), label world frame (m); the scene's turn is the body object's
        transform, so the clothing patterns (Object coordinates) stay where the labels put them."""
        mesh = self.handles.body.data
        mesh.vertices.foreach_set("co", np.ascontiguousarray(vertices, np.float32).ravel())
        mesh.update()
        if self.hdri_rotation == "scene":
            turn = np.eye(4)
            turn[:3, :3] = self._turn
            self.handles.body.matrix_world = mathutils.Matrix(turn.tolist())

    def set_camera(self, camera: CameraLabels) -> None:
        obj = self.handles.camera
        R = np.asarray(camera.R) @ self._turn.T  # world-to-camera of the turned scene
        obj.matrix_world = blender_camera_matrix(R, self._turn @ np.asarray(camera.location))
        obj.data.lens = camera.f_mm
        obj.data.sensor_width = camera.sensor_mm
        lens = Lens.from_record(camera.lens)
        if lens.is_fisheye:
            set_fisheye(obj.data, lens)

    def set_frame(self, lighting: dict) -> None:
        """The scene frame of this sample (see the module docstring): ``Rz(hdri_rotation)`` with
        ``render.hdri_rotation: scene``, the label world otherwise. Call before the setters."""
        turned = self.hdri_rotation == "scene"
        angle = np.radians(lighting["hdri_rotation_deg"]) if turned else 0.0
        self._turn = np.array([[np.cos(angle), -np.sin(angle), 0.0], [np.sin(angle), np.cos(angle), 0.0],
                               [0.0, 0.0, 1.0]])

    def set_hdri(self, name: str) -> None:
        """The environment image; left untouched when it is already this one (any change to
        the world's nodes makes Cycles rebuild its importance map)."""
        image = bpy.data.images.load(str(self.hdri_paths[name]), check_existing=True)
        if self.handles.environment.image != image:
            self.handles.environment.image = image

    def set_hdri_rotation(self, degrees: float) -> None:
        """Mode ``hdri``: the HDRI's rotation about Z; mode ``scene``: see ``set_frame``."""
        if self.hdri_rotation == "hdri":
            self.handles.mapping.inputs["Rotation"].default_value = (0.0, 0.0, np.radians(degrees))

    def exposure(self, strength: float) -> float:
        """The exposure of an HDRI strength: itself in mode ``scene`` (1 for a dark sky,
        strength 0, which only the background can show), 1 in mode ``hdri``."""
        return strength if self.hdri_rotation == "scene" and strength > 0 else 1.0

    def set_hdri_strength(self, strength: float) -> None:
        """What the exposure leaves for the background's strength (set only when it changes: a
        world change rebuilds the importance map)."""
        exposure = self.exposure(strength)
        background = self.handles.background.inputs["Strength"]
        if background.default_value != strength / exposure:
            background.default_value = strength / exposure

    def set_sun(self, lighting: dict) -> None:
        """Sun direction (turned with the scene), colour and energy (over the exposure)."""
        sun = self.handles.sun
        direction = self._turn @ np.asarray(sun_direction(lighting["sun_yaw_deg"], lighting["sun_pitch_deg"]))
        sun.rotation_euler = mathutils.Vector(direction).to_track_quat("-Z", "Y").to_euler()
        sun.data.energy = lighting["sun_strength"] / self.exposure(lighting["hdri_strength"])
        sun.data.color = lighting["sun_color"]

    def set_lighting(self, lighting: dict) -> None:
        self.set_hdri(lighting["hdri"])
        self.set_hdri_rotation(lighting["hdri_rotation_deg"])
        self.set_hdri_strength(lighting["hdri_strength"])
        self.set_sun(lighting)

    def set_appearance(self, appearance: dict) -> None:
        name = appearance.get("skin_texture")
        if name is not None:
            image = bpy.data.images.load(str(self.texture_paths[name]), check_existing=True)
            self.handles.materials["groups"]["skin"].nodes["texture"].image = image
        apply_appearance(self.handles.materials, self.part_names, appearance)

    def render(self, vertices: np.ndarray, camera: CameraLabels, lighting: dict,
               appearance: dict, seed: int) -> tuple[RenderedImages, float]:
        """Render one sample. Returns the images and Cycles' own render time (s)."""
        rendered = self.render_file(vertices, camera, lighting, appearance, seed)
        return read_rendered(rendered), rendered.seconds

    def render_file(self, vertices: np.ndarray, camera: CameraLabels, lighting: dict,
                    appearance: dict, seed: int, name: str = "render") -> "RenderedFile":
        """Render one sample into Cycles' EXR ``name``.exr in this renderer's temporary folder
        (a name per sample lets another thread read one file while Cycles writes the next);
        :func:`read_rendered` turns it into the sample's images. Cycles releases the GIL while
        it renders."""
        self.set_frame(lighting)
        self.set_body(vertices)
        self.set_camera(camera)
        self.set_lighting(lighting)
        self.set_appearance(appearance)
        scene = self.handles.scene
        scene.cycles.seed = seed
        plan = self.distortion_overscan(camera)
        path = Path(self._tmp.name) / f"{name}-{os.getpid()}.exr"
        scene.render.filepath = str(path)
        start = time.perf_counter()
        bpy.ops.render.render(write_still=True)
        seconds = time.perf_counter() - start
        return RenderedFile(path, plan, self.exposure(lighting["hdri_strength"]), seconds)

    def distortion_overscan(self, camera: CameraLabels) -> Overscan | None:
        """For a Brown-Conrady sample: size the pinhole render (bedlamcc.render.distortion) and
        widen the sensor with it, so its focal length in pixels is ``plan.scale`` times the
        sample's; None (and nothing changed) otherwise."""
        lens = Lens.from_record(camera.lens)
        if lens.model != BROWN_CONRADY:
            return None
        plan = overscan(camera.K, self.size, lens.distortion, lens.oversample)
        render = self.handles.scene.render
        render.resolution_x, render.resolution_y = plan.width, plan.height
        self.handles.camera.data.sensor_width = (camera.sensor_mm * max(plan.width, plan.height)
                                                 / (plan.scale * max(self.size)))
        return plan

    def close(self) -> None:
        self._tmp.cleanup()


@dataclass(frozen=True)
class RenderedFile:
    """Cycles' EXR of one sample, what turns it into the sample's images, and Cycles' seconds."""

    path: Path
    overscan: Overscan | None  # the Brown-Conrady resampling plan, None for other lenses
    exposure: float  # the linear RGB's factor (BlenderRenderer.exposure)
    seconds: float


def read_rendered(rendered: RenderedFile) -> RenderedImages:
    """The sample's images from its EXR, which is then deleted (numpy and OpenEXR only: safe to
    call from another thread while Cycles renders)."""
    channels = read_exr_channels(rendered.path)
    if rendered.overscan is not None:
        channels = resample(channels, rendered.overscan)
    images = images_from_channels(channels, rendered.exposure)
    rendered.path.unlink()
    return images


def set_fisheye(data: bpy.types.Camera, lens: Lens) -> None:
    """Blender's panoramic camera for a fisheye ``lens`` (bedlamcc.lens: the same model and
    parameters the labels project with)."""
    data.type = "PANO"
    data.panorama_type = CYCLES_PANORAMA_TYPES[lens.model]
    data.fisheye_fov = float(np.radians(lens.fov_deg))
    data.fisheye_lens = lens.f_mm
    for i, k in enumerate(lens.polynomial):
        setattr(data, f"fisheye_polynomial_k{i}", float(k))
