"""Evaluation of F^Tz on a held-out split, against the best constant prediction.

Metrics (blade.metrics): E_Tz = |Tz - Tz_gt| (m) and E_1/Tz = |1/Tz - 1/Tz_gt| (1/m), mean and
median, over all samples and per band of true depth [0.1, 0.3), [0.3, 0.6), [0.6, 1.2), [1.2, 3),
[3, 10] m.
Baseline: the constant c minimising mean |c - Tz| / Tz over the train split, i.e. the median of
the train Tz weighted by 1/Tz. Writes ``tz_eval.json``, ``tz_eval.md``, ``tz_predictions.csv``
and ``tz_scatter.png`` (predicted vs true Tz, log axes) to the output folder, by default
``RUN/eval/{split}-step_N`` in the checkpoint's run folder (:func:`blade.report.default_report_dir`).
"""
from __future__ import annotations

import math
from itertools import islice
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from bedlamcc.errors import ConfigError, DatasetError
from blade.data.sources import SampleSource, ShardSource, split_tz_values
from blade.data.stream import make_loader
from blade.metrics import DEPTH_BANDS, band_masks, depth_error, inverse_depth_error  # noqa: F401  (re-exported)
from blade.report import ReportWriter, default_report_dir, fmt, model_vs_constant_table
from blade.training.checkpoint import load_trained_model
from blade.training.devices import pick_device
from blade.tz.config import TzTrainConfig, load_tz_config
from blade.tz.crops import TzStream
from blade.tz.task import TZ

# metres; the last includes its top. 0.1-0.3: Tz below the 0.3 m sphere radius, where a close
# camera aims above the pelvis (the paper's bands start at 0.3 m).
METRICS = {"E_Tz": depth_error, "E_1/Tz": inverse_depth_error}


def constant_baseline(train_tz: np.ndarray) -> float:
    """argmin_c sum_i |c - t_i| / t_i: the weighted median of t with weights 1/t (m)."""
    order = np.argsort(train_tz)
    values, weights = train_tz[order], 1.0 / train_tz[order]
    cumulative = np.cumsum(weights)
    return float(values[np.searchsorted(cumulative, 0.5 * cumulative[-1])])


def error_table(tz: np.ndarray, tz_gt: np.ndarray) -> dict[str, dict]:
    """Per band: n and, per metric, mean and median (None for an empty band)."""
    table = {}
    for band, mask in band_masks(tz_gt).items():
        row: dict = {"n": int(mask.sum())}
        for name, metric in METRICS.items():
            errors = metric(tz[mask], tz_gt[mask]).numpy()
            row[name] = {"mean": float(errors.mean()), "median": float(np.median(errors))} if errors.size else None
        table[band] = row
    return table


def predict(model: torch.nn.Module, stream: TzStream, num_workers: int, device: torch.device,
            limit: int | None = None) -> tuple[list[str], np.ndarray, np.ndarray]:
    """(keys, predicted Tz, true Tz) over one pass of ``stream`` (the first ``limit`` samples), m."""
    model.eval().to(device)
    keys, preds, truths = [], [], []
    total = min(limit, stream.source.count(stream.split)) if limit else stream.source.count(stream.split)
    batches = make_loader(stream, num_workers)
    if limit is not None:
        batches = islice(batches, math.ceil(limit / stream.cfg.batch_size))
    for batch in tqdm(batches, total=math.ceil(total / stream.cfg.batch_size), desc=f"eval-tz {stream.split}",
                      unit="batch", dynamic_ncols=True):
        preds.append(TZ.predict(model, batch, device))
        truths.append(batch["tz"].double())
        keys += list(batch["key"])
    if not keys:
        raise DatasetError(f"no {stream.split!r} samples to evaluate")
    keys = keys[:limit] if limit else keys
    return keys, torch.cat(preds).numpy()[:len(keys)], torch.cat(truths).numpy()[:len(keys)]


def markdown(report: dict) -> str:
    """The report's tables as Markdown (errors: E_Tz in m, E_1/Tz in 1/m)."""
    title = (f"# F^Tz on split `{report['split']}` ({report['num_samples']} samples)\n\n"
             f"Constant baseline: Tz = {fmt(report['constant_tz'])} m (from the train split).\n\n"
             + test_time_line(report.get("test_time") or {}))
    return title + model_vs_constant_table(report, METRICS)


def test_time_line(test_time: dict) -> str:
    """A Markdown line naming the test-time averaging of a report ("" when there was none)."""
    views = [f"crops of {', '.join(f'{s:g}' for s in test_time['box_scales'])} x the mask box"
             ] if test_time.get("box_scales") else []
    views += ["mirrored"] if test_time.get("mirror") else []
    return f"Test-time averaging (geometric mean): {', '.join(views)}.\n\n" if views else ""


def scatter_plot(tz: np.ndarray, tz_gt: np.ndarray, constant: float):
    """Predicted vs true Tz, log-log, with the identity and the constant baseline (a Figure)."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import NullFormatter

    fig = Figure(figsize=(5, 5))
    ax = fig.subplots()
    low, high = min(tz.min(), tz_gt.min()) * 0.9, max(tz.max(), tz_gt.max()) * 1.1
    ax.scatter(tz_gt, tz, s=4, alpha=0.5, label="$F^{Tz}$")
    ax.plot([low, high], [low, high], "k--", lw=1, label="Tz = Tz_gt")
    ax.axhline(constant, color="tab:red", lw=1, label=f"constant {constant:.2f} m")
    ax.set(xscale="log", yscale="log", xlim=(low, high), ylim=(low, high),
           xlabel="true Tz (m)", ylabel="predicted Tz (m)")
    ticks = [edge for edge in sorted({e for band in DEPTH_BANDS for e in band}) if low <= edge <= high]
    for axis in (ax.xaxis, ax.yaxis):  # band edges as plain numbers, no minor-tick labels
        axis.set_ticks(ticks, [f"{t:g}" for t in ticks])
        axis.set_minor_formatter(NullFormatter())
    ax.legend(loc="upper left")
    fig.tight_layout()
    return fig


def _write_outputs(out: Path, report: dict, keys: list[str], tz: np.ndarray, tz_gt: np.ndarray) -> ReportWriter:
    writer = ReportWriter(out)
    writer.json("tz_eval.json", report)
    writer.markdown("tz_eval.md", markdown(report))
    writer.csv("tz_predictions.csv", ["key", "tz_gt", "tz_pred"], zip(keys, tz_gt, tz))
    writer.figure("tz_scatter.png", scatter_plot(tz, tz_gt, report["constant_tz"]))
    return writer


TEST_TIME_KEYS = "data.test_time."
"""The only config keys ``eval_tz``'s overrides may set (the rest define the trained model)."""


def with_test_time(cfg: TzTrainConfig, overrides: list[str] | None) -> TzTrainConfig:
    """The checkpoint's config with ``data.test_time.*=value`` overrides (ConfigError otherwise)."""
    if not overrides:
        return cfg
    for assignment in overrides:
        if not assignment.startswith(TEST_TIME_KEYS):
            raise ConfigError(f"eval-tz --set {assignment!r}: only {TEST_TIME_KEYS}* (mirror, box_scales) "
                              "can change at evaluation; the rest is the trained model's")
    return load_tz_config(cfg, overrides)


def eval_tz(checkpoint: str | Path, data_dir: str | Path | None, split: str = "test",
            out_dir: str | Path | None = None, *, source: SampleSource | None = None,
            batch_size: int | None = None, num_workers: int = 0, device: str = "auto",
            limit: int | None = None, overrides: list[str] | None = None,
            train_data: str | Path | None = None) -> dict:
    """Evaluate a checkpoint on ``split`` (its first ``limit`` samples); writes the report files
    and returns the report.

    ``overrides``: ``data.test_time.*=value`` (test-time averaging; default: the checkpoint's).
    ``train_data``: the dataset whose train split gives the constant baseline (default: the
    evaluated one, e.g. a separate validation set's training data). ``out_dir`` defaults to
    ``RUN/eval/{split}-step_N[-firstLIMIT]`` in the checkpoint's run folder."""
    if limit is not None and limit < 1:
        raise ConfigError(f"--limit must be at least 1, got {limit}")
    model, cfg = load_trained_model(checkpoint, TZ)
    cfg = with_test_time(cfg, overrides)
    source = source or ShardSource(data_dir)
    data_cfg = cfg.data.model_copy(update={"batch_size": batch_size or cfg.data.batch_size})
    stream = TzStream(source, split, data_cfg, train=False)
    keys, tz, tz_gt = predict(model, stream, num_workers, pick_device(device), limit)
    train_tz = split_tz_values(ShardSource(train_data) if train_data else source, cfg.data.train_split)
    if train_tz.size == 0:
        raise DatasetError(f"no {cfg.data.train_split!r} samples for the constant baseline in "
                           f"{train_data or data_dir or 'the source'} (give --train-data DIR)")
    constant = constant_baseline(train_tz)
    report = {"checkpoint": str(checkpoint), "split": split, "num_samples": len(keys), "constant_tz": constant,
              "test_time": cfg.data.test_time.model_dump(),
              "model": error_table(tz, tz_gt), "constant": error_table(np.full_like(tz_gt, constant), tz_gt)}
    out = Path(out_dir) if out_dir else default_report_dir(checkpoint, "eval", split, limit)
    _write_outputs(out, report, keys, tz, tz_gt)
    report["out_dir"] = str(out)
    return report
