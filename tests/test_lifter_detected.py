"""Training the drawn-example networks beside detected renders (``data.detected``): a detected
example's input is the detector's own joints, uncorrupted, its targets the labels'; the set is
built once and kept; the pooled source serves each part its share; bad settings are one line."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from bedlamcc.config.body import BodyConfig
from bedlamcc.errors import ConfigError, DatasetError
from blade.cli import main as blade_main
from blade.data.sources import ShardSource
from blade.pose.body_layer import vertex_subset
from blade.pose.lift.config import LiftDataConfig
from blade.pose.lift.data import LiftStream
from blade.pose.lift.detected import DetectedSet, DetectedSource, MixedSource, build_detected_set
from blade.pose.lift.draws import example_from_labels
from blade.pose.lift.joints2d import lifter_input, normalise

KEYPOINTS = Path(__file__).resolve().parents[1] / "blade" / "models" / "default" / "keypoints.pt"


@pytest.fixture(scope="module")
def detected_tiny(tiny_dataset, anny_model, tmp_path_factory):
    """The shipped heatmap network's detections on the tiny dataset's train split, and the file."""
    index = vertex_subset(len(anny_model.vertex_part), 256)
    cache = tmp_path_factory.mktemp("detected") / "detected.npz"
    return build_detected_set([tiny_dataset], "train", KEYPOINTS, anny_model, index, BodyConfig(), cache), cache, index


def test_a_detected_example_is_the_detectors_joints_uncorrupted_with_the_labels_targets(
        detected_tiny, tiny_dataset, anny_model):
    from blade.keypoints.detector import KeypointDetector
    from blade.pose.data import make_tz_input

    detected, _, index = detected_tiny
    source = ShardSource(tiny_dataset)
    samples = {s["key"]: s for s in (source.decode(r) for u in source.units("train") for r in source.records(u))
               if s["labels"].split == "train"}
    assert sorted(detected.keys.tolist()) == sorted(samples)
    heavy = {"jitter": 0.5, "drop": 1.0, "limb_drop": 1.0, "outlier": 1.0, "outlier_size": 2.0, "swap": 1.0}
    stream = LiftStream(DetectedSource(detected), "train", LiftDataConfig(noise=heavy, batch_size=1),
                        dataset=None, pool=None, body_model=anny_model, vertex_index=index,
                        tz_input=make_tz_input("gt"), train=True, detected=detected)
    detector = KeypointDetector(KEYPOINTS)
    for entry, key in enumerate(detected.keys):
        sample = samples[str(key)]
        example = stream.example(stream.source.decode(entry), torch.Generator().manual_seed(entry))
        uv, valid = detector(sample)
        wanted = lifter_input(uv, valid)
        assert torch.allclose(example["joints_2d"], wanted["joints_2d"], atol=1e-4)  # no corruption
        assert torch.equal(example["visibility"], wanted["visibility"])
        labels = example_from_labels(sample["labels"], anny_model, index)
        clean = normalise(labels["uv"], labels["valid"], wanted["box"].double().numpy())
        assert np.allclose(example["target_2d"].numpy(), clean, atol=1e-4)
        assert np.allclose(example["vertices"].numpy(), labels["vertices"], atol=1e-5)
        assert example["tz_input"].item() == pytest.approx(labels["tz"], rel=1e-6)


def test_the_detected_set_is_read_back_not_rebuilt_and_a_bad_file_is_one_line(
        detected_tiny, tiny_dataset, anny_model, monkeypatch, tmp_path):
    import blade.keypoints.detector as detector_module

    detected, cache, index = detected_tiny
    monkeypatch.setattr(detector_module, "KeypointDetector", lambda *a, **k: pytest.fail("rebuilt"))
    again = build_detected_set([tiny_dataset], "train", KEYPOINTS, anny_model, index, BodyConfig(), cache)
    assert np.array_equal(again.detected_uv, detected.detected_uv) and np.array_equal(again.keys, detected.keys)
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(ConfigError, match="not a detected set"):
        build_detected_set([tiny_dataset], "train", KEYPOINTS, anny_model, index, BodyConfig(), bad)
    assert bad.read_bytes() == b"not a zip"


def test_renders_of_another_body_model_are_refused(tiny_dataset, anny_model, smplx_model_file):
    smplx = BodyConfig(model="smplx", smplx={"model_path": smplx_model_file})
    with pytest.raises(DatasetError, match="same body model"):
        build_detected_set([tiny_dataset], "train", KEYPOINTS, anny_model, np.arange(4), smplx)


def _fake_set(size: int, tag: str) -> DetectedSet:
    records = {"tz": np.arange(size, dtype=np.float32) + 1.0}
    return DetectedSet(np.array([f"{tag}{i}" for i in range(size)]), np.zeros((size, 22, 2), np.float32),
                       np.ones((size, 22), bool), records)


def test_the_mixed_source_serves_each_part_its_repeats():
    big, small = DetectedSource(_fake_set(70, "big")), DetectedSource(_fake_set(3, "small"))
    mixed = MixedSource([(big, 1), (small, 3)])
    assert mixed.count("train") == 70 + 3 * 3 and mixed.count("test") == 0
    keys = [mixed.decode(r)["key"] for u in mixed.units("train") for r in mixed.records(u)]
    assert len(keys) == 79 and keys.count("small2") == 3 and keys.count("big69") == 1
    assert mixed.tz_of((1, 2)) == 3.0 and mixed.split_of((0, 5)) == "train"


def test_training_beside_detected_renders_runs_and_bad_settings_are_one_line(tiny_dataset, tmp_path, capsys):
    run = tmp_path / "lifter"
    detected = f"data.detected={{data: [{tiny_dataset}], keypoints: {KEYPOINTS}, repeat: 2}}"
    assert blade_main(["train-lifter", "--config", "lifter-tiny", "--set", "steps=2", "--set", detected,
                       "--out", str(run)]) == 0
    assert (run / "detected.npz").is_file() and (run / "checkpoints" / "step_00000002.pt").is_file()
    capsys.readouterr()
    for setting, named in ((f"data.detected={{data: [{tiny_dataset}], keypoints: {tmp_path}/none.pt}}",
                            "data.detected.keypoints"),
                           (f"data.detected={{data: [{tmp_path}/nothing], keypoints: {KEYPOINTS}}}", "nothing"),
                           (f"data.detected={{data: [{tiny_dataset}]}}", "keypoints"),
                           (f"data.detected={{data: [{tiny_dataset}], keypoints: {KEYPOINTS}, repeat: 0}}", "repeat")):
        code = blade_main(["train-tz-joints", "--config", "tzjoints-tiny", "--set", "steps=2", "--set", setting,
                           "--out", str(tmp_path / "tzj")])
        err = capsys.readouterr().err.strip()
        assert code == 2 and len(err.splitlines()) == 1 and named in err, err


def test_detected_noise_cuts_detected_bodies_as_portraits_are(detected_tiny, anny_model):
    from blade.pose.data import make_tz_input

    detected, _, index = detected_tiny
    cut = {"data": ["unused"], "keypoints": "unused.pt",
           "noise": {"jitter": 0, "drop": 0, "limb_drop": 0, "outlier": 0, "frame": 1.0}}
    stream = LiftStream(DetectedSource(detected), "train", LiftDataConfig(detected=cut, batch_size=1),
                        dataset=None, pool=None, body_model=anny_model, vertex_index=index,
                        tz_input=make_tz_input("gt"), train=True, detected=detected)
    for entry in range(len(detected)):
        example = stream.example(stream.source.decode(entry), torch.Generator().manual_seed(entry))
        assert example["visibility"].sum() < detected.detected_valid[entry].sum()  # cut below a line
