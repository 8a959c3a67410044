"""One writer per shard of a dataset folder (bedlamcc.writers): a live run's shards and config
are its own, a dead run's entry is taken over, disjoint slices of one config write side by side."""
import json
import os
import subprocess
import sys

import pytest

from bedlamcc.atomic import HOST
from bedlamcc.writers import FOLDER, WriterLockError, process_start_ticks, registered_writer


@pytest.fixture
def live_pid():
    """A process that lives for the test (a holder that is not this process)."""
    process = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])
    yield process.pid
    process.kill()
    process.wait()


@pytest.fixture
def dead_pid():
    process = subprocess.Popen([sys.executable, "-c", "pass"])
    process.wait()
    return process.pid


def holder(folder, pid, shards=(0, 10), config="abc", host=HOST, process_start="own"):
    """Write the entry of another run into ``folder``'s writer folder; returns its path."""
    path = folder / FOLDER / f"{host}-{pid}.json"
    path.parent.mkdir(exist_ok=True)
    start = process_start_ticks(pid) if process_start == "own" else process_start
    path.write_text(json.dumps({"host": host, "pid": pid, "shards": list(shards), "config_sha256": config,
                                "started": "2026-12-18 01:00:00", "process_start": start}))
    return path


def test_a_live_writer_of_the_same_shards_is_named_and_nothing_is_registered(tmp_path, live_pid):
    holder(tmp_path, live_pid)
    with pytest.raises(WriterLockError) as caught:
        with registered_writer(tmp_path, (5, 6), "abc"):
            pass
    message = str(caught.value)
    assert f"pid {live_pid} on {HOST} (shards 0:10" in message and "the same shards" in message
    assert "wait for it to end or stop it, or use another --out" in message and "\n" not in message
    assert not (tmp_path / FOLDER / f"{HOST}-{os.getpid()}.json").exists()


def test_a_live_writer_of_another_config_blocks_every_shard(tmp_path, live_pid):
    holder(tmp_path, live_pid, shards=(0, 3))
    with pytest.raises(WriterLockError, match="with another config"):
        with registered_writer(tmp_path, (7, 9), "other"):
            pass


def test_disjoint_slices_of_one_config_write_side_by_side(tmp_path, live_pid):
    holder(tmp_path, live_pid, shards=(0, 5))
    with registered_writer(tmp_path, (5, 10), "abc") as mine:
        assert json.loads(mine.read_text())["shards"] == [5, 10]
    assert not mine.exists()  # removed at the end of the run
    assert (tmp_path / FOLDER / f"{HOST}-{live_pid}.json").exists()


def test_the_entry_of_a_dead_run_is_taken_over(tmp_path, dead_pid):
    stale = holder(tmp_path, dead_pid, process_start=None)
    with registered_writer(tmp_path, (0, 10), "other"):
        assert not stale.exists()


def test_a_reused_pid_is_not_the_old_writer(tmp_path, live_pid):
    stale = holder(tmp_path, live_pid, process_start=process_start_ticks(live_pid) - 1)
    with registered_writer(tmp_path, (0, 10), "abc"):
        assert not stale.exists()


def test_a_writer_on_another_machine_names_the_file_to_delete(tmp_path, dead_pid):
    entry = holder(tmp_path, dead_pid, host="node-7")  # its pid cannot be checked from here
    with pytest.raises(WriterLockError, match=f"pid {dead_pid} on node-7 .*if that run is gone, delete {entry}"):
        with registered_writer(tmp_path, (0, 1), "abc"):
            pass


def test_an_unreadable_entry_is_not_a_writer(tmp_path):
    (tmp_path / FOLDER).mkdir()
    (tmp_path / FOLDER / "junk.json").write_text("{not json")
    with registered_writer(tmp_path, (0, 1), "abc"):
        pass


def test_a_file_system_without_locks_still_registers_and_checks(tmp_path, live_pid, monkeypatch):
    import errno
    import fcntl

    def no_locks(*args):
        raise OSError(errno.ENOLCK, "No locks available")

    monkeypatch.setattr(fcntl, "flock", no_locks)
    with registered_writer(tmp_path, (0, 1), "abc") as mine:
        assert mine.exists()
    holder(tmp_path, live_pid)
    with pytest.raises(WriterLockError):
        with registered_writer(tmp_path, (0, 1), "abc"):
            pass


def test_an_entry_of_another_pid_namespace_is_never_taken_for_dead(tmp_path, dead_pid):
    entry = holder(tmp_path, dead_pid, process_start=None)
    data = json.loads(entry.read_text())
    entry.write_text(json.dumps({**data, "pid_ns": "pid:[1]"}))  # another container on this host
    with pytest.raises(WriterLockError, match=f"pid {dead_pid}"):
        with registered_writer(tmp_path, (0, 1), "abc"):
            pass
