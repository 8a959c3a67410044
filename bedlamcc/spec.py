"""One sample's full description (``SampleSpec``) and the camera placed from it.

``make_spec`` draws every random value of sample ``i`` from its seeded streams (pure numpy).
``place_camera`` then turns the camera draws into a pose around the posed body: deterministic,
so the spec plus the body mesh fix the camera exactly.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from bedlamcc.bodies import JOINT_NAMES, SPINE_CHAIN, BodyMesh, BodySample
from bedlamcc.config.dataset import ConfigError, DatasetConfig
from bedlamcc.labels import CameraLabels
from bedlamcc.lens import Lens, focal_px
from bedlamcc.sampling import (
    aim_noise_vector,
    intrinsics_from_focal_mm,
    look_at,
    max_polar_above_ground,
    polar_from_unit,
    rng_for,
    sample_appearance,
    sample_distance,
    sample_focal_mm,
    sample_lighting,
    sample_split,
    sample_target,
    sphere_offset,
)
from bedlamcc.shards import sample_key

GOLDEN_ANGLE_DEG = 137.50776405
AZIMUTH_TURNS = 16          # turns at the drawn distance, rising towards the top of the sphere
DISTANCE_STEPS = 8          # then the distance grows by DISTANCE_GROWTH per further turn
DISTANCE_GROWTH = 1.15


@dataclass
class CameraDraw:
    """The camera's random values: distance (m), azimuth (deg), a U(0,1) draw mapped onto the
    ground-truncated polar range, target bone, unit aim noise, focal length (mm) and jitter."""

    distance: float
    is_near: bool
    azimuth_deg: float
    polar_unit: float
    target_bone: str
    noise_unit: list[float]
    f_mm: float
    focal_jitter: float


@dataclass
class SampleSpec:
    """Everything random about sample ``index``: the renderer needs nothing else."""

    index: int
    key: str
    dataset_seed: int
    split: str
    body: BodySample
    identity: int | None
    camera: CameraDraw
    lighting: dict
    appearance: dict
    render_seed: int


MAX_MOTION_DRAWS = 64


def assets_for_split(split: str, names: list[str], holdout: list[str]) -> list[str]:
    """Test samples use the held-out assets when any are named; others never see them."""
    held = [name for name in names if name in holdout]
    if split == "test" and held:
        return held
    return [name for name in names if name not in holdout]


def identity_index(cfg: DatasetConfig, seed: int, index: int, split: str) -> int | None:
    """Pool identity of sample ``index``: train/val draw from the first
    ``identities - holdout_identities``, test from the held-out rest (or all if none)."""
    splits = cfg.splits
    if splits.identities == 0:
        return None
    shared = splits.identities - splits.holdout_identities
    low, high = (shared, splits.identities) if split == "test" and splits.holdout_identities else (0, shared)
    return int(rng_for(seed, index, "identity").integers(low, high))


def draw_body(cfg: DatasetConfig, seed: int, index: int, split: str, body_model) -> tuple[BodySample, int | None]:
    """The body of sample ``index`` and its pool identity (None without a pool).

    With ``splits.holdout_motions``, bodies are redrawn (same generator) until their motion
    file belongs to the sample's side of the hold-out."""
    rng = rng_for(seed, index, "body")
    body = body_model.sample_body(rng)
    holdout, draws = set(cfg.splits.holdout_motions), 1
    while holdout and body.motion and (Path(body.motion["file"]).name in holdout) != (split == "test"):
        if draws == MAX_MOTION_DRAWS:
            raise ConfigError(f"splits.holdout_motions {sorted(holdout)}: no motion file for "
                              f"the {split} split after {MAX_MOTION_DRAWS} draws")
        body, draws = body_model.sample_body(rng), draws + 1
    identity = identity_index(cfg, seed, index, split)
    if identity is not None:
        person = body_model.sample_body(rng_for(seed, identity, "identity_pool"))
        body = replace(body, shape=person.shape, gender=person.gender)
    return body, identity


def draw_camera(cfg: DatasetConfig, seed: int, index: int) -> CameraDraw:
    """The camera draws of sample ``index`` (its own seeded stream)."""
    return camera_draw_from(rng_for(seed, index, "camera"), cfg, index)


def camera_draw_from(rng: np.random.Generator, cfg: DatasetConfig, index: int = 0) -> CameraDraw:
    """The camera's random values drawn from ``rng`` as the dataset ``cfg`` draws them
    (``index`` only picks the target bone of cycling targets)."""
    distance, is_near = sample_distance(rng, cfg.camera.distance)
    azimuth = float(rng.uniform(*cfg.camera.azimuth_deg))
    polar_unit = float(rng.random())
    bone, noise_unit = sample_target(rng, cfg.camera.target, index)
    f_mm, jitter = sample_focal_mm(rng, cfg.camera.focal, float(distance))
    return CameraDraw(float(distance), bool(is_near), azimuth, polar_unit, bone,
                      [float(v) for v in noise_unit], float(f_mm), float(jitter))


def make_spec(cfg: DatasetConfig, index: int, body_model, hdri_names: list[str],
              texture_names: list[str] = ()) -> SampleSpec:
    """Draw sample ``index`` of the dataset ``cfg`` (identical however the work is divided)."""
    seed = cfg.seed
    split = sample_split(rng_for(seed, index, "split"), cfg.splits)
    hdris = assets_for_split(split, hdri_names, cfg.splits.holdout_hdris)
    textures = assets_for_split(split, list(texture_names), cfg.splits.holdout_textures)
    body, identity = draw_body(cfg, seed, index, split, body_model)
    return SampleSpec(
        index=index,
        key=sample_key(index),
        dataset_seed=seed,
        split=split,
        body=body,
        identity=identity,
        camera=draw_camera(cfg, seed, index),
        lighting=sample_lighting(rng_for(seed, index, "lighting"), cfg.lighting, hdris),
        appearance=sample_appearance(rng_for(seed, index, "appearance"), cfg.appearance, textures),
        render_seed=int(rng_for(seed, index, "render").integers(2**31 - 1)),
    )


@dataclass
class CameraPose:
    """A placed camera: the labels' camera block plus T (pelvis in camera frame, m)."""

    labels: CameraLabels
    T: np.ndarray

    @property
    def tz(self) -> float:
        return float(self.T[2])


def camera_candidate(cfg: DatasetConfig, draw: CameraDraw, mesh: BodyMesh, turn: int,
                     bone: str | None = None) -> CameraLabels:
    """The camera of placement try ``turn``, aimed at ``bone`` (default: the drawn bone).

    Try k adds k golden angles to the drawn azimuth and moves the polar draw linearly towards
    the top of its range (k = AZIMUTH_TURNS reaches it); beyond AZIMUTH_TURNS the distance
    grows by DISTANCE_GROWTH per try. Try 0 is the drawn camera."""
    bone = bone or draw.target_bone
    cam = cfg.camera
    distance = draw.distance * DISTANCE_GROWTH ** max(0, turn - AZIMUTH_TURNS + 1)
    polar_unit = draw.polar_unit * max(0.0, 1.0 - turn / AZIMUTH_TURNS)
    joints = {name: mesh.joints[i].astype(float) for i, name in enumerate(JOINT_NAMES)}
    pelvis = joints["pelvis"]
    azimuth_deg = (draw.azimuth_deg + turn * GOLDEN_ANGLE_DEG) % 360.0
    max_polar = max_polar_above_ground(pelvis[2], distance, cam.min_height)
    polar = polar_from_unit(polar_unit, tuple(np.radians(cam.polar_deg)), max_polar)
    location = pelvis + sphere_offset(distance, np.radians(azimuth_deg), polar)
    target = joints[bone] + np.array([0.0, 0.0, cam.target.offset_z])
    noise = aim_noise_vector(np.asarray(draw.noise_unit), cam.target.noise, distance)
    rotation = look_at(location, target + noise)
    return camera_labels(cfg, draw, location, rotation, distance=float(distance), azimuth_deg=float(azimuth_deg),
                         polar_deg=float(np.degrees(polar)), target_bone=bone, target_world=target.tolist(),
                         aim_noise=noise.tolist(), azimuth_retries=turn)


def camera_labels(cfg: DatasetConfig, draw: CameraDraw, location: np.ndarray, rotation: np.ndarray,
                  **placement) -> CameraLabels:
    """The camera labels of a camera at ``location`` with world-to-camera ``rotation``: its
    intrinsics (the drawn focal length, or the lens's own scale under a fisheye) and lens, and
    the ``placement`` fields of :class:`CameraLabels` (distance, angles, target, retries)."""
    cam = cfg.camera
    width, height = cfg.render.resolution
    lens = lens_of(cam)
    K = intrinsics_from_focal_mm(draw.f_mm, cam.sensor_mm, width, height)
    if lens.is_fisheye:  # the fisheye's own scale; the pinhole's K stays bit for bit
        K[0, 0] = K[1, 1] = focal_px(lens, draw.f_mm, (width, height))
    return CameraLabels(
        K=K.tolist(), R=rotation.tolist(), t=(-rotation @ location).tolist(),
        location=location.tolist(), f_px=float(K[0, 0]), f_mm=draw.f_mm,
        sensor_mm=cam.sensor_mm, target_bone_drawn=draw.target_bone,
        focal_jitter=draw.focal_jitter, lens=None if lens.is_pinhole else lens.record(), **placement)


def lens_of(cam) -> Lens:
    """The :class:`bedlamcc.lens.Lens` of a camera config (``camera.lens``)."""
    spec = cam.lens
    return Lens(model=spec.model, fov_deg=spec.fov_deg, f_mm=spec.f_mm, polynomial=tuple(spec.polynomial),
                sensor_mm=cam.sensor_mm, distortion=tuple(spec.distortion), oversample=spec.oversample)


def head_camera(cfg: DatasetConfig, draw: CameraDraw, mesh: BodyMesh, clearance) -> CameraPose:
    """The head-worn camera of ``camera.mount: head`` (``bedlamcc.mounts``), aimed at the
    pelvis; ``distance``, ``azimuth_deg`` and ``polar_deg`` describe where it ended up relative to
    the pelvis, ``azimuth_retries`` counts its clearance steps."""
    from bedlamcc.mounts import head_mount

    pelvis = mesh.joints[JOINT_NAMES.index("pelvis")].astype(float)
    location, rotation, steps = head_mount(cfg.camera, mesh, clearance)
    offset = location - pelvis
    distance = float(np.linalg.norm(offset))
    labels = camera_labels(cfg, draw, location, rotation, distance=distance,
                           azimuth_deg=float(np.degrees(np.arctan2(offset[1], offset[0])) % 360.0),
                           polar_deg=float(np.degrees(np.arccos(offset[2] / distance))), target_bone="pelvis",
                           target_world=pelvis.tolist(), aim_noise=[0.0, 0.0, 0.0], azimuth_retries=steps)
    return CameraPose(labels, rotation @ pelvis + np.asarray(labels.t))


def bones_towards_pelvis(bone: str) -> list[str]:
    """``bone`` then each spine-chain bone below it, down to the pelvis."""
    return list(reversed(SPINE_CHAIN[: SPINE_CHAIN.index(bone) + 1]))


def place_camera(cfg: DatasetConfig, draw: CameraDraw, mesh: BodyMesh, clearance) -> CameraPose:
    """Place the camera: retry (``camera_candidate``'s tries) until it clears the body, and aim at
    the next bone down the spine when the drawn one would put the pelvis less than
    ``camera.min_pelvis_depth`` in front of the camera (at 0.3 m, looking at the head can
    leave the pelvis behind the camera; the aim falls back towards the pelvis, which always works).

    ``clearance(point) -> metres`` is the signed distance from a point to the skin (negative
    inside). Raises RuntimeError when no try gives ``camera.min_clearance``.
    """
    pelvis = mesh.joints[JOINT_NAMES.index("pelvis")].astype(float)
    if cfg.camera.mount == "head":
        return head_camera(cfg, draw, mesh, clearance)
    for turn in range(AZIMUTH_TURNS + DISTANCE_STEPS):
        for bone in bones_towards_pelvis(draw.target_bone):
            labels = camera_candidate(cfg, draw, mesh, turn, bone)
            T = np.asarray(labels.R) @ pelvis + np.asarray(labels.t)
            if T[2] >= cfg.camera.min_pelvis_depth:
                break
        if clearance(np.asarray(labels.location)) >= cfg.camera.min_clearance:
            return CameraPose(labels, T)
    raise RuntimeError(f"no camera position from {draw.distance:.2f} m to {labels.distance:.2f} m "
                       f"from the pelvis clears the body by {cfg.camera.min_clearance} m")
