"""Tz from the 2D joints' layout (blade.pose.lift.depth) and the depth rows beside F^Tz
(blade.evaluation.depth): the input carries no image scale, the task trains on the shared loop,
``blade eval-tz --joints-tz --lifter`` writes every row."""
import json

import numpy as np
import pytest
import torch

from blade.cli import main as blade_main
from blade.evaluation.depth import best_combine_weight, combined
from blade.pose.lift.depth import JointsTzNet, TzJointsModelConfig, load_tz_joints
from blade.pose.lift.joints2d import lifter_input
from blade.tasks import get_task


def test_the_joints_tz_sees_the_layout_not_the_image_scale_or_place():
    torch.manual_seed(0)
    net = JointsTzNet(TzJointsModelConfig(width=32, blocks=2)).eval()
    uv = np.random.default_rng(0).uniform(100, 300, (22, 2))
    valid = np.ones(22, bool)
    a, b = lifter_input(uv, valid), lifter_input(3.0 * uv + np.array([500.0, -40.0]), valid)  # zoomed, moved
    layout = uv.copy()
    layout[4:8] += 40.0  # the same box, another layout
    c = lifter_input(layout, valid)
    with torch.no_grad():
        tz = [float(net.tz(x["joints_2d"][None], x["visibility"][None])) for x in (a, b, c)]
    assert tz[0] == pytest.approx(tz[1], rel=1e-5) and tz[0] != pytest.approx(tz[2], rel=1e-3)
    assert all(t > 0 for t in tz)


def test_the_combination_is_a_geometric_mean_chosen_by_its_error():
    gt = np.array([0.3, 1.0, 3.0])
    assert combined(gt, 4 * gt, 0.5) == pytest.approx(2 * gt)
    assert best_combine_weight(gt * 1.5, gt, gt) == 1.0 and best_combine_weight(gt, gt * 1.5, gt) == 0.0


def test_tzjoints_is_a_task_of_the_shared_loop_and_its_checkpoint_loads(tiny_models):
    assert get_task("tzjoints").name == "tzjoints"
    model = load_tz_joints(tiny_models["tz_joints"])
    assert isinstance(model, JointsTzNet) and not model.training


def test_eval_tz_with_the_joints_and_the_lifter_writes_every_depth_row(tiny_models, tiny_dataset, tmp_path, capsys):
    out = tmp_path / "depth"
    assert blade_main(["eval-tz", "--checkpoint", str(tiny_models["tz"]), "--data", str(tiny_dataset),
                       "--split", "test", "--joints-tz", str(tiny_models["tz_joints"]),
                       "--lifter", str(tiny_models["lifter_base"]), "--combine", "0.5", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    report = json.loads((out / "depth_eval.json").read_text())
    assert list(report["rows"]) == ["constant", "image F^Tz", "joints Tz", "combined (w 0.50)", "PnP (free)",
                                    "PnP + Tz prior"]
    assert report["combine_weight"] == 0.5 and not report["combine_weight_chosen_here"]
    for row in report["rows"].values():
        assert row["all"]["n"] == report["num_samples"] > 0 and row["all"]["E_1/Tz"]["mean"] >= 0
    assert "E_f" in report["rows"]["PnP (free)"]["all"] and "| joints Tz |" in printed
    assert (out / "depth_predictions.csv").read_text().count("\n") == report["num_samples"] + 1


def test_eval_tz_depth_rows_name_a_bad_joints_source(tiny_models, tiny_dataset, tmp_path, capsys):
    code = blade_main(["eval-tz", "--checkpoint", str(tiny_models["tz"]), "--data", str(tiny_dataset),
                       "--joints-tz", str(tiny_models["tz_joints"]), "--joints", "nowhere.pt", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err and "--joints 'nowhere.pt'" in err


def test_blade_evaluate_takes_its_tz_from_the_joints_layout(tiny_dataset, tiny_models, tmp_path):
    """``--tz`` a tzjoints checkpoint: each sample's Tz is that network's on the --joints 2D joints."""
    from blade.data.sources import ShardSource
    from blade.pose.lift.depth import joints_tz
    from blade.wild.landmarks import label_joints

    out = tmp_path / "e2e"
    assert blade_main(["evaluate", "--data", str(tiny_dataset), "--split", "test", "--tz", str(tiny_models["tz_joints"]),
                       "--pose", str(tiny_models["lifter_base"]), "--joints", "gt", "--out", str(out),
                       "--limit", "1"]) == 0
    source = ShardSource(tiny_dataset)
    sample = source.decode(next(iter(source.records(source.units("test")[0]))))
    expected = joints_tz(load_tz_joints(tiny_models["tz_joints"]), *label_joints(sample))
    row = json.loads((out / "results.jsonl").read_text().splitlines()[0])["rows"][0]
    assert row["key"] == sample["key"] and row["tz_input"] == pytest.approx(expected, rel=1e-6)
    assert f"Tz from `{tiny_models['tz_joints']}`" in (out / "table.md").read_text()
    from blade.evaluation.rows import PNP_ROW  # a lifter's 2D joints also place its mesh by PnP
    pnp = next(r for r in json.loads((out / "results.jsonl").read_text().splitlines()[0])["rows"]
               if r["method"] == PNP_ROW)
    assert pnp["f_px"] > 0 and pnp["mIoU"] >= 0
