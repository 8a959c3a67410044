"""Evaluation of F^pose on a held-out split, against a constant body (the mean training pose).

Metrics (:mod:`blade.metrics`, millimetres): MPJPE over the 22 joints, pelvis-relative;
PA-MPJPE after per-sample Procrustes alignment; PVE over every vertex, pelvis-relative; all in
camera axes, so the root orientation counts. Mean and median over all samples and per band of
true Tz (:data:`blade.metrics.DEPTH_BANDS`). Baseline: one body for every sample, the mean
shape and the per-joint chordal mean rotation (root in the camera frame included) of the train
split's targets. The control stage is given Tz from ``tz_source`` (default: its training's);
``shuffle_tz`` gives each sample the Tz of the next sample in its batch instead (the last
gets the first's), the ablation that asks whether the model uses Tz at all.

Writes ``pose_eval.json``, ``pose_eval.md``, ``pose_predictions.csv`` (per sample: key, Tz, the
Tz given, MPJPE, PA-MPJPE, PVE), ``pose_vs_tz.png`` and ``pose_overlays.png`` (best, median and
worst samples: label mesh and predicted mesh, both with the label camera;
:mod:`blade.pose.figures`) to ``RUN/eval-pose/{split}-step_N`` by default.
"""
from __future__ import annotations

import math
from itertools import islice
from pathlib import Path

import numpy as np
import roma
import torch
from tqdm import tqdm

from bedlamcc.errors import ConfigError, DatasetError
from blade.data.sources import SampleSource, ShardSource
from blade.data.stream import make_loader
from blade.metrics import band_masks, mpjpe, pa_mpjpe, pve
from blade.models.default import DEFAULT_DIR, default_checkpoint
from blade.pose.config import PoseLossConfig, PoseTrainConfig, require_body_model
from blade.pose.figures import errors_vs_tz_figure, mesh_overlay_figure, pick_tiles
from blade.pose.task import PoseTask
from blade.pose.train import dataset_body_model
from blade.report import ReportWriter, default_report_dir, model_vs_constant_table
from blade.training.checkpoint import load_trained_model
from blade.training.devices import pick_device
from blade.tz.source import parse_tz_source

METRICS = ("MPJPE", "PA-MPJPE", "PVE")


def pose_errors(joints: torch.Tensor, vertices: torch.Tensor, joints_gt: torch.Tensor,
                vertices_gt: torch.Tensor) -> dict[str, torch.Tensor]:
    """Per-sample MPJPE, PA-MPJPE, PVE (B,) in mm from (B, 22, 3) joints and (B, V, 3) vertices
    (pelvis-relative, metres)."""
    zero = torch.zeros(len(joints), 3, dtype=joints.dtype)
    return {"MPJPE": mpjpe(joints, joints_gt), "PA-MPJPE": pa_mpjpe(joints, joints_gt),
            "PVE": pve(vertices, vertices_gt, zero, zero)}


def _batches(task: PoseTask, source: SampleSource, split: str, cfg: PoseTrainConfig, workers: int,
             limit: int | None):
    stream = task.make_stream(source, split, cfg, train=False)
    batches = make_loader(stream, workers)
    total = source.count(split) if limit is None else min(limit, source.count(split))
    count = math.ceil(total / cfg.data.batch_size)
    return tqdm(islice(batches, count), total=count, desc=f"eval-pose {split}", unit="batch",
                dynamic_ncols=True)


def mean_body(task: PoseTask, source: SampleSource, cfg: PoseTrainConfig, workers: int
              ) -> tuple[torch.Tensor, torch.Tensor]:
    """Mean shape (D,) and per-joint chordal mean rotation (22, 3, 3) of the train split
    (targets only: no F^Tz runs on the train split for it)."""
    shapes, rotation_sum, count = [], torch.zeros(22, 3, 3, dtype=torch.float64), 0
    targets_only = cfg.model_copy(update={"tz_source": "gt"})
    for batch in _batches(task, source, cfg.data.train_split, targets_only, workers, None):
        shapes.append(batch["shape"].double())
        rotation_sum += batch["rotations"].double().sum(0)
        count += len(batch["shape"])
    if not count:
        raise DatasetError(f"no {cfg.data.train_split!r} samples for the constant baseline")
    return torch.cat(shapes).mean(0).float(), roma.special_procrustes(rotation_sum / count).float()


def band_table(errors: dict[str, np.ndarray], tz_gt: np.ndarray) -> dict[str, dict]:
    """Per band: n and, per metric, mean and median (None for an empty band)."""
    table = {}
    for band, mask in band_masks(tz_gt).items():
        row: dict = {"n": int(mask.sum())}
        for name in METRICS:
            values = errors[name][mask]
            row[name] = {"mean": float(values.mean()), "median": float(np.median(values))} if values.size else None
        table[band] = row
    return table


@torch.no_grad()
def predict_errors(model, task: PoseTask, source: SampleSource, split: str, cfg: PoseTrainConfig,
                   constant: tuple[torch.Tensor, torch.Tensor], device: torch.device, workers: int,
                   limit: int | None, shuffle_tz: bool = False
                   ) -> tuple[list[str], np.ndarray, np.ndarray, dict, dict]:
    """(keys, Tz_gt (m), Tz given (m), model errors, constant errors (mm)) per sample of ``split``."""
    model.eval().to(device)
    layer = task.body_layer(device)
    const_vertices, const_joints = layer(constant[0][None].to(device), constant[1][None].to(device))
    keys, tz, given = [], [], []
    model_err, const_err = {m: [] for m in METRICS}, {m: [] for m in METRICS}
    for batch in _batches(task, source, split, cfg, workers, limit):
        if shuffle_tz:
            batch = {**batch, "tz_input": torch.roll(batch["tz_input"], -1)}
        prediction = task.forward(model, batch, device)
        gt = batch["joints"].double(), batch["vertices"].double()
        size = len(batch["key"])
        for errors, (joints, vertices) in (
                (model_err, (prediction["joints"], prediction["vertices"])),
                (const_err, (const_joints.expand(size, -1, -1), const_vertices.expand(size, -1, -1)))):
            for name, value in pose_errors(joints.cpu().double(), vertices.cpu().double(), *gt).items():
                errors[name].append(value.numpy())
        keys += list(batch["key"])
        tz.append(batch["tz"].double().numpy())
        given.append(batch["tz_input"].double().numpy())
    if not keys:
        raise DatasetError(f"no {split!r} samples to evaluate")
    n = len(keys) if limit is None else min(limit, len(keys))
    stack = lambda errs: {m: np.concatenate(v)[:n] for m, v in errs.items()}  # noqa: E731
    return keys[:n], np.concatenate(tz)[:n], np.concatenate(given)[:n], stack(model_err), stack(const_err)


@torch.no_grad()
def overlay_tiles(model, task: PoseTask, source: SampleSource, split: str, cfg: PoseTrainConfig,
                  device: torch.device, keys: list[str], tz_given: np.ndarray, errors: dict) -> list[dict]:
    """The picked samples (:func:`blade.pose.figures.pick_tiles` by PA-MPJPE) with their label
    and predicted meshes, the prediction given the same Tz as in the evaluation."""
    from torch.utils.data import default_collate

    picked = pick_tiles(keys, errors["PA-MPJPE"])
    index = {key: i for i, key in enumerate(keys)}
    wanted = {key for _, key in picked}
    stream = task.make_stream(source, split, cfg, train=False)
    samples = {}
    for unit in source.units(split):
        for record in source.records(unit):  # raw shard records carry "__key__", decoded ones "key"
            key = record.get("__key__", record.get("key"))
            if key in wanted and source.split_of(record) == split:
                samples[key] = source.decode(record)
    tiles = []
    for label, key in picked:
        sample, i = samples[key], index[key]
        example = default_collate([stream.example(sample, None)])
        example["tz_input"] = torch.tensor([tz_given[i]], dtype=torch.float32)
        out = task.forward(model, example, device)
        labels = sample["labels"]
        tiles.append({"label": label, "key": key, "rgb": np.asarray(sample["rgb"]),
                      "K": np.asarray(labels.K, np.float64), "T": np.asarray(labels.T, np.float64),
                      "gt": (example["vertices"][0].double().numpy(), example["joints"][0].double().numpy()),
                      "pred": (out["vertices"][0].double().cpu().numpy(), out["joints"][0].double().cpu().numpy()),
                      "errors": {m: float(errors[m][i]) for m in METRICS}})
    return tiles


def recorded_tz_source(checkpoint: str | Path, cfg: PoseTrainConfig) -> str:
    """The Tz source a checkpoint was trained with, as usable here: a shipped model's recorded
    F^Tz path (a path on the machine that trained it) becomes the shipped F^Tz; any other
    checkpoint path that is not here is a ConfigError asking for ``--tz``."""
    source = parse_tz_source(cfg.tz_source, "tz_source", must_exist=False)
    if source.kind != "checkpoint" or source.path.is_file():
        return cfg.tz_source
    if Path(checkpoint).resolve().parent == DEFAULT_DIR:
        return str(default_checkpoint("tz"))
    raise ConfigError(f"{checkpoint} was trained with Tz from {cfg.tz_source}, which is not here: "
                      f"pass --tz gt | noisy:S | a F^Tz checkpoint")


def _tz_label(cfg: PoseTrainConfig, shuffle_tz: bool) -> str:
    if not cfg.uses_tz:
        return "unused"
    return f"{cfg.tz_source}, shuffled across the batch" if shuffle_tz else cfg.tz_source


def markdown(report: dict) -> str:
    """The report as Markdown (errors in mm)."""
    title = (f"# F^pose ({report['stage']}, Tz: {report['tz_source']}) on split `{report['split']}` "
             f"({report['num_samples']} samples)\n\nErrors in mm; constant = the mean training "
             f"body (shape and per-joint rotations).\n\n")
    return title + model_vs_constant_table(report, METRICS)


def eval_pose(checkpoint: str | Path, data_dir: str | Path | None, split: str = "test",
              out_dir: str | Path | None = None, *, source: SampleSource | None = None,
              body_model=None, tz_source: str | None = None, batch_size: int | None = None,
              num_workers: int = 0, device: str = "auto", limit: int | None = None,
             shuffle_tz: bool = False) -> dict:
    """Evaluate a pose checkpoint on ``split``; writes the report files and returns the report.

    ``source`` / ``body_model`` replace the dataset folder (tests). CheckpointError when the
    dataset's body model is not the checkpoint's."""
    model, cfg = load_trained_model(checkpoint, PoseTask())
    body_model = body_model or dataset_body_model(data_dir)
    require_body_model(checkpoint, cfg.model.body_model, body_model.name)
    if tz_source is not None:
        parse_tz_source(tz_source, "--tz")  # before the mean body reads the whole train split
    updates = {"data": cfg.data.model_copy(update={"batch_size": batch_size or cfg.data.batch_size}),
               "tz_source": tz_source or recorded_tz_source(checkpoint, cfg)}
    cfg = cfg.model_copy(update=updates)
    task = PoseTask(body_model, PoseLossConfig(vertex_subset=None))
    source = source or ShardSource(data_dir)
    target = pick_device(device)
    constant = mean_body(task, source, cfg, num_workers)
    keys, tz_gt, tz_given, model_err, const_err = predict_errors(model, task, source, split, cfg, constant,
                                                                 target, num_workers, limit, shuffle_tz)
    report = {"checkpoint": str(checkpoint), "split": split, "stage": cfg.stage,
              "tz_source": _tz_label(cfg, shuffle_tz), "num_samples": len(keys),
              "model": band_table(model_err, tz_gt), "constant": band_table(const_err, tz_gt)}
    out = Path(out_dir) if out_dir else default_report_dir(checkpoint, "eval-pose", split, limit)
    writer = ReportWriter(out)
    writer.json("pose_eval.json", report)
    writer.markdown("pose_eval.md", markdown(report))
    writer.csv("pose_predictions.csv", ["key", "tz_gt", "tz_given", *METRICS],
               zip(keys, tz_gt, tz_given, *(model_err[m] for m in METRICS)))
    writer.figure("pose_vs_tz.png", errors_vs_tz_figure(tz_gt, model_err, const_err))
    tiles = overlay_tiles(model, task, source, split, cfg, target, keys, tz_given, model_err)
    writer.figure("pose_overlays.png", mesh_overlay_figure(tiles, body_model.faces))
    report["out_dir"] = str(out)
    return report
