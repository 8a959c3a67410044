"""``Predictor``: a body mesh and a full perspective camera for a photo of a person.

photo -> person mask (MediaPipe, or the user's) -> the photo's 2D joints -> Tz -> the body given
Tz -> the camera -> the mesh in camera coordinates.

- 2D joints (with a lifter or a joints' Tz network): MediaPipe's landmarks when they give at
  least :data:`MIN_JOINTS` joints, else the heatmap network's (``keypoints``) on the mask's crop
  when it does.
- Tz: from the joints' layout (``tz_joints``, :mod:`blade.pose.lift.depth`: no image, no
  intrinsics, so it carries over from renders to photos) when there are joints, else F^Tz on the
  mask's crop. ``tz_source`` says which.
- Body: the lifter (``lifter``) on the joints; otherwise, and without a lifter, the image
  F^pose. ``pose_source`` says which.
- Camera: with the lifter's body and 2D joints, perspective-n-point of the lifted 3D joints
  (:mod:`blade.camera.pnp`) with the layout's Tz and a lens prior (:func:`blade.camera.baselines.cliff_focal`) as priors;
  its Tz replaces the first one. Else, or with ``camera="silhouette"``, the silhouette solver
  (f, Tx, Ty at Tz).

The networks and the solver work on the photo downscaled to at most
``blade.wild.images.WORK_SIDE`` px; every result is given in the original photo's pixels.

Frames and units: OpenCV camera (x right, y down, z forward), metres, ``K`` in pixels with
pixel centres on integer coordinates; ``T`` the pelvis in camera coordinates; ``rotations``
(22, 3, 3) the joint rotations with row 0 the root orientation in the camera frame (SMPL-X
convention, ``blade.pose.targets``).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bedlamcc.errors import ConfigError
from bedlamcc.raster import project
from bedlamcc.skeleton import JOINT_NAMES
from blade.camera.baselines import cliff_focal
from blade.camera.pnp import solve_focal_translation
from blade.camera.solver import image_centre, solution_for, solve_camera
from blade.keypoints.detector import KeypointDetector
from blade.keypoints.joints import SOURCE_JOINTS
from blade.models.default import DEFAULT, default_checkpoint, optional_checkpoint
from blade.pose.inference import load_pose_model
from blade.pose.lift.depth import joints_tz, load_tz_joints
from blade.pose.lift.inference import load_lifter_model
from blade.training.devices import pick_device
from blade.tz.source import TzPredictor
from blade.wild.checks import run_checks
from blade.wild.images import ImageInputError, Photo, photo_from_array, read_photo, resize_mask
from blade.wild.landmarks import landmarks_to_joints

SCHEMA_VERSION = 1
"""Version of ``NAME.json``'s layout (:data:`SCHEMA_FILE`)."""
SCHEMA_FILE = Path(__file__).with_name("prediction.schema.json")
"""The JSON Schema of ``NAME.json`` (units, frames, joint names and order, rotation format)."""
MIN_PERSON_FRACTION = 0.01
"""A mask covering less of the image than this is "no person found / too small"."""
MIN_JOINTS = 5
"""Fewest of the 17 source joints a 2D source must give for the lifter and the joints' Tz to
use it (a head-and-shoulders portrait gives MediaPipe's head, neck, shoulders and an elbow)."""
CAMERAS = ("auto", "silhouette")
"""``auto``: the PnP camera of the lifted joints where there are a lifter and 2D joints, else
the silhouette solver at the predicted Tz; ``silhouette``: always the silhouette solver at the
predicted Tz (the joints' layout or F^Tz)."""
PRIOR_WEIGHT = 1.0
"""Weight of each prior (the layout's Tz, the lens) against the joints' perspective in the PnP
solve (:mod:`blade.camera.pnp`: 1 trusts a prior as much as all the joints together)."""
SOURCE_MASK = np.array([name in SOURCE_JOINTS for name in JOINT_NAMES])


@dataclass
class Prediction:
    """One photo's result (``to_json`` holds everything but the mesh arrays)."""

    name: str
    image_size: list[int]
    K: np.ndarray
    f_px: float
    T: np.ndarray
    tz: float
    shape: np.ndarray
    rotations: np.ndarray
    joints_cam: np.ndarray
    joints_2d: np.ndarray
    mask_iou_percent: float
    vertices_cam: np.ndarray = field(repr=False)
    faces: np.ndarray = field(repr=False)
    mask: np.ndarray = field(repr=False)
    body_model: str = "anny"
    seconds: float = 0.0
    warnings: list[str] = field(default_factory=list)
    pose_source: str = "image network"
    tz_source: str = "image F^Tz"
    checks: list[dict] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def failed_checks(self) -> list[dict]:
        return [check for check in self.checks if not check["ok"]]

    def summary_line(self) -> str:
        """One line: the camera, the fit, where the body came from and the failed checks."""
        fov = math.degrees(2 * math.atan(self.image_size[0] / (2 * self.f_px)))
        failed = self.failed_checks
        verdict = f"{len(failed)} check(s) failed: {', '.join(c['name'] for c in failed)}" if failed else "all checks passed"
        return (f"{self.name}: Tz {self.tz:.2f} m ({self.tz_source}), f {self.f_px:.0f} px ({fov:.0f} degrees), "
                f"mask IoU {self.mask_iou_percent:.0f} %, body from {self.pose_source}; {verdict}")

    def to_json(self) -> dict:
        """The ``NAME.json`` record, described by ``blade/wild/prediction.schema.json``."""
        return {"schema_version": SCHEMA_VERSION, "name": self.name, "image_size": self.image_size, "body_model": self.body_model,
                "K": self.K.tolist(), "f_px": self.f_px, "T": self.T.tolist(), "tz": self.tz,
                "shape": self.shape.tolist(), "rotations": self.rotations.tolist(),
                "joint_names": list(JOINT_NAMES), "joints_cam": self.joints_cam.tolist(), "joints_2d": self.joints_2d.tolist(),
                "mask_iou_percent": self.mask_iou_percent, "seconds": self.seconds,
                "warnings": self.warnings, "pose_source": self.pose_source, "tz_source": self.tz_source, "checks": self.checks,
                "notes": self.notes,
                "conventions": "OpenCV camera, metres; K in px of the original image (pixel "
                               "centres on integers); rotations: row 0 root in camera frame"}


class Predictor:
    """F^Tz + F^pose + the solver for photos. ``tz`` / ``pose``: checkpoint paths (None: the
    small default models shipped in ``blade/models/default``); ``lifter`` / ``keypoints`` /
    ``tz_joints``: a lifter, a heatmap-network and a joints' Tz checkpoint (``"default"``: the
    shipped one where there is one; None or ``"none"``: not used); ``camera``: :data:`CAMERAS`."""

    def __init__(self, tz: str | Path | None = None, pose: str | Path | None = None,
                 device: str = "cpu", segmenter=None, lifter: str | Path | None = DEFAULT,
                 keypoints: str | Path | None = DEFAULT, tz_joints: str | Path | None = DEFAULT,
                 camera: str = "auto"):
        self.device = pick_device(device)
        self.tz_path = Path(tz) if tz else default_checkpoint("tz")
        self.pose_path = Path(pose) if pose else default_checkpoint("pose")
        self.tz_model = TzPredictor(self.tz_path, self.device)
        self.pose_model = load_pose_model(self.pose_path, self.device)
        self.lifter_path, self.keypoints_path, self.tz_joints_path = (
            optional_checkpoint(value, task) for value, task in
            ((lifter, "lifter"), (keypoints, "keypoints"), (tz_joints, "tzjoints")))
        self.lifter = load_lifter_model(self.lifter_path) if self.lifter_path else None
        self.keypoints = KeypointDetector(self.keypoints_path) if self.keypoints_path else None
        self.tz_joints = load_tz_joints(self.tz_joints_path) if self.tz_joints_path else None
        if camera not in CAMERAS:
            raise ValueError(f"camera must be one of {CAMERAS}, got {camera!r}")
        self.camera = camera
        self._segmenter = segmenter

    @property
    def segmenter(self):
        if self._segmenter is None:
            from blade.wild.person_mask import MediaPipeSegmenter

            self._segmenter = MediaPipeSegmenter()
        return self._segmenter

    @property
    def wants_joints(self) -> bool:
        return self.lifter is not None or self.tz_joints is not None

    def predict(self, image, mask: np.ndarray | None = None, name: str = "image") -> Prediction:
        """``image``: a path or an (H, W, 3) uint8 RGB array; ``mask``: optional (H, W) bool
        person mask of the same size (else MediaPipe's). ImageInputError when no usable person."""
        photo = image if isinstance(image, Photo) else _as_photo(image, name)
        start = time.perf_counter()
        work_mask, landmarks, others = self._work_mask(photo, mask)
        joints = self._joints(photo, work_mask, landmarks) if self.wants_joints else None
        tz, tz_source = self._tz(photo, work_mask, joints)
        mesh, source = self._body(photo, joints, tz)
        faces = self.pose_model.body_model.faces
        camera = self._pnp(photo, mesh, joints, tz if tz_source != "image F^Tz" else None)
        if camera is not None and self.camera == "auto":
            prior = "" if tz_source == "image F^Tz" else f", {tz_source}"
            tz, tz_source = camera.tz, f"PnP of the lifted joints{prior} and a lens prior"
            solution = solution_for(mesh["vertices"], faces, work_mask, camera.f, camera.T,
                                    image_centre(*work_mask.shape))
        else:
            solution = solve_camera(mesh["vertices"], faces, work_mask, tz)
        result = self._result(photo, work_mask, solution, mesh, time.perf_counter() - start)
        result.pose_source, result.tz_source = source, tz_source
        uv, valid = joints[:2] if joints is not None else landmarks_to_joints(landmarks, photo.work.shape[1::-1])
        result.checks = run_checks(result, (uv + 0.5) / photo.scale - 0.5, valid)
        result.warnings = [check["message"] for check in result.failed_checks]
        if others:
            result.warnings.append(f"{others} other person(s) in the photo left out: only one person is "
                                   f"fitted (the one MediaPipe's landmarks are on)")
        return result

    def _joints(self, photo: Photo, work_mask: np.ndarray, landmarks):
        """(uv (22, 2) work-image px, valid (22,), source name) of the best 2D source giving at
        least MIN_JOINTS of the source joints, or None."""
        height, width = photo.work.shape[:2]
        uv, valid = landmarks_to_joints(landmarks, (width, height))
        if (valid & SOURCE_MASK).sum() >= MIN_JOINTS:
            return uv, valid, "MediaPipe joints"
        if self.keypoints is not None:
            uv, valid, _ = self.keypoints.image_joints(photo.work, work_mask)
            if (valid & SOURCE_MASK).sum() >= MIN_JOINTS:
                return uv, valid, "heatmap-network joints"
        return None

    def _tz(self, photo: Photo, work_mask: np.ndarray, joints) -> tuple[float, str]:
        """Tz (m) and where it came from (see the module docstring)."""
        if self.tz_joints is not None and joints is not None:
            return joints_tz(self.tz_joints, joints[0], joints[1] & SOURCE_MASK), f"layout of the {joints[2]}"
        return self.tz_model.crop_tz(photo.work, work_mask), "image F^Tz"

    def _pnp(self, photo: Photo, mesh: dict, joints, tz_prior: float | None):
        """The camera of the lifted 3D joints and the 2D joints (:mod:`blade.camera.pnp`), with
        the layout's Tz and :func:`blade.camera.baselines.cliff_focal` as priors; None without a lifter's body."""
        if self.lifter is None or joints is None:
            return None
        height, width = photo.work.shape[:2]
        uv, valid = joints[0], joints[1] & self.lifter.input_joints
        return solve_focal_translation(mesh["joints"], uv, valid, ((width - 1) / 2, (height - 1) / 2),
                                       tz_prior=tz_prior, prior_weight=PRIOR_WEIGHT,
                                       f_prior=cliff_focal(width, height), f_weight=PRIOR_WEIGHT)

    def _body(self, photo: Photo, joints, tz: float):
        """(mesh given Tz, where it came from): see the module docstring."""
        if self.lifter is not None and joints is not None:
            return self.lifter.predict(joints[0], joints[1], tz), f"lifter on {joints[2]}"
        if self.lifter is not None:
            return self.pose_model.predict(photo.work, tz), "image network (no 2D source found the joints)"
        return self.pose_model.predict(photo.work, tz), "image network"

    def _work_mask(self, photo: Photo, mask: np.ndarray | None) -> tuple[np.ndarray, np.ndarray | None, int]:
        """The person mask on the work image, MediaPipe's landmarks (None when MediaPipe did
        not run: the user's mask and no lifter, or it found nobody) and the other people it left out."""
        landmarks, others = None, 0
        if mask is not None:
            if mask.shape != photo.original.shape[:2]:
                raise ImageInputError(f"{photo.path}: mask is {mask.shape[1]}x{mask.shape[0]} px but "
                                      f"the photo is {photo.original.shape[1]}x{photo.original.shape[0]} px")
            work = resize_mask(mask, photo.work.shape[:2])
            if self.wants_joints:
                try:
                    landmarks = self.segmenter(photo.work).landmarks
                except ConfigError:  # no MediaPipe: the user's mask, and joints from --keypoints only
                    landmarks = None
        else:
            person = self.segmenter(photo.work)
            work, landmarks, others = person.mask, person.landmarks, person.others
        if work.mean() < MIN_PERSON_FRACTION:
            raise ImageInputError(f"{photo.path}: no person found (the person mask covers "
                                  f"{100 * work.mean():.2f} % of the image; at least "
                                  f"{100 * MIN_PERSON_FRACTION:g} % is needed)")
        return work, landmarks, others

    def _result(self, photo, work_mask, solution, mesh: dict, seconds: float) -> Prediction:
        s = photo.scale
        K = np.array(solution.K, np.float64)
        K[:2, :2] /= s
        K[:2, 2] = (K[:2, 2] + 0.5) / s - 0.5
        joints_cam = mesh["joints"] + solution.T
        notes = []
        touching = [side for side, edge in (("left", work_mask[:, 0]), ("right", work_mask[:, -1]),
                                            ("top", work_mask[0]), ("bottom", work_mask[-1]))
                    if edge.mean() > 0.1]
        if touching:  # the normal case at close range: recorded, not warned about
            notes.append(f"the person is cut off by the image border ({', '.join(touching)})")
        height, width = photo.original.shape[:2]
        return Prediction(
            name=photo.name, image_size=[width, height], K=K, f_px=float(K[0, 0]), T=solution.T,
            tz=float(solution.T[2]), shape=mesh["shape"], rotations=mesh["rotations"], joints_cam=joints_cam,
            joints_2d=project(joints_cam, K), mask_iou_percent=float(solution.iou),
            vertices_cam=mesh["vertices"] + solution.T, faces=self.pose_model.body_model.faces,
            mask=resize_mask(work_mask, (height, width)), body_model=self.pose_model.body_model.name,
            seconds=seconds, notes=notes)


def _as_photo(image, name: str) -> Photo:
    if isinstance(image, (str, Path)):
        return read_photo(Path(image))
    return photo_from_array(np.asarray(image), Path(name))
