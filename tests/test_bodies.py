"""Body models, poses, motion files and mesh utilities (bedlamcc.bodies)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import torch
from pydantic import ValidationError

from bedlamcc.bodies import (
    JOINT_NAMES,
    PART_NAMES,
    SPINE_CHAIN,
    BodyConfig,
    BodySample,
    make_body_model,
    poses,
)
from bedlamcc.bodies.archetypes import SUPPORT, archetype_pose
from bedlamcc.bodies.base import SMPLX_TO_BODY
from bedlamcc.bodies.mesh import camera_clearance, decimate, export_mesh
from bedlamcc.bodies.motion import MotionFormatError, MotionPoses, load_motion
from bedlamcc.bodies.smplx_backend import (
    SmplxModelError,
    SmplxModelNotFoundError,
)
from bedlamcc.config.body import ARCHETYPE_NAMES, NINE_ARCHETYPES, AnnyConfig, PoseConfig

J = {name: i for i, name in enumerate(JOINT_NAMES)}
NINE_ARCHETYPES_SUM_50 = -1.641648329773453  # radians, measured on the sampler of the nine
BACKENDS = ["anny_model", "smplx_model"]


@pytest.fixture(params=BACKENDS)
def model(request):
    return request.getfixturevalue(request.param)


def body_with(model, rng_seed=0, **changes) -> BodySample:
    return dataclasses.replace(model.sample_body(np.random.default_rng(rng_seed)), **changes)


def pose_of(**joint_deg) -> np.ndarray:
    pose = np.zeros((22, 3))
    for name, deg in joint_deg.items():
        pose[J[name]] = np.deg2rad(deg)
    return pose


# --- tables and counts ----------------------------------------------------------------------

def test_joint_and_part_tables():
    assert len(JOINT_NAMES) == 22 and len(set(JOINT_NAMES)) == 22
    assert JOINT_NAMES[:4] == ("pelvis", "left_hip", "right_hip", "spine1")
    assert JOINT_NAMES[-2:] == ("left_wrist", "right_wrist")
    assert [J[name] for name in SPINE_CHAIN] == [0, 3, 6, 9, 12, 15]
    assert PART_NAMES == JOINT_NAMES + ("left_hand", "right_hand")


def test_anny_counts(anny_model):
    mesh = anny_model.mesh(body_with(anny_model))
    assert mesh.vertices.shape == (13718, 3) and mesh.vertices.dtype == np.float32
    assert mesh.joints.shape == (22, 3) and mesh.joints.dtype == np.float32
    assert anny_model.faces.shape == (27420, 3) and anny_model.faces.dtype == np.int32
    assert anny_model.faces.max() == 13717
    assert anny_model.uv.shape == (27420, 3, 2) and 0 <= anny_model.uv.min() <= anny_model.uv.max() <= 1


def test_smplx_counts(smplx_model, smplx_model_file):
    data = np.load(smplx_model_file)
    mesh = smplx_model.mesh(body_with(smplx_model))
    assert mesh.vertices.shape == data["v_template"].shape
    assert mesh.joints.shape == (22, 3)
    assert smplx_model.faces.shape == data["f"].shape and smplx_model.faces.dtype == np.int32
    assert smplx_model.uv is None
    assert len(body_with(smplx_model).shape["betas"]) == smplx_model.num_betas == 10


def test_every_vertex_has_a_part_and_every_part_vertices(model):
    part = model.vertex_part
    assert part.dtype == np.uint8 and part.shape == (len(model.mesh(body_with(model)).vertices),)
    assert part.max() < len(PART_NAMES)
    assert np.all(np.bincount(part, minlength=len(PART_NAMES)) > 0)


def test_anny_parts_are_anatomical(anny_model):
    """Each part's vertices lie around the matching joint of the rest body."""
    mesh = anny_model.mesh(body_with(anny_model, pose=np.zeros((22, 3)), yaw=0.0))
    for name in ("head", "left_knee", "right_elbow", "left_foot", "pelvis"):
        centre = mesh.vertices[anny_model.vertex_part == PART_NAMES.index(name)].mean(0)
        nearest = np.argmin(np.linalg.norm(mesh.joints - centre, axis=1))
        assert JOINT_NAMES[nearest] in (name, JOINT_NAMES[poses.JOINT_PARENTS[J[name]]],
                                        *[n for n in JOINT_NAMES
                                          if poses.JOINT_PARENTS[J[n]] == J[name]])
    hands = mesh.vertices[anny_model.vertex_part == PART_NAMES.index("left_hand")]
    assert hands[:, 0].min() > mesh.joints[J["left_elbow"], 0]


# --- SMPL-X backend against smplx itself ----------------------------------------------------

def test_smplx_matches_direct_smplx_forward(smplx_model, smplx_model_file):
    import smplx

    direct = smplx.SMPLX(str(smplx_model_file), num_betas=10, use_pca=False, batch_size=3,
                         flat_hand_mean=False, ext="npz")
    # The synthetic file is smaller than smplx's fixed extra-keypoint vertex ids (up to 9929);
    # point them at vertex 0: they only feed joints beyond the 22 compared here.
    direct.vertex_joint_selector.extra_joints_idxs.zero_()
    rng = np.random.default_rng(3)
    betas = torch.tensor(rng.normal(size=(3, 10)), dtype=torch.float32)
    pose = torch.tensor(rng.normal(0.0, 0.4, (3, 22, 3)), dtype=torch.float32)
    with torch.no_grad():
        out = direct(betas=betas, global_orient=pose[:, 0], body_pose=pose[:, 1:].reshape(3, 63))
        vertices, joints = smplx_model(betas, pose)
    c = torch.tensor(SMPLX_TO_BODY, dtype=torch.float32)
    assert torch.allclose(vertices, out.vertices @ c.T, atol=1e-6, rtol=0)
    assert torch.allclose(joints, out.joints[:, :22] @ c.T, atol=1e-6, rtol=0)


def test_smplx_missing_model_path_names_the_website():
    with pytest.raises(SmplxModelNotFoundError, match="smpl-x.is.tue.mpg.de") as error:
        make_body_model(BodyConfig(model="smplx"))
    assert isinstance(error.value, FileNotFoundError)
    assert "body.smplx.model_path" in str(error.value)


def test_smplx_missing_file_names_the_path(tmp_path):
    path = tmp_path / "nowhere" / "SMPLX_NEUTRAL.npz"
    with pytest.raises(FileNotFoundError) as error:
        make_body_model(BodyConfig(model="smplx", smplx={"model_path": path}))
    assert str(path) in str(error.value) and "smpl-x.is.tue.mpg.de" in str(error.value)


def test_smplx_folder_picks_gender_file(smplx_model_file):
    cfg = BodyConfig(model="smplx", smplx={"model_path": smplx_model_file.parent,
                                          "gender": "female"})
    with pytest.raises(FileNotFoundError, match="SMPLX_FEMALE.npz"):
        make_body_model(cfg)


def test_smplx_file_missing_keys_lists_them(tmp_path, smplx_model_file):
    data = dict(np.load(smplx_model_file))
    del data["posedirs"], data["hands_meanl"]
    path = tmp_path / "broken.npz"
    np.savez(path, **data)
    with pytest.raises(SmplxModelError) as error:
        make_body_model(BodyConfig(model="smplx", smplx={"model_path": path}))
    message = str(error.value)
    assert isinstance(error.value, ValueError)
    assert str(path) in message and "'posedirs'" in message and "'hands_meanl'" in message
    assert "'v_template'" not in message.split("found")[0]
    assert "smpl-x.is.tue.mpg.de" in message


def test_smplx_file_with_too_few_shape_columns(tmp_path, smplx_model_file):
    data = dict(np.load(smplx_model_file))
    data["shapedirs"] = data["shapedirs"][:, :, :10]
    path = tmp_path / "small.npz"
    np.savez(path, **data)
    with pytest.raises(SmplxModelError, match=r"shapedirs has shape .*>= 20"):
        make_body_model(BodyConfig(model="smplx", smplx={"model_path": path}))


def test_smplx_file_not_an_npz(tmp_path):
    path = tmp_path / "model.npz"
    path.write_bytes(b"not a model")
    with pytest.raises(SmplxModelError, match="not a readable SMPL-X npz"):
        make_body_model(BodyConfig(model="smplx", smplx={"model_path": path}))


# --- sampling, determinism, placement -------------------------------------------------------

def test_same_seed_same_body(model):
    a, b = (model.sample_body(np.random.default_rng(11)) for _ in range(2))
    assert a.to_dict() == b.to_dict()
    assert np.array_equal(model.mesh(a).vertices, model.mesh(b).vertices)
    assert model.sample_body(np.random.default_rng(12)).to_dict() != a.to_dict()


def test_body_sample_json_roundtrip(model):
    body = model.sample_body(np.random.default_rng(5))
    again = BodySample.from_dict(json.loads(json.dumps(body.to_dict())))
    assert again.to_dict() == body.to_dict()
    assert np.array_equal(model.mesh(again).vertices, model.mesh(body).vertices)


def test_bodies_stand_on_the_ground(model):
    bodies = [model.sample_body(np.random.default_rng(seed)) for seed in range(6)]
    for body, mesh in zip(bodies, model.meshes(bodies)):
        assert abs(mesh.vertices[:, 2].min()) < 1e-5, body.archetype
        assert np.abs(mesh.joints[0, :2]).max() < 1e-5
        assert mesh.joints[J["head"], 2] > mesh.joints[0, 2]


def test_batched_meshes_equal_single(model):
    bodies = [model.sample_body(np.random.default_rng(seed)) for seed in range(3)]
    for body, mesh in zip(bodies, model.meshes(bodies)):
        assert np.allclose(mesh.vertices, model.mesh(body).vertices, atol=1e-5)


@pytest.mark.parametrize("yaw", [0.0, np.pi / 2, 2.0])
def test_yaw_turns_the_body_about_z(model, yaw):
    """At yaw 0 the body faces -Y (its left is +X); yaw turns that about +Z."""
    mesh = model.mesh(body_with(model, pose=np.zeros((22, 3)), yaw=yaw))
    left = mesh.joints[J["left_hip"]] - mesh.joints[J["right_hip"]]
    assert np.allclose(left[:2] / np.linalg.norm(left[:2]), [np.cos(yaw), np.sin(yaw)], atol=0.05)


# Single-joint rotations (SMPL-X convention) and the body-frame direction (x left, y back,
# z up) the moved segment must then point along, in both backends.
ANATOMY = [
    ({"left_shoulder": (0, 0, -80)}, ("left_shoulder", "left_elbow"), (0, 0, -1)),
    ({"left_shoulder": (0, -80, 0)}, ("left_shoulder", "left_elbow"), (0, -1, 0)),
    ({"right_shoulder": (0, 80, 0)}, ("right_shoulder", "right_elbow"), (0, -1, 0)),
    ({"left_elbow": (0, -90, 0)}, ("left_elbow", "left_wrist"), (0, -1, 0)),
    ({"right_elbow": (0, 90, 0)}, ("right_elbow", "right_wrist"), (0, -1, 0)),
    ({"left_hip": (-90, 0, 0)}, ("left_hip", "left_knee"), (0, -1, 0)),
    ({"right_knee": (90, 0, 0)}, ("right_knee", "right_ankle"), (0, 1, 0)),
    ({"left_hip": (0, 0, 60)}, ("left_hip", "left_knee"), (0.87, 0, -0.5)),
    ({"spine1": (60, 0, 0)}, ("spine3", "neck"), (0, -0.87, 0.5)),
]


@pytest.mark.parametrize("joint_deg, segment, direction", ANATOMY)
def test_poses_move_limbs_anatomically(model, joint_deg, segment, direction):
    with torch.no_grad():
        _, joints = model(model.shape_tensor([body_with(model).shape]),
                          torch.tensor(pose_of(**joint_deg)[None], dtype=torch.float32))
    a, b = joints[0, J[segment[0]]].numpy(), joints[0, J[segment[1]]].numpy()
    assert np.dot((b - a) / np.linalg.norm(b - a), direction) > 0.85


# --- procedural poses -----------------------------------------------------------------------

@pytest.mark.parametrize("kind, noise_deg", [("archetype", 8.0), ("archetype", 40.0), ("composed", 12.0),
                                             ("blend", 12.0), ("continuous", 12.0)])
def test_procedural_poses_within_limits(kind, noise_deg):
    source = poses.ProceduralPoses(PoseConfig(mix={kind: 1.0}, noise_deg=noise_deg))
    rng = np.random.default_rng(0)
    low, high = np.deg2rad(poses.LIMITS_DEG[..., 0]), np.deg2rad(poses.LIMITS_DEG[..., 1])
    names = []
    for _ in range(600 if kind == "archetype" else 100):
        pose, name, motion = source.sample(rng)
        assert pose.shape == (22, 3) and motion is None
        assert np.all(pose >= low - 1e-12) and np.all(pose <= high + 1e-12)
        assert not poses.self_intersects(pose)
        names.append(name)
    if kind == "archetype":
        assert set(names) == set(ARCHETYPE_NAMES)
    else:  # every draw of the kind, or (rarely) the fallback: the archetype carrying the body
        marker = {"composed": "+", "blend": "~", "continuous": "free:"}[kind]
        fallbacks = [name for name in names if marker not in name]
        assert set(fallbacks) <= set(ARCHETYPE_NAMES) and len(fallbacks) <= 10, fallbacks


def test_the_mix_sets_how_often_each_kind_is_drawn():
    source = poses.ProceduralPoses(PoseConfig(mix={"archetype": 1.0, "composed": 1.0, "continuous": 2.0}))
    rng = np.random.default_rng(1)
    labels = [source.sample(rng)[1] for _ in range(400)]
    free = sum(label.startswith("free:") for label in labels)
    composed = sum("+" in label for label in labels)
    assert 160 < free < 240 and 70 < composed < 130
    assert not any("~" in label and not label.startswith("free:") for label in labels)  # no blend


@pytest.mark.parametrize("centre, limits", [
    (0.0, (-1.0, 1.0)),  # the middle of the limits: the continuous poses' arms and trunk
    (0.4, (-1.0, 1.0)),  # off the middle, within the limits: their legs (a <= 0 <= b always)
    (0.5, (0.6, 2.0)),  # an interval right of the mean (mirrored)
    (-1.0, (-1.2, -1.1)),  # left of the mean, in its tail
    (3.0, (-4.0, -3.9)),  # 200 standard deviations out: a linear-space CDF is 0 at both ends
    (-3.0, (3.9, 4.0)),  # the same on the right (mirrored)
])
def test_continuous_joint_angles_follow_the_truncated_normal(centre, limits):
    """Each draw is the truncated normal's quantile of one uniform (scipy.stats.truncnorm.ppf
    of the same uniforms, to 1e-9 of the limits' range), inside the limits."""
    from scipy import stats

    draw = poses._truncated_normals(np.array([[centre]]), 0.35, np.array([[limits]]))
    x = np.array([draw(np.random.default_rng(seed))[0, 0] for seed in range(300)])
    u = np.array([np.random.default_rng(seed).uniform(size=(1, 1))[0, 0] for seed in range(300)])
    scale = 0.35 * (limits[1] - limits[0])
    a, b = (limits[0] - centre) / scale, (limits[1] - centre) / scale
    expected = stats.truncnorm.ppf(u, a, b, loc=centre, scale=scale)
    assert limits[0] <= x.min() and x.max() <= limits[1]
    np.testing.assert_allclose(x, expected, rtol=0, atol=1e-9 * (limits[1] - limits[0]))


def test_the_nine_archetype_presets_draw_as_they_always_did():
    """cpu-study and far-study (the shipped models' data) keep their poses exactly: the sum of
    their first 50 draws (seed 3) as the sampler before the larger pose space gave it."""
    from bedlamcc.config.dataset import load_config

    for preset in ("cpu-study", "far-study"):
        source = poses.make_pose_source(load_config(preset).body.pose)
        rng = np.random.default_rng(3)
        draws = [source.sample(rng) for _ in range(50)]
        assert float(np.sum([d[0] for d in draws])) == pytest.approx(NINE_ARCHETYPES_SUM_50, rel=0, abs=1e-9)
        assert {d[1] for d in draws} <= set(NINE_ARCHETYPES)


def test_the_key_order_of_a_config_changes_no_draw():
    """A dataset's config.yaml is stored with sorted keys; read back it must draw the same poses."""
    given = PoseConfig(mix={"continuous": 0.5, "archetype": 0.3, "blend": 0.2},
                       archetypes={"waving": 1.0, "standing": 2.0, "lunge": 1.0})
    reordered = PoseConfig(mix=dict(sorted(given.mix.items())), archetypes=dict(sorted(given.archetypes.items())))
    draws = []
    for cfg in (given, reordered):
        source, rng = poses.ProceduralPoses(cfg), np.random.default_rng(5)
        draws.append([source.sample(rng) for _ in range(20)])
    assert [d[1] for d in draws[0]] == [d[1] for d in draws[1]]
    assert all(np.array_equal(a[0], b[0]) for a, b in zip(*draws))


def test_standing_archetypes_stand_and_a_leaning_body_falls():
    for name, support in SUPPORT.items():
        if support == "feet":
            assert poses.stands_balanced(archetype_pose(name)), name
    leaning = pose_of(pelvis=(40, 0, 0))  # tipped forward with straight legs: the body is ahead of the feet
    assert not poses.stands_balanced(leaning)
    on_a_knee = archetype_pose("kneeling_one")  # its lowest point is a knee, not a foot
    assert not poses.stands_balanced(on_a_knee)


def test_an_unbalanced_draw_is_redrawn_with_balance_only():
    heavy = {"mix": {"archetype": 1.0}, "archetypes": {"lunge": 1.0}, "noise_deg": 25.0, "max_tries": 50}
    for balance in (True, False):
        source = poses.ProceduralPoses(PoseConfig(**heavy, balance=balance))
        rng = np.random.default_rng(0)
        standing = [poses.stands_balanced(source.sample(rng)[0]) for _ in range(60)]
        assert all(standing) if balance else not all(standing)


def test_the_larger_pose_space_is_three_times_further_from_its_train_poses():
    """Median nearest-neighbour PA-MPJPE from test to train poses (smaller sets than the README's
    500 / 2,000, so both distances are larger): the paper preset against the nine archetypes."""
    from bedlamcc.config.dataset import load_config
    from bedlamcc.inspect.pose_diversity import nearest_neighbour_pa_mpjpe

    medians = {}
    for preset in ("paper", "cpu-study"):
        source = poses.make_pose_source(load_config(preset).body.pose)
        rng = np.random.default_rng(0)
        draws = np.array([source.sample(rng)[0] for _ in range(700)])
        medians[preset] = float(np.median(nearest_neighbour_pa_mpjpe(draws[:100], draws[100:])))
    assert medians["paper"] >= 3.0 * medians["cpu-study"], medians


def test_limits_are_mirror_symmetric_and_ordered():
    limits = poses.LIMITS_DEG
    assert np.all(limits[..., 0] < limits[..., 1])
    mirrored = poses.mirror_pose(limits[..., 0])
    assert np.allclose(np.minimum(mirrored, poses.mirror_pose(limits[..., 1])), limits[..., 0])


@pytest.mark.parametrize("name", ARCHETYPE_NAMES)
def test_archetypes_are_valid(name):
    for pose in (archetype_pose(name), poses.mirror_pose(archetype_pose(name))):
        assert np.array_equal(poses.clip_to_limits(pose), pose)
        assert not poses.self_intersects(pose)


def test_self_intersection_detects_a_hand_in_the_chest():
    hand_in_chest = pose_of(left_shoulder=(0, -90, 0), left_elbow=(0, -150, 0))
    assert poses.self_intersects(hand_in_chest)
    crossed_legs = pose_of(left_hip=(0, 0, -30), right_hip=(0, 0, 30))
    assert poses.self_intersects(crossed_legs)
    assert not poses.self_intersects(poses.archetype_pose("standing"))


def test_archetype_weights_select_archetypes():
    source = poses.ProceduralPoses(PoseConfig(archetypes={"waving": 1.0}, mix={"archetype": 1.0}))
    rng = np.random.default_rng(0)
    assert {source.sample(rng)[1] for _ in range(10)} == {"waving"}


# --- configuration ----------------------------------------------------------------------------

@pytest.mark.parametrize("section, values", [
    (AnnyConfig, {"age": (0.9, 0.8)}),
    (AnnyConfig, {"weight": (0.0, 1.5)}),
    (AnnyConfig, {"female_probability": -0.1}),
    (AnnyConfig, {"eyes": (0, 1)}),
    (PoseConfig, {"noise_deg": 90.0}),
    (PoseConfig, {"archetypes": {"moonwalk": 1.0}}),
    (PoseConfig, {"mix": {"random": 1.0}}),
    (PoseConfig, {"mix": {"continuous": 0.0}}),
    (PoseConfig, {"archetypes": {"standing": 0.0}}),
    (PoseConfig, {"source": "motion"}),
])
def test_config_rejects_bad_values(section, values):
    with pytest.raises(ValidationError):
        section(**values)


def test_anny_shape_follows_config(anny_model):
    cfg = AnnyConfig(female_probability=1.0, age=(0.8, 0.8), height=(0.3, 0.4))
    model = type(anny_model)(cfg, anny_model.pose_source)
    gender, shape = model.sample_shape(np.random.default_rng(0))
    assert gender == "female" and shape["gender"] >= 1.0 - cfg.gender_spread
    assert shape["age"] == 0.8 and 0.3 <= shape["height"] <= 0.4
    assert set(shape) == set(model.phenotype_labels)


# --- motion files -----------------------------------------------------------------------------

def _amass_file(path, frames=5, heading_deg=40.0):
    """An AMASS-like npz: Z-up world (upright root = +90 deg about x, then a heading)."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(1)
    poses_ = rng.normal(0.0, 0.2, (frames, 165))
    root = Rotation.from_euler("z", heading_deg, degrees=True) * Rotation.from_euler("x", 90, degrees=True)
    tilt = Rotation.from_rotvec(rng.normal(0.0, 0.05, (frames, 3)))
    poses_[:, :3] = (root * tilt).as_rotvec()
    np.savez(path, poses=poses_, trans=np.zeros((frames, 3)), betas=np.zeros(16), gender="male")
    return poses_


def test_amass_motion_is_made_upright(tmp_path):
    from scipy.spatial.transform import Rotation

    raw = _amass_file(tmp_path / "walk.npz")
    motion = load_motion(tmp_path / "walk.npz")
    assert motion.shape == (5, 22, 3)
    assert np.allclose(motion[:, 1:], raw[:, 3:66].reshape(5, 21, 3))
    root = Rotation.from_rotvec(motion[:, 0])
    assert np.all(root.apply([0.0, 1.0, 0.0])[:, 1] > 0.95)   # upright in SMPL-X's Y-up
    forward = root.apply([0.0, 0.0, 1.0])
    assert np.allclose(forward[:, 0], 0.0, atol=1e-9)          # heading removed


def test_bedlam_label_motion(tmp_path):
    pose_world = np.random.default_rng(2).normal(0.0, 0.1, (4, 165))
    np.savez(tmp_path / "labels.npz", pose_world=pose_world, shape=np.zeros((4, 11)))
    motion = load_motion(tmp_path / "labels.npz")
    assert motion.shape == (4, 22, 3)
    assert np.allclose(motion[:, 1:], pose_world[:, 3:66].reshape(4, 21, 3))


def test_unknown_motion_format_names_file_and_keys(tmp_path):
    path = tmp_path / "mystery.npz"
    np.savez(path, joints=np.zeros((3, 22, 3)), fps=30)
    with pytest.raises(MotionFormatError) as error:
        load_motion(path)
    assert str(path) in str(error.value) and "['fps', 'joints']" in str(error.value)
    np.savez(path, poses=np.zeros((3, 72)))
    with pytest.raises(MotionFormatError, match=r"\(3, 72\)"):
        load_motion(path)


def test_motion_source_drives_both_backends(tmp_path, anny_model, smplx_model_file):
    _amass_file(tmp_path / "a.npz", frames=3)
    _amass_file(tmp_path / "b.npz", frames=4)
    files = [tmp_path / "a.npz", tmp_path / "b.npz"]
    source = MotionPoses(files)
    seen = set()
    rng = np.random.default_rng(0)
    for _ in range(60):
        pose, archetype, motion = source.sample(rng)
        assert archetype == "motion"
        assert np.array_equal(pose, load_motion(motion["file"])[motion["frame"]])
        seen.add((motion["file"], motion["frame"]))
    assert len(seen) == 7
    for cfg in (BodyConfig(pose={"source": "motion", "motion_files": files}),
                BodyConfig(model="smplx", smplx={"model_path": smplx_model_file},
                           pose={"source": "motion", "motion_files": files})):
        model = make_body_model(cfg)
        body = model.sample_body(np.random.default_rng(0))
        assert body.archetype == "motion" and body.motion["file"] in map(str, files)
        assert abs(model.mesh(body).vertices[:, 2].min()) < 1e-5


# --- mesh utilities ---------------------------------------------------------------------------

def test_camera_clearance_sign(anny_model):
    mesh = anny_model.mesh(body_with(anny_model, pose=poses.archetype_pose("standing"), yaw=0.0))
    faces = anny_model.faces
    assert camera_clearance(mesh, faces, mesh.joints[J["spine2"]]) < -0.03   # inside the chest
    outside = mesh.joints[J["spine2"]] + [0.0, -1.0, 0.0]                   # 1 m in front
    clearance = camera_clearance(mesh, faces, outside)
    nearest_vertex = np.linalg.norm(mesh.vertices - outside, axis=1).min()
    assert 0.7 < clearance <= nearest_vertex + 1e-6
    near = mesh.vertices[np.argmin(mesh.vertices[:, 1])] + [0.0, -0.02, 0.0]  # 2 cm off the front
    assert 0.0 < camera_clearance(mesh, faces, near) <= 0.02 + 1e-6


def test_decimate_keeps_original_vertices(anny_model):
    mesh = anny_model.mesh(body_with(anny_model, pose=np.zeros((22, 3))))
    vertices, faces, index = decimate(mesh.vertices, anny_model.faces, 3000)
    assert 1500 <= len(faces) <= 3000 and faces.dtype == np.int32
    assert np.array_equal(vertices, mesh.vertices[index])
    assert faces.min() == 0 and faces.max() == len(vertices) - 1
    assert len(np.unique(anny_model.vertex_part[index])) >= 22


def test_export_mesh_roundtrip(tmp_path, smplx_model):
    import trimesh

    mesh = smplx_model.mesh(body_with(smplx_model))
    for suffix in (".ply", ".obj"):
        path = export_mesh(tmp_path / f"body{suffix}", mesh.vertices, smplx_model.faces)
        loaded = trimesh.load(path, process=False)
        assert np.allclose(loaded.vertices, mesh.vertices, atol=1e-5)
        assert len(loaded.faces) == len(smplx_model.faces)
    with pytest.raises(ValueError, match="ply or .obj"):
        export_mesh(tmp_path / "body.stl", mesh.vertices, smplx_model.faces)


def test_the_body_model_never_imports_warp_and_prints_nothing_of_it():
    """Anny's default skinning is an NVIDIA Warp kernel: importing Warp costs 0.5-0.7 s at every
    process start, compiling the kernel 3.7 s on a fresh machine, and on a CPU-only machine its
    native code prints a CUDA-driver warning. The body model skins with Anny's torch LBS, so a
    posed mesh neither imports Warp nor prints anything of it."""
    import subprocess
    import sys

    code = ("import sys, numpy as np; from bedlamcc.bodies import BodyConfig, make_body_model; "
            "m = make_body_model(BodyConfig()); m.mesh(m.sample_body(np.random.default_rng(0))); "
            "print(sorted(n for n in sys.modules if n.split('.')[0] == 'warp'))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "[]", result.stdout[-2000:]
    assert "Warp" not in result.stderr + result.stdout, result.stderr[-2000:]
