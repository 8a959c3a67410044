"""The default F^Tz and F^pose shipped in ``blade/models/default``: small, documented, better
than the constant baselines on their recorded test split, still predicting what they recorded
on freshly rendered samples, and good enough on a real photograph (scikit-image's astronaut).

Tolerances for the re-rendered samples: renders are byte-identical on one machine, but another
CPU may change Cycles' last bits, so Tz may move by 3 % + 1 cm and MPJPE / PA-MPJPE by 3 mm."""
import json

import numpy as np
import pytest

from blade.export import read_provenance, training_datasets
from blade.models.default import DEFAULT_DIR, default_checkpoint
from tests.helpers import built_once, requires_bpy

MAX_BYTES = 5_000_000
TASKS = ("tz", "pose")
JOINT_MODELS = {"lifter": "lifter", "tzjoints": "tzjoints", "keypoints": "keypoints"}
"""The shipped models of the 2D-joint path: file stem -> task."""


@pytest.mark.parametrize("task", TASKS)
def test_each_default_is_small_and_says_where_it_came_from(task):
    path = default_checkpoint(task)
    assert path.stat().st_size <= MAX_BYTES
    record = read_provenance(path)
    assert record["task"] == task and record["file_bytes"] == path.stat().st_size
    assert record["command"].startswith(f"blade train-{task}")
    datasets = training_datasets(record)
    assert datasets and all(d["name"].startswith("bedlamcc-") and d["seed"] is not None for d in datasets)
    assert record["code_version"] and record["reference"]["samples"]
    assert (DEFAULT_DIR / "PROVENANCE.md").read_text().count(f"{task}.pt") >= 1


@pytest.mark.parametrize("name", JOINT_MODELS)
def test_each_joint_model_is_small_loads_and_says_where_it_came_from(name):
    from blade.training.checkpoint import load_checkpoint

    path = DEFAULT_DIR / f"{name}.pt"
    assert path.is_file() and path.stat().st_size <= MAX_BYTES
    record = read_provenance(path)
    assert record["task"] == JOINT_MODELS[name] and load_checkpoint(path, JOINT_MODELS[name])["step"] > 0
    assert record["command"].startswith("blade train-") and record["reports"]
    assert f"`{name}.pt`" in (DEFAULT_DIR / "PROVENANCE.md").read_text()


def _test_report(task: str) -> dict:
    reports = read_provenance(default_checkpoint(task))["reports"]
    return next(r for r in reports.values() if r.get("split") == "test")


def test_the_default_tz_beats_the_constant_on_its_recorded_test_split():
    report = _test_report("tz")
    model, constant = report["model"]["all"], report["constant"]["all"]
    assert model["E_1/Tz"]["mean"] < 0.8 * constant["E_1/Tz"]["mean"]
    assert model["E_Tz"]["mean"] < constant["E_Tz"]["mean"]


def test_the_default_pose_beats_the_mean_body_on_its_recorded_test_split():
    """On MPJPE and PVE (camera axes, so the root orientation counts). Its PA-MPJPE is worse
    than the mean body's, the README's known miss: the CPU model gets orientation, not articulation."""
    report = _test_report("pose")
    model, constant = report["model"]["all"], report["constant"]["all"]
    for metric in ("MPJPE", "PVE"):
        assert model[metric]["mean"] < 0.8 * constant[metric]["mean"], metric


@pytest.fixture(scope="module")
def reference_renders(tmp_path_factory):
    """The recorded reference samples rendered again from their preset (same seed)."""
    from bedlamcc.config.dataset import load_config
    from bedlamcc.generation import generate

    records = [read_provenance(default_checkpoint(task))["reference"] for task in TASKS]
    assert records[0]["data"] == records[1]["data"]
    name = records[0]["data"]["name"].removeprefix("bedlamcc-")
    count = max(len(r["samples"]) for r in records)
    cfg = load_config(name, [f"num_samples={count}"])
    assert cfg.seed == records[0]["data"]["seed"]
    return built_once(tmp_path_factory, "reference",
                      lambda folder: generate(cfg, folder / name, workers=1, show_progress=False)) / name


@pytest.mark.render
@requires_bpy
@pytest.mark.parametrize("task", TASKS)
def test_the_defaults_still_predict_what_they_recorded(reference_renders, task):
    from blade.evaluation.reference import reference_predictions

    recorded = read_provenance(default_checkpoint(task))["reference"]["samples"]
    now = reference_predictions(default_checkpoint(task), task, reference_renders, len(recorded))
    assert [r["key"] for r in now] == [r["key"] for r in recorded]
    for old, new in zip(recorded, now):
        if task == "tz":
            assert new["tz"] == pytest.approx(old["tz"], rel=0.03, abs=0.01), old["key"]
        else:
            for metric in ("MPJPE", "PA-MPJPE"):
                assert new[metric] == pytest.approx(old[metric], abs=3.0), (old["key"], metric)


@pytest.mark.render
@requires_bpy
def test_the_astronaut_is_about_a_metre_away_through_an_ordinary_lens_and_the_mesh_lands_on_her_joints():
    """#29's photo goals with the shipped models: Tz 0.6-1.5 m, a horizontal field of view of
    30-75 degrees, no vertex behind the camera, and >= 80 % of MediaPipe's landmarks within 10 %
    of the person box of the projected mesh joints."""
    skimage_data = pytest.importorskip("skimage.data")
    pytest.importorskip("mediapipe")
    from blade import Predictor
    from blade.wild.landmarks import landmarks_to_joints
    from blade.wild.person_mask import MediaPipeSegmenter

    photo = skimage_data.astronaut()
    result = Predictor().predict(photo, name="astronaut")
    fov = np.degrees(2 * np.arctan(result.image_size[0] / (2 * result.f_px)))
    assert 0.6 <= result.tz <= 1.5 and 30 <= fov <= 75, (result.tz, fov)
    assert (result.vertices_cam[:, 2] > 0).all() and result.pose_source == "lifter on MediaPipe joints"
    person = MediaPipeSegmenter()(photo)
    uv, valid = landmarks_to_joints(person.landmarks, photo.shape[1::-1])
    rows, cols = np.flatnonzero(person.mask.any(1)), np.flatnonzero(person.mask.any(0))
    side = max(rows[-1] - rows[0] + 1, cols[-1] - cols[0] + 1)
    miss = np.linalg.norm(result.joints_2d[valid] - uv[valid], axis=1) / side
    assert valid.sum() >= 5 and (miss <= 0.10).mean() >= 0.8, miss
    assert result.mask_iou_percent >= 65, result.mask_iou_percent
    json.dumps(result.to_json())


def test_the_shipped_pose_model_takes_its_tz_from_the_shipped_tz_model(tmp_path, monkeypatch):
    """Its recorded Tz source is a path on the machine that trained it: eval-pose must not ask
    for that file on every other machine."""
    from bedlamcc.errors import ConfigError
    from blade.pose.evaluate import recorded_tz_source
    from blade.pose.task import PoseTask
    from blade.training.checkpoint import load_trained_model

    monkeypatch.chdir(tmp_path)  # wherever the user is, the training machine's runs/ is not
    _, cfg = load_trained_model(default_checkpoint("pose"), PoseTask())
    assert recorded_tz_source(default_checkpoint("pose"), cfg) == str(default_checkpoint("tz"))
    with pytest.raises(ConfigError, match="pass --tz"):
        recorded_tz_source(tmp_path / "elsewhere.pt", cfg)
