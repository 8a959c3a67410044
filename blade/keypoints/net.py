"""The 2D-joint network: a small U-Net from scratch, person crop (B, 3, S, S) in [0, 1] ->
22 heatmaps (B, 22, S / stride, S / stride), one per ``bedlamcc.skeleton.JOINT_NAMES`` joint,
whose values approach 1 at the joint and 0 elsewhere (0 everywhere for a joint outside the crop
or the image). :func:`decode` turns them into crop pixels and a confidence (the peak value).
"""
from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from bedlamcc.skeleton import JOINT_NAMES
from blade.data.crops import IMAGENET_MEAN, IMAGENET_STD


def conv_block(c_in: int, c_out: int, stride: int = 1) -> nn.Sequential:
    """Two 3x3 convolutions with batch norm and ReLU, the first with ``stride``."""
    return nn.Sequential(nn.Conv2d(c_in, c_out, 3, stride, 1, bias=False), nn.BatchNorm2d(c_out), nn.ReLU(inplace=True),
                         nn.Conv2d(c_out, c_out, 3, 1, 1, bias=False), nn.BatchNorm2d(c_out), nn.ReLU(inplace=True))


class HeatmapNet(nn.Module):
    """Encoder at strides 2, 4, 8, 16 (width w, 2w, 4w, 8w), decoder with skips up to ``stride``."""

    def __init__(self, cfg):
        super().__init__()
        w, self.stride = cfg.width, cfg.stride
        widths = [w, 2 * w, 4 * w, 8 * w]
        self.encoder = nn.ModuleList(conv_block(c_in, c_out, 2) for c_in, c_out in zip([3, *widths[:-1]], widths))
        target = {2: 0, 4: 1, 8: 2}[cfg.stride]  # the encoder stage at the heatmap stride
        self.decoder = nn.ModuleList(conv_block(widths[i] + widths[i - 1], widths[i - 1])
                                     for i in range(3, target, -1))
        self.head = nn.Conv2d(widths[target], len(JOINT_NAMES), 1)
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        x, skips = (images - self.mean) / self.std, []
        for stage in self.encoder:
            x = stage(x)
            skips.append(x)
        x = skips.pop()
        for stage in self.decoder:
            skip = skips.pop()
            x = stage(torch.cat([F.interpolate(x, size=skip.shape[-2:], mode="bilinear", align_corners=False), skip], 1))
        heatmaps = self.head(x)
        size = images.shape[-1] // self.stride
        if heatmaps.shape[-1] != size:
            heatmaps = F.interpolate(heatmaps, size=(size, size), mode="bilinear", align_corners=False)
        return heatmaps


def _log_parabola_offset(left: torch.Tensor, centre: torch.Tensor, right: torch.Tensor) -> torch.Tensor:
    """Sub-pixel offset in [-0.5, 0.5] of the maximum of a parabola through the logs of three
    neighbouring values (exact for a Gaussian peak); 0 where they are not concave."""
    left, centre, right = (v.clamp_min(1e-6).log() for v in (left, centre, right))
    curvature = left - 2 * centre + right
    offset = 0.5 * (left - right) / torch.where(curvature < 0, curvature, -torch.ones_like(curvature))
    return torch.where(curvature < 0, offset, torch.zeros_like(offset)).clamp(-0.5, 0.5)


def decode(heatmaps: torch.Tensor, stride: int) -> tuple[torch.Tensor, torch.Tensor]:
    """(B, J, h, w) heatmaps -> crop pixels (B, J, 2) (centres on integers; the peak refined to
    the maximum of a log-parabola through its neighbours in x and in y, not on the border) and
    confidence (B, J),
    the peak value."""
    b, j, h, w = heatmaps.shape
    confidence, index = heatmaps.flatten(2).max(-1)
    padded = F.pad(heatmaps, (1, 1, 1, 1), mode="replicate").flatten(2)
    yi, xi = (index // w) + 1, (index % w) + 1

    def at(dy: int, dx: int) -> torch.Tensor:
        return padded.gather(-1, ((yi + dy) * (w + 2) + xi + dx)[..., None])[..., 0]

    centre = at(0, 0)
    interior_x, interior_y = (xi > 1) & (xi < w), (yi > 1) & (yi < h)  # a border peak has one neighbour
    x = (xi - 1).float() + _log_parabola_offset(at(0, -1), centre, at(0, 1)) * interior_x
    y = (yi - 1).float() + _log_parabola_offset(at(-1, 0), centre, at(1, 0)) * interior_y
    return torch.stack([(x + 0.5) * stride - 0.5, (y + 0.5) * stride - 0.5], -1), confidence
