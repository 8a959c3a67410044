"""Per-joint flags: behind the camera, outside the image, hidden by another part."""
import numpy as np
import pytest

from bedlamcc.skeleton import JOINT_NAMES, PART_NAMES
from bedlamcc.visibility import NEIGHBOURHOODS as NEAR
from bedlamcc.visibility import OCCLUSION_TOLERANCE_M, joint_flags
from tests.helpers import requires_bpy

PELVIS, HEAD, LEFT_WRIST = (JOINT_NAMES.index(n) for n in ("pelvis", "head", "left_wrist"))


def flags_for(z, uv, surface_depth, surface_part, size=(10, 8)):
    """One joint at camera depth ``z`` projecting to ``uv`` over a uniform rendered surface."""
    width, height = size
    joints_cam = np.zeros((22, 3))
    joints_cam[:, 2] = 5.0
    joints_cam[PELVIS, 2] = z
    joints_2d = np.full((22, 2), 1.0)
    joints_2d[PELVIS] = uv
    depth = np.full((height, width), surface_depth)
    seg = np.full((height, width), surface_part + 1, np.uint8)
    return {k: v[PELVIS] for k, v in joint_flags(joints_cam, joints_2d, size, depth, seg, NEAR).items()}


def test_a_joint_behind_the_camera_is_neither_in_front_nor_in_the_image():
    assert flags_for(-0.5, (4.0, 4.0), 0.0, -1) == {"in_front": False, "in_image": False, "visible": False}


@pytest.mark.parametrize("uv", [(-0.51, 3.0), (9.5, 3.0), (3.0, -0.6), (3.0, 7.5)])
def test_a_projection_outside_the_pixel_area_is_not_in_the_image(uv):
    flags = flags_for(2.0, uv, 0.0, -1)
    assert flags["in_front"] and not flags["in_image"] and not flags["visible"]


def test_the_joints_own_skin_in_front_does_not_hide_it():
    assert flags_for(2.0, (4.0, 4.0), 2.0 - 0.3, PELVIS)["visible"]


def test_another_part_well_in_front_hides_it_but_one_within_tolerance_does_not():
    hand = PART_NAMES.index("left_hand")
    assert not flags_for(2.0, (4.0, 4.0), 2.0 - OCCLUSION_TOLERANCE_M - 0.05, hand)["visible"]
    assert flags_for(2.0, (4.0, 4.0), 2.0 - OCCLUSION_TOLERANCE_M + 0.05, hand)["visible"]


def test_background_at_the_pixel_is_no_occluder():
    assert flags_for(2.0, (4.0, 4.0), 0.0, -1)["visible"]


def test_neighbourhoods_hold_parent_children_and_the_hand():
    assert JOINT_NAMES.index("spine1") in NEAR[PELVIS] and JOINT_NAMES.index("left_hip") in NEAR[PELVIS]
    assert PART_NAMES.index("left_hand") in NEAR[LEFT_WRIST]
    assert JOINT_NAMES.index("left_elbow") in NEAR[LEFT_WRIST]
    assert HEAD in NEAR[JOINT_NAMES.index("neck")]


@requires_bpy
@pytest.mark.render
def test_rendered_labels_carry_consistent_flags(tiny_dataset):
    from bedlamcc.shards import iter_samples

    for sample in iter_samples(tiny_dataset):
        labels = sample["labels"]
        assert labels.schema_version == "1.1"
        np.testing.assert_array_equal(labels.joints_in_front, labels.joints_cam[:, 2] > 0.01)
        assert not np.any(labels.joints_in_image & ~labels.joints_in_front)
        assert not np.any(labels.joints_visible & ~labels.joints_in_image)
        width, height = labels.image_size
        for j in np.flatnonzero(labels.joints_visible):
            col, row = np.floor(labels.joints_2d[j] + 0.5).astype(int)
            assert 0 <= col < width and 0 <= row < height
