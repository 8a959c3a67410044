"""The renderer end to end: conventions, determinism, resume after SIGKILL (needs bpy)."""
import json
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from bedlamcc.config.dataset import load_config
from bedlamcc.generation import generate
from bedlamcc.inspect.verify import verify_dataset
from bedlamcc.shards import iter_samples, load_manifest, load_topology
from blade.geometry.rasterize import rasterize_faces
from tests.helpers import TINY_RENDER as TINY
from tests.helpers import requires_bpy

pytestmark = [pytest.mark.render, requires_bpy]


def mesh_depth(labels, faces):
    """Planar depth of the label mesh per pixel (0 off the mesh), rasterised in numpy."""
    vertices = labels.vertices_cam().astype(np.float64)
    width, height = labels.image_size
    face_id, bary = rasterize_faces(vertices, faces, labels.K, height, width)
    inv_z = 1.0 / vertices[faces[np.maximum(face_id, 0)], 2]
    covered = face_id >= 0
    depth = np.zeros(face_id.shape)
    depth[covered] = 1.0 / (bary * inv_z).sum(axis=-1)[covered]
    return depth, covered


def test_mask_and_depth_match_projected_label_mesh(tiny_dataset):
    faces = load_topology(tiny_dataset)["faces"].astype(np.int64)
    checked = 0
    for sample in iter_samples(tiny_dataset):
        rendered = sample["seg"] > 0
        if rendered.sum() < 300:  # too few pixels for a meaningful IoU
            continue
        depth, projected = mesh_depth(sample["labels"], faces)
        iou = (rendered & projected).sum() / (rendered | projected).sum()
        assert iou >= 0.97, f"{sample['key']}: IoU {iou:.3f}"
        both = rendered & projected
        assert np.median(np.abs(sample["depth"][both] - depth[both])) < 0.01
        checked += 1
    assert checked >= 2


def test_part_ids_and_labels_are_consistent(tiny_dataset):
    for sample in iter_samples(tiny_dataset):
        labels = sample["labels"]
        assert sample["seg"].max() <= 24
        assert (sample["depth"] > 0).sum() == (sample["seg"] > 0).sum()
        assert labels.tz == pytest.approx(labels.joints_cam[0, 2], abs=1e-5)
        assert sample["rgb"].std() > 5  # a real image, not a blank


def test_dataset_verifies(tiny_dataset):
    report = verify_dataset(tiny_dataset, mask_every=1, show_progress=False)
    assert report.ok, report.text()


def test_regeneration_is_byte_identical(tiny_dataset, tmp_path):
    again = tmp_path / "again"
    generate(load_config("quickstart", TINY), again, workers=2, show_progress=False)
    first, second = load_manifest(tiny_dataset), load_manifest(again)
    assert [s["sha256"] for s in first["shards"]] == [s["sha256"] for s in second["shards"]]


ONE_STEP_AFTER_ANOTHER = """
import json, sys
from bedlamcc.config.dataset import config_record, load_config
from bedlamcc.render.shard_job import render_shard
from bedlamcc.shards import plan_shards
cfg = load_config("quickstart", json.loads(sys.argv[1]))
plan = plan_shards(cfg.num_samples, cfg.shard_size)[0]
print(render_shard(config_record(cfg), sys.argv[2], plan, overlap=False)["sha256"])
"""


def test_overlapped_steps_write_the_bytes_of_one_step_after_another(tiny_dataset, tmp_path):
    """``generate`` places the next sample and reads back, labels and encodes the last on a
    helper thread while Cycles renders; rendering every step in turn on one thread gives the
    same shard (run in a subprocess: bpy stays out of the test process)."""
    (tmp_path / "shards").mkdir()
    result = subprocess.run([sys.executable, "-c", ONE_STEP_AFTER_ANOTHER, json.dumps(TINY), str(tmp_path)],
                            capture_output=True, text=True, check=True)
    assert result.stdout.split()[-1] == load_manifest(tiny_dataset)["shards"][0]["sha256"]


A_STEP_FAILS = """
import sys
from concurrent.futures import ThreadPoolExecutor
from bedlamcc.render import shard_job
from bedlamcc.shards import ShardPlan
step, bad, rendered = sys.argv[1], int(sys.argv[2]), []

def place(cfg, spec, state):
    if step == "place" and spec == bad:
        raise RuntimeError("no camera clears the body")
    return "mesh", "pose"

def finish(cfg, spec, state, mesh, pose, file):
    if step == "finish" and spec == bad:
        raise ValueError("cannot encode")
    return str(spec), {}, "train", 0.0

shard_job.place_sample, shard_job.finish_sample = place, finish
shard_job.render_placed = lambda spec, *args: rendered.append(spec)
shard_job.render_order = lambda cfg, specs: sorted(specs)
try:
    with ThreadPoolExecutor(1) as helper:
        shard_job.render_in_turn(None, ShardPlan(0, 0, 6), {i: i for i in range(6)}, None, helper)
except Exception as error:
    print(f"{type(error).__name__}: {error} | rendered {len(rendered)}")
"""


@pytest.mark.parametrize("step, expected", [
    ("place", "RuntimeError: shard-000000, sample 2: no camera clears the body | rendered 2"),
    ("finish", "RuntimeError: shard-000000, sample 2: cannot encode | rendered 4")])
def test_a_failing_step_on_the_helper_names_its_sample_and_stops_the_shard(step, expected):
    """An error of the helper thread (placing the next sample, finishing the last) reaches the
    shard named by its sample, as the step's own error would, one sample after it happened
    rather than at the shard's end (Cycles and the steps are stand-ins here; a subprocess keeps
    bpy out of the test process)."""
    result = subprocess.run([sys.executable, "-c", A_STEP_FAILS, step, "2"], capture_output=True, text=True,
                            check=True)
    assert result.stdout.strip().splitlines()[-1] == expected


def test_sigkill_then_rerun_gives_every_sample_once(tmp_path):
    out = tmp_path / "killed"
    command = [sys.executable, "-m", "bedlamcc.cli", "generate", "--config", "quickstart", "--out",
               str(out), "--quiet"] + [a for o in TINY for a in ("--set", o)]
    process = subprocess.Popen(command, start_new_session=True, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
    deadline = time.time() + 300
    while time.time() < deadline and not list((out / "shards").glob("shard-000000.json")):
        time.sleep(0.2)
    os.killpg(process.pid, signal.SIGKILL)  # the CLI and its render workers
    process.wait()
    assert not (out / "manifest.json").exists()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
    keys = [s["key"] for s in iter_samples(out)]
    assert keys == [f"{i:09d}" for i in range(6)]
    assert verify_dataset(out, mask_every=0, show_progress=False).ok


def test_resume_with_another_config_refuses(tiny_dataset, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(tiny_dataset, copy)
    result = subprocess.run([sys.executable, "-m", "bedlamcc.cli", "generate", "--config", "quickstart",
                             "--out", str(copy)] + [a for o in TINY + ["render.samples=8"] for a in ("--set", o)],
                            capture_output=True, text=True)
    assert result.returncode == 2
    assert "render.samples: 4 -> 8" in result.stderr


def test_skin_textures_from_texture_dir(tmp_path):
    from PIL import Image

    textures = tmp_path / "textures"
    textures.mkdir()
    Image.new("RGB", (64, 64), (0, 255, 0)).save(textures / "green.png")
    cfg = load_config("quickstart", TINY + ["num_samples=1", "shard_size=1", "appearance.clothing_probability=0",
                                            f"appearance.texture_dir={textures}"])
    generate(cfg, tmp_path / "d", show_progress=False)
    sample = next(iter_samples(tmp_path / "d"))
    assert sample["labels"].appearance["skin_texture"] == "green"
    body = sample["rgb"][sample["seg"] > 0].astype(float)
    assert body[:, 1].mean() > 2.0 * body[:, 0].mean()  # the green texture tints the skin


def test_turning_the_scene_renders_what_turning_the_hdri_does(tiny_dataset, tmp_path):
    """render.hdri_rotation: scene (the default: one importance map per HDRI) against hdri (the
    HDRI's own rotation and strength): the same labels, masks and depth, and the same image up
    to Cycles' sampling noise at 4 samples per pixel."""
    turned_hdri = tmp_path / "hdri"
    generate(load_config("quickstart", TINY + ["render.hdri_rotation=hdri"]), turned_hdri, workers=1,
             show_progress=False)
    pairs = list(zip(iter_samples(tiny_dataset), iter_samples(turned_hdri)))
    assert len(pairs) == 6
    for scene, hdri in pairs:
        a, b = scene["labels"], hdri["labels"]
        assert a.key == b.key and a.camera == b.camera and a.lighting == b.lighting and a.body == b.body
        assert np.array_equal(a.joints_2d, b.joints_2d) and a.tz == b.tz
        assert np.array_equal(scene["seg"], hdri["seg"])
        assert np.abs(scene["depth"] - hdri["depth"]).max() < 1e-4  # metres
        difference = np.abs(scene["rgb"].astype(float) - hdri["rgb"].astype(float))
        assert difference.mean() < 2.5, (a.key, a.lighting["hdri"])  # of 255: noise, not light
        assert abs(scene["rgb"].mean() - hdri["rgb"].mean()) < 1.0, (a.key, a.lighting["hdri"])
