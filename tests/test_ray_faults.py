"""Faults of the distributed engine (issue #31): a Ray worker killed mid-shard, and a whole
worker node lost mid-shard, end with a complete dataset whose shards are byte-identical to an
undisturbed local run, and with no traceback.

Each test starts a local Ray cluster of two nodes of one CPU each (``ray.cluster_utils.Cluster``)
in a private ``RAY_TMPDIR`` (so no other Ray user of this machine connects to it and no session
is left in /tmp/ray), runs ``bedlamcc generate --executor ray --address`` against it in a
subprocess and disturbs a shard while it renders. A shard in progress is a
``.shard-N.tar.partial-HOST-PID`` file of the worker rendering it, so the test knows which
process (and, by its parent raylet, which node) to hit; the partial file outliving its process
shows that the fault came mid-shard. The worker kill is ``slow`` (the lost node, which kills
its workers as well, runs by default); two quick tests check what the faults rely on: a zombie
worker's partial file is swept, and a shard Ray gives up on is a one-line error.
"""
from __future__ import annotations

import hashlib
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from tests.helpers import TINY_RENDER as TINY
from tests.helpers import requires_bpy

pytestmark = pytest.mark.xdist_group("ray")  # one Ray test at a time (make test's -n workers)

PARTIAL = re.compile(r"^\.shard-[0-9]+\.tar\.partial-.+-(?P<pid>[0-9]+)$")
RUN_TIMEOUT_S = 300


@pytest.fixture(scope="module")
def undisturbed(tiny_dataset) -> dict[str, str]:
    """sha256 of every shard of the session's undisturbed local run of ``TINY`` (two shards of
    three samples at 96 px: one shard per node)."""
    return shard_hashes(tiny_dataset)


def shard_hashes(out: Path) -> dict[str, str]:
    """sha256 of each shard tar of a complete dataset (checked against its manifest)."""
    files = {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in (out / "shards").glob("*.tar")}
    manifest = json.loads((out / "manifest.json").read_text())
    assert {Path(s["path"]).name: s["sha256"] for s in manifest["shards"]} == files
    return files


@pytest.fixture
def cluster(monkeypatch):
    """A head node and a worker node of one CPU each, in a private Ray temp folder; afterwards
    no process of it is left and the folder is removed."""
    pytest.importorskip("ray")
    from ray.cluster_utils import Cluster

    root = tempfile.mkdtemp(prefix="bedlamcc-ray-", dir="/tmp")  # short: Ray's socket paths
    monkeypatch.setenv("RAY_TMPDIR", root)
    # a lost node is declared dead after ~2 s of missed health checks (default: ~15 s)
    cluster = Cluster(initialize_head=True, head_node_args={
        "num_cpus": 1, "include_dashboard": False,
        "_system_config": {"health_check_period_ms": 500, "health_check_failure_threshold": 4}})
    try:
        cluster.worker = cluster.add_node(num_cpus=1)
        yield cluster
    finally:
        cluster.shutdown()
        left = wait_for_no_process_using(root)
        subprocess.run(["rm", "-rf", root], check=False)
    assert not left, f"Ray processes left running: {left}"


def wait_for_no_process_using(root: str, timeout_s: float = 20.0) -> list[int]:
    """Pids of processes whose command line names ``root`` once they are gone or ``timeout_s``
    has passed (Ray's worker processes exit shortly after their raylet)."""
    deadline = time.monotonic() + timeout_s
    while True:
        alive = []
        for proc in Path("/proc").iterdir():
            try:
                if proc.name.isdigit() and root.encode() in (proc / "cmdline").read_bytes():
                    alive.append(int(proc.name))
            except OSError:
                pass
        if not alive or time.monotonic() > deadline:
            return alive
        time.sleep(0.2)


def start_generate(cluster, out: Path) -> subprocess.Popen:
    command = [sys.executable, "-m", "bedlamcc.cli", "generate", "--config", "quickstart",
               "--out", str(out), "--quiet", "--executor", "ray", "--address", cluster.address,
               *[a for o in TINY for a in ("--set", o)]]
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def parent_pid(pid: int) -> int:
    return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])


def wait_for_shard_in_progress(run: subprocess.Popen, out: Path, on_node: int | None = None):
    """(partial file, pid) of a shard being rendered (by a worker whose parent is the raylet
    ``on_node``, if given); None if the run ends first."""
    deadline = time.monotonic() + RUN_TIMEOUT_S
    while run.poll() is None and time.monotonic() < deadline:
        for path in (out / "shards").glob(".shard-*"):
            match = PARTIAL.match(path.name)
            if match is None:
                continue
            pid = int(match["pid"])
            try:
                if on_node is None or parent_pid(pid) == on_node:
                    return path, pid
            except (OSError, IndexError):
                pass  # the worker has just ended
        time.sleep(0.01)
    return None


def wait_until_dead(pid: int, timeout_s: float = 10.0) -> None:
    deadline = time.monotonic() + timeout_s
    while Path(f"/proc/{pid}").exists() and time.monotonic() < deadline:
        try:
            if Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z":
                return  # a zombie: dead, not yet reaped by its raylet
        except OSError:
            return
        time.sleep(0.02)
    assert not Path(f"/proc/{pid}").exists(), f"worker {pid} is still alive"


def finish(run: subprocess.Popen) -> tuple[str, str]:
    try:
        stdout, stderr = run.communicate(timeout=RUN_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        run.kill()
        stdout, stderr = run.communicate()
        pytest.fail(f"generate did not finish in {RUN_TIMEOUT_S} s:\n{stdout}\n{stderr}")
    assert run.returncode == 0, f"generate failed:\n{stdout}\n{stderr}"
    return stdout, stderr


def assert_complete_and_identical(out: Path, stdout: str, stderr: str, undisturbed: dict) -> None:
    assert "Traceback" not in stderr and "Traceback" not in stdout, stderr
    assert "Unhandled error" not in stderr, stderr
    assert shard_hashes(out) == undisturbed
    leftovers = sorted(p.name for p in (out / "shards").iterdir() if p.name.startswith("."))
    assert leftovers == [], f"temporaries left in the dataset: {leftovers}"


@requires_bpy
@pytest.mark.render
@pytest.mark.slow  # ~30 s; the lost node (below, in the default run) kills its workers too
def test_a_worker_killed_mid_shard_is_rendered_again_identically(cluster, tmp_path, undisturbed):
    out = tmp_path / "data"
    run = start_generate(cluster, out)
    found = wait_for_shard_in_progress(run, out)
    assert found is not None, "the run ended before any shard was seen in progress"
    partial, pid = found
    os.kill(pid, signal.SIGKILL)  # an external kill of the Ray worker rendering the shard
    wait_until_dead(pid)
    killed_mid_shard = partial.exists()
    stdout, stderr = finish(run)
    assert killed_mid_shard, "the shard was complete before the worker died: no fault injected"
    assert_complete_and_identical(out, stdout, stderr, undisturbed)


def start_with_a_shard_on_the_worker_node(cluster, tmp_path: Path, attempts: int = 3):
    """(run, its output folder, (partial file, pid)) of a run seen rendering a shard on the worker
    node. The head node may render both shards (its worker free again before the worker node's
    has started, as on a loaded machine): such a run must succeed untouched, and another starts."""
    raylet = cluster.worker.all_processes["raylet"][0].process.pid
    for attempt in range(attempts):
        out = tmp_path / f"data-{attempt}"
        run = start_generate(cluster, out)
        found = wait_for_shard_in_progress(run, out, on_node=raylet)
        if found is not None:
            return run, out, found
        finish(run)  # the run ended with no shard on the worker node: it must have succeeded
    pytest.fail(f"no shard was seen in progress on the worker node in {attempts} runs")


@requires_bpy
@pytest.mark.render
def test_a_worker_node_lost_mid_shard_is_rendered_again_identically(cluster, tmp_path, undisturbed):
    run, out, (partial, pid) = start_with_a_shard_on_the_worker_node(cluster, tmp_path)
    cluster.remove_node(cluster.worker, allow_graceful=False)  # SIGKILL of the node's processes
    wait_until_dead(pid)
    lost_mid_shard = partial.exists()
    stdout, stderr = finish(run)
    assert lost_mid_shard, "the shard was complete before the node was lost: no fault injected"
    assert_complete_and_identical(out, stdout, stderr, undisturbed)



@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc (Linux)")
def test_a_zombie_owns_no_temporary(tmp_path):
    """A worker of a lost node dies orphaned and may stay a zombie (its new parent, init,
    reaps it late or, in a container, never): its partial shard is stale."""
    from bedlamcc.atomic import HOST, is_stale, sweep_stale

    child = subprocess.Popen([sys.executable, "-c", "pass"])
    try:
        while Path(f"/proc/{child.pid}/stat").read_text().rpartition(")")[2].split()[0] != "Z":
            time.sleep(0.01)  # exited, not reaped (Popen reaps only on poll/wait)
        partial = tmp_path / f".shard-000000.tar.partial-{HOST}-{child.pid}"
        partial.write_bytes(b"half a shard")
        assert is_stale(partial.name)
        assert sweep_stale(tmp_path) == [partial] and not partial.exists()
        assert not is_stale(f".shard-000000.tar.partial-{HOST}-{os.getpid()}")  # a live owner
    finally:
        child.wait()


def test_a_shard_ray_gives_up_on_is_one_line_naming_the_shard_and_the_way_on():
    ray = pytest.importorskip("ray")
    from bedlamcc.errors import ConfigError, RenderError
    from bedlamcc.executors import _ray_result
    from bedlamcc.shards import plan_shards

    plan = plan_shards(6, 3)[1]

    class FailingRay:
        exceptions = ray.exceptions

        def __init__(self, error):
            self.error = error

        def get(self, ref):
            raise self.error

    for lost in (ray.exceptions.WorkerCrashedError(), ray.exceptions.NodeDiedError("node 1f2e is dead")):
        with pytest.raises(RenderError) as caught:
            _ray_result(FailingRay(lost), None, plan)
        message = str(caught.value)
        assert "\n" not in message and plan.name in message and "run the same command again" in message
    domain = ray.exceptions.RayTaskError("run_shard_task", "Traceback (most recent call last):\n  ...",
                                         ConfigError("shard-000001, sample 4: bad HDRI")).as_instanceof_cause()
    with pytest.raises(ConfigError) as caught:
        _ray_result(FailingRay(domain), None, plan)
    assert str(caught.value) == "shard-000001, sample 4: bad HDRI"  # as the local pool raises it
    bug = ray.exceptions.RayTaskError("run_shard_task", "Traceback ...", KeyError("x")).as_instanceof_cause()
    with pytest.raises(ray.exceptions.RayTaskError):  # a bug keeps its (remote) traceback
        _ray_result(FailingRay(bug), None, plan)
