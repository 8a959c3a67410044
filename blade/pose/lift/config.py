"""Training configuration of the lifter (:mod:`blade.pose.lift.net`), validated YAML.

Presets in ``configs/train/``: ``lifter-cpu`` (both stages on two CPU cores) and
``lifter-tiny`` (tests). Sections beyond :class:`blade.training.run_config.RunConfig`:

- ``stage``: ``base`` (no Tz) or ``control`` (a ``base_checkpoint`` frozen, a trainable copy
  given Tz, see :mod:`blade.pose.lift.net`).
- ``tz_source``: the Tz the control stage trains with: ``gt`` or ``noisy:S`` (``Tz_gt (1 + S e)``,
  :mod:`blade.tz.source`); drawn examples have no image for F^Tz to look at.
- ``data``: ``dataset`` the generator config (preset name or YAML path) whose body and camera
  samplers draw the examples, ``pool_size`` the bodies drawn once per run (cameras are drawn
  afresh for every example), ``pool_seed`` their seed, ``pool_file`` where the pool is kept
  (default: ``body_pool.npz`` in the run folder; runs that name one file share one pool, which
  each reads if it holds their pool and otherwise draws and writes), and ``noise`` the 2D
  corruption (:class:`blade.pose.lift.joints2d.JointNoiseConfig`); ``detected`` (off unless
  set) adds rendered samples with a heatmap network's own 2D joints (:class:`DetectedConfig`).
- ``loss``: BLADE's weights (shape 1, pose 1, joints 5, vertices 5) and ``w_reproject``, an
  L1 between the predicted joints projected with the label camera and the clean 2D joints, both
  box-normalised (:mod:`blade.pose.lift.joints2d`), over the joints in the image.

Units: metres, radians, pixels; lr per optimiser step.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from pydantic import Field, field_validator, model_validator

from bedlamcc.config.base import Strict
from bedlamcc.skeleton import JOINT_NAMES
from blade.data.stream import LoopDataConfig
from blade.pose.config import PoseLossConfig
from blade.pose.lift.joints2d import SOURCE_JOINTS, JointNoiseConfig
from blade.training.run_config import LoopOptimConfig, RunConfig, load_run_config, validate_run_config
from blade.tz.source import parse_tz_source


class LiftModelConfig(Strict):
    """Width and depth of the trunk (residual MLP blocks), dropout, the Tz MLPs' hidden width;
    ``input_joints`` the joints the lifter is given (default: the 17 that every 2D source has,
    :data:`blade.keypoints.joints.SOURCE_JOINTS`; the others count as invalid whatever the
    source says); ``body_model`` / ``shape_dim`` are filled in from the dataset config."""

    width: int = Field(512, gt=0)
    input_joints: list[str] = Field(default_factory=lambda: list(SOURCE_JOINTS))
    blocks: int = Field(3, gt=0)
    dropout: float = Field(0.0, ge=0, lt=1)
    tz_hidden: int = Field(128, gt=0)
    body_model: Literal["anny", "smplx"] | None = None
    shape_dim: int | None = Field(None, gt=0)


    _known_joints = field_validator("input_joints")(classmethod(lambda cls, value: known_joints(value)))


def known_joints(value: list[str]) -> list[str]:
    """``value`` when it is a non-empty list of joint names (ValueError otherwise)."""
    unknown = sorted(set(value) - set(JOINT_NAMES))
    if unknown or not value:
        raise ValueError(f"unknown joints {unknown}; use names of {list(JOINT_NAMES)}")
    return value


class DetectedConfig(Strict):
    """Rendered samples whose input is a heatmap network's own 2D joints, uncorrupted (their
    errors are the detector's), pooled with the drawn examples (:mod:`blade.pose.lift.detected`):
    ``data`` the dataset folders (renders the network did not train on), ``split`` theirs,
    ``keypoints`` the heatmap checkpoint, ``repeat`` how many times each is served per pass over
    the pool, ``file`` where the detections are kept (default: ``detected.npz`` in the run folder),
    ``noise`` corruption on top of the detector's errors (default none; e.g. ``frame`` to cut
    detected bodies as portraits are, so that a cut body does not mean a near camera)."""

    data: list[str] = Field(min_length=1)
    split: str = "train"
    keypoints: str
    repeat: int = Field(1, gt=0)
    file: str | None = None
    noise: JointNoiseConfig = Field(default_factory=lambda: JointNoiseConfig(jitter=0, drop=0, limb_drop=0, outlier=0))

    @field_validator("data", mode="before")
    @classmethod
    def _one_or_several(cls, value):
        return [value] if isinstance(value, str) else value


class LiftDataConfig(LoopDataConfig):
    """Drawn examples (see the module docstring)."""

    dataset: str = "paper"
    pool_size: int = Field(16384, gt=0)
    pool_seed: int = 1000
    pool_file: str | None = None
    noise: JointNoiseConfig = Field(default_factory=JointNoiseConfig)
    detected: DetectedConfig | None = None


class LiftOptimConfig(LoopOptimConfig):
    """One peak learning rate for every trained parameter."""

    lr: float = Field(1e-3, gt=0)


class LiftLossConfig(PoseLossConfig):
    """BLADE's loss (:class:`blade.pose.config.PoseLossConfig`) plus the 2D reprojection term."""

    w_reproject: float = Field(1.0, ge=0)


class LiftTrainConfig(RunConfig):
    """One lifter training run (see the module docstring)."""

    name: str = "lifter"
    stage: Literal["base", "control"] = "base"
    base_checkpoint: str | None = None
    tz_source: str = "gt"
    model: LiftModelConfig = Field(default_factory=LiftModelConfig)
    data: LiftDataConfig = Field(default_factory=LiftDataConfig)
    optim: LiftOptimConfig = Field(default_factory=LiftOptimConfig)
    loss: LiftLossConfig = Field(default_factory=LiftLossConfig)

    @field_validator("tz_source")
    @classmethod
    def _tz_source_form(cls, value: str) -> str:
        if parse_tz_source(value, "tz_source", must_exist=False).kind not in ("gt", "noisy"):
            raise ValueError("the lifter trains on drawn examples (no image for F^Tz): use gt or noisy:S")
        return value

    @model_validator(mode="after")
    def _base_for_stage(self) -> "LiftTrainConfig":
        if self.stage == "base" and self.base_checkpoint is not None:
            raise ValueError("base_checkpoint is for stage control")
        if self.stage == "control" and self.base_checkpoint is None:
            raise ValueError("stage control needs base_checkpoint (a lifter checkpoint of stage base)")
        return self

    @property
    def uses_tz(self) -> bool:
        return self.stage == "control"


def load_lift_config(config: str | Path | dict | LiftTrainConfig,
                     overrides: list[str] | None = None) -> LiftTrainConfig:
    return load_run_config(LiftTrainConfig, config, overrides)


def validate_lift_config(data: dict[str, Any], source: str = "lifter training config") -> LiftTrainConfig:
    return validate_run_config(LiftTrainConfig, data, source)
