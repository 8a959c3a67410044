"""Batches for training and evaluation from bedlamcc shards (torch IterableDatasets).

Pipeline per (rank, dataloader worker): shard list → split filter → this worker's share →
shuffle buffer (training) → resume skip → decode → example (the task's: for F^Tz a person
crop with photometric jitter when training) → batches. :class:`ExampleStream` is the
task-agnostic part; a task subclasses it with its ``example`` (``TzStream``: ``make_example``).
Only ``ShardSource`` knows the shard API (``bedlamcc.shards``); ``MemorySource``
serves in-memory samples (tests, benchmarks) through the same interface.

Conventions: crop boxes are squares ``(x0, y0, side)`` in integer pixels of the original image,
pixel centres on integers (docs/CONTRACTS.md): crop pixel (u, v) of an S x S crop covers image
point ``(x0 + (u + 0.5) * side / S - 0.5, y0 + (v + 0.5) * side / S - 0.5)``. Area outside the
image is zero. Crops do not change depth, so Tz (m) is the label as stored; f (px) and K refer
to the original image.

Determinism: the batches are a function of (seed, rank, world size, number of workers, batch
size, start batch). A run resumed at batch k yields the batches an uninterrupted run yields from
batch k on: each worker takes over the stream of the worker that would have served its next
batch and skips the records already used (without decoding them); augmentation draws come from
a generator seeded per sample.
"""
from __future__ import annotations

import json
import math
import random
from dataclasses import dataclass
from itertools import count, islice
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Iterable, Iterator, Protocol

import numpy as np
import torch
import torch.nn.functional as F
from torch.utils.data import DataLoader, IterableDataset, default_collate, get_worker_info

from bedlamcc import shards
from bedlamcc.errors import DatasetError
from blade.run_config import LoopDataConfig
from blade.train_config import AugmentConfig, DataConfig

LUMA = (0.299, 0.587, 0.114)
RGB_TO_YIQ = ((0.299, 0.587, 0.114), (0.596, -0.274, -0.322), (0.211, -0.523, 0.312))


class SampleSource(Protocol):
    """Where samples come from: units (shards) of records, decoded lazily."""

    def units(self, split: str) -> list[Any]: ...
    def records(self, unit: Any) -> Iterable[Any]: ...
    def split_of(self, record: Any) -> str: ...
    def tz_of(self, record: Any) -> float: ...
    def decode(self, record: Any) -> dict: ...
    def count(self, split: str) -> int: ...


class ShardSource:
    """Adapter to ``bedlamcc.shards``: units are shard paths, records raw webdataset-style dicts.

    ``split_of`` / ``tz_of`` read only the label JSON, so records of other splits and records
    skipped on resume are never image-decoded."""

    def __init__(self, data_dir: str | Path):
        self.data_dir = Path(data_dir)
        shards.load_manifest(self.data_dir)  # fails early, naming the folder, if it is no dataset

    def units(self, split: str) -> list[Path]:
        return shards.shard_paths(self.data_dir, split)

    def records(self, unit: Path) -> Iterator[dict]:
        return shards.iter_raw_samples(unit)

    def split_of(self, record: dict) -> str:
        return json.loads(record["json"])["split"]

    def tz_of(self, record: dict) -> float:
        return float(json.loads(record["json"])["tz"])

    def decode(self, record: dict) -> dict:
        return shards.decode_sample(record)

    def count(self, split: str) -> int:
        """Samples of ``split``, from the manifest."""
        return int(shards.load_manifest(self.data_dir).get("splits", {}).get(split, 0))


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


# --- person crop -------------------------------------------------------------------------------

@dataclass(frozen=True)
class CropBox:
    """Square crop: top-left corner (x0, y0) and side, integer pixels of the original image."""

    x0: int
    y0: int
    side: int


def person_box(seg: np.ndarray, scale: float) -> CropBox:
    """Square box centred on the person mask's box (seg > 0), side = scale × its longer side.

    The box always contains the whole mask. With no person visible, the centred square that
    covers the whole image is used."""
    rows, cols = np.flatnonzero(seg.any(axis=1)), np.flatnonzero(seg.any(axis=0))
    if rows.size == 0:
        rows, cols = np.array([0, seg.shape[0] - 1]), np.array([0, seg.shape[1] - 1])
        scale = 1.0
    y_lo, y_hi, x_lo, x_hi = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1  # pixel edges
    side = max(1, math.ceil(scale * max(x_hi - x_lo, y_hi - y_lo)))
    return CropBox(math.floor((x_lo + x_hi - side) / 2 + 0.5), math.floor((y_lo + y_hi - side) / 2 + 0.5), side)


def crop_resize(image: np.ndarray, box: CropBox, size: int) -> torch.Tensor:
    """Crop (H, W, C) uint8 or float image to ``box`` (zeros outside), resize to (C, size, size).

    uint8 is scaled to [0, 1]; resizing is bilinear with antialiasing."""
    height, width = image.shape[:2]
    canvas = np.zeros((box.side, box.side, image.shape[2]), dtype=image.dtype)
    xa, xb = max(box.x0, 0), min(box.x0 + box.side, width)
    ya, yb = max(box.y0, 0), min(box.y0 + box.side, height)
    if xa < xb and ya < yb:
        canvas[ya - box.y0:yb - box.y0, xa - box.x0:xb - box.x0] = image[ya:yb, xa:xb]
    pixels = torch.from_numpy(canvas).permute(2, 0, 1)[None].float()
    if image.dtype == np.uint8:
        pixels = pixels / 255.0
    return F.interpolate(pixels, size=(size, size), mode="bilinear", antialias=True, align_corners=False)[0]


# --- photometric augmentation ------------------------------------------------------------------

def _uniform(gen: torch.Generator, low: float, high: float) -> float:
    return low + (high - low) * torch.rand((), generator=gen).item()


def _luma(image: torch.Tensor) -> torch.Tensor:
    return torch.einsum("c,chw->hw", torch.tensor(LUMA), image)[None]


def hue_rotation(angle: float) -> torch.Tensor:
    """3x3 RGB matrix rotating the chroma (I, Q) plane of YIQ by ``angle`` radians."""
    to_yiq = torch.tensor(RGB_TO_YIQ)
    cos, sin = math.cos(angle), math.sin(angle)
    rotate = torch.tensor([[1.0, 0.0, 0.0], [0.0, cos, -sin], [0.0, sin, cos]])
    return torch.linalg.inv(to_yiq) @ rotate @ to_yiq


def blur_image_reflect(image: torch.Tensor, sigma: float) -> torch.Tensor:
    """Separable Gaussian blur of a (C, H, W) image, sigma in pixels, reflected borders."""
    radius = max(1, math.ceil(3 * sigma))
    taps = torch.exp(-0.5 * (torch.arange(-radius, radius + 1, dtype=torch.float32) / sigma) ** 2)
    taps = taps / taps.sum()
    channels = image.shape[0]
    x = F.pad(image[None], (radius, radius, radius, radius), mode="reflect")
    x = F.conv2d(x, taps.view(1, 1, 1, -1).expand(channels, 1, 1, -1), groups=channels)
    x = F.conv2d(x, taps.view(1, 1, -1, 1).expand(channels, 1, -1, 1), groups=channels)
    return x[0]


def photometric_augment(image: torch.Tensor, cfg: AugmentConfig, gen: torch.Generator) -> torch.Tensor:
    """Brightness, contrast, saturation, hue, blur, noise on a (3, H, W) image in [0, 1]."""
    image = image * _uniform(gen, 1 - cfg.brightness, 1 + cfg.brightness)
    mean = _luma(image).mean()
    image = (image - mean) * _uniform(gen, 1 - cfg.contrast, 1 + cfg.contrast) + mean
    gray = _luma(image)
    image = gray + (image - gray) * _uniform(gen, 1 - cfg.saturation, 1 + cfg.saturation)
    rotation = hue_rotation(2 * math.pi * _uniform(gen, -cfg.hue, cfg.hue))
    image = torch.einsum("ij,jhw->ihw", rotation, image)
    if _uniform(gen, 0, 1) < cfg.blur_prob and cfg.blur_sigma > 0:
        image = blur_image_reflect(image, max(_uniform(gen, 0, cfg.blur_sigma), 1e-3))
    image = image + torch.randn(image.shape, generator=gen) * _uniform(gen, 0, cfg.noise_std)
    return image.clamp(0.0, 1.0)


# --- examples and the stream -------------------------------------------------------------------

def tz_views(rgb: np.ndarray, seg: np.ndarray, cfg: DataConfig) -> torch.Tensor:
    """(V, 3, S, S) crops of ``cfg.test_time``: one per box scale (``cfg.bbox_scale`` when none
    is given), then the same mirrored when ``mirror``."""
    scales = cfg.test_time.box_scales or [cfg.bbox_scale]
    crops = [crop_resize(rgb, person_box(seg, scale), cfg.crop_size) for scale in scales]
    if cfg.test_time.mirror:
        crops += [torch.flip(crop, dims=[-1]) for crop in crops]
    return torch.stack(crops)


def make_example(sample: dict, cfg: DataConfig, gen: torch.Generator | None) -> dict:
    """One training/eval example: image (3, S, S) in [0, 1], tz (m), f_px, K (3, 3), box (x0, y0, side).

    With a generator (training), ``cfg.crop_jitter`` and ``cfg.augment`` apply when enabled.
    Without (evaluation), ``cfg.test_time`` adds ``views`` (V, 3, S, S) when enabled."""
    jitter = cfg.crop_jitter if gen is not None and cfg.crop_jitter.enabled else None
    box = person_box(sample["seg"], cfg.bbox_scale)
    if jitter is not None:
        box = jittered_box(box, person_box(sample["seg"], 1.0).side, jitter, gen)
    image = crop_resize(sample["rgb"], box, cfg.crop_size)
    if jitter is not None and _uniform(gen, 0, 1) < jitter.flip:
        image = torch.flip(image, dims=[-1])
    if gen is not None and cfg.augment.enabled:
        image = photometric_augment(image, cfg.augment, gen)
    labels = sample["labels"]
    example = {"key": sample["key"], "image": image,
               "tz": torch.tensor(labels.tz, dtype=torch.float32),
               "f_px": torch.tensor(labels.camera.f_px, dtype=torch.float32),
               "K": torch.tensor(labels.camera.K, dtype=torch.float32),
               "box": torch.tensor([box.x0, box.y0, box.side], dtype=torch.float32)}
    if gen is None and cfg.test_time.enabled:
        example["views"] = tz_views(sample["rgb"], sample["seg"], cfg)
    return example


def jittered_box(box: CropBox, mask_side: int, jitter, gen: torch.Generator) -> CropBox:
    """``box`` scaled by ``1 + U(-jitter.scale, jitter.scale)`` about its centre (never smaller
    than ``mask_side``) and moved by ``U(-jitter.shift, jitter.shift)`` sides in x and y."""
    side = max(mask_side, round(box.side * (1.0 + _uniform(gen, -jitter.scale, jitter.scale))))
    cx = box.x0 + box.side / 2 + _uniform(gen, -jitter.shift, jitter.shift) * side
    cy = box.y0 + box.side / 2 + _uniform(gen, -jitter.shift, jitter.shift) * side
    return CropBox(math.floor(cx - side / 2 + 0.5), math.floor(cy - side / 2 + 0.5), side)


def mix_seed(*values: int) -> int:
    """A 63-bit seed from integers (order matters)."""
    return int(np.random.SeedSequence(list(values)).generate_state(2, np.uint64)[0] >> np.uint64(1))


def shuffle_buffer(items: Iterable[Any], size: int, rng: random.Random) -> Iterator[Any]:
    """Approximate shuffle with a buffer of ``size`` items (size 1 keeps the order)."""
    buffer: list[Any] = []
    for item in items:
        if len(buffer) < size:
            buffer.append(item)
            continue
        index = rng.randrange(size)
        yield buffer[index]
        buffer[index] = item
    rng.shuffle(buffer)
    yield from buffer


class ExampleStream(IterableDataset):
    """Batches of ``self.example(sample, gen)`` dicts (collated) for one rank; use with ``make_loader``.

    train=True: endless (epoch after epoch, reshuffled), shuffled, full batches only, and
    ``gen`` is a generator seeded per sample when ``self.augments`` (else None); ``start_batch``
    resumes the stream. train=False: one ordered pass, ``gen`` None, last batch may be short.
    Shards are split over rank × worker when there are enough of them, records (round-robin)
    otherwise. Subclasses define ``example`` and may override ``augments``."""

    def __init__(self, source: SampleSource, split: str, cfg: LoopDataConfig, *, train: bool, seed: int = 0,
                 rank: int = 0, world_size: int = 1, start_batch: int = 0):
        super().__init__()
        self.source, self.split, self.cfg, self.train, self.seed = source, split, cfg, train, seed
        self.rank, self.world_size, self.start_batch = rank, world_size, start_batch

    def _epoch_records(self, epoch: int, gid: int, total: int) -> Iterator[Any]:
        units = list(self.source.units(self.split))
        if self.train:
            random.Random(mix_seed(self.seed, epoch)).shuffle(units)
        mine = units[gid::total] if len(units) >= total else units
        records = (r for u in mine for r in self.source.records(u) if self.source.split_of(r) == self.split)
        return records if len(units) >= total else islice(records, gid, None, total)

    def _records(self, gid: int, total: int) -> Iterator[Any]:
        if not self.train:
            yield from self._epoch_records(0, gid, total)
            return
        for epoch in count():
            rng = random.Random(mix_seed(self.seed, epoch, gid))
            served = 0
            for served, record in enumerate(shuffle_buffer(self._epoch_records(epoch, gid, total),
                                                           self.cfg.shuffle_buffer, rng), start=1):
                yield record
            if served == 0:
                raise DatasetError(f"loader {gid} of {total} has no {self.split!r} samples: "
                                   f"use fewer workers/processes or more shards")

    def _position(self) -> tuple[int, int, int]:
        """(stream id, total streams, records to skip) of this worker."""
        info = get_worker_info()
        worker, workers = (info.id, info.num_workers) if info else (0, 1)
        served_by = (self.start_batch + worker) % workers  # the worker of the original run
        skipped_batches = max(0, -(-(self.start_batch - served_by) // workers))
        return self.rank * workers + served_by, self.world_size * workers, skipped_batches * self.cfg.batch_size

    @property
    def augments(self) -> bool:
        """Whether training examples get a seeded generator for random augmentation."""
        return False

    def example(self, sample: dict, gen: torch.Generator | None) -> dict:
        """One example (a dict of tensors and strings) from a decoded sample."""
        raise NotImplementedError

    def __iter__(self) -> Iterator[dict]:
        gid, total, skip = self._position()
        batch = []
        for ordinal, record in enumerate(islice(self._records(gid, total), skip, None), start=skip):
            gen = torch.Generator().manual_seed(mix_seed(self.seed, gid, ordinal)) \
                if self.train and self.augments else None
            batch.append(self.example(self.source.decode(record), gen))
            if len(batch) == self.cfg.batch_size:
                yield default_collate(batch)
                batch = []
        if batch and not self.train:
            yield default_collate(batch)


class TzStream(ExampleStream):
    """F^Tz batches: ``make_example`` person crops, jittered when ``cfg.crop_jitter`` or
    ``cfg.augment`` is enabled."""

    cfg: DataConfig

    @property
    def augments(self) -> bool:
        return self.cfg.augment.enabled or self.cfg.crop_jitter.enabled

    def example(self, sample: dict, gen: torch.Generator | None) -> dict:
        return make_example(sample, self.cfg, gen)


def make_loader(stream: ExampleStream, num_workers: int, pin_memory: bool = False) -> DataLoader:
    """DataLoader over an ExampleStream (batches are formed in the stream; workers keep their order)."""
    return DataLoader(stream, batch_size=None, num_workers=num_workers, pin_memory=pin_memory)


def split_tz_values(source: SampleSource, split: str) -> np.ndarray:
    """Tz labels (m) of every sample of ``split``, read without decoding images."""
    return np.array([source.tz_of(r) for u in source.units(split) for r in source.records(u)
                     if source.split_of(r) == split], dtype=np.float64)
