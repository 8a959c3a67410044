"""Anny's first-use cache built in ~20 s instead of ~100 s (2 cores).

On a machine without its cache (``ANNY_CACHE_DIR``, default ~/.cache/anny), constructing
``anny.Anny`` parses ~1,100 gzipped text blend shapes (``id dx dy dz`` per line) with
``anny.models.full_model.load_blend_shape``, which converts each line with its own
``torch.as_tensor`` call: 6.9 million calls, ~95 % of the build. :func:`faster_blend_shapes`
swaps in :func:`load_blend_shape`, the same parse by numpy's C text reader (one call per file), for
the duration of the build. Its tensors are bit-identical (tests/test_anny_cache.py compares
both on Anny's own files) and so are the tensors of the cache files. The swap is made only for the Anny
source it was checked against (:data:`CHECKED_SOURCE_SHA256`); any other version builds with
its own parser, untouched.
"""
from __future__ import annotations

import gzip
import hashlib
import inspect
import io
import re
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import torch

CHECKED_SOURCE_SHA256 = "8672c29d9597a9cc84ac221590d13b74cf833b37248e5ae7612aef2c39744f76"
"""sha256 of the source of ``anny.models.full_model.load_blend_shape`` (anny 0.6.2) whose
output :func:`load_blend_shape` reproduces."""


_INTEGER_ID = re.compile(r"^[ \t]*\d+[ \t]", re.MULTILINE)
"""A line that starts with a vertex id in plain decimal digits."""


def load_blend_shape(filename, vertices_count: int, world_transformation, dtype: torch.dtype) -> torch.Tensor:
    """Anny's ``load_blend_shape``: the (vertices_count, 3) offsets of a gzipped text file of
    ``id dx dy dz`` lines (decimetres, vertices not named are 0), in ``dtype``, through
    ``world_transformation``. Each number is parsed to a double and then cast to ``dtype``, as
    Anny's per-line ``torch.as_tensor`` does. A file that is empty, has a line that is not a
    decimal id and three numbers, names a vertex twice or one beyond ``vertices_count`` is
    handed to Anny's own parser (its result, its errors)."""
    with gzip.open(filename, "rt") as archive:
        text = archive.read()
    rows = _id_and_offset_rows(text)
    ids = None if rows is None else rows[:, 0].astype(np.int64)
    if ids is None or np.any(ids >= vertices_count) or len(np.unique(ids)) != len(ids):
        return _anny_loader()(filename, vertices_count, world_transformation, dtype)
    blend_shape = torch.zeros((vertices_count, 3), dtype=dtype)
    blend_shape[torch.from_numpy(ids)] = torch.from_numpy(rows[:, 1:]).to(dtype)
    return world_transformation.apply(blend_shape)


def _id_and_offset_rows(text: str) -> np.ndarray | None:
    """The (N, 4) doubles of ``text``'s N lines when each is a decimal id and three numbers,
    read by numpy's C text reader (CPython's own decimal-to-double conversion); None otherwise."""
    lines = text.splitlines()
    if not lines or len(_INTEGER_ID.findall(text)) != len(lines):
        return None
    try:
        rows = np.loadtxt(io.StringIO(text), dtype=np.float64, ndmin=2, comments=None)
    except ValueError:
        return None
    return rows if rows.shape == (len(lines), 4) else None


_SWAPPED_OUT = []
"""Anny's own ``load_blend_shape`` while :func:`faster_blend_shapes` has swapped it out."""


def _anny_loader():
    """Anny's own ``load_blend_shape``, swapped out or not."""
    from anny.models import full_model

    return _SWAPPED_OUT[-1] if _SWAPPED_OUT else full_model.load_blend_shape


def source_sha256(function) -> str | None:
    """sha256 (hex) of ``function``'s source text; None where the source is not installed."""
    try:
        return hashlib.sha256(inspect.getsource(function).encode()).hexdigest()
    except (OSError, TypeError):
        return None


@contextmanager
def faster_blend_shapes() -> Iterator[bool]:
    """Within the block, Anny builds its blend shapes with :func:`load_blend_shape` when its
    own is the checked source; yields whether it does."""
    from anny.models import full_model

    original = full_model.load_blend_shape
    if source_sha256(original) != CHECKED_SOURCE_SHA256:
        yield False
        return
    _SWAPPED_OUT.append(original)
    full_model.load_blend_shape = load_blend_shape
    try:
        yield True
    finally:
        full_model.load_blend_shape = original
        _SWAPPED_OUT.pop()
