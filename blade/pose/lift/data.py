"""Lifter batches from drawn examples (:class:`blade.pose.lift.draws.PoolSource`), detected
renders (:class:`blade.pose.lift.detected.DetectedSource`, their input the detector's joints,
corrupted only by ``detected.noise``) or rendered shards (any other source), through the shared
:class:`blade.data.stream.ExampleStream`.

One example: the lifter's input (``joints_2d`` (22, 2) box-normalised, ``visibility`` (22,),
``box`` (3,) px; corrupted in training, :mod:`blade.pose.lift.joints2d`); ``target_2d`` (22, 2)
the clean joints normalised with the input's box and ``target_valid`` (22,) (the clean joints
in the image); ``K`` (3, 3), ``T`` (3,) m, ``tz`` (m) the label, ``tz_input`` the Tz given
(:func:`blade.pose.data.make_tz_input`); and the targets ``rotations``, ``shape``, ``joints``,
``vertices`` (:mod:`blade.pose.targets`). A drawn example's camera comes from its generator in
training and from ``rng_for(pool_seed, entry, "camera")`` otherwise; ``joints_from`` replaces
the label 2D joints of a rendered sample (``sample -> (uv, valid)``, a 2D detector);
``input_joints`` (22,) bool: the joints the model uses (others are invalid, also for the box).
"""
from __future__ import annotations

from typing import Callable

import numpy as np
import torch

from bedlamcc.config.dataset import DatasetConfig
from bedlamcc.sampling import rng_for
from blade.data.sources import SampleSource
from blade.data.stream import ExampleStream
from blade.pose.data import TzInput
from blade.pose.lift.config import LiftDataConfig
from blade.pose.lift.draws import BodyPool, as_tensors, example_from_labels, example_from_pool
from blade.pose.lift.joints2d import corrupt, lifter_input, normalise

JointsFrom = Callable[[dict], "tuple[np.ndarray, np.ndarray]"]
"""``joints_from(sample) -> (uv (22, 2) px, valid (22,) bool)``: a 2D source on a decoded sample."""


def per_sample(joints_from: JointsFrom) -> JointsFrom:
    """``joints_from`` computed once per sample key (every row of an evaluation sees the same
    2D joints, and a detector runs once per image)."""
    memo: dict[str, tuple] = {}

    def lookup(sample: dict):
        if sample["key"] not in memo:
            memo[sample["key"]] = joints_from(sample)
        return memo[sample["key"]]
    return lookup


def numpy_rng(gen: torch.Generator) -> np.random.Generator:
    """A numpy generator drawn from a torch one (the stream's per-example generator)."""
    return np.random.default_rng(int(torch.randint(0, 2**62, (), generator=gen)))


class LiftStream(ExampleStream):
    """Lifter batches (see the module docstring) for one rank; ``dataset`` and ``pool`` serve
    drawn samples, ``detected`` detected renders, ``body_model`` / ``vertex_index`` rendered ones."""

    cfg: LiftDataConfig

    def __init__(self, source: SampleSource, split: str, cfg: LiftDataConfig, *, dataset: DatasetConfig | None,
                 pool: BodyPool | None, body_model, vertex_index: np.ndarray | None, tz_input: TzInput,
                 train: bool, seed: int = 0, rank: int = 0, world_size: int = 1, start_batch: int = 0,
                 input_joints: np.ndarray | None = None, joints_from: JointsFrom | None = None,
                 corrupt_input: bool = True, detected=None):
        super().__init__(source, split, cfg, train=train, seed=seed, rank=rank, world_size=world_size,
                         start_batch=start_batch)
        self.dataset, self.pool, self.body_model, self.vertex_index = dataset, pool, body_model, vertex_index
        self.tz_input, self.joints_from, self.corrupt_input = tz_input, joints_from, corrupt_input
        self.detected = detected
        self.input_joints = np.ones(22, bool) if input_joints is None else np.asarray(input_joints, bool)

    @property
    def augments(self) -> bool:
        return True

    def record(self, sample: dict, rng: np.random.Generator | None) -> dict:
        """The drawn or label record of a decoded sample (:mod:`blade.pose.lift.draws`)."""
        if "pool_entry" in sample:
            entry = sample["pool_entry"]
            rng = rng or rng_for(self.cfg.pool_seed, entry, "camera")
            record = example_from_pool(self.dataset, self.pool, entry, rng)
            sample["labels"]["tz"] = record["tz"]
            return record
        if "detected_entry" in sample:
            return self.detected.record(sample["detected_entry"])
        return example_from_labels(sample["labels"], self.body_model, self.vertex_index)

    def example(self, sample: dict, gen: torch.Generator | None) -> dict:
        rng = numpy_rng(gen) if gen is not None else None
        record = self.record(sample, rng)
        clean_uv, clean_valid = record.pop("uv"), record.pop("valid")
        detected = record.pop("detected", None)
        uv, valid = detected or (self.joints_from(sample) if self.joints_from else (clean_uv, clean_valid))
        noise = self.cfg.noise if detected is None else (self.cfg.detected and self.cfg.detected.noise)
        if rng is not None and self.corrupt_input and noise:
            uv, valid = corrupt(uv, valid, noise, rng)
        inputs = lifter_input(uv, np.asarray(valid, bool) & self.input_joints)
        target_2d = normalise(clean_uv, clean_valid, inputs["box"].double().numpy())
        return {"key": sample["key"], **inputs, "target_2d": torch.from_numpy(target_2d),
                "target_valid": torch.from_numpy(np.asarray(clean_valid, bool)),
                **as_tensors(record), "tz_input": torch.tensor(self.tz_input(sample, gen), dtype=torch.float32)}
