"""The heatmap network as a task of the shared loop: one parameter group "net" (``optim.lr``),
loss = the squared heatmap error summed over pixels, averaged over joints and batch
(``loss_heatmap``)."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
from torch import nn

from blade.data.sources import SampleSource
from blade.keypoints.config import (
    KeypointOptimConfig,
    KeypointTrainConfig,
    load_keypoint_config,
    validate_keypoint_config,
)
from blade.keypoints.data import KeypointStream
from blade.keypoints.net import HeatmapNet


def heatmap_loss(prediction: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """(B, J, h, w) each -> 0-d mean over (B, J) of the per-map sum of squared errors."""
    return (prediction.float() - target).square().sum((-1, -2)).mean()


class KeypointTask:
    name = "keypoints"
    loss_parts: tuple[str, ...] = ("loss_heatmap",)

    def load_config(self, config: str | Path | dict | KeypointTrainConfig,
                    overrides: list[str] | None = None) -> KeypointTrainConfig:
        return load_keypoint_config(config, overrides)

    def validate_config(self, data: dict[str, Any], source: str) -> KeypointTrainConfig:
        return validate_keypoint_config(data, source)

    def build_model(self, cfg: KeypointTrainConfig, load_weights: bool) -> nn.Module:
        return HeatmapNet(cfg.model)

    def param_groups(self, model: nn.Module, optim_cfg: KeypointOptimConfig) -> list[dict]:
        return [{"name": "net", "params": [p for p in model.parameters() if p.requires_grad], "lr": optim_cfg.lr}]

    def make_stream(self, source: SampleSource, split: str, cfg: KeypointTrainConfig, *, train: bool,
                    seed: int = 0, rank: int = 0, world_size: int = 1, start_batch: int = 0) -> KeypointStream:
        return KeypointStream(source, split, cfg.data, train=train, seed=seed, rank=rank, world_size=world_size,
                              start_batch=start_batch, model_cfg=cfg.model)

    def step(self, model: nn.Module, batch: dict, device: torch.device) -> tuple[torch.Tensor, dict]:
        loss = heatmap_loss(model(batch["image"].to(device)), batch["heatmaps"].to(device))
        return loss, {"loss_heatmap": loss.detach()}


KEYPOINTS = KeypointTask()
"""The registry's heatmap-network task (it needs nothing bound: no body model)."""
