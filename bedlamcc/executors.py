"""Where shards are rendered: a local pool of spawned processes, or Ray tasks.

Both run the same ``run_shard_task`` on whole shards, so the executor changes where a shard is
rendered, never what it contains (every draw is seeded by (seed, sample index)). A failing
shard stops the run: the local pool is terminated (other shards' partial files are left for the
next run to clear) and the worker's error is raised in the caller. A worker keeps its Blender
scene between shards and is replaced after ``render.restart_every`` samples
(``maxtasksperchild`` locally, ``max_calls`` on Ray). Ray workers must see the output folder
(a shared file system).

A Ray task whose worker process dies (killed, out of memory) or whose node is lost mid-shard is
rendered again from scratch on a live worker, up to ``RAY_RETRIES`` times; the dead worker's
``.NAME.partial-HOST-PID`` file never becomes the shard (only a complete render is renamed into
place) and is swept later. The re-render is byte-identical, being seeded by sample index. A
shard whose retries run out stops the run with a one-line ``RenderError`` (rerunning the same
command resumes); a domain error (``BedlamError``) of a task is raised as itself, without Ray's
remote traceback, as the local pool does; the shards still running are then cancelled.

Local workers never see Ctrl-C (SIGINT is blocked while the pool starts them and ignored in
them): the parent alone gets the KeyboardInterrupt, terminates the pool and reports once. Their
temporary files live in the run's scratch folder (``bedlamcc.scratch``), removed at the end.
"""
from __future__ import annotations

import multiprocessing
import queue
import signal
import sys
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from tqdm import tqdm

from bedlamcc.config.dataset import DatasetConfig, config_record
from bedlamcc.errors import BedlamError, ConfigError, RenderError
from bedlamcc.scratch import enter_process_scratch, enter_worker_scratch, run_scratch
from bedlamcc.shards import ShardPlan


def _drop_blender_script_paths() -> None:
    """A parent that imported bpy passes Blender's script folders on sys.path to spawned
    children, where they would shadow the real ``bpy`` module."""
    sys.path[:] = [p for p in sys.path if not ("bpy" in Path(p).parts and "scripts" in Path(p).parts)]


def run_shard_task(cfg_data: dict, out_dir: str, plan: ShardPlan, progress=None) -> dict:
    """Render one shard in this (worker) process; bpy is imported here only."""
    _drop_blender_script_paths()
    from bedlamcc.render.shard_job import render_shard
    return render_shard(cfg_data, out_dir, plan, progress=progress)


def _ray_shard_task(cfg_data: dict, out_dir: str, plan: ShardPlan) -> dict:
    """:func:`run_shard_task` in a Ray worker, with a scratch folder of its own as its temp
    folder (Blender's and the renderer's folders would otherwise stay in the node's temp folder
    when Ray kills the worker)."""
    enter_process_scratch()
    return run_shard_task(cfg_data, out_dir, plan)


_PROGRESS = None  # this worker's progress queue (set by the pool initializer)


def _init_worker(progress_queue, scratch: str) -> None:
    global _PROGRESS
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    enter_worker_scratch(scratch)
    _PROGRESS = progress_queue


@contextmanager
def _sigint_blocked() -> Iterator[None]:
    """Block SIGINT in this thread: processes and threads started inside inherit the block."""
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def _run_shard_job(job: tuple[dict, str, ShardPlan]) -> dict:
    return run_shard_task(*job, progress=_PROGRESS)


def run_local(cfg: DatasetConfig, out_dir: Path, pending: list[ShardPlan], workers: int,
              show_progress: bool, on_record=None) -> list[dict]:
    """Render ``pending`` shards on ``workers`` spawned processes, with a progress bar;
    ``on_record(record)`` is called as each shard completes."""
    context = multiprocessing.get_context("spawn")
    progress_queue = context.Queue()
    tasks_per_child = max(1, cfg.render.restart_every // cfg.shard_size)
    jobs = [(config_record(cfg), str(out_dir), plan) for plan in pending]
    with run_scratch() as scratch:
        with _sigint_blocked():
            pool = context.Pool(workers, initializer=_init_worker, initargs=(progress_queue, str(scratch)),
                                maxtasksperchild=tasks_per_child)
        try:
            records = _collect(pool, jobs, progress_queue, sum(p.count for p in pending), show_progress,
                               on_record)
            pool.close()  # workers exit normally (their atexit clean-up runs)
        except BaseException:
            pool.terminate()
            raise
        finally:
            pool.join()
    return records


def _time_sizes_job(job: tuple[dict, list, int]) -> dict:
    _drop_blender_script_paths()
    from bedlamcc.render.timing import time_sizes
    return time_sizes(*job)


def run_timing(cfg: DatasetConfig, sizes: list[tuple[int, int]], samples: int) -> dict:
    """:func:`bedlamcc.render.timing.time_sizes` of ``cfg`` in one spawned render process (bpy
    is imported there, not here), with the run's scratch folder as its temp folder. The process
    is stopped as soon as it has answered: its normal exit (Blender's and torch's teardown) took
    1-2 s of a ~10 s dry run, and the run's scratch folder, its own included, is removed here."""
    context = multiprocessing.get_context("spawn")
    with run_scratch() as scratch:
        with _sigint_blocked():
            pool = context.Pool(1, initializer=_init_worker, initargs=(None, str(scratch)))
        try:
            return pool.apply(_time_sizes_job, ((config_record(cfg), sizes, samples),))
        finally:
            pool.terminate()
            pool.join()


def _collect(pool, jobs: list, progress_queue, total: int, show_progress: bool,
             on_record=None) -> list[dict]:
    """Run ``jobs`` on ``pool`` and return their records, updating a progress bar of ``total``;
    ``on_record(record)`` as each completes."""
    records: list[dict] = []
    with tqdm(total=total, unit="sample", disable=not show_progress, smoothing=0.1) as bar:
        results = pool.imap_unordered(_run_shard_job, jobs)
        while len(records) < len(jobs):
            try:
                records.append(results.next(timeout=0.5))
                _report(on_record, records[-1])
            except multiprocessing.TimeoutError:
                pass
            _drain(progress_queue, bar)
    return records


def _report(on_record, record: dict) -> None:
    if on_record is not None:
        on_record(record)


def _drain(progress_queue, bar) -> None:
    try:
        while True:
            bar.update(progress_queue.get_nowait())
    except queue.Empty:
        pass


RAY_RETRIES = 3
"""Times Ray renders a shard again after its worker process or node died (Ray's default, stated)."""
CANCEL_WAIT_S = 5.0
"""How long a failed or interrupted Ray run waits for its cancelled tasks to end."""


def run_ray(cfg: DatasetConfig, out_dir: Path, pending: list[ShardPlan], address: str | None,
            show_progress: bool, on_record=None) -> list[dict]:
    """Render ``pending`` shards as Ray tasks; ``address`` None starts a local Ray instance."""
    try:
        import ray
    except ImportError:
        raise ConfigError("executor 'ray' needs Ray: pip install '.[cluster]'") from None
    ray.init(address=address, ignore_reinit_error=True, log_to_driver=False)
    task = ray.remote(num_cpus=1, max_calls=max(1, cfg.render.restart_every // cfg.shard_size),
                      max_retries=RAY_RETRIES, retry_exceptions=False)(_ray_shard_task)
    cfg_data = config_record(cfg)
    plans = {}
    for plan in pending:
        plans[task.remote(cfg_data, str(out_dir), plan)] = plan
    waiting = list(plans)
    records = []
    try:
        with tqdm(total=sum(p.count for p in pending), unit="sample", disable=not show_progress) as bar:
            while waiting:
                done, waiting = ray.wait(waiting, num_returns=1)
                record = _ray_result(ray, done[0], plans[done[0]])
                records.append(record)
                bar.update(record["count"])
                _report(on_record, record)
    except BaseException:
        _cancel(ray, waiting)
        raise
    return records


def _ray_result(ray, ref, plan: ShardPlan) -> dict:
    """The record of the finished task ``ref`` (shard ``plan``); its failure as the local pool
    would raise it (a ``BedlamError`` as itself, one line), or a ``RenderError`` once Ray has
    given up on the shard's worker or node."""
    try:
        return ray.get(ref)
    except ray.exceptions.RayTaskError as error:
        if isinstance(error.cause, (BedlamError, OSError)):  # OSError: a full disk, as locally
            raise error.cause from None
        raise  # a bug: keeps its (remote) traceback
    except ray.exceptions.RayError as error:  # worker or node lost RAY_RETRIES + 1 times, cancelled, ...
        lines = str(error).strip().splitlines()
        raise RenderError(f"{plan.name}: Ray gave up on it ({type(error).__name__}: "
                          f"{lines[0] if lines else 'no detail'}); the complete shards are kept: "
                          f"run the same command again to resume") from None


def _cancel(ray, refs: list) -> None:
    """Stop the tasks of ``refs`` (a failed or interrupted run) and collect what they end with,
    so that Ray reports none of their errors as unhandled (a remote traceback on stderr)."""
    if not refs:
        return
    for ref in refs:
        try:
            ray.cancel(ref, force=True)
        except Exception:  # clean-up must not hide the error being raised
            pass
    try:
        ended, _ = ray.wait(refs, num_returns=len(refs), timeout=CANCEL_WAIT_S)
    except Exception:
        return
    for ref in ended:
        try:
            ray.get(ref, timeout=0)
        except Exception:
            pass
