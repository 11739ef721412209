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

The package is laid out along the engines' seams: :mod:`.api` (:func:`run_sweep`,
:class:`SweepResult`, the option checks and the automatic choice), :mod:`.runner`
(chunks, executors, progress, BLAS threads), :mod:`.operators` (the model's
matrices and the per-line checks), :mod:`.exact` (dense and sparse plans) and
:mod:`.modal` (the Galerkin sweep and its error estimate).
"""

from .api import AUTO_RULE, METHODS, SweepResult, SweepWarning, check_method, run_sweep

__all__ = ["AUTO_RULE", "METHODS", "SweepResult", "SweepWarning", "check_method", "run_sweep"]
