"""Relative measurement noise of forced responses, estimated from the data themselves.

Structural FRFs are smooth along frequency, noise is not: finite differences of
consecutive lines are left with the noise (:func:`estimate_noise_level`). The same
ratios, per FRF, tell an FRF that is noise only (:func:`noise_only_frfs`).
"""

from __future__ import annotations

import warnings
from math import comb, log

import numpy as np

from ._linalg import times_pow2, unit_exponent
from ._typing import ArrayLike
from ._validate import finite_array
from .errors import EmptyDataError, ShapeError, SpecbasisError

__all__ = ["NOISE_DIFF_ORDER", "NOISE_ONLY_LEVEL", "estimate_noise_level", "frf_noise_levels",
           "noise_estimate", "noise_only_frfs", "row_noise"]

#: Order of the finite differences along frequency used to estimate noise.
NOISE_DIFF_ORDER = 6

#: An FRF whose estimated relative noise exceeds this is judged noise only: a
#: smooth FRF gives the level of its noise, white noise alone about 1.2
#: (ρ² ≈ 1 over ln 2), so the noise of structural FRFs up to 50 % stays below.
NOISE_ONLY_LEVEL = 0.5

_NOISE_WINDOWS = 2**18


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
    return noise_estimate(X, load_case, order)[0]


def noise_estimate(X, load_case, order: int = NOISE_DIFF_ORDER):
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


def row_noise(X, load_case, level: float, levels, norms):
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
