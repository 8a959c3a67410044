"""Training faults (issue #31): ``blade train-tz`` and ``blade train-pose`` killed with SIGKILL,
once in the middle of a checkpoint write and once at a random moment, then run again, end in
the checkpoint an uninterrupted run at the same thread count writes (every tensor bit for bit,
optimiser, scheduler and RNG states included), with each step's ``metrics.csv`` row once; no
checkpoint is ever left half written, the killed writer's temporary is swept, and TMPDIR ends
as clean as an uninterrupted run leaves it (the dataloader workers' ``pymp-*`` folders live in
the run's scratch folder, which the next run sweeps) and torch's compiler cache folder, which
importing transformers makes in every run, is kept out of TMPDIR by both CLIs
(``bedlamcc.cli_base.keep_caches_out_of_tmp``): TMPDIR ends empty.

The real-process tests start the CLI in subprocesses (one intra-op thread each, their own
TMPDIR) on small on-disk datasets written without Blender; most of their time is the ~6 s
import of each process. The in-process tests below them pin the loop's part of each guarantee
on the toy task of ``tests/test_training.py`` (milliseconds a step).
"""
from __future__ import annotations

import csv
import dataclasses
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from bedlamcc.atomic import HOST
from bedlamcc.errors import CheckpointError
from blade.training.checkpoint import checkpoint_path, latest_checkpoint, list_checkpoints, load_checkpoint
from blade.training.loop import train
from tests.test_training import BASE, ToyTask

STEPS = 12
STALL_AT = 4  # the checkpoint whose write the first kill interrupts
THREADS = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
WAIT = 120  # seconds a run may take to get where a test kills it (about 10)

# ``blade`` with one change: the write of checkpoint $STALL_AT stops once 64 KiB of it are on
# disk (a torch.save cut in the middle), names its temporary in $STALL_MARK and waits to be killed.
STALLING_BLADE = r"""
import os, sys, time
from pathlib import Path
import bedlamcc.atomic

target, mark = os.environ["STALL_AT"], Path(os.environ["STALL_MARK"])

class Stalling:
    def __init__(self, handle):
        self.handle, self.written = handle, 0
    def __enter__(self):
        return self
    def __exit__(self, *exc):
        self.handle.close()
    def __getattr__(self, name):
        return getattr(self.handle, name)
    def write(self, data):
        count = self.handle.write(data)
        self.written += count
        if self.written >= 1 << 16:
            self.handle.flush()
            os.fsync(self.handle.fileno())
            Path(f"{mark}.part").write_text(self.handle.name)
            os.replace(f"{mark}.part", mark)  # whole when it appears: the test reads it at once
            time.sleep(600)
        return count

def stalling_open(path, mode="r", *args, **kwargs):
    handle = open(path, mode, *args, **kwargs)
    return Stalling(handle) if Path(path).name.startswith(f".{target}.tmp-") else handle

bedlamcc.atomic.open = stalling_open  # what atomic_open writes its temporaries with
from blade.cli import main
sys.exit(main(sys.argv[1:]))
"""


# --- datasets on disk (no Blender) --------------------------------------------------------------

@pytest.fixture(scope="module")
def tz_data(tmp_path_factory):
    from tests.helpers import write_fake_dataset

    return write_fake_dataset(tmp_path_factory.mktemp("faults") / "tz", splits=("train",), shards=2, per_shard=4)


@pytest.fixture(scope="module")
def pose_data(smplx_model, smplx_model_file, tmp_path_factory):
    """8 train samples of sampled SMPL-X bodies (the synthetic model file) in 2 shards."""
    from bedlamcc.bodies import BodyConfig
    from bedlamcc.manifest import write_manifest
    from bedlamcc.shards import ShardWriter, encode_sample, sample_key
    from tests.helpers import synthetic_body_sample

    folder = tmp_path_factory.mktemp("faults") / "pose"
    (folder / "shards").mkdir(parents=True)
    records, visible = [], np.ones(22, bool)
    for shard in range(2):
        writer = ShardWriter(folder / "shards" / f"shard-{shard:06d}.tar")
        for index in range(shard * 4, shard * 4 + 4):
            sample = synthetic_body_sample(smplx_model, index)
            labels = dataclasses.replace(sample["labels"], joints_in_front=visible, joints_in_image=visible,
                                         joints_visible=visible)
            writer.write(sample_key(index), encode_sample(sample["rgb"], sample["depth"], sample["seg"], labels),
                         "train")
        records.append(writer.close(shard * 4))
    body = BodyConfig(model="smplx", smplx={"model_path": smplx_model_file}).model_dump(mode="json")
    write_manifest(folder, {"name": "fake-bodies", "body": body}, records, "test")
    return folder


# --- helpers ------------------------------------------------------------------------------------

def _start(argv, tmp: Path, wrapper: str | None = None, **env) -> subprocess.Popen:
    """``blade ARGV`` (or the wrapper script with ARGV) in its own session, one thread, TMPDIR ``tmp``."""
    head = [sys.executable, "-c", wrapper] if wrapper else [sys.executable, "-m", "blade.cli"]
    env = dict(os.environ, TMPDIR=str(tmp), PYTHONFAULTHANDLER="1", **THREADS, **env)
    return subprocess.Popen([*head, *argv], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def _finish(process: subprocess.Popen, timeout: float = 300) -> str:
    out, err = process.communicate(timeout=timeout)
    assert process.returncode == 0, err[-3000:]
    return out


def _kill(process: subprocess.Popen) -> None:
    """SIGKILL the whole process group (the run and its dataloader workers); reap it."""
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    process.communicate(timeout=60)


def _wait_for(condition, process: subprocess.Popen, what: str, timeout: float = WAIT) -> None:
    """Poll ``condition`` every millisecond until it holds; fail if ``process`` ends first, or
    with the Python stacks of its processes (SIGABRT, faulthandler) when it takes too long."""
    deadline = time.monotonic() + timeout
    while not condition():
        if process.poll() is not None:
            raise AssertionError(f"the run ended before {what}: {process.communicate()[1][-3000:]}")
        if time.monotonic() > deadline:
            os.killpg(process.pid, signal.SIGABRT)
            raise AssertionError(f"timed out waiting for {what}: {process.communicate(timeout=60)[1][-12000:]}")
        time.sleep(0.001)


def _hidden(run: Path) -> list[str]:
    return sorted(p.name for folder in (run, run / "checkpoints") if folder.is_dir()
                  for p in folder.iterdir() if p.name.startswith("."))


def _assert_every_checkpoint_loads(run: Path, task: str) -> None:
    found = list_checkpoints(run)
    assert found, f"no checkpoint in {run}"
    for path in found:
        assert load_checkpoint(path, task)["step"] == int(path.stem.split("_")[1])


def _bits(tensor: torch.Tensor) -> torch.Tensor:
    return tensor.detach().cpu().contiguous().reshape(-1).view(torch.uint8)


def _assert_same(a, b, where: str = "checkpoint") -> None:
    """Equal values, equal key order, tensors equal bit for bit (dtype, shape and values)."""
    assert type(a) is type(b), where
    if isinstance(a, dict):
        assert list(a) == list(b), where
        for key in a:
            _assert_same(a[key], b[key], f"{where}/{key}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for index, (x, y) in enumerate(zip(a, b)):
            _assert_same(x, y, f"{where}[{index}]")
    elif isinstance(a, torch.Tensor):
        assert a.dtype == b.dtype and a.shape == b.shape, where
        assert torch.equal(_bits(a), _bits(b)), where
    else:
        assert a == b, where


def _rows(run: Path) -> list[dict]:
    with open(run / "metrics.csv", newline="") as handle:
        return list(csv.DictReader(handle))


def _kill_twice_and_resume(command: str, config: str, task: str, data: Path, tmp_path: Path, overrides=()):
    """Straight run beside a run killed mid checkpoint write, resumed, killed at a random moment,
    resumed to the end; asserts what the module docstring says."""
    sets = [f"steps={STEPS}", "checkpoint_every=1", "keep_checkpoints=3", "log_every=1", *overrides]

    def argv(run):
        return [command, "--config", config, "--data", str(data), "--out", str(run),
                *[arg for s in sets for arg in ("--set", s)]]

    # a short TMPDIR, as usual: the sockets of the dataloader workers must fit in the run's scratch there
    tmp = Path(tempfile.mkdtemp(prefix="faults-", dir="/tmp" if os.path.isdir("/tmp") else None))
    try:
        _kill_and_compare(argv, task, tmp, tmp_path)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _kill_and_compare(argv, task: str, tmp: Path, tmp_path: Path) -> None:
    seed = random.randrange(1 << 30)
    rng = random.Random(seed)
    # six steps or more left after the kill point, so that no run is fast enough to finish first
    after, delay = rng.randint(STALL_AT + 1, STEPS - 6), rng.uniform(0, 0.02)
    note = f"(seed {seed}: killed {delay * 1000:.0f} ms after checkpoint {after})"
    run, mark = tmp_path / "killed", tmp_path / "stalled"
    straight = _start(argv(tmp_path / "straight"), tmp)
    processes = [straight]
    try:
        # 1. SIGKILL in the middle of writing checkpoint STALL_AT
        stalled = _start(argv(run), tmp, STALLING_BLADE, STALL_AT=checkpoint_path(run, STALL_AT).name,
                         STALL_MARK=str(mark))
        processes.append(stalled)
        _wait_for(mark.exists, stalled, f"the write of checkpoint {STALL_AT}")
        _kill(stalled)
        torn = Path(mark.read_text())
        assert torn.parent == run / "checkpoints" and torn.name.startswith(f".step_{STALL_AT:08d}.pt.tmp-{HOST}-")
        assert torn.stat().st_size >= 1 << 16
        with pytest.raises(CheckpointError):  # truly half written, under its hidden name only
            load_checkpoint(torn)
        assert latest_checkpoint(run) == checkpoint_path(run, STALL_AT - 1)
        _assert_every_checkpoint_loads(run, task)

        # 2. resume, SIGKILL at a random moment a little after checkpoint `after` (perhaps mid write)
        resumed = _start(argv(run), tmp)
        processes.append(resumed)
        _wait_for(checkpoint_path(run, after).exists, resumed, f"checkpoint {after}")
        time.sleep(delay)
        _kill(resumed)
        assert resumed.returncode == -signal.SIGKILL, f"the run ended before its kill {note}"
        assert not torn.exists(), "the temporary of the first killed run was not swept"
        _assert_every_checkpoint_loads(run, task)
        start = int(latest_checkpoint(run).stem.split("_")[1])
        assert after <= start < STEPS, note

        # 3. resume to the end
        out = _finish(_start(argv(run), tmp))
        assert f"steps {start} -> {STEPS}" in out, out
        _finish(straight)
    finally:
        for process in processes:
            if process.poll() is None:
                _kill(process)

    _assert_every_checkpoint_loads(run, task)
    assert _hidden(run) == [], note
    _assert_same(load_checkpoint(checkpoint_path(tmp_path / "straight", STEPS), task),
                 load_checkpoint(checkpoint_path(run, STEPS), task))
    expected, logged = _rows(tmp_path / "straight"), _rows(run)
    assert [int(row["step"]) for row in logged] == list(range(1, STEPS + 1)), note
    for row in (*expected, *logged):
        row.pop("samples_per_s")
    assert logged == expected, note
    # nothing of the killed runs (their scratch folders were swept by the next run, their dataloader
    # workers' pymp-* folders inside them), nor torch's compiler cache (kept in ~/.cache)
    assert os.listdir(tmp) == []


# --- real processes -----------------------------------------------------------------------------

def test_train_tz_killed_mid_checkpoint_and_at_random_resumes_to_the_same_weights(tz_data, tmp_path):
    _kill_twice_and_resume("train-tz", "tz-tiny", "tz", tz_data, tmp_path)


def test_train_pose_killed_mid_checkpoint_and_at_random_resumes_to_the_same_weights(pose_data, tmp_path):
    # two dataloader workers: the resumed run's workers take over the streams of the killed run's
    _kill_twice_and_resume("train-pose", "pose-tiny", "pose", pose_data, tmp_path, ["data.num_workers=2"])


# --- the loop's part, in process (toy task) -----------------------------------------------------

class RandomToy(ToyTask):
    """The toy task with dropout and draws from Python's and NumPy's global generators in its step."""

    def step(self, model, batch, device):
        x = F.dropout(batch["x"].to(device), 0.5, training=True)
        scale = 1 + 0.1 * random.random() + 0.1 * float(np.random.random())
        error = model(x)[:, 0] * scale - batch["y"].to(device)
        l1, l2 = error.abs().mean(), (error ** 2).mean()
        return l1 + l2, {"l1": l1.detach(), "l2": l2.detach()}


RANDOM_TOY = RandomToy()


@pytest.fixture(scope="module")
def source():
    from blade.data.sources import MemorySource, synthetic_sample

    return MemorySource([[synthetic_sample(s * 5 + i, size=(24, 32)) for i in range(5)] for s in range(3)])


def test_a_resumed_step_draws_what_the_uninterrupted_step_draws(source, tmp_path):
    """The global generators a step draws from (dropout, random, numpy) start from the seed
    whatever the process drew before, and continue where the checkpoint left them: the
    dataloader's start-up draw does not shift them. Checkpoints then match, RNG states included."""
    cfg = RANDOM_TOY.load_config(BASE)
    runs = {name: tmp_path / name for name in ("a", "b", "resumed")}
    for name, seed in (("a", 1), ("b", 2)):
        random.seed(seed)
        np.random.seed(seed)
        torch.manual_seed(seed)
        train(RANDOM_TOY, cfg, source, runs[name])
    (runs["resumed"] / "checkpoints").mkdir(parents=True)
    shutil.copy(checkpoint_path(runs["a"], 4), checkpoint_path(runs["resumed"], 4))  # as a kill after step 4 leaves
    assert train(RANDOM_TOY, cfg, source, runs["resumed"]).start_step == 4
    final = {name: load_checkpoint(checkpoint_path(run, 6)) for name, run in runs.items()}
    _assert_same(final["a"], final["b"])
    _assert_same(final["a"], final["resumed"])


def test_a_killed_runs_temporaries_are_swept_and_never_resumed_from(source, tmp_path, monkeypatch):
    """What a SIGKILL leaves: the hidden temporary of a checkpoint (or config.yaml, metrics.csv)
    in the run folder, and the run's scratch folder in TMPDIR (its dataloader workers' ``pymp-*``)."""
    from bedlamcc.scratch import PREFIX

    (tmp_path / "tmp").mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "tmp"))
    run = tmp_path / "run"
    train(RANDOM_TOY, RANDOM_TOY.load_config(BASE | {"steps": 4}), source, run)
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    left = [run / "checkpoints" / f".step_00000006.pt.tmp-{HOST}-{dead.pid}",
            run / f".metrics.csv.tmp-{HOST}-{dead.pid}", run / f".config.yaml.tmp-{HOST}-{dead.pid}"]
    for path in left:
        path.write_bytes(b"half written by a killed run")
    scratch = tmp_path / "tmp" / f"{PREFIX}{HOST}-{dead.pid}"
    (scratch / "pymp-x").mkdir(parents=True)
    alive = run / "checkpoints" / f".step_00000006.pt.tmp-{HOST}-{os.getppid()}"  # a live process's
    alive.write_bytes(b"")
    summary = train(RANDOM_TOY, RANDOM_TOY.load_config(BASE), source, run)
    assert summary.start_step == 4 and summary.steps == 6
    assert not any(path.exists() for path in left) and alive.exists()
    assert os.listdir(tmp_path / "tmp") == []


def test_metrics_keep_each_step_once_after_a_row_torn_by_a_kill(source, tmp_path):
    train(RANDOM_TOY, RANDOM_TOY.load_config(BASE | {"steps": 4}), source, tmp_path)
    with open(tmp_path / "metrics.csv", "a") as handle:
        handle.write("1")  # the first byte of row 5 ("5,...") would do as well; "1" also parses as a step
    train(RANDOM_TOY, RANDOM_TOY.load_config(BASE), source, tmp_path)
    rows = _rows(tmp_path)
    assert [int(row["step"]) for row in rows] == list(range(1, 7))
    assert all(value not in ("", None) for row in rows for value in row.values())
