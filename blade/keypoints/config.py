"""Training configuration of the 2D-joint heatmap network (:mod:`blade.keypoints.net`).

Presets in ``configs/train/``: ``keypoints-cpu`` (two CPU cores, minutes) and ``keypoints-tiny``
(tests). ``model``: ``width`` the channels of the first stage (doubled per stage),
``crop_size`` the square person crop (px), ``stride`` heatmap pixels per crop pixel; ``data``:
``bbox_scale`` (crop side / the mask box's longer side), ``sigma`` the target Gaussian's
standard deviation (heatmap px), ``crop_jitter``, ``rotation`` and ``augment`` (training only; a
mirrored crop swaps left and right joints; :class:`RotationConfig`). Units: pixels, degrees; lr
per optimiser step.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from pydantic import Field, model_validator

from bedlamcc.config.base import Strict
from blade.data.augment import AugmentConfig
from blade.data.crops import CropJitterConfig
from blade.data.stream import LoopDataConfig
from blade.training.run_config import LoopOptimConfig, RunConfig, load_run_config, validate_run_config


class KeypointModelConfig(Strict):
    width: int = Field(32, gt=0)
    crop_size: int = Field(128, gt=0)
    stride: int = Field(4, gt=0)

    @model_validator(mode="after")
    def _divisible(self) -> "KeypointModelConfig":
        if self.crop_size % 16 or self.stride not in (2, 4, 8):
            raise ValueError("crop_size must be a multiple of 16 and stride one of 2, 4, 8")
        return self

    @property
    def heatmap_size(self) -> int:
        return self.crop_size // self.stride


class RotationConfig(Strict):
    """In-plane rotation of training crops about their centre: with probability ``probability``
    by an angle drawn uniformly in [-``max_deg``, ``max_deg``] (degrees, counter-clockwise in the
    image), the joints rotated with it; off (``max_deg`` 0) by default, which draws nothing."""

    max_deg: float = Field(0.0, ge=0, le=180)
    probability: float = Field(0.5, ge=0, le=1)


class KeypointDataConfig(LoopDataConfig):
    bbox_scale: float = Field(1.25, ge=1.0)
    sigma: float = Field(1.5, gt=0)
    crop_jitter: CropJitterConfig = Field(default_factory=lambda: CropJitterConfig(enabled=True, shift=0.05))
    rotation: RotationConfig = Field(default_factory=RotationConfig)
    augment: AugmentConfig = Field(default_factory=AugmentConfig)


class KeypointOptimConfig(LoopOptimConfig):
    lr: float = Field(2e-3, gt=0)


class KeypointTrainConfig(RunConfig):
    name: str = "keypoints"
    model: KeypointModelConfig = Field(default_factory=KeypointModelConfig)
    data: KeypointDataConfig = Field(default_factory=KeypointDataConfig)
    optim: KeypointOptimConfig = Field(default_factory=KeypointOptimConfig)


def load_keypoint_config(config: str | Path | dict | KeypointTrainConfig,
                         overrides: list[str] | None = None) -> KeypointTrainConfig:
    return load_run_config(KeypointTrainConfig, config, overrides)


def validate_keypoint_config(data: dict[str, Any], source: str = "keypoint training config") -> KeypointTrainConfig:
    return validate_run_config(KeypointTrainConfig, data, source)
