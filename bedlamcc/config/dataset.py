"""Dataset configuration: YAML presets loaded into validated pydantic models.

Every sampling constant of the paper is a key here (see ``configs/*.yaml``). Units are in the
key names or descriptions: metres for distances, degrees for angles, millimetres for the sensor
and focal length, pixels for the resolution. Every number has a physical range with its reason
(``bedlamcc.config.bounds``); relations between keys are checked by the sections.

``load_config(path, overrides)`` is the one entry point; errors come back as ``ConfigError``
with one line per problem naming the key, the value, what is allowed, and a "did you mean"
for misspelt keys.
"""
from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, field_validator, model_validator

from bedlamcc.config import bounds as B
from bedlamcc.config.base import (  # noqa: F401  (re-exported for users of bedlamcc.config.dataset)
    ConfigError,
    NonNegativeRange,
    Strict,
    UnitRange,
    apply_override,
    find_preset,
    ordered_range,
    read_yaml,
    validate_model,
)
from bedlamcc.config.body import BodyConfig
from bedlamcc.config.bounds import bounded, bounded_range
from bedlamcc.config.presets import CONFIG_DIR  # noqa: E402,F401  (re-exported)
from bedlamcc.skeleton import SPINE_CHAIN

SPINE_BONES = SPINE_CHAIN  # the bones a camera may aim at
MAX_SAMPLES = B.NUM_SAMPLES.high  # samples per dataset (keys have 9 digits)
MAX_SHARDS = 10**6  # shards per dataset (the shard plan is held in memory)


class DistanceConfig(Strict):
    """Distance from camera to pelvis (the sphere radius, ~Tz), metres.

    ``inverse_mixture`` (paper): with probability ``near_fraction`` draw 1/d uniform in
    [1/near[1], 1/near[0]], else uniform in [1/far[1], 1/far[0]].
    ``uniform`` (released Unreal script): d uniform in ``uniform``.
    """

    kind: Literal["inverse_mixture", "uniform"] = Field(
        "inverse_mixture", description="inverse_mixture (paper: 1/d uniform per band) or uniform")
    near_fraction: bounded(B.PROBABILITY) = Field(0.8, description="probability of the near band")
    near: bounded_range(B.DISTANCE) = Field((0.3, 1.2), description="near band, metres")
    far: bounded_range(B.DISTANCE) = Field((1.2, 10.0), description="far band, metres")
    uniform: bounded_range(B.DISTANCE) = Field((6.0, 10.0), description="metres, kind=uniform only")

    def nearest(self) -> float:
        """The nearest distance this distribution draws, metres (bands of probability 0 left out)."""
        if self.kind == "uniform":
            return self.uniform[0]
        bands = [self.near] * (self.near_fraction > 0) + [self.far] * (self.near_fraction < 1)
        return min(band[0] for band in bands)


class AimNoiseConfig(Strict):
    """Noise added to the look-at target, metres.

    ``gaussian``: N(0, scale) per axis; ``uniform``: U(-scale, scale) per axis. With
    ``per_distance`` the scale is divided by the distance (released script: N(0,1)·5/d m).
    """

    kind: Literal["gaussian", "uniform", "none"] = Field(
        "gaussian", description="gaussian: N(0, scale); uniform: U(-scale, scale); none")
    scale: bounded(B.AIM_NOISE) = Field(0.05, description="noise scale per axis, m "
                         "(m·m with per_distance)")
    per_distance: bool = Field(False, description="divide the scale by the distance d "
                               "(released script: 5/d)")


class TargetConfig(Strict):
    """Which bone the camera looks at. ``random``: uniform over ``bones``; ``cycle``: by index."""

    bones: list[str] = Field(default_factory=lambda: list(SPINE_BONES), min_length=1,
                             description="look-at bones, from " + ", ".join(SPINE_BONES))
    selection: Literal["random", "cycle"] = Field("random", description="random: uniform over "
                                                  "bones; cycle: bones[index % len(bones)]")
    offset_z: bounded(B.AIM_OFFSET) = Field(0.0, description="added to the target height, m")
    noise: AimNoiseConfig = Field(default_factory=AimNoiseConfig)

    @field_validator("bones")
    @classmethod
    def _known_bones(cls, bones: list[str]) -> list[str]:
        unknown = [b for b in bones if b not in SPINE_BONES]
        if unknown:
            raise ValueError(f"unknown bone(s) {unknown}; allowed: {list(SPINE_BONES)}")
        return bones


class FocalConfig(Strict):
    """Dolly zoom: f_d = mm_per_m × distance, then f = U(jitter) × f_d (millimetres)."""

    mm_per_m: bounded(B.MM_PER_M) = Field(15.0, description="dolly zoom f_d = mm_per_m × "
                            "d, mm of focal length per m of distance")
    jitter: bounded_range(B.JITTER) = Field((0.7, 1.3), description="f = U(low, high) × f_d, "
                                            "factors (1 = none)")


class LensConfig(Strict):
    """The lens (bedlamcc.lens): the pinhole, with the drawn dolly-zoom focal length, or a
    fisheye of fixed parameters (Cycles' panoramic cameras); depth under a fisheye is the
    distance along the ray."""

    model: Literal["pinhole", "brown_conrady", "fisheye_equidistant", "fisheye_equisolid",
                   "fisheye_polynomial"] = Field(
        "pinhole", description="pinhole (focal from camera.focal), brown_conrady (the pinhole with "
        "OpenCV's radial and tangential distortion), fisheye_equidistant (r = theta / fov x the image "
        "side), fisheye_equisolid (r = 2 f sin(theta/2)) or fisheye_polynomial (theta = -(k0 + k1 r + "
        "... + k4 r^4), r in mm)")
    fov_deg: bounded(B.FISHEYE_FOV) = Field(180.0, description="fisheye: full field of view, degrees "
                                           "(nothing beyond it is rendered)")
    f_mm: bounded(B.FISHEYE_MM) = Field(10.5, description="fisheye_equisolid: focal length, mm")
    polynomial: tuple[bounded(B.POLYNOMIAL), bounded(B.POLYNOMIAL), bounded(B.POLYNOMIAL),
                      bounded(B.POLYNOMIAL), bounded(B.POLYNOMIAL)] = Field(
        (0.0, -0.0193, 0.0, 0.0, 0.0), description="fisheye_polynomial: k0..k4 (radians, r in mm "
        "on the sensor); k1 must be negative")
    distortion: tuple[bounded(B.RADIAL), bounded(B.RADIAL), bounded(B.TANGENTIAL), bounded(B.TANGENTIAL),
                      bounded(B.RADIAL)] = Field(
        (0.0, 0.0, 0.0, 0.0, 0.0), description="brown_conrady: (k1, k2, p1, p2, k3) in OpenCV's order "
        "and convention, on x = X/Z, y = Y/Z (k1 < 0: barrel, > 0: pincushion)")
    oversample: bounded(B.OVERSAMPLE, int) = Field(3, description="brown_conrady: the pinhole render's "
        "pixels per output pixel (it is resampled at the undistorted positions; odd values align "
        "the centre, Cycles' time grows with the square)")

    @model_validator(mode="after")
    def _polynomial_turns_outwards(self) -> "LensConfig":
        if self.model == "fisheye_polynomial" and self.polynomial[1] >= 0:
            raise ValueError(f"polynomial k1 must be negative (theta grows with r as -k1 r), got {self.polynomial[1]:g}")
        return self


class HeadMountConfig(Strict):
    """A camera worn on the head (egocentric, ``camera.mount: head``), placed from the posed
    joints: ``forward_m`` ahead of the head joint (the torso's facing direction) and ``up_m``
    above it (along neck -> head), looking at the pelvis, image rows towards the front."""

    forward_m: bounded(B.MOUNT_OFFSET) = Field(0.15, description="ahead of the head joint, m (a cap's brim)")
    up_m: bounded(B.MOUNT_OFFSET) = Field(0.08, description="above the head joint along neck -> head, m")


class CameraConfig(Strict):
    """Camera on a sphere around the pelvis (``mount: sphere``; angles in degrees, polar measured
    from +Z, up) or worn on the head (``mount: head``, the egocentric view)."""

    mount: Literal["sphere", "head"] = Field("sphere", description="sphere: on a sphere around the "
                                             "pelvis (distance, azimuth, polar, target); head: worn on "
                                             "the head looking down at the wearer (head_mount)")
    head_mount: HeadMountConfig = Field(default_factory=HeadMountConfig)

    sensor_mm: bounded(B.SENSOR) = Field(36.0, description="square sensor side, mm")
    distance: DistanceConfig = Field(default_factory=DistanceConfig)
    azimuth_deg: bounded_range(B.TURN) = Field((0.0, 360.0), description="camera azimuth about "
                                               "+Z, uniform in [low, high], degrees")
    polar_deg: bounded_range(B.POLAR) = Field((18.0, 126.0), description="camera polar angle "
                                              "from +Z (up), uniform in [low, high], degrees")
    min_height: bounded(B.MIN_HEIGHT) = Field(0.05, description="lowest camera height above ground, m")
    min_clearance: bounded(B.MIN_CLEARANCE) = Field(0.05, description="closest camera to the skin, m")
    min_pelvis_depth: bounded(B.MIN_PELVIS_DEPTH) = Field(0.1, description=(
        "least pelvis depth Tz, m (the aim moves down the spine until it holds)"))
    target: TargetConfig = Field(default_factory=TargetConfig)
    focal: FocalConfig = Field(default_factory=FocalConfig)
    lens: LensConfig = Field(default_factory=LensConfig)

    @model_validator(mode="after")
    def _clearance_within_reach(self) -> "CameraConfig":
        nearest = self.distance.nearest()
        bands = "uniform" if self.distance.kind == "uniform" else "near/far"
        if self.min_clearance >= nearest:
            raise ValueError(f"min_clearance ({self.min_clearance:g} m) must be below the nearest "
                             f"camera distance drawn ({nearest:g} m, the low end of distance.{bands}): "
                             "the skin is always nearer to the camera than the pelvis")
        return self


class SunConfig(Strict):
    """Sun lamp. yaw about +Z and pitch of the light's travel direction (negative = downward),
    degrees; strength in Blender's sun units (W/m²); colour channels drawn independently."""

    yaw_deg: bounded_range(B.TURN) = Field((0.0, 360.0), description="sun direction about +Z, "
                                           "uniform, degrees")
    pitch_deg: bounded_range(B.PITCH) = Field((-80.0, -20.0), description="sun elevation of its "
                                              "travel direction, uniform, degrees (negative = down)")
    strength: bounded_range(B.SUN) = Field((1.0, 5.0), description="sun irradiance, uniform, W/m²")
    color: bounded_range(B.COLOUR) = Field((0.8, 1.0), description="each RGB channel of the sun "
                                           "colour, linear, uniform in [low, high] within [0, 1]")


class LightingConfig(Strict):
    """Sky HDRI (which file, rotation about +Z in degrees, strength) and a sun."""

    hdri_dir: Path | None = Field(None, description="folder of .hdr/.exr; None = the 8 CC0 "
                                  "studio-light HDRIs shipped inside the bpy wheel")
    hdri_strength: bounded_range(B.SKY) = Field((0.6, 1.4), description="sky brightness "
                                                "factor, uniform in [low, high]")
    hdri_rotation_deg: bounded_range(B.TURN) = Field((0.0, 360.0), description="sky rotation "
                                                     "about +Z, uniform, degrees")
    sun: SunConfig = Field(default_factory=SunConfig)


class AppearanceConfig(Strict):
    """Skin and clothing. Probabilities in [0, 1]; texture_dir holds users' body textures."""

    clothing_probability: bounded(B.PROBABILITY) = Field(0.9, description="share of clothed bodies")
    shorts_probability: bounded(B.PROBABILITY) = Field(0.3, description="share of clothed "
                                                       "bodies in shorts rather than trousers")
    pattern_probability: bounded(B.PROBABILITY) = Field(0.4, description="share of garments "
                                                        "with a pattern (stripes, checker, noise) "
                                                        "instead of plain")
    texture_dir: Path | None = Field(None, description="folder of skin albedo images in the body "
                                     "model's UV layout (Anny); each is tinted by the skin tone")
    texture_probability: bounded(B.PROBABILITY) = Field(
        1.0, description="share of bodies given a texture_dir image")


class RenderConfig(Strict):
    """Cycles settings. resolution is [width, height] in pixels."""

    resolution: tuple[bounded(B.RESOLUTION, int), bounded(B.RESOLUTION, int)] = Field(
        (256, 256), description="[width, height], pixels")
    samples: bounded(B.SPP, int) = Field(32, description="Cycles samples per pixel")
    denoise: bool = Field(False, description="OpenImageDenoise on the RGB image")
    device: Literal["auto", "cpu", "gpu"] = Field("auto", description="auto: a GPU (OptiX, "
                                                  "CUDA, ...) where Cycles finds one, else CPU")
    threads: bounded(B.THREADS, int) = Field(0, description="Cycles threads per worker; 0 = all")
    restart_every: bounded(B.RESTART, int) = Field(200, description="samples per render process "
                                                   "lifetime")
    max_bounces: bounded(B.BOUNCES, int) = Field(4, description="Cycles light bounces")
    denoise_quality: Literal["high", "balanced", "fast"] = Field(
        "high", description="OpenImageDenoise quality (with denoise: true)")
    denoise_prefilter: Literal["none", "fast", "accurate"] = Field(
        "accurate", description="how OpenImageDenoise cleans its albedo/normal guide passes")
    denoise_passes: Literal["rgb", "albedo", "albedo_normal"] = Field(
        "albedo_normal", description="guide passes given to the denoiser besides the image")
    adaptive_threshold: bounded(B.NOISE_THRESHOLD) = Field(0.0, description=(
        "Cycles adaptive sampling noise threshold; 0 = off (every pixel gets samples)"))
    adaptive_min_samples: bounded(B.MIN_SPP, int) = Field(0, description=(
        "samples before adaptive sampling may stop a pixel; 0 = Cycles' own choice"))
    world_map_resolution: bounded(B.RESOLUTION, int) = Field(256, description=(
        "side of the HDRI's importance map, pixels (Cycles fixes it at a process's first render)"))
    hdri_rotation: Literal["scene", "hdri"] = Field("scene", description=(
        "how a sample's HDRI rotation and strength reach Blender: scene = camera, body and sun "
        "turned about the vertical instead, the strength as film exposure (the world's nodes "
        "stay still, so Cycles builds one importance map per HDRI and worker, and a shard "
        "renders its samples grouped by HDRI); hdri = the HDRI's mapping and strength (a new "
        "map every sample). Labels are the same either way"))


class SplitConfig(Strict):
    """Fractions of samples per split, drawn per sample from its seeded generator."""

    train: bounded(B.PROBABILITY) = Field(0.8, description="fraction of samples in train")
    val: bounded(B.PROBABILITY) = Field(0.1, description="fraction of samples in val")
    test: bounded(B.PROBABILITY) = Field(0.1, description="fraction of samples in test")
    holdout_hdris: list[str] = Field(default_factory=list,
                                     description="HDRI file stems used only by the test split")
    holdout_textures: list[str] = Field(default_factory=list,
                                        description="skin texture stems used only by the test split")
    holdout_motions: list[str] = Field(default_factory=list,
                                       description="motion file names used only by the test split")
    identities: bounded(B.IDENTITIES, int) = Field(0, description=(
        "size of a fixed pool of body identities (shape and gender) drawn from the seed; "
        "0 = a new body per sample"))
    holdout_identities: bounded(B.IDENTITIES, int) = Field(0, description=(
        "last N identities of the pool, used only by the test split"))

    @model_validator(mode="after")
    def _sums_to_one(self) -> "SplitConfig":
        total = self.train + self.val + self.test
        if abs(total - 1.0) > 1e-6:
            raise ValueError(f"train + val + test must be 1, got {total:g}")
        if self.holdout_identities and self.holdout_identities >= self.identities:
            raise ValueError(f"holdout_identities ({self.holdout_identities}) must be smaller "
                             f"than identities ({self.identities})")
        return self


class DatasetConfig(Strict):
    """A whole dataset: what to sample, how to render it, how to shard it."""

    name: str = Field("bedlamcc", description="dataset name, stored in the manifest")
    seed: bounded(B.SEED, int) = Field(0, description="dataset seed; every draw is seeded by "
                                      "(seed, sample index)")
    num_samples: bounded(B.NUM_SAMPLES, int) = Field(1000, description="samples in the dataset "
                                                     "(may grow on resume, never shrink)")
    shard_size: bounded(B.SHARD_SIZE, int) = Field(100, description="samples per tar shard")
    splits: SplitConfig = Field(default_factory=SplitConfig)
    camera: CameraConfig = Field(default_factory=CameraConfig)
    lighting: LightingConfig = Field(default_factory=LightingConfig)
    appearance: AppearanceConfig = Field(default_factory=AppearanceConfig)
    render: RenderConfig = Field(default_factory=RenderConfig)
    body: BodyConfig = Field(default_factory=BodyConfig)

    @model_validator(mode="after")
    def _shard_count(self) -> "DatasetConfig":
        shards = -(-self.num_samples // self.shard_size)
        if shards > MAX_SHARDS:
            raise ValueError(f"num_samples / shard_size gives {shards:,} shards; at most "
                             f"{MAX_SHARDS:,} are allowed: raise shard_size")
        return self

    @model_validator(mode="after")
    def _distortion_does_not_fold(self) -> "DatasetConfig":
        """Brown-Conrady coefficients must map every pixel of the widest lens drawn (the shortest
        dolly-zoom focal length) to one ray: the radial part must grow out to the image corner."""
        cam = self.camera
        if cam.lens.model != "brown_conrady":
            return self
        from bedlamcc.lens import radial_fold

        width, height = self.render.resolution
        f_px = cam.focal.mm_per_m * cam.distance.nearest() * cam.focal.jitter[0] / cam.sensor_mm * max(width, height)
        corner = math.hypot((width - 1) / 2, (height - 1) / 2) / f_px  # normalised, distorted
        fold = radial_fold(cam.lens.distortion)
        k1, k2, _, _, k3 = cam.lens.distortion
        reach = fold * (1 + k1 * fold**2 + k2 * fold**4 + k3 * fold**6) if math.isfinite(fold) else math.inf
        if reach <= 1.05 * corner:
            raise ValueError(f"camera.lens.distortion {list(cam.lens.distortion)} folds the image over "
                             f"(its radial part stops growing at normalised radius {reach:.2f}) inside "
                             f"the widest lens drawn (f = {f_px:.0f} px on {width}x{height}, corner at "
                             f"{corner:.2f}): use smaller coefficients or longer focal lengths "
                             "(camera.focal.mm_per_m, camera.distance)")
        return self


def preset_path(name_or_path: str | Path) -> Path:
    """A dataset preset name (``paper``, ``quickstart``, ...) or a path to a YAML file."""
    return find_preset(name_or_path, CONFIG_DIR)


def load_config(name_or_path: str | Path, overrides: list[str] | None = None) -> DatasetConfig:
    """Load a preset or YAML file, apply ``--set`` overrides, validate. Raises ConfigError."""
    path = preset_path(name_or_path)
    data = read_yaml(path)
    for assignment in overrides or []:
        apply_override(data, assignment)
    return validate_model(DatasetConfig, data, source=str(path))


def config_diff(a: dict[str, Any], b: dict[str, Any], prefix: str = "") -> list[str]:
    """Dotted keys whose values differ between two nested mappings (for resume checks)."""
    keys = sorted(set(a) | set(b))
    diffs: list[str] = []
    for key in keys:
        left, right = a.get(key), b.get(key)
        name = f"{prefix}{key}"
        if isinstance(left, dict) and isinstance(right, dict):
            diffs += config_diff(left, right, prefix=f"{name}.")
        elif left != right:
            diffs.append(f"{name}: {left!r} -> {right!r}")
    return diffs


def config_record(cfg: DatasetConfig) -> dict:
    """The config as stored with the dataset (plain JSON types)."""
    return cfg.model_dump(mode="json")


DRAWS_VERSION = 2
"""Version of what the samplers draw for a config and seed (bodies, poses, cameras, lighting),
raised by every code change that makes the same config draw other samples, so that a resumed or
grown dataset never keeps shards drawn the old way. 2: the continuous poses' truncated normals
by the inverse CDF (bedlamcc.bodies.poses)."""


def config_sha256(cfg: DatasetConfig) -> str:
    """sha256 (hex) of the config record and :data:`DRAWS_VERSION` as key-sorted JSON,
    ``num_samples`` left out: the identity of what a shard was rendered from (stored in every
    shard's completion record and in the manifest). Samples are seeded by index, so a shard does
    not depend on how many samples the dataset has; a grown dataset keeps its complete shards
    (the plan's sample range of each shard is checked on its own)."""
    record = {k: v for k, v in config_record(cfg).items() if k != "num_samples"}
    record["draws_version"] = DRAWS_VERSION
    text = json.dumps(record, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()
