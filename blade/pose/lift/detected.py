"""Rendered samples with a 2D detector's joints, for training the drawn-example networks (the
lifter, Tz from the joints) on the detector's own errors beside the drawn examples' modelled ones.

:class:`DetectedSet`: per sample of a split of one or more dataset folders, the heatmap
network's joints (``detected_uv`` (N, 22, 2) px, ``detected_valid`` (N, 22) bool, with its
flip test and threshold, :mod:`blade.keypoints.detector`) and the record
:func:`blade.pose.lift.draws.example_from_labels` gives (label 2D joints, K, T, Tz and the
camera-frame targets), stacked. Built once (a detector pass and a body-model call per sample)
and kept in a file fingerprinted by the checkpoint's bytes, the datasets, the split and the
vertex subset; a later run with the same inputs reads it.

:class:`DetectedSource` serves its entries to :class:`blade.pose.lift.data.LiftStream` (decoded
as ``{"key", "detected_entry", "labels"}``), and :class:`MixedSource` pools it with the drawn
examples' :class:`blade.pose.lift.draws.PoolSource`, ``repeat`` times over per epoch.

The renders should be ones the detector did not train on: on its own training images a
network errs less than on new ones (the heatmap network swaps 15 % of left/right pairs there
and 28 % on validation renders).
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from tqdm import tqdm

from bedlamcc.config.body import BodyConfig
from bedlamcc.errors import ConfigError, DatasetError
from bedlamcc.shards import file_sha256
from blade.data.npz_cache import load_arrays, save_arrays
from blade.data.sources import EntrySource, SampleSource, ShardSource, samples_of
from blade.pose.lift.draws import POOL_BATCH, example_from_labels

DETECTED_FORMAT = 1
RECORD_FIELDS = ("uv", "valid", "K", "T", "tz", "rotations", "shape", "joints", "vertices")
"""The stacked fields of :func:`example_from_labels`'s record."""


@dataclass
class DetectedSet:
    """Detected joints and label records of rendered samples (see the module docstring)."""

    keys: np.ndarray
    detected_uv: np.ndarray
    detected_valid: np.ndarray
    records: dict[str, np.ndarray]

    def __len__(self) -> int:
        return len(self.keys)

    def record(self, entry: int) -> dict:
        """Entry ``entry``'s label record (fresh arrays) with ``detected`` = (uv, valid)."""
        record = {name: np.array(values[entry]) for name, values in self.records.items()}
        record["tz"] = float(record["tz"])
        record["valid"] = record["valid"].astype(bool)
        record["detected"] = (self.detected_uv[entry].astype(np.float64), self.detected_valid[entry].astype(bool))
        return record

    def save(self, path: Path, fingerprint: str) -> None:
        save_arrays(path, fingerprint, {"keys": self.keys, "detected_uv": self.detected_uv,
                                        "detected_valid": self.detected_valid,
                                        **{f"record_{k}": v for k, v in self.records.items()}})

    @classmethod
    def load(cls, path: Path, fingerprint: str) -> "DetectedSet | None":
        """The set stored at ``path`` if it was built with ``fingerprint``, else None;
        ConfigError when ``path`` is a folder or a file that is not such a set."""
        names = ["keys", "detected_uv", "detected_valid", *(f"record_{name}" for name in RECORD_FIELDS)]
        arrays = load_arrays(path, fingerprint, names, "data.detected.file", "detected set")
        if arrays is None:
            return None
        return cls(arrays["keys"], arrays["detected_uv"], arrays["detected_valid"],
                   {name: arrays[f"record_{name}"] for name in RECORD_FIELDS})


def detected_fingerprint(keypoints: Path, source: ShardSource, split: str, vertex_index: np.ndarray,
                         threshold: float, flip_test: bool) -> str:
    """What a detected set is a function of: the detector's bytes and settings, the datasets
    (name, seed, sample count), the split and the vertex subset."""
    datasets = [{"name": m.get("config", {}).get("name"), "seed": m.get("config", {}).get("seed"),
                 "splits": m.get("splits")} for m in source.manifests]
    text = json.dumps({"format": DETECTED_FORMAT, "keypoints": file_sha256(keypoints), "datasets": datasets,
                       "split": split, "vertices": np.asarray(vertex_index).tolist(), "threshold": threshold,
                       "flip_test": flip_test}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def require_body_model(source: ShardSource, body: BodyConfig) -> None:
    """DatasetError (one line) unless every folder of ``source`` was rendered with the body
    model of ``body`` (the training's): the labels' pose and shape are that model's."""
    from blade.pose.train import body_model_key, shared_body_config

    theirs = shared_body_config(source.data_dirs)
    if body_model_key(theirs) != body_model_key(body):
        raise DatasetError(f"data.detected.data {[str(f) for f in source.data_dirs]}: rendered with body model "
                           f"{body_model_key(theirs)}, the training's is {body_model_key(body)}; give renders of "
                           "the same body model")


def build_detected_set(folders: Sequence[str | Path], split: str, keypoints: str | Path, body_model,
                       vertex_index: np.ndarray, body: BodyConfig, cache: Path | None = None) -> DetectedSet:
    """The detected set of ``split`` of ``folders`` with the heatmap checkpoint ``keypoints``
    (its default flip test and threshold), the renders' body model ``body`` (that of
    ``body_model``); read from / written to ``cache`` when given."""
    from blade.keypoints.detector import FLIP_TEST, THRESHOLD, KeypointDetector

    keypoints = Path(keypoints)
    if not keypoints.is_file():
        raise ConfigError(f"data.detected.keypoints {keypoints}: no such file (a heatmap checkpoint, "
                          "e.g. blade/models/default/keypoints.pt)")
    source = ShardSource(folders)
    require_body_model(source, body)
    fingerprint = detected_fingerprint(keypoints, source, split, vertex_index, THRESHOLD, FLIP_TEST)
    if cache is not None and (found := DetectedSet.load(cache, fingerprint)) is not None:
        return found
    detector = KeypointDetector(keypoints)
    keys, uvs, valids, records = [], [], [], {name: [] for name in RECORD_FIELDS}
    with tqdm(total=source.count(split), desc=f"detect 2D joints ({split})", unit="sample",
              dynamic_ncols=True) as bar:
        for sample in samples_of(source, split):
            uv, valid = detector(sample)
            record = example_from_labels(sample["labels"], body_model, vertex_index)
            keys.append(sample["key"])
            uvs.append(uv.astype(np.float32))
            valids.append(valid)
            for name in RECORD_FIELDS:
                records[name].append(np.asarray(record[name], np.float32 if name != "valid" else bool))
            bar.update()
    if not keys:
        raise ConfigError(f"data.detected.data {[str(f) for f in source.data_dirs]}: no {split!r} samples")
    found = DetectedSet(np.array(keys), np.stack(uvs), np.stack(valids),
                        {name: np.stack(values) for name, values in records.items()})
    if cache is not None:
        found.save(cache, fingerprint)
    return found


class DetectedSource(EntrySource):
    """A :class:`blade.data.sources.SampleSource` over a :class:`DetectedSet`: units of
    :data:`POOL_BATCH` entries of ``split``; ``decode`` gives ``{"key", "detected_entry", "labels"}``."""

    def __init__(self, detected: DetectedSet, split: str = "train"):
        super().__init__(len(detected), split, POOL_BATCH)
        self.detected = detected

    def tz_of(self, record: int) -> float:
        return float(self.detected.records["tz"][record])

    def decode(self, record: int) -> dict:
        return {"key": str(self.detected.keys[record]), "detected_entry": int(record),
                "labels": {"index": int(record), "split": self.split, "tz": self.tz_of(record)}}


class MixedSource:
    """Sources pooled unit by unit, each ``repeat`` times per epoch: ``parts`` [(source, repeat)];
    records are ``(part, record)`` pairs."""

    def __init__(self, parts: Sequence[tuple[SampleSource, int]]):
        self.parts = [(source, int(repeat)) for source, repeat in parts]

    def units(self, split: str) -> list[tuple[int, Any]]:
        return [(i, unit) for i, (source, repeat) in enumerate(self.parts)
                for _ in range(repeat) for unit in source.units(split)]

    def records(self, unit: tuple[int, Any]):
        part, inner = unit
        return ((part, record) for record in self.parts[part][0].records(inner))

    def split_of(self, record: tuple[int, Any]) -> str:
        return self.parts[record[0]][0].split_of(record[1])

    def tz_of(self, record: tuple[int, Any]) -> float:
        return self.parts[record[0]][0].tz_of(record[1])

    def decode(self, record: tuple[int, Any]) -> dict:
        return self.parts[record[0]][0].decode(record[1])

    def count(self, split: str) -> int:
        return sum(repeat * source.count(split) for source, repeat in self.parts)
