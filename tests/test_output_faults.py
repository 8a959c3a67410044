"""Faults of the machine and of neighbours during ``bedlamcc generate``: a disk that fills
mid-shard, a complete dataset on a read-only file system, and a second run on the same ``--out``
while the first renders. Each is one line and no traceback; nothing complete is lost.

The full disk and the read-only folder are real: a small tmpfs and a read-only bind mount, made
where this process may mount (root, or a user namespace); elsewhere those two tests skip."""
import json
import os
import signal
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import pytest

from bedlamcc.atomic import HOST
from bedlamcc.cli import main as bedlamcc_main
from bedlamcc.config.dataset import config_sha256, load_config
from bedlamcc.generation import GenerateSummary
from bedlamcc.writers import FOLDER
from tests.helpers import requires_bpy

SMALL = ["--set", "render.resolution=[48, 48]", "--set", "render.samples=2", "--set", "shard_size=2",
         "--set", "camera.distance.far=[1.2, 3.0]"]


def generate_argv(out, num_samples, *extra):
    return ["generate", "--config", "quickstart", "--out", str(out), "--quiet", "--num-samples",
            str(num_samples), *SMALL, *extra]


def run_cli(capsys, argv):
    code = bedlamcc_main(list(map(str, argv)))
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err, captured.err
    return code, captured


def _mount(*args) -> bool:
    return subprocess.run(["mount", *args], capture_output=True).returncode == 0


@contextmanager
def tmpfs(folder: Path, size: str):
    folder.mkdir()
    if not _mount("-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)):
        pytest.skip("cannot mount a tmpfs here (needs root or CAP_SYS_ADMIN)")
    try:
        yield folder
    finally:
        subprocess.run(["umount", "-l", str(folder)], check=False)


@contextmanager
def read_only_view(source: Path, view: Path):
    view.mkdir()
    if not (_mount("--bind", str(source), str(view)) and _mount("-o", "remount,bind,ro", str(view))):
        subprocess.run(["umount", str(view)], capture_output=True)
        pytest.skip("cannot make a read-only bind mount here (needs root or CAP_SYS_ADMIN)")
    try:
        yield view
    finally:
        subprocess.run(["umount", "-l", str(view)], check=False)


def snapshot(folder: Path) -> dict:
    """Every file under ``folder`` with its inode, size and modification time (but the writer
    registry, which a run on a writable folder enters and leaves)."""
    return {str(p.relative_to(folder)): (p.stat().st_ino, p.stat().st_size, p.stat().st_mtime_ns)
            for p in sorted(folder.rglob("*")) if FOLDER not in p.relative_to(folder).parts}


def test_the_summary_of_an_unfinished_whole_run_does_not_speak_of_slices(tmp_path):
    whole = GenerateSummary(tmp_path, 5, 2, 4, 1.0, 0.5, complete_shards=3)
    assert "slice" not in whole.text() and "3 of 5 shard(s) complete; run the same command again" in whole.text()
    sliced = GenerateSummary(tmp_path, 5, 2, 4, 1.0, 0.5, sliced=True)
    assert "slice done; run `bedlamcc merge`" in sliced.text()


@pytest.mark.render
@requires_bpy
def test_a_disk_that_fills_mid_shard_is_one_line_and_the_run_resumes(tmp_path, capsys):
    with tmpfs(tmp_path / "disk", "1200k") as disk:  # topology and two shards of 2 samples fit
        out = disk / "d"
        code, captured = run_cli(capsys, generate_argv(out, 10))
        lines = captured.err.strip().splitlines()
        assert code == 2 and len(lines) == 1, captured.err
        assert lines[0].startswith(f"bedlamcc generate: error: the disk of {out} is full (No space left on device")
        assert "2 of 5 shard(s) complete and kept" in lines[0] and "the 6 samples left need about" in lines[0]
        assert "run the same command again to resume" in lines[0]
        assert not [p for p in (out / "shards").iterdir() if p.name.startswith(".")], "partial shard left"
        assert bedlamcc_main(["verify", str(out)]) == 1  # incomplete, but every complete shard checks
        subprocess.run(["mount", "-o", "remount,size=4m", str(disk)], check=True)
        code, captured = run_cli(capsys, generate_argv(out, 10))
        assert code == 0 and "(2 already complete)" in captured.out and "manifest:" in captured.out
        assert bedlamcc_main(["verify", str(out)]) == 0


@pytest.mark.render
@requires_bpy
def test_a_complete_dataset_is_rerun_without_a_write_even_read_only(tmp_path, capsys):
    out = tmp_path / "d"
    assert run_cli(capsys, generate_argv(out, 4))[0] == 0
    before = snapshot(out)
    code, captured = run_cli(capsys, generate_argv(out, 4))
    assert code == 0 and "(2 already complete)" in captured.out
    assert snapshot(out) == before  # not one file rewritten (topology, config, manifest)
    with read_only_view(out, tmp_path / "view") as view:
        code, captured = run_cli(capsys, generate_argv(view, 4))
        assert code == 0 and "is read-only (Read-only file system) and complete: nothing to render" in captured.out
        assert f"manifest: {view / 'manifest.json'}" in captured.out
        code, captured = run_cli(capsys, generate_argv(view, 6))
        assert code == 2 and captured.err.strip() == (
            f"bedlamcc generate: error: {view} cannot be written (Read-only file system) and holds 4 of "
            f"the 6 samples asked for; make it writable or use another --out")
    assert snapshot(out) == before


@pytest.mark.render
@requires_bpy
def test_a_second_run_on_a_folder_being_written_is_refused_and_a_killed_holder_is_taken_over(tmp_path, capsys):
    out = tmp_path / "d"
    first = subprocess.Popen([sys.executable, "-m", "bedlamcc.cli", *generate_argv(out, 200)],
                             env=dict(os.environ, OMP_NUM_THREADS="1"), stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    entry = out / FOLDER / f"{HOST}-{first.pid}.json"
    config = out / "dataset.yaml"  # written just after the entry: wait for both
    deadline = time.monotonic() + 240
    while not (entry.exists() and config.exists()) and time.monotonic() < deadline and first.poll() is None:
        time.sleep(0.2)
    try:
        assert entry.exists() and config.exists(), "the first run never registered and wrote its config"
        stored = config.read_bytes()
        code, captured = run_cli(capsys, generate_argv(out, 200))
        assert code == 2 and len(captured.err.strip().splitlines()) == 1
        assert f"the same shards, by pid {first.pid} on {HOST} (shards 0:100" in captured.err
        code, captured = run_cli(capsys, generate_argv(out, 200, "--set", "render.samples=1"))
        assert code == 2 and f"with another config, by pid {first.pid}" in captured.err
        assert (out / "dataset.yaml").read_bytes() == stored  # the first run's folder is untouched
    finally:
        first.send_signal(signal.SIGKILL)
        first.wait()
    assert entry.exists()  # a SIGKILL leaves the entry behind: stale, taken over below
    code, captured = run_cli(capsys, generate_argv(out, 200, "--shard-range", "0:1"))
    assert code == 0 and "slice done" in captured.out and not entry.exists()
    assert json.loads((out / "shards" / "shard-000000.json").read_text())["config_sha256"] == config_sha256(
        load_config("quickstart", ["num_samples=200", "render.resolution=[48, 48]", "render.samples=2",
                                   "shard_size=2", "camera.distance.far=[1.2, 3.0]"]))
