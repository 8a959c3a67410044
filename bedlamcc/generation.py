"""``bedlamcc generate``: from a config to verified shards, resumable (no Blender import here).

Kubric-style: the sample indices are cut into fixed shards; each render process owns whole
shards and seeds every draw from (dataset seed, sample index), so the output is the same for
any number of workers. A re-run keeps complete shards (tar + matching record) and redoes the
rest. Aggregation into ``manifest.json`` is its own step, done here when the whole range is
complete and by ``bedlamcc merge`` for sliced runs.
"""
from __future__ import annotations

import errno
import io
import re
import shutil
import sys
import time
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from tqdm import tqdm

from bedlamcc import __version__
from bedlamcc.atomic import sweep_stale, write_if_changed
from bedlamcc.bodies import make_body_model
from bedlamcc.config.dataset import ConfigError, DatasetConfig, config_diff, config_record, config_sha256, read_yaml
from bedlamcc.errors import BedlamError, Interrupted, OutputError
from bedlamcc.estimate import bytes_text, first_shard_announcer
from bedlamcc.executors import run_local, run_ray
from bedlamcc.folders import check_folder, ensure_folder
from bedlamcc.manifest import load_manifest
from bedlamcc.shards import (
    SHARD_COMPLETE,
    SHARD_OTHER_CONFIG,
    ShardPlan,
    atomic_write_bytes,
    complete_record,
    plan_shards,
    shard_state,
    write_manifest,
)
from bedlamcc.topology import save_topology
from bedlamcc.writers import registered_writer

CONFIG_FILE = "dataset.yaml"


@dataclass
class GenerateSummary:
    """What a generate run did; ``manifest`` is None for a partial slice."""

    out_dir: Path
    shards_total: int
    shards_rendered: int
    samples_rendered: int
    wall_s: float
    render_s: float
    worker_s: float = 0.0
    splits: dict = field(default_factory=dict)
    manifest: Path | None = None
    notes: list[str] = field(default_factory=list)
    sliced: bool = False  # a --slice / --shard-range run
    complete_shards: int = 0  # of the whole plan, after the run

    def text(self) -> str:
        rate = self.samples_rendered / self.wall_s if self.wall_s > 0 else 0.0
        lines = [*self.notes, f"rendered {self.samples_rendered} samples in {self.shards_rendered} shard(s) "
                 f"({self.shards_total - self.shards_rendered} already complete) in "
                 f"{self.wall_s:.1f} s ({rate:.2f} samples/s; Cycles {self.render_s:.1f} s)"]
        if self.splits:
            lines.append("samples per split: " + ", ".join(f"{k} {v}" for k, v in self.splits.items()))
        if self.manifest:
            lines.append(f"manifest: {self.manifest}")
        elif self.sliced:
            lines.append("slice done; run `bedlamcc merge` once every slice is complete")
        else:
            lines.append(f"{self.complete_shards} of {self.shards_total} shard(s) complete; run the "
                         f"same command again to finish")
        return "\n".join(lines)


def prepare_output(cfg: DatasetConfig, out_dir: Path) -> str | None:
    """Create ``out_dir`` or check that it was made from the same config (else ConfigError).

    Growing is allowed: a folder made from the same config with a smaller ``num_samples``
    takes the larger one (samples are seeded by index, so the existing ones stay identical;
    ``generate`` redoes the old plan's last shard if its sample count changes). Shrinking is
    refused. A folder whose stored config differs but that holds no complete shard (a run that
    failed before its first shard, e.g. on a wrong model path) is re-targeted to ``cfg``. The
    returned note (or None) says what happened to the stored config."""
    ensure_folder(out_dir, "--out")
    ensure_folder(out_dir / "shards", "--out")
    path = out_dir / CONFIG_FILE
    wanted = config_record(cfg)
    note = None
    if path.is_file():
        stored = read_stored_config(path)
        differences = config_diff(stored, wanted)
        if not differences:
            return None
        if growth_of(stored, wanted) is not None:
            note = growth_note(stored, cfg)
            (out_dir / "manifest.json").unlink(missing_ok=True)  # rewritten once complete
        elif any_complete_shard(out_dir):
            raise ConfigError(refusal(out_dir, stored, wanted, differences))
        else:
            note = (f"{out_dir} held no complete shard, so its {CONFIG_FILE} was replaced by this "
                    f"config ({len(differences)} key(s) differed)")
    atomic_write_bytes(path, yaml.safe_dump(wanted, sort_keys=True).encode())
    return note


def growth_of(stored: dict, wanted: dict) -> tuple[int, int] | None:
    """(old, new) ``num_samples`` when ``wanted`` is ``stored`` grown, else None."""
    old, new = stored.get("num_samples"), wanted.get("num_samples")
    same_otherwise = config_diff({**stored, "num_samples": new}, wanted) == []
    if same_otherwise and isinstance(old, int) and isinstance(new, int) and new > old:
        return old, new
    return None


def growth_note(stored: dict, cfg: DatasetConfig) -> str:
    """The summary line of a grown dataset: which old shard is kept and which is redone."""
    old_plans = plan_shards(stored["num_samples"], cfg.shard_size)
    new_plans = plan_shards(cfg.num_samples, cfg.shard_size)
    redone = [p.name for p, q in zip(old_plans, new_plans) if p.count != q.count]
    kept = len(old_plans) - len(redone)
    return (f"grew the dataset from {stored['num_samples']} to {cfg.num_samples} samples: "
            f"{kept} complete shard(s) of the old plan kept"
            + (f", {redone[0]} (the old plan's last, partial shard) redone" if redone else "")
            + f", {len(new_plans) - len(old_plans)} new shard(s)")


def refusal(out_dir: Path, stored: dict, wanted: dict, differences: list[str]) -> str:
    """Why a folder of another config cannot be resumed (growing is the one change allowed)."""
    old, new = stored.get("num_samples"), wanted.get("num_samples")
    hint = ("\nShrinking is not supported (num_samples may only grow); use a new --out folder "
            "or read only the first samples." if isinstance(old, int) and isinstance(new, int)
            and new < old and len(differences) == 1 else "\nUse a new --out folder.")
    return (f"{out_dir} was generated from a different config; refusing to resume. "
            f"Differences (stored -> requested):\n  " + "\n  ".join(differences) + hint)


def read_stored_config(path: Path) -> dict:
    """The config stored in a dataset folder; ConfigError naming the file when unreadable."""
    try:
        return read_yaml(path)
    except ConfigError as error:
        raise ConfigError(f"{error}; this is the config stored with the dataset: delete it if no "
                          f"shard in {path.parent} is complete") from None


def plan_record(out_dir: Path, plan: ShardPlan, config_hash: str | None = None) -> dict | None:
    """The completion record of ``plan``'s shard if it is complete (for ``config_hash``, unless
    None) **and** holds exactly the plan's samples (a grown dataset's old last shard is
    complete but short: redone)."""
    record = complete_record(out_dir / "shards" / f"{plan.name}.tar", config_hash)
    return record if holds_plan(record, plan) else None


def any_complete_shard(out_dir: Path) -> bool:
    """Whether ``out_dir/shards`` holds a shard with a matching completion record."""
    return any(complete_record(tar) is not None for tar in (out_dir / "shards").glob("*.tar"))


def write_topology(body_model, out_dir: Path) -> None:
    """Store the dataset's topology (faces, vertex parts, joint names) of ``body_model``."""
    buffer = io.BytesIO()
    save_topology(buffer, body_model)
    write_if_changed(out_dir / "topology.npz", buffer.getvalue())


def select_shards(plans: list[ShardPlan], shard_range: tuple[int, int] | None) -> list[ShardPlan]:
    """Shards [start, stop) of the plan (all when None)."""
    if shard_range is None:
        return plans
    start, stop = shard_range
    if not (0 <= start < stop <= len(plans)):
        raise ConfigError(f"--shard-range {start}:{stop} is outside 0:{len(plans)} "
                          f"(this config has {len(plans)} shards)")
    return plans[start:stop]


def remove_stale_temporaries(out_dir: Path) -> None:
    """Temporary files that killed runs (processes of this machine that no longer exist) left
    in the dataset folder: partial shards and interrupted atomic writes."""
    for folder in (out_dir, out_dir / "shards"):
        sweep_stale(folder)


def generate(cfg: DatasetConfig, out_dir: Path, workers: int = 1,
             shard_range: tuple[int, int] | None = None, show_progress: bool = True,
             executor: str = "local", address: str | None = None, say=None) -> GenerateSummary:
    """Render every missing shard of ``cfg`` (or of a slice) into ``out_dir``, on ``workers``
    local processes or, with ``executor="ray"``, on the Ray cluster at ``address``. A run of
    more than ``estimate.LARGE_RUN`` samples passes a time and disk estimate, from its first
    shard, to ``say`` (default: a line on stderr).

    Ctrl-C raises ``Interrupted`` saying how many shards are complete (they are kept) and how to
    resume. A failed write (a full disk, a read-only folder) raises ``OutputError``: one line
    with the folder, the shards kept and, for a full disk, the space the rest needs. A run whose
    shards another live run is writing raises ``WriterLockError`` (:mod:`bedlamcc.writers`)."""
    out_dir = Path(out_dir)
    try:
        return _generate(cfg, out_dir, workers, shard_range, show_progress, executor, address, say)
    except KeyboardInterrupt:
        raise Interrupted(interrupted_message(cfg, out_dir)) from None
    except OSError as error:
        if isinstance(error, BedlamError) or errno_of(error) not in WRITE_ERRNOS:
            raise
        raise OutputError(write_failure(cfg, out_dir, error)) from None


def interrupted_message(cfg: DatasetConfig, out_dir: Path) -> str:
    """What an interrupted run kept, and how to go on."""
    plans = plan_shards(cfg.num_samples, cfg.shard_size)
    done = collect_records(out_dir, plans, config_sha256(cfg)) if (out_dir / "shards").is_dir() else []
    return (f"interrupted: {len(done)} of {len(plans)} shard(s) complete "
            f"({sum(r['count'] for r in done)} samples), kept in {out_dir / 'shards'}; "
            f"run the same command again to resume")


def _generate(cfg: DatasetConfig, out_dir: Path, workers: int, shard_range: tuple[int, int] | None,
              show_progress: bool, executor: str, address: str | None, say) -> GenerateSummary:
    start = time.perf_counter()
    check_folder(out_dir, "--out")  # before the body model, which may take a minute to build
    body_model = make_body_model(cfg.body)  # a bad model file fails here, before any write
    plans = plan_shards(cfg.num_samples, cfg.shard_size)
    chosen = select_shards(plans, shard_range)
    config_hash = config_sha256(cfg)
    ensure_folder(out_dir, "--out")
    with ExitStack() as writing:
        try:
            writing.enter_context(registered_writer(out_dir, (chosen[0].shard_index, chosen[-1].shard_index + 1),
                                                    config_hash))
        except OSError as error:
            if error.errno not in READ_ONLY_ERRNOS:
                raise
            return complete_without_writing(cfg, out_dir, plans, config_hash, error, start)
        return _render_missing(cfg, out_dir, body_model, plans, chosen, config_hash, workers,
                               shard_range is not None, show_progress, executor, address, say, start)


def _render_missing(cfg: DatasetConfig, out_dir: Path, body_model, plans: list[ShardPlan],
                    chosen: list[ShardPlan], config_hash: str, workers: int, sliced: bool,
                    show_progress: bool, executor: str, address: str | None, say,
                    start: float) -> GenerateSummary:
    """The body of a run that holds its writer entry."""
    note = prepare_output(cfg, out_dir)
    remove_stale_temporaries(out_dir)
    write_topology(body_model, out_dir)
    pending, redo_note = pending_shards(out_dir, chosen, config_hash)
    workers = max(1, min(workers, len(pending)))  # a process costs seconds of imports and a body model
    announce = first_shard_announcer(sum(p.count for p in pending), out_dir, workers,
                                     say or _to_stderr)
    try:
        if not pending:
            new_records = []
        elif executor == "ray":
            new_records = run_ray(cfg, out_dir, pending, address, show_progress, announce)
        else:
            new_records = run_local(cfg, out_dir, pending, workers, show_progress, announce)
    finally:
        remove_stale_temporaries(out_dir)  # partial shards of workers stopped by an error or Ctrl-C
    summary = GenerateSummary(out_dir, len(chosen), len(pending), sum(p.count for p in pending),
                              time.perf_counter() - start,
                              sum(r["timing"]["render_s"] for r in new_records),
                              sum(r["timing"]["wall_s"] for r in new_records),
                              notes=[*body_model.notes, *(n for n in (note, redo_note) if n)], sliced=sliced)
    records = collect_records(out_dir, plans, config_hash)
    summary.complete_shards = len(records)
    if len(records) == len(plans):
        manifest = write_manifest(out_dir, config_record(cfg), records, __version__, config_hash)
        summary.splits, summary.manifest = manifest["splits"], out_dir / "manifest.json"
    return summary


READ_ONLY_ERRNOS = (errno.EROFS, errno.EACCES, errno.EPERM)
FULL_ERRNOS = (errno.ENOSPC, errno.EDQUOT)
WRITE_ERRNOS = (*READ_ONLY_ERRNOS, *FULL_ERRNOS, errno.EIO)
"""The errors of a folder that cannot take the run's files (one line); others keep their traceback."""


def errno_of(error: OSError) -> int | None:
    """The errno of ``error``, or of the OSError a Ray task error wraps."""
    return getattr(error, "errno", None) or getattr(getattr(error, "cause", None), "errno", None)


def complete_without_writing(cfg: DatasetConfig, out_dir: Path, plans: list[ShardPlan], config_hash: str,
                             error: OSError, start: float) -> GenerateSummary:
    """A folder that cannot be written: the summary of a complete dataset of ``cfg`` (nothing
    written), else OutputError saying what it holds."""
    stored = read_stored_config(out_dir / CONFIG_FILE) if (out_dir / CONFIG_FILE).is_file() else None
    same = stored is not None and not config_diff(stored, config_record(cfg))
    records = collect_records(out_dir, plans, config_hash) if same else []
    if same and len(records) == len(plans) and (out_dir / "manifest.json").is_file():
        summary = GenerateSummary(out_dir, len(plans), 0, 0, time.perf_counter() - start, 0.0,
                                  notes=[f"{out_dir} is read-only ({error.strerror}) and complete: "
                                         f"nothing to render, nothing written"])
        summary.complete_shards, summary.manifest = len(plans), out_dir / "manifest.json"
        summary.splits = load_manifest(out_dir).get("splits", {})
        return summary
    if stored is None:
        held = "no dataset"
    elif same:
        held = f"{len(records)} of the {len(plans)} shard(s) of this config"
    elif growth_of(stored, config_record(cfg)):
        held = f"{stored['num_samples']} of the {cfg.num_samples} samples asked for"
    else:
        held = "a dataset of another config"
    raise OutputError(f"{out_dir} cannot be written ({error.strerror}) and holds {held}; make it "
                      f"writable or use another --out")


def write_failure(cfg: DatasetConfig, out_dir: Path, error: OSError) -> str:
    """The one line of a failed write: a full disk names the space the rest needs."""
    number = errno_of(error)
    reason = getattr(error, "strerror", None) or getattr(getattr(error, "cause", None), "strerror", None) or str(error)
    plans = plan_shards(cfg.num_samples, cfg.shard_size)
    records = collect_records(out_dir, plans, config_sha256(cfg)) if (out_dir / "shards").is_dir() else []
    kept = f"{len(records)} of {len(plans)} shard(s) complete and kept in {out_dir / 'shards'}"
    if number not in FULL_ERRNOS:
        return f"cannot write into {out_dir} ({reason}); {kept}; fix that and run the same command again to resume"
    left = cfg.num_samples - sum(r["count"] for r in records)
    if records:
        per_sample = sum((out_dir / r["path"]).stat().st_size for r in records) / sum(r["count"] for r in records)
        need = f"about {bytes_text(left * per_sample)} more ({bytes_text(per_sample)} a sample so far)"
    else:
        need = "the space `bedlamcc generate --dry-run` estimates"
    free = bytes_text(shutil.disk_usage(out_dir).free) if out_dir.is_dir() else "?"
    return (f"the disk of {out_dir} is full ({reason}; {free} free); {kept}; the {left} samples left need "
            f"{need}: free space and run the same command again to resume")


def _to_stderr(line: str) -> None:
    tqdm.write(line, file=sys.stderr)


def pending_shards(out_dir: Path, plans: list[ShardPlan], config_hash: str) -> tuple[list[ShardPlan], str | None]:
    """The shards of ``plans`` not complete for the config ``config_hash`` (or complete but
    holding another sample range: a grown dataset's old last shard), and a note naming those
    redone because they were made from another (or an unrecorded) config or draws version."""
    states = [shard_state(out_dir / "shards" / f"{p.name}.tar", config_hash) for p in plans]
    pending = [p for p, (state, record) in zip(plans, states)
               if state != SHARD_COMPLETE or not holds_plan(record, p)]
    foreign = [p.name for p, (state, _) in zip(plans, states) if state == SHARD_OTHER_CONFIG]
    if not foreign:
        return pending, None
    return pending, (f"{len(foreign)} shard(s) were made from another config (or by a generator "
                     f"that drew other samples, or before configs were recorded) and are redone: "
                     f"{', '.join(foreign[:5])}"
                     f"{' ...' if len(foreign) > 5 else ''}")


def holds_plan(record: dict | None, plan: ShardPlan) -> bool:
    """Whether a completion record holds exactly ``plan``'s samples."""
    return record is not None and record.get("first_index") == plan.first and record.get("count") == plan.count


def collect_records(out_dir: Path, plans: list[ShardPlan], config_hash: str) -> list[dict]:
    """Completion records of every shard of the plan complete for the config ``config_hash``
    and holding exactly the plan's samples."""
    records = [plan_record(out_dir, p, config_hash) for p in plans]
    return [r for r in records if r is not None]


def parse_shard_range(text: str | None) -> tuple[int, int] | None:
    """``START:STOP`` (shard indices, stop exclusive) or None."""
    if text is None:
        return None
    try:
        start, stop = (int(v) for v in text.split(":"))
    except ValueError:
        raise ConfigError(f"--shard-range {text!r} must be START:STOP, e.g. 0:10") from None
    return start, stop


def parse_slice(text: str) -> tuple[int, int]:
    """``INDEX/COUNT`` (e.g. a SLURM array task id over the task count) as two integers."""
    match = re.fullmatch(r"\s*([0-9]+)\s*/\s*([0-9]+)\s*", text)
    if match is None:
        raise ConfigError(f"--slice {text!r} must be INDEX/COUNT, e.g. 3/100")
    return int(match.group(1)), int(match.group(2))


def slice_of(index: int, count: int, num_shards: int) -> tuple[int, int]:
    """Shard range of slice ``index`` of ``count`` near-equal slices (e.g. a SLURM array task)."""
    if count < 1:
        raise ConfigError(f"--slice {index}/{count}: COUNT must be at least 1")
    if not (0 <= index < count):
        raise ConfigError(f"--slice {index}/{count}: INDEX must be in 0..{count - 1}")
    bounds = np.linspace(0, num_shards, count + 1).round().astype(int)
    return int(bounds[index]), int(bounds[index + 1])
