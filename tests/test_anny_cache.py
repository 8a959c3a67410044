"""bedlamcc.bodies.anny_cache: Anny's blend shapes parsed in one numpy conversion per file are
bit-identical to Anny's own per-line parse, odd files go to Anny's parser, and the swap is made
only for the Anny source it was checked against, and undone after the build."""
from __future__ import annotations

import gzip
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

anny = pytest.importorskip("anny")

from anny.models import full_model  # noqa: E402

from bedlamcc.bodies import anny_cache  # noqa: E402

TARGETS = sorted((Path(anny.__file__).parent / "data").rglob("*.target.gz"))
VERTICES = 19158  # Anny's base mesh; every target names vertices below it


def world(dtype=torch.float64):
    """Anny's decimetre-to-metre transform, in ``dtype``."""
    import roma

    return roma.Linear(0.1 * roma.euler_to_rotmat("X", [90], degrees=True, dtype=dtype))[None]


def test_the_checked_source_is_the_installed_one():
    """A new Anny whose parser changed is built by its own parser (see the next tests): this
    test says when that happens, so that the check can be redone for the new version."""
    assert anny_cache.source_sha256(full_model.load_blend_shape) == anny_cache.CHECKED_SOURCE_SHA256


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_blend_shapes_are_bit_identical_to_annys_parse(dtype, monkeypatch):
    assert len(TARGETS) > 1000
    original = full_model.load_blend_shape

    def no_fallback():
        raise AssertionError("an Anny file went to Anny's parser")
    monkeypatch.setattr(anny_cache, "_anny_loader", no_fallback)  # every file below is read by numpy
    for path in [p for p in TARGETS[::60] if gzip.open(p, "rt").read().strip()]:
        ours = anny_cache.load_blend_shape(path, VERTICES, world(dtype), dtype)
        theirs = original(path, VERTICES, world(dtype), dtype)
        assert ours.dtype == theirs.dtype and torch.equal(ours, theirs), path


def write_target(path: Path, text: str) -> Path:
    with gzip.open(path, "wt") as archive:
        archive.write(text)
    return path


def test_a_vertex_named_twice_is_parsed_by_anny(tmp_path):
    path = write_target(tmp_path / "twice.target.gz", "3 0.1 0.2 0.3\n3 0.4 0.5 0.6\n7 1 2 3\n")
    ours = anny_cache.load_blend_shape(path, 10, world(), torch.float64)
    assert torch.equal(ours, full_model.load_blend_shape(path, 10, world(), torch.float64))


@pytest.mark.parametrize("text", ["3 0.1 0.2\n4 5 0.2 0.3 0.4\n", "12 0.1 0.2 0.3\n", "x 1 2 3\n", "\n",
                                  "3.0 1 2 3\n", "nan 1 2 3\n", "3 1 2 3\n\n4 1 2 3\n"])
def test_a_malformed_file_fails_as_in_anny(tmp_path, text):
    path = write_target(tmp_path / "bad.target.gz", text)
    with pytest.raises(Exception) as theirs:
        full_model.load_blend_shape(path, 10, world(), torch.float64)
    with pytest.raises(theirs.type):
        anny_cache.load_blend_shape(path, 10, world(), torch.float64)


def test_the_swap_lasts_the_block_and_is_made_only_for_the_checked_source(monkeypatch):
    original = full_model.load_blend_shape
    with anny_cache.faster_blend_shapes() as swapped:
        assert swapped and full_model.load_blend_shape is anny_cache.load_blend_shape
    assert full_model.load_blend_shape is original
    with pytest.raises(RuntimeError), anny_cache.faster_blend_shapes():
        raise RuntimeError("a build that fails")
    assert full_model.load_blend_shape is original and not hasattr(full_model, "_bedlamcc_original_load_blend_shape")

    def another_version(filename, vertices_count, world_transformation, dtype):
        return np.zeros(1)
    monkeypatch.setattr(full_model, "load_blend_shape", another_version)
    with anny_cache.faster_blend_shapes() as swapped:
        assert not swapped and full_model.load_blend_shape is another_version
    monkeypatch.setattr(full_model, "load_blend_shape", len)  # a builtin: no Python source to check
    with anny_cache.faster_blend_shapes() as swapped:
        assert not swapped


@pytest.mark.slow  # two cache builds from nothing: ~20 s with the swap, ~100 s without
def test_a_cache_built_with_the_swap_holds_the_same_tensors(tmp_path):
    from safetensors.torch import load_file

    build = ("import sys; from bedlamcc.bodies import anny_cache, anny_backend\n"
             "if sys.argv[1] == 'anny': anny_cache.CHECKED_SOURCE_SHA256 = ''\n"
             "anny_backend.load_anny()")
    for name in ("ours", "anny"):
        subprocess.run([sys.executable, "-c", build, name], check=True, capture_output=True,
                       env={**os.environ, "ANNY_CACHE_DIR": str(tmp_path / name)})
    files = sorted((tmp_path / "anny").rglob("*.safetensors"))
    assert files and len(files) == len(list((tmp_path / "ours").rglob("*.safetensors")))
    for theirs_path in files:
        ours = load_file(tmp_path / "ours" / theirs_path.relative_to(tmp_path / "anny"))
        theirs = load_file(theirs_path)
        assert set(ours) == set(theirs)
        for key, tensor in theirs.items():
            assert ours[key].dtype == tensor.dtype and torch.equal(ours[key], tensor), key
