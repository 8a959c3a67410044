"""Lifter examples drawn from the generator's own body and camera samplers, with no rendering.

:class:`BodyPool`: ``size`` bodies of a dataset config (shape, pose and yaw drawn as
``bedlamcc`` draws sample i's body, from the pool's own seed), posed and placed in the world
once, as ``bedlamcc`` places them (joints (22, 3) and a vertex subset (V', 3), metres, Z up).
A camera is drawn afresh for every example (:func:`draw_placed_camera`): the dataset's
distance, azimuth, polar, target-bone, aim-noise and focal draws and its placement rules
(``bedlamcc.spec.place_camera``), the clearance measured to the pool's vertex subset instead of
the whole skin (it does not see a camera inside the body; such cameras are rare at >= 0.3 m).

:func:`example_from_pool` and :func:`example_from_labels` give the same record from a drawn and
from a rendered sample: ``uv`` (22, 2) px, ``valid`` (22,) bool (in the image), ``K``, ``T``
(pelvis in camera coordinates, m), ``tz`` and the camera-frame targets of
:mod:`blade.pose.targets` (``rotations``, ``shape``, ``joints``, ``vertices``).
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from bedlamcc.bodies import BodyMesh
from bedlamcc.config.dataset import DatasetConfig
from bedlamcc.labels import SampleLabels
from bedlamcc.sampling import rng_for
from bedlamcc.spec import camera_draw_from, place_camera
from bedlamcc.visibility import MIN_DEPTH_M
from blade.data.npz_cache import load_arrays, save_arrays
from blade.data.sources import EntrySource
from blade.pose.targets import pose_targets, relative_to, rotations_in_camera

POOL_BATCH = 64
"""Bodies posed per body-model call while a pool is built."""
POOL_FORMAT = 1


@dataclass
class BodyPool:
    """``size`` posed bodies (see the module docstring); arrays indexed by pool entry.

    shape (N, S) float32 body-model shape vectors; pose (N, 22, 3) SMPL-X axis-angle; yaw (N,)
    radians; joints (N, 22, 3) and vertices (N, V', 3) world-placed (m); vertex_index (V',)
    the subset's indices in the body model's vertex order."""

    shape: np.ndarray
    pose: np.ndarray
    yaw: np.ndarray
    joints: np.ndarray
    vertices: np.ndarray
    vertex_index: np.ndarray

    def __len__(self) -> int:
        return len(self.yaw)

    def save(self, path: Path, fingerprint: str) -> None:
        save_arrays(path, fingerprint, self.__dict__)

    @classmethod
    def load(cls, path: Path, fingerprint: str) -> "BodyPool | None":
        """The pool stored at ``path`` if it was built with ``fingerprint``, else None;
        ConfigError when ``path`` is a folder or a file that is not a pool (it is not overwritten)."""
        arrays = load_arrays(path, fingerprint, list(cls.__dataclass_fields__), "data.pool_file", "body pool")
        return None if arrays is None else cls(**arrays)


def pool_fingerprint(cfg: DatasetConfig, size: int, seed: int, vertex_index: np.ndarray) -> str:
    """What a pool is a function of (its config's body section, size, seed, subset)."""
    text = json.dumps({"format": POOL_FORMAT, "body": cfg.body.model_dump(mode="json"), "size": size,
                       "seed": seed, "vertices": vertex_index.tolist()}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def build_pool(cfg: DatasetConfig, body_model, size: int, seed: int, vertex_index: np.ndarray,
               cache: Path | None = None, desc: str = "draw bodies") -> BodyPool:
    """The pool of ``size`` bodies from ``seed`` (body i from ``rng_for(seed, i, "body")``);
    read from / written to ``cache`` when given (rebuilt when it was made otherwise)."""
    fingerprint = pool_fingerprint(cfg, size, seed, vertex_index)
    if cache is not None and (pool := BodyPool.load(cache, fingerprint)) is not None:
        return pool
    parts: dict[str, list] = {name: [] for name in ("shape", "pose", "yaw", "joints", "vertices")}
    with tqdm(total=size, desc=desc, unit="body", dynamic_ncols=True) as bar:
        for start in range(0, size, POOL_BATCH):
            bodies = [body_model.sample_body(rng_for(seed, i, "body"))
                      for i in range(start, min(size, start + POOL_BATCH))]
            meshes = body_model.meshes(bodies)
            parts["shape"].append(body_model.shape_tensor([b.shape for b in bodies]).numpy())
            parts["pose"].append(np.stack([b.pose for b in bodies]).astype(np.float32))
            parts["yaw"].append(np.array([b.yaw for b in bodies], np.float64))
            parts["joints"].append(np.stack([m.joints for m in meshes]))
            parts["vertices"].append(np.stack([m.vertices[vertex_index] for m in meshes]))
            bar.update(len(bodies))
    pool = BodyPool(**{name: np.concatenate(values) for name, values in parts.items()},
                    vertex_index=np.asarray(vertex_index))
    if cache is not None:
        pool.save(cache, fingerprint)
    return pool


def draw_placed_camera(cfg: DatasetConfig, pool: BodyPool, entry: int, rng: np.random.Generator):
    """A camera for pool body ``entry``, drawn from ``rng`` and placed as the generator places
    it (``bedlamcc.spec.CameraPose``)."""
    mesh = BodyMesh(pool.vertices[entry], pool.joints[entry])

    def clearance(point: np.ndarray) -> float:
        return float(np.sqrt(((mesh.vertices - point) ** 2).sum(1).min()))

    return place_camera(cfg, camera_draw_from(rng, cfg, int(rng.integers(1 << 30))), mesh, clearance)


def in_image(joints_cam: np.ndarray, uv: np.ndarray, image_size) -> np.ndarray:
    """(22,) bool: in front of the camera and inside the (width, height) image
    (``bedlamcc.visibility``'s ``in_image``)."""
    width, height = image_size
    inside = (uv[:, 0] >= -0.5) & (uv[:, 0] < width - 0.5) & (uv[:, 1] >= -0.5) & (uv[:, 1] < height - 0.5)
    return (joints_cam[:, 2] > MIN_DEPTH_M) & inside


def example_from_pool(cfg: DatasetConfig, pool: BodyPool, entry: int, rng: np.random.Generator) -> dict:
    """One drawn example of pool body ``entry`` (see the module docstring)."""
    camera = draw_placed_camera(cfg, pool, entry, rng)
    R, t, K = (np.asarray(v, np.float64) for v in (camera.labels.R, camera.labels.t, camera.labels.K))
    joints_world = pool.joints[entry].astype(np.float64)
    joints_cam = joints_world @ R.T + t
    uv = joints_cam @ K.T
    uv = uv[:, :2] / np.where(np.abs(uv[:, 2:]) < 1e-9, 1e-9, uv[:, 2:])
    pelvis = joints_world[0]
    return {"uv": uv, "valid": in_image(joints_cam, uv, cfg.render.resolution), "K": K, "T": camera.T,
            "tz": camera.tz,
            "rotations": rotations_in_camera(R, float(pool.yaw[entry]), pool.pose[entry]),
            "shape": pool.shape[entry],
            "joints": relative_to(joints_world, pelvis, R),
            "vertices": relative_to(pool.vertices[entry], pelvis, R)}


def example_from_labels(labels: SampleLabels, body_model, vertex_index: np.ndarray | None) -> dict:
    """The same record from a rendered sample's labels (``valid``: the joints in the image)."""
    targets = pose_targets(labels, body_model, vertex_index)
    return {"uv": np.asarray(labels.joints_2d, np.float64), "valid": np.asarray(labels.joints_in_image, bool),
            "K": labels.K, "T": np.asarray(labels.T, np.float64), "tz": float(labels.tz),
            **{k: v.numpy() for k, v in targets.as_dict().items()}}


def as_tensors(record: dict) -> dict[str, torch.Tensor]:
    """The record's arrays as float32 tensors (``valid`` as a bool tensor)."""
    return {k: torch.as_tensor(np.asarray(v), dtype=torch.bool if k == "valid" else torch.float32)
            for k, v in record.items()}


class PoolSource(EntrySource):
    """A :class:`blade.data.sources.SampleSource` over a pool: units of :data:`POOL_BATCH`
    entries, every one of ``split``; ``decode`` gives ``{"key", "pool_entry", "labels"}`` (the
    labels a mapping with ``index`` and ``split``; the stream adds ``tz`` once it has drawn
    the camera)."""

    def __init__(self, pool: BodyPool, split: str = "train"):
        super().__init__(len(pool), split, POOL_BATCH)
        self.pool = pool

    def tz_of(self, record: int) -> float:
        raise NotImplementedError("a drawn example's Tz is known once its camera is drawn")

    def decode(self, record: int) -> dict:
        return {"key": f"pool{record:07d}", "pool_entry": int(record),
                "labels": {"index": int(record), "split": self.split}}
