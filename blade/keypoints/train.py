"""Training of the heatmap network on a dataset's shards (the shared loop, :mod:`blade.training.loop`)."""
from __future__ import annotations

from pathlib import Path

from blade.data.sources import SampleSource, ShardSource
from blade.keypoints.config import KeypointTrainConfig
from blade.keypoints.task import KEYPOINTS
from blade.training.loop import TrainSummary, train


def train_keypoints(config: str | Path | KeypointTrainConfig | dict, data_dir: str | Path | None,
                    out_dir: str | Path, overrides: list[str] | None = None, *,
                    source: SampleSource | None = None) -> TrainSummary:
    """Train (or resume) the heatmap network into ``out_dir``; ``source`` replaces the folder (tests)."""
    cfg = KEYPOINTS.load_config(config, overrides)
    return train(KEYPOINTS, cfg, source or ShardSource(data_dir), out_dir)
