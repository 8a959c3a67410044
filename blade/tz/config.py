"""Training configuration of F^Tz: YAML presets validated into pydantic models.

The sections extend those of :mod:`blade.training.run_config` (what the shared loop reads).

Presets live in ``configs/train/{name}.yaml`` (``tz-vits``: the paper's ViT-S at 518 px;
``tz-cpu``: a small model that trains on two CPU cores; ``tz-tiny``: tests). Units: metres for
depths, pixels for image sizes, learning rates per optimiser step. Unknown keys and bad values
raise ``ConfigError`` naming the key (same helpers and messages as the dataset config).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from pydantic import Field, field_validator, model_validator

from bedlamcc.config.base import Strict
from blade.data.augment import AugmentConfig
from blade.data.crops import CropJitterConfig  # noqa: F401  (a section of TzDataConfig, re-exported)
from blade.data.stream import LoopDataConfig
from blade.training.run_config import LoopOptimConfig, RunConfig, load_run_config, validate_run_config

PATCH_SIZE = 14  # DINOv2 patch size in pixels


class TzModelConfig(Strict):
    """TzNet architecture. Defaults are Depth Anything V2 Small (ViT-S/14, DPT neck 64 ch).

    ``out_indices``: the 4 backbone layers (1-based) whose tokens feed the DPT neck.
    ``backbone_image_size``: the input size the position embeddings are made for (px); other
    sizes interpolate them. ``pretrained``: local path to a Hugging Face model directory or to
    the official ``depth_anything_v2_vits.pth``; None trains from random initialisation.
    """

    hidden_size: int = Field(384, gt=0)
    num_layers: int = Field(12, gt=0)
    num_heads: int = Field(6, gt=0)
    mlp_ratio: int = Field(4, gt=0)
    out_indices: list[int] = Field(default_factory=lambda: [3, 6, 9, 12])
    neck_hidden_sizes: list[int] = Field(default_factory=lambda: [48, 96, 192, 384])
    fusion_hidden_size: int = Field(64, gt=0)
    backbone_image_size: int = Field(518, gt=0)
    interface_channels: int = Field(128, gt=0, description="conv interface width = decoder d_model")
    decoder_layers: int = Field(2, gt=0)
    decoder_heads: int = Field(4, gt=0)
    decoder_ffn: int = Field(512, gt=0)
    max_depth: float = Field(10.0, gt=0, description="metres; the output lies in (0, max_depth)")
    init_tz: float = Field(1.0, gt=0, description="metres; the prediction at initialisation")
    pretrained: str | None = None
    freeze_backbone: bool = False

    @model_validator(mode="after")
    def _consistent(self) -> "TzModelConfig":
        if len(self.out_indices) != 4 or len(self.neck_hidden_sizes) != 4:
            raise ValueError("out_indices and neck_hidden_sizes need 4 entries (one per DPT level)")
        if sorted(set(self.out_indices)) != self.out_indices or not 1 <= self.out_indices[0] <= self.out_indices[-1] <= self.num_layers:
            raise ValueError(f"out_indices must increase within [1, num_layers={self.num_layers}]")
        if self.hidden_size % self.num_heads:
            raise ValueError("hidden_size must be divisible by num_heads")
        if self.interface_channels % 4 or self.interface_channels % self.decoder_heads:
            raise ValueError("interface_channels must be divisible by 4 and by decoder_heads")
        if not 0 < self.init_tz < self.max_depth:
            raise ValueError("init_tz must lie in (0, max_depth)")
        return self


class TestTimeConfig(Strict):
    """Test-time averaging of F^Tz (evaluation and prediction, never training): Tz is the
    geometric mean of the predictions on the person crops of side ``box_scales`` × the longer
    mask-box side (empty: ``bbox_scale`` alone), each also mirrored when ``mirror``. Off by
    default (one crop, as in training)."""

    mirror: bool = False
    box_scales: list[float] = Field(default_factory=list, description="crop side / longer mask-box side, each >= 1")

    @field_validator("box_scales")
    @classmethod
    def _at_least_one(cls, value: list[float]) -> list[float]:
        if any(scale < 1.0 for scale in value):
            raise ValueError(f"each box scale must be >= 1 (the crop holds the whole mask), got {value}")
        return value

    @property
    def enabled(self) -> bool:
        return self.mirror or bool(self.box_scales)


class TzDataConfig(LoopDataConfig):
    """Person crops (plus the loading keys of LoopDataConfig: batch size per process, workers, ...)."""

    crop_size: int = Field(518, gt=0, description="px, a multiple of the patch size 14")
    bbox_scale: float = Field(1.25, ge=1.0, description="square crop side / longer mask-box side")
    augment: AugmentConfig = Field(default_factory=AugmentConfig)
    crop_jitter: CropJitterConfig = Field(default_factory=CropJitterConfig)
    test_time: TestTimeConfig = Field(default_factory=TestTimeConfig)

    @field_validator("crop_size")
    @classmethod
    def _patch_multiple(cls, value: int) -> int:
        if value % PATCH_SIZE:
            raise ValueError(f"must be a multiple of the patch size {PATCH_SIZE}")
        return value


class TzOptimConfig(LoopOptimConfig):
    """Peak learning rates of the two parameter groups "backbone" and "head" (the rest)."""

    lr_backbone: float = Field(5e-6, ge=0)
    lr_head: float = Field(5e-5, gt=0, description="neck, conv interface, decoder, output")


class TzLossConfig(Strict):
    """F^Tz's loss (:data:`blade.tz.losses.TZ_LOSSES`): ``relative`` mean |Tz - Tz_gt| / Tz_gt
    (BLADE's), or ``inverse_depth`` mean |1/Tz - 1/Tz_gt| (1/m, the E_1/Tz metric)."""

    kind: Literal["relative", "inverse_depth"] = "relative"


class TzTrainConfig(RunConfig):
    """One F^Tz training run (steps are optimiser steps)."""

    name: str = "tz"
    model: TzModelConfig = Field(default_factory=TzModelConfig)
    data: TzDataConfig = Field(default_factory=TzDataConfig)
    optim: TzOptimConfig = Field(default_factory=TzOptimConfig)
    loss: TzLossConfig = Field(default_factory=TzLossConfig)


def validate_tz_config(data: dict[str, Any], source: str = "training config") -> TzTrainConfig:
    """Validate a mapping; raises ConfigError with one line per problem, naming the key."""
    return validate_run_config(TzTrainConfig, data, source)


def load_tz_config(config: str | Path | TzTrainConfig | dict,
                      overrides: list[str] | None = None) -> TzTrainConfig:
    """A TzTrainConfig from a preset name, YAML path, mapping or TzTrainConfig, plus ``a.b=v`` overrides."""
    return load_run_config(TzTrainConfig, config, overrides)
