"""Single-sample prediction with a trained F^Tz checkpoint (for the camera solver's --tz).

Inference depends only on the checkpoint and the task (:func:`blade.checkpoint.load_trained_model`),
never on the evaluation code.
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable

import torch

from blade.checkpoint import load_trained_model
from blade.data import make_example
from blade.tasks.tz import TZ


def tz_predictor(checkpoint: str | Path) -> Callable[[dict], float]:
    """``predict(sample) -> Tz`` (m) from a shard sample, with the checkpoint's own crop."""
    model, cfg = load_trained_model(checkpoint, TZ)

    @torch.no_grad()
    def predict(sample: dict) -> float:
        example = make_example(sample, cfg.data, None)
        return float(model(example["image"][None])[0])

    predict.__name__ = f"checkpoint:{Path(checkpoint).name}"
    return predict
