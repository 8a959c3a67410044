"""Training on several dataset folders: their samples are pooled, a dataset given twice and
datasets of different body models are refused in one line."""
from __future__ import annotations

import pytest

from bedlamcc.config.body import BodyConfig
from bedlamcc.errors import DatasetError
from blade.cli import main as blade_main
from blade.data.sources import ShardSource
from blade.pose.train import body_model_key, dataset_body_model
from tests.helpers import write_fake_dataset


def _keys(source: ShardSource, split: str) -> list[str]:
    return [record["__key__"] for unit in source.units(split) for record in source.records(unit)
            if source.split_of(record) == split]


def test_several_folders_pool_their_samples_split_by_split(tmp_path):
    first = write_fake_dataset(tmp_path / "a", config={"name": "a", "seed": 1})
    second = write_fake_dataset(tmp_path / "b", splits=("train",), shards=3, config={"name": "a", "seed": 2})
    one, other, both = ShardSource(first), ShardSource(second), ShardSource([first, second])
    assert both.units("train") == one.units("train") + other.units("train")
    assert both.count("train") == one.count("train") + other.count("train") == 4 + 9
    assert both.count("test") == one.count("test") == 2
    assert _keys(both, "train") == _keys(one, "train") + _keys(other, "train")
    assert len(_keys(both, "train")) == 13


def test_a_dataset_given_twice_is_refused_naming_both_folders(tmp_path, capsys):
    first = write_fake_dataset(tmp_path / "a", config={"name": "a", "seed": 1})
    copy = write_fake_dataset(tmp_path / "copy", config={"name": "a", "seed": 1})
    with pytest.raises(DatasetError, match="the same dataset as"):
        ShardSource([first, copy])
    code = blade_main(["train-keypoints", "--config", "keypoints-tiny", "--data", str(first), str(first),
                       "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "give each dataset once" in err
    assert not (tmp_path / "run" / "checkpoints").exists() or not any((tmp_path / "run" / "checkpoints").iterdir())


def test_pose_training_on_datasets_of_two_body_models_is_refused(tmp_path, smplx_model_file):
    anny = write_fake_dataset(tmp_path / "anny", config={"name": "a", "seed": 1, "body": {"model": "anny"}})
    smplx = write_fake_dataset(tmp_path / "smplx", config={"name": "s", "seed": 1, "body": {
        "model": "smplx", "smplx": {"model_path": str(smplx_model_file)}}})
    with pytest.raises(DatasetError, match="another body model"):
        dataset_body_model([anny, smplx])


def test_datasets_of_one_body_model_drawn_otherwise_are_one_model():
    other_draws = BodyConfig(pose={"mix": {"archetype": 1.0}, "noise_deg": 4.0}, anny={"age": (0.8, 0.85)})
    assert body_model_key(other_draws) == body_model_key(BodyConfig())
    assert body_model_key(BodyConfig(model="smplx", smplx={"gender": "female"})) != \
        body_model_key(BodyConfig(model="smplx", smplx={"gender": "male"}))


def test_a_model_trained_on_two_folders_records_both(tmp_path):
    from blade.export import training_datasets, training_provenance

    first = write_fake_dataset(tmp_path / "a", config={"name": "bedlamcc-a", "seed": 1})
    second = write_fake_dataset(tmp_path / "b", config={"name": "bedlamcc-b", "seed": 5})
    both = training_provenance([str(first), str(second)], [], "blade train-keypoints")
    assert [(d["name"], d["seed"]) for d in training_datasets(both)] == [("bedlamcc-a", 1), ("bedlamcc-b", 5)]
    one = training_provenance(str(first), [], None)
    assert one["training_data"]["name"] == "bedlamcc-a" and len(training_datasets(one)) == 1
    assert training_datasets(training_provenance(None, [], None)) == []
