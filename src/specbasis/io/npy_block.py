"""The samples of several ``.npy`` files read into one allocation.

Why: each array numpy allocates is fresh memory, touched page by page (4 KiB each, a
fault per page), unless it is 4 MiB or more: numpy then asks Linux for transparent huge
pages (2 MiB). A hammer test is many files of about 1 MB; read into one block, their
samples fault in huge pages (40 files of 1.2 MB: 36 -> 12 ms on a VM whose faults cost
4 us). The arrays are views of the block, so it lives as long as any of them: it is
meant for files read to be used together (the command line's ``frf FILES``).

Use :func:`one_block` around the reads; :func:`specbasis.io.npy.load_plain` takes its
arrays from the block while one is open, and allocates its own when the block is full.
"""

from __future__ import annotations

import contextlib
import contextvars
from pathlib import Path

import numpy as np

from ..budget import memory_budget

__all__ = ["one_block", "take"]

#: Below this a block gains nothing: numpy's huge-page threshold (4 MiB).
MIN_BLOCK = 1 << 22
#: Each array starts on a cache line, as numpy's own allocations do or better.
ALIGN = 64

_OPEN: contextvars.ContextVar[_Block | None] = contextvars.ContextVar("npy_block",
                                                                     default=None)


class _Block:
    def __init__(self, nbytes: int):
        self.buffer = np.empty(nbytes, dtype=np.uint8)
        self.used = 0

    def take(self, nbytes: int):
        start = -(-self.used // ALIGN) * ALIGN
        if not 0 <= nbytes <= self.buffer.size - start:   # a header's negative claim too
            return None
        self.used = start + nbytes
        return self.buffer[start:start + nbytes]


@contextlib.contextmanager
def one_block(paths):
    """Within the context, ``.npy`` files are read into one block sized for ``paths``.

    Parameters
    ----------
    paths : sequence of str or os.PathLike
        The files about to be read; the ``.npy`` ones (by suffix) size the block, from
        their sizes on disk (an upper bound on their samples).

    Notes
    -----
    No block is made below :data:`MIN_BLOCK` bytes in all, or above the memory budget
    (:func:`specbasis.budget.memory_budget`, the limit of one allocation): then each
    file's array is its own, as without the context. A file that grew since gets its
    own too. Each file's claims are checked as always, before anything is read.
    """
    total = 0
    for path in paths:
        path = Path(path)
        if path.suffix.lower() == ".npy":
            with contextlib.suppress(OSError):   # the reader reports a missing file
                total += path.stat().st_size + ALIGN
    if not MIN_BLOCK <= total <= memory_budget():
        yield
        return
    token = _OPEN.set(_Block(total))
    try:
        yield
    finally:
        _OPEN.reset(token)


def take(nbytes: int) -> np.ndarray | None:
    """``nbytes`` bytes (uint8, writable) of the open block, or None (none open, or full)."""
    block = _OPEN.get()
    return None if block is None else block.take(nbytes)
