"""F^Tz and F^pose as the evaluation sees them: Tz and pelvis-relative meshes for decoded samples.

Sources: ``--tz`` is a Tz source (:mod:`blade.tz.source`: a F^Tz checkpoint, ``gt`` or ``noisy:S``;
or a ``tzjoints`` checkpoint, Tz from the layout of the ``--joints`` 2D joints);
``--pose`` a F^pose checkpoint (control or finetuned, run by :mod:`blade.pose.inference`; or a
lifter, :mod:`blade.pose.lift.inference`, given the 2D joints of ``--joints``) or ``gt``;
``--base-pose`` optionally the unconditioned base network (image or lifter); ``--mask`` the person mask
that F^Tz crops and the solver fits: ``gt`` (the rendered mask) or ``mediapipe`` (MediaPipe's
segmentation of the RGB, as on photos, :mod:`blade.wild.person_mask`). Every network runs in eval
mode, F^Tz on the CPU (as in every command), F^pose on ``device``, one sample at a time: kernels differ with the batch size in
the last float32 bits, and a resumed evaluation must score exactly as an uninterrupted one.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from bedlamcc.errors import ConfigError
from blade.metrics import mask_iou_percent
from blade.pose.inference import load_pose_model
from blade.pose.lift.data import per_sample
from blade.pose.lift.depth import joints_tz, load_tz_joints
from blade.pose.lift.inference import load_lifter_model
from blade.training.checkpoint import load_checkpoint
from blade.training.devices import pick_device
from blade.tz.source import parse_tz_source, tz_resolver
from blade.wild.landmarks import joint_source

MASK_SOURCES = ("gt", "mediapipe")
"""Where the person mask given to F^Tz and the solver comes from."""


def ground_truth_mesh(labels) -> tuple[np.ndarray, np.ndarray]:
    """The label mesh and joints, pelvis-relative in camera axes (m)."""
    T = np.asarray(labels.T, np.float64)
    vertices = labels.vertices_cam().astype(np.float64) - T
    joints = np.asarray(labels.joints_cam, np.float64) - T
    return vertices, joints


class Networks:
    """The evaluation's predictors (see the module docstring)."""

    def __init__(self, tz: str, pose: str, base_pose: str | None, body_model, device: str = "cpu",
                 mask: str = "gt", joints: str = "gt"):
        self.device = pick_device(device)
        self.tz_source = parse_tz_source(tz)
        self.pose = self.base = None
        self._joints_spec, self._joints_from = joints, None
        self.lifter_input = None  # the input joints of a lifter --pose
        self.resolve_tz = self._joints_tz(self.tz_source.path) if _is_tz_joints(self.tz_source) else \
            tz_resolver(self.tz_source)
        if pose != "gt":
            self.pose = self._mesh_model(_existing(pose, "--pose"), body_model)
            self.lifter_input = getattr(self.pose, "input_joints", None)
        if base_pose is not None:
            self.base = self._mesh_model(_existing(base_pose, "--base-pose"), body_model)
        if mask not in MASK_SOURCES:
            raise ConfigError(f"--mask {mask!r}: use one of {', '.join(MASK_SOURCES)}")
        self.mask_source, self._segmenter = mask, None
        self.body_model = body_model
        self.seconds = 0.0

    @property
    def has_pose_network(self) -> bool:
        return self.pose is not None

    @property
    def has_lifter(self) -> bool:
        """Whether ``--pose`` is a lifter (its 2D joints then give the PnP camera row)."""
        return self.lifter_input is not None

    def lifter_joints(self, sample: dict) -> tuple:
        """(uv, valid) the lifter ``--pose`` was given for ``sample`` (valid restricted to its
        input joints), or (None, None) without a lifter."""
        if self.lifter_input is None:
            return None, None
        uv, valid = self.joints_of(sample)
        return np.asarray(uv, np.float64), np.asarray(valid, bool) & self.lifter_input

    def person_masks(self, samples: list[dict]) -> tuple[list[np.ndarray], list[float]]:
        """(H, W) bool person masks of the ``--mask`` source and their IoU with the GT mask
        (percent). Where MediaPipe finds no person the GT mask is used instead and the IoU is 0,
        so no sample is dropped and the miss is counted. MediaPipe's time is network time."""
        gt = [np.asarray(s["seg"]) > 0 for s in samples]
        if self.mask_source == "gt":
            return gt, [100.0] * len(samples)
        if self._segmenter is None:
            from blade.wild.person_mask import MediaPipeSegmenter

            self._segmenter = MediaPipeSegmenter()
        found = self._timed(lambda: [self._segmenter(np.asarray(s["rgb"])).mask for s in samples])
        ious = [mask_iou_percent(m, g).item() if m.any() else 0.0 for m, g in zip(found, gt)]
        return [m if m.any() else g for m, g in zip(found, gt)], ious

    def predicted_tz(self, samples: list[dict], masks: list[np.ndarray] | None = None) -> np.ndarray:
        """(B,) Tz in metres from the ``--tz`` source; F^Tz crops the box of ``masks`` (default:
        the GT masks)."""
        masks = masks if masks is not None else [None] * len(samples)

        def run() -> np.ndarray:
            return np.array([self.resolve_tz(s, m) for s, m in zip(samples, masks)], np.float64)
        return self._timed(run) if self.tz_source.kind == "checkpoint" else run()

    def meshes(self, samples: list[dict], kind: str, tz: np.ndarray):
        """[(vertices (V, 3), joints (22, 3))] pelvis-relative in camera axes (m) for mesh
        ``kind`` ("pose", "base" or "gt"), the pose networks given ``tz`` (B,) metres."""
        if kind == "gt" or (kind == "pose" and self.pose is None):
            return [ground_truth_mesh(s["labels"]) for s in samples]
        model = self.pose if kind == "pose" else self.base
        meshes = self._timed(lambda: [model(s, float(tz[i])) for i, s in enumerate(samples)])
        return [(mesh["vertices"], mesh["joints"]) for mesh in meshes]

    def _joints_tz(self, path: Path):
        """``resolve(sample, mask) -> Tz`` of a ``tzjoints`` checkpoint on the ``--joints`` 2D joints."""
        model = load_tz_joints(path)
        return lambda sample, mask=None: joints_tz(model, *self.joints_of(sample))

    def joints_of(self, sample: dict) -> tuple[np.ndarray, np.ndarray]:
        """The ``--joints`` source's (uv, valid) of a sample, computed once per sample."""
        if self._joints_from is None:
            self._joints_from = per_sample(joint_source(self._joints_spec))
        return self._joints_from(sample)

    def _mesh_model(self, path: Path, body_model):
        """``predict(sample, tz) -> mesh dict`` of an image F^pose or a lifter checkpoint (the
        lifter given the 2D joints of ``--joints``, computed once per sample for every row)."""
        if load_checkpoint(path)["task"] != "lifter":
            model = load_pose_model(path, self.device, body_model)
            return lambda sample, tz: model.predict(sample["rgb"], tz)
        lifter = load_lifter_model(path, body_model)

        def predict(sample, tz):
            return lifter.predict(*self.joints_of(sample), tz)
        predict.input_joints = lifter.input_joints
        return predict

    def _timed(self, run):
        start = time.perf_counter()
        result = run()
        self.seconds += time.perf_counter() - start
        return result


def _is_tz_joints(source) -> bool:
    """Whether a Tz source is a checkpoint of Tz from the joints (task ``tzjoints``)."""
    return source.kind == "checkpoint" and load_checkpoint(source.path)["task"] == "tzjoints"


def _existing(text: str, option: str) -> Path:
    path = Path(text)
    if not path.is_file():
        raise ConfigError(f"{option} {text!r} is neither gt nor a checkpoint file")
    return path
