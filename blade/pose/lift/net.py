"""The lifter: 2D joints + visibility (+ Tz) -> body shape and pose, in BLADE's conditioning.

Input (:mod:`blade.pose.lift.joints2d`): ``joints_2d`` (B, 22, 2) box-normalised, ``visibility``
(B, 22) 0/1; ``tz`` (B,) metres. Output: :class:`blade.pose.net.PoseOutput` (shape, 6D and
matrices of the 22 rotations, row 0 the root in the camera frame), offsets from the same prior
as the image network's.

- :class:`BaseLifter` (stage ``base``): :class:`LiftTrunk` (an input layer and ``blocks``
  residual MLP blocks) and a :class:`blade.pose.net.PriorHead`. It ignores Tz.
- :class:`ControlLifter` (stage ``control``), ControlNet on joints: the frozen base; a
  trainable copy of its trunk whose input embedding gets the :class:`blade.pose.net.TzEncoder`
  features added; after every block a :class:`ZeroConnection` adds the copy's activation to
  the base's. The connections start at zero, so at step 0 the output is the base's for any Tz.
"""
from __future__ import annotations

import copy

import torch
from torch import nn

from bedlamcc.skeleton import JOINT_NAMES
from blade.pose.net import NUM_JOINTS, SHAPE_PRIOR, PoseOutput, PriorHead, TzEncoder, ZeroLinear

INPUT_FEATURES = NUM_JOINTS * 3
"""Per joint: normalised x, y and the visibility flag (0 for joints outside ``model.input_joints``)."""


def input_features(joints_2d: torch.Tensor, visibility: torch.Tensor, joint_mask: torch.Tensor) -> torch.Tensor:
    """(B, 22, 2), (B, 22), (22,) 0/1 joints the lifter uses -> (B, 66) network input."""
    visibility = visibility * joint_mask
    return torch.cat([joints_2d * visibility[..., None], visibility[..., None]], -1).flatten(1)


class ResidualBlock(nn.Module):
    """x + Linear(GELU(Linear(LayerNorm(x)))) with dropout, width W -> W."""

    def __init__(self, width: int, dropout: float):
        super().__init__()
        self.net = nn.Sequential(nn.LayerNorm(width), nn.Linear(width, width), nn.GELU(),
                                 nn.Dropout(dropout), nn.Linear(width, width))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.net(x)


class LiftTrunk(nn.Module):
    """Input layer (66 -> W) and residual blocks; ``embed`` and ``blocks`` are separate so the
    control stage can add Tz after the first and connect after each of the second."""

    def __init__(self, width: int, blocks: int, dropout: float):
        super().__init__()
        self.embed = nn.Linear(INPUT_FEATURES, width)
        self.blocks = nn.ModuleList(ResidualBlock(width, dropout) for _ in range(blocks))
        self.norm = nn.LayerNorm(width)

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        x = self.embed(features)
        for block in self.blocks:
            x = block(x)
        return self.norm(x)


class BaseLifter(nn.Module):
    """Trunk + prior head without Tz; ``forward(joints_2d, visibility, tz=None) -> PoseOutput``."""

    def __init__(self, cfg):
        super().__init__()
        if cfg.body_model is None or cfg.shape_dim is None:
            raise ValueError("model.body_model and model.shape_dim must be set (from the dataset)")
        self.cfg = cfg
        self.trunk = LiftTrunk(cfg.width, cfg.blocks, cfg.dropout)
        self.head = PriorHead(cfg.width, cfg.width, cfg.shape_dim, SHAPE_PRIOR[cfg.body_model])
        mask = torch.tensor([name in cfg.input_joints for name in JOINT_NAMES], dtype=torch.float32)
        self.register_buffer("joint_mask", mask, persistent=False)

    def features(self, joints_2d: torch.Tensor, visibility: torch.Tensor) -> torch.Tensor:
        return input_features(joints_2d, visibility, self.joint_mask)

    def forward(self, joints_2d: torch.Tensor, visibility: torch.Tensor,
                tz: torch.Tensor | None = None) -> PoseOutput:
        return self.head(self.trunk(self.features(joints_2d, visibility)))


class ZeroConnection(nn.Module):
    """The copy's activation (B, W) -> what is added to the base's: a zero-initialised linear
    layer, exactly 0 at initialisation."""

    def __init__(self, width: int):
        super().__init__()
        self.linear = ZeroLinear(width, width)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.linear(x)


class ControlLifter(nn.Module):
    """Frozen base + Tz-conditioned trainable trunk copy connected at every block (see the
    module docstring). The base stays in eval mode and without gradients."""

    def __init__(self, base: BaseLifter, cfg):
        super().__init__()
        self.base = base.requires_grad_(False).eval()
        self.copy = copy.deepcopy(base.trunk).requires_grad_(True)
        self.tz_encoder = TzEncoder(cfg.width, cfg.tz_hidden)
        self.connections = nn.ModuleList(ZeroConnection(cfg.width) for _ in base.trunk.blocks)

    def train(self, mode: bool = True) -> "ControlLifter":
        super().train(mode)
        self.base.eval()
        return self

    def forward(self, joints_2d: torch.Tensor, visibility: torch.Tensor, tz: torch.Tensor) -> PoseOutput:
        features = self.base.features(joints_2d, visibility)
        trunk = self.base.trunk
        x = trunk.embed(features)
        control = self.copy.embed(features) + self.tz_encoder(tz)
        for block, copied, connection in zip(trunk.blocks, self.copy.blocks, self.connections):
            control = copied(control)
            x = block(x) + connection(control)
        return self.base.head(trunk.norm(x))
