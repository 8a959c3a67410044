"""The shared training loop of BLADE's networks: one :class:`blade.training.task.Task` at a time.

Run folder ``OUT``: ``config.yaml`` (the resolved config), ``checkpoints/step_*.pt``,
``metrics.csv`` (step, loss, the task's loss parts, ``lr_{group}`` per parameter group,
samples/s) and ``tb/`` (TensorBoard, ``train/{column}``). If ``OUT`` already holds a checkpoint
the run resumes from the newest one: model, optimiser, scheduler, step, RNG states and data
position are restored, so the next step is the one an uninterrupted run would take (same world
size and workers) and the run ends in the checkpoint an uninterrupted run writes, every tensor
bit for bit, RNG states included (same thread count). A run killed at any point (SIGKILL mid
checkpoint write included) loses only the steps since its last checkpoint: checkpoints,
``config.yaml`` and the rewritten ``metrics.csv`` are written atomically, the hidden temporary
of a killed writer is swept at the next start, and ``metrics.csv`` then holds each step's row
once. The dataloader's workers keep their temp folders in the run's scratch folder
(:mod:`bedlamcc.scratch`: removed at the end, or by the next run after a kill). A checkpoint
of another task, or a config that differs in anything but
:data:`blade.training.run_config.RESUMABLE_KEYS`, is refused. Multi-GPU: ``torchrun --nproc-per-node N
-m blade.cli train-...``; DDP starts only when WORLD_SIZE > 1, each rank reads its own shards.
The optimiser is AdamW over the task's parameter groups; the learning rate of every group
follows a linear warm-up then a cosine decay to ``optim.min_lr_ratio`` × its peak.
"""
from __future__ import annotations

import csv
import io
import math
import os
import time
import warnings
from contextlib import nullcontext
from dataclasses import dataclass
from pathlib import Path

import torch
import torch.distributed as dist
import yaml
from torch import nn
from tqdm import tqdm

from bedlamcc.atomic import atomic_write_bytes, sweep_stale
from bedlamcc.config.dataset import ConfigError, config_diff
from bedlamcc.config.presets import SPLITS
from bedlamcc.errors import DatasetError
from bedlamcc.folders import ensure_folder
from bedlamcc.scratch import run_scratch, temp_folder
from blade.data.sources import SampleSource
from blade.data.stream import make_loader
from blade.training.checkpoint import (
    CHECKPOINT_DIR,
    FORMAT_VERSION,
    checkpoint_path,
    latest_checkpoint,
    load_checkpoint,
    prune_checkpoints,
    rng_state,
    save_checkpoint,
    seed_rngs,
    set_rng_state,
)
from blade.training.devices import pick_device
from blade.training.run_config import RESUMABLE_KEYS, LoopOptimConfig, RunConfig
from blade.training.task import Task


@dataclass
class Distributed:
    """This process's place in the job (rank 0 of 1 without torchrun)."""

    rank: int
    world_size: int
    device: torch.device

    @property
    def is_main(self) -> bool:
        return self.rank == 0


def init_distributed(device: str) -> Distributed:
    """Pick the device; start a process group (NCCL on CUDA, else Gloo) when WORLD_SIZE > 1."""
    world_size = int(os.environ.get("WORLD_SIZE", "1"))
    local_rank = int(os.environ.get("LOCAL_RANK", "0"))
    chosen = pick_device(device, local_rank)
    if chosen.type == "cuda":
        torch.cuda.set_device(local_rank)
    if world_size > 1 and not dist.is_initialized():
        dist.init_process_group("nccl" if chosen.type == "cuda" else "gloo")
    rank = dist.get_rank() if world_size > 1 else 0
    return Distributed(rank, world_size, chosen)


def build_optimizer(groups: list[dict], cfg: LoopOptimConfig) -> torch.optim.AdamW:
    """AdamW over a task's parameter groups (``name``, ``params``, ``lr``)."""
    return torch.optim.AdamW(groups, betas=cfg.betas, weight_decay=cfg.weight_decay)


def lr_factor(step: int, total: int, cfg: LoopOptimConfig) -> float:
    """Multiplier of the peak lr for optimiser step ``step`` (0-based): linear warm-up, cosine decay."""
    if step < cfg.warmup_steps:
        return (step + 1) / cfg.warmup_steps
    progress = min(1.0, (step - cfg.warmup_steps) / max(1, total - cfg.warmup_steps))
    return cfg.min_lr_ratio + (1 - cfg.min_lr_ratio) * 0.5 * (1 + math.cos(math.pi * progress))


def metric_fields(task: Task, optimizer: torch.optim.Optimizer) -> list[str]:
    """``metrics.csv`` columns: step, loss, the task's loss parts, lr of each group (by name), samples/s."""
    lrs = sorted(f"lr_{group['name']}" for group in optimizer.param_groups)
    return ["step", "loss", *task.loss_parts, *lrs, "samples_per_s"]


class MetricsLog:
    """``metrics.csv`` and TensorBoard scalars of the main process; on resume, rows after the
    resumed step (written after the last checkpoint) are dropped, and so is a row a killed
    process left torn; the file is rewritten atomically (a kill then loses no row)."""

    def __init__(self, run_dir: Path, start_step: int, fields: list[str]):
        from torch.utils.tensorboard import SummaryWriter

        self.path, self.fields = run_dir / "metrics.csv", fields
        text = io.StringIO()
        writer = self._writer(text)
        writer.writeheader()
        writer.writerows(self._kept_rows(start_step))
        atomic_write_bytes(self.path, text.getvalue().encode())
        self.tensorboard = SummaryWriter(str(run_dir / "tb"), purge_step=start_step + 1)

    def _kept_rows(self, start_step: int) -> list[dict]:
        """The complete rows of steps 1..start_step already in the file, each step once."""
        if start_step == 0 or not self.path.is_file():
            return []
        with open(self.path, newline="") as handle:
            text = handle.read()
        if not text.endswith("\n"):  # a kill mid-row: drop the torn line
            text = text[:text.rfind("\n") + 1]
        rows: dict[int, dict] = {}
        for row in csv.DictReader(io.StringIO(text, newline="")):
            step = row.get("step") or ""
            if step.isdigit() and 0 < int(step) <= start_step and None not in row.values():
                rows[int(step)] = row
        return [rows[step] for step in sorted(rows)]

    def _writer(self, handle) -> csv.DictWriter:
        return csv.DictWriter(handle, self.fields, restval="", extrasaction="ignore")

    def log(self, row: dict) -> None:
        with open(self.path, "a", newline="") as handle:
            self._writer(handle).writerow(row)
        for name, value in row.items():
            if name != "step":
                self.tensorboard.add_scalar(f"train/{name}", value, row["step"])

    def close(self) -> None:
        self.tensorboard.close()


@dataclass
class TrainSummary:
    """What a finished :func:`train` call did (``final_loss`` None when no step was left to take)."""

    task: str
    run_dir: Path
    start_step: int
    steps: int
    seconds: float
    final_loss: float | None
    checkpoint: Path | None

    def text(self) -> str:
        minutes, seconds = divmod(round(self.seconds), 60)
        loss = "-" if self.final_loss is None else f"{self.final_loss:.4g}"
        return (f"trained {self.task}: steps {self.start_step} -> {self.steps} in {minutes}m{seconds:02d}s, "
                f"final loss {loss}\ncheckpoint: {self.checkpoint}\nmetrics: {self.run_dir / 'metrics.csv'}"
                f"; plots: tensorboard --logdir {self.run_dir / 'tb'}")


def _gather_rng(job: Distributed) -> list[dict]:
    """Every rank's RNG state, in rank order."""
    state = rng_state()
    if job.world_size == 1:
        return [state]
    states: list = [None] * job.world_size
    dist.all_gather_object(states, state)
    return states


def _check_resumable(saved: dict, cfg: RunConfig, path: Path) -> None:
    diffs = [d for d in config_diff(saved, cfg.model_dump()) if d.split(":")[0] not in RESUMABLE_KEYS]
    if diffs:
        raise ConfigError(f"cannot resume {path} with a different config (use a new --out):\n  " + "\n  ".join(diffs))


def _restore(path: Path, task: Task, model: nn.Module, cfg: RunConfig, job: Distributed) -> dict:
    """Load a checkpoint of ``task`` into ``model`` (CPU); returns it for the optimiser and co."""
    state = load_checkpoint(path, task.name)
    _check_resumable(state["config"], cfg, path)
    model.load_state_dict(state["model"])
    if state["world_size"] != job.world_size:
        warnings.warn(f"resuming a {state['world_size']}-process run on {job.world_size}: data order differs")
    return state


def _resume_optimisation(state: dict | None, optimizer, scheduler, job: Distributed) -> tuple[int, dict | None]:
    """Restore optimiser and scheduler from ``state``; returns the step to start at and this
    rank's RNG state (for ``set_rng_state`` once everything that draws at start-up has drawn)."""
    if state is None:
        return 0, None
    optimizer.load_state_dict(state["optimizer"])
    scheduler.load_state_dict(state["scheduler"])
    return state["step"], state["rng"][min(job.rank, len(state["rng"]) - 1)]


def _save(run_dir: Path, step: int, task: Task, model: nn.Module, optimizer, scheduler, cfg: RunConfig,
          job: Distributed) -> Path:
    """Checkpoint of ``step`` (written by rank 0, RNG states of all ranks); prunes old ones."""
    rngs = _gather_rng(job)
    path = checkpoint_path(run_dir, step)
    if job.is_main:
        save_checkpoint(path, {"format_version": FORMAT_VERSION, "task": task.name, "step": step,
                               "model": model.state_dict(), "optimizer": optimizer.state_dict(),
                               "scheduler": scheduler.state_dict(), "config": cfg.model_dump(),
                               "rng": rngs, "world_size": job.world_size})
        prune_checkpoints(run_dir, cfg.keep_checkpoints)
    if job.world_size > 1:
        dist.barrier()
    return path


def _mean_over_ranks(values: dict, job: Distributed) -> dict[str, float]:
    """Scalars (floats or 0-d tensors) averaged over the ranks (one all-reduce), as floats."""
    if not values:
        return {}
    stacked = torch.stack([torch.as_tensor(v, dtype=torch.float32, device=job.device).detach().reshape(())
                           for v in values.values()])
    if job.world_size > 1:
        dist.all_reduce(stacked)
        stacked /= job.world_size
    return dict(zip(values, stacked.tolist()))


def _wrap(model: nn.Module, job: Distributed) -> nn.Module:
    """DDP (with synchronised batch norm on CUDA) when there are several processes."""
    if job.world_size == 1:
        return model
    if job.device.type == "cuda":
        model = nn.SyncBatchNorm.convert_sync_batchnorm(model)
        return nn.parallel.DistributedDataParallel(model, device_ids=[job.device.index])
    return nn.parallel.DistributedDataParallel(model)


def _autocast(cfg: RunConfig, job: Distributed):
    """bf16 autocast on CUDA when ``precision: bf16``; nothing otherwise."""
    if cfg.precision == "bf16" and job.device.type == "cuda":
        return torch.autocast("cuda", torch.bfloat16)
    return nullcontext()


def source_splits(source: SampleSource) -> dict[str, int]:
    """Samples per split of ``source`` (for messages)."""
    return {split: source.count(split) for split in SPLITS}


def train(task: Task, cfg: RunConfig, source: SampleSource, out_dir: str | Path) -> TrainSummary:
    """Train (or resume) ``task`` with ``cfg`` on ``source`` into ``out_dir``; prints a summary.

    ``cfg`` comes from ``task.load_config``; ``source`` is a ``blade.data.sources.SampleSource``
    (``ShardSource(DATA)``, or in-memory samples in tests and benchmarks)."""
    started = time.perf_counter()
    if source.count(cfg.data.train_split) == 0:
        raise DatasetError(f"the {cfg.data.train_split!r} split has no samples to train on "
                           f"(data.train_split; the data has {source_splits(source)})")
    run_dir = ensure_folder(out_dir, "--out")
    job = init_distributed(cfg.device)
    if job.is_main:  # what a killed run was writing (a checkpoint, metrics.csv): never a resume point
        for folder in (run_dir, run_dir / CHECKPOINT_DIR):
            sweep_stale(folder)
    resume_from = latest_checkpoint(run_dir)
    seed_rngs(cfg.seed + job.rank)
    model = task.build_model(cfg, load_weights=resume_from is None)
    state = _restore(resume_from, task, model, cfg, job) if resume_from else None
    model.to(job.device)
    optimizer = build_optimizer(task.param_groups(model, cfg.optim), cfg.optim)
    scheduler = torch.optim.lr_scheduler.LambdaLR(optimizer, lambda s: lr_factor(s, cfg.steps, cfg.optim))
    step, saved_rng = _resume_optimisation(state, optimizer, scheduler, job)
    start_step = step
    del state
    if job.is_main:
        atomic_write_bytes(run_dir / "config.yaml", yaml.safe_dump(cfg.model_dump(), sort_keys=False).encode())
    stream = task.make_stream(source, cfg.data.train_split, cfg, train=True, seed=cfg.seed, rank=job.rank,
                              world_size=job.world_size, start_batch=step)
    with run_scratch() as scratch:  # removed when the run ends; after a SIGKILL, by the next run
        with temp_folder(scratch):  # the loader's worker processes start here
            batches = iter(make_loader(stream, cfg.data.num_workers, pin_memory=job.device.type == "cuda"))
        if saved_rng is not None:
            # after the loader's iterator: it draws its workers' base seed from the global torch RNG,
            # which the uninterrupted run did before its first step, not after the checkpoint
            set_rng_state(saved_rng)
        net = _wrap(model, job)
        log = MetricsLog(run_dir, step, metric_fields(task, optimizer)) if job.is_main else None
        autocast = _autocast(cfg, job)
        bar = tqdm(total=cfg.steps, initial=step, desc=f"train {task.name} ({cfg.name})", unit="step",
                   disable=not job.is_main, dynamic_ncols=True)
        path, loss_value, tick, tick_step = resume_from, None, time.perf_counter(), step
        while step < cfg.steps:
            batch = next(batches)
            net.train()
            with autocast:
                loss, parts = task.step(net, batch, job.device)
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            if cfg.optim.grad_clip is not None:
                nn.utils.clip_grad_norm_(model.parameters(), cfg.optim.grad_clip)
            optimizer.step()
            # this step's lr, before the schedule moves
            lrs = {f"lr_{g['name']}": g["lr"] for g in optimizer.param_groups}
            scheduler.step()
            step += 1
            bar.update(1)
            if step % cfg.log_every == 0 or step == cfg.steps:
                # the only host sync of a step: one all-reduce every log_every steps (every rank joins)
                means = _mean_over_ranks({"loss": loss, **parts}, job)
                loss_value = means.pop("loss")
                parts = means
                bar.set_postfix(loss=f"{loss_value:.4f}")
                if log is not None:
                    now = time.perf_counter()
                    rate = (step - tick_step) * cfg.data.batch_size * job.world_size / max(now - tick, 1e-9)
                    log.log({"step": step, "loss": loss_value, **parts, **lrs, "samples_per_s": rate})
                    tick, tick_step = now, step
            if step % cfg.checkpoint_every == 0 or step == cfg.steps:
                path = _save(run_dir, step, task, model, optimizer, scheduler, cfg, job)
        del batches  # its workers end before their temp folder goes
        bar.close()
        if log is not None:
            log.close()
    summary = TrainSummary(task.name, run_dir, start_step, step, time.perf_counter() - started, loss_value, path)
    if job.is_main:
        print(summary.text(), flush=True)
    return summary
