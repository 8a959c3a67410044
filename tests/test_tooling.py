"""Dataset tooling on a real generated set: verify, stats, preview, splits, scale-out."""
import io
import json
import shutil
import tarfile

import pytest

from bedlamcc.config.dataset import load_config
from bedlamcc.generation import generate, slice_of
from bedlamcc.inspect.preview import write_preview
from bedlamcc.inspect.stats import dataset_stats
from bedlamcc.inspect.verify import verify_dataset
from bedlamcc.merge import merge_datasets
from bedlamcc.shards import iter_raw_samples, iter_samples, load_manifest
from tests.helpers import TINY_RENDER, requires_bpy

pytestmark = [pytest.mark.render, requires_bpy]


@pytest.fixture
def broken(tiny_dataset, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(tiny_dataset, copy)
    return copy


def rewrite_shard(path, edit):
    """Rewrite a shard tar with ``edit(name, data) -> data | None`` (None drops the member)."""
    with tarfile.open(path) as tar:
        members = [(m.name, tar.extractfile(m).read()) for m in tar.getmembers()]
    with tarfile.open(path, "w") as tar:
        for name, data in members:
            data = edit(name, data)
            if data is not None:
                info = tarfile.TarInfo(name)
                info.size = len(data)
                tar.addfile(info, io.BytesIO(data))


def problems_of(folder) -> str:
    report = verify_dataset(folder, mask_every=0, show_progress=False)
    assert not report.ok
    return "\n".join(report.problems)


def test_verify_catches_a_truncated_tar(broken):
    path = broken / "shards" / "shard-000001.tar"
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    assert "shard-000001.tar" in problems_of(broken)


def test_verify_catches_a_missing_depth_file(broken):
    rewrite_shard(broken / "shards" / "shard-000000.tar",
                  lambda name, data: None if name == "000000001.depth.exr" else data)
    assert "000000001.depth.exr" in problems_of(broken)


def test_verify_catches_a_malformed_label(broken):
    def drop_tz(name, data):
        if name != "000000002.json":
            return data
        labels = json.loads(data)
        labels.pop("tz")
        return json.dumps(labels).encode()

    rewrite_shard(broken / "shards" / "shard-000000.tar", drop_tz)
    text = problems_of(broken)
    assert "000000002" in text and "tz" in text


def test_verify_catches_a_checksum_mismatch(broken):
    manifest = json.loads((broken / "manifest.json").read_text())
    manifest["shards"][1]["sha256"] = "0" * 64
    (broken / "manifest.json").write_text(json.dumps(manifest))
    assert "shard-000001.tar: sha256 does not match" in problems_of(broken)


def test_stats_agree_with_the_config(tiny_dataset, tmp_path):
    result = dataset_stats(tiny_dataset, tmp_path / "stats")
    tests = result.table["tests"]
    for name in ("distance", "f_mm", "focal_jitter", "azimuth"):
        assert tests[name]["agrees"], (name, tests[name])
    assert (tmp_path / "stats" / "tz_cdf.png").stat().st_size > 1000
    assert result.table["poses"]["num_poses"] == 6                 # the labels' body poses
    assert result.table["poses"]["random_pair_mm"]["median"] > 0
    assert (tmp_path / "stats" / "poses_64.png").stat().st_size > 1000


def test_stats_flag_a_different_distribution(tiny_dataset, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(tiny_dataset, copy)
    manifest = json.loads((copy / "manifest.json").read_text())
    manifest["config"]["camera"]["distance"] = {"kind": "uniform", "uniform": [6.0, 10.0]}
    (copy / "manifest.json").write_text(json.dumps(manifest))
    assert dataset_stats(copy, tmp_path / "stats").table["tests"]["distance"]["agrees"] is False


def test_preview_draws_a_grid(tiny_dataset, tmp_path):
    """Two by two tiles of 220 px (2.2 in at 100 dpi), each holding the green mesh outline."""
    import numpy as np
    from PIL import Image

    path = write_preview(tiny_dataset, tmp_path / "grid.png", split=None, count=3)
    image = np.asarray(Image.open(path).convert("RGB")).astype(int)
    assert image.shape == (440, 440, 3)
    outline = (image[..., 1] > 200) & (image[..., 0] < 60) & (image[..., 2] > 60) & (image[..., 2] < 160)
    tiles = [outline[r:r + 220, c:c + 220].sum() for r in (0, 220) for c in (0, 220)]
    assert all(count > 20 for count in tiles[:3]) and tiles[3] == 0  # the 4th tile is empty


def test_splits_are_disjoint_and_reproducible(tiny_dataset):
    from bedlamcc.sampling import rng_for, sample_split

    cfg = load_config("quickstart", TINY_RENDER)
    by_split = {}
    for sample in iter_samples(tiny_dataset):
        labels = sample["labels"]
        by_split.setdefault(labels.split, set()).add(labels.key)
        assert labels.split == sample_split(rng_for(cfg.seed, labels.index, "split"), cfg.splits)
    keys = [k for s in by_split.values() for k in s]
    assert len(keys) == len(set(keys)) == 6
    assert load_manifest(tiny_dataset)["splits"] == {k: len(v) for k, v in sorted(by_split.items())}


def labels_by_key(folder) -> dict:
    return {raw["__key__"]: raw["json"] for s in load_manifest(folder)["shards"]
            for raw in iter_raw_samples(folder / s["path"])}


def test_sliced_and_merged_equals_local(tiny_dataset, tmp_path):
    cfg = load_config("quickstart", TINY_RENDER)
    parts = []
    for index in range(2):
        part = tmp_path / f"part{index}"
        summary = generate(cfg, part, shard_range=slice_of(index, 2, 2), show_progress=False)
        assert summary.manifest is None
        parts.append(part)
    merged = tmp_path / "merged"
    shutil.copytree(parts[0], merged)
    merge_datasets(merged, [parts[1]])
    assert labels_by_key(merged) == labels_by_key(tiny_dataset)
    assert verify_dataset(merged, mask_every=0, show_progress=False).ok


@pytest.mark.xdist_group("ray")  # one Ray test at a time (make test's -n workers)
def test_ray_generation_equals_local(tiny_dataset, tmp_path):
    pytest.importorskip("ray")
    out = tmp_path / "ray"
    generate(load_config("quickstart", TINY_RENDER), out, executor="ray", show_progress=False)
    assert labels_by_key(out) == labels_by_key(tiny_dataset)
    shas = lambda folder: [s["sha256"] for s in load_manifest(folder)["shards"]]  # noqa: E731
    assert shas(out) == shas(tiny_dataset)
