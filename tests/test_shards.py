"""Shards: webdataset compatibility, atomic writes, resume after a kill, safe reading."""
import io
import json
import os
import signal
import subprocess
import sys
import tarfile
import textwrap
from pathlib import Path

import numpy as np
import pytest
import webdataset as wds

from bedlamcc.labels import LabelError, SampleLabels
from bedlamcc.shards import (
    ShardError,
    ShardWriter,
    complete_record,
    decode_sample,
    iter_raw_samples,
    iter_samples,
    plan_shards,
    write_manifest,
)
from tests.helpers import fake_images, fake_labels, fake_sample_files


def write_shard(path: Path, indices, split="train") -> dict:
    writer = ShardWriter(path)
    for index in indices:
        writer.write(f"{index:09d}", fake_sample_files(index, split), split)
    return writer.close(indices[0])


def test_labels_round_trip_is_exact():
    labels = fake_labels(3)
    again = SampleLabels.from_files(*labels.to_files())
    assert again.to_json_dict() == labels.to_json_dict()
    for name in ("vertices_world", "joints_world", "joints_cam", "joints_2d",
                 "joints_in_front", "joints_in_image", "joints_visible"):
        np.testing.assert_array_equal(getattr(again, name), getattr(labels, name))
    assert again.joints_visible.dtype == bool


def test_schema_1_0_labels_are_still_read():
    labels = fake_labels(3)
    labels.joints_cam[5, 2] = -0.4  # behind the camera
    labels.joints_2d[6] = [1000.0, 5.0]  # outside the 32 x 24 image
    labels.joints_cam[6, 2] = 2.0
    json_bytes, _ = labels.to_files()
    data = json.loads(json_bytes)
    data["schema_version"] = "1.0"
    buffer = io.BytesIO()
    np.savez(buffer, **{n: getattr(labels, n) for n in ("vertices_world", "joints_world",
                                                         "joints_cam", "joints_2d")})
    old = SampleLabels.from_files(json.dumps(data).encode(), buffer.getvalue())
    assert old.joints_visible is None
    assert not old.joints_in_front[5] and not old.joints_in_image[5]
    assert old.joints_in_front[6] and not old.joints_in_image[6]
    np.testing.assert_array_equal(old.joints_valid_2d, old.joints_in_image)


def test_flags_of_the_current_schema_are_required():
    labels = fake_labels(3)
    json_bytes, _ = labels.to_files()
    buffer = io.BytesIO()
    np.savez(buffer, **{n: getattr(labels, n) for n in ("vertices_world", "joints_world",
                                                         "joints_cam", "joints_2d")})
    with pytest.raises(LabelError, match="joints_in_front"):
        SampleLabels.from_files(json_bytes, buffer.getvalue())


def test_webdataset_reads_every_field(tmp_path):
    (tmp_path / "shards").mkdir()
    write_shard(tmp_path / "shards" / "shard-000000.tar", [0, 1, 2])
    dataset = wds.WebDataset(str(tmp_path / "shards" / "shard-000000.tar"), shardshuffle=False)
    samples = [decode_sample(raw) for raw in dataset]
    assert [s["key"] for s in samples] == ["000000000", "000000001", "000000002"]
    for index, sample in enumerate(samples):
        rgb, depth, seg = fake_images(index)
        np.testing.assert_array_equal(sample["rgb"], rgb)
        np.testing.assert_array_equal(sample["depth"], depth)
        assert sample["depth"].dtype == np.float32
        np.testing.assert_array_equal(sample["seg"], seg)
        assert sample["labels"].to_json_dict() == fake_labels(index).to_json_dict()


def test_same_samples_give_identical_shard_bytes(tmp_path):
    a = write_shard(tmp_path / "a.tar", [0, 1])
    b = write_shard(tmp_path / "b.tar", [0, 1])
    assert a["sha256"] == b["sha256"]


def test_writer_abort_leaves_no_shard(tmp_path):
    writer = ShardWriter(tmp_path / "s.tar")
    writer.write("000000000", fake_sample_files(0), "train")
    writer.abort()
    assert list(tmp_path.iterdir()) == []


def test_corrupted_shard_is_not_complete(tmp_path):
    path = tmp_path / "s.tar"
    write_shard(path, [0, 1])
    assert complete_record(path) is not None
    data = bytearray(path.read_bytes())
    data[700] ^= 0xFF
    path.write_bytes(bytes(data))
    assert complete_record(path) is None


KILLABLE_WRITER = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    from bedlamcc.shards import ShardWriter, complete_record, plan_shards
    from tests.helpers import fake_sample_files
    out = Path(sys.argv[1]); slow = sys.argv[2] == "slow"
    for plan in plan_shards(10, 4):
        path = out / f"{plan.name}.tar"
        if complete_record(path) is not None:
            continue
        writer = ShardWriter(path)
        for index in range(plan.first, plan.first + plan.count):
            writer.write(f"{index:09d}", fake_sample_files(index), "train")
            print(index, flush=True)
            if slow and index == 5:
                time.sleep(60)
        writer.close(plan.first)
""")


def test_kill_mid_shard_then_rerun_loses_and_duplicates_nothing(tmp_path):
    script = tmp_path / "writer.py"
    script.write_text(KILLABLE_WRITER)
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parent.parent)}
    process = subprocess.Popen([sys.executable, str(script), str(tmp_path), "slow"],
                               stdout=subprocess.PIPE, text=True, env=env)
    for line in process.stdout:
        if line.strip() == "5":
            break
    process.send_signal(signal.SIGKILL)
    process.wait()
    assert complete_record(tmp_path / "shard-000001.tar") is None  # killed mid-shard
    subprocess.run([sys.executable, str(script), str(tmp_path), "fast"], check=True,
                   env=env, stdout=subprocess.DEVNULL)
    keys = []
    for plan in plan_shards(10, 4):
        keys += [raw["__key__"] for raw in iter_raw_samples(tmp_path / f"{plan.name}.tar")]
    assert keys == [f"{i:09d}" for i in range(10)]


def test_iter_samples_filters_by_split(tmp_path):
    (tmp_path / "shards").mkdir()
    records = [write_shard(tmp_path / "shards" / "shard-000000.tar", [0, 1], "train")]
    writer = ShardWriter(tmp_path / "shards" / "shard-000001.tar")
    writer.write("000000002", fake_sample_files(2, "test"), "test")
    writer.write("000000003", fake_sample_files(3, "train"), "train")
    records.append(writer.close(2))
    manifest = write_manifest(tmp_path, {"name": "t", "seed": 0}, records, "0")
    assert manifest["splits"] == {"test": 1, "train": 3}
    assert [s["key"] for s in iter_samples(tmp_path, "test")] == ["000000002"]
    assert len(list(iter_samples(tmp_path, "train"))) == 3


def test_plan_is_a_fixed_partition():
    plans = plan_shards(10, 4)
    assert [(p.first, p.count) for p in plans] == [(0, 4), (4, 4), (8, 2)]


def _tar_with(path: Path, members: dict[str, bytes]) -> None:
    with tarfile.open(path, "w") as tar:
        for name, data in members.items():
            info = tarfile.TarInfo(name)
            info.size = len(data)
            tar.addfile(info, io.BytesIO(data))


def test_member_outside_its_folder_is_refused(tmp_path):
    _tar_with(tmp_path / "evil.tar", {"../../etc/000000000.json": b"{}"})
    with pytest.raises(ShardError, match="not a flat sample file"):
        list(iter_raw_samples(tmp_path / "evil.tar"))


def test_missing_depth_is_named(tmp_path):
    files = fake_sample_files(0)
    del files["depth.exr"]
    with pytest.raises(ShardError, match=r"000000000\.depth\.exr"):
        decode_sample({"__key__": "000000000", **files})


def test_malformed_label_is_named():
    files = fake_sample_files(0)
    data = json.loads(files["json"])
    del data["tz"]
    files["json"] = json.dumps(data).encode()
    with pytest.raises(ShardError, match="tz"):
        decode_sample({"__key__": "000000000", **files})


def test_npz_with_pickle_is_refused():
    labels = fake_labels(0)
    json_bytes, _ = labels.to_files()
    buffer = io.BytesIO()
    np.savez(buffer, vertices_world=np.array([object()], dtype=object))
    with pytest.raises(LabelError, match="unreadable"):
        SampleLabels.from_files(json_bytes, buffer.getvalue())


def test_truncated_tar_is_reported(tmp_path):
    path = tmp_path / "s.tar"
    write_shard(path, [0, 1])
    path.write_bytes(path.read_bytes()[:1500])
    with pytest.raises(ShardError, match="s.tar"):
        [decode_sample(raw) for raw in iter_raw_samples(path)]
