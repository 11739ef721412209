"""The entry point of every sweep: options checked, the engine chosen, the result assembled.

:func:`run_sweep` is what :meth:`specbasis.System.frf` and ``frf_sweep`` call;
:class:`SweepResult` is what they return.
"""

from __future__ import annotations

import contextlib
import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from .._validate import choice, integer
from ..errors import SpecbasisError
from .exact import exact_sweep
from .modal import modal_sweep
from .operators import Operators
from .runner import Progress, Runner, executor_kind, one_blas_thread

__all__ = [
    "AUTO_BUDGET", "AUTO_RULE", "METHODS", "SweepResult", "SweepWarning", "auto_choice",
    "check_method", "run_sweep",
]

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
#: "auto" abandons the modal set-up once it has cost this fraction of the estimated exact
#: sweep, so a model on which modal does not pay costs at most ~1.5x the exact sweep.
AUTO_BUDGET = 0.5
# Dense models above this order keep BLAS' own threads (large LAPACK calls gain from them).
_DENSE_THREADED_MIN = 1000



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
        Engine; see :mod:`specbasis.sweep` and :data:`AUTO_RULE`.
    rtol : float
        Modal: target for the estimated relative error of every line,
        ``0 < rtol < 1``. The basis grows until the estimate is below it;
        if it cannot, the sweep falls back to ``"exact"`` with a
        :class:`SweepWarning`.
    executor : None, concurrent.futures.Executor or dask.distributed.Client
        Runs the chunks of frequency lines; None runs them in this thread.
        Results are reassembled in line order.
    progress : bool or None
        Progress line on stderr (:mod:`specbasis.progress`): None shows it on
        the display that is on (the command line's), else only on a terminal
        and once the sweep has taken longer than 2 s; True always; False never.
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
    kind = executor_kind(executor)
    chunk_size = _check_chunk_size(chunk_size)
    ops = Operators.from_system(system)
    max_basis = _check_max_basis(max_basis, ops.n)
    bar = Progress(progress)
    notes: list[str] = []
    run = Runner(executor, kind, bar)

    chosen = method
    if method == "auto":
        chosen, why = auto_choice(ops, w.size, coords.size)
        notes.append(f"auto: {chosen} ({why})")
    # One BLAS thread unless the model is large and dense. SuperLU gains nothing from more
    # (see one_blas_thread); the Lanczos and block operations of the modal sweep gain a
    # little on an idle machine (eigsh for 57 modes of the 1e5-DOF frame: 7.3 s with two
    # OpenBLAS threads, 8.6-9.3 s with one; whole modal sweep of a 4e4-DOF frame: 5.1-6.3 s
    # against 5.6-5.8 s), but multithreaded BLAS collapses when other processes share the
    # cores (a modal test case went from 1 s to 29 s), so robustness wins.
    limit = ops.sparse or ops.n <= _DENSE_THREADED_MIN
    with one_blas_thread() if limit else contextlib.nullcontext():
        return _run(ops, w, coords, method, chosen, rtol, cutoff, max_basis, run, chunk_size,
                    bar, notes, t_start)


def _run(ops, w, coords, method, chosen, rtol, cutoff, max_basis, run, chunk_size, bar, notes,
         t_start) -> SweepResult:
    try:
        if chosen == "modal":
            budget = AUTO_BUDGET if method == "auto" else None
            outcome = modal_sweep(ops, w, coords, rtol, cutoff, max_basis, run, chunk_size,
                                  budget)
            if outcome.failure is not None or outcome.H is None:
                message = (
                    f"method: the modal sweep {outcome.failure}; falling back to the exact "
                    f"sweep (requested method {method!r})"
                )
                # "auto" promised the better engine, not modal: no warning, just a note.
                if method == "modal":
                    warnings.warn(message, SweepWarning, stacklevel=4)
                notes.append(message)
            else:
                timings = {**outcome.timings, "total": time.perf_counter() - t_start}
                return SweepResult(
                    H=outcome.H, method="modal", requested=method,
                    error_estimate=outcome.error_estimate, line_errors=outcome.line_errors,
                    n_modes=outcome.n_modes, basis_size=outcome.basis_size, timings=timings,
                    notes=tuple(notes),
                )
        H, timings = exact_sweep(ops, w, coords, run, chunk_size)
    finally:
        bar.close()
    timings["total"] = time.perf_counter() - t_start
    return SweepResult(H=H, method="exact", requested=method, timings=timings,
                       notes=tuple(notes))


def auto_choice(ops, n_freq: int, R: int) -> tuple[str, str]:
    """``(engine, why)`` that ``method="auto"`` picks for ``n_freq`` lines at ``R`` coordinates."""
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
    return integer("chunk_size", chunk_size, 1,
                   expected="a positive integer number of lines per chunk")


def _check_max_basis(max_basis, n: int) -> int:
    if max_basis is None:
        return int(min(1000, max(60, n // 4)))
    return integer("max_basis", max_basis, 1,
                   expected="a positive integer number of basis vectors")


