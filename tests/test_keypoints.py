"""The 2D-joint heatmap network: target heatmaps decode back to their joints, crops map back to
the image, mirroring swaps left and right, and training and scoring run through the CLI."""
import json
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from bedlamcc.skeleton import JOINT_NAMES
from blade.cli import main as blade_main
from blade.data.crops import CropBox
from blade.keypoints.data import FLIP_PERMUTATION, crop_to_image, gaussian_heatmaps, image_to_crop, rotate_crop
from blade.keypoints.evaluate import TWIN_PAIRS, source_errors, summary
from blade.keypoints.net import decode


def test_target_heatmaps_decode_to_their_joints():
    rng = np.random.default_rng(0)
    joints = rng.uniform(8, 56, (22, 2))  # away from the border, where a peak has one neighbour
    valid = np.ones(22, bool)
    valid[5] = False
    maps = gaussian_heatmaps(joints, valid, size=64, stride=4, sigma=1.5)
    assert maps.shape == (22, 16, 16) and maps[5].abs().max() == 0
    decoded, confidence = decode(maps[None], stride=4)
    error = np.linalg.norm(decoded[0].numpy() - joints, axis=1)
    assert error[valid].max() < 0.2  # the log-parabola refinement is exact for a Gaussian (away from edges)
    assert confidence[0, valid].min() > 0.5 and confidence[0, 5] == 0


def test_crop_pixels_map_back_to_the_image():
    box = CropBox(-7, 12, 90)
    uv = np.array([[0.0, 0.0], [37.5, 80.25], [-6.5, 101.0]])
    assert np.allclose(crop_to_image(image_to_crop(uv, box, 64), box, 64), uv)
    # the crop's first pixel centre is the image point x0 + side / (2 S) - 0.5
    assert np.allclose(crop_to_image(np.zeros((1, 2)), box, 64), [[-7 + 90 / 128 - 0.5, 12 + 90 / 128 - 0.5]])


@pytest.mark.parametrize("degrees", [90.0, -30.0, 17.0])
def test_a_rotated_crop_keeps_each_joint_on_its_dot(degrees):
    """A 3 x 3 dot centred on each of three joints has its centroid on the joint (0.05 px) after
    crop and joints turn together; counter-clockwise as seen in the image (y down)."""
    size, joints = 48, np.array([[30.0, 20.0], [12.0, 31.0], [23.0, 23.0]])
    image = torch.zeros(3, size, size)
    for x, y in joints.astype(int):
        image[:, y - 1:y + 2, x - 1:x + 2] = 1.0
    rotated, turned = rotate_crop(image, joints, degrees)
    ys, xs = np.mgrid[0:size, 0:size]
    for x, y in turned:
        weight = rotated[0].numpy() * ((xs - x) ** 2 + (ys - y) ** 2 < 16)
        assert weight.sum() > 6  # the dot's mass (9) is kept, not cut
        centroid = np.array([(weight * xs).sum(), (weight * ys).sum()]) / weight.sum()
        assert np.abs(centroid - [x, y]).max() < 0.05, (degrees, centroid, x, y)
    centre = (size - 1) / 2
    right_of_centre = rotate_crop(image, np.array([[centre + 10, centre]]), degrees)[1][0]
    a = np.radians(degrees)
    assert np.allclose(right_of_centre, [centre + 10 * np.cos(a), centre - 10 * np.sin(a)])


def test_mirroring_swaps_left_and_right_joints_only():
    for i, name in enumerate(JOINT_NAMES):
        twin = JOINT_NAMES[FLIP_PERMUTATION[i]]
        if name.startswith(("left", "right")):
            assert twin.split("_", 1)[1] == name.split("_", 1)[1] and twin != name
        else:
            assert twin == name


def test_the_flip_test_mirrors_back_and_swaps_left_and_right():
    """A network that answers a mirrored crop exactly as mirroring its answer would (the joints
    mirrored, left and right swapped): the flip test returns its plain answer unchanged, and
    halves it for a network that sees nothing in the mirror image."""
    from blade.keypoints.detector import KeypointDetector
    from blade.models.default import default_checkpoint

    crop = torch.rand(1, 3, 32, 32)
    joints = np.random.default_rng(1).uniform(2, 30, (22, 2))
    answer = gaussian_heatmaps(joints, np.ones(22, bool), size=32, stride=4, sigma=1.0)[None]
    # the mirror image's joints as training mirrors them (blade.keypoints.data): u -> S - 1 - u, swapped
    mirror = np.stack([32 - 1 - joints[:, 0], joints[:, 1]], -1)[FLIP_PERMUTATION]
    mirrored = gaussian_heatmaps(mirror, np.ones(22, bool), size=32, stride=4, sigma=1.0)[None]

    def equivariant(x):
        return answer if torch.equal(x, crop) else mirrored

    detector = KeypointDetector(default_checkpoint("keypoints"), flip_test=True)
    detector.model = equivariant
    assert torch.allclose(detector.heatmaps(crop), answer, atol=1e-6)
    detector.model = lambda x: answer if torch.equal(x, crop) else torch.zeros_like(answer)
    assert torch.allclose(detector.heatmaps(crop), answer / 2, atol=1e-6)
    detector.flip_test = False
    assert torch.equal(detector.heatmaps(crop), answer)


def test_left_and_right_confused_count_per_twin_pair():
    rng = np.random.default_rng(0)
    truth = rng.uniform(10, 90, (22, 2))
    for side, (low, high) in (("left_", (10, 30)), ("right_", (70, 90))):   # twins far apart
        truth[[JOINT_NAMES.index(n) for n in JOINT_NAMES if n.startswith(side)], 0] = rng.uniform(low, high, 8)
    seg = np.zeros((100, 100), np.uint8)
    seg[10:90, 10:90] = 1
    sample = {"labels": SimpleNamespace(joints_2d=truth, joints_in_image=np.ones(22, bool)), "seg": seg}
    arms = truth.copy()
    for joint in ("elbow", "wrist"):
        left, right = JOINT_NAMES.index(f"left_{joint}"), JOINT_NAMES.index(f"right_{joint}")
        arms[[left, right]] = truth[[right, left]]
    given = {"exact": truth, "mirrored": truth[FLIP_PERMUTATION], "arms swapped": arms,
             "near the truth": truth + 0.5}
    shares = {name: summary(source_errors(lambda _, uv=uv: (uv, np.ones(22, bool)), [sample], name),
                            np.ones(1, bool))["swapped"] for name, uv in given.items()}
    assert shares == {"exact": 0.0, "mirrored": 100.0, "arms swapped": pytest.approx(100 * 2 / len(TWIN_PAIRS)),
                      "near the truth": 0.0}
    side_view = np.tile(truth.mean(0), (22, 1))   # every twin on its twin: nothing to swap
    sample["labels"].joints_2d = side_view
    errors = source_errors(lambda _: (side_view[FLIP_PERMUTATION], np.ones(22, bool)), [sample], "side")
    assert summary(errors, np.ones(1, bool))["swapped"] is None


def test_train_and_score_the_heatmap_network(tiny_dataset, tmp_path, capsys):
    run = tmp_path / "kp"
    assert blade_main(["train-keypoints", "--config", "keypoints-tiny", "--data", str(tiny_dataset),
                       "--out", str(run)]) == 0
    checkpoint = run / "checkpoints" / "step_00000002.pt"
    out = tmp_path / "eval"
    assert blade_main(["eval-keypoints", "--checkpoint", str(checkpoint), "--data", str(tiny_dataset),
                       "--split", "train", "--out", str(out)]) == 0
    report = json.loads((out / "keypoints_eval.json").read_text())
    row = report["rows"]["heatmap network"]["all"]  # the flip test is on by default
    assert row["n"] == report["num_samples"] > 0 and 0 <= row["PCK@10"] <= 100
    assert blade_main(["eval-keypoints", "--checkpoint", str(checkpoint), "--no-flip-test", "--data",
                       str(tiny_dataset), "--split", "train", "--out", str(out)]) == 0
    report = json.loads((out / "keypoints_eval.json").read_text())
    assert list(report["rows"]) == ["heatmap network, no flip test"]
    capsys.readouterr()
    assert blade_main(["eval-keypoints", "--data", str(tiny_dataset), "--out", str(out)]) == 2
    assert "nothing to score" in capsys.readouterr().err


def test_decode_refines_towards_the_larger_neighbour_and_not_past_half_a_pixel():
    maps = torch.full((1, 1, 8, 8), 1e-3)
    maps[0, 0, 3, 3], maps[0, 0, 3, 4] = 1.0, 0.6
    uv, _ = decode(maps, stride=1)
    assert 3.0 < uv[0, 0, 0] <= 3.5 and uv[0, 0, 1] == 3.0
