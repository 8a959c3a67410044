"""Small synthetic samples for tests that do not need Blender."""
from __future__ import annotations

import importlib.util
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from bedlamcc.labels import CameraLabels, SampleLabels
from bedlamcc.shards import encode_sample, sample_key


def fake_labels(index: int, split: str = "train", num_vertices: int = 50, size=(32, 24)) -> SampleLabels:
    rng = np.random.default_rng(index)
    width, height = size
    camera = CameraLabels(
        K=[[40.0, 0.0, (width - 1) / 2], [0.0, 40.0, (height - 1) / 2], [0.0, 0.0, 1.0]],
        R=np.eye(3).tolist(), t=[0.0, 0.0, 2.0], location=[0.0, 0.0, -2.0], f_px=40.0,
        f_mm=45.0, sensor_mm=36.0, distance=2.0, azimuth_deg=10.0, polar_deg=90.0,
        target_bone="pelvis", target_bone_drawn="pelvis", target_world=[0.0, 0.0, 1.0], aim_noise=[0.0, 0.0, 0.0],
        focal_jitter=1.0)
    return SampleLabels(
        key=sample_key(index), index=index, split=split, dataset_seed=0, image_size=[width, height],
        camera=camera, T=[0.0, 0.0, 2.0 + index * 0.01], tz=2.0 + index * 0.01, bbox=[1, 2, 10, 12],
        body={"model": "fake", "shape": {"height": 0.5}}, lighting={"hdri": "city"},
        appearance={"clothed": True}, render={"samples": 1},
        vertices_world=rng.normal(size=(num_vertices, 3)).astype(np.float32),
        joints_world=rng.normal(size=(22, 3)).astype(np.float32),
        joints_cam=rng.normal(size=(22, 3)).astype(np.float32),
        joints_2d=rng.normal(size=(22, 2)).astype(np.float32),
        joints_in_front=np.ones(22, bool), joints_in_image=np.arange(22) % 4 > 0,
        joints_visible=np.arange(22) % 2 > 0)


def fake_images(index: int, size=(32, 24)):
    rng = np.random.default_rng(1000 + index)
    width, height = size
    rgb = rng.integers(0, 256, (height, width, 3), dtype=np.uint8)
    seg = np.zeros((height, width), np.uint8)
    seg[2:12, 1:10] = 1 + index % 24
    depth = np.where(seg > 0, 2.0 + rng.random((height, width)), 0.0).astype(np.float32)
    return rgb, depth, seg


def fake_sample_files(index: int, split: str = "train") -> dict[str, bytes]:
    rgb, depth, seg = fake_images(index)
    return encode_sample(rgb, depth, seg, fake_labels(index, split))


# A tiny real dataset (6 samples in 2 shards at 96 px) shared by the render and tooling tests.
TINY_RENDER = ["num_samples=6", "shard_size=3", "render.resolution=[96, 96]", "render.samples=4",
               "camera.distance.far=[1.2, 3.0]", "splits.train=0.5", "splits.test=0.5", "splits.val=0.0"]

# Never import bpy in the test process: it would put Blender's script folders on sys.path,
# which spawned render workers inherit. Look it up instead.
requires_bpy = pytest.mark.skipif(importlib.util.find_spec("bpy") is None,
                                  reason="bpy (Blender as a module) is not installed")



def synthetic_body_labels(body_model, index: int, split: str = "train") -> SampleLabels:
    """Generator-like labels of a sampled body and a random camera (``blade.pose.data``)."""
    from blade.pose.data import synthetic_pose_sample

    return synthetic_pose_sample(body_model, index, split)["labels"]


def synthetic_body_sample(body_model, index: int, split: str = "train") -> dict:
    """A decoded-sample dict with those labels and ``fake_images``-sized images."""
    from blade.pose.data import synthetic_pose_sample

    return synthetic_pose_sample(body_model, index, split)


def write_fake_dataset(folder, splits=("train", "train", "test"), shards=2, per_shard=3, config=None):
    """A dataset folder of fake samples (no Blender): shards, manifest.json (recording ``config``,
    default ``{"name": "fake"}``), topology.npz.

    Sample i has split ``splits[i % len(splits)]``; returns the folder."""
    from pathlib import Path

    from bedlamcc.shards import ShardWriter, write_manifest

    folder = Path(folder)
    (folder / "shards").mkdir(parents=True)
    records = []
    for shard in range(shards):
        writer = ShardWriter(folder / "shards" / f"shard-{shard:06d}.tar")
        for index in range(shard * per_shard, (shard + 1) * per_shard):
            split = splits[index % len(splits)]
            writer.write(sample_key(index), fake_sample_files(index, split), split)
        records.append(writer.close(shard * per_shard))
    write_manifest(folder, config or {"name": "fake"}, records, "test")
    np.savez(folder / "topology.npz", faces=np.zeros((1, 3), np.int32), vertex_part=np.zeros(50, np.uint8))
    return folder


def built_once(tmp_path_factory, name: str, build: Callable[[Path], None]) -> Path:
    """The folder ``name``, filled by ``build(folder)`` once per test session; the tests read it
    and never write into it (one that needs to writes into a copy). Under pytest-xdist
    (``make test``) every worker would build its own session and module fixtures; here the
    first worker that asks builds the folder under a file lock in the workers' common base
    folder, and the others wait for it and reuse it. A build that raised leaves a ``.failed``
    mark, and every later ask fails at once instead of building it again."""
    if os.environ.get("PYTEST_XDIST_WORKER") is None:
        folder = tmp_path_factory.mktemp(name)
        build(folder)
        return folder
    from filelock import FileLock

    root = tmp_path_factory.getbasetemp().parent
    folder, done, failed = root / name, root / f"{name}.done", root / f"{name}.failed"
    with FileLock(str(root / f"{name}.lock")):
        if failed.exists():
            pytest.fail(f"the shared fixture folder {name} failed to build in another worker: {failed.read_text()}")
        if not done.exists():
            folder.mkdir()
            try:
                build(folder)
            except BaseException as error:
                failed.write_text(f"{type(error).__name__}: {error}"[:2000])
                raise
            done.touch()
    return folder
