"""``blade evaluate``: image -> F^Tz -> F^pose(image or 2D joints, Tz) -> camera -> scored, on a split.

Samples are taken in key order, in chunks: the networks run on a chunk in the main process,
then every row of :func:`blade.evaluation.rows.table_rows` is solved and scored per sample,
on ``workers`` processes. Each finished sample appends one line to ``REPORT/results.jsonl``
(its key and every row), so an interrupted evaluation continues where it stopped when run
again with the same arguments (``REPORT/evaluation.json`` records them; other arguments are
refused). The report is written once every sample is scored.
"""
from __future__ import annotations

import itertools
import json
import multiprocessing
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from bedlamcc.atomic import atomic_write_json
from bedlamcc.bodies import make_body_model
from bedlamcc.config.dataset import DatasetConfig
from bedlamcc.errors import ConfigError, DatasetError
from bedlamcc.shards import load_manifest, load_topology
from blade.data.sources import ShardSource
from blade.evaluation.cases import make_cases, split_records
from blade.evaluation.networks import Networks
from blade.evaluation.report import write_report
from blade.evaluation.rows import score_case, table_rows

RESULTS_FILE = "results.jsonl"
RUN_FILE = "evaluation.json"


@dataclass
class EvaluationRun:
    """What one evaluation scores: the data, split, sources and rows (stored in ``RUN_FILE``)."""

    data: str
    split: str
    tz: str
    pose: str
    base_pose: str | None
    limit: int | None
    mask: str = "gt"
    joints: str = "gt"

    def record(self, rows) -> dict:
        record = {"data": str(Path(self.data).resolve()), "split": self.split, "tz": self.tz,
                  "pose": self.pose, "base_pose": self.base_pose, "limit": self.limit,
                  "mask": self.mask, "rows": [r.as_dict() for r in rows]}
        if self.joints != "gt":  # runs of image networks keep the record they always had
            record["joints"] = self.joints
        return record


def open_results(out: Path, record: dict) -> set[str]:
    """Create the report folder or check it belongs to the same run; keys already scored."""
    out.mkdir(parents=True, exist_ok=True)
    run_path = out / RUN_FILE
    if run_path.is_file():
        try:
            stored = json.loads(run_path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError):
            stored = None
        if stored != record:
            raise ConfigError(f"{out} holds an evaluation with other arguments ({run_path}); "
                              f"use another --out")
    else:
        atomic_write_json(run_path, record)
    done = set()
    path = out / RESULTS_FILE
    if path.is_file():
        lines = path.read_text().splitlines()
        for line in lines:
            try:
                done.add(json.loads(line)["key"])
            except (json.JSONDecodeError, KeyError, TypeError):
                break  # a line cut by a kill: that sample is redone
        kept = [line for line in lines if _key_of(line) in done]
        path.write_text("".join(f"{line}\n" for line in kept))
    return done


def _key_of(line: str):
    try:
        return json.loads(line)["key"]
    except (json.JSONDecodeError, KeyError, TypeError):
        return None


def read_results(out: Path) -> list[dict]:
    """Every scored row of the run, in the order written."""
    path = out / RESULTS_FILE
    if not path.is_file():
        return []
    return [row for line in path.read_text().splitlines() for row in json.loads(line)["rows"]]


def evaluate(data_dir: str | Path, out: str | Path, *, split: str = "test", tz: str, pose: str,
             base_pose: str | None = None, limit: int | None = None, workers: int = 1,
             chunk: int = 16, device: str = "cpu", mask: str = "gt", joints: str = "gt",
             show_progress: bool = True) -> Path:
    """Score every row on ``split`` of ``data_dir`` into ``out`` and write the report there;
    returns ``out``. Resumes a partial run of the same arguments."""
    out, source = Path(out), ShardSource(data_dir)
    manifest = load_manifest(Path(data_dir))
    total = min(limit, manifest["splits"].get(split, 0)) if limit else manifest["splits"].get(split, 0)
    if total == 0:
        raise DatasetError(f"{data_dir} has no {split!r} samples (splits: {manifest['splits']})")
    topology = load_topology(Path(data_dir))
    body_model = make_body_model(DatasetConfig.model_validate(manifest["config"]).body)
    networks = Networks(tz, pose, base_pose, body_model, device, mask, joints)
    rows = table_rows(has_base=base_pose is not None, has_joints=networks.has_lifter)
    run = EvaluationRun(str(data_dir), split, tz, pose, base_pose, limit, mask, joints)
    done = open_results(out, run.record(rows))
    pending = (r for r in split_records(source, split, limit) if r["__key__"] not in done)
    bar = tqdm(total=total, initial=len(done), desc=f"evaluate {split}", unit="image",
               disable=not show_progress, dynamic_ncols=True)
    with _pool(workers) as pool, open(out / RESULTS_FILE, "a") as results:
        for records in _chunks(pending, chunk):
            cases = make_cases([source.decode(r) for r in records], networks, rows)
            jobs = [(case, rows, topology["faces"], topology["vertex_part"]) for case in cases]
            for case, scored in zip(cases, pool.imap(score_case, jobs) if pool else map(score_case, jobs)):
                results.write(json.dumps({"key": case.key, "rows": scored}) + "\n")
                results.flush()
                bar.update(1)
    bar.close()
    write_report(out, read_results(out), run.record(rows), networks, source, split, topology)
    return out


def _chunks(iterable, size: int):
    iterator = iter(iterable)
    while batch := list(itertools.islice(iterator, size)):
        yield batch


class _NoPool:
    def __enter__(self):
        return None

    def __exit__(self, *exc):
        return False


def _pool(workers: int):
    """A spawned process pool for the per-sample solver, or none for ``workers <= 1``."""
    if workers <= 1:
        return _NoPool()
    return multiprocessing.get_context("spawn").Pool(workers)
