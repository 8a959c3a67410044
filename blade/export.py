"""Small model files from training checkpoints: weights only, stored compactly, with provenance.

``blade export`` keeps what inference needs from a training checkpoint (``format_version``,
``task``, ``step``, ``config``, the model's weights at a precision of :mod:`blade.training.weights`) and
drops the optimiser, scheduler and RNG state (two thirds of an F^Tz checkpoint). ``provenance`` (plain JSON
values: source checkpoint, code version, training data and command, evaluation reports, and
reference predictions of :mod:`blade.evaluation.reference`) is written to ``FILE.json`` beside it; the
file itself keeps the part known before the reference predictions.
"""
from __future__ import annotations

import json
import subprocess
from pathlib import Path

from bedlamcc.atomic import atomic_write_json
from bedlamcc.cli_base import package_version
from bedlamcc.errors import CheckpointError
from bedlamcc.shards import file_sha256, load_manifest
from blade.data.sources import dataset_folders
from blade.evaluation.reference import reference_predictions
from blade.training.checkpoint import load_checkpoint, save_checkpoint
from blade.training.weights import SCALES_KEY, Precision, compact_weights

KEPT_KEYS = ("format_version", "task", "step", "config")
"""What an exported file keeps of a training checkpoint, besides the model's weights."""

def code_version() -> str:
    """``git describe`` of the source tree when it is a git checkout, else the package version."""
    root = Path(__file__).resolve().parents[1]
    try:
        described = subprocess.run(["git", "-C", str(root), "describe", "--always", "--dirty"],
                                   capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        described = None
    if described is not None and described.returncode == 0 and described.stdout.strip():
        return f"{package_version()} (git {described.stdout.strip()})"
    return package_version()


def export_model(checkpoint: str | Path, out: str | Path, precision: Precision = "fp16",
                 provenance: dict | None = None) -> dict:
    """Write the model of ``checkpoint`` to ``out`` at ``precision`` with ``provenance``;
    returns the provenance as written (also in ``out`` + ``.json``)."""
    checkpoint, out = Path(checkpoint), Path(out)
    state = load_checkpoint(checkpoint)
    stored, scales = compact_weights(state["model"], precision)
    record = {"task": state["task"], "step": int(state["step"]), "precision": precision,
              "source_checkpoint": checkpoint.name, "source_sha256": file_sha256(checkpoint),
              "code_version": code_version(), **(provenance or {})}
    exported = {key: state[key] for key in KEPT_KEYS} | {"model": stored, "provenance": record}
    if scales:
        exported[SCALES_KEY] = scales
    save_checkpoint(out, exported)
    record["file_bytes"] = out.stat().st_size
    atomic_write_json(out.with_name(out.name + ".json"), record)
    return record


def read_provenance(path: str | Path) -> dict:
    """The provenance stored beside an exported model (``FILE.json``)."""
    sidecar = Path(str(path) + ".json")
    if not sidecar.is_file():
        raise CheckpointError(f"{path}: no provenance file {sidecar.name} beside it")
    return json.loads(sidecar.read_text())


def training_provenance(data_dir: str | Path | list[str | Path] | None, reports: list[str | Path],
                        command: str | None) -> dict:
    """What to record beside a model: its training data (name, seed, size, code version of
    the renders, from ``manifest.json``; a list of those for several folders), the evaluation
    reports (JSON files) and the command."""
    record: dict = {}
    if command:
        record["command"] = command
    datasets = [{key: load_manifest(folder).get(key) for key in
                 ("name", "seed", "num_samples", "splits", "code_version")} for folder in dataset_folders(data_dir)]
    if datasets:
        record["training_data"] = datasets[0] if len(datasets) == 1 else datasets
    for report in reports:
        path = Path(report)
        try:
            record.setdefault("reports", {})[path.parent.name + "/" + path.name] = json.loads(path.read_text())
        except (OSError, json.JSONDecodeError) as error:
            raise CheckpointError(f"--report {path}: not a readable JSON report ({error})") from None
    return record


def training_datasets(record: dict) -> list[dict]:
    """The rendered datasets a model's provenance names (one or several; none for drawn bodies)."""
    data = record.get("training_data") or []
    return [data] if isinstance(data, dict) else list(data)


def add_reference(model: str | Path, data_dir: str | Path, count: int) -> dict:
    """Record ``model``'s predictions on the first ``count`` samples of ``data_dir`` in its
    provenance file (:mod:`blade.evaluation.reference`); returns the updated provenance."""
    record = read_provenance(model)
    manifest = load_manifest(Path(data_dir))
    record["reference"] = {"data": {key: manifest.get(key) for key in ("name", "seed")},
                           "samples": reference_predictions(model, record["task"], data_dir, count)}
    atomic_write_json(Path(str(model) + ".json"), record)
    return record
