"""Timing shared by the benchmark scripts (``from _timing import best_time``; a script's
folder is on ``sys.path`` when it runs)."""

from __future__ import annotations

import time


def best_time(fn, repeat: int):
    """``(seconds, result)``: the fastest of ``repeat`` calls of ``fn()`` (the least disturbed
    by other load on a shared machine), and what the last call returned."""
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out
