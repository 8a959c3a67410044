"""The lifter (F^pose on 2D joints): input conventions, drawn examples that agree with the body
model and the camera, the zero-initialised control branch, training and evaluation through the CLI."""
import numpy as np
import pytest
import torch

from bedlamcc.config.dataset import load_config
from bedlamcc.skeleton import JOINT_NAMES
from blade.cli import main as blade_main
from blade.pose.body_layer import BodyLayer, vertex_subset
from blade.pose.lift.config import LiftModelConfig
from blade.pose.lift.draws import build_pool, example_from_pool
from blade.pose.lift.joints2d import (
    LIMB_INDEX,
    SOURCE_JOINTS,
    TWIN_PAIRS,
    JointNoiseConfig,
    corrupt,
    joint_box,
    lifter_input,
)
from blade.pose.lift.net import BaseLifter, ControlLifter
from blade.pose.losses import pose_losses
from blade.wild.landmarks import MAPPED_JOINTS, landmarks_to_joints


def test_input_is_normalised_to_the_valid_joints_box():
    rng = np.random.default_rng(0)
    uv = rng.uniform(10, 90, (22, 2))
    valid = np.ones(22, bool)
    valid[3] = False
    uv[3] = (1e6, -1e6)  # an invalid joint holds anything and changes nothing
    out = lifter_input(uv, valid)
    x = out["joints_2d"].numpy()
    assert x[3].tolist() == [0.0, 0.0] and out["visibility"][3] == 0
    assert np.isclose(np.abs(x[valid]).max(), 0.5, atol=1e-6)  # the box's longer side spans [-0.5, 0.5]
    box = joint_box(uv, valid)
    assert np.allclose(x[valid] * box[2] + box[:2], uv[valid], atol=1e-4)
    # a scaled and shifted copy of the same joints gives the same input: no pixel scale leaks in
    assert np.allclose(lifter_input(uv * 3 + 7, valid)["joints_2d"].numpy(), x, atol=1e-5)


def test_corruption_without_noise_is_the_identity_and_limb_drop_drops_a_whole_limb():
    rng = np.random.default_rng(1)
    uv, valid = rng.uniform(0, 100, (22, 2)), np.ones(22, bool)
    off = JointNoiseConfig(jitter=0, drop=0, limb_drop=0, outlier=0)
    same_uv, same_valid = corrupt(uv, valid, off, rng)
    assert np.array_equal(same_uv, uv) and same_valid.all()
    _, dropped = corrupt(uv, valid, off.model_copy(update={"limb_drop": 1.0}), rng)
    assert any(set(np.flatnonzero(~dropped)) == set(limb) for limb in LIMB_INDEX)


def test_framing_keeps_the_joints_above_a_line_and_the_top_one_always():
    rng = np.random.default_rng(2)
    framed = JointNoiseConfig(jitter=0, drop=0, limb_drop=0, outlier=0, frame=1.0)
    for _ in range(20):
        uv = rng.uniform(0, 100, (22, 2))
        _, valid = corrupt(uv, np.ones(22, bool), framed, rng)
        kept, cut = uv[valid, 1], uv[~valid, 1]
        assert valid[np.argmin(uv[:, 1])] and (cut.size == 0 or kept.max() < cut.min())
        assert valid.sum() >= 1


def test_a_swap_exchanges_left_and_right_twins_and_nothing_else():
    rng = np.random.default_rng(3)
    uv, valid = rng.uniform(0, 100, (22, 2)), rng.random(22) < 0.8
    swapped = JointNoiseConfig(jitter=0, drop=0, limb_drop=0, outlier=0, swap=1.0)
    moved = 0
    for _ in range(20):
        out_uv, out_valid = corrupt(uv, valid, swapped, rng)
        for left, right in TWIN_PAIRS:
            pair = [left, right]
            kept = np.array_equal(out_uv[pair], uv[pair]) and np.array_equal(out_valid[pair], valid[pair])
            exchanged = np.array_equal(out_uv[pair], uv[pair[::-1]]) and np.array_equal(out_valid[pair], valid[pair[::-1]])
            assert kept or exchanged
            moved += exchanged and not kept
        middle = np.setdiff1d(np.arange(22), TWIN_PAIRS)
        assert np.array_equal(out_uv[middle], uv[middle]) and np.array_equal(out_valid[middle], valid[middle])
    assert 0 < moved < 20 * len(TWIN_PAIRS)


def test_mediapipe_landmarks_map_onto_the_source_joints():
    landmarks = np.zeros((33, 3))
    landmarks[:, :2] = np.arange(66).reshape(33, 2)
    landmarks[:, 2] = 0.9
    landmarks[24, 2] = 0.1  # right hip not found: the pelvis (mid-hip) is not either
    uv, valid = landmarks_to_joints(landmarks, (200, 200))
    names = dict(zip(JOINT_NAMES, valid))
    assert MAPPED_JOINTS == SOURCE_JOINTS
    assert names["left_hip"] and not names["right_hip"] and not names["pelvis"]
    assert not any(names[n] for n in ("spine1", "spine2", "spine3", "left_collar", "right_collar"))
    assert np.allclose(uv[JOINT_NAMES.index("neck")], (landmarks[11, :2] + landmarks[12, :2]) / 2)
    assert not landmarks_to_joints(None, (200, 200))[1].any()


@pytest.fixture(scope="module")
def pool(anny_model):
    cfg = load_config("quickstart")
    index = vertex_subset(len(anny_model.vertex_part), 512)
    return cfg, build_pool(cfg, anny_model, 6, seed=5, vertex_index=index)


def test_a_drawn_example_agrees_with_its_camera_and_with_the_body_layer(pool, anny_model):
    cfg, bodies = pool
    for entry in range(len(bodies)):
        ex = example_from_pool(cfg, bodies, entry, np.random.default_rng(entry))
        joints_cam = ex["joints"] + ex["T"]  # pelvis-relative camera axes + pelvis in camera
        projected = joints_cam @ ex["K"].T
        assert np.allclose(projected[:, :2] / projected[:, 2:], ex["uv"], atol=1e-6)
        assert ex["tz"] == pytest.approx(ex["T"][2]) and ex["tz"] >= cfg.camera.min_pelvis_depth
        assert ex["valid"].any()
        layer = BodyLayer(anny_model, bodies.vertex_index)
        vertices, joints = layer(torch.tensor(ex["shape"][None]), torch.tensor(ex["rotations"][None], dtype=torch.float32))
        assert np.abs(joints[0].numpy() - ex["joints"]).max() < 1e-4
        assert np.abs(vertices[0].numpy() - ex["vertices"]).max() < 1e-4


def test_fitting_free_parameters_through_the_body_layer_recovers_the_targets(pool, anny_model):
    """The sanity check under every F^pose: targets, rotation convention, Anny mapping and BLADE's
    loss admit an exact fit (a network that cannot overfit has no other excuse)."""
    cfg, bodies = pool
    examples = [example_from_pool(cfg, bodies, e, np.random.default_rng(e)) for e in range(4)]
    target = {k: torch.tensor(np.stack([ex[k] for ex in examples]), dtype=torch.float32)
              for k in ("shape", "rotations", "joints", "vertices")}
    layer = BodyLayer(anny_model, bodies.vertex_index)
    head = BaseLifter(LiftModelConfig(width=8, blocks=1, body_model="anny", shape_dim=6)).head
    offsets = torch.zeros(4, 6 + 22 * 6, requires_grad=True)
    optimiser = torch.optim.Adam([offsets], lr=0.03)
    for _ in range(150):
        shape = head.prior_shape + offsets[:, :6]
        sixd = head.prior_6d + offsets[:, 6:].reshape(4, 22, 6)
        from blade.geometry.rotations import sixd_to_rotmat
        rotations = sixd_to_rotmat(sixd)
        vertices, joints = layer(shape, rotations)
        loss, _ = pose_losses({"shape": shape, "rotations": rotations, "joints": joints, "vertices": vertices},
                              target, {"shape": 1, "pose": 1, "joints": 5, "vertices": 5})
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    assert (joints - target["joints"]).norm(dim=-1).mean() < 0.01  # < 10 mm from the prior's ~200 mm


def test_the_control_branch_starts_as_the_base_for_any_tz():
    torch.manual_seed(0)
    cfg = LiftModelConfig(width=16, blocks=2, tz_hidden=8, body_model="anny", shape_dim=6)
    base = BaseLifter(cfg)
    for p in base.parameters():  # a trained-looking base, not the near-zero head of a fresh one
        p.data.normal_(0, 0.3)
    control = ControlLifter(base, cfg)
    joints, visibility = torch.randn(3, 22, 2), torch.ones(3, 22)
    expected = base(joints, visibility).sixd
    for tz in (0.2, 1.0, 8.0):
        assert torch.equal(control(joints, visibility, torch.full((3,), tz)).sixd, expected)
    # the connections are what carries Tz: once they move, Tz changes the output
    for connection in control.connections:
        connection.linear.weight.data.normal_(0, 0.1)
    a = control(joints, visibility, torch.full((3,), 0.3)).sixd
    b = control(joints, visibility, torch.full((3,), 3.0)).sixd
    assert not torch.allclose(a, b)
    assert sum(p.requires_grad for p in control.base.parameters()) == 0


def test_joints_outside_input_joints_do_not_reach_the_network():
    cfg = LiftModelConfig(width=16, blocks=1, body_model="anny", shape_dim=6)
    model = BaseLifter(cfg)
    joints, visibility = torch.randn(1, 22, 2), torch.ones(1, 22)
    moved = joints.clone()
    moved[0, JOINT_NAMES.index("spine2")] += 5.0
    assert torch.equal(model(joints, visibility).sixd, model(moved, visibility).sixd)


def test_train_lifter_errors_are_one_line(tmp_path, capsys):
    assert blade_main(["train-lifter", "--config", "lifter-tiny", "--out", str(tmp_path / "c"),
                       "--set", "stage=control"]) == 2
    err = capsys.readouterr().err.strip()
    assert "base_checkpoint" in err and "Traceback" not in err and len(err.splitlines()) == 1
    assert blade_main(["train-lifter", "--config", "lifter-tiny", "--out", str(tmp_path / "d"),
                       "--set", "model.input_joints=[pelvis,tail]"]) == 2
    assert "tail" in capsys.readouterr().err


def test_a_pool_file_that_is_no_pool_is_one_line_and_left_alone(tmp_path, capsys):
    notes = tmp_path / "notes.npz"
    notes.write_text("my notes, not a pool")
    for pool, named in ((notes, "not a body pool"), (tmp_path, "a folder")):
        assert blade_main(["train-lifter", "--config", "lifter-tiny", "--set", "steps=1", "--set",
                           f"data.pool_file={pool}", "--out", str(tmp_path / "run")]) == 2
        err = capsys.readouterr().err.strip()
        assert named in err and str(pool) in err and len(err.splitlines()) == 1
    assert notes.read_text() == "my notes, not a pool"


def test_runs_that_name_one_pool_file_draw_its_bodies_once(tmp_path, capsys):
    pool = tmp_path / "pools" / "bodies.npz"
    shared = ["--set", "steps=1", "--set", f"data.pool_file={pool}"]
    assert blade_main(["train-lifter", "--config", "lifter-tiny", *shared, "--out", str(tmp_path / "base")]) == 0
    assert "draw bodies" in capsys.readouterr().err and pool.is_file()
    written = pool.stat().st_mtime_ns
    base = tmp_path / "base" / "checkpoints" / "step_00000001.pt"
    assert blade_main(["train-lifter", "--config", "lifter-tiny", *shared, "--out", str(tmp_path / "control"),
                       "--set", "stage=control", "--set", f"base_checkpoint={base}"]) == 0
    assert "draw bodies" not in capsys.readouterr().err and pool.stat().st_mtime_ns == written
    assert not list(tmp_path.glob("*/body_pool.npz"))
    # Tz from the joints keeps 1,024 vertices a body, the tiny lifter 256: another pool, drawn anew
    assert blade_main(["train-tz-joints", "--config", "tzjoints-tiny", *shared, "--out", str(tmp_path / "tzj")]) == 0
    assert "draw bodies" in capsys.readouterr().err and pool.stat().st_mtime_ns != written


def test_eval_lifter_writes_the_table5_rows(tiny_models, tiny_dataset, tmp_path, capsys):
    out = tmp_path / "eval"
    assert blade_main(["eval-lifter", "--base", str(tiny_models["lifter_base"]), "--control", str(tiny_models["lifter"]),
                       "--tz-model", str(tiny_models["tz"]), "--data", str(tiny_dataset), "--split", "train",
                       "--out", str(out)]) == 0
    import json

    report = json.loads((out / "lifter_eval.json").read_text())
    assert list(report["rows"]) == ["base (no Tz)", "control, Tz: F^Tz", "control, Tz: GT",
                                    "control, Tz: GT shuffled", "mean body"]
    # the control lifter trained two steps from a zero connection: still (nearly) the base
    base, gt = (report["rows"][r]["all"]["PA-MPJPE"]["mean"] for r in ("base (no Tz)", "control, Tz: GT"))
    assert abs(base - gt) < 5.0
    assert "PA-MPJPE" in (out / "lifter_eval.md").read_text()
    assert (out / "lifter_overlays.png").stat().st_size > 1000
