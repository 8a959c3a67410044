"""The lifter tables of docs/results/lifter.md from ``blade eval-lifter`` reports, one seed per report.

    .venv/bin/python tools/lifter_study_table.py runs/eval/lifter-gt-s0 runs/eval/lifter-gt-s1

Prints, for PA-MPJPE and MPJPE, one Markdown row per report row (base, control with F^Tz / GT /
shuffled Tz, mean body): the mean over the given reports (seeds) of the split's mean error, per
depth band, and the seeds' values overall ("s0 / s1").
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

BANDS = ("all", "0.1-0.3", "0.3-0.6", "0.6-1.2", "1.2-3", "3-10")


def table(reports: list[dict], metric: str) -> str:
    rows = list(reports[0]["rows"])
    lines = [f"| {metric} (mm) | seeds | " + " | ".join(BANDS) + " |", "|---" * (len(BANDS) + 2) + "|"]
    for row in rows:
        per_seed = [r["rows"][row] for r in reports]
        means = []
        for band in BANDS:
            values = [t[band][metric]["mean"] for t in per_seed if t[band][metric] is not None]
            means.append(f"{sum(values) / len(values):.1f}" if values else "–")
        seeds = " / ".join(f"{t['all'][metric]['mean']:.1f}" for t in per_seed)
        lines.append(f"| {row} | {seeds} | " + " | ".join(means) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("reports", nargs="+", help="eval-lifter report folders (one per seed)")
    args = parser.parse_args()
    reports = [json.loads((Path(d) / "lifter_eval.json").read_text()) for d in args.reports]
    head = reports[0]
    print(f"{head['split']} split, {head['num_samples']} samples, 2D joints: {head['joints']}\n")
    for metric in ("PA-MPJPE", "MPJPE"):
        print(table(reports, metric) + "\n")


if __name__ == "__main__":
    main()
