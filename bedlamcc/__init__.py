"""bedlamcc: a Blender-driven generator of close-range synthetic humans with exact labels.

Public API (imported lazily, so ``import bedlamcc`` loads neither numpy, torch nor Blender)::

    cfg = bedlamcc.load_config("quickstart", ["num_samples=8"])   # a DatasetConfig
    summary = bedlamcc.generate(cfg, "data/quick")                 # renders (needs bpy)
    for sample in bedlamcc.iter_samples("data/quick", split="train"):
        sample["rgb"], sample["depth"], sample["seg"], sample["labels"].tz

Shapes, units and conventions: docs/dataset.md and docs/CONTRACTS.md.
"""
from bedlamcc._lazy import lazy_getattr

__version__ = "0.1.0"

_PUBLIC = {
    "DatasetConfig": "bedlamcc.config.dataset", "load_config": "bedlamcc.config.dataset",
    "generate": "bedlamcc.generation", "GenerateSummary": "bedlamcc.generation",
    "plan_text": "bedlamcc.plan", "measure_rate": "bedlamcc.estimate",
    "estimate_line": "bedlamcc.estimate",
    "iter_samples": "bedlamcc.shards", "load_manifest": "bedlamcc.shards",
    "load_topology": "bedlamcc.shards", "shard_paths": "bedlamcc.shards",
    "decode_sample": "bedlamcc.shards",
    "webdataset_decoders": "bedlamcc.wds", "sample_labels": "bedlamcc.wds",
    "SampleLabels": "bedlamcc.labels", "CameraLabels": "bedlamcc.labels",
    "Lens": "bedlamcc.lens", "project": "bedlamcc.lens",
    "JOINT_NAMES": "bedlamcc.skeleton", "PART_NAMES": "bedlamcc.skeleton",
    "verify_dataset": "bedlamcc.inspect.verify", "dataset_stats": "bedlamcc.inspect.stats",
    "write_preview": "bedlamcc.inspect.preview", "merge_datasets": "bedlamcc.merge",
    "BedlamError": "bedlamcc.errors", "ConfigError": "bedlamcc.errors",
    "ShardError": "bedlamcc.errors", "DatasetError": "bedlamcc.errors",
}
__all__ = ["__version__", *_PUBLIC]
__getattr__ = lazy_getattr(__name__, _PUBLIC)


def __dir__() -> list[str]:
    return sorted(__all__)
