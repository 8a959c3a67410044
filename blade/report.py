"""Report folders of eval-tz, solve-camera and the demo: Markdown, JSON, CSV and figures.

Numbers meant for people (Markdown tables, CSV cells) go through :func:`fmt`: 0 for |x| < 1e-9,
integers as they are, other values with 4 significant digits (6 in CSVs) in positional
notation, never ``1.041e-17``. JSON keeps full precision (it is for programs). Default report
folders live in the run folder of the checkpoint they describe, never in the dataset folder.
"""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any, Iterable, Sequence

from bedlamcc.folders import ensure_folder

ZERO = 1e-9  # |x| below this prints as 0
MISSING = "–"


def fmt(value: Any, digits: int = 4) -> str:
    """A number for people: '0' below 1e-9, ``digits`` significant digits, no exponent; None/NaN '–'."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return MISSING
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        try:
            value = float(value)  # numpy scalars, 0-d tensors
        except (TypeError, ValueError):
            return str(value)
    if isinstance(value, int):
        return str(value)
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    if abs(value) < ZERO:
        return "0"
    magnitude = math.floor(math.log10(abs(value)))
    decimals = max(0, digits - 1 - magnitude)
    text = f"{value:.{decimals}f}"
    return text.rstrip("0").rstrip(".") if "." in text else text


def markdown_table(header: Sequence[str], rows: Iterable[Sequence[Any]], digits: int = 4) -> str:
    """A Markdown table; numeric cells through :func:`fmt`, strings as they are."""
    cell = lambda v: v if isinstance(v, str) else fmt(v, digits)  # noqa: E731
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def demote_headings(markdown: str, levels: int) -> str:
    """``markdown`` with every ATX heading ``levels`` deeper (``#`` -> ``###`` for 2), code
    blocks left alone: for embedding one report as a section of another."""
    lines, fenced = [], False
    for line in markdown.splitlines():
        if line.startswith("```"):
            fenced = not fenced
        elif not fenced and line.startswith("#"):
            line = "#" * levels + line
        lines.append(line)
    return "\n".join(lines) + ("\n" if markdown.endswith("\n") else "")


def run_dir_of(checkpoint: str | Path) -> Path:
    """The run folder of ``RUN/checkpoints/step_N.pt`` (the file's folder for a loose file)."""
    path = Path(checkpoint).resolve()
    return path.parent.parent if path.parent.name == "checkpoints" else path.parent


def default_report_dir(checkpoint: str | Path, kind: str, split: str, limit: int | None = None) -> Path:
    """``RUN/{kind}/{split}-{checkpoint stem}[-first{limit}]``: one folder per checkpoint, split and
    sample count, so no report overwrites another checkpoint's."""
    suffix = f"-first{limit}" if limit is not None else ""
    return run_dir_of(checkpoint) / kind / f"{split}-{Path(checkpoint).stem}{suffix}"


class ReportWriter:
    """Writes the files of one report folder (created on construction); ``paths`` lists them."""

    def __init__(self, out_dir: str | Path):
        self.out = ensure_folder(out_dir, "report folder")
        self.paths: list[Path] = []

    def _path(self, name: str) -> Path:
        path = self.out / name
        self.paths.append(path)
        return path

    def markdown(self, name: str, text: str) -> Path:
        path = self._path(name)
        path.write_text(text if text.endswith("\n") else text + "\n")
        return path

    def json(self, name: str, data: Any) -> Path:
        """``data`` as indented JSON (NaN written as null)."""
        path = self._path(name)
        path.write_text(json.dumps(_nan_to_none(data), indent=1) + "\n")
        return path

    def csv(self, name: str, header: Sequence[str], rows: Iterable[Sequence[Any]], digits: int = 6) -> Path:
        """One row per item; numbers through :func:`fmt` with ``digits`` significant digits."""
        path = self._path(name)
        with open(path, "w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(header)
            writer.writerows([v if isinstance(v, str) else fmt(v, digits) for v in row] for row in rows)
        return path

    def figure(self, name: str, figure, dpi: int = 120) -> Path:
        """Save a matplotlib Figure as PNG and release it."""
        path = self._path(name)
        figure.savefig(path, dpi=dpi)
        figure.clear()
        return path

    def summary(self) -> str:
        return "wrote " + ", ".join(str(p) for p in self.paths)


def _nan_to_none(data: Any) -> Any:
    if isinstance(data, float) and math.isnan(data):
        return None
    if isinstance(data, dict):
        return {k: _nan_to_none(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [_nan_to_none(v) for v in data]
    return data


def model_vs_constant_table(report: dict, metrics) -> str:
    """The per-band table of an eval report holding ``report["model"][band][metric]`` and
    ``report["constant"][band][metric]`` (each ``{"mean", "median"}`` or None)."""
    header = ["band (m)", "n"] + [f"{m} {s} ({who})" for m in metrics for s in ("mean", "median")
                                  for who in ("model", "const")]
    rows = []
    for band, row in report["model"].items():
        cells = [band, row["n"]]
        for metric in metrics:
            for stat in ("mean", "median"):
                for who in ("model", "constant"):
                    value = report[who][band][metric]
                    cells.append(None if value is None else value[stat])
        rows.append(cells)
    return markdown_table(header, rows)
