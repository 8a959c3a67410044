"""Soak: one long ``bedlamcc generate`` (quickstart, 2 workers) while each render worker's
resident memory (RSS) is sampled; goal: no worker grows more than 10 % after its warm-up.

    python -m benchmarks.bench_soak [--samples 1000] [--workers 2] [--restart-every N]
        [--max-minutes M] [--quick]

A worker lives for ``render.restart_every`` samples (the pool then replaces it, see
``bedlamcc.executors``), so growth is measured per worker lifetime: its warm-up (bpy import,
body model, scene, first renders) ends when its first shard is complete (seen from the
``.shard-N.tar.partial-HOST-PID`` file it writes turning into ``shard-N.json``), which holds
however loaded the machine is; growth = median RSS over the last tenth of its life after
warm-up / over the first tenth - 1. The run's envelope (the largest worker RSS in the first
fifth of the run after the first warm-up, and in the last fifth) shows whether restarts keep
memory flat overall. ``--restart-every`` larger than the run shows the growth restarts would
hide. ``--max-minutes`` stops the run with SIGTERM (as Ctrl-C does) and reports what it did.
RSS comes from psutil when it is installed, else from ``/proc/PID/status``.
"""
from __future__ import annotations

import argparse
import json
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

GOAL = 0.10  # largest allowed growth after warm-up (fraction)


def rss_mib(pid: int) -> float | None:
    """Resident memory of ``pid`` in MiB (None once it has exited)."""
    try:
        import psutil

        return psutil.Process(pid).memory_info().rss / 2**20
    except ImportError:
        pass
    except Exception:  # noqa: BLE001  (psutil.NoSuchProcess and kin: the worker is gone)
        return None
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except OSError:
        return None
    return None


def worker_pids(parent: int) -> list[int]:
    """Render workers of ``generate`` process ``parent``: its children running ``spawn_main``."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            cmdline = (entry / "cmdline").read_bytes()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        if ppid == parent and b"spawn_main" in cmdline:
            found.append(int(entry.name))
    return found


@dataclass
class Worker:
    """RSS samples (seconds since the run started, MiB) of one worker process."""

    pid: int
    times: list[float] = field(default_factory=list)
    rss: list[float] = field(default_factory=list)
    warm_at: float | None = None  # when its first shard was complete (s since the run started)

    def growth(self) -> dict | None:
        """RSS after warm-up vs at the end of life; None if it lived too briefly to tell."""
        if self.warm_at is None:
            return None
        start = self.times[0]
        after = [r for t, r in zip(self.times, self.rss) if t >= self.warm_at]
        if len(after) < 10:
            return None
        tenth = max(1, len(after) // 10)
        warm, end = statistics.median(after[:tenth]), statistics.median(after[-tenth:])
        return {"pid": self.pid, "lifetime_s": self.times[-1] - start, "warmup_s": self.warm_at - start,
                "warm_mib": warm,
                "end_mib": end, "peak_mib": max(self.rss), "growth": end / warm - 1.0}


def first_shards(shards: Path, writing: dict[str, int], workers: dict[int, "Worker"], now: float) -> None:
    """Note which worker writes which shard (its partial file names the pid) and, when such a
    shard is complete, that its worker has finished warming up."""
    for path in shards.glob(".shard-*.tar.partial-*"):
        writing.setdefault(path.name.split(".tar")[0].lstrip("."), int(path.name.rsplit("-", 1)[1]))
    for name, pid in list(writing.items()):
        if (shards / f"{name}.json").exists():
            del writing[name]
            if pid in workers and workers[pid].warm_at is None:
                workers[pid].warm_at = now


def soak(samples: int, workers: int, restart_every: int | None, interval_s: float, out: Path,
         max_s: float) -> tuple[dict, float, int]:
    """Run generate into ``out`` and sample its workers, stopping it (as Ctrl-C does) after
    ``max_s`` seconds; returns ({pid: Worker}, wall seconds, samples rendered)."""
    command = [sys.executable, "-m", "bedlamcc.cli", "generate", "--config", "quickstart", "--out", str(out),
               "--num-samples", str(samples), "--workers", str(workers), "--quiet"]
    if restart_every:
        command += ["--set", f"render.restart_every={restart_every}"]
    start = time.monotonic()
    log = tempfile.TemporaryFile("w+")
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=log, text=True)
    seen: dict[int, Worker] = {}
    writing: dict[str, int] = {}
    stopped = False
    while process.poll() is None:
        now = time.monotonic() - start
        if now > max_s and not stopped:
            process.send_signal(signal.SIGTERM)  # not SIGINT: a background shell ignores that
            stopped = True
        for pid in worker_pids(process.pid):
            value = rss_mib(pid)
            if value is not None:
                worker = seen.setdefault(pid, Worker(pid))
                worker.times.append(now)
                worker.rss.append(value)
        first_shards(out / "shards", writing, seen, now)
        time.sleep(interval_s)
    if process.returncode != 0 and not (stopped and process.returncode == 130):
        log.seek(0)
        raise SystemExit(f"generate failed ({process.returncode}): {log.read()[-2000:]}")
    done = sum(json.loads(p.read_text())["count"] for p in (out / "shards").glob("shard-*.json"))
    return seen, time.monotonic() - start, done


def envelope(workers: dict, wall_s: float) -> tuple[float, float]:
    """Largest worker RSS (MiB) in the first fifth of the run after the first warm-up, and in
    the last fifth of the run."""
    warm = [w.warm_at for w in workers.values() if w.warm_at is not None]
    if not warm:
        return float("nan"), float("nan")
    start = min(warm)
    fifth = (wall_s - start) / 5
    first = [r for w in workers.values() for t, r in zip(w.times, w.rss) if start <= t <= start + fifth]
    last = [r for w in workers.values() for t, r in zip(w.times, w.rss) if t >= wall_s - fifth]
    return (max(first) if first else float("nan")), (max(last) if last else float("nan"))


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=1000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--restart-every", type=int, default=None,
                        help="render.restart_every (default: the config's, 200)")
    parser.add_argument("--interval-s", type=float, default=1.0)
    parser.add_argument("--json", type=Path, default=None, help="write the RSS series here")
    parser.add_argument("--max-minutes", type=float, default=float("inf"),
                        help="stop the run (as Ctrl-C does) after this long and report what it did")
    parser.add_argument("--quick", action="store_true", help="64 samples (make bench)")
    args = parser.parse_args(argv)
    if args.quick:
        args.samples, args.interval_s = 64, 0.5
    with tempfile.TemporaryDirectory() as tmp:
        workers, wall_s, done = soak(args.samples, args.workers, args.restart_every, args.interval_s,
                                     Path(tmp) / "d", 60 * args.max_minutes)
    rows = [g for w in workers.values() if (g := w.growth()) is not None]
    print(f"soak: {done} of {args.samples} quickstart samples rendered, {args.workers} workers, restart_every "
          f"{args.restart_every or 'default (200)'}, {wall_s:.0f} s ({done / wall_s:.2f} samples/s), "
          f"{len(workers)} worker processes over the run")
    for row in rows:
        print(f"  worker {row['pid']}: {row['lifetime_s']:.0f} s (warm-up {row['warmup_s']:.0f} s), "
              f"RSS {row['warm_mib']:.0f} MiB after warm-up "
              f"-> {row['end_mib']:.0f} MiB at the end ({100 * row['growth']:+.1f} %), peak {row['peak_mib']:.0f} MiB")
    worst = max((row["growth"] for row in rows), default=float("nan"))
    first, last = envelope(workers, wall_s)
    print(f"  largest growth within a worker's life: {100 * worst:+.1f} % (goal <= {100 * GOAL:.0f} %: "
          f"{'met' if worst <= GOAL else 'NOT met'}); largest worker RSS, first fifth after warm-up vs last fifth: "
          f"{first:.0f} -> {last:.0f} MiB ({100 * (last / first - 1):+.1f} %)")
    if args.json:
        args.json.write_text(json.dumps({str(p): {"t": w.times, "rss_mib": w.rss, "warm_at": w.warm_at}
                                         for p, w in workers.items()}))


if __name__ == "__main__":
    main()
