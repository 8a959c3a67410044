"""Focal length and translation from 3D joints and their pixels (blade.camera.pnp)."""
import numpy as np
import pytest

from blade.camera.pnp import solve_focal_translation


def body_joints(rng, n=17, spread=0.5):
    """Pelvis-relative joints of a standing-sized body (m), pelvis at the origin."""
    joints = rng.normal(0.0, spread, (n, 3)) * np.array([0.3, 1.0, 0.2])
    joints[0] = 0.0
    return joints


def project(joints, f, T, c):
    P = joints + T
    return f * P[:, :2] / P[:, 2:] + np.asarray(c)


@pytest.mark.parametrize("f, T", [(300.0, (0.05, -0.1, 0.4)), (900.0, (0.2, 0.3, 1.5)), (2500.0, (-0.1, 0.1, 6.0))])
def test_exact_joints_give_the_exact_camera(f, T):
    rng = np.random.default_rng(0)
    joints = body_joints(rng)
    uv = project(joints, f, np.array(T), (256, 200))
    camera = solve_focal_translation(joints, uv, np.ones(len(joints), bool), (256, 200))
    assert camera.f == pytest.approx(f, rel=1e-6) and camera.T == pytest.approx(T, rel=1e-6, abs=1e-9)
    assert camera.rms_px < 1e-6


def test_invisible_joints_are_ignored_and_too_few_give_none():
    rng = np.random.default_rng(1)
    joints = body_joints(rng)
    uv = project(joints, 500.0, np.array([0.0, 0.0, 1.0]), (128, 128))
    valid = np.ones(len(joints), bool)
    valid[5:] = False
    uv[~valid] = 1e6  # garbage where invalid
    assert solve_focal_translation(joints, uv, valid, (128, 128)).f == pytest.approx(500.0, rel=1e-6)
    valid[2:] = False
    assert solve_focal_translation(joints, uv, valid, (128, 128)) is None


def test_a_far_body_needs_the_prior_which_then_decides():
    rng = np.random.default_rng(2)
    joints = body_joints(rng)
    T = np.array([0.0, 0.0, 8.0])
    uv = project(joints, 2000.0, T, (0, 0)) + rng.normal(0, 0.5, (len(joints), 2))  # half a pixel of noise
    free = solve_focal_translation(joints, uv, np.ones(len(joints), bool), (0, 0))
    anchored = solve_focal_translation(joints, uv, np.ones(len(joints), bool), (0, 0), tz_prior=8.0,
                                       prior_weight=1.0)
    assert free is None or abs(free.tz - 8.0) > abs(anchored.tz - 8.0)
    assert anchored.tz == pytest.approx(8.0, rel=0.02) and anchored.f == pytest.approx(2000.0, rel=0.05)


def test_a_lens_prior_decides_the_scale_a_flat_body_leaves_open():
    rng = np.random.default_rng(3)
    joints = body_joints(rng)
    joints[:, 2] = 0.0  # no depth spread: only f / Tz is seen
    uv = project(joints, 800.0, np.array([0.0, 0.0, 2.0]), (0, 0))
    camera = solve_focal_translation(joints, uv, np.ones(len(joints), bool), (0, 0), f_prior=800.0, f_weight=1.0)
    assert camera.f == pytest.approx(800.0, rel=1e-6) and camera.tz == pytest.approx(2.0, rel=1e-6)
    both = solve_focal_translation(joints, uv, np.ones(len(joints), bool), (0, 0), tz_prior=1.0, prior_weight=1.0,
                                   f_prior=800.0, f_weight=1.0)
    assert 1.0 < both.tz < 2.0 and 400.0 < both.f < 800.0  # between the two priors
    assert both.f / both.tz == pytest.approx(400.0, rel=0.15)  # the joints still mostly fitted
