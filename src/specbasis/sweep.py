"""Band FRF sweeps of (large) models at chosen coordinates.

The receptance at ``R`` coordinates of a model of order ``L`` is the RR block
of ``Z(omega)^{-1}``, ``Z = K + iD + i omega C - omega^2 M`` (paper, Eqs.
(25)-(32)). Two engines compute it, always by solving the full system for the
``R`` unit-force columns ``E`` and never by inverting a partition:

``"exact"``
    One LU factorisation of ``Z(omega)`` per frequency line. Dense models use
    a batched LAPACK solve; sparse models a SuperLU factorisation of the
    complex CSC impedance. What does not change from line to line is set up
    once: the union sparsity pattern of K, M, C and D (per line only the data
    array is refilled) and a fill-reducing ordering, taken from the first
    line's minimum-degree factorisation and applied by pre-permuting the
    pattern, so later lines skip the ordering step (``permc_spec="NATURAL"``).
    Measured per line (factor + 20 solves) on the 1e5-DOF frame
    (benchmarks/bench_factorisations.py): 1.65 s, against 1.72 s with the
    minimum-degree ordering recomputed per line and 4.2 s with scipy's default
    COLAMD (the previous implementation); MKL PARDISO on both cores took
    1.23 s and UMFPACK 5.5 s, so SuperLU stays (no optional solver).
``"modal"``
    A Galerkin (Ritz) reduced model on a basis ``V`` of modes and
    Krylov vectors; per line only a small dense system is solved,
    ``X_R = E^T V (V^T Z V)^{-1} V^T E``. It handles non-proportional
    viscous and hysteretic damping, and comes with an error estimate that
    drives the size of the basis (see :func:`run_sweep`, Notes).

``"auto"`` picks between them (see :data:`AUTO_RULE`).

Frequency lines are processed in chunks, serially or through a
``concurrent.futures.Executor`` or a ``dask.distributed.Client``; a light
progress line on stderr reports long sweeps. SuperLU and LAPACK release the
GIL, so a ``ThreadPoolExecutor`` runs lines in parallel; BLAS is then held to
one thread per worker if ``threadpoolctl`` is installed (the ``parallel``
extra), else set ``OPENBLAS_NUM_THREADS=1`` — multithreaded BLAS under each
worker made a 2-thread sweep slower than the serial one.

Conventions: ``omega`` in rad/s; receptance (displacement per unit force),
complex, shape ``(n_freq, R, R)``; ``H[f, i, j]`` is the response at
``coordinates[i]`` to a unit force at ``coordinates[j]``.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import math
import sys
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ._validate import choice
from .errors import SpecbasisError

__all__ = ["AUTO_RULE", "METHODS", "SweepResult", "SweepWarning", "run_sweep"]

#: FRF methods accepted by :meth:`specbasis.System.frf` and ``frf_sweep``.
METHODS = ("auto", "exact", "modal")

#: The rule ``method="auto"`` applies (measured in benchmarks/bench_condense_speed.py).
AUTO_RULE = (
    "exact for dense models, for sparse models of order L < 5000, for fewer than "
    "max(30, R) frequency lines, or when R > L / 20; otherwise modal, abandoned for exact "
    "(noted in SweepResult.notes, no warning) if it cannot reach rtol or if its set-up "
    "passes half the estimated time of the exact sweep"
)
# Measured break-even (lines at which the modal set-up costs as much as the exact sweep;
# grid_frame, R = 20, 14 modes in the band, 2 shared cores, noisy): undamped ~25 lines at
# 2.6e3 DOFs, 15-45 at 5e3-1e4, 6-7 at 2e4-1e5; with a 300-DOF non-proportional loss
# patch 2-4x more (20 at 2e4, 12 at 4e4, 17 at 1e5). Below 5000 DOFs both take seconds
# and the exact result is preferred; the budget below guards the cases that do not pay.
_AUTO_MIN_ORDER = 5000
_AUTO_MIN_LINES = 30
_AUTO_MAX_R_FRACTION = 1 / 20
# "auto" abandons the modal set-up once it has cost this fraction of the estimated exact
# sweep, so a model on which modal does not pay costs at most ~1.5x the exact sweep.
_AUTO_BUDGET = 0.5
# One exact line (complex LU + R solves) costs about this many real factorisations of
# K - sigma M (measured: 2.1 on the 1e5-DOF frame, 2.3 on a 1e4-DOF one).
_EXACT_LINE_PER_FACTOR = 2.0

_EPS = np.finfo(float).eps
# A line whose estimated condition number ||Z||_inf ||Z^-1||_inf exceeds this has fewer
# than about one correct digit: the impedance is singular to working precision there.
_COND_LIMIT = 0.1 / _EPS
# Lines whose first (cheap) condition estimate is within this factor of the limit get one
# more solve to sharpen it (Hager's step).
_SUSPECT = 1e-3
# Threshold partial pivoting of SuperLU: prefer the diagonal (Z is complex symmetric, so the
# symmetric ordering stays good) unless it is 10x smaller than the column's largest entry.
_DIAG_PIVOT = 0.1
# A progress line appears (progress=None) once a sweep has run this long on a terminal.
_PROGRESS_AFTER = 2.0
# A candidate basis vector whose M-norm after deflation is below drop_tol(rtol) times its
# norm before is dropped. The Galerkin receptance at the coordinates is stationary (its
# error is quadratic in the error of the basis), so a direction of relative size tau left
# out changes it by about tau^2 times the resonant amplification (<= 1e3 for 0.1 % damping):
# tau = 1e-2 sqrt(rtol) keeps that 10^-1 rtol. Measured on the 1e5-DOF hysteretic frame:
# 1e-8 -> 345 vectors, 1e-5 -> 244, the same 6.4e-8 error.
def _drop_tol(rtol: float) -> float:
    return 1e-2 * math.sqrt(rtol)

# Per-line changes below this are rounding, not truncation: they say nothing about the rate.
_CHANGE_FLOOR = 1e-11
# Dense models above this order keep BLAS' own threads (large LAPACK calls gain from them).
_DENSE_THREADED_MIN = 1000
# Sparse models up to this order use a dense symmetric eigensolver for the modes.
_DENSE_EIG_MAX = 1500
_MAX_LEVELS = 12


class SweepWarning(UserWarning):
    """A requested sweep method could not deliver its accuracy and another was used."""


@dataclass(frozen=True)
class SweepResult:
    """Result of :meth:`specbasis.System.frf_sweep`.

    Attributes
    ----------
    H : numpy.ndarray, complex, shape (n_freq, R, R)
        Receptance (displacement per unit force) at the coordinates.
    method : str
        Engine that produced ``H``: ``"exact"`` or ``"modal"``.
    requested : str
        The ``method`` argument (``"auto"``, ``"exact"`` or ``"modal"``).
    error_estimate : float or None
        Modal: estimated maximum over the lines of the relative error
        ``||H_f - H_f^exact||_F / ||H_f^exact||_F`` caused by the reduction
        (rounding in an exact solve, about ``cond(Z) * eps``, is not
        included). None for exact sweeps.
    line_errors : numpy.ndarray, shape (n_freq,), or None
        Modal: the same estimate per line. None for exact sweeps.
    n_modes : int
        Undamped modes in the modal basis (0 for exact sweeps).
    basis_size : int
        Columns of the modal basis ``V`` (0 for exact sweeps).
    timings : dict of str to float
        Wall-clock seconds per stage (keys depend on the engine; always
        ``"total"``).
    notes : tuple of str
        Decisions taken on the way (auto choice, fall-back), for logs.
    """

    H: np.ndarray
    method: str
    requested: str
    error_estimate: float | None = None
    line_errors: np.ndarray | None = None
    n_modes: int = 0
    basis_size: int = 0
    timings: dict = field(default_factory=dict)
    notes: tuple = ()


# =========================================================================== entry point


def run_sweep(
    system,
    w: np.ndarray,
    coords: np.ndarray,
    method: str = "auto",
    *,
    rtol: float = 1e-6,
    executor=None,
    progress: bool | None = None,
    chunk_size: int | None = None,
    cutoff: float = 2.0,
    max_basis: int | None = None,
) -> SweepResult:
    """Receptance at ``coords`` over the lines ``w``; the engine behind ``System.frf``.

    Parameters
    ----------
    system : specbasis.System
        The model (dense or sparse).
    w : numpy.ndarray, shape (n_freq,)
        Validated angular frequencies in rad/s.
    coords : numpy.ndarray of int, shape (R,)
        Validated, distinct zero-based coordinates.
    method : {"auto", "exact", "modal"}
        Engine; see the module docstring and :data:`AUTO_RULE`.
    rtol : float
        Modal: target for the estimated relative error of every line,
        ``0 < rtol < 1``. The basis grows until the estimate is below it;
        if it cannot, the sweep falls back to ``"exact"`` with a
        :class:`SweepWarning`.
    executor : None, concurrent.futures.Executor or dask.distributed.Client
        Runs the chunks of frequency lines; None runs them in this thread.
        Results are reassembled in line order.
    progress : bool or None
        Progress line on stderr: None shows it only on a terminal and only
        once the sweep has taken longer than 2 s; True always; False never.
    chunk_size : int, optional
        Frequency lines per chunk (default: about 64 chunks for exact
        sweeps, 64 lines per chunk for the reduced solves of modal ones).
    cutoff : float
        Modal: modes with natural frequencies up to ``cutoff * max|omega|``
        enter the basis, ``1 < cutoff < 100``. Default 2: each Krylov block
        then cuts the error by a factor of 100-300 (measured), so three
        blocks reach 1e-6-1e-8. The eigensolver dominates the set-up on large
        models and its cost grows with the number of modes; on the 1e5-DOF
        frame ``cutoff=1.5`` was 15 % faster, but its per-line estimate fell
        up to 100x below the true error at some lines, against < 10x at 2.
    max_basis : int, optional
        Modal: largest basis allowed before falling back to exact (default
        ``min(1000, max(60, L // 4))``).

    Returns
    -------
    SweepResult

    Raises
    ------
    SpecbasisError
        Bad ``method``, ``rtol``, ``executor``, ``progress``, ``chunk_size``,
        ``cutoff`` or ``max_basis``; or the impedance is singular to working
        precision at a line: an exactly singular factor, a non-finite
        result, or an estimated condition number ``||Z||_inf ||Z^-1||_inf``
        above ``0.1 / eps`` (fewer than one correct digit). In practice: an
        undamped model exactly at a natural frequency, or a model with
        rigid-body modes at 0 rad/s. The message names the first such line,
        ``omega[f] = ... rad/s``. ``||Z^-1||_inf`` is estimated from below:
        exact engines from ``X_RR``, a fixed random right-hand side and, near
        the limit, one step of Hager's estimator; the modal engine of an
        undamped model from its Ritz pairs (damped ones from ``X_RR``).

    Notes
    -----
    **Modal basis.** With ``s = -(max|omega| / 2)^2 < 0`` the shifted stiffness
    ``S = K - s M`` is positive definite even for free-free models (singular
    ``K``), so its real sparse LU never meets a zero pivot. ``V`` holds

    1. the undamped modes with ``omega_r <= cutoff * max|omega|`` (shift-invert
       Lanczos, ``eigsh(K, M=M, sigma=s)``, on ``S``; their number is counted
       first from the inertia of ``K - (cutoff max|omega|)^2 M``);
    2. block 0: ``S^{-1} E`` (the static, or residual-flexibility, vectors of
       the unit forces) and, for damped models, ``S^{-1} C Phi`` and
       ``S^{-1} D Phi`` (the directions in which non-proportional damping
       couples the modes; for proportional damping they lie in span(Phi) and
       are dropped);
    3. block j+1: ``S^{-1} M B_j`` (and ``S^{-1} C B_j``, ``S^{-1} D B_j``),

    each block M-orthogonalised against the basis (block Gram-Schmidt,
    twice), linearly dependent directions dropped. These are the terms of the
    expansion ``Z^{-1} = sum_k (S^{-1} dZ)^k S^{-1}``, ``dZ = S - Z``, so the
    reduced model matches ever more moments of the receptance at ``s``, and
    the modes take care of the resonances. Its matrices ``V^T (M, K, C, D) V``
    are small and dense.

    **Error estimate.** Let ``H^(l)`` be the reduced receptance with blocks
    0..l-1 and ``d_l(f) = ||H^(l)_f - H^(l-1)_f||_F / ||H^(l)_f||_F`` the
    change the last block made at line f. The error of ``H^(l-1)`` is
    close to ``d_l`` (the next block removes most of it), and the blocks
    reduce the error geometrically, so the estimate of the error of the
    returned ``H^(l)`` is ``d_l(f) * rho``, where ``rho`` is the largest
    observed per-line ratio ``d_l / d_(l-1)`` (the slowest rate seen;
    capped at 1; lines whose change is at rounding level, < 1e-11, are left
    out). It needs three blocks at least. The rate is measured on probe
    lines (band ends, lines next to each in-band resonance and evenly spread
    ones); the final estimate is evaluated at every line, and blocks are
    added until it is below ``rtol``. It is an a-posteriori estimate, not a
    bound: it assumes the geometric convergence it measures. Against exact
    sweeps (tests/test_sweep.py, benchmarks/bench_condense_speed.py) the
    estimated maximum was 1.1-1.9x the true maximum error; per line it
    was never below a tenth of the true error where that exceeds 1e-9.
    Rounding in the solves (~1e-11 here; ``cond(Z) eps`` in general) is not
    part of it. If the estimate cannot be brought below ``rtol`` within
    ``max_basis`` vectors (e.g. non-proportional damping spread over the
    whole model, or many modes below the cut-off), the sweep falls back to
    the exact engine with a :class:`SweepWarning`.
    """
    t_start = time.perf_counter()
    method = check_method(method)
    rtol = _check_rtol(rtol)
    cutoff = _check_cutoff(cutoff)
    progress = _check_progress(progress)
    kind = _executor_kind(executor)
    chunk_size = _check_chunk_size(chunk_size)
    ops = _Operators.from_system(system)
    max_basis = _check_max_basis(max_basis, ops.n)
    bar = _Progress(progress)
    notes: list[str] = []
    run = _Runner(executor, kind, bar)

    chosen = method
    if method == "auto":
        chosen, why = _auto_choice(ops, w.size, coords.size)
        notes.append(f"auto: {chosen} ({why})")
    # One BLAS thread unless the model is large and dense. SuperLU gains nothing from more
    # (see _one_blas_thread); the Lanczos and block operations of the modal sweep gain a
    # little on an idle machine (eigsh for 57 modes of the 1e5-DOF frame: 7.3 s with two
    # OpenBLAS threads, 8.6-9.3 s with one; whole modal sweep of a 4e4-DOF frame: 5.1-6.3 s
    # against 5.6-5.8 s), but multithreaded BLAS collapses when other processes share the
    # cores (a modal test case went from 1 s to 29 s), so robustness wins.
    limit = ops.sparse or ops.n <= _DENSE_THREADED_MIN
    with _one_blas_thread() if limit else contextlib.nullcontext():
        return _run(ops, w, coords, method, chosen, rtol, cutoff, max_basis, run, chunk_size,
                    bar, notes, t_start)


def _run(ops, w, coords, method, chosen, rtol, cutoff, max_basis, run, chunk_size, bar, notes,
         t_start) -> SweepResult:
    try:
        if chosen == "modal":
            budget = _AUTO_BUDGET if method == "auto" else None
            result = _modal_sweep(ops, w, coords, rtol, cutoff, max_basis, run, chunk_size,
                                  budget)
            if isinstance(result, str):
                message = (
                    f"method: the modal sweep {result}; falling back to the exact sweep "
                    f"(requested method {method!r})"
                )
                # "auto" promised the better engine, not modal: no warning, just a note.
                if method == "modal":
                    warnings.warn(message, SweepWarning, stacklevel=4)
                notes.append(message)
            else:
                H, info = result
                info["timings"]["total"] = time.perf_counter() - t_start
                return SweepResult(H=H, method="modal", requested=method, notes=tuple(notes),
                                   **info)
        H, timings = _exact_sweep(ops, w, coords, run, chunk_size)
    finally:
        bar.close()
    timings["total"] = time.perf_counter() - t_start
    return SweepResult(H=H, method="exact", requested=method, timings=timings,
                       notes=tuple(notes))


def _auto_choice(ops, n_freq: int, R: int) -> tuple[str, str]:
    if not ops.sparse:
        return "exact", "dense model"
    if ops.n < _AUTO_MIN_ORDER:
        return "exact", f"sparse model of order {ops.n} < {_AUTO_MIN_ORDER}"
    if n_freq < max(_AUTO_MIN_LINES, R):
        return "exact", f"{n_freq} lines < max({_AUTO_MIN_LINES}, R = {R})"
    if R > _AUTO_MAX_R_FRACTION * ops.n:
        return "exact", f"R = {R} coordinates > L / 20"
    return "modal", f"sparse model of order {ops.n}, {n_freq} lines, R = {R}"


# =========================================================================== validation


def check_method(method) -> str:
    """Return ``method`` if it names an FRF engine, else raise naming the choices."""
    return choice("method", method, METHODS, "FRF method")


def _check_rtol(rtol) -> float:
    try:
        value = float(rtol)
    except (TypeError, ValueError):
        value = math.nan
    if isinstance(rtol, bool) or not (0.0 < value < 1.0):
        raise SpecbasisError(
            f"rtol: expected a relative tolerance 0 < rtol < 1 (e.g. 1e-6), got {rtol!r}"
        )
    return value


def _check_cutoff(cutoff) -> float:
    try:
        value = float(cutoff)
    except (TypeError, ValueError):
        value = math.nan
    if isinstance(cutoff, bool) or not (1.0 < value < 100.0):
        raise SpecbasisError(
            "cutoff: expected the ratio 1 < cutoff < 100 of the highest modal frequency in "
            f"the basis to the highest line (default 2), got {cutoff!r}"
        )
    return value


def _check_progress(progress):
    if progress is None or isinstance(progress, bool):
        return progress
    raise SpecbasisError(
        f"progress: expected None (automatic), True or False, got {progress!r}"
    )


def _check_chunk_size(chunk_size):
    if chunk_size is None:
        return None
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, (int, np.integer)) or (
        chunk_size < 1
    ):
        raise SpecbasisError(
            f"chunk_size: expected a positive integer number of lines per chunk, got "
            f"{chunk_size!r}"
        )
    return int(chunk_size)


def _check_max_basis(max_basis, n: int) -> int:
    if max_basis is None:
        return int(min(1000, max(60, n // 4)))
    if isinstance(max_basis, bool) or not isinstance(max_basis, (int, np.integer)) or (
        max_basis < 1
    ):
        raise SpecbasisError(
            f"max_basis: expected a positive integer number of basis vectors, got {max_basis!r}"
        )
    return int(max_basis)


def _executor_kind(executor) -> str:
    if executor is None:
        return "serial"
    if isinstance(executor, cf.Executor):
        return "futures"
    try:  # a dask.distributed.Client, when dask is installed
        from distributed import Client
    except ImportError:
        Client = None
    if Client is not None and isinstance(executor, Client):
        return "dask"
    if callable(getattr(executor, "submit", None)) and callable(getattr(executor, "gather", None)):
        return "dask"  # duck-typed: submit(fn, *args) -> future, gather(future) -> result
    raise SpecbasisError(
        f"executor: expected None, a concurrent.futures.Executor or a "
        f"dask.distributed.Client (anything with submit and gather), got "
        f"{type(executor).__name__}"
    )


# =========================================================================== execution


class _Progress:
    """One self-overwriting stderr line, updated per chunk."""

    def __init__(self, mode: bool | None):
        self.mode = mode
        self.t0 = time.perf_counter()
        self.shown = False
        self.width = 0

    def _enabled(self) -> bool:
        if self.mode is False:
            return False
        if self.mode is True:
            return True
        stream = sys.stderr
        tty = bool(getattr(stream, "isatty", lambda: False)())
        return tty and time.perf_counter() - self.t0 >= _PROGRESS_AFTER

    def update(self, label: str, done: int, total: int) -> None:
        if not self._enabled():
            return
        elapsed = time.perf_counter() - self.t0
        text = f"specbasis {label}: {done}/{total} lines ({100 * done / max(total, 1):.0f} %)"
        text += f", {elapsed:.1f} s"
        if 0 < done < total:
            text += f", about {elapsed * (total - done) / done:.0f} s left"
        pad = max(0, self.width - len(text))
        sys.stderr.write("\r" + text + " " * pad)
        sys.stderr.flush()
        self.width = len(text)
        self.shown = True

    def stage(self, text: str) -> None:
        if not self._enabled():
            return
        text = f"specbasis {text}"
        sys.stderr.write("\r" + text + " " * max(0, self.width - len(text)))
        sys.stderr.flush()
        self.width = len(text)
        self.shown = True

    def close(self) -> None:
        if self.shown:
            sys.stderr.write("\n")
            sys.stderr.flush()
            self.shown = False


class _Runner:
    """Maps a chunk function over chunks of line indices, serially or on an executor."""

    def __init__(self, executor, kind: str, bar: _Progress):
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
        with _one_blas_thread():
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


def _one_blas_thread():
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


def _chunks(lines: np.ndarray, size: int) -> list[np.ndarray]:
    return [lines[i : i + size] for i in range(0, lines.size, size)]


# =========================================================================== model data


@dataclass
class _Operators:
    """The model's matrices, as the engines use them.

    Sparse ones are CSC, what SuperLU takes; products with blocks of 100 vectors were also
    2-6x faster than with CSR (1e5-DOF frame, C- or Fortran-ordered blocks).
    """

    M: object
    K: object
    C: object
    D: object
    n: int
    sparse: bool
    # Row sums of |K|, |M|, |C|, |D|: ||Z(omega)||_inf <= max(rK + rD + w rC + w^2 rM).
    rows: tuple

    @classmethod
    def from_system(cls, system) -> _Operators:
        sparse = system.is_sparse

        def conv(a):
            if a is None:
                return None
            return sp.csc_array(a, dtype=float) if sparse else np.asarray(a, dtype=float)

        mats = [conv(a) for a in (system.M, system.K, system.C, system.D)]
        rows = tuple(
            None if a is None else np.asarray(abs(a).sum(axis=1)).ravel() for a in mats
        )
        return cls(*mats, n=system.n, sparse=sparse, rows=rows)

    def znorm(self, w: np.ndarray) -> np.ndarray:
        """Upper bound of ``||Z(omega)||_inf`` per line, shape (n_freq,)."""
        rM, rK, rC, rD = self.rows
        base = rK if rD is None else rK + rD
        out = np.empty(w.size)
        for f, wf in enumerate(w):
            row = base + (wf * wf) * rM
            if rC is not None:
                row = row + abs(wf) * rC
            out[f] = row.max()
        return out


def _singular(w: np.ndarray, f: int, detail: str = "") -> SpecbasisError:
    return SpecbasisError(
        f"omega: the impedance K + iD + i omega C - omega^2 M is singular at omega[{f}] = "
        f"{w[f]:.6g} rad/s, so the receptance does not exist there{detail}; drop that "
        "frequency line (at 0 rad/s: the model has rigid-body modes or no static stiffness; "
        "elsewhere: an undamped model exactly at a natural frequency)"
    )


def _check_conditioning(H, znorm, w, lines, inv_norm=None):
    """Raise for the first line whose estimated condition number says 'singular'.

    ``cond = ||Z||_inf * max(||X_RR||_inf, inv_norm)`` is a lower estimate of
    ``||Z||_inf ||Z^-1||_inf``; ``inv_norm`` (per line) is a further lower bound of
    ``||Z^-1||_inf`` when the engine has one (exact: ``||Z^-1 b||_inf`` for a random
    ``b`` with ``||b||_inf = 1``, which sees a near-null mode even if the coordinates
    do not; modal: from the Ritz values). Above 0.1/eps the line has less than one
    correct digit.
    """
    bad = ~np.isfinite(H).all(axis=(1, 2))
    if bad.any():
        raise _singular(w, int(lines[np.flatnonzero(bad)[0]]))
    inv = np.abs(H).sum(axis=2).max(axis=1)
    if inv_norm is not None:
        inv = np.maximum(inv, inv_norm)
    cond = znorm * inv
    over = ~(cond <= _COND_LIMIT)
    if over.any():
        k = int(np.flatnonzero(over)[0])
        raise _singular(
            w, int(lines[k]),
            f" to working precision (estimated condition number {cond[k]:.2g} > 0.1/eps)",
        )


def _hager_step(solve, x: np.ndarray) -> float:
    """One step of Hager's estimator: ``||Z^-1 sign(x)||_inf`` for ``x = Z^-1 b``.

    Near a singular line ``x`` is dominated by the near-null mode phi, so
    ``sign(x) ~ sign(phi)`` and the result is close to ``max|phi| sum|phi| / gap =
    ||Z^-1||_inf`` (Z is symmetric), where ``||Z^-1 b||_inf`` alone can be ~sqrt(n) low.
    """
    xi = np.sign(x.real) + 0.0j
    xi[xi == 0] = 1.0
    return float(np.abs(solve(xi)).max())


def _probe_vector(n: int) -> np.ndarray:
    """Fixed random right-hand side b, ||b||_inf = 1 (for the condition estimate)."""
    b = np.random.default_rng(20240601).uniform(-1.0, 1.0, n)
    return b / np.abs(b).max()


def _unit_forces(n: int, coords: np.ndarray, rows: np.ndarray | None = None, dtype=complex):
    E = np.zeros((n, coords.size), dtype=dtype)
    E[coords if rows is None else rows, np.arange(coords.size)] = 1.0
    return E


# =========================================================================== exact engine


def _exact_sweep(ops: _Operators, w, coords, run: _Runner, chunk_size):
    t0 = time.perf_counter()
    n_freq = w.size
    lines = np.arange(n_freq)
    if chunk_size is None:
        chunk_size = max(1, math.ceil(n_freq / 64))
    if not ops.sparse:
        # Bound the (chunk, n, n) complex impedance stack to about 256 MB.
        cap = max(1, int(2**28 // (16 * ops.n * ops.n)))
        plan = _DensePlan(ops, w, coords)
        chunks = _chunks(lines, min(chunk_size, cap))
        parts = run.map(_dense_chunk, plan, chunks, "exact sweep", n_freq)
        timings = {"lines": time.perf_counter() - t0}
        return np.concatenate(parts, axis=0), timings
    plan = _SparsePlan(ops, w, coords)
    H = np.empty((n_freq, coords.size, coords.size), dtype=complex)
    with _one_blas_thread():
        # The first line fixes the fill-reducing ordering (and is solved on the way).
        H[0] = plan.first_line()
        t1 = time.perf_counter()
        rest = lines[1:]
        if rest.size:
            parts = run.map(_sparse_chunk, plan, _chunks(rest, chunk_size), "exact sweep",
                            n_freq, done=1)
            H[1:] = np.concatenate(parts, axis=0)
        else:
            run.bar.update("exact sweep", 1, n_freq)
    timings = {"ordering": t1 - t0, "lines": time.perf_counter() - t1}
    return H, timings


class _DensePlan:
    def __init__(self, ops, w, coords):
        self.ops = ops
        self.w = w
        self.coords = coords


def _dense_chunk(plan: _DensePlan, lines: np.ndarray) -> np.ndarray:
    ops, w, coords = plan.ops, plan.w, plan.coords
    wl = w[lines]
    Z = ops.K[None, :, :] - (wl**2)[:, None, None] * ops.M[None, :, :]
    Z = Z.astype(complex)
    if ops.D is not None:
        Z += 1j * ops.D[None, :, :]
    if ops.C is not None:
        Z += 1j * wl[:, None, None] * ops.C[None, :, :]
    R = coords.size
    E = _unit_forces(ops.n, coords)
    B = np.concatenate([E, _probe_vector(ops.n)[:, None]], axis=1)
    # LU without pivot-size checks silently returns garbage for a singular static
    # stiffness (rounding makes the zero pivot tiny, not 0), so test the 0 rad/s lines.
    for k in np.flatnonzero(wl == 0):
        if np.linalg.cond(Z[k]) > 1.0 / (ops.n * _EPS):
            raise _singular(w, int(lines[k]))
    try:
        X = np.linalg.solve(Z, np.broadcast_to(B, (wl.size, *B.shape)))
    except np.linalg.LinAlgError:
        raise _singular(w, int(lines[_first_singular(Z)])) from None
    H = np.ascontiguousarray(X[:, coords, :R])
    znorm = ops.znorm(wl)
    inv = np.maximum(np.abs(X[:, :, R]).max(axis=1), np.abs(H).sum(axis=2).max(axis=1))
    for k in np.flatnonzero(znorm * inv > _SUSPECT * _COND_LIMIT):
        inv[k] = max(inv[k], _hager_step(lambda v, k=k: np.linalg.solve(Z[k], v), X[k, :, R]))
    _check_conditioning(H, znorm, w, lines, inv)
    return H


def _first_singular(Z: np.ndarray) -> int:
    # Error path only: find which line numpy's batched solve stopped at.
    for f in range(Z.shape[0]):
        try:
            np.linalg.solve(Z[f], np.eye(Z.shape[1]))
        except np.linalg.LinAlgError:
            return f
    return 0


class _SparsePlan:
    """Everything an exact sparse line needs that does not depend on the line.

    The union pattern of K, M, C, D (plus the diagonal) is assembled once in
    CSC; each matrix is stored as a data array on that pattern, so the
    impedance of a line is one linear combination of data arrays. After the
    first line the pattern is symmetrically permuted by the fill-reducing
    ordering SuperLU chose for it, and later lines factorise the permuted
    matrix with ``permc_spec="NATURAL"``.
    """

    def __init__(self, ops: _Operators, w, coords):
        self.w = w
        self.coords = coords
        self.n = n = ops.n
        mats = {"K": ops.K, "M": ops.M, "C": ops.C, "D": ops.D}
        present = {k: v for k, v in mats.items() if v is not None}
        union = sp.csc_array(sp.eye_array(n, format="csc"))
        for a in present.values():
            union = union + abs(a)
        union = sp.csc_array(union)
        union.sum_duplicates()
        union.sort_indices()
        self.indptr = union.indptr
        self.indices = union.indices
        keys = _keys(union)
        self.data = {}
        for name, a in present.items():
            a = sp.csc_array(a, copy=True)
            a.sum_duplicates()
            a.eliminate_zeros()  # stored zeros are not in the union pattern
            a.sort_indices()
            d = np.zeros(keys.size)
            d[np.searchsorted(keys, _keys(a))] = a.data
            self.data[name] = d
        self.znorm = ops.znorm(w)
        self.rows = coords  # rows of the coordinates in the (permuted) system
        self.b = _probe_vector(n)

    def values(self, wf: float) -> np.ndarray:
        d = self.data
        z = (d["K"] - wf * wf * d["M"]).astype(complex)
        if "D" in d:
            z += 1j * d["D"]
        if "C" in d:
            z += (1j * wf) * d["C"]
        return z

    def matrix(self, wf: float) -> sp.csc_array:
        return sp.csc_array((self.values(wf), self.indices, self.indptr), shape=(self.n, self.n))

    def factor(self, f: int, permc_spec: str):
        Z = self.matrix(self.w[f])
        try:
            lu = spla.splu(Z, permc_spec=permc_spec, diag_pivot_thresh=_DIAG_PIVOT,
                           options={"SymmetricMode": True})
        except RuntimeError:
            raise _singular(self.w, f) from None
        # At 0 rad/s a rigid-body mode makes the static stiffness singular, but rounding
        # leaves a pivot of noise level that splu accepts; elsewhere an exactly singular
        # line is reported by splu and a nearly singular one by the condition check.
        if self.w[f] == 0:
            piv = np.abs(lu.U.diagonal())
            if piv.min() <= 1e3 * _EPS * piv.max():
                raise _singular(self.w, f)
        return lu

    def solve(self, lu, znorm: float) -> tuple[np.ndarray, float]:
        """H (R, R) at the coordinates and a lower estimate of ||Z^-1||_inf."""
        R = self.coords.size
        B = np.empty((self.n, R + 1), dtype=complex)
        B[:, :R] = _unit_forces(self.n, self.coords, self.rows)
        B[:, R] = self.b
        X = lu.solve(B)
        H = X[self.rows, :R]
        inv = max(float(np.abs(X[:, R]).max()), float(np.abs(H).sum(axis=1).max()))
        if znorm * inv > _SUSPECT * _COND_LIMIT:
            inv = max(inv, _hager_step(lambda v: lu.solve(v), X[:, R]))
        return H, inv

    def first_line(self) -> np.ndarray:
        lu = self.factor(0, "MMD_AT_PLUS_A")
        H, inv = self.solve(lu, self.znorm[0])
        _check_conditioning(H[None], self.znorm[:1], self.w, np.array([0]), np.array([inv]))
        # Z Pc = Z[:, q] with q = argsort(perm_c): factorising Z[q][:, q] with the natural
        # order reproduces this fill-in without recomputing the ordering at every line.
        q = np.argsort(lu.perm_c)
        nnz = self.indices.size
        marker = sp.csc_array((np.arange(1, nnz + 1, dtype=float), self.indices, self.indptr),
                              shape=(self.n, self.n))
        permuted = sp.csc_array(marker[q][:, q])
        permuted.sort_indices()
        take = permuted.data.astype(np.int64) - 1
        self.indptr = permuted.indptr
        self.indices = permuted.indices
        self.data = {k: v[take] for k, v in self.data.items()}
        qinv = np.empty_like(q)
        qinv[q] = np.arange(q.size)
        self.rows = qinv[self.coords]
        self.b = self.b[q]
        return H


def _keys(a: sp.csc_array) -> np.ndarray:
    cols = np.repeat(np.arange(a.shape[1], dtype=np.int64), np.diff(a.indptr))
    return cols * a.shape[0] + a.indices.astype(np.int64)


def _sparse_chunk(plan: _SparsePlan, lines: np.ndarray) -> np.ndarray:
    R = plan.coords.size
    H = np.empty((lines.size, R, R), dtype=complex)
    inv = np.empty(lines.size)
    for k, f in enumerate(lines):
        H[k], inv[k] = plan.solve(plan.factor(int(f), "NATURAL"), plan.znorm[f])
    _check_conditioning(H, plan.znorm[lines], plan.w, lines, inv)
    return H


# =========================================================================== modal engine


class _Basis:
    """M-orthonormal basis V, grown block by block, with its reduced matrices."""

    def __init__(self, ops: _Operators, drop_tol: float):
        self.ops = ops
        self.drop_tol = drop_tol
        self.V = np.empty((ops.n, 0))
        self.red = {k: np.empty((0, 0)) for k in ("M", "K", "C", "D")
                    if getattr(ops, k) is not None}
        self.levels: list[int] = []

    @property
    def size(self) -> int:
        return self.V.shape[1]

    def _deflate(self, X):
        M = self.ops.M
        for _ in range(2):  # block Gram-Schmidt twice: once is not enough in floating point
            if self.size:
                X = X - self.V @ (self.V.T @ (M @ X))
        return X

    def add(self, X: np.ndarray) -> int:
        """M-orthogonalise the columns of X against V, drop dependent ones, append the rest."""
        M = self.ops.M
        X = np.array(X, dtype=float)
        norms = np.sqrt(np.maximum(np.einsum("ij,ij->j", X, M @ X), 0.0))
        keep = norms > 0
        if not keep.any():
            self.levels.append(self.size)
            return 0
        X = X[:, keep] / norms[keep]
        X = self._deflate(X)
        Q = _svqb(X, M, self.drop_tol)
        if Q.shape[1]:
            # A second pass restores orthogonality lost in the Gram eigen-decomposition.
            Q = _svqb(self._deflate(Q), M, 0.5)
        if Q.shape[1] == 0:
            self.levels.append(self.size)
            return 0
        old = self.V
        for k, red in self.red.items():
            AQ = getattr(self.ops, k) @ Q
            cross = old.T @ AQ
            corner = Q.T @ AQ
            corner = 0.5 * (corner + corner.T)
            self.red[k] = np.block([[red, cross], [cross.T, corner]])
        self.V = np.concatenate([old, Q], axis=1)
        self.levels.append(self.size)
        return Q.shape[1]


def _svqb(X: np.ndarray, M, tol: float) -> np.ndarray:
    """M-orthonormalise the columns of X (Gram eigen-decomposition), dropping those with
    relative M-norm below ``tol``; the columns of X have M-norm <= 1 on entry."""
    if X.shape[1] == 0:
        return X
    G = X.T @ (M @ X)
    G = 0.5 * (G + G.T)
    s, U = np.linalg.eigh(G)
    keep = s > tol * tol
    return X @ (U[:, keep] / np.sqrt(s[keep]))


class _Factor:
    """Real factorisation of the shifted stiffness S = K - sigma M, with .solve(B)."""

    def __init__(self, S, sparse: bool):
        self.sparse = sparse
        if sparse:
            with _one_blas_thread():  # see _one_blas_thread: SuperLU's BLAS calls are small
                self.lu = spla.splu(sp.csc_array(S), permc_spec="MMD_AT_PLUS_A",
                                    diag_pivot_thresh=_DIAG_PIVOT,
                                    options={"SymmetricMode": True})
        else:
            self.lu = sla.lu_factor(S, check_finite=False)

    def solve(self, B: np.ndarray) -> np.ndarray:
        B = np.asarray(B, dtype=float)
        if self.sparse:
            with _one_blas_thread():
                return self.lu.solve(B)
        return sla.lu_solve(self.lu, B, check_finite=False)


def _count_below(ops: _Operators, lam: float) -> int | None:
    """Number of eigenvalues of K psi = mu M psi below lam, from Sylvester's inertia.

    SuperLU in symmetric mode without pivoting factorises P A P^T = L U with a unit
    lower L, so U's diagonal is the D of an LDL^T: its negative entries count the
    negative eigenvalues of K - lam M. None when pivoting happened (no count then).
    """
    A = sp.csc_array(ops.K - lam * ops.M)
    for _ in range(3):
        try:
            with _one_blas_thread():
                lu = spla.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                               options={"SymmetricMode": True})
        except RuntimeError:  # lam hit an eigenvalue: nudge it
            lam *= 1 + 1e-7
            A = sp.csc_array(ops.K - lam * ops.M)
            continue
        if not np.array_equal(lu.perm_r, lu.perm_c):
            return None
        return int((lu.U.diagonal() < 0).sum())
    return None


def _modes(ops: _Operators, fac: _Factor, sigma: float, lam_cut: float, max_modes: int):
    """Undamped modes with eigenvalue <= lam_cut, M-orthonormal, ascending; or a reason."""
    n = ops.n
    if not ops.sparse or n <= _DENSE_EIG_MAX:
        K = ops.K.toarray() if ops.sparse else ops.K
        M = ops.M.toarray() if ops.sparse else ops.M
        try:
            lam, phi = sla.eigh(K, M, subset_by_value=(-np.inf, lam_cut))
        except np.linalg.LinAlgError:
            return "could not solve the undamped eigenproblem (is M positive definite?)"
        if lam.size > max_modes:
            return f"needs {lam.size} modes below the cut-off, more than max_basis allows"
        return lam, phi
    count = _count_below(ops, lam_cut)
    k = 20 if count is None else count + 6
    if k > max_modes:
        return (f"needs {count} modes below the cut-off {math.sqrt(lam_cut):.4g} rad/s, "
                f"more than max_basis = {max_modes} allows")
    OPinv = spla.LinearOperator((n, n), matvec=lambda x: fac.solve(np.ravel(x)), dtype=float)
    v0 = np.random.default_rng(0).standard_normal(n)  # reproducible Lanczos start
    while True:
        k = min(k, n - 2)
        try:
            lam, phi = spla.eigsh(ops.K, k=k, M=ops.M, sigma=sigma, which="LM", OPinv=OPinv,
                                  v0=v0)
        except spla.ArpackError as exc:
            return f"eigensolver failed ({exc})"
        order = np.argsort(lam)
        lam, phi = lam[order], phi[:, order]
        if lam[-1] > lam_cut or k >= n - 2:
            break
        if k >= max_modes:  # all k found modes are below the cut-off: there are more
            return f"needs more than {k} modes below the cut-off, more than max_basis allows"
        k = min(max_modes, int(1.5 * k) + 10)
    keep = lam <= lam_cut
    return lam[keep], phi[:, keep]


def _probe_lines(w: np.ndarray, wn: np.ndarray, limit: int = 96) -> np.ndarray:
    """Lines on which the basis is judged while it grows: all of them for short sweeps;
    else the band ends, the two lines around each in-band natural frequency and 32 spread."""
    L = w.size
    if L <= limit:
        return np.arange(L)
    order = np.argsort(w)
    ws = w[order]
    picks = [order[0], order[-1]]
    picks += list(order[np.linspace(0, L - 1, 32).round().astype(int)])
    for x in wn:
        if ws[0] <= x <= ws[-1]:
            j = int(np.searchsorted(ws, x))
            picks += [order[max(j - 1, 0)], order[min(j, L - 1)]]
    return np.unique(np.asarray(picks, dtype=int))


class _Reduced:
    """The reduced model, shipped to the chunk workers of the final pass."""

    def __init__(self, basis: _Basis, coords, w, levels: Sequence[int], znorm):
        self.red = dict(basis.red)
        self.Er = basis.V[coords, :]  # (R, m): E^T V
        self.w = w
        self.levels = tuple(levels)
        self.znorm = znorm
        self.inv_norm = _ritz_inverse_norms(basis, w)


def _ritz_inverse_norms(basis: _Basis, w: np.ndarray) -> np.ndarray | None:
    """Undamped models: lower estimate of ||Z(omega)^-1||_inf per line from the Ritz pairs.

    Near an undamped natural frequency ``Z^-1 ~ phi phi^T / (theta - omega^2)``, whose
    inf-norm is ``max|phi| sum|phi| / |theta - omega^2|`` (M-normalised Ritz vector phi
    and value theta of the reduced model). Damped models are not singular at omega > 0
    unless a mode escapes all damping; they rely on ||X_RR|| alone.
    """
    if "C" in basis.red or "D" in basis.red:
        return None
    theta, U = sla.eigh(basis.red["K"], basis.red["M"])
    w2 = w * w
    lo, hi = w2.min(), w2.max()
    near = (theta >= lo - 1e-6 * hi) & (theta <= hi * (1 + 1e-6))
    if not near.any():
        return np.zeros(w.size)
    phi = basis.V @ U[:, near]
    scale = np.abs(phi).max(axis=0) * np.abs(phi).sum(axis=0)
    gap = np.abs(theta[near][None, :] - w2[:, None])
    with np.errstate(divide="ignore"):
        return (scale[None, :] / gap).max(axis=1)


def _reduced_solve(red: dict, Er: np.ndarray, wl: np.ndarray, m: int) -> np.ndarray:
    """E^T V (V^T Z V)^{-1} V^T E with the leading m basis vectors, shape (len(wl), R, R)."""
    E = Er[:, :m]
    Z = red["K"][None, :m, :m] - (wl**2)[:, None, None] * red["M"][None, :m, :m]
    Z = Z.astype(complex)
    if "D" in red:
        Z += 1j * red["D"][None, :m, :m]
    if "C" in red:
        Z += 1j * wl[:, None, None] * red["C"][None, :m, :m]
    Y = np.linalg.solve(Z, np.broadcast_to(E.T.astype(complex), (wl.size, m, E.shape[0])))
    return E @ Y


def _safe_reduced_solve(red, Er, w, lines, m):
    try:
        return _reduced_solve(red, Er, w[lines], m)
    except np.linalg.LinAlgError:
        for f in lines:
            try:
                _reduced_solve(red, Er, w[[f]], m)
            except np.linalg.LinAlgError:
                raise _singular(w, int(f)) from None
        raise


def _reduced_chunk(plan: _Reduced, lines: np.ndarray):
    """Final pass: H with the whole basis and with one block fewer (for the estimate)."""
    m_fine, m_coarse = plan.levels[-1], plan.levels[-2]
    H = _safe_reduced_solve(plan.red, plan.Er, plan.w, lines, m_fine)
    inv = None if plan.inv_norm is None else plan.inv_norm[lines]
    _check_conditioning(H, plan.znorm[lines], plan.w, lines, inv)
    H0 = _safe_reduced_solve(plan.red, plan.Er, plan.w, lines, m_coarse)
    return H, _relchange(H, H0)


def _relchange(H: np.ndarray, H0: np.ndarray) -> np.ndarray:
    scale = np.linalg.norm(H, axis=(1, 2))
    diff = np.linalg.norm(H - H0, axis=(1, 2))
    return diff / np.where(scale > 0, scale, 1.0)


def _rate(d_new: np.ndarray, d_old: np.ndarray) -> float:
    """Slowest per-line contraction d_new / d_old over lines not yet at rounding level."""
    ok = d_old > _CHANGE_FLOOR
    if not ok.any():
        return 1.0
    return float(min(1.0, np.max(d_new[ok] / d_old[ok])))


class _Levels:
    """Reduced receptances on the probe lines at each basis level, computed on demand."""

    def __init__(self, basis: _Basis, coords, w):
        self.basis = basis
        self.coords = coords
        self.w = w
        self.cache: dict[tuple[int, int], np.ndarray] = {}

    def H(self, m: int, lines: np.ndarray) -> np.ndarray:
        missing = np.array([f for f in lines if (m, int(f)) not in self.cache], dtype=int)
        Er = self.basis.V[self.coords]
        for part in _chunks(missing, 32):  # bounds the (lines, m, m) stack
            H = _safe_reduced_solve(self.basis.red, Er, self.w, part, m)
            for f, h in zip(part, H, strict=True):
                self.cache[(m, int(f))] = h
        return np.stack([self.cache[(m, int(f))] for f in lines])

    def change(self, m_new: int, m_old: int, lines: np.ndarray) -> np.ndarray:
        return _relchange(self.H(m_new, lines), self.H(m_old, lines))


def _modal_sweep(ops: _Operators, w, coords, rtol, cutoff, max_basis, run: _Runner, chunk_size,
                 budget: float | None = None):
    """Modal (Galerkin) sweep; returns (H, info) or a reason string to fall back.

    ``budget``: give up (returning the reason) once the set-up has taken more than this
    fraction of the estimated exact sweep, ``n_freq * _EXACT_LINE_PER_FACTOR * t(S)``.
    """
    timings = {}
    t0 = time.perf_counter()
    bar = run.bar
    wmax = float(np.max(np.abs(w)))
    if wmax == 0.0:
        return "has no band to reduce over (every line is 0 rad/s)"
    sigma = -((0.5 * wmax) ** 2)
    lam_cut = (cutoff * wmax) ** 2
    bar.stage("modal sweep: factorising K - sigma M")
    try:
        fac = _Factor(ops.K - sigma * ops.M, ops.sparse)
    except (RuntimeError, sla.LinAlgError, ValueError):
        return (f"could not factorise K + {-sigma:.4g} M (is M positive definite and K "
                "positive semi-definite?)")
    t1 = time.perf_counter()
    timings["factor"] = t1 - t0
    exact_estimate = w.size * _EXACT_LINE_PER_FACTOR * (t1 - t0)

    def over_budget() -> str | None:
        if budget is None or time.perf_counter() - t0 <= budget * exact_estimate:
            return None
        return (f"would not pay: its set-up passed {budget:.0%} of the estimated "
                f"{exact_estimate:.3g} s of the exact sweep")

    bar.stage("modal sweep: computing the modes below the cut-off")
    modes = _modes(ops, fac, sigma, lam_cut, max_basis)
    if isinstance(modes, str):
        return modes
    if (late := over_budget()) is not None:
        return late
    lam, phi = modes
    t2 = time.perf_counter()
    timings["modes"] = t2 - t1

    basis = _Basis(ops, _drop_tol(rtol))
    basis.add(phi)
    n_modes = basis.size
    probe = _probe_lines(w, np.sqrt(np.clip(lam, 0.0, None)))
    damping = [a for a in (ops.C, ops.D) if a is not None]
    levels = _Levels(basis, coords, w)
    znorm = ops.znorm(w)

    # Block 0: static vectors of the unit forces, plus the damping-coupling directions.
    cand = [fac.solve(_unit_forces(ops.n, coords, dtype=float))]
    if n_modes:
        cand += [fac.solve(A @ basis.V[:, :n_modes]) for A in damping]
    sizes = [basis.size]  # basis size after each non-empty block
    basis.add(np.hstack(cand))
    sizes.append(basis.size)
    last = basis.V[:, sizes[-2] :]
    result = None
    reason = f"did not reach rtol = {rtol:g} with {_MAX_LEVELS} Krylov blocks"
    rho = 1.0
    est = math.inf
    for _ in range(_MAX_LEVELS):
        if (late := over_budget()) is not None:
            reason = late
            break
        bar.stage(f"modal sweep: basis of {basis.size} vectors")
        cand = [fac.solve(ops.M @ last)] + [fac.solve(A @ last) for A in damping]
        added = basis.add(np.hstack(cand))
        if basis.size > max_basis:
            reason = f"needs more than max_basis = {max_basis} vectors"
            break
        if added:
            sizes.append(basis.size)
            last = basis.V[:, sizes[-2] :]
        # Levels 1, 2, ... are sizes[1:]; the rate needs the changes of two blocks.
        if added and len(sizes) < 4:
            continue
        fine, mid = sizes[-1], sizes[-2]
        if len(sizes) >= 4:
            d_new = levels.change(fine, mid, probe)
            rho = _rate(d_new, levels.change(mid, sizes[-3], probe))
            est = float((d_new * rho).max())
            if est > rtol and added:
                continue
        # Judge every line with the final basis (in chunks, on the executor).
        plan = _Reduced(basis, coords, w, [mid, fine], znorm)
        # Default chunk: up to 64 lines, with the (lines, m, m) stack under 128 MB.
        size = chunk_size or max(1, min(64, 2**27 // (16 * fine * fine)))
        parts = run.map(_reduced_chunk, plan, _chunks(np.arange(w.size), size),
                        "modal sweep", w.size)
        if added:
            line_errors = np.concatenate([p[1] for p in parts]) * rho
        else:
            # No new direction survived: the basis is invariant under S^-1 M, S^-1 C and
            # S^-1 D and holds S^-1 E, hence Z^-1 E at every line, up to the dropped parts.
            d_all = np.concatenate([p[1] for p in parts]) if len(sizes) >= 3 else 0.0
            line_errors = np.maximum(d_all * rho, basis.drop_tol**2) * np.ones(w.size)
        est = float(line_errors.max())
        if est <= rtol:
            result = np.concatenate([p[0] for p in parts], axis=0), line_errors
            break
        if not added:
            reason = "stopped growing (its Krylov space is exhausted)"
            break
        # A line off the probe set is worse than the probes said: watch it too.
        probe = np.union1d(probe, np.argsort(line_errors)[-8:])
    t3 = time.perf_counter()
    timings["basis"] = t3 - t2
    if result is None:
        shown = "not yet known" if not np.isfinite(est) else f"{est:.2g}"
        return (f"{reason}; estimated error {shown} vs rtol = {rtol:g} with "
                f"{basis.size} basis vectors ({n_modes} modes)")
    H_all, line_errors = result
    info = {
        "error_estimate": float(line_errors.max()),
        "line_errors": line_errors,
        "n_modes": n_modes,
        "basis_size": basis.size,
        "timings": timings,
    }
    return H_all, info
