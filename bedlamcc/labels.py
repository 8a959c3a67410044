"""The label schema: everything one sample carries, versioned.

A sample is stored as ``{key}.json`` (every scalar and small list: camera, Tz, sampled values)
and ``{key}.npz`` (the arrays: mesh vertices and joints). ``SampleLabels.to_files`` and
``SampleLabels.from_files`` are exact inverses.

Conventions (README "Conventions"; docs/dataset.md, docs/CONTRACTS.md):
- world: Blender's, Z up, metres, ground z = 0;
- camera: OpenCV, ``X_cam = R @ X_world + t``; ``K`` in pixels, pixel centres on integers;
- ``T`` = pelvis in camera coordinates (m); ``tz = T[2]``: the pelvis depth label. It differs
  from ``camera.distance`` (the sphere radius) once the camera aims at another bone.
"""
from __future__ import annotations

import io
import json
from dataclasses import asdict, dataclass, field, fields

import numpy as np

SCHEMA_VERSION = "1.1"
READABLE_SCHEMAS = ("1.0", "1.1")
"""1.1 added the per-joint flags ``joints_in_front``, ``joints_in_image``, ``joints_visible``;
1.0 samples are still read (in_front / in_image derived, ``joints_visible`` None)."""
ARRAY_FIELDS = ("vertices_world", "joints_world", "joints_cam", "joints_2d")
FLAG_FIELDS = ("joints_in_front", "joints_in_image", "joints_visible")


from bedlamcc.config.presets import SPLITS
from bedlamcc.errors import LabelError  # noqa: F401  (re-exported)
from bedlamcc.visibility import joint_flags


@dataclass
class CameraLabels:
    """The camera of one sample.

    K: 3x3 intrinsics (px). R, t: world-to-camera rotation and translation (m), OpenCV.
    location: camera centre in world (m). f_px, f_mm: focal length (f_px = f_mm / sensor_mm ×
    max(W, H)). sensor_mm: square sensor side. distance: sphere radius, camera to pelvis (m).
    azimuth_deg, polar_deg: camera on the sphere (polar from +Z). target_bone, target_world:
    the aimed bone and the aim point before noise (m); aim_noise: noise added (m).
    target_bone_drawn: the bone drawn; target_bone differs when the aim had to move down the
    spine to keep the pelvis in front of the camera.
    focal_jitter: f / f_dolly. azimuth_retries: placement retries taken to clear the body
    (each turns the azimuth by 137.5° and raises the camera; after 16 the distance grows, so
    ``distance`` is the radius used, 0 retries meaning exactly the drawn camera).
    lens: the fisheye of the sample (``bedlamcc.lens.Lens.record``); absent (None) for the
    pinhole, whose samples are stored exactly as before lenses existed. Under a fisheye, ``K``
    holds the principal point and the lens's scale at the centre (``bedlamcc.lens.focal_px``):
    project with ``bedlamcc.lens.project``, never with ``K`` alone.
    """

    K: list[list[float]]
    R: list[list[float]]
    t: list[float]
    location: list[float]
    f_px: float
    f_mm: float
    sensor_mm: float
    distance: float
    azimuth_deg: float
    polar_deg: float
    target_bone: str
    target_bone_drawn: str
    target_world: list[float]
    aim_noise: list[float]
    focal_jitter: float
    azimuth_retries: int = 0
    lens: dict | None = None


@dataclass
class SampleLabels:
    """One sample's labels. Arrays (float32): vertices_world (V,3) m, joints_world (22,3) m,
    joints_cam (22,3) m, joints_2d (22,2) px, joints in bedlamcc.bodies.JOINT_NAMES order.
    Flags (22,) bool (``bedlamcc.visibility``): joints_in_front (camera z > 1 cm; never use
    joints_2d of a joint behind the camera), joints_in_image, joints_visible (in the image and
    not occluded; None for schema-1.0 samples, which carry no occlusion test).
    bbox: person-mask box [x0, y0, x1, y1] in pixels (inclusive-exclusive), or None if the
    person is not visible. body / lighting / appearance / render: every sampled value."""

    key: str
    index: int
    split: str
    dataset_seed: int
    image_size: list[int]
    camera: CameraLabels
    T: list[float]
    tz: float
    bbox: list[int] | None
    body: dict
    lighting: dict
    appearance: dict
    render: dict
    vertices_world: np.ndarray = field(repr=False)
    joints_world: np.ndarray = field(repr=False)
    joints_cam: np.ndarray = field(repr=False)
    joints_2d: np.ndarray = field(repr=False)
    joints_in_front: np.ndarray | None = field(default=None, repr=False)
    joints_in_image: np.ndarray | None = field(default=None, repr=False)
    joints_visible: np.ndarray | None = field(default=None, repr=False)
    schema_version: str = SCHEMA_VERSION

    def to_json_dict(self) -> dict:
        """The JSON part: everything except the arrays."""
        data = {f.name: getattr(self, f.name) for f in fields(self)
                if f.name not in ARRAY_FIELDS + FLAG_FIELDS}
        data["camera"] = asdict(self.camera)
        if data["camera"]["lens"] is None:  # the pinhole: stored as before lenses existed
            del data["camera"]["lens"]
        return data

    def to_files(self) -> tuple[bytes, bytes]:
        """(json bytes, npz bytes) for the shard writer."""
        text = json.dumps(self.to_json_dict(), sort_keys=True, allow_nan=False)
        buffer = io.BytesIO()
        flags = {name: np.asarray(getattr(self, name), bool) for name in FLAG_FIELDS
                 if getattr(self, name) is not None}
        np.savez_compressed(buffer, **{name: np.asarray(getattr(self, name), np.float32)
                                       for name in ARRAY_FIELDS}, **flags)
        return text.encode(), buffer.getvalue()

    @classmethod
    def from_files(cls, json_bytes: bytes, npz_bytes: bytes) -> "SampleLabels":
        """Parse and validate; raises LabelError naming the problem. Never unpickles."""
        try:
            data = json.loads(json_bytes)
        except (UnicodeDecodeError, json.JSONDecodeError) as error:
            raise LabelError(f"labels are not valid JSON: {error}") from None
        try:
            with np.load(io.BytesIO(npz_bytes), allow_pickle=False) as npz:
                arrays = {name: npz[name] for name in npz.files}
        except Exception as error:  # zipfile/ValueError/KeyError: any unreadable npz
            raise LabelError(f"arrays (.npz) unreadable: {error}") from None
        return cls.from_parts(data, arrays)

    @classmethod
    def from_parts(cls, data: dict, arrays: dict[str, np.ndarray]) -> "SampleLabels":
        """Build from the decoded JSON mapping and arrays, checking the schema."""
        if not isinstance(data, dict):
            raise LabelError("labels JSON must be an object")
        version = data.get("schema_version")
        if version not in READABLE_SCHEMAS:
            raise LabelError(f"schema_version {version!r} is not supported (readable: "
                             f"{list(READABLE_SCHEMAS)})")
        wanted = ARRAY_FIELDS + (FLAG_FIELDS if version != "1.0" else ())
        missing = [name for name in wanted if name not in arrays]
        if missing:
            raise LabelError(f"arrays missing from .npz: {missing}")
        scalar_names = [f.name for f in fields(cls) if f.name not in ARRAY_FIELDS + FLAG_FIELDS]
        absent = [name for name in scalar_names if name not in data and name != "schema_version"]
        if absent:
            raise LabelError(f"labels JSON is missing field(s) {absent}")
        try:
            camera = CameraLabels(**data["camera"])
        except TypeError as error:
            raise LabelError(f"camera labels: {error}") from None
        values = {name: data[name] for name in scalar_names if name != "camera"}
        flags = {n: arrays[n].astype(bool) for n in FLAG_FIELDS if n in arrays}
        labels = cls(camera=camera, **values, **{n: arrays[n] for n in ARRAY_FIELDS}, **flags)
        if version == "1.0":
            labels.derive_flags_without_occlusion()
        labels.check()
        return labels

    def derive_flags_without_occlusion(self) -> None:
        """``joints_in_front`` / ``joints_in_image`` from the arrays (schema 1.0 samples)."""
        width, height = self.image_size
        blank = np.zeros((height, width))
        flags = joint_flags(self.joints_cam, self.joints_2d, self.image_size, blank, blank, [])
        self.joints_in_front, self.joints_in_image = flags["in_front"], flags["in_image"]

    def check(self) -> None:
        """Shape and value checks that catch malformed labels (raises LabelError)."""
        expect = {"vertices_world": (None, 3), "joints_world": (22, 3),
                  "joints_cam": (22, 3), "joints_2d": (22, 2)}
        for name, shape in expect.items():
            array = np.asarray(getattr(self, name))
            if array.ndim != 2 or array.shape[1] != shape[1] or shape[0] not in (None, array.shape[0]):
                raise LabelError(f"{name} has shape {array.shape}, expected {shape}")
            if not np.all(np.isfinite(array)):
                raise LabelError(f"{name} has non-finite values")
        for name in FLAG_FIELDS:
            flag = getattr(self, name)
            if flag is not None and np.asarray(flag).shape != (len(self.joints_cam),):
                raise LabelError(f"{name} has shape {np.asarray(flag).shape}, expected "
                                 f"({len(self.joints_cam)},)")
        if np.asarray(self.camera.K).shape != (3, 3) or np.asarray(self.camera.R).shape != (3, 3):
            raise LabelError("camera.K and camera.R must be 3x3")
        if not (np.isfinite(self.tz) and self.tz > 0):
            raise LabelError(f"tz must be a positive depth in metres, got {self.tz!r}")
        if self.split not in SPLITS:
            raise LabelError(f"split {self.split!r} is not one of train/val/test")

    @property
    def joints_valid_2d(self) -> np.ndarray:
        """(22,) bool: joints whose ``joints_2d`` may be used as a 2D keypoint (visible, or
        for schema-1.0 samples inside the image)."""
        return self.joints_visible if self.joints_visible is not None else self.joints_in_image

    @property
    def K(self) -> np.ndarray:
        return np.asarray(self.camera.K, np.float64)

    @property
    def lens(self):
        """The sample's :class:`bedlamcc.lens.Lens` (the pinhole for samples without one)."""
        from bedlamcc.lens import Lens

        return Lens.from_record(self.camera.lens)

    def project(self, points_cam) -> tuple[np.ndarray, np.ndarray]:
        """Pixels (N, 2) of camera points (N, 3) m under this sample's camera and lens, and
        whether each is valid (N,) bool (in front of a pinhole, inside a fisheye's field):
        ``labels.project(labels.joints_cam)[0]`` is ``labels.joints_2d``."""
        from bedlamcc.lens import project

        return project(points_cam, self.lens, self.K, self.image_size)

    @property
    def R(self) -> np.ndarray:
        return np.asarray(self.camera.R, np.float64)

    @property
    def t(self) -> np.ndarray:
        return np.asarray(self.camera.t, np.float64)

    def vertices_cam(self) -> np.ndarray:
        """Mesh vertices in camera coordinates (m)."""
        return (np.asarray(self.vertices_world, np.float64) @ self.R.T + self.t).astype(np.float32)
