"""Fisheye lenses (bedlamcc.lens, ``camera.lens``): projections against an independent formula,
Blender's renders against the label mesh projected with the stored lens, depth along the ray,
shards byte-identical across workers, threads and slices (and Ray), the pinhole's samples
unchanged, blade's refusal, and the egocentric preset."""
from __future__ import annotations

import hashlib
import json
import subprocess
import sys

import numpy as np
import pytest

from bedlamcc.config.dataset import load_config
from bedlamcc.errors import ConfigError, DatasetError
from bedlamcc.lens import FISHEYE_MODELS, Lens, distort, polynomial_radius, project, undistort
from tests.helpers import built_once, requires_bpy

SIZE = (96, 80)  # not square: the equidistant model scales x by W and y by H
K = np.array([[50.0, 0, (SIZE[0] - 1) / 2], [0, 50.0, (SIZE[1] - 1) / 2], [0, 0, 1]])
LENSES = {"fisheye_equidistant": Lens("fisheye_equidistant", fov_deg=190.0),
          "fisheye_equisolid": Lens("fisheye_equisolid", fov_deg=180.0, f_mm=8.0),
          "fisheye_polynomial": Lens("fisheye_polynomial", fov_deg=180.0,
                                     polynomial=(0.0, -0.09, 0.0, -2e-4, 0.0)),
          "brown_conrady": Lens("brown_conrady", distortion=(-0.25, 0.05, 0.002, -0.001, 0.0))}
RENDERED = ("brown_conrady", *FISHEYE_MODELS)


def independent(points, lens):
    """Pixels from unit rays: the image-plane direction d_xy / |d_xy| scaled by r(theta), theta
    from the ray's z component (a different path from bedlamcc.lens's atan2 of x, y)."""
    if lens.model == "brown_conrady":  # radius scaled along the ray's direction, plus the tangential shift
        k1, k2, p1, p2, k3 = lens.distortion
        x, y = points[:, 0] / points[:, 2], points[:, 1] / points[:, 2]
        r = np.hypot(x, y)
        scale = 1 + k1 * r**2 + k2 * r**4 + k3 * r**6
        shift = np.stack([2 * p1 * x * y + p2 * (r**2 + 2 * x**2), p1 * (r**2 + 2 * y**2) + 2 * p2 * x * y], 1)
        return K[:2, 2] + K[0, 0] * (np.stack([x, y], 1) * scale[:, None] + shift)
    d = points / np.linalg.norm(points, axis=1, keepdims=True)
    theta = np.arccos(np.clip(d[:, 2], -1, 1))
    planar = d[:, :2] / np.linalg.norm(d[:, :2], axis=1, keepdims=True)
    width, height = SIZE
    if lens.model == "fisheye_equidistant":
        scale = np.stack([width * theta, height * theta], 1) / np.radians(lens.fov_deg)
    elif lens.model == "fisheye_equisolid":
        scale = (2 * lens.f_mm * np.sin(theta / 2) * max(SIZE) / lens.sensor_mm)[:, None]
    else:  # bisection on the polynomial, not Newton
        k = lens.polynomial
        low, high = np.zeros_like(theta), np.full_like(theta, 100.0)
        for _ in range(200):
            mid = (low + high) / 2
            value = -(k[0] + k[1] * mid + k[2] * mid**2 + k[3] * mid**3 + k[4] * mid**4)
            low, high = np.where(value < theta, mid, low), np.where(value < theta, high, mid)
        scale = ((low + high) / 2 * max(SIZE) / lens.sensor_mm)[:, None]
    return K[:2, 2] + planar * scale


@pytest.mark.parametrize("model", RENDERED)
def test_the_projection_agrees_with_an_independent_formula(model):
    rng = np.random.default_rng(0)
    points = rng.normal(size=(500, 3)) * [1.0, 1.0, 0.6] + [0.0, 0.0, 0.3]
    lens = LENSES[model]
    uv, valid = project(points, lens, K, SIZE)
    theta = np.degrees(np.arctan2(np.hypot(points[:, 0], points[:, 1]), points[:, 2]))
    assert np.array_equal(valid, theta <= lens.fov_deg / 2 if lens.is_fisheye else points[:, 2] > 1e-3)
    assert valid.sum() > 100 and (~valid).sum() > 20
    if not lens.is_fisheye:  # the distortion polynomial is meant for rays within its image
        valid &= np.hypot(points[:, 0], points[:, 1]) < 1.5 * points[:, 2]
    np.testing.assert_allclose(uv[valid], independent(points[valid], lens), rtol=0, atol=1e-6 * max(SIZE))
    # the optical axis lands on the principal point; 90 degrees off it at the same radius all round
    centre = project(np.array([[0.0, 0.0, 1.0]]), lens, K, SIZE)[0]
    np.testing.assert_allclose(centre[0], K[:2, 2], atol=1e-12)


def test_the_polynomial_is_inverted_exactly():
    k = LENSES["fisheye_polynomial"].polynomial
    theta = np.linspace(0, np.pi / 2, 50)
    r = polynomial_radius(theta, k)
    np.testing.assert_allclose(-(k[0] + k[1] * r + k[2] * r**2 + k[3] * r**3 + k[4] * r**4), theta, atol=1e-12)


def test_undistortion_inverts_the_distortion_and_the_render_grows_for_a_barrel():
    from bedlamcc.render.distortion import overscan

    coefficients = LENSES["brown_conrady"].distortion
    xd, yd = np.meshgrid(np.linspace(-0.9, 0.9, 21), np.linspace(-0.8, 0.8, 17))
    x, y = undistort(xd, yd, coefficients)
    back = distort(x, y, coefficients)
    np.testing.assert_allclose(np.stack(back), np.stack([xd, yd]), atol=1e-10)
    plan = overscan(K, SIZE, coefficients)
    assert plan.width > SIZE[0] and plan.height > SIZE[1] and plan.rows.shape == SIZE[::-1]
    # the principal point reads the render's centre; every output pixel reads inside the render
    assert plan.cols[0].min() >= 0 and plan.cols.max() <= plan.width - 1
    short = K.copy()
    short[0, 0] = short[1, 1] = 10.0  # a 157-degree lens with a strong barrel: no ray for the corners
    with pytest.raises(ConfigError, match="folds the image over"):
        overscan(short, SIZE, (-1.0, 0.0, 0.0, 0.0, 0.0))
    with pytest.raises(ConfigError, match="camera.lens.distortion .* folds the image over"):
        load_config("quickstart", ["camera.lens.model=brown_conrady", "camera.lens.distortion=[-0.5, 0, 0, 0, 0]"])


def test_pinhole_projection_is_k():
    points = np.array([[0.1, -0.2, 1.5], [0.0, 0.0, -1.0]])
    uv, valid = project(points, Lens(), K, SIZE)
    np.testing.assert_allclose(uv[0], (K @ points[0])[:2] / points[0, 2])
    assert valid.tolist() == [True, False]


def test_a_bad_lens_is_one_line():
    with pytest.raises(ConfigError, match="polynomial k1 must be negative"):
        load_config("quickstart", ["camera.lens.model=fisheye_polynomial", "camera.lens.polynomial=[0, 0.1, 0, 0, 0]"])
    with pytest.raises(ConfigError, match="camera.lens.fov_deg"):
        load_config("quickstart", ["camera.lens.model=fisheye_equisolid", "camera.lens.fov_deg=400"])
    with pytest.raises(ConfigError, match="camera.lens.model"):
        load_config("quickstart", ["camera.lens.model=fisheye"])


RENDER = ["num_samples=4", "shard_size=2", "render.resolution=[96, 80]", "render.samples=1",
          "camera.distance.far=[1.2, 3.0]"]


def lens_overrides(model: str) -> list[str]:
    lens = LENSES[model]
    return [f"camera.lens.model={model}", f"camera.lens.fov_deg={lens.fov_deg}", f"camera.lens.f_mm={lens.f_mm}",
            f"camera.lens.polynomial={list(lens.polynomial)}", f"camera.lens.distortion={list(lens.distortion)}"]


@pytest.fixture(scope="module")
def fisheye_datasets(tmp_path_factory):
    """One small dataset per lens model but the pinhole, both shards in one worker process
    (which carries its scene from the first shard into the second), once a session."""
    def render(root):
        from bedlamcc.generation import generate

        for model in RENDERED:
            generate(load_config("quickstart", RENDER + lens_overrides(model)), root / model,
                     show_progress=False)

    return built_once(tmp_path_factory, "fisheye", render)


def shard_hashes(folder) -> list[str]:
    return [hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted((folder / "shards").glob("*.tar"))]


@requires_bpy
@pytest.mark.render
@pytest.mark.parametrize("model", RENDERED)
def test_blender_renders_what_the_lens_projects(fisheye_datasets, model):
    from bedlamcc.inspect.verify import verify_dataset
    from bedlamcc.raster import rasterize_faces
    from bedlamcc.shards import iter_samples, load_topology

    folder = fisheye_datasets / model
    report = verify_dataset(folder, mask_every=1, min_iou=0.97, show_progress=False)
    assert report.ok, report.text()
    from bedlamcc.inspect.preview import write_preview

    assert write_preview(folder, folder / "preview.png", count=4).stat().st_size > 1000
    faces = load_topology(folder)["faces"]
    for sample in iter_samples(folder):
        labels = sample["labels"]
        assert labels.lens == LENSES[model]
        np.testing.assert_allclose(labels.joints_2d, labels.project(labels.joints_cam)[0], rtol=1e-6, atol=1e-4)  # float32
        # depth: the distance along the ray under a fisheye, planar under a distorted pinhole
        vertices = labels.vertices_cam().astype(np.float64)
        face_id, bary = rasterize_faces(vertices, faces, labels.K, *SIZE[::-1], labels.lens)
        both = (face_id >= 0) & (sample["seg"] > 0)
        corners = vertices[faces[face_id[both]]]
        depth = np.linalg.norm(corners, axis=-1) if labels.lens.is_fisheye else corners[..., 2]
        distance = (bary[both] * depth).sum(axis=1)
        assert np.median(np.abs(distance - sample["depth"][both])) < 0.005


SAME_PATH_AS_EQUISOLID = pytest.mark.slow  # a Cycles panorama type apart, the equisolid's code path


@requires_bpy
@pytest.mark.render
@pytest.mark.parametrize("model", [pytest.param(m, marks=SAME_PATH_AS_EQUISOLID)
                                   if m in ("fisheye_equidistant", "fisheye_polynomial") else m for m in RENDERED])
def test_shards_are_byte_identical_across_threads_and_slices(fisheye_datasets, tmp_path, model):
    """The fixture renders both shards in one process with all of Cycles' threads; here each
    shard in a process of its own (two slices) on one Cycles thread, merged."""
    import shutil

    from bedlamcc.generation import generate, slice_of
    from bedlamcc.merge import merge_datasets

    cfg = load_config("quickstart", RENDER + lens_overrides(model) + ["render.threads=1"])
    for index in range(2):
        generate(cfg, tmp_path / f"part{index}", shard_range=slice_of(index, 2, 2), show_progress=False)
    shutil.copytree(tmp_path / "part0", tmp_path / "merged")
    merge_datasets(tmp_path / "merged", [tmp_path / "part1"])
    assert shard_hashes(tmp_path / "merged") == shard_hashes(fisheye_datasets / model)


@requires_bpy
@pytest.mark.render
@pytest.mark.slow  # Ray's start-up; tests/test_tooling.py runs Ray on every make test
@pytest.mark.xdist_group("ray")  # one Ray test at a time (make test's -n workers)
def test_a_fisheye_dataset_renders_the_same_on_ray(fisheye_datasets, tmp_path):
    """Ray runs the same shard task as the local pool (tests/test_tooling.py shows it for the
    pinhole); one lens model here, the lens being a property of the sample, not the executor."""
    pytest.importorskip("ray")
    from bedlamcc.generation import generate

    model = "fisheye_equisolid"
    generate(load_config("quickstart", RENDER + lens_overrides(model)), tmp_path / "ray", executor="ray",
             show_progress=False)
    assert shard_hashes(tmp_path / "ray") == shard_hashes(fisheye_datasets / model)


@requires_bpy
@pytest.mark.render
def test_pinhole_samples_carry_no_lens_and_blade_refuses_a_fisheye_dataset(tiny_dataset, fisheye_datasets):
    from bedlamcc.shards import iter_raw_samples, shard_paths
    from blade.data.sources import ShardSource

    raw = next(iter_raw_samples(shard_paths(tiny_dataset, "train")[0]))
    assert "lens" not in json.loads(raw["json"])["camera"]  # stored exactly as before lenses
    folder = fisheye_datasets / "fisheye_polynomial"
    with pytest.raises(DatasetError, match="camera.lens.model fisheye_polynomial"):
        ShardSource(folder)
    done = subprocess.run([sys.executable, "-m", "blade.cli", "solve-camera", "--data", str(folder), "--tz", "gt",
                           "--out", str(folder / "cameras")], capture_output=True, text=True)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and "pinhole cameras only" in done.stderr


@requires_bpy
@pytest.mark.render
def test_the_egocentric_preset_looks_down_at_its_wearer(tmp_path):
    from bedlamcc.generation import generate
    from bedlamcc.inspect.verify import verify_dataset
    from bedlamcc.shards import iter_samples
    from bedlamcc.skeleton import JOINT_NAMES

    out = tmp_path / "ego"
    generate(load_config("egocentric", ["num_samples=4", "shard_size=4", "render.resolution=[96, 96]",
                                        "render.samples=2"]), out, show_progress=False)
    report = verify_dataset(out, mask_every=1, min_iou=0.97, show_progress=False)
    assert report.ok, report.text()
    index = {name: JOINT_NAMES.index(name) for name in ("head", "pelvis", "left_shoulder", "left_ankle")}
    for sample in iter_samples(out):
        labels = sample["labels"]
        assert labels.lens.model == "fisheye_equisolid" and labels.lens.fov_deg == 190.0
        head = labels.joints_world[index["head"]]
        assert np.linalg.norm(np.asarray(labels.camera.location) - head) < 0.5  # worn, not held
        assert labels.joints_in_image[index["pelvis"]]  # it looks at the pelvis ...
        uv = labels.joints_2d
        assert uv[index["left_ankle"], 1] > uv[index["left_shoulder"], 1]  # ... shoulders above the feet
        assert (sample["seg"] > 0).mean() > 0.1  # the wearer fills a good part of the circle
