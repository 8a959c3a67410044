"""``blade predict`` on a real photograph (scikit-image's astronaut) and on bad input, with tiny
trained networks: the plumbing, the person mask, the files, results in original pixels."""
import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from blade.cli import main as blade_main
from tests.helpers import requires_bpy

pytestmark = [pytest.mark.render, requires_bpy]
skimage_data = pytest.importorskip("skimage.data")
pytest.importorskip("mediapipe")


@pytest.fixture(scope="module")
def photos(tmp_path_factory):
    """The astronaut as a JPEG with an EXIF rotation, a large PNG copy, and a non-image."""
    folder = tmp_path_factory.mktemp("photos")
    astronaut = Image.fromarray(skimage_data.astronaut())
    exif = Image.Exif()
    exif[0x0112] = 6  # displayed rotated by 90 degrees clockwise
    astronaut.rotate(90, expand=True).save(folder / "astronaut_rotated.jpg", exif=exif, quality=95)
    astronaut.resize((1200, 1200)).save(folder / "astronaut_large.png")
    (folder / "notes.png").write_text("not an image")
    return folder


def run_predict(capsys, *argv):
    code = blade_main(["predict", *map(str, argv)])
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    return code, captured


def test_the_astronaut_gets_a_mask_a_camera_and_every_file(capsys, photos, tiny_models, tmp_path):
    out = tmp_path / "out"
    code, captured = run_predict(capsys, photos / "astronaut_large.png", "--tz", tiny_models["tz"],
                                 "--pose", tiny_models["pose"], "--out", out)
    assert code == 0, captured.err
    result = json.loads((out / "astronaut_large.json").read_text())
    assert result["image_size"] == [1200, 1200]
    K, T = np.array(result["K"]), np.array(result["T"])
    assert K[0, 2] == pytest.approx(599.5, abs=1.5) and K[0, 0] > 0 and T[2] > 0
    joints = np.array(result["joints_cam"])
    uv = joints @ K.T
    np.testing.assert_allclose(uv[:, :2] / uv[:, 2:], result["joints_2d"], atol=1e-6)
    assert result["mask_iou_percent"] > 20  # the solver places even an untrained mesh on the mask
    for name in ("astronaut_large.ply", "astronaut_large_overlay.png", "contact_sheet.png", "summary.json"):
        assert (out / name).stat().st_size > 100, name


def test_the_json_follows_the_shipped_schema(capsys, photos, tiny_models, tmp_path):
    """A real NAME.json (lifter path and image-network path) against blade/wild/prediction.schema.json."""
    jsonschema = pytest.importorskip("jsonschema")
    from blade.wild.predictor import SCHEMA_FILE, SCHEMA_VERSION

    schema = json.loads(SCHEMA_FILE.read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    for option in ("default", "none"):
        out = tmp_path / option
        code, _ = run_predict(capsys, photos / "astronaut_large.png", "--tz", tiny_models["tz"], "--pose",
                              tiny_models["pose"], "--lifter", option, "--out", out)
        record = json.loads((out / "astronaut_large.json").read_text())
        jsonschema.validate(record, schema)
        assert record["schema_version"] == SCHEMA_VERSION == schema["properties"]["schema_version"]["const"]
    broken = dict(record, rotations=record["rotations"][:21])
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(broken, schema)


def test_exif_orientation_is_applied(capsys, photos, tiny_models, tmp_path):
    out = tmp_path / "out"
    code, _ = run_predict(capsys, photos / "astronaut_rotated.jpg", "--tz", tiny_models["tz"],
                          "--pose", tiny_models["pose"], "--out", out)
    assert code == 0
    overlay = Image.open(out / "astronaut_rotated_overlay.png")  # photo, shaded mesh, side view
    assert overlay.size[0] == pytest.approx(13 / 6 * overlay.size[1], rel=0.1)  # upright: square as shot
    assert json.loads((out / "astronaut_rotated.json").read_text())["image_size"] == [512, 512]


def test_a_bad_file_is_one_line_and_the_others_are_still_done(capsys, photos, tiny_models, tmp_path):
    out = tmp_path / "out"
    code, captured = run_predict(capsys, photos, "--tz", tiny_models["tz"], "--pose",
                                 tiny_models["pose"], "--out", out)
    assert code == 1
    errors = [line for line in captured.err.splitlines() if "notes.png" in line]
    assert len(errors) == 1 and "not a readable image" in errors[0]
    summary = json.loads((out / "summary.json").read_text())
    assert sorted(summary["done"]) == ["astronaut_large", "astronaut_rotated"]


def test_user_masks_replace_mediapipe_and_must_match_the_size(capsys, photos, tiny_models, tmp_path):
    masks = tmp_path / "masks"
    masks.mkdir()
    blank = np.zeros((1200, 1200), np.uint8)
    blank[300:1100, 400:800] = 255
    Image.fromarray(blank).save(masks / "astronaut_large.png")
    Image.fromarray(np.full((10, 10), 255, np.uint8)).save(masks / "astronaut_rotated.png")
    code, captured = run_predict(capsys, photos / "astronaut_large.png", photos / "astronaut_rotated.jpg",
                                 "--tz", tiny_models["tz"], "--pose", tiny_models["pose"],
                                 "--mask", masks, "--out", tmp_path / "out")
    assert code == 1
    assert "mask is 10x10 px but its photo is 512x512 px" in captured.err
    assert (tmp_path / "out" / "astronaut_large.json").is_file()


def test_an_image_without_a_person_is_named(capsys, tiny_models, tmp_path):
    Image.fromarray(np.full((256, 256, 3), 128, np.uint8)).save(tmp_path / "grey.png")
    code, captured = run_predict(capsys, tmp_path / "grey.png", "--tz", tiny_models["tz"],
                                 "--pose", tiny_models["pose"], "--out", tmp_path / "out")
    assert code == 1 and "grey.png: no person found" in captured.err


def test_a_folder_of_rendered_images_with_their_masks(capsys, tiny_dataset, tiny_models, tmp_path):
    from bedlamcc.cli import main as bedlamcc_main
    from bedlamcc.shards import iter_samples

    photos, masks = tmp_path / "photos", tmp_path / "masks"
    assert bedlamcc_main(["images", str(tiny_dataset), "--split", "test", "--out", str(photos),
                          "--masks", str(masks)]) == 0
    keys = [s["key"] for s in iter_samples(tiny_dataset, "test")]
    assert sorted(p.stem for p in photos.glob("*.png")) == sorted(keys) == sorted(p.stem for p in masks.glob("*.png"))
    first = next(iter_samples(tiny_dataset, "test"))
    assert np.array_equal(np.asarray(Image.open(photos / f"{first['key']}.png")), first["rgb"])
    capsys.readouterr()
    code, captured = run_predict(capsys, photos, "--mask", masks, "--tz", tiny_models["tz"], "--pose",
                                 tiny_models["pose"], "--out", tmp_path / "out")
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert sorted(summary["done"] + [Path(f["image"]).stem for f in summary["failed"]]) == sorted(keys), summary
    assert summary["done"] and code == (1 if summary["failed"] else 0)
    for name in summary["done"]:
        assert (tmp_path / "out" / f"{name}_overlay.png").is_file() and (tmp_path / "out" / f"{name}.ply").is_file()


def test_the_lifter_takes_mediapipe_joints_and_says_so(capsys, photos, tiny_models, tmp_path):
    """The astronaut (head to waist): MediaPipe gives head, neck, shoulders and an elbow, enough
    for the lifter; without a lifter the image network runs, and the JSON names which ran."""
    out = tmp_path / "out"
    common = ["--tz", tiny_models["tz"], "--pose", tiny_models["pose"]]
    code, captured = run_predict(capsys, photos / "astronaut_large.png", *common,
                                 "--lifter", tiny_models["lifter"], "--out", out)
    assert code == 0, captured.err
    result = json.loads((out / "astronaut_large.json").read_text())
    assert result["pose_source"] == "lifter on MediaPipe joints"
    assert np.array(result["rotations"]).shape == (22, 3, 3) and result["T"][2] > 0
    code, _ = run_predict(capsys, photos / "astronaut_large.png", *common, "--lifter", "none", "--out", tmp_path / "plain")
    assert json.loads((tmp_path / "plain" / "astronaut_large.json").read_text())["pose_source"] == "image network"


def test_checks_are_in_the_json_a_summary_line_is_printed_and_strict_fails_on_them(capsys, photos, tiny_models,
                                                                                  tmp_path):
    out = tmp_path / "out"
    code, captured = run_predict(capsys, photos / "astronaut_large.png", "--tz", tiny_models["tz"], "--pose",
                                 tiny_models["pose"], "--lifter", "none", "--out", out, "--strict")
    result = json.loads((out / "astronaut_large.json").read_text())
    names = [c["name"] for c in result["checks"]]
    assert names[:3] == ["mesh_in_front", "field_of_view", "tz_in_range"]
    failed = [c for c in result["checks"] if not c["ok"]]
    assert code == (1 if failed else 0)
    assert captured.out.startswith("astronaut_large: Tz ") and "body from image network" in captured.out
    for check in failed:
        assert f"warning: {photos / 'astronaut_large.png'}: {check['message']}" in captured.err
    assert result["notes"] == ["the person is cut off by the image border (bottom)"] or not result["notes"]


def test_a_second_person_is_named_as_left_out(capsys, photos, tiny_models, tmp_path):
    """Two people pasted side by side: one is fitted, and a warning says the other was left out."""
    one = np.asarray(Image.open(photos / "astronaut_large.png").convert("RGB").resize((512, 512)))
    two = np.concatenate([one, np.full((512, 128, 3), 255, np.uint8), one[:, ::-1]], axis=1)
    Image.fromarray(two).save(tmp_path / "two.png")
    code, captured = run_predict(capsys, tmp_path / "two.png", photos / "astronaut_large.png", "--tz",
                                 tiny_models["tz"], "--pose", tiny_models["pose"], "--out", tmp_path / "out")
    assert code == 0, captured.err
    note = "1 other person(s) in the photo left out: only one person is fitted"
    assert f"warning: {tmp_path / 'two.png'}: {note}" in captured.err
    assert any(note in w for w in json.loads((tmp_path / "out" / "two.json").read_text())["warnings"])
    assert not any("other person" in w for w in json.loads((tmp_path / "out" / "astronaut_large.json").read_text())["warnings"])
