"""Training of F^Tz: loss mean(|Tz - Tz_gt| / Tz_gt) with AdamW, resumable, single or multi-GPU.

Run folder ``OUT``: ``config.yaml`` (the resolved config), ``checkpoints/step_*.pt``,
``metrics.csv`` (step, loss, learning rates, samples/s) and ``tb/`` (TensorBoard). If ``OUT``
already holds a checkpoint the run resumes from the newest one: model, optimiser, scheduler,
step, RNG states and data position are restored, so the next step is the one an uninterrupted
run would take (same world size and workers). Multi-GPU: ``torchrun --nproc-per-node N -m
blade.cli train-tz ...``; DDP starts only when WORLD_SIZE > 1, each rank reads its own shards.
"""
from __future__ import annotations

import argparse
import csv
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

from bedlamcc.config import ConfigError, config_diff
from blade.checkpoint import (checkpoint_path, latest_checkpoint, load_checkpoint, prune_checkpoints,
                              rng_state, save_checkpoint, set_rng_state)
from blade.data import SampleSource, ShardSource, TzStream, make_loader
from blade.models.tz_net import TzNet, build_tz_net
from blade.train_config import RESUMABLE_KEYS, OptimConfig, TrainConfig, load_train_config

METRIC_FIELDS = ("step", "loss", "lr_backbone", "lr_head", "samples_per_s")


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
    use_cuda = device == "cuda" or (device == "auto" and torch.cuda.is_available())
    local_rank = int(os.environ.get("LOCAL_RANK", "0"))
    if use_cuda:
        torch.cuda.set_device(local_rank)
    if world_size > 1 and not dist.is_initialized():
        dist.init_process_group("nccl" if use_cuda else "gloo")
    rank = dist.get_rank() if world_size > 1 else 0
    return Distributed(rank, world_size, torch.device(f"cuda:{local_rank}" if use_cuda else "cpu"))


def relative_depth_loss(tz: torch.Tensor, tz_gt: torch.Tensor) -> torch.Tensor:
    """mean(|Tz - Tz_gt| / Tz_gt); both (B,) metres."""
    return ((tz - tz_gt).abs() / tz_gt).mean()


def build_optimizer(model: TzNet, cfg: OptimConfig) -> torch.optim.AdamW:
    """AdamW with groups "backbone" (lr_backbone; absent when frozen) and "head" (everything else)."""
    backbone = [p for p in model.backbone.parameters() if p.requires_grad]
    backbone_ids = {id(p) for p in model.backbone.parameters()}
    head = [p for p in model.parameters() if id(p) not in backbone_ids and p.requires_grad]
    groups = [{"name": "head", "params": head, "lr": cfg.lr_head}]
    if backbone:
        groups.append({"name": "backbone", "params": backbone, "lr": cfg.lr_backbone})
    return torch.optim.AdamW(groups, betas=cfg.betas, weight_decay=cfg.weight_decay)


def lr_factor(step: int, total: int, cfg: OptimConfig) -> float:
    """Multiplier of the peak lr for optimiser step ``step`` (0-based): linear warm-up, cosine decay."""
    if step < cfg.warmup_steps:
        return (step + 1) / cfg.warmup_steps
    progress = min(1.0, (step - cfg.warmup_steps) / max(1, total - cfg.warmup_steps))
    return cfg.min_lr_ratio + (1 - cfg.min_lr_ratio) * 0.5 * (1 + math.cos(math.pi * progress))


class MetricsLog:
    """``metrics.csv`` and TensorBoard scalars of the main process; on resume, rows after the
    resumed step (written after the last checkpoint) are dropped."""

    def __init__(self, run_dir: Path, start_step: int):
        from torch.utils.tensorboard import SummaryWriter

        self.path = run_dir / "metrics.csv"
        kept = []
        if self.path.is_file():
            with open(self.path, newline="") as handle:
                kept = [row for row in csv.DictReader(handle) if int(row["step"]) <= start_step]
        with open(self.path, "w", newline="") as handle:
            writer = csv.DictWriter(handle, METRIC_FIELDS, restval="")
            writer.writeheader()
            writer.writerows(kept)
        self.tensorboard = SummaryWriter(str(run_dir / "tb"), purge_step=start_step + 1)

    def log(self, row: dict) -> None:
        with open(self.path, "a", newline="") as handle:
            csv.DictWriter(handle, METRIC_FIELDS, restval="").writerow(row)
        for name, value in row.items():
            if name != "step":
                self.tensorboard.add_scalar(f"train/{name}", value, row["step"])

    def close(self) -> None:
        self.tensorboard.close()


def _gather_rng(job: Distributed) -> list[dict]:
    """Every rank's RNG state, in rank order."""
    state = rng_state()
    if job.world_size == 1:
        return [state]
    states: list = [None] * job.world_size
    dist.all_gather_object(states, state)
    return states


def _check_resumable(saved: dict, cfg: TrainConfig, path: Path) -> None:
    diffs = [d for d in config_diff(saved, cfg.model_dump()) if d.split(":")[0] not in RESUMABLE_KEYS]
    if diffs:
        raise ConfigError(f"cannot resume {path} with a different config (use a new --out):\n  " + "\n  ".join(diffs))


def _restore(path: Path, model: TzNet, cfg: TrainConfig, job: Distributed) -> dict:
    """Load a checkpoint into ``model`` (CPU); returns the checkpoint for the optimiser and co."""
    state = load_checkpoint(path)
    _check_resumable(state["config"], cfg, path)
    model.load_state_dict(state["model"])
    if state["world_size"] != job.world_size:
        warnings.warn(f"resuming a {state['world_size']}-process run on {job.world_size}: data order differs")
    return state


def _save(run_dir: Path, step: int, model: TzNet, optimizer, scheduler, cfg: TrainConfig,
          job: Distributed) -> Path:
    """Checkpoint of ``step`` (written by rank 0, RNG states of all ranks); prunes old ones."""
    rngs = _gather_rng(job)
    path = checkpoint_path(run_dir, step)
    if job.is_main:
        save_checkpoint(path, {"step": step, "model": model.state_dict(), "optimizer": optimizer.state_dict(),
                               "scheduler": scheduler.state_dict(), "config": cfg.model_dump(),
                               "rng": rngs, "world_size": job.world_size})
        prune_checkpoints(run_dir, cfg.keep_checkpoints)
    if job.world_size > 1:
        dist.barrier()
    return path


def _mean_over_ranks(value: torch.Tensor, job: Distributed) -> float:
    if job.world_size > 1:
        value = value.detach().clone()
        dist.all_reduce(value)
        value /= job.world_size
    return value.item()


def _wrap(model: TzNet, job: Distributed) -> nn.Module:
    """DDP (with synchronised batch norm on CUDA) when there are several processes."""
    if job.world_size == 1:
        return model
    if job.device.type == "cuda":
        model = nn.SyncBatchNorm.convert_sync_batchnorm(model)
        return nn.parallel.DistributedDataParallel(model, device_ids=[job.device.index])
    return nn.parallel.DistributedDataParallel(model)


def train_tz(config_path_or_obj: str | Path | TrainConfig | dict, data_dir: str | Path | None,
             out_dir: str | Path, overrides: list[str] | None = None, *,
             source: SampleSource | None = None) -> Path:
    """Train (or resume) F^Tz into ``out_dir``; returns the final checkpoint's path.

    ``source`` replaces the shards of ``data_dir`` (in-memory samples in tests and benchmarks)."""
    cfg = load_train_config(config_path_or_obj, overrides)
    job = init_distributed(cfg.device)
    run_dir = Path(out_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    resume_from = latest_checkpoint(run_dir)
    torch.manual_seed(cfg.seed + job.rank)
    model = build_tz_net(cfg.model, load_weights=resume_from is None)
    state = _restore(resume_from, model, cfg, job) if resume_from else None
    model.to(job.device)
    optimizer = build_optimizer(model, cfg.optim)
    scheduler = torch.optim.lr_scheduler.LambdaLR(optimizer, lambda s: lr_factor(s, cfg.steps, cfg.optim))
    step = 0
    if state is not None:
        optimizer.load_state_dict(state["optimizer"])
        scheduler.load_state_dict(state["scheduler"])
        step = state["step"]
        set_rng_state(state["rng"][min(job.rank, len(state["rng"]) - 1)])
    if job.is_main:
        (run_dir / "config.yaml").write_text(yaml.safe_dump(cfg.model_dump(), sort_keys=False))
    stream = TzStream(source or ShardSource(data_dir), cfg.data.train_split, cfg.data, train=True,
                      seed=cfg.seed, rank=job.rank, world_size=job.world_size, start_batch=step)
    batches = iter(make_loader(stream, cfg.data.num_workers, pin_memory=job.device.type == "cuda"))
    net = _wrap(model, job)
    log = MetricsLog(run_dir, step) if job.is_main else None
    autocast = torch.autocast("cuda", torch.bfloat16) if cfg.precision == "bf16" and job.device.type == "cuda" \
        else nullcontext()
    bar = tqdm(total=cfg.steps, initial=step, desc=f"train {cfg.name}", disable=not job.is_main, dynamic_ncols=True)
    path, tick, tick_step = latest_checkpoint(run_dir), time.perf_counter(), step
    while step < cfg.steps:
        batch = next(batches)
        net.train()
        with autocast:
            tz = net(batch["image"].to(job.device, non_blocking=True))
        loss = relative_depth_loss(tz.float(), batch["tz"].to(job.device))
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if cfg.optim.grad_clip is not None:
            nn.utils.clip_grad_norm_(model.parameters(), cfg.optim.grad_clip)
        optimizer.step()
        scheduler.step()
        step += 1
        loss_value = _mean_over_ranks(loss, job)
        bar.update(1)
        bar.set_postfix(loss=f"{loss_value:.4f}")
        if log is not None and (step % cfg.log_every == 0 or step == cfg.steps):
            now = time.perf_counter()
            rate = (step - tick_step) * cfg.data.batch_size * job.world_size / max(now - tick, 1e-9)
            log.log({"step": step, "loss": loss_value, "samples_per_s": rate,
                     **{f"lr_{g['name']}": g["lr"] for g in optimizer.param_groups}})
            tick, tick_step = now, step
        if step % cfg.checkpoint_every == 0 or step == cfg.steps:
            path = _save(run_dir, step, model, optimizer, scheduler, cfg, job)
    bar.close()
    if log is not None:
        log.close()
    return path


def add_train_tz_args(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``blade train-tz``."""
    parser.add_argument("--config", default="tz-vits", help="preset (configs/train/NAME.yaml) or YAML path")
    parser.add_argument("--data", required=True, help="bedlamcc dataset folder (manifest.json + shards)")
    parser.add_argument("--out", required=True, help="run folder; resumes if it holds checkpoints")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a config key, e.g. --set optim.lr_head=1e-4 (repeatable)")


def run_train_tz(args: argparse.Namespace) -> int:
    """``blade train-tz``: train and print the final checkpoint's path."""
    path = train_tz(args.config, args.data, args.out, args.overrides)
    if int(os.environ.get("RANK", "0")) == 0:
        print(f"checkpoint: {path}")
    return 0
