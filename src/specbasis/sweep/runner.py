"""Running a sweep: chunks of lines, serially or on an executor, its progress, BLAS threads.

SuperLU and LAPACK release the GIL, so a ``ThreadPoolExecutor`` runs chunks of
lines in parallel; BLAS is then held to one thread per worker
(:func:`one_blas_thread`, with ``threadpoolctl`` from the ``parallel`` extra).
A ``dask.distributed.Client`` (or anything with ``submit`` and ``gather``) runs
them on a cluster, the shared plan shipped once.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
from collections.abc import Callable

import numpy as np

from .. import progress
from ..errors import SpecbasisError

__all__ = ["Progress", "Runner", "executor_kind", "one_blas_thread", "split_lines"]


def executor_kind(executor) -> str:
    """``"serial"``, ``"futures"`` or ``"dask"`` for ``executor``; refuses anything else."""
    if executor is None:
        return "serial"
    if isinstance(executor, cf.Executor):
        return "futures"
    try:  # a dask.distributed.Client, when dask is installed
        from distributed import Client
    except ImportError:
        pass
    else:
        if isinstance(executor, Client):
            return "dask"
    if callable(getattr(executor, "submit", None)) and callable(getattr(executor, "gather", None)):
        return "dask"  # duck-typed: submit(fn, *args) -> future, gather(future) -> result
    raise SpecbasisError(
        f"executor: expected None, a concurrent.futures.Executor or a "
        f"dask.distributed.Client (anything with submit and gather), got "
        f"{type(executor).__name__}"
    )


class Progress:
    """The sweep's step in :mod:`specbasis.progress`: its stage, then its lines.

    ``mode`` is the sweep's ``progress=``: None shows it on the display that is on
    (the command line's) or else on a terminal once it has taken 2 s, True always,
    False never. Nothing is entered until the first report; :meth:`close` ends it.
    """

    def __init__(self, mode: bool | None):
        self.mode = mode
        self._exit: contextlib.ExitStack | None = None
        self._step: progress.Step | None = None

    def _current(self, name: str, total: int | None) -> progress.Step:
        if self._step is None:
            self._exit = contextlib.ExitStack()
            self._exit.enter_context(progress.shown(self.mode))
            self._step = self._exit.enter_context(
                progress.step(name, total, unit="lines" if total is not None else ""))
        return self._step

    def update(self, label: str, done: int, total: int) -> None:
        step = self._current(label, total)
        step.unit = "lines"
        step.update(done, total=total, name=label)

    def stage(self, text: str) -> None:
        step = self._current(text, None)
        step.total = None
        step.update(0, name=text)

    def close(self) -> None:
        if self._exit is not None:
            self._exit.close()
        self._exit = self._step = None


class Runner:
    """Maps a chunk function over chunks of line indices, serially or on an executor."""

    def __init__(self, executor, kind: str, bar: Progress):
        self.executor = executor
        self.kind = kind
        self.bar = bar

    def map(self, fn: Callable, shared, chunks: list[np.ndarray], label: str, total: int,
            done: int = 0):
        """[fn(shared, chunk) for chunk in chunks], in order; ``done`` lines precede them."""
        out = [None] * len(chunks)
        self.bar.update(label, done, total)
        if self.kind == "serial":
            for k, chunk in enumerate(chunks):
                out[k] = fn(shared, chunk)
                done += chunk.size
                self.bar.update(label, done, total)
            return out
        with one_blas_thread():
            return self._map_parallel(fn, shared, chunks, label, total, done, out)

    def _map_parallel(self, fn, shared, chunks, label, total, done, out):
        if self.kind == "futures":
            futures = {self.executor.submit(fn, shared, chunk): k for k, chunk in enumerate(chunks)}
            try:
                for fut in cf.as_completed(futures):
                    k = futures[fut]
                    out[k] = fut.result()
                    done += chunks[k].size
                    self.bar.update(label, done, total)
            except BaseException:
                for fut in futures:
                    fut.cancel()
                raise
            return out
        # dask: ship the shared data once, then one task per chunk.
        client = self.executor
        scatter = getattr(client, "scatter", None)
        handle = scatter(shared, broadcast=True) if callable(scatter) else shared
        futures = [client.submit(fn, handle, chunk) for chunk in chunks]
        try:
            for k, fut in enumerate(futures):
                out[k] = client.gather(fut)
                done += chunks[k].size
                self.bar.update(label, done, total)
        except BaseException:
            for fut in futures:
                cancel = getattr(fut, "cancel", None)
                if callable(cancel):
                    cancel()
            raise
        return out


def one_blas_thread():
    """Limit BLAS to one thread (exact sparse sweeps, and chunks run in parallel threads),
    if threadpoolctl is installed; else a no-op context.

    SuperLU calls BLAS on small supernodes, where a multithreaded OpenBLAS only spins.
    Measured on 2 cores, 1e5-DOF frame: a serial exact sweep was as fast with one BLAS
    thread (2.2 s/line against 2.6); ThreadPoolExecutor(2) ran 0.6-0.8x the serial speed
    with OpenBLAS' default threads and 1.3-1.7x with one; and with another process busy on
    one of the cores, default-threaded lines slowed from 1.8 s to 35 s. Process-based dask
    workers already start with OPENBLAS_NUM_THREADS=1.
    """
    global _CONTROLLER
    if _CONTROLLER is None:
        try:
            from threadpoolctl import ThreadpoolController
        except ImportError:
            _CONTROLLER = False
        else:
            _CONTROLLER = ThreadpoolController()  # scans the loaded libraries once
    if _CONTROLLER is False:
        return contextlib.nullcontext()
    return _CONTROLLER.limit(limits=1, user_api="blas")


_CONTROLLER = None


def split_lines(lines: np.ndarray, size: int) -> list[np.ndarray]:
    """``lines`` in consecutive chunks of at most ``size``."""
    return [lines[i : i + size] for i in range(0, lines.size, size)]


