"""Training losses of BLADE's networks, as plain functions of tensors.

Conventions: a leading batch dimension B; depths and positions in metres; every loss returns a
0-d float tensor (the mean over the batch) so tasks can weight and sum them. Compute losses in
float32 (cast bf16 network outputs with ``.float()`` first).
"""
from __future__ import annotations

import torch


def relative_depth_loss(tz: torch.Tensor, tz_gt: torch.Tensor) -> torch.Tensor:
    """mean(|Tz - Tz_gt| / Tz_gt), F^Tz's loss (BLADE Sec. 3); ``tz``, ``tz_gt`` (B,) in metres.

    Dimensionless: an error of 10 cm at 1 m costs as much as 1 m at 10 m."""
    return ((tz - tz_gt).abs() / tz_gt).mean()
