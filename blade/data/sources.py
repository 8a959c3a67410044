"""Where samples come from: a :class:`SampleSource` serves units (shards) of records, decoded
lazily. Only :class:`ShardSource` knows the shard API (``bedlamcc.shards``); :class:`MemorySource`
serves in-memory samples (tests, benchmarks) through the same interface."""
from __future__ import annotations

import json
from itertools import islice
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Iterable, Iterator, Protocol, Sequence

import numpy as np

from bedlamcc import shards


def require_pinhole(manifest: dict, data_dir: Path) -> None:
    """Raise a one-line DatasetError when the dataset of ``manifest`` was rendered with a
    fisheye (``camera.lens``): every network, metric and camera solver of blade projects with
    the pinhole's ``K``, which a fisheye sample's ``K`` only approximates at the centre."""
    from bedlamcc.errors import DatasetError

    model = manifest.get("config", {}).get("camera", {}).get("lens", {}).get("model", "pinhole")
    if model != "pinhole":
        raise DatasetError(f"{data_dir}: rendered with camera.lens.model {model}; blade trains and "
                           "evaluates on pinhole cameras only (K projects its labels): use a dataset "
                           "generated with camera.lens.model pinhole")


def dataset_folders(data_dir: str | Path | Sequence[str | Path] | None) -> list[Path]:
    """One dataset folder or several (``--data DIR [DIR ...]``) as a list of paths; None: none."""
    if data_dir is None:
        return []
    return [Path(data_dir)] if isinstance(data_dir, (str, Path)) else [Path(folder) for folder in data_dir]


class SampleSource(Protocol):
    """Where samples come from: units (shards) of records, decoded lazily."""

    def units(self, split: str) -> list[Any]: ...
    def records(self, unit: Any) -> Iterable[Any]: ...
    def split_of(self, record: Any) -> str: ...
    def tz_of(self, record: Any) -> float: ...
    def decode(self, record: Any) -> dict: ...
    def count(self, split: str) -> int: ...


class EntrySource:
    """Entries ``0 .. size - 1`` held in memory, all of one ``split``, in units of ``unit_size``
    (a :class:`SampleSource` but for ``decode`` and ``tz_of``, which subclasses define)."""

    def __init__(self, size: int, split: str, unit_size: int):
        self.size, self.split, self.unit_size = size, split, unit_size

    def units(self, split: str) -> list[range]:
        if split != self.split:
            return []
        return [range(s, min(self.size, s + self.unit_size)) for s in range(0, self.size, self.unit_size)]

    def records(self, unit: range) -> range:
        return unit

    def split_of(self, record: int) -> str:
        return self.split

    def count(self, split: str) -> int:
        return self.size if split == self.split else 0


class ShardSource:
    """Adapter to ``bedlamcc.shards``: units are shard paths, records raw webdataset-style dicts.

    ``data_dir`` is one dataset folder or several (their splits are pooled: train on the train
    samples of all of them). ``split_of`` / ``tz_of`` read only the label JSON, so records of
    other splits and records skipped on resume are never image-decoded."""

    def __init__(self, data_dir: str | Path | Sequence[str | Path]):
        self.data_dirs = dataset_folders(data_dir)
        if not self.data_dirs:
            raise ValueError("ShardSource needs at least one dataset folder")
        self.data_dir = self.data_dirs[0]
        self.manifests = [shards.load_manifest(folder) for folder in self.data_dirs]
        # fails early, naming the folder, if it is no dataset or not one blade can read
        for manifest, folder in zip(self.manifests, self.data_dirs):
            require_pinhole(manifest, folder)
        require_distinct(self.manifests, self.data_dirs)

    def units(self, split: str) -> list[Path]:
        return [path for folder in self.data_dirs for path in shards.shard_paths(folder, split)]

    def records(self, unit: Path) -> Iterator[dict]:
        return shards.iter_raw_samples(unit)

    def split_of(self, record: dict) -> str:
        return json.loads(record["json"])["split"]

    def tz_of(self, record: dict) -> float:
        return float(json.loads(record["json"])["tz"])

    def decode(self, record: dict) -> dict:
        return shards.decode_sample(record)

    def count(self, split: str) -> int:
        """Samples of ``split`` in all the folders, from their manifests."""
        return sum(int(manifest.get("splits", {}).get(split, 0)) for manifest in self.manifests)


def require_distinct(manifests: list[dict], folders: list[Path]) -> None:
    """Raise a one-line DatasetError when two folders hold the same dataset (same name and
    seed: the same samples would be drawn twice as often as the others)."""
    from bedlamcc.errors import DatasetError

    seen: dict[tuple, Path] = {}
    for manifest, folder in zip(manifests, folders):
        config = manifest.get("config", {})
        identity = (config.get("name"), config.get("seed"))
        if identity in seen:
            raise DatasetError(f"{folder}: the same dataset as {seen[identity]} (name {identity[0]!r}, "
                               f"seed {identity[1]}); give each dataset once")
        seen[identity] = folder


class MemorySource:
    """Decoded samples held in memory, grouped into pseudo-shards (lists of sample dicts)."""

    def __init__(self, shards: list[list[dict]]):
        self.shards = shards

    def units(self, split: str) -> list[int]:
        return [i for i, shard in enumerate(self.shards) if any(s["labels"].split == split for s in shard)]

    def records(self, unit: int) -> list[dict]:
        return self.shards[unit]

    def split_of(self, record: dict) -> str:
        return record["labels"].split

    def tz_of(self, record: dict) -> float:
        return float(record["labels"].tz)

    def decode(self, record: dict) -> dict:
        return record

    def count(self, split: str) -> int:
        return sum(s["labels"].split == split for shard in self.shards for s in shard)


def synthetic_sample(index: int, split: str = "train", size: tuple[int, int] = (96, 128),
                     seed: int = 0) -> dict:
    """A decoded-sample look-alike: an ellipse "person" whose image size scales with f / Tz.

    Only the label attributes F^Tz reads are present (split, tz, camera.K, camera.f_px, image_size)."""
    rng = np.random.default_rng([seed, index])
    height, width = size
    tz = float(1.0 / rng.uniform(1 / 10, 1 / 0.3))
    f_px = float(max(size) * rng.uniform(0.5, 1.0))
    radius_y = min(0.45 * height, 0.85 * f_px / tz)  # half of a 1.7 m body, in pixels
    radius_x = max(1.0, 0.3 * radius_y)
    cy, cx = rng.uniform(0.3, 0.7) * height, rng.uniform(0.2, 0.8) * width
    yy, xx = np.mgrid[:height, :width]
    inside = ((yy - cy) / radius_y) ** 2 + ((xx - cx) / radius_x) ** 2 <= 1
    rgb = rng.integers(0, 80, (height, width, 3), dtype=np.uint8)
    rgb[inside] = rng.integers(120, 256, 3, dtype=np.uint8)
    K = [[f_px, 0.0, (width - 1) / 2], [0.0, f_px, (height - 1) / 2], [0.0, 0.0, 1.0]]
    labels = SimpleNamespace(split=split, tz=tz, image_size=[width, height],
                             camera=SimpleNamespace(K=K, f_px=f_px))
    return {"key": f"{index:09d}", "rgb": rgb, "depth": np.where(inside, tz, 0).astype(np.float32),
            "seg": inside.astype(np.uint8), "labels": labels}


def samples_of(source: SampleSource, split: str, limit: int | None = None) -> Iterator[dict]:
    """The decoded samples of ``split``, in the source's order (the first ``limit`` only when given)."""
    records = (r for u in source.units(split) for r in source.records(u) if source.split_of(r) == split)
    return (source.decode(r) for r in islice(records, limit))


def split_tz_values(source: SampleSource, split: str) -> np.ndarray:
    """Tz labels (m) of every sample of ``split``, read without decoding images."""
    return np.array([source.tz_of(r) for u in source.units(split) for r in source.records(u)
                     if source.split_of(r) == split], dtype=np.float64)

