"""The plausibility checks of ``blade predict`` (:mod:`blade.wild.checks`) on made-up predictions:
each fires exactly when its quantity leaves its range, and says so in one line."""
from types import SimpleNamespace

import numpy as np

from blade.wild import checks


def prediction(tz=2.0, f_px=500.0, width=400, behind=0, joints_off=0.0):
    vertices = np.column_stack([np.zeros((1000, 2)), np.full(1000, tz)])
    vertices[:behind, 2] = -0.2
    mask = np.zeros((300, width), bool)
    mask[50:250, 150:250] = True  # a 200 px tall person
    joints_2d = np.random.default_rng(0).uniform(150, 250, (22, 2))
    return SimpleNamespace(vertices_cam=vertices, f_px=f_px, image_size=[width, 300], tz=tz, mask=mask,
                           joints_2d=joints_2d), joints_2d + joints_off * 200


def names_failed(result):
    return {c["name"] for c in result if not c["ok"]}


def test_a_plausible_prediction_passes_every_check():
    pred, uv = prediction()
    result = checks.run_checks(pred, uv, np.ones(22, bool))
    assert [c["name"] for c in result] == ["mesh_in_front", "field_of_view", "tz_in_range", "joints_on_mesh"]
    assert names_failed(result) == set() and all(c["message"] == "" for c in result)


def test_each_check_fires_on_its_own_fault():
    pred, uv = prediction(behind=50)
    assert names_failed(checks.run_checks(pred, uv, np.ones(22, bool))) == {"mesh_in_front"}
    pred, uv = prediction(f_px=40.0)  # 2 atan(200 / 40) = 157 degrees
    failed = [c for c in checks.run_checks(pred, uv, np.ones(22, bool)) if not c["ok"]]
    assert [c["name"] for c in failed] == ["field_of_view"] and "157 degree" in failed[0]["message"]
    pred, uv = prediction(tz=0.1)
    assert names_failed(checks.run_checks(pred, uv, np.ones(22, bool))) == {"tz_in_range"}
    pred, uv = prediction(joints_off=0.3)
    assert names_failed(checks.run_checks(pred, uv, np.ones(22, bool))) == {"joints_on_mesh"}


def test_without_detected_joints_there_is_no_joint_check():
    pred, uv = prediction(joints_off=0.3)
    assert "joints_on_mesh" not in {c["name"] for c in checks.run_checks(pred, uv, np.zeros(22, bool))}
    assert "joints_on_mesh" not in {c["name"] for c in checks.run_checks(pred)}
