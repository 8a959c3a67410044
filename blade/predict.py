"""Single-sample prediction with a trained F^Tz checkpoint (for the camera solver's --tz)."""
from __future__ import annotations

from pathlib import Path
from typing import Callable

import torch

from blade.data import make_example
from blade.eval_tz import load_tz_model


def tz_predictor(checkpoint: str | Path) -> Callable[[dict], float]:
    """``predict(sample) -> Tz`` (m) from a shard sample, with the checkpoint's own crop."""
    model, cfg = load_tz_model(checkpoint)
    model.eval()

    @torch.no_grad()
    def predict(sample: dict) -> float:
        example = make_example(sample, cfg.data, None)
        return float(model(example["image"][None])[0])

    predict.__name__ = f"checkpoint:{Path(checkpoint).name}"
    return predict
