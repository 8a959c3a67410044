"""torch's intra-op thread count, set for a block or a function and restored afterwards.

Thread count leaks into floating-point results: a matrix product split over two threads sums
in another order than one thread does, so posing a body with 1 or 2 threads differs by ~1e-7 m.
Everything whose bytes land in a dataset (body posing, see ``bedlamcc.bodies.base``) runs under
``torch_threads(LABEL_THREADS)``, which makes it a pure function of its inputs on one machine,
whatever ``OMP_NUM_THREADS``, ``torch.set_num_threads`` or the executor say.
"""
from __future__ import annotations

from contextlib import contextmanager
from typing import Iterator

import torch

LABEL_THREADS = 1
"""Intra-op threads for every computation whose result is stored in a dataset."""


@contextmanager
def torch_threads(count: int) -> Iterator[None]:
    """Run the block (or, used as a decorator, each call) with ``count`` intra-op threads."""
    previous = torch.get_num_threads()
    if previous != count:
        torch.set_num_threads(count)
    try:
        yield
    finally:
        if torch.get_num_threads() != previous:
            torch.set_num_threads(previous)
