"""F^Tz and F^pose as the evaluation sees them: Tz and pelvis-relative meshes for decoded samples.

Sources: ``--tz`` is a F^Tz checkpoint, ``gt`` or ``noisy:S`` (Tz_gt (1 + S e), e ~ N(0, 1) seeded
by the sample index, at least 5 cm); ``--pose`` a F^pose checkpoint (control or finetuned) or
``gt``; ``--base-pose`` optionally the unconditioned base network. Every network runs in eval
mode on the CPU (or ``device``), one sample at a time: kernels differ with the batch size in
the last float32 bits, and a resumed evaluation must score exactly as an uninterrupted one.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import default_collate

from bedlamcc.errors import CheckpointError, ConfigError

MIN_NOISY_TZ = 0.05
"""Metres: a noisy Tz never goes below this."""


def parse_tz_spec(text: str) -> tuple[str, float | Path | None]:
    """``gt`` | ``noisy:S`` (S >= 0, finite) | a checkpoint path, checked here (ConfigError)."""
    if text == "gt":
        return "gt", None
    if text.startswith("noisy:"):
        try:
            sigma = float(text.split(":", 1)[1])
        except ValueError:
            sigma = float("nan")
        if not np.isfinite(sigma) or sigma < 0:
            raise ConfigError(f"--tz {text!r}: noisy:S needs a finite S >= 0 (relative noise)")
        return "noisy", sigma
    path = Path(text)
    if not path.is_file():
        raise ConfigError(f"--tz {text!r} is neither gt, noisy:S nor a checkpoint file")
    return "checkpoint", path


def ground_truth_mesh(labels) -> tuple[np.ndarray, np.ndarray]:
    """The label mesh and joints, pelvis-relative in camera axes (m)."""
    T = np.asarray(labels.T, np.float64)
    vertices = labels.vertices_cam().astype(np.float64) - T
    joints = np.asarray(labels.joints_cam, np.float64) - T
    return vertices, joints


class Networks:
    """The evaluation's predictors (see the module docstring)."""

    def __init__(self, tz: str, pose: str, base_pose: str | None, body_model, device: str = "cpu"):
        from blade.devices import pick_device

        self.device = pick_device(device)
        self.tz_kind, tz_value = parse_tz_spec(tz)
        self.sigma = tz_value if self.tz_kind == "noisy" else None
        self.tz_model = self.tz_cfg = None
        if self.tz_kind == "checkpoint":
            self.tz_model, self.tz_cfg = _load(tz_value, "tz", None, self.device)
        self.pose = self.base = None
        if pose != "gt":
            self.pose = _load(_existing(pose, "--pose"), "pose", body_model, self.device)
        if base_pose is not None:
            self.base = _load(_existing(base_pose, "--base-pose"), "pose", body_model, self.device)
        self.body_model = body_model
        self.seconds = 0.0

    @property
    def has_pose_network(self) -> bool:
        return self.pose is not None

    def predicted_tz(self, samples: list[dict]) -> np.ndarray:
        """(B,) Tz in metres from the ``--tz`` source."""
        gt = np.array([s["labels"].tz for s in samples], np.float64)
        if self.tz_kind == "gt":
            return gt
        if self.tz_kind == "noisy":
            noise = np.array([np.random.default_rng([7, int(s["labels"].index)]).standard_normal()
                              for s in samples])
            return np.maximum(MIN_NOISY_TZ, gt * (1.0 + self.sigma * noise))
        from blade.data import make_example
        from blade.tasks.tz import TZ

        def run():
            return np.array([TZ.predict(self.tz_model, default_collate([make_example(s, self.tz_cfg.data, None)]),
                                        self.device).item() for s in samples])

        return self._timed(run)

    def meshes(self, samples: list[dict], kind: str, tz: np.ndarray):
        """[(vertices (V, 3), joints (22, 3))] pelvis-relative in camera axes (m) for mesh
        ``kind`` ("pose", "base" or "gt"), the pose networks given ``tz`` (B,) metres."""
        if kind == "gt" or (kind == "pose" and self.pose is None):
            return [ground_truth_mesh(s["labels"]) for s in samples]
        model, cfg = self.pose if kind == "pose" else self.base
        return self._timed(lambda: [self._pose_forward(model, cfg, [sample], tz[i:i + 1])[0]
                                    for i, sample in enumerate(samples)])

    @torch.no_grad()
    def _pose_forward(self, model, cfg, samples, tz):
        from blade.pose_data import letterbox
        from blade.tasks.pose import PoseTask

        images = torch.stack([letterbox(s["rgb"], cfg.model.image_size)[0] for s in samples])
        task = PoseTask(self.body_model)
        batch = {"image": images, "tz_input": torch.as_tensor(tz, dtype=torch.float32)}
        out = task.forward(model, batch, self.device)
        vertices, joints = out["vertices"].double().cpu().numpy(), out["joints"].double().cpu().numpy()
        return list(zip(vertices, joints))

    def _timed(self, run):
        start = time.perf_counter()
        result = run()
        self.seconds += time.perf_counter() - start
        return result


def _existing(text: str, option: str) -> Path:
    path = Path(text)
    if not path.is_file():
        raise ConfigError(f"{option} {text!r} is neither gt nor a checkpoint file")
    return path


def _load(path: Path, task_name: str, body_model, device):
    """(model in eval mode on ``device``, its config) of a checkpoint of ``task_name``."""
    from blade.checkpoint import load_trained_model
    from blade.tasks import get_task

    task = get_task(task_name)
    if task_name == "pose":
        from blade.tasks.pose import PoseTask

        task = PoseTask(body_model)
    model, cfg = load_trained_model(path, task)
    if task_name == "pose":
        wanted = getattr(cfg.model, "body_model", None)
        if wanted is not None and wanted != body_model.name:
            raise CheckpointError(f"{path} predicts {wanted} bodies but the dataset was rendered "
                                  f"with {body_model.name}")
    return model.eval().to(device), cfg
