"""Write ``blade/models/default/PROVENANCE.md`` from the ``NAME.pt.json`` records that
``blade export`` left beside the shipped default models.

    .venv/bin/python tools/write_provenance.py [--folder blade/models/default]
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from blade.export import training_datasets  # noqa: E402
from blade.report import markdown_table  # noqa: E402

METRICS = {"tz": ("E_Tz", "E_1/Tz"), "pose": ("MPJPE", "PA-MPJPE", "PVE"), "tzjoints": ("E_1/Tz", "E_Tz"),
           "lifter": ("MPJPE", "PA-MPJPE", "PVE"), "keypoints": ("PCK@10", "found_person", "error_box")}
MODELS = ("tz.pt", "pose.pt", "lifter.pt", "tzjoints.pt", "keypoints.pt")
"""The shipped files, in the page's order (those present)."""
UNITS = {"E_Tz": "m", "E_1/Tz": "1/m", "MPJPE": "mm", "PA-MPJPE": "mm", "PVE": "mm", "PCK@10": "%",
         "found_person": "%", "error_box": "% of the box"}

HEADER = """# The shipped default models

`blade predict`, `blade.Predictor()` and `make demo`'s evaluation use these when no `--tz` /
`--pose` / `--lifter` / `--tz-joints` / `--keypoints` is given. On a photo, `blade predict` takes
the 2D joints from MediaPipe (else `keypoints.pt`), Tz from their layout (`tzjoints.pt`), the
body from them (`lifter.pt`) and the camera from perspective-n-point; `tz.pt` and `pose.pt` are
the image networks, used where no 2D joints are found. **They are demonstrations**: small
networks trained from scratch on two CPU cores on this project's own synthetic 128 px renders
or drawn bodies (the CPU presets), not the paper's accuracy, which needs a pretrained backbone,
the paper's 2 million images and GPUs. Replace them with your own checkpoints; reproduce them
with the commands below.
This page is written by `tools/write_provenance.py` from the `*.pt.json` records that
`blade export` wrote beside each file.
"""


def stat(value, which: str):
    """``value[which]`` of a {mean, median} entry; a plain number is its own mean (no median)."""
    if isinstance(value, dict):
        return value[which]
    return value if which == "mean" else None


def training_data_line(record: dict, datasets: list[dict]) -> str:
    """What the model trained on: rendered datasets, drawn bodies, or drawn bodies beside the
    heatmap network's joints on renders (``data.detected``: a drawn-body task with datasets)."""
    drawn = "bodies and cameras drawn from the generator config's samplers"
    if not datasets:
        return f"- training data: {drawn} (no renders)"
    rendered = "; ".join(f"`{data.get('name')}`, seed {data.get('seed')}, {data.get('num_samples')} samples (splits "
                         f"{data.get('splits')}), rendered by bedlamcc {data.get('code_version')}" for data in datasets)
    if record["task"] in ("lifter", "tzjoints"):
        return f"- training data: {drawn}, and the heatmap network's 2D joints on the train renders of {rendered}"
    return f"- training data: {rendered}"


def section(record: dict, name: str) -> str:
    datasets = training_datasets(record)
    lines = [f"## `{name}` ({record['task']}, step {record['step']}, {record['precision']}, "
             f"{record['file_bytes'] / 1e6:.2f} MB)\n",
             f"- trained with: `{record.get('command', '?')}`",
             training_data_line(record, datasets),
             f"- exported from `{record['source_checkpoint']}` (sha256 `{record['source_sha256'][:16]}…`) "
             f"by code version `{record['code_version']}`"]
    reference = record.get("reference")
    if reference:
        lines.append(f"- reference predictions: the first {len(reference['samples'])} samples of "
                     f"`{reference['data']['name']}` (seed {reference['data']['seed']}), checked against "
                     f"fresh renders by `tests/test_default_models.py`")
    lines.append("")
    for title, report in record.get("reports", {}).items():
        metrics = METRICS[record["task"]]
        tables = report["rows"] if "rows" in report else {"model": report["model"],
                                                           "constant baseline": report["constant"]}
        rows = [[who] + [stat(table["all"][m], "mean") for m in metrics] + [stat(table["all"][m], "median")
                                                                           for m in metrics]
                for who, table in tables.items()]
        header = ["", *(f"{m} mean ({UNITS[m]})" for m in metrics), *(f"{m} median" for m in metrics)]
        lines += [f"Split `{report.get('split')}` ({report.get('num_samples', '?')} samples), `{title}`"
                  + (f", Tz given: `{report['tz_source']}`" if "tz_source" in report else "")
                  + (f", 2D joints: `{report['joints']}`" if "joints" in report else "") + ":\n",
                  markdown_table(header, rows)]
    return "\n".join(lines)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--folder", type=Path, default=Path("blade/models/default"))
    args = parser.parse_args(argv)
    parts = [HEADER]
    for name in (m for m in MODELS if (args.folder / f"{m}.json").is_file()):
        record = json.loads((args.folder / f"{name}.json").read_text())
        parts.append(section(record, name))
    (args.folder / "PROVENANCE.md").write_text("\n".join(parts))
    print(f"wrote {args.folder / 'PROVENANCE.md'}")


if __name__ == "__main__":
    main()
