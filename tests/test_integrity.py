"""Data integrity: shards of another config are never kept, verify checks every sample cheaply
and names extra members and repeated keys, temporaries of dead processes are swept."""
import io
import json
import subprocess
import sys
import tarfile
from pathlib import Path

import numpy as np
import pytest

from bedlamcc.atomic import HOST, is_stale, sweep_stale, temp_path
from bedlamcc.cli import main as bedlamcc_main
from bedlamcc.config.dataset import config_sha256, load_config
from bedlamcc.generation import pending_shards
from bedlamcc.scratch import PREFIX, sweep_dead_runs
from bedlamcc.shards import ShardWriter, encode_png, file_sha256, plan_shards
from tests.helpers import fake_sample_files, requires_bpy, write_fake_dataset

# --- config hash in the shard records ----------------------------------------------------------

def write_shard(folder, index, config_hash):
    writer = ShardWriter(folder / "shards" / f"shard-{index:06d}.tar", config_sha256=config_hash)
    writer.write(f"{index:09d}", fake_sample_files(index), "train")
    return writer.close(index)


def test_a_shard_of_another_config_is_redone_with_a_note(tmp_path):
    (tmp_path / "shards").mkdir()
    wanted = config_sha256(load_config("quickstart", ["num_samples=3", "shard_size=1"]))
    other = config_sha256(load_config("quickstart", ["num_samples=3", "shard_size=1", "render.samples=2"]))
    write_shard(tmp_path, 0, wanted)
    write_shard(tmp_path, 1, other)
    write_shard(tmp_path, 2, None)  # a record of before config hashes: unknown config
    pending, note = pending_shards(tmp_path, plan_shards(3, 1), wanted)
    assert [p.name for p in pending] == ["shard-000001", "shard-000002"]
    assert "2 shard(s) were made from another config" in note and "shard-000001, shard-000002" in note
    assert json.loads((tmp_path / "shards" / "shard-000000.json").read_text())["config_sha256"] == wanted


def test_verify_flags_a_shard_of_another_config(tmp_path, capsys):
    folder = write_fake_dataset(tmp_path / "data")
    manifest = json.loads((folder / "manifest.json").read_text())
    manifest["config_sha256"] = "a" * 64
    (folder / "manifest.json").write_text(json.dumps(manifest))
    assert bedlamcc_main(["verify", str(folder)]) == 1
    assert "made from config None, the manifest's is aaaa" in capsys.readouterr().out


# --- verify: cheap checks on every sample, extra members, repeated keys -------------------------

def rewrite_member(folder, shard, edit):
    """Rewrite ``shard``'s members with ``edit(members) -> members`` ((name, bytes) pairs) and
    keep the manifest's sha256 in step, so that only the edit is wrong."""
    path = folder / "shards" / f"shard-{shard:06d}.tar"
    with tarfile.open(path) as tar:
        members = [(m.name, tar.extractfile(m).read()) for m in tar.getmembers()]
    with tarfile.open(path, "w") as tar:
        for name, data in edit(members):
            info = tarfile.TarInfo(name)
            info.size = len(data)
            tar.addfile(info, io.BytesIO(data))
    manifest = json.loads((folder / "manifest.json").read_text())
    manifest["shards"][shard]["sha256"] = file_sha256(path)
    (folder / "manifest.json").write_text(json.dumps(manifest))


def verify_output(folder, capsys, *args) -> str:
    assert bedlamcc_main(["verify", str(folder), *args]) == 1
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    return captured.out


def test_an_empty_mask_is_caught_on_an_unchecked_sample(tmp_path, capsys):
    folder = write_fake_dataset(tmp_path / "data")
    empty = encode_png(np.zeros((24, 32), np.uint8))
    rewrite_member(folder, 0, lambda ms: [(n, empty if n == "000000001.seg.png" else d) for n, d in ms])
    out = verify_output(folder, capsys)  # default --mask-every 10: sample 1 gets no mesh check
    assert "sample 000000001: bbox [1, 2, 10, 12] is not the person mask's box None (the mask is empty)" in out
    assert "depth > 0 on 90 pixel(s) off the mask" in out


def test_a_depth_hole_on_the_mask_is_caught(tmp_path, capsys):
    folder = write_fake_dataset(tmp_path / "data")
    from bedlamcc.shards import encode_depth_exr
    from tests.helpers import fake_images

    _, depth, _ = fake_images(2)
    depth[5, 5] = 0.0
    rewrite_member(folder, 0, lambda ms: [(n, encode_depth_exr(depth) if n == "000000002.depth.exr" else d)
                                          for n, d in ms])
    assert "sample 000000002: depth > 0 on 0 pixel(s) off the mask and not > 0 on 1 of the mask's 90" in \
        verify_output(folder, capsys)


def test_an_extra_member_is_flagged(tmp_path, capsys):
    folder = write_fake_dataset(tmp_path / "data")
    rewrite_member(folder, 1, lambda ms: [*ms[:5], ("000000003.txt", b"hello"), *ms[5:]])
    assert "sample 000000003: unexpected file(s) ['000000003.txt']" in verify_output(folder, capsys)


def test_a_duplicate_key_is_named(tmp_path, capsys):
    folder = write_fake_dataset(tmp_path / "data")
    rewrite_member(folder, 0, lambda ms: [*ms[:10], *ms[:5]])  # samples 0, 1, 0 instead of 0, 1, 2
    out = verify_output(folder, capsys)
    assert "duplicate key 000000000 at position 2 (first at position 0; expected 000000002 here)" in out


def test_a_member_repeated_in_a_row_is_named(tmp_path, capsys):
    folder = write_fake_dataset(tmp_path / "data")
    rewrite_member(folder, 0, lambda ms: [ms[0], ms[0], *ms[1:]])
    assert "member 000000000.png appears twice in a row" in verify_output(folder, capsys)


# --- temporaries of dead processes --------------------------------------------------------------

@pytest.fixture(scope="module")
def dead_pid():
    """The pid of a process that has exited."""
    process = subprocess.Popen([sys.executable, "-c", "pass"])
    process.wait()
    return process.pid


def test_stale_temporaries_of_dead_processes_are_swept(tmp_path, dead_pid):
    names = {f".manifest.json.tmp-{HOST}-{dead_pid}": True,       # dead here: swept
             f".shard-000001.tar.partial-{HOST}-{dead_pid}": True,
             f".manifest.json.tmp{dead_pid}": True,               # an older version's name
             ".shard-000002.tar.partial": True,
             temp_path(tmp_path / "live.json").name: False,        # this process: kept
             f".x.tmp-elsewhere-{dead_pid}": False,               # another machine's: kept
             "shard-000000.tar": False, ".hidden": False}
    for name in names:
        (tmp_path / name).write_bytes(b"x")
    assert {p.name for p in sweep_stale(tmp_path)} == {n for n, stale in names.items() if stale}
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(n for n, stale in names.items() if not stale)
    assert not is_stale("manifest.json")


def test_scratch_folders_of_dead_runs_are_swept(tmp_path, dead_pid):
    import os

    dead, live, foreign = (tmp_path / f"{PREFIX}{HOST}-{dead_pid}", tmp_path / f"{PREFIX}{HOST}-{os.getpid()}",
                           tmp_path / f"{PREFIX}elsewhere-{dead_pid}")
    for folder in (dead, live, foreign):
        (folder / "worker-1" / "blender_abc").mkdir(parents=True)
    assert sweep_dead_runs(tmp_path) == [dead]
    assert not dead.exists() and live.exists() and foreign.exists()


ENTER_SCRATCH = """
import os, sys, tempfile
from bedlamcc.scratch import enter_process_scratch
folder = enter_process_scratch()
assert enter_process_scratch() == folder  # once
tempfile.mkdtemp(prefix="bedlamcc-render-")  # what a killed renderer leaves
print(folder)
sys.stdout.flush()
if sys.argv[1] == "killed":
    os._exit(0)  # no atexit, as when Ray kills its worker
"""


@pytest.mark.parametrize("ending", ["exits", "killed"])
def test_a_ray_workers_scratch_folder_goes_however_the_worker_ends(tmp_path, ending):
    import os

    done = subprocess.run([sys.executable, "-c", ENTER_SCRATCH, ending], env=dict(os.environ, TMPDIR=str(tmp_path)),
                          capture_output=True, text=True, check=True)
    folder = Path(done.stdout.strip())
    assert folder.parent == tmp_path and folder.name.startswith(PREFIX)
    if ending == "killed":
        assert any(folder.glob("bedlamcc-render-*"))  # left behind, then swept by the next run
        assert sweep_dead_runs(tmp_path) == [folder]
    assert os.listdir(tmp_path) == []


# --- real runs: Ctrl-C, clean-up, resume, device check (subprocesses with bpy) ------------------

SMALL = ["--set", "render.resolution=[48, 48]", "--set", "render.samples=2", "--set", "shard_size=2",
         "--set", "camera.distance.far=[1.2, 3.0]"]


def run_generate(out, tmp, *args, **popen):
    """``bedlamcc generate`` on quickstart in a subprocess with its own TMPDIR (a Popen)."""
    import os

    env = dict(os.environ, TMPDIR=str(tmp), OMP_NUM_THREADS="1")
    command = [sys.executable, "-m", "bedlamcc.cli", "generate", "--config", "quickstart", "--out", str(out),
               "--quiet", *SMALL, *args]
    return subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **popen)


def _interactive_sigint() -> None:
    """In the child before exec: SIGINT unblocked and at its default, as a terminal's Ctrl-C
    finds a command. A test process may hold SIGINT blocked or ignored (earlier tests' Ray or
    worker pools, a runner started in the background by a non-interactive shell), and children
    inherit both, so the signal would never arrive."""
    import signal

    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def interrupted_run(root, dead_pid, count: int):
    """``bedlamcc generate`` of ``count`` samples (2 per shard) on 2 workers in ``root``, with a
    killed run's leftovers planted, and Ctrl-C as soon as its first shard lands. Returns the
    output and temp folders, the stale files, the finished process and its stderr."""
    import os
    import signal
    import time

    out, tmp = root / "out", root / "tmp"
    (out / "shards").mkdir(parents=True)
    tmp.mkdir()
    stale = [out / f".dataset.yaml.tmp-{HOST}-{dead_pid}", out / "shards" / f".shard-000003.tar.partial-{HOST}-{dead_pid}"]
    for path in stale:
        path.write_bytes(b"left by a killed run")
    (tmp / f"{PREFIX}{HOST}-{dead_pid}" / "worker-7" / "blender_x").mkdir(parents=True)
    process = run_generate(out, tmp, "--num-samples", str(count), "--workers", "2", start_new_session=True,
                           preexec_fn=_interactive_sigint)
    deadline = time.monotonic() + 240
    while not list((out / "shards").glob("shard-*.json")) and time.monotonic() < deadline:
        time.sleep(0.2)
    os.killpg(process.pid, signal.SIGINT)  # what Ctrl-C does: the whole process group
    _, err = process.communicate(timeout=120)
    return out, tmp, stale, process, err


@pytest.mark.render
@requires_bpy
def test_ctrl_c_is_one_line_cleans_up_and_resumes(tmp_path, dead_pid):
    import os

    # The signal must land while shards are still being rendered: here ~30 samples per worker
    # are left when the first shard lands. A machine fast enough to finish all 64 before the
    # signal arrives (exit 0: nothing interrupted, nothing to test) runs it again with 320.
    for count in (64, 320):
        out, tmp, stale, process, err = interrupted_run(tmp_path / str(count), dead_pid, count)
        if process.returncode != 0:
            break
    lines = err.splitlines()
    assert process.returncode == 130 and "Traceback" not in err, err
    assert len(lines) == 1 and lines[0].startswith("bedlamcc generate: error: interrupted: "), err
    assert "shard(s) complete" in lines[0] and "run the same command again to resume" in lines[0]
    assert os.listdir(tmp) == []  # torch's compiler cache too is kept out of TMPDIR
    assert not any(p.exists() for p in stale)
    assert not [p for p in (out / "shards").iterdir() if p.name.startswith(".")], "partials of the killed workers"

    done = {p.name for p in (out / "shards").glob("shard-*.json")}
    resumed = run_generate(out, tmp, "--num-samples", str(count), "--workers", "2")
    stdout, err = resumed.communicate(timeout=600)
    assert resumed.returncode == 0, err
    assert f"({len(done)} already complete)" in stdout and "manifest:" in stdout
    assert os.listdir(tmp) == []


@pytest.mark.render
@requires_bpy
def test_resume_redoes_the_shards_of_another_config(tmp_path, capsys):
    out = tmp_path / "out"
    base = ["generate", "--config", "quickstart", "--out", str(out), "--quiet", "--num-samples", "4", *SMALL]
    assert bedlamcc_main(base) == 0
    (out / "dataset.yaml").unlink()  # the one guard against mixing configs, gone
    assert bedlamcc_main([*base, "--set", "render.samples=1"]) == 0
    summary = capsys.readouterr().out
    assert "2 shard(s) were made from another config" in summary and "rendered 4 samples" in summary
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["config"]["render"]["samples"] == 1
    assert {s["config_sha256"] for s in manifest["shards"]} == {manifest["config_sha256"]}
    assert bedlamcc_main(["verify", str(out)]) == 0


@pytest.mark.render
@requires_bpy
def test_a_gpu_render_without_a_gpu_is_one_line(tmp_path):
    process = run_generate(tmp_path / "out", tmp_path, "--num-samples", "1", "--set", "render.device=gpu")
    _, err = process.communicate(timeout=300)
    if process.returncode == 0:
        pytest.skip("this machine has a GPU Cycles can use")
    lines = err.splitlines()
    assert process.returncode == 2 and "Traceback" not in err, err
    assert lines == ["bedlamcc generate: error: render.device is 'gpu' but Cycles finds no GPU "
                     "(OptiX/CUDA/HIP/oneAPI/Metal)"], err
