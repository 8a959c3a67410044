"""The end-to-end evaluation report: tables in the paper's layout, plots, overlays, one HTML page.

``REPORT/`` receives ``table.md`` (means, medians and per depth band), ``summary.csv`` (every
method x statistic x band), ``results.json`` (every per-sample row), ``metric_vs_tz.png``
(each metric against the GT Tz per method), ``distributions.png`` (E_f and mIoU), ``overlays.png``
(best / median / worst samples by BLADE's mIoU: each method's mesh silhouette and skeleton
over the image) and ``index.html`` (all of it on one self-contained page, images embedded).
"""
from __future__ import annotations

import base64
import html
import textwrap
from pathlib import Path

import numpy as np

from bedlamcc.raster import project, rasterize_mask
from bedlamcc.skeleton import JOINT_PARENTS
from blade.evaluation.cases import make_cases, split_records
from blade.evaluation.rows import METRIC_NAMES, Row, place
from blade.metrics import DEPTH_BANDS
from blade.report import ReportWriter, fmt, markdown_table

PAPER_BEDLAM_CC = {
    "BLADE": {"E_Tz": 0.325, "E_1/Tz": 0.305, "E_Txy": 0.065, "E_f": 25.7, "PA-MPJPE": 57.8,
              "MPJPE": 85.8, "PVE": 106.8, "mIoU": 72.8, "P-mIoU": 44.5},
    "Zolly": {"E_Tz": 0.539, "E_1/Tz": 0.634, "E_Txy": 0.081, "E_f": 46.1, "PA-MPJPE": 68.8,
              "MPJPE": 107.8, "PVE": 131.8, "mIoU": 51.8, "P-mIoU": 21.2},
}
"""The paper's Table A1 on its own Unreal-rendered Bedlam-cc (for reference, not comparable)."""

UNITS = {"E_Tz": "m", "E_1/Tz": "1/m", "E_Txy": "m", "E_f": "%", "PA-MPJPE": "mm", "MPJPE": "mm",
         "PVE": "mm", "mIoU": "%", "P-mIoU": "%", "seconds": "s"}


def band_of(tz: float) -> str | None:
    """The depth band label of a GT Tz (m), or None outside every band."""
    for low, high in DEPTH_BANDS:
        if low <= tz < high or (high == DEPTH_BANDS[-1][1] and tz == high):
            return f"{low:g}-{high:g} m"
    return None


def summarize(rows: list[dict]) -> dict:
    """``{method: {"all" | band: {"n", metric: {"mean", "median"}}}}``, methods in row order."""
    summary = {}
    for method in dict.fromkeys(r["method"] for r in rows):
        mine = [r for r in rows if r["method"] == method]
        groups = {"all": mine}
        for row in mine:
            band = band_of(row["tz_gt"])
            if band:
                groups.setdefault(band, []).append(row)
        summary[method] = {name: _stats(group) for name, group in groups.items()}
    return summary


def _stats(rows: list[dict]) -> dict:
    stats = {"n": len(rows)}
    for metric in METRIC_NAMES + ("mask_IoU",):
        values = np.array([r[metric] for r in rows], np.float64)
        stats[metric] = {"mean": float(values.mean()), "median": float(np.median(values))}
    return stats


def _header() -> list[str]:
    return ["method"] + [f"{m} ({UNITS[m]})" for m in METRIC_NAMES]


def main_table(summary: dict, statistic: str) -> str:
    rows = [[method] + [stats["all"][m][statistic] for m in METRIC_NAMES]
            for method, stats in summary.items()]
    return markdown_table(_header(), rows)


def paper_table() -> str:
    rows = [[f"paper: {name} (Unreal Bedlam-cc)"] + [values.get(m) for m in METRIC_NAMES]
            for name, values in PAPER_BEDLAM_CC.items()]
    return markdown_table(_header(), rows)


def band_table(summary: dict, metric: str) -> str:
    bands = [f"{low:g}-{high:g} m" for low, high in DEPTH_BANDS]
    rows = [[method] + [_band_cell(stats, band, metric) for band in bands]
            for method, stats in summary.items()]
    return markdown_table(["method"] + bands, rows)


def _band_cell(stats: dict, band: str, metric: str) -> str:
    if band not in stats:
        return "–"
    return f"{fmt(stats[band][metric]['mean'])} (n={stats[band]['n']})"


def markdown(summary: dict, run: dict, n_samples: int) -> str:
    """``table.md``: the paper's Table A1 layout, means then medians, then per band."""
    parts = [f"# End-to-end evaluation: {n_samples} `{run['split']}` images of `{run['data']}`\n",
             f"Tz from `{run['tz']}`, F^pose `{run['pose']}`, base F^pose `{run['base_pose']}`. "
             "Rows: BLADE (F^Tz, Tz-conditioned F^pose, silhouette solver), the heuristic cameras "
             "placing the same mesh, and oracles that replace one input by the ground truth. "
             "MPJPE, PA-MPJPE and PVE are pelvis-relative (they do not depend on the camera).\n",
             "## Means\n", main_table(summary, "mean"),
             "## Medians\n", main_table(summary, "median"),
             "## The paper's numbers, for reference\n",
             "On the paper's own Unreal-rendered Bedlam-cc with a pretrained AiOS base: not "
             "comparable one to one with a CPU-trained model on this Blender set.\n",
             paper_table(), "## Per depth band (GT Tz), means\n"]
    for metric in ("E_1/Tz", "E_f", "PA-MPJPE", "mIoU"):
        parts += [f"### {metric} ({UNITS[metric]})\n", band_table(summary, metric)]
    if run.get("mask", "gt") != "gt":
        parts += [f"## Person masks from {run['mask']}\n",
                  "F^Tz crops and the solver fits these masks; mIoU above is still against the "
                  "rendered (GT) mask. Their own IoU against the GT mask (percent; an image where "
                  "no person was found counts 0 and is scored with the rendered mask):\n",
                  mask_table(summary)]
    return "\n".join(parts)


def mask_table(summary: dict) -> str:
    """The solver's person mask against the GT mask (one per sample, the same for every
    method): mean and median, overall and per band."""
    stats = next(iter(summary.values()))
    groups = ["all"] + [f"{low:g}-{high:g} m" for low, high in DEPTH_BANDS]
    rows = [[statistic] + [stats[g]["mask_IoU"][statistic] if g in stats else None for g in groups]
            for statistic in ("mean", "median")]
    return markdown_table([""] + [f"{g} (n={stats[g]['n'] if g in stats else 0})" for g in groups], rows)


def csv_rows(summary: dict):
    for method, groups in summary.items():
        for group, stats in groups.items():
            for statistic in ("mean", "median"):
                yield [method, group, statistic, stats["n"]] + [stats[m][statistic] for m in METRIC_NAMES]


def metric_vs_tz_figure(rows: list[dict]):
    """Each metric against GT Tz (log axis), one colour per method."""
    from matplotlib.figure import Figure

    metrics = ("E_1/Tz", "E_Txy", "E_f", "PA-MPJPE", "mIoU", "P-mIoU")
    fig = Figure(figsize=(15, 8.5))
    axes = fig.subplots(2, 3)
    methods = list(dict.fromkeys(r["method"] for r in rows))
    for ax, metric in zip(axes.flat, metrics):
        for method in methods:
            mine = [r for r in rows if r["method"] == method]
            ax.scatter([r["tz_gt"] for r in mine], [r[metric] for r in mine], s=8, alpha=0.6,
                       label=method)
        ax.set_xscale("log")
        ax.set_xlabel("GT Tz (m)")
        ax.set_ylabel(f"{metric} ({UNITS[metric]})")
        if metric == "E_f":
            ax.set_yscale("symlog", linthresh=10)
    axes.flat[0].legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    return fig


def distributions_figure(rows: list[dict]):
    """Cumulative distributions of E_f and mIoU per method."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 4.5))
    axes = fig.subplots(1, 2)
    for ax, metric in zip(axes, ("E_f", "mIoU")):
        for method in dict.fromkeys(r["method"] for r in rows):
            values = np.sort([r[metric] for r in rows if r["method"] == method])
            ax.step(values, np.arange(1, len(values) + 1) / len(values), where="post", label=method)
        ax.set_xlabel(f"{metric} ({UNITS[metric]})")
        ax.set_ylabel("fraction of images")
        if metric == "E_f":
            ax.set_xscale("symlog", linthresh=10)
    axes[1].legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    return fig


def pick_samples(rows: list[dict], method: str = "BLADE") -> list[tuple[str, str]]:
    """(label, key) of the best, median and worst sample by ``method``'s mIoU."""
    mine = sorted((r for r in rows if r["method"] == method), key=lambda r: r["mIoU"])
    if not mine:
        return []
    picks = [("worst", mine[0]), ("median", mine[len(mine) // 2]), ("best", mine[-1])]
    seen, out = set(), []
    for label, row in picks:
        if row["key"] not in seen:
            seen.add(row["key"])
            out.append((label, row["key"]))
    return out


def overlay_figure(picked: list[tuple[str, dict, list]], methods: list[str]):
    """Rows: picked samples; columns: methods. Green: the method's mesh silhouette outline;
    yellow: its skeleton; the title gives mIoU and E_f."""
    from matplotlib.figure import Figure


    fig = Figure(figsize=(2.6 * len(methods), 2.8 * len(picked)))
    axes = fig.subplots(len(picked), len(methods), squeeze=False)
    for r, (label, sample, drawn) in enumerate(picked):
        for c, method in enumerate(methods):
            ax = axes[r, c]
            ax.imshow(sample["rgb"])
            entry = drawn[c]
            ax.contour(entry["silhouette"], levels=[0.5], colors="#00ff66", linewidths=0.8)
            uv = entry["joints_2d"]
            for child, parent in enumerate(JOINT_PARENTS):
                if parent >= 0 and entry["in_front"][child] and entry["in_front"][parent]:
                    ax.plot(*uv[[parent, child]].T, color="#ffcc00", linewidth=0.7)
            H, W = sample["seg"].shape
            ax.set_xlim(-0.5, W - 0.5)
            ax.set_ylim(H - 0.5, -0.5)
            ax.set_title(f"{textwrap.fill(method, 30)}\n{label} {sample['key']}: IoU "
                         f"{fmt(entry['mIoU'], 3)} %, E_f {fmt(entry['E_f'], 3)} %", fontsize=6)
            ax.axis("off")
    fig.tight_layout()
    return fig


def overlays(keys: list[tuple[str, str]], rows: list[dict], networks, source, split, topology,
             methods: list[str], table_rows):
    """Draw the picked samples under each method (recomputes their meshes and cameras)."""
    wanted = {key for _, key in keys}
    samples = {r["__key__"]: source.decode(r) for r in split_records(source, split, None)
               if r["__key__"] in wanted}
    order = [(label, samples[key]) for label, key in keys if key in samples]
    cases = {c.key: c for c in make_cases([s for _, s in order], networks, table_rows)}
    by_method = {row.name: row for row in table_rows}
    scored = {(r["key"], r["method"]): r for r in rows}
    picked = []
    for label, sample in order:
        case, drawn = cases[sample["key"]], []
        for method in methods:
            row = by_method[method]
            solution, _ = place(case, row, topology["faces"])
            vertices, joints = case.meshes[(row.mesh, row.tz if row.mesh != "gt" else "-")]
            H, W = case.seg.shape
            cam_joints = joints + solution.T
            drawn.append({"silhouette": rasterize_mask(vertices + solution.T, topology["faces"],
                                                       solution.K, H, W),
                          "joints_2d": project(cam_joints, solution.K),
                          "in_front": cam_joints[:, 2] > 0.01, **scored[(sample["key"], method)]})
        picked.append((label, sample, drawn))
    return overlay_figure(picked, methods) if picked else None


def html_page(markdown_text: str, images: dict[str, Path]) -> str:
    """One self-contained page: the tables (from ``table.md``) and every figure embedded."""
    body = [_markdown_to_html(markdown_text)]
    for title, path in images.items():
        data = base64.b64encode(path.read_bytes()).decode()
        body.append(f'<h2>{html.escape(title)}</h2>\n<img alt="{html.escape(title)}" '
                    f'src="data:image/png;base64,{data}">')
    style = ("body{font-family:sans-serif;margin:2em;max-width:1400px}table{border-collapse:"
             "collapse;font-size:12px;margin-bottom:1em}td,th{border:1px solid #ccc;padding:3px 6px;"
             "text-align:right}td:first-child,th:first-child{text-align:left}img{max-width:100%}")
    return ("<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>BLADE evaluation</title>"
            f"<style>{style}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n")


def _markdown_to_html(text: str) -> str:
    """The small Markdown subset ``markdown`` writes: headings, paragraphs, pipe tables."""
    out, table = [], []

    def flush():
        if table:
            head, *rest = [[html.escape(c.strip()) for c in line.strip("|").split("|")]
                           for line in table if not set(line) <= set("|-: ")]
            out.append("<table><tr>" + "".join(f"<th>{c}</th>" for c in head) + "</tr>"
                       + "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in rest)
                       + "</table>")
            table.clear()

    for line in text.splitlines():
        if line.startswith("|"):
            table.append(line)
            continue
        flush()
        if line.startswith("#"):
            level = len(line) - len(line.lstrip("#"))
            out.append(f"<h{level}>{_inline_code(html.escape(line[level:].strip()))}</h{level}>")
        elif line.strip():
            out.append(f"<p>{_inline_code(html.escape(line))}</p>")
    flush()
    return "\n".join(out)


def _inline_code(text: str) -> str:
    """`code` spans as <code> (the text is already HTML-escaped)."""
    import re

    return re.sub(r"`([^`]+)`", r"<code>\1</code>", text)


def write_report(out: Path, rows: list[dict], run: dict, networks, source, split, topology) -> ReportWriter:
    """Write every file of the report folder (see the module docstring)."""
    writer = ReportWriter(out)
    summary = summarize(rows)
    n_samples = len({r["key"] for r in rows})
    text = markdown(summary, run, n_samples)
    writer.markdown("table.md", text)
    writer.json("results.json", {"run": run, "summary": summary, "rows": rows})
    writer.csv("summary.csv", ["method", "group", "statistic", "n"] + list(METRIC_NAMES),
               csv_rows(summary))
    images = {"Metrics against the GT Tz": writer.figure("metric_vs_tz.png", metric_vs_tz_figure(rows)),
              "E_f and mIoU distributions": writer.figure("distributions.png", distributions_figure(rows))}
    table_rows = [Row(**r) for r in run["rows"]]
    methods = [r.name for r in table_rows if r.name == "BLADE" or r.camera != "blade" or "base" in r.name]
    figure = overlays(pick_samples(rows), rows, networks, source, split, topology, methods, table_rows)
    if figure is not None:
        images["Worst, median and best samples (by BLADE's mIoU)"] = writer.figure("overlays.png", figure, dpi=100)
    page = out / "index.html"
    page.write_text(html_page(text, images))
    writer.paths.append(page)
    return writer
