"""Depth and focal length rows on a rendered split, per band of true Tz: the constant, the
image F^Tz, Tz from the 2D joints' layout, the two combined, and the camera that perspective-n-
point gives from the lifted 3D joints (free, and with the combined Tz as its prior).

Every row sees the same samples and the same 2D joints (``joints``: ``gt`` the label joints in
the image, ``mediapipe``, or a heatmap-network checkpoint). ``combine`` is the weight of the
joints' Tz in the geometric mean ``Tz_image^(1-w) Tz_joints^w`` (choose it on a validation
split: :func:`best_combine_weight`). Metrics: E_1/Tz and E_Tz (blade.metrics) and, for the PnP
rows, E_f = |f - f_gt| / f_gt (%). Writes ``depth_eval.json``, ``depth_eval.md`` and
``depth_predictions.csv`` to ``out_dir``.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from tqdm import tqdm

from bedlamcc.errors import ConfigError, DatasetError
from blade.camera.pnp import solve_focal_translation
from blade.data.sources import ShardSource, split_tz_values
from blade.metrics import band_masks
from blade.pose.lift.data import JointsFrom
from blade.pose.lift.depth import joints_tz, load_tz_joints
from blade.pose.lift.inference import load_lifter_model
from blade.report import ReportWriter, markdown_table
from blade.tz.evaluate import constant_baseline, error_table
from blade.tz.source import tz_resolver
from blade.wild.landmarks import joint_source

PRIOR_WEIGHT = 1.0
"""Weight of the Tz prior row in the PnP solve (:mod:`blade.camera.pnp`)."""


def combined(tz_image: np.ndarray, tz_joints: np.ndarray, weight: float) -> np.ndarray:
    """The geometric mean ``tz_image^(1 - weight) tz_joints^weight`` (m)."""
    return np.exp((1.0 - weight) * np.log(tz_image) + weight * np.log(tz_joints))


def best_combine_weight(tz_image: np.ndarray, tz_joints: np.ndarray, tz_gt: np.ndarray) -> float:
    """The weight in 0, 0.05, ..., 1 with the least mean E_1/Tz on these samples (validation)."""
    weights = np.linspace(0.0, 1.0, 21)
    errors = [np.abs(1 / combined(tz_image, tz_joints, w) - 1 / tz_gt).mean() for w in weights]
    return float(weights[int(np.argmin(errors))])


def collect(source: ShardSource, split: str, *, image_tz: str | None, joints_tz_path: str | None,
            joints: str, lifter: str | None, limit: int | None,
            joints_from: JointsFrom | None = None) -> dict[str, np.ndarray]:
    """Per sample: ``key``, ``tz_gt``, ``f_gt`` and each source's Tz (and the lifter's 3D
    joints' PnP cameras) as arrays; NaN where a source gives none. The 2D joints are
    ``joints_from(sample)`` if given, else those of the source named ``joints``."""
    image = tz_resolver(image_tz) if image_tz else None
    tz_net = load_tz_joints(joints_tz_path) if joints_tz_path else None
    lift = load_lifter_model(lifter) if lifter else None
    if lift is not None and lift.cfg.stage != "base":
        raise ConfigError(f"--lifter {lifter}: a {lift.cfg.stage!r} lifter; the PnP rows need a base lifter "
                          f"(stage base: its 3D joints do not depend on a Tz)")
    joints_from = joints_from if joints_from is not None else joint_source(joints)
    columns: dict[str, list] = {k: [] for k in ("key", "tz_gt", "f_gt", "image", "joints", "pnp_uv", "pnp_valid",
                                                "pnp_joints", "principal_point")}
    total = source.count(split) if limit is None else min(limit, source.count(split))
    records = (r for u in source.units(split) for r in source.records(u) if source.split_of(r) == split)
    for record, _ in tqdm(zip(records, range(total)), total=total, desc=f"eval depth {split}", unit="sample"):
        sample = source.decode(record)
        labels = sample["labels"]
        uv, valid = joints_from(sample)
        valid = np.asarray(valid, bool)
        columns["key"].append(sample["key"])
        columns["tz_gt"].append(float(labels.tz))
        columns["f_gt"].append(float(np.asarray(labels.K)[0, 0]))
        columns["image"].append(image(sample) if image else np.nan)
        columns["joints"].append(joints_tz(tz_net, uv, valid) if tz_net and valid.sum() >= 2 else np.nan)
        columns["pnp_joints"].append(lift.predict(uv, valid, 1.0)["joints"] if lift and valid.any() else None)
        columns["pnp_uv"].append(uv)
        columns["pnp_valid"].append(valid & (lift.input_joints if lift else valid))
        columns["principal_point"].append(np.asarray(labels.K)[:2, 2])
    if not columns["key"]:
        raise DatasetError(f"no {split!r} samples to evaluate")
    return columns


def pnp_rows(columns: dict, prior: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """(Tz, f) of the PnP camera per sample (NaN where it fails), with ``prior`` Tz or none."""
    tz, f = [], []
    for i, joints in enumerate(columns["pnp_joints"]):
        camera = None if joints is None else solve_focal_translation(
            joints, columns["pnp_uv"][i], columns["pnp_valid"][i], columns["principal_point"][i],
            tz_prior=None if prior is None else float(prior[i]), prior_weight=0.0 if prior is None else PRIOR_WEIGHT)
        tz.append(np.nan if camera is None else camera.tz)
        f.append(np.nan if camera is None else camera.f)
    return np.array(tz), np.array(f)


def band_table(tz: np.ndarray, tz_gt: np.ndarray, f: np.ndarray | None, f_gt: np.ndarray,
               fallback: float) -> dict[str, dict]:
    """F^Tz's per-band table (:func:`blade.tz.evaluate.error_table`) of a row, a failure (no
    estimate) scored as ``fallback``, the constant; plus per band the failures and, where the row
    gives a focal length, E_f (%) mean/median."""
    failed = ~np.isfinite(tz)
    table = error_table(np.where(failed, fallback, tz), tz_gt)
    for band, mask in band_masks(tz_gt).items():
        table[band]["failed"] = int((failed & mask).sum())
        if f is not None:
            ef = 100 * np.abs(f[mask] - f_gt[mask]) / f_gt[mask]
            ef = ef[np.isfinite(ef)]
            table[band]["E_f"] = {"mean": float(ef.mean()), "median": float(np.median(ef))} if ef.size else None
    return table


def eval_depth(data_dir: str | Path, split: str = "test", out_dir: str | Path | None = None, *,
               image_tz: str | None = None, joints_tz_path: str | None = None, joints: str = "gt",
               lifter: str | None = None, combine: float | None = None, train_data: str | Path | None = None,
               limit: int | None = None, joints_from: JointsFrom | None = None) -> dict:
    """The rows of the module docstring; ``combine`` None picks the weight on these samples
    (say so: only on a validation split). ``joints_from(sample) -> (uv, valid)`` overrides the
    2D source named by ``joints`` (which still names it in the report). Returns the report
    (written when ``out_dir``)."""
    if image_tz is None and joints_tz_path is None and lifter is None:
        raise ConfigError("eval-tz depth rows need at least one of --checkpoint, --joints-tz, --lifter")
    source = ShardSource(data_dir)
    c = collect(source, split, image_tz=image_tz, joints_tz_path=joints_tz_path, joints=joints, lifter=lifter,
                limit=limit, joints_from=joints_from)
    tz_gt, f_gt = np.array(c["tz_gt"]), np.array(c["f_gt"])
    train_tz = split_tz_values(ShardSource(train_data) if train_data else source, "train")
    if train_tz.size == 0:
        raise DatasetError(f"no 'train' samples for the constant baseline in {train_data or data_dir} "
                           f"(give --train-data DIR)")
    constant = constant_baseline(train_tz)
    estimates = {"constant": np.full_like(tz_gt, constant)}
    image, tz_joints = np.array(c["image"]), np.array(c["joints"])
    if image_tz:
        estimates["image F^Tz"] = image
    if joints_tz_path:
        estimates["joints Tz"] = tz_joints
    chosen = None
    if image_tz and joints_tz_path:
        ok = np.isfinite(tz_joints)
        chosen = best_combine_weight(image[ok], tz_joints[ok], tz_gt[ok]) if combine is None else combine
        estimates[f"combined (w {chosen:.2f})"] = np.where(ok, combined(image, tz_joints, chosen), image)
    focal = {}
    if lifter:
        prior = next((v for k, v in reversed(estimates.items()) if k != "constant"), None)
        estimates["PnP (free)"], focal["PnP (free)"] = pnp_rows(c, None)
        if prior is not None:
            name = "PnP + Tz prior"
            estimates[name], focal[name] = pnp_rows(c, np.where(np.isfinite(prior), prior, constant))
    rows = {name: band_table(tz, tz_gt, focal.get(name), f_gt, constant) for name, tz in estimates.items()}
    report = {"data": str(data_dir), "split": split, "num_samples": len(tz_gt), "joints": joints,
              "constant_tz": constant, "combine_weight": chosen,
              "combine_weight_chosen_here": combine is None and chosen is not None,
              "image_tz": image_tz, "joints_tz": joints_tz_path, "lifter": lifter, "rows": rows}
    if out_dir is not None:
        writer = ReportWriter(Path(out_dir))
        writer.json("depth_eval.json", report)
        writer.markdown("depth_eval.md", markdown(report))
        names = list(estimates)
        writer.csv("depth_predictions.csv", ["key", "tz_gt", "f_gt", *names, *[f"f {n}" for n in focal]],
                   zip(c["key"], tz_gt, f_gt, *estimates.values(), *focal.values()))
        report["out_dir"] = str(out_dir)
    return report


def markdown(report: dict) -> str:
    """E_1/Tz (1/m) mean per band and row, the ratio to the constant, and E_f (%) of the PnP rows."""
    rows = report["rows"]
    bands = list(rows["constant"])
    lines = [f"# Depth rows on split `{report['split']}` ({report['num_samples']} samples, 2D joints: "
             f"{report['joints']})\n",
             f"Constant: Tz = {report['constant_tz']:.3f} m (the train split)."
             + (f" Combination weight of the joints' Tz: {report['combine_weight']:.2f}"
                + (" (chosen on these samples)" if report["combine_weight_chosen_here"] else "") + "."
                if report["combine_weight"] is not None else "") + "\n",
             "## E_1/Tz mean (1/m) per band of true Tz\n"]
    table = [[name, *[r[b]["E_1/Tz"]["mean"] if r[b]["E_1/Tz"] else None for b in bands],
              (r["all"]["E_1/Tz"]["mean"] / rows["constant"]["all"]["E_1/Tz"]["mean"]),
              sum(r[b]["failed"] for b in bands if b != "all")] for name, r in rows.items()]
    lines.append(markdown_table(["row", *[f"{b} (n {rows['constant'][b]['n']})" for b in bands], "x const", "failed"],
                                table, digits=3))
    focal = [[name, *[r[b]["E_f"]["median"] if r[b].get("E_f") else None for b in bands]]
             for name, r in rows.items() if "E_f" in r["all"]]
    if focal:
        lines += ["\n## E_f median (%) of the PnP cameras\n",
                  markdown_table(["row", *bands], focal, digits=3)]
    return "\n".join(lines)

