"""Orthonormal spectral basis of forced responses, X = A φ (Eqs. 7–13, 18)."""

from __future__ import annotations

import warnings
from functools import cached_property
from math import comb, log

import numpy as np
import scipy.linalg as sla

from ._linalg import array_sum, row_norms, times_pow2, unit_exponent
from ._typing import ArrayLike
from ._validate import finite_array, real_number
from .errors import (
    EmptyDataError,
    NonFiniteError,
    RedundantCoordinateError,
    ShapeError,
    SpecbasisError,
)
from .spikes import check_spikes

__all__ = ["SpectralBasis", "spectral_basis", "estimate_noise_level", "frf_noise_levels",
           "noise_only_frfs"]

#: A basis function counts as dynamical when its Gram–Schmidt residual exceeds
#: this many times the relative noise level (see :func:`spectral_basis`).
RANK_THRESHOLD = 3.0

#: Order of the finite differences along frequency used to estimate noise.
NOISE_DIFF_ORDER = 6

#: An FRF whose estimated relative noise exceeds this is judged noise only: a
#: smooth FRF gives the level of its noise, white noise alone about 1.2
#: (ρ² ≈ 1 over ln 2), so the noise of structural FRFs up to 50 % stays below.
NOISE_ONLY_LEVEL = 0.5

# Elements per column block when streaming products over N (2**18 complex
# values, 4 MiB): temporaries stay small however large N is, each block is
# still a large BLAS-3 call, and it stays in cache (measured on R = 200:
# 1,024 columns as fast as 8,192 with a tenth of the memory).
_BLOCK_ELEMENTS = 2**18

# Difference windows used by the noise estimate (subsampled beyond this).
_NOISE_WINDOWS = 2**18

# Above this condition number of the row-normalised A the semi-normal
# equations give way to the explicit Q, which costs one more LAPACK pass over
# X (zungqr, slower than the factorisation itself). Their error bound is
# cond² eps, but on consistent (noise-free) data the error measured in
# identification stays far below it: 1e-12 to 8e-11 for cond 5e3 to 1.7e4
# on random 12- to 200-DOF models (Q: 1e-14 to 6e-13); with noisy data
# the noise dominates either way.
_SNE_MAX_COND = 1e4


def _singular_tol(R: int, N: int) -> float:
    """Relative residual below which a row is a combination of earlier rows to
    working precision (the LAPACK/NumPy rank convention, times 10)."""
    return 10.0 * max(R, N) * np.finfo(float).eps


def estimate_noise_level(
    X: ArrayLike, load_case: ArrayLike | None = None, order: int = NOISE_DIFF_ORDER,
    check_finite: bool = True
) -> float:
    """Estimate the relative rms measurement noise of forced-response rows.

    Parameters
    ----------
    X : array_like, complex, shape (R, N)
        Responses, columns being frequency lines in ascending order within
        each load case (the layout of :meth:`ResponseData.from_frf`).
    load_case : array_like of int, shape (N,), optional
        Load case of each column; the columns of each load case are taken
        in their order, and difference windows never straddle two load
        cases. Default: one load case.
    order : int
        Order ``k`` of the finite differences along frequency.
    check_finite : bool
        Check ``X`` for NaN/Inf (skip only for data already checked).

    Returns
    -------
    float
        Estimated relative rms error ``|δx| / |x|`` of one value.

    Notes
    -----
    Structural FRFs are smooth functions of frequency between lines, noise
    is not. The ``k``-th difference ``d_f = Σ_j (-1)^j C(k, j) x_{f+j}``
    cancels a polynomial trend of degree ``k - 1``, so it is left with the
    noise, whose variance is ``σ² Σ_j C(k, j)² |x_{f+j}|²`` for the
    multiplicative model of the paper. The ratio
    ``ρ_f² = |d_f|² / Σ_j C(k, j)² |x_{f+j}|²`` then has mean ``σ²`` and,
    for circular noise, median ``σ² ln 2``; the median over all rows and
    windows is used so that the few windows on a sharp resonance, where the
    trend does not cancel, do not bias it. On the paper's example (uniform
    noise, 100 lines, 2,000 realisations) the estimate is 3 % to 26 % above
    the true rms, median 14 % (the uniform law is lighter-tailed than the
    Gaussian); on noise-free data it returns the small residue of the
    smooth trend (about 1e-5 there).

    The estimate assumes several lines per half-power bandwidth: where the
    lines are too coarse for the resonances, the FRF itself looks rough and
    the estimate is too high (use ``noise=`` then).
    """
    X = finite_array("X", X, ndim=2) if check_finite else np.asarray(X)
    return _noise_estimate(X, load_case, order)[0]


def _noise_estimate(X, load_case, order: int = NOISE_DIFF_ORDER):
    """``(pooled level, per-FRF levels (R, n_load_cases))`` from one pass over ``X``."""
    rho2, group, n_groups = _noise_ratios(X, load_case, order)
    if not np.isfinite(rho2).any():
        raise EmptyDataError("X: all values are zero; nothing to estimate a noise level from")
    levels = _group_levels(rho2, group, n_groups)
    # FRFs that are noise only (near-zero cross FRFs of decoupled coordinates) hold
    # no smooth trend; pooled with the others they would inflate the level.
    signal = ~noise_only_frfs(levels=levels)
    values = rho2[signal[:, group] & np.isfinite(rho2)] if signal.any() else rho2
    values = values[np.isfinite(values)]
    if values.size == 0:
        values = rho2[np.isfinite(rho2)]
    return float(np.sqrt(np.median(values) / log(2.0))), levels


def frf_noise_levels(X, load_case=None, order: int = NOISE_DIFF_ORDER,
                     check_finite: bool = True) -> np.ndarray:
    """Relative rms noise of each FRF: row ``i`` of ``X`` in load case ``j``.

    Parameters
    ----------
    X, load_case, order, check_finite
        As for :func:`estimate_noise_level`.

    Returns
    -------
    numpy.ndarray, shape (R, n_load_cases)
        The estimate of :func:`estimate_noise_level` from the windows of one
        FRF alone, load cases in ascending order of their number; NaN where an
        FRF has fewer than 8 windows or is zero. Above
        :data:`NOISE_ONLY_LEVEL` (0.5) the FRF is noise only: white noise
        alone gives about 1.2, a smooth FRF the level of its noise.
    """
    X = finite_array("X", X, ndim=2) if check_finite else np.asarray(X)
    return _group_levels(*_noise_ratios(X, load_case, order))


def noise_only_frfs(X=None, load_case=None, levels=None) -> np.ndarray:
    """Which FRFs are noise only (row ``i`` of ``X`` in load case ``j``), shape (R, n_load_cases).

    The judgement of :attr:`SpectralBasis.noise_only`: an estimated relative noise
    (:func:`frf_noise_levels` of ``X`` and ``load_case``, or the ``levels`` given) above
    :data:`NOISE_ONLY_LEVEL`, an FRF with no smooth trend (the near-zero cross FRF of
    decoupled coordinates). False where too few lines to judge. Raises as
    :func:`frf_noise_levels`.
    """
    levels = frf_noise_levels(X, load_case) if levels is None else levels
    return np.asarray(levels) > NOISE_ONLY_LEVEL


def _noise_ratios(X, load_case, order):
    """``ρ²`` of every (row, difference window), NaN for zero windows; each window's group.

    The group is the load case's rank among the load cases (0, 1, ...).
    """
    R, N = X.shape
    if order < 1:
        raise SpecbasisError(f"order: must be a positive integer, got {order}")
    X = times_pow2(X, -unit_exponent(X))  # ρ² is scale-free; the squares are not
    c = np.array([(-1) ** j * comb(order, j) for j in range(order + 1)], dtype=float)
    n_win = N - order
    # Columns grouped by load case, keeping their order within each, so that
    # no window straddles two load cases however the columns are interleaved.
    cols = np.arange(N)
    starts = np.arange(max(n_win, 0))
    if load_case is not None:
        lc = np.asarray(load_case)
        if lc.shape != (N,):
            raise ShapeError(f"load_case: expected shape ({N},), got {lc.shape}")
        cols = np.argsort(lc, kind="stable")
        lc = lc[cols]
        starts = starts[lc[:n_win] == lc[order:]]
    if starts.size < 8:
        raise EmptyDataError(
            f"X: only {starts.size} windows of {order + 1} consecutive frequency lines; "
            "too few to estimate the noise level, pass noise=... explicitly (command line: "
            "--noise, or a wider --band; a band meant in Hz needs --hz, else it is read in "
            "rad/s and holds 2π times fewer lines)"
        )
    # A few hundred thousand windows fix the median to well under 1 %; taking
    # evenly spaced ones keeps the cost independent of the size of X.
    starts = starts[:: max(1, R * starts.size // _NOISE_WINDOWS)]
    if load_case is not None:
        names, rank = np.unique(lc, return_inverse=True)
        group, n_groups = rank[starts], names.size
    else:
        group, n_groups = np.zeros(starts.size, dtype=int), 1
    d = np.zeros((R, starts.size), dtype=complex)
    s2 = np.zeros((R, starts.size))
    for j, cj in enumerate(c):
        seg = X[:, cols[starts + j]]
        d += cj * seg
        s2 += cj**2 * (seg.real**2 + seg.imag**2)
    with np.errstate(invalid="ignore", divide="ignore"):
        rho2 = np.where(s2 > 0, (d.real**2 + d.imag**2) / s2, np.nan)
    return rho2, group, n_groups


def _group_levels(rho2: np.ndarray, group: np.ndarray, n_groups: int) -> np.ndarray:
    """``sqrt(median ρ² / ln 2)`` per (row, group), NaN with fewer than 8 windows."""
    out = np.full((rho2.shape[0], n_groups), np.nan)
    for g in range(n_groups):
        block = rho2[:, group == g]
        count = np.isfinite(block).sum(axis=1)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # rows of NaN only
            med = np.nanmedian(block, axis=1)
        out[:, g] = np.where(count >= 8, np.sqrt(med / log(2.0)), np.nan)
    return out


class SpectralBasis:
    """The spectral basis decomposition ``X = A φ`` of Eq. (7).

    Built by :func:`spectral_basis`; not meant to be constructed directly.

    Attributes
    ----------
    A : ndarray, complex, shape (R, R)
        Lower-triangular transformation matrix with real, non-negative
        diagonal (Eq. 18: ``A = X φ^H``).
    residuals : ndarray, float, shape (R,)
        ``|A_ii| / ||x_i||``: the norm of row ``i`` of ``X`` left after
        removing its projection on the rows before it, relative to the
        row's norm — the Gram–Schmidt residual, in coordinate order. 1 for
        a row orthogonal to all earlier ones, 0 for a linear combination.
    row_norms : ndarray, float, shape (R,)
        Euclidean norm of each row of ``X``.
    noise : float
        Relative rms noise level used for the rank criterion (pooled over
        the FRFs that are not noise only).
    noise_estimated : bool
        True when ``noise`` was estimated from the data.
    row_noise : ndarray, float, shape (R,)
        Relative noise of each coordinate's row, ``|δx_i| / ||x_i||``: ``noise``
        where every FRF of the row carries signal; where some are noise only
        (or the noise is measured, ``variance=``) the row's own.
    noise_only : tuple of (int, int)
        ``(coordinate, load case)`` of each FRF judged to be noise only (its
        estimated relative noise above :data:`NOISE_ONLY_LEVEL`); load cases
        counted 0, 1, ... in ascending order of their number. Only when the
        noise is estimated.
    threshold : float
        Residual above which a basis function is dynamical, at ``noise``.
    thresholds : ndarray, float, shape (R,)
        The threshold of each coordinate, at its ``row_noise``.
    dynamical : ndarray of bool, shape (R,)
        Whether basis function ``i`` (row ``i`` of ``φ``) carries dynamics.
    rank : int
        Dynamical rank: the number of dynamical basis functions.
    redundant : tuple of int
        Coordinates whose new information is at or below the noise floor.
    singular : tuple of int
        Coordinates that are linear combinations of earlier ones to working
        precision (A singular); a subset of ``redundant``.
    """

    def __init__(self, X, reflectors, tau, signs, A, row_norms, noise, noise_estimated,
                 row_noise=None, noise_only=(), residuals=None):
        self._X = X
        self._reflectors = reflectors
        self._tau = tau
        self._signs = signs
        self.A = A
        self.row_norms = row_norms
        R, N = X.shape
        if residuals is None:
            with np.errstate(invalid="ignore", divide="ignore"):
                residuals = np.where(row_norms > 0, np.abs(np.diag(A).real) / row_norms, 0.0)
        self.residuals = residuals
        self.noise = float(noise)
        self.noise_estimated = bool(noise_estimated)
        tol = _singular_tol(R, N)
        self.threshold = max(RANK_THRESHOLD * self.noise, tol)
        self.row_noise = (np.full(R, self.noise) if row_noise is None
                          else np.asarray(row_noise, dtype=float))
        self.noise_only = tuple((int(i), int(j)) for i, j in noise_only)
        with np.errstate(over="ignore"):  # an infinite threshold is right for such noise
            self.thresholds = np.maximum(RANK_THRESHOLD * self.row_noise, tol)
        self.dynamical = self.residuals > self.thresholds
        self.rank = int(self.dynamical.sum())
        self.redundant = tuple(int(i) for i in np.flatnonzero(~self.dynamical))
        self.singular = tuple(int(i) for i in np.flatnonzero(self.residuals <= tol))

    @property
    def R(self) -> int:
        return self._X.shape[0]

    @property
    def N(self) -> int:
        return self._X.shape[1]

    @cached_property
    def _Q(self) -> np.ndarray:
        """Explicit ``Q`` of ``X^H = Q A^H`` (N, R), so that ``φ = Q^H``."""
        q, _, info = sla.lapack.zungqr(self._reflectors, self._tau)
        if info != 0:  # pragma: no cover - LAPACK argument errors only
            raise RuntimeError(f"zungqr failed with info={info}")
        # Same sign flip that made diag(A) non-negative in spectral_basis.
        q *= self._signs
        return q

    @property
    def phi(self) -> np.ndarray:
        """Orthonormal spectral basis ``φ`` (R, N), ``φ φ^H = I`` (Eq. 8)."""
        return self._phi

    @cached_property
    def _phi(self) -> np.ndarray:
        return np.ascontiguousarray(self._Q.conj().T)

    @cached_property
    def _well_conditioned(self) -> bool:
        if self.singular:
            return False
        scaled = self.A / self.row_norms[:, None]
        return bool(np.linalg.cond(scaled) <= _SNE_MAX_COND)

    def pinv(self) -> np.ndarray:
        """The unique right pseudoinverse ``X⁺ = φ^H A⁻¹`` of Eq. (9), shape (N, R).

        Raises
        ------
        RedundantCoordinateError
            When ``A`` is singular to working precision.
        """
        self.require_nonsingular()
        Xp = self._unit_pinv(0)
        if not np.isfinite(Xp).all():
            raise NonFiniteError(
                f"X⁺: overflows (|X| up to {float(np.abs(self._X).max()):.3g}, so |X⁺| near "
                "its inverse is beyond the float range); rescale X towards 1, e.g. other units")
        return Xp

    def _unit_pinv(self, e: int) -> np.ndarray:
        """The pseudoinverse of ``X · 2**-e``: ``φ^H (A · 2**-e)⁻¹``."""
        # X⁺ = Q A⁻¹  ⇔  A^T X⁺^T = Q^T (a triangular solve, never an inverse).
        return sla.solve_triangular(times_pow2(self.A, -e), self._Q.T, lower=True,
                                    trans="T").T

    def apply_pinv(self, Y, weights=None) -> np.ndarray:
        """``(Y · diag(weights)) X⁺`` without forming ``X⁺`` or an N×N matrix.

        Parameters
        ----------
        Y : ndarray, shape (m, N), or callable
            Matrix multiplying the pseudoinverse from the left; or a function
            ``Y(cols)`` returning its columns ``cols`` (a slice) as an
            ``(m, len)`` array, so that ``Y`` is never held whole.
        weights : ndarray, shape (N,), optional
            Column scaling (e.g. ``omega**2`` for ``X Ω²``), broadcast;
            only with an array ``Y``.

        Returns
        -------
        ndarray, complex, shape (m, R)

        Notes
        -----
        Because ``φ = A⁻¹ X``, ``X⁺ = φ^H A⁻¹ = X^H A^{-H} A⁻¹``, so the
        product is ``(Y W X^H) A^{-H} A⁻¹``: one pass over the columns in
        blocks and two triangular solves with the ``A`` of the QR
        factorisation (the semi-normal equations, error ~ cond(A)² ε).
        When the row-normalised ``A`` has condition above 1e4 the explicit
        ``Q`` of the factorisation is used instead, ``(Y W Q) A⁻¹`` (error
        ~ cond(A) ε); both are Eq. (9) exactly in exact arithmetic.
        """
        self.require_nonsingular()
        if callable(Y):
            if weights is not None:
                raise SpecbasisError("weights: not accepted with a callable Y; scale inside it")
            blocks = ((cols, Y(cols)) for cols in _column_slices(self.R, self.N))
        else:
            Y = np.asarray(Y)
            if Y.ndim != 2 or Y.shape[1] != self.N:
                raise ShapeError(f"Y: expected shape (m, {self.N}), got {Y.shape}")
            blocks = (
                (cols, Y[:, cols] if weights is None else Y[:, cols] * weights[cols])
                for cols in _column_slices(self.R, self.N)
            )
        if self._well_conditioned:
            P = array_sum(Yb @ self._X[:, cols].conj().T for cols, Yb in blocks)
            Y1 = sla.solve_triangular(self.A, P.conj().T, lower=True).conj().T
        else:
            Q = self._Q
            Y1 = array_sum(Yb @ Q[cols] for cols, Yb in blocks)
        return sla.solve_triangular(self.A, Y1.T, lower=True, trans="T").T

    def require_nonsingular(self) -> None:
        """Raise :class:`RedundantCoordinateError` when ``A`` is singular."""
        if self.singular:
            raise RedundantCoordinateError(
                f"X: the responses at coordinate(s) {list(self.singular)} are linear "
                "combinations of earlier coordinates to working precision (Gram–Schmidt "
                f"residual(s) {np.array2string(self.residuals[list(self.singular)], precision=2)}"
                "), so A of Eq. (7) is singular and no unique pseudoinverse exists; "
                "remove those coordinates or choose others",
                self.singular,
            )

    def moore_penrose_errors(self) -> np.ndarray:
        """Relative residuals of the four Moore–Penrose conditions, Eqs. (10)–(13).

        Returns
        -------
        ndarray, shape (4,)
            ``‖X⁺XX⁺ − X⁺‖/‖X⁺‖``, ``‖XX⁺X − X‖/‖X‖``,
            ``‖(XX⁺)^H − XX⁺‖/‖XX⁺‖``, ``‖(X⁺X)^H − X⁺X‖/‖X⁺X‖``
            (Frobenius norms).

        Notes
        -----
        ``X⁺X`` is N×N. It is never stored: for N ≤ 8192 the residual of
        Eq. (13) is computed exactly in row blocks (cost O(N² R)); above,
        it is estimated from 32 Gaussian probe vectors ``z`` through
        ``‖E‖_F² = E‖E z‖²`` (a seeded estimate within about ±30 %).
        """
        # The conditions are scale-free: evaluated on X scaled to magnitudes near 1, so
        # that the squares in the norms neither overflow nor underflow.
        self.require_nonsingular()
        e = unit_exponent(self._X)
        X, Xp = times_pow2(self._X, -e), self._unit_pinv(e)
        XXp = X @ Xp  # (R, R)
        fro = np.linalg.norm
        e1 = fro(Xp @ XXp - Xp) / fro(Xp)
        e2 = fro(XXp @ X - X) / fro(X)
        e3 = fro(XXp.conj().T - XXp) / fro(XXp)
        N = X.shape[1]
        if N <= 8192:
            num = den = 0.0
            for c0 in range(0, N, 1024):
                rows = Xp[c0 : c0 + 1024] @ X  # rows of P = X⁺X
                cols = (X[:, c0 : c0 + 1024].conj().T @ Xp.conj().T)  # rows of P^H
                num += float(fro(cols - rows)) ** 2
                den += float(fro(rows)) ** 2
            e4 = np.sqrt(num / den)
        else:
            rng = np.random.default_rng(0)
            Z = rng.standard_normal((N, 32)) + 1j * rng.standard_normal((N, 32))
            PZ = Xp @ (X @ Z)
            PHZ = X.conj().T @ (Xp.conj().T @ Z)
            e4 = fro(PHZ - PZ) / fro(PZ)
        return np.array([e1, e2, e3, e4])

    def __repr__(self) -> str:
        return (
            f"SpectralBasis(R={self.R}, N={self.N}, rank={self.rank}, "
            f"redundant={list(self.redundant)}, noise={self.noise:.3g}"
            f"{' (estimated)' if self.noise_estimated else ''})"
        )


def _column_slices(R: int, N: int):
    step = max(256, _BLOCK_ELEMENTS // max(R, 1))
    return [slice(c0, min(c0 + step, N)) for c0 in range(0, N, step)]


def spectral_basis(
    X: ArrayLike, noise: float | None = None, load_case: ArrayLike | None = None,
    check_finite: bool = True, variance: ArrayLike | None = None
) -> SpectralBasis:
    """Orthonormal spectral basis of forced responses, ``X = A φ`` (Eq. 7).

    Parameters
    ----------
    X : array_like, complex, shape (R, N)
        Forced responses: one row per coordinate, one column per
        (frequency line, load case). Rows are orthogonalised in this
        (coordinate) order, as the paper's Gram–Schmidt procedure does.
    noise : float, optional
        Relative rms measurement noise ``|δx| / |x|`` of one value (0.05
        for 5 %). The paper's model with errors up to ±5 % in the real and
        imaginary part (:func:`specbasis.add_noise` with level 0.05) has rms
        0.05·√(2/3) ≈ 0.041, so passing its bound 0.05 is slightly
        conservative. ``None`` (default): estimated from the data with
        :func:`estimate_noise_level`. ``0``: noise-free data; only
        round-off counts.
    load_case : array_like of int, shape (N,), optional
        Load case of each column, used only by the noise estimate.
    check_finite : bool
        Check ``X`` for NaN/Inf. Skip only for data already checked (a
        :class:`ResponseData` is checked when it is built).
    variance : array_like, real, shape (R, N) or broadcastable, optional
        Measured noise variance ``E|δx|²`` of every value (from coherence or
        the scatter of repeats: :attr:`FRFData.variance`,
        :meth:`FRFData.response_variance`). Then each coordinate's threshold
        comes from it, ``3 sqrt(Σ var_i) / ||x_i||``, and ``noise`` is the
        pooled ``sqrt(Σ var / Σ |x|²)``; ``noise`` must not be given too.

    Returns
    -------
    SpectralBasis
        With ``A`` (R, R) lower triangular, ``phi`` (R, N) orthonormal rows,
        ``residuals``, ``rank``, ``redundant``, ``pinv()`` and
        ``moore_penrose_errors()``.

    Raises
    ------
    ShapeError, NonFiniteError, EmptyDataError
        ``X`` not 2-D, NaN/Inf, empty, or fewer columns than rows (no right
        pseudoinverse exists then).
    SpecbasisError
        ``noise`` negative or not finite; with ``check_finite``, a value at least
        :data:`specbasis.spikes.REFUSE_FACTOR` times the lines beside it.

    Warns
    -----
    SpikeWarning
        With ``check_finite``: an isolated spike in ``X`` (:mod:`specbasis.spikes`).

    Notes
    -----
    **Computation.** Gram–Schmidt over the rows of ``X`` is the QR
    factorisation ``X^H = Q A^H`` (LAPACK ``zgeqrf``, Householder, in place
    on one copy of ``X``): ``A`` is lower triangular and ``φ = Q^H`` has
    orthonormal rows. Signs are fixed so that ``diag(A) ≥ 0``, which makes
    the decomposition unique (Eq. 18, ``A = X φ^H``). ``φ`` is formed only
    when asked for.

    **Dynamical rank.** The residual ``r_i = |A_ii| / ||x_i||`` of
    coordinate ``i`` is the relative size of the part of its response not
    explained by earlier coordinates; basis function ``i`` is that part,
    normalised. If it is noise only, ``r_i`` is about the relative noise
    level ``ε`` and ``φ_i`` looks like noise against frequency; if it holds
    a structural term of Eq. (17) above the noise, ``r_i`` is larger and
    ``φ_i`` shows the resonances. Basis function ``i`` is counted as
    *dynamical* when ``r_i > 3 ε`` (and above ``10 max(R, N) eps`` to work
    with noise-free data); the dynamical rank is the number of such
    functions. This is the quantitative form of the paper's visual
    criterion of Fig. 3, where a plotted basis function is judged to show
    "the dynamical characteristics associated with the displacement
    mobilities" or to be "due to nondynamical information". On the paper's
    example (5 % noise, 100 lines in 0.1–3.0 rad/s) over 2,000 noise
    realisations, the largest noise-only residual was 2.0 ε̂ and the
    weakest dynamical one 8.7 ε̂ (ε̂ the estimated level), so the factor 3
    separates them with margin on both sides; it gives rank 2 as the
    paper does. The numerical rank (6 there) is not the dynamical rank.

    A coordinate whose basis function is not dynamical is *redundant*
    (its response is a linear combination of earlier ones up to noise);
    one whose residual is at round-off level makes ``A`` singular
    (:attr:`SpectralBasis.singular`), and the pseudoinverse does not exist.

    Examples
    --------
    >>> import numpy as np
    >>> from specbasis import spectral_basis
    >>> w = np.linspace(0.5, 2.0, 200)
    >>> X = np.vstack([1 / (1 - w**2 + 0.1j), 1 / (2 - w**2 + 0.1j)])
    >>> X = np.vstack([X, X[0] + 2 * X[1]])  # a redundant third sensor
    >>> b = spectral_basis(X, noise=0)
    >>> b.rank, b.redundant
    (2, (2,))
    """
    if check_finite:
        X = finite_array("X", X, ndim=2)
        check_spikes(X, load_case)
    else:
        X = np.asarray(X)
    R, N = X.shape
    if N < R:
        raise ShapeError(
            f"X: has {R} coordinates (rows) but only {N} columns; a right pseudoinverse "
            "needs at least as many frequency lines × load cases as coordinates"
        )
    # Everything below is computed on X scaled by a power of two (exact) to a largest
    # magnitude near 1: the squares of values above ~1e154 overflow and those of values
    # below ~1e-154 underflow, which made data in such units rank 0 or "all zero".
    X = np.asarray(X, dtype=complex)
    exponent = unit_exponent(X)
    X_unit = times_pow2(X, -exponent)
    norms = row_norms(X_unit)
    row_noise, noise_only = None, ()
    if variance is not None:
        if noise is not None:
            raise SpecbasisError("noise, variance: give one of them, not both")
        v = finite_array("variance", variance)
        try:
            v = np.broadcast_to(np.asarray(v), X.shape)
        except ValueError:
            raise ShapeError(f"variance: shape {np.shape(variance)} does not broadcast to "
                             f"X's {X.shape}") from None
        if np.iscomplexobj(v) or np.any(v < 0):
            raise SpecbasisError("variance: expected real variances >= 0")
        total = times_pow2(v, -2 * exponent).sum(axis=1)
        level = float(np.sqrt(total.sum() / max(float(np.sum(norms**2)), np.finfo(float).tiny)))
        with np.errstate(invalid="ignore", divide="ignore"):
            row_noise = np.where(norms > 0, np.sqrt(total) / norms, 0.0)
        estimated = False
    elif noise is None:
        (level, levels), estimated = _noise_estimate(X_unit, load_case), True
        row_noise, noise_only = _row_noise(X_unit, load_case, level, levels, norms)
    else:
        level, estimated = real_number("noise", noise, minimum=0.0), False
    # X^H as an F-ordered (N, R) array is the conjugate of X's memory, one copy
    # that LAPACK then overwrites with the Householder reflectors.
    XH = X_unit.conj().T
    if not XH.flags.f_contiguous:
        XH = np.asfortranarray(XH)
    (reflectors, tau), Rq = sla.qr(XH, overwrite_a=True, mode="raw", check_finite=False)
    d = np.diag(Rq).real
    signs = np.where(d < 0, -1.0, 1.0)
    A = Rq.conj().T * signs  # column i of A times s_i, row i of φ times s_i
    with np.errstate(invalid="ignore", divide="ignore"):
        residuals = np.where(norms > 0, np.abs(np.diag(A).real) / norms, 0.0)
    A, norms = times_pow2(A, exponent), times_pow2(norms, exponent)
    if not (np.isfinite(A).all() and np.isfinite(norms).all()):
        raise NonFiniteError(
            f"X: its rows' norms overflow (largest |value| {float(np.abs(X).max()):.3g}, "
            f"{N} columns); rescale X (and the forces) towards 1, e.g. other units"
        )
    return SpectralBasis(X, reflectors, tau, signs, A, norms, level, estimated,
                         row_noise=row_noise, noise_only=noise_only, residuals=residuals)


def _row_noise(X, load_case, level: float, levels, norms):
    """Each row's relative noise, counting its noise-only FRFs as noise whole.

    A row's noise is ``level`` on its FRFs that carry signal and the whole of
    those that are noise only: ``sqrt(level² ||x_sig||² + ||x_noise||²) / ||x||``;
    ``levels`` are the per-FRF estimates (:func:`frf_noise_levels`).
    """
    only = noise_only_frfs(levels=levels)
    if not only.any():
        return None, ()
    group = (np.zeros(X.shape[1], dtype=int) if load_case is None
             else np.unique(np.asarray(load_case), return_inverse=True)[1])
    power = np.zeros(only.shape)
    np.add.at(power.T, group, (X.real**2 + X.imag**2).T)
    noise2 = np.where(only, power, level**2 * power).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        rows = np.where(norms > 0, np.sqrt(noise2) / norms, 0.0)
    return rows, tuple(zip(*np.nonzero(only), strict=True))
