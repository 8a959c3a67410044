"""Ray as the distributed engine: one Ray task per shard (``bedlamcc generate --executor ray``).

Each task runs the same ``run_shard_task`` as a local worker, so Ray changes where shards are
rendered, never what they contain. Workers must see the output folder (a shared file system).
A Ray worker process keeps its Blender scene between tasks and is replaced after
``render.restart_every`` samples (``max_calls``).
"""
from __future__ import annotations

from pathlib import Path

from tqdm import tqdm

from bedlamcc.config import DatasetConfig
from bedlamcc.errors import ConfigError
from bedlamcc.shards import ShardPlan


def run_ray(cfg: DatasetConfig, out_dir: Path, pending: list[ShardPlan], address: str | None,
            show_progress: bool) -> list[dict]:
    """Render ``pending`` shards as Ray tasks; ``address`` None starts a local Ray instance."""
    try:
        import ray
    except ImportError:
        raise ConfigError("executor 'ray' needs Ray: pip install '.[cluster]'") from None
    from bedlamcc.generate import config_record, run_shard_task

    ray.init(address=address, ignore_reinit_error=True, log_to_driver=False)
    task = ray.remote(num_cpus=1, max_calls=max(1, cfg.render.restart_every // cfg.shard_size))(run_shard_task)
    waiting = [task.remote(config_record(cfg), str(out_dir), plan) for plan in pending]
    records = []
    with tqdm(total=sum(p.count for p in pending), unit="sample", disable=not show_progress) as bar:
        while waiting:
            done, waiting = ray.wait(waiting, num_returns=1)
            record = ray.get(done[0])
            records.append(record)
            bar.update(record["count"])
    return records
