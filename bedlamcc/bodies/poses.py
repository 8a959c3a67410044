"""Procedural body poses: archetypes + noise, clipped to joint limits, self-intersection checked.

Conventions: SMPL-X poses, (22, 3) axis-angle vectors (radians), each joint's rotation
relative to its parent, in the SMPL-X body frame's axes (x: body's left, y: up, z: forward),
rest pose = SMPL-X's T-pose (arms horizontal, palms down). Signs worth knowing, for the left
side (the right side mirrors them: the y and z components change sign, x does not):

- spine, neck, head, pelvis: +x bends forward, +y turns to the left, +z leans to the right.
- hip: -x flexes (thigh forward), +z abducts; knee: +x flexes; ankle: +x plantar-flexes.
- collar: +z elevates; shoulder: -z lowers the arm, -y swings it forward, -x rotates it
  externally; elbow: -y flexes; wrist: -z flexes (towards the palm).

Joint limits (``LIMITS_DEG``) bound each axis-angle component separately, in degrees; they
are a cheap anatomical envelope (per-joint ranges of motion from the clinical literature,
widened where SMPL-X's T-pose rest offsets the range). The self-intersection test is a capsule
skeleton on ``REST_JOINTS`` (a fixed adult SMPL-X-like skeleton): forearms and hands against
the torso, head, thighs and the other arm, and the legs against each other; a pose is
rejected when two capsules overlap by more than ``PENETRATION_RATIO`` of the thinner radius.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial import Delaunay, QhullError
from scipy.spatial.transform import Rotation
from scipy.special import log_ndtr, ndtri_exp

from bedlamcc.bodies.archetypes import MIRROR_SIGN, SUPPORT, archetype_pose
from bedlamcc.config.body import ARCHETYPE_NAMES, POSE_KINDS
from bedlamcc.skeleton import JOINT_NAMES, JOINT_PARENTS

if TYPE_CHECKING:
    from bedlamcc.config.body import PoseConfig

_J = {name: i for i, name in enumerate(JOINT_NAMES)}
MIRROR_INDEX = np.array([_J[n.replace("left", "@").replace("right", "left").replace("@", "right")]
                         for n in JOINT_NAMES])
"""Joint permutation swapping left and right."""
_RIGHT = np.array([n.startswith("right_") for n in JOINT_NAMES])


def mirror_pose(pose: np.ndarray) -> np.ndarray:
    """The left-right mirror image of a (22, 3) axis-angle pose."""
    return pose[MIRROR_INDEX] * MIRROR_SIGN


def _per_joint(table: dict[str, np.ndarray]) -> np.ndarray:
    """(22, ...) array from a table of centre and left joints, each right joint copying its
    left twin (callers mirror what needs mirroring)."""
    out = {}
    for name, value in table.items():
        out[name] = np.asarray(value, float)
        if name.startswith("left_"):
            out[name.replace("left_", "right_")] = out[name]
    return np.stack([out[name] for name in JOINT_NAMES])


# --- limits ---------------------------------------------------------------------------------

_LIMITS_LEFT_DEG = {   # (x, y, z) component ranges, degrees
    "pelvis": [(-95, 95), (-45, 45), (-95, 95)],   # global tilt: lying on the back, front or side
    "spine1": [(-25, 45), (-30, 30), (-25, 25)],
    "spine2": [(-25, 45), (-30, 30), (-25, 25)],
    "spine3": [(-25, 45), (-30, 30), (-25, 25)],
    "neck": [(-45, 50), (-50, 50), (-35, 35)],
    "head": [(-35, 40), (-45, 45), (-30, 30)],
    "left_hip": [(-130, 30), (-45, 45), (-30, 60)],
    "left_knee": [(-5, 150), (-10, 10), (-10, 10)],
    "left_ankle": [(-35, 55), (-25, 25), (-25, 25)],
    "left_foot": [(-45, 20), (-10, 10), (-10, 10)],
    "left_collar": [(-20, 20), (-25, 15), (-15, 30)],
    "left_shoulder": [(-100, 80), (-130, 45), (-95, 100)],
    "left_elbow": [(-60, 60), (-150, 5), (-15, 15)],
    "left_wrist": [(-45, 45), (-35, 35), (-70, 70)],
}


def _limits() -> np.ndarray:
    """(22, 3, 2) [low, high] limits in degrees; right joints mirror the left ones."""
    limits = _per_joint(_LIMITS_LEFT_DEG)
    limits[_RIGHT, 1:] = -limits[_RIGHT, 1:, ::-1]
    return limits


LIMITS_DEG = _limits()
"""(22, 3, 2) per-joint, per-component [low, high] axis-angle limits, degrees."""
_LIMITS_RAD = np.deg2rad(LIMITS_DEG)


def clip_to_limits(pose: np.ndarray) -> np.ndarray:
    """``pose`` (22, 3) radians with each component clipped to ``LIMITS_DEG``."""
    return np.clip(pose, _LIMITS_RAD[..., 0], _LIMITS_RAD[..., 1])


# --- noise ----------------------------------------------------------------------------------

NOISE_SCALE = _per_joint({
    "pelvis": 0.3, "spine1": 0.4, "spine2": 0.4, "spine3": 0.4, "neck": 0.8, "head": 0.8,
    "left_hip": 0.6, "left_knee": 0.6, "left_ankle": 0.5, "left_foot": 0.4,
    "left_collar": 0.5, "left_shoulder": 0.8, "left_elbow": 1.0, "left_wrist": 1.0,
})[:, None]
"""(22, 1) per-joint multiplier of ``PoseConfig.noise_deg`` (the pelvis tilts least)."""


CONTINUOUS_SCALE = _per_joint({
    "pelvis": 1.0, "spine1": 0.6, "spine2": 0.6, "spine3": 0.6, "neck": 0.7, "head": 0.7,
    "left_hip": 1.0, "left_knee": 1.0, "left_ankle": 1.0, "left_foot": 1.0,
    "left_collar": 0.5, "left_shoulder": 1.0, "left_elbow": 1.0, "left_wrist": 1.0,
})[:, None]
"""(22, 1) per-joint multiplier of ``PoseConfig.continuous_spread`` (the spine bends least)."""


# --- self-intersection ----------------------------------------------------------------------

REST_JOINTS = _per_joint({
    "pelvis": (0.0, 0.0, 0.0), "spine1": (0.0, 0.11, -0.02), "spine2": (0.0, 0.24, 0.0),
    "spine3": (0.0, 0.30, 0.02), "neck": (0.0, 0.51, -0.02), "head": (0.0, 0.60, 0.03),
    "left_hip": (0.07, -0.09, 0.0), "left_knee": (0.10, -0.47, 0.0),
    "left_ankle": (0.10, -0.88, -0.04), "left_foot": (0.12, -0.94, 0.09),
    "left_collar": (0.07, 0.43, 0.0), "left_shoulder": (0.18, 0.44, -0.01),
    "left_elbow": (0.44, 0.42, -0.03), "left_wrist": (0.69, 0.42, -0.02),
})
"""(22, 3) approximate adult SMPL-X T-pose joints (metres, SMPL-X body frame, pelvis at 0)."""
REST_JOINTS[_RIGHT, 0] *= -1

# Extra capsule end points, rigidly attached to a joint: (joint, offset in its rest frame).
_TIPS = {"left_hand": ("left_wrist", (0.09, 0.0, 0.0)),
         "right_hand": ("right_wrist", (-0.09, 0.0, 0.0)),
         "head_top": ("head", (0.0, 0.14, 0.02))}
# Capsules: (name, start point, end point, radius in metres).
_CAPSULES = [
    ("torso", "pelvis", "spine3", 0.12), ("chest", "spine3", "neck", 0.11),
    ("skull", "head", "head_top", 0.09),
    *[(f"{s}_{seg}", f"{s}_{a}", f"{s}_{b}", r) for s in ("left", "right") for seg, a, b, r in (
        ("upperarm", "shoulder", "elbow", 0.045), ("forearm", "elbow", "wrist", 0.04),
        ("hand", "wrist", "hand", 0.035), ("thigh", "hip", "knee", 0.075),
        ("shin", "knee", "ankle", 0.05), ("foot", "ankle", "foot", 0.04))],
]
_CAPSULE_INDEX = {c[0]: i for i, c in enumerate(_CAPSULES)}
_RADIUS = np.array([c[3] for c in _CAPSULES])


def _pairs() -> np.ndarray:
    """(P, 2) capsule index pairs tested for intersection."""
    pairs = []
    for side, other in (("left", "right"), ("right", "left")):
        distal = [f"{side}_forearm", f"{side}_hand"]
        for a in distal:
            for b in ["torso", "chest", "skull", "left_thigh", "right_thigh",
                      f"{other}_forearm", f"{other}_hand"]:
                pairs.append((a, b))
        pairs.append((f"{side}_upperarm", "skull"))
    pairs += [(f"left_{a}", f"right_{b}") for a in ("thigh", "shin", "foot")
              for b in ("thigh", "shin", "foot")]
    unique = {tuple(sorted((_CAPSULE_INDEX[a], _CAPSULE_INDEX[b]))) for a, b in pairs}
    return np.array(sorted(unique))


_PAIRS = _pairs()
PENETRATION_RATIO = 0.6
"""A capsule overlap deeper than this fraction of the thinner radius is a self-intersection."""


def forward_kinematics(pose: np.ndarray, rest_joints: np.ndarray = REST_JOINTS
                       ) -> tuple[np.ndarray, np.ndarray]:
    """(22, 3) joint positions and (22, 3, 3) global rotations of ``pose`` on ``rest_joints``
    (SMPL-X body frame, pelvis at its rest position)."""
    local = Rotation.from_rotvec(pose).as_matrix()
    rotations = np.empty((22, 3, 3))
    positions = np.empty((22, 3))
    for j, parent in enumerate(JOINT_PARENTS):
        if parent < 0:
            rotations[j], positions[j] = local[j], rest_joints[j]
            continue
        rotations[j] = rotations[parent] @ local[j]
        positions[j] = positions[parent] + rotations[parent] @ (rest_joints[j] - rest_joints[parent])
    return positions, rotations


def _segment_distances(p1, q1, p2, q2) -> np.ndarray:
    """Distances between segments [p1, q1] and [p2, q2], each argument (P, 3)."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e = (d1 * d1).sum(-1), (d2 * d2).sum(-1)
    b, c, f = (d1 * d2).sum(-1), (d1 * r).sum(-1), (d2 * r).sum(-1)
    denom = np.maximum(a * e - b * b, 1e-12)
    s = np.clip((b * f - c * e) / denom, 0.0, 1.0)
    t = np.clip((b * s + f) / np.maximum(e, 1e-12), 0.0, 1.0)
    s = np.clip((b * t - c) / np.maximum(a, 1e-12), 0.0, 1.0)
    return np.linalg.norm(p1 + d1 * s[:, None] - p2 - d2 * t[:, None], axis=-1)


def _capsule_points(pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(C, 3) start and (C, 3) end points of the capsules of ``pose`` (SMPL-X body frame, m)."""
    positions, rotations = forward_kinematics(pose)
    points = {name: positions[i] for i, name in enumerate(JOINT_NAMES)}
    for tip, (joint, offset) in _TIPS.items():
        points[tip] = points[joint] + rotations[_J[joint]] @ np.asarray(offset)
    return np.array([points[c[1]] for c in _CAPSULES]), np.array([points[c[2]] for c in _CAPSULES])


def capsule_penetrations(pose: np.ndarray) -> np.ndarray:
    """Overlap depth / thinner radius of each tested capsule pair of ``pose`` (<= 0: apart)."""
    return _penetrations(*_capsule_points(pose))


def _penetrations(start: np.ndarray, end: np.ndarray) -> np.ndarray:
    i, j = _PAIRS[:, 0], _PAIRS[:, 1]
    distance = _segment_distances(start[i], end[i], start[j], end[j])
    return (_RADIUS[i] + _RADIUS[j] - distance) / np.minimum(_RADIUS[i], _RADIUS[j])


def self_intersects(pose: np.ndarray) -> bool:
    """Whether ``pose`` makes two body capsules overlap grossly (see the module docstring)."""
    return bool(np.any(capsule_penetrations(pose) > PENETRATION_RATIO))


# --- balance --------------------------------------------------------------------------------

SEGMENT_MASS = {"torso": 0.43, "chest": 0.10, "skull": 0.08, **{
    f"{side}_{segment}": mass for side in ("left", "right") for segment, mass in (
        ("upperarm", 0.028), ("forearm", 0.016), ("hand", 0.006), ("thigh", 0.10),
        ("shin", 0.0465), ("foot", 0.0145))}}
"""Mass fraction of each capsule (Dempster's segment table, rounded): the centre of mass is the
mass-weighted mean of the capsules' midpoints."""
_MASS = np.array([SEGMENT_MASS[c[0]] for c in _CAPSULES]) / sum(SEGMENT_MASS.values())
_FEET = {"left_foot", "right_foot", "left_shin", "right_shin"}
CONTACT_TOLERANCE = 0.10
"""Metres: capsule ends whose lowest surface point is this close to the lowest one carry the
body (a foot this high would reach the ground with a little more bend of its knee)."""
BALANCE_MARGIN = 0.08
"""Metres: how far the centre of mass may lie outside the contacts' hull on the ground."""


def _distance_to_hull(point: np.ndarray, hull_points: np.ndarray) -> float:
    """Distance (m) from a 2D ``point`` to the convex hull of ``hull_points`` (N, 2); 0 inside."""
    if len(hull_points) >= 3:
        try:
            if Delaunay(hull_points).find_simplex(point) >= 0:
                return 0.0
        except QhullError:  # collinear contacts: the segments below measure them
            pass
    a = hull_points[:, None]
    b = hull_points[None, :]
    ab = b - a
    t = np.clip(((point - a) * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-12), 0.0, 1.0)
    return float(np.linalg.norm(a + t[..., None] * ab - point, axis=-1).min())


def stands_balanced(pose: np.ndarray) -> bool:
    """Whether ``pose`` can stand on its own: its lowest points (within ``CONTACT_TOLERANCE``)
    are feet, and its centre of mass lies over them (within ``BALANCE_MARGIN`` of the hull on
    the ground, the x-z plane of the body frame, of the touching points and of every touching
    foot from heel (ankle) to toe)."""
    return _balanced(*_capsule_points(pose))


def _balanced(start: np.ndarray, end: np.ndarray) -> bool:
    ends = np.concatenate([start, end])
    lowest = ends[:, 1] - np.concatenate([_RADIUS, _RADIUS])
    touching = lowest < lowest.min() + CONTACT_TOLERANCE
    names = [c[0] for c in _CAPSULES] * 2
    if not all(name in _FEET for name, touch in zip(names, touching) if touch):
        return False
    feet = [i for i, name in enumerate(names[:len(_CAPSULES)]) if name.endswith("_foot")
            and (touching[i] or touching[i + len(_CAPSULES)])]
    support = np.concatenate([ends[touching], start[feet], end[feet]])  # a touching foot: heel to toe
    centre = (_MASS[:, None] * (start + end) / 2).sum(0)
    return _distance_to_hull(centre[[0, 2]], support[:, [0, 2]]) <= BALANCE_MARGIN


# --- sources --------------------------------------------------------------------------------

LOWER_BODY = np.array([name == "pelvis" or name.split("_", 1)[-1] in ("hip", "knee", "ankle", "foot")
                       for name in JOINT_NAMES])
"""Joints that carry the body (pelvis and legs); the others are the trunk, head and arms."""


def _slerp(a: np.ndarray, b: np.ndarray, t: float) -> np.ndarray:
    """Per-joint rotation ``t`` of the way from pose ``a`` to pose ``b`` (both (22, 3))."""
    ra, rb = Rotation.from_rotvec(a), Rotation.from_rotvec(b)
    return (ra * Rotation.from_rotvec(t * (ra.inv() * rb).as_rotvec())).as_rotvec()


class ProceduralPoses:
    """Draws (pose, label, None). A kind is drawn from ``cfg.mix`` (``POSE_KINDS``), then its base:

    - ``archetype``: an archetype by weight, mirrored with ``mirror_probability``; label its name.
    - ``composed``: the pelvis and legs of one archetype, the trunk, head and arms of another
      (each mirrored on its own); label ``legs+upper``.
    - ``blend``: a rotation-wise blend, U(0, 1) of the way, between two archetypes of the same
      support; label ``a~b``.
    - ``continuous``: every trunk, head and arm component drawn from a normal around the middle
      of its limits, std ``continuous_spread`` x the range; every leg component around a blend's
      (as ``blend``), std ``continuous_leg_spread`` x the range; both truncated at the limits;
      the pelvis the blend's; label ``free:a~b``.

    Gaussian noise (``noise_deg`` x ``NOISE_SCALE``) is added, the pose clipped to the limits,
    and redrawn up to ``max_tries`` times while it self-intersects or, with ``balance``, a pose
    on its feet does not stand (:func:`stands_balanced`); then the noise-free archetype (for the
    other kinds, the one carrying the body, under its own name) is used. With a single kind, no
    kind is drawn (the nine-archetype presets draw as they always did). Archetypes and kinds are
    drawn in their canonical order (``ARCHETYPE_NAMES``, ``POSE_KINDS``), whatever the config's
    key order."""

    def __init__(self, cfg: "PoseConfig") -> None:
        self.cfg = cfg
        # canonical order, not the config's key order (a YAML stored with sorted keys is the same config)
        self.names = [n for n in ARCHETYPE_NAMES if cfg.archetypes.get(n, 0) > 0]
        self.kinds = [k for k in POSE_KINDS if cfg.mix.get(k, 0) > 0]
        kind_weights = np.array([cfg.mix[k] for k in self.kinds], float)
        self.kind_probabilities = kind_weights / kind_weights.sum()
        self.noise_std = np.deg2rad(cfg.noise_deg) * NOISE_SCALE

    def sample(self, rng: np.random.Generator) -> tuple[np.ndarray, str, None]:
        kind = self.kinds[0] if len(self.kinds) == 1 else \
            self.kinds[rng.choice(len(self.kinds), p=self.kind_probabilities)]
        base, label, support, free = getattr(self, f"_{kind}")(rng)
        for _ in range(self.cfg.max_tries):
            pose = base + rng.normal(size=(22, 3)) * self.noise_std
            if free is not None:
                pose = free(rng, pose)
            pose = clip_to_limits(pose)
            if self._plausible(pose, support):
                return pose, label, None
        if kind == "archetype":
            return clip_to_limits(base), label, None
        name = label.split(":")[-1].split("~")[0].split("+")[0]  # the archetype carrying the body
        return archetype_pose(name), name, None

    def _plausible(self, pose: np.ndarray, support: str) -> bool:
        """Not self-intersecting and, where it matters, balanced (one forward kinematics)."""
        points = _capsule_points(pose)
        if np.any(_penetrations(*points) > PENETRATION_RATIO):
            return False
        return not (self.cfg.balance and support == "feet") or _balanced(*points)

    def _pick(self, rng: np.random.Generator, names: list[str] | None = None) -> tuple[np.ndarray, str]:
        """An archetype by weight (among ``names``), mirrored with ``mirror_probability``."""
        names = names or self.names
        weights = np.array([self.cfg.archetypes[n] for n in names], float)
        name = names[rng.choice(len(names), p=weights / weights.sum())]
        pose = archetype_pose(name)
        return (mirror_pose(pose) if rng.random() < self.cfg.mirror_probability else pose), name

    def _archetype(self, rng):
        pose, name = self._pick(rng)
        return pose, name, SUPPORT[name], None

    def _composed(self, rng):
        legs, legs_name = self._pick(rng)
        upper, upper_name = self._pick(rng)
        pose = np.where(LOWER_BODY[:, None], legs, upper)
        return pose, f"{legs_name}+{upper_name}", SUPPORT[legs_name], None

    def _blend(self, rng):
        a, a_name = self._pick(rng)
        same = [n for n in self.names if SUPPORT[n] == SUPPORT[a_name]]
        b, b_name = self._pick(rng, same)
        return _slerp(a, b, rng.random()), f"{a_name}~{b_name}", SUPPORT[a_name], None

    def _continuous(self, rng):
        legs, name, support, _ = self._blend(rng)
        upper = _truncated_normals(_LIMITS_RAD[~LOWER_BODY].mean(-1),
                                   self.cfg.continuous_spread * CONTINUOUS_SCALE[~LOWER_BODY],
                                   _LIMITS_RAD[~LOWER_BODY])
        leg_joints = LOWER_BODY & (np.arange(22) > 0)  # the pelvis (global tilt) keeps its noise
        lower = _truncated_normals(clip_to_limits(legs)[leg_joints], self.cfg.continuous_leg_spread,
                                   _LIMITS_RAD[leg_joints])

        def free(draw_rng: np.random.Generator, pose: np.ndarray) -> np.ndarray:
            pose = pose.copy()
            pose[~LOWER_BODY] = upper(draw_rng)
            pose[leg_joints] = lower(draw_rng)
            return pose
        base = legs.copy()
        base[~LOWER_BODY] = _LIMITS_RAD[~LOWER_BODY].mean(-1)
        return base, f"free:{name}", support, free


def _truncated_normals(centre: np.ndarray, spread, limits: np.ndarray):
    """``draw(rng)``: normals about ``centre`` (J, 3) with std ``spread`` (a number or (J, 1))
    x the range of ``limits`` (J, 3, 2), truncated at the limits (radians).

    The quantile of one uniform u per component, in log space: Phi(x) = (1 - u) Phi(a) +
    u Phi(b) for the interval [a, b] in standard units, or, for an interval right of the mean,
    the same for -x on [-b, -a] (where Phi is precise), so that far tails are drawn exactly:
    scipy.stats.truncnorm.ppf(u), without the ~0.5 s that importing scipy.stats costs every
    worker. The continuous poses' centres lie within their limits (a <= 0 <= b)."""
    low, high = limits[..., 0], limits[..., 1]
    scale = np.maximum(spread * (high - low), 1e-9)
    a, b = (low - centre) / scale, (high - centre) / scale
    mirrored = a > 0
    log_low, log_high = log_ndtr(np.where(mirrored, -a, a)), log_ndtr(np.where(mirrored, -b, b))

    def draw(rng: np.random.Generator) -> np.ndarray:
        u = rng.uniform(size=a.shape)
        with np.errstate(divide="ignore"):  # u = 0: log(u) = -inf, the term vanishes
            x = ndtri_exp(np.logaddexp(log_low + np.log1p(-u), log_high + np.log(u)))
        return centre + scale * np.clip(np.where(mirrored, -x, x), a, b)
    return draw


def make_pose_source(cfg: "PoseConfig"):
    """The pose source of ``cfg``: ``ProceduralPoses`` or ``motion.MotionPoses``; each has
    ``sample(rng) -> (pose (22, 3) radians, archetype, motion dict or None)``."""
    if cfg.source == "motion":
        from bedlamcc.bodies.motion import MotionPoses  # lazy: scipy and zip reading, motion files only

        return MotionPoses(cfg.motion_files, fps=cfg.motion_fps)
    return ProceduralPoses(cfg)
