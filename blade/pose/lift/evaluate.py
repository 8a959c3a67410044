"""Evaluation of the lifter on a rendered split, in the shape of the paper's Table 5.

Rows, all on the same 2D joints (``joints``: ``gt`` the label joints in the image, or a 2D
source from :mod:`blade.keypoints`): the base lifter (no Tz); the control lifter given Tz
from F^Tz (``tz_model``), from the label, and from the label of the next sample in the batch
(``shuffled``: does it use Tz at all?); and the mean body (the train split's mean shape and
per-joint chordal mean rotation, root in the camera frame included, as in
:mod:`blade.pose.evaluate`). Metrics: MPJPE, PA-MPJPE, PVE (mm, pelvis-relative, camera
axes), mean and median overall and per band of true Tz.

Writes ``lifter_eval.json``, ``lifter_eval.md``, ``lifter_predictions.csv`` (per sample and
row) and ``lifter_overlays.png`` (the best, median and worst samples of the first control row,
or of the base without a control: label mesh | predicted mesh) to ``out_dir`` (default
``RUN/eval-lifter/{split}-step_N`` of the base checkpoint).
"""
from __future__ import annotations

import math
from itertools import islice
from pathlib import Path

import numpy as np
import roma
import torch
from tqdm import tqdm

from bedlamcc.errors import DatasetError
from blade.data.sources import SampleSource, ShardSource
from blade.data.stream import make_loader
from blade.pose.evaluate import METRICS, band_table, pose_errors
from blade.pose.figures import mesh_overlay_figure, pick_tiles
from blade.pose.lift.config import LiftLossConfig
from blade.pose.lift.data import JointsFrom, per_sample
from blade.pose.lift.task import LIFTER, LiftTask
from blade.pose.train import dataset_body_model
from blade.report import ReportWriter, default_report_dir, markdown_table
from blade.training.checkpoint import load_trained_model
from blade.tz.source import parse_tz_source

MEAN_BODY = "mean body"


def _batches(task: LiftTask, source: SampleSource, split: str, cfg, limit: int | None, *, tz_source: str,
             joints_from: JointsFrom | None, desc: str):
    stream = task.make_stream(source, split, cfg, train=False, tz_source=tz_source, joints_from=joints_from)
    total = source.count(split) if limit is None else min(limit, source.count(split))
    count = math.ceil(total / cfg.data.batch_size)
    return tqdm(islice(make_loader(stream, 0), count), total=count, desc=desc, unit="batch", dynamic_ncols=True)


def mean_body(task: LiftTask, source: SampleSource, cfg, split: str = "train") -> tuple[torch.Tensor, torch.Tensor]:
    """Mean shape (D,) and per-joint chordal mean rotation (22, 3, 3) of ``split``'s targets."""
    shapes, total, count = [], torch.zeros(22, 3, 3, dtype=torch.float64), 0
    for batch in _batches(task, source, split, cfg, None, tz_source="gt", joints_from=None,
                          desc=f"mean body ({split})"):
        shapes.append(batch["shape"].double())
        total += batch["rotations"].double().sum(0)
        count += len(batch["shape"])
    if not count:
        raise DatasetError(f"no {split!r} samples for the mean-body baseline")
    return torch.cat(shapes).mean(0).float(), roma.special_procrustes(total / count).float()


@torch.no_grad()
def row_errors(model, task: LiftTask, source: SampleSource, split: str, cfg, limit: int | None, *,
               tz_source: str, joints_from: JointsFrom | None, shuffle: bool, constant=None, desc: str
               ) -> tuple[list[str], np.ndarray, dict[str, np.ndarray]]:
    """(keys, Tz_gt, errors per metric (mm)) of one row; ``constant`` (shape, rotations) scores
    that fixed body instead of ``model``."""
    device = torch.device("cpu")
    layer = task.body_layer(device)
    keys, tz, errors = [], [], {m: [] for m in METRICS}
    for batch in _batches(task, source, split, cfg, limit, tz_source=tz_source, joints_from=joints_from, desc=desc):
        if shuffle:
            batch = {**batch, "tz_input": torch.roll(batch["tz_input"], -1)}
        if constant is None:
            out = task.forward(model.eval(), batch, device)
            joints, vertices = out["joints"], out["vertices"]
        else:
            vertices, joints = layer(constant[0][None], constant[1][None])
            joints, vertices = (x.expand(len(batch["key"]), -1, -1) for x in (joints, vertices))
        for name, value in pose_errors(joints.double(), vertices.double(), batch["joints"].double(),
                                       batch["vertices"].double()).items():
            errors[name].append(value.numpy())
        keys += list(batch["key"])
        tz.append(batch["tz"].double().numpy())
    if not keys:
        raise DatasetError(f"no {split!r} samples to evaluate")
    n = len(keys) if limit is None else min(limit, len(keys))
    return keys[:n], np.concatenate(tz)[:n], {m: np.concatenate(v)[:n] for m, v in errors.items()}


@torch.no_grad()
def overlay_tiles(model, task: LiftTask, source: SampleSource, split: str, cfg, keys: list[str],
                  errors: dict[str, np.ndarray], *, tz_source: str, joints_from: JointsFrom | None) -> list[dict]:
    """The best, median and worst samples by PA-MPJPE (:func:`blade.pose.figures.pick_tiles`):
    label and predicted meshes, both placed with the label camera, the prediction as in the row."""
    from torch.utils.data import default_collate

    picked = pick_tiles(keys, errors["PA-MPJPE"])
    wanted = {key for _, key in picked}
    samples = {}
    for unit in source.units(split):
        for record in source.records(unit):
            key = record.get("__key__", record.get("key"))
            if key in wanted and source.split_of(record) == split:
                samples[key] = source.decode(record)
    stream = task.make_stream(source, split, cfg, train=False, tz_source=tz_source, joints_from=joints_from)
    index = {key: i for i, key in enumerate(keys)}
    tiles = []
    for label, key in picked:
        sample = samples[key]
        batch = default_collate([stream.example(sample, None)])
        out = task.forward(model.eval(), batch, torch.device("cpu"))
        labels = sample["labels"]
        tiles.append({"label": label, "key": key, "rgb": np.asarray(sample["rgb"]),
                      "K": np.asarray(labels.K, np.float64), "T": np.asarray(labels.T, np.float64),
                      "gt": (batch["vertices"][0].double().numpy(), batch["joints"][0].double().numpy()),
                      "pred": (out["vertices"][0].double().numpy(), out["joints"][0].double().numpy()),
                      "errors": {m: float(errors[m][index[key]]) for m in METRICS}})
    return tiles


def markdown(report: dict) -> str:
    """Mean PA-MPJPE / MPJPE per row and band, then the overall table (mm)."""
    bands = [b for b in next(iter(report["rows"].values())) if b != "all"]
    lines = [f"# The lifter on split `{report['split']}` ({report['num_samples']} samples), "
             f"2D joints: {report['joints']}\n", "Errors in mm (mean); bands of true Tz in m.\n"]
    for metric in ("PA-MPJPE", "MPJPE"):
        header = ["row", "all", *bands]
        rows = [[name, *(table[b][metric]["mean"] if table[b][metric] else None for b in ["all", *bands])]
                for name, table in report["rows"].items()]
        lines += [f"## {metric}\n", markdown_table(header, rows, 3), ""]
    lines += ["## All metrics (mean / median)\n",
              markdown_table(["row", *METRICS], [[name, *(f"{t['all'][m]['mean']:.1f} / {t['all'][m]['median']:.1f}"
                                                          for m in METRICS)]
                                                 for name, t in report["rows"].items()]), ""]
    return "\n".join(lines)


def eval_lifter(base: str | Path, data_dir: str | Path | None, split: str = "test", out_dir: str | Path | None = None,
                *, control: str | Path | None = None, tz_model: str | Path | None = None, joints: str = "gt",
                joints_from: JointsFrom | None = None, source: SampleSource | None = None, body_model=None,
                limit: int | None = None, train_data: str | Path | None = None,
                train_source: SampleSource | None = None) -> dict:
    """Evaluate the lifter rows (see the module docstring); writes the report, returns it.

    ``joints`` names the 2D source in the report; ``joints_from`` computes it (None: labels).
    The mean body comes from the train split of ``train_data`` (default: the evaluated data)."""
    if tz_model is not None:
        parse_tz_source(str(tz_model), "--tz-model")
    base_model, base_cfg = load_trained_model(base, LIFTER)
    body_model = body_model or dataset_body_model(data_dir)
    source = source or ShardSource(data_dir)
    task = LiftTask(body_model, LiftLossConfig(vertex_subset=None))
    joints_from = None if joints_from is None else per_sample(joints_from)
    runs = [("base (no Tz)", base_model, base_cfg, "gt", False)]
    if control is not None:
        control_model, control_cfg = load_trained_model(control, LIFTER)
        if tz_model is not None:
            runs.append(("control, Tz: F^Tz", control_model, control_cfg, str(tz_model), False))
        runs += [("control, Tz: GT", control_model, control_cfg, "gt", False),
                 ("control, Tz: GT shuffled", control_model, control_cfg, "gt", True)]
    rows, sample_errors = {}, {}
    for name, model, cfg, tz, shuffle in runs:
        keys, tz_gt, errors = row_errors(model, task, source, split, cfg, limit, tz_source=tz,
                                         joints_from=joints_from, shuffle=shuffle, desc=name)
        rows[name], sample_errors[name] = band_table(errors, tz_gt), errors
    train_source = train_source or (ShardSource(train_data) if train_data else source)
    constant = mean_body(task, train_source, base_cfg)
    _, _, errors = row_errors(None, task, source, split, base_cfg, limit, tz_source="gt", joints_from=None,
                              shuffle=False, constant=constant, desc=MEAN_BODY)
    rows[MEAN_BODY], sample_errors[MEAN_BODY] = band_table(errors, tz_gt), errors
    report = {"base": str(base), "control": None if control is None else str(control),
              "tz_model": None if tz_model is None else str(tz_model), "joints": joints, "split": split,
              "num_samples": len(keys), "rows": rows}
    out = Path(out_dir) if out_dir else default_report_dir(base, "eval-lifter", split, limit)
    writer = ReportWriter(out)
    writer.json("lifter_eval.json", report)
    writer.markdown("lifter_eval.md", markdown(report))
    writer.csv("lifter_predictions.csv", ["key", "tz_gt", *(f"{r}: {m}" for r in sample_errors for m in METRICS)],
               zip(keys, tz_gt, *(sample_errors[r][m] for r in sample_errors for m in METRICS)))
    shown = "control, Tz: GT" if control is not None else "base (no Tz)"  # the figure's row
    _, model, cfg, tz, _ = next(run for run in runs if run[0] == shown)
    tiles = overlay_tiles(model, task, source, split, cfg, keys, sample_errors[shown], tz_source=tz,
                          joints_from=joints_from)
    writer.figure("lifter_overlays.png", mesh_overlay_figure(tiles, body_model.faces))
    report["out_dir"] = str(out)
    return report
