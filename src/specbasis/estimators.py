"""The estimators behind the identify functions: weighting schemes, instruments, the bracket.

Each identification of :mod:`specbasis.identify` is a fit ``W = B X⁺`` of the
bracket ``B`` of its equation (Eqs. 20–24) through the spectral-basis
pseudoinverse of Eq. (9). This module prepares that fit: it checks the repeats
(:func:`checked_repeats`), judges uniqueness on the data (Eq. 19), builds the
regression columns of each ``weighting`` — the paper's (``"none"``), column
normalised, or instrumental variables from repeats (``"iv"``) or neighbouring
lines (``"lag-iv"``) — and forms the bracket block by block of columns
(:func:`bracket_pinv`), so that large terms cancel before the pseudoinverse.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ._choices import REPEAT_WEIGHTINGS, SINGLE_MEASUREMENT_WEIGHTINGS, WEIGHTINGS
from ._linalg import array_sum, column_norms
from ._validate import real_number
from .basis import spectral_basis
from .data import FRFData, ResponseData
from .dynrank import WEAK_MARGIN
from .errors import EmptyDataError, NonUniqueWarning, ShapeError, SpecbasisError

__all__ = [
    "DEFAULT_WEIGHTING",
    "REPEAT_WEIGHTINGS",
    "SINGLE_MEASUREMENT_WEIGHTINGS",
    "WEIGHTINGS",
    "Columns",
    "bracket_pinv",
    "checked_repeats",
    "mean_of",
    "prepare",
    "resolve_weighting",
    "uniqueness_check",
]

#: Default ``weighting`` of the identify functions, chosen from the noise study
#: ``benchmarks/bench_noise.py`` (``benchmarks/results/noise_study.md``; 50 seeds,
#: 1-5 % noise, 30-10,000 lines, the paper's system and a viscous 6-DOF chain):
#:
#: - with repeats, ``"iv"`` was the best estimator for the same data, or within
#:   1.2x of it, in every case (paper's system, 5 % noise, 1,000 lines: D 1.7 %
#:   median / 3.0 % p90, against 37 % / 45 % for ``"none"``);
#: - with one measurement, ``"column-norm"`` (2.5 % / 4.1 % there) is the robust
#:   choice: within 1.3x of the best single-measurement estimator whenever the
#:   band holds all resonances and the lines are coarse (<= 100), where
#:   ``"lag-iv"`` was up to 6x worse; with dense lines (>= 1,000) ``"lag-iv"``
#:   is better (median 1.08x, at most 3.9x, for the mass at 10,000 lines) and
#:   much better on bands without all resonances, so pass it explicitly there.
DEFAULT_WEIGHTING = "auto"

# weighting -> (instrument, column normalisation)
_SCHEMES = {
    "none": (None, False),
    "column-norm": (None, True),
    "iv": ("repeats", True),
    "lag-iv": ("lag", True),
}

# Relative tolerance to which the frequencies of repeats must agree.
_REPEAT_RTOL = 1e-9


@dataclass(frozen=True)
class Columns:
    """Regression columns: the (weighted) ``X`` and ``F`` of the bracket and their ``ω``."""

    X: np.ndarray
    forces: np.ndarray
    omega: np.ndarray
    load_case: np.ndarray

    @property
    def R(self) -> int:
        return self.X.shape[0]


def measured(data, variance):
    """``data`` as ResponseData (FRFData converted), and the variance to weight by.

    FRFData carry their own variance (from coherence or repeats), which is used
    unless ``variance`` is given: for repeats, the mean of theirs (that of one
    repeat, as ``variance=`` is read).
    """
    items = [data] if isinstance(data, FRFData) else data
    if not (isinstance(items, list | tuple) and items
            and all(isinstance(d, FRFData) for d in items)):
        return data, variance
    converted = [d.to_response_data() for d in items]
    if variance is None and all(d.variance is not None for d in items):
        variance = np.mean([d.response_variance() for d in items], axis=0)
    return (converted[0] if isinstance(data, FRFData) else converted), variance


def checked_repeats(data) -> tuple[ResponseData, ...]:
    """``data`` as a tuple of ResponseData repeats, checked to describe the same test.

    Repeats must have the same shape, frequency lines (to a relative 1e-9) and
    load cases in the same column order; their forces may differ (measured
    forces rarely repeat exactly).
    """
    if isinstance(data, ResponseData):
        return (data,)
    if not isinstance(data, Sequence) or isinstance(data, (str, bytes)):
        raise SpecbasisError(
            "data: expected a ResponseData (see ResponseData.from_frf) or a sequence of "
            f"ResponseData repeats, got {type(data).__name__}"
        )
    if len(data) == 0:
        raise EmptyDataError("data: the sequence of repeats is empty; pass at least one")
    for k, d in enumerate(data):
        if not isinstance(d, ResponseData):
            raise SpecbasisError(
                f"data[{k}]: expected a ResponseData repeat, got {type(d).__name__}"
            )
    first = data[0]
    scale = float(np.max(np.abs(first.omega)))
    for k, d in enumerate(data[1:], start=1):
        if d.X.shape != first.X.shape:
            raise ShapeError(
                f"data[{k}]: X has shape {d.X.shape} but data[0].X has {first.X.shape}; "
                "repeats must hold the same coordinates, lines and load cases"
            )
        for name, bad in (
            ("omega", np.abs(d.omega - first.omega) > _REPEAT_RTOL * scale),
            ("load_case", d.load_case != first.load_case),
        ):
            if bad.any():
                raise SpecbasisError(
                    f"data[{k}].{name}: differs from data[0].{name} at {int(bad.sum())} "
                    f"column(s) (first: {int(np.flatnonzero(bad)[0])}); repeats must be "
                    "measurements of the same test, with the same frequency lines and load "
                    "cases in the same column order"
                )
    return tuple(data)


def inverse_norms(X: np.ndarray) -> np.ndarray:
    """``1 / ||x_f||`` of each column of ``X`` (0 for an all-zero column)."""
    norms = column_norms(X)
    return np.divide(1.0, norms, out=np.zeros_like(norms), where=norms > 0)


def lag_instrument(X, omega, load_case):
    """Sort the columns by (load case, ω) and build the neighbour-line instrument.

    Returns the column order (None when already sorted), the sorted ``X`` and
    ``G`` (R, N) in that order: column ``f`` of
    ``G`` is the mean of columns ``f - 1`` and ``f + 1`` of the sorted ``X``
    within the same load case (the one neighbour at the ends of a load case).
    """
    order = np.lexsort((omega, load_case))
    lc = load_case[order]
    N = lc.size
    first = np.ones(N, dtype=bool)
    first[1:] = lc[1:] != lc[:-1]
    last = np.ones(N, dtype=bool)
    last[:-1] = lc[1:] != lc[:-1]
    alone = first & last
    if alone.any():
        case = int(lc[np.flatnonzero(alone)[0]])
        raise SpecbasisError(
            f"data: load case {case} has a single frequency line, but weighting='lag-iv' "
            "uses the neighbouring lines of each load case as instruments; "
            "give at least 2 lines per load case or use another weighting"
        )
    idx = np.arange(N)
    prev = np.where(first, idx + 1, idx - 1)
    nxt = np.where(last, idx - 1, idx + 1)
    if np.array_equal(order, idx):
        order = None
    else:
        X = X[:, order]
    return order, X, (X[:, prev] + X[:, nxt]) * 0.5


def resolve_weighting(weighting, n_repeats: int = 1) -> str:
    """The estimator a ``weighting`` option stands for with ``n_repeats`` measurements.

    ``"auto"`` is ``"iv"`` with two or more repeats and ``"column-norm"``
    with one; every other name stands for itself.

    Raises
    ------
    SpecbasisError
        Unknown ``weighting``.
    """
    if not isinstance(weighting, str) or weighting not in WEIGHTINGS:
        raise SpecbasisError(f"weighting: {weighting!r} is not one of {WEIGHTINGS}")
    if weighting == "auto":
        return "iv" if n_repeats >= 2 else "column-norm"
    return weighting


def mean_of(reps) -> tuple[np.ndarray, np.ndarray]:
    """``(X̄, F̄)``: the mean response and force of the repeats (the data of one)."""
    p = len(reps)
    if p == 1:
        return reps[0].X, reps[0].forces
    # Eqs. (5)-(6) are linear: the mean response answers the mean force.
    return array_sum(d.X for d in reps) / p, array_sum(d.forces for d in reps) / p


def uniqueness_check(reps, noise: float | None, stacklevel: int = 4, warn: bool = True):
    """The spectral basis of the unweighted ``X`` (the mean of the repeats), Eq. (19).

    Uniqueness is a property of the data, not of the estimator: it is always
    judged on the unweighted ``X`` (whose noise is that of one repeat over
    ``sqrt(p)``), as in the paper; a rank below ``R`` warns
    :class:`NonUniqueWarning` (unless ``warn`` is False: a refinement judges
    uniqueness by the information of its fit).
    """
    if noise is not None:
        noise = real_number("noise", noise, minimum=0.0)
    first = reps[0]
    Xm, _ = mean_of(reps)
    p = len(reps)
    check = spectral_basis(
        Xm, noise=None if noise is None else noise / np.sqrt(p), load_case=first.load_case,
        check_finite=False,
    )
    check.require_nonsingular()
    if warn and check.rank < first.R:
        warn_non_unique(check, first.R, stacklevel=stacklevel)
    return check


def prepare(reps, weighting: str, noise: float | None, keep_check: bool = False,
            check=None):
    """Check uniqueness on the data; return the regression columns, the basis, the kind
    and (with ``keep_check``, else None) the basis of the uniqueness check.

    With ``iv`` False the estimate is ``B X⁺`` with ``basis`` that of
    ``columns.X`` (Eq. 9); with ``iv`` True it is ``(B G⁺)(X G⁺)⁻¹`` with
    ``basis`` that of the instrument ``G``. ``check``: the uniqueness check
    already made (:func:`uniqueness_check`), reused.
    """
    scheme = resolve_weighting(weighting, len(reps))
    instrument, column_norm = _SCHEMES[scheme]
    first = reps[0]
    w, lc = first.omega, first.load_case
    p = len(reps)
    Xm, Fm = mean_of(reps)
    if check is None:
        check = uniqueness_check(reps, noise, stacklevel=5)
    if scheme == "none":
        return Columns(Xm, Fm, w, lc), check, False, check if keep_check else None
    if not keep_check:
        del check  # its copy of X is not needed by the other estimators

    G = None
    if instrument == "repeats":
        if p < 2:
            raise SpecbasisError(
                f"data: weighting={weighting!r} needs at least 2 independent repeated "
                f"measurements (a sequence of ResponseData; command line: several FRF "
                f"files), got {p}; with a single measurement use 'column-norm' or 'lag-iv'"
            )
        # Leave-one-out pairs: the mean of the other repeats against repeat k.
        if p == 2:
            X = np.hstack([reps[1].X, reps[0].X])
            F = np.hstack([reps[1].forces, reps[0].forces])
        else:
            SX, SF = Xm * p, Fm * p
            X = np.hstack([(SX - d.X) / (p - 1) for d in reps])
            F = np.hstack([(SF - d.forces) / (p - 1) for d in reps])
        G = np.hstack([d.X for d in reps])
        w = np.tile(w, p)
        offset = int(lc.max()) + 1
        lc = np.concatenate([lc + k * offset for k in range(p)])
    else:
        X, F = Xm, Fm
        if instrument == "lag":
            order, X, G = lag_instrument(X, w, lc)
            if order is not None:
                F, w, lc = F[:, order], w[order], lc[order]
    if column_norm:
        s = inverse_norms(X if G is None else G)
        X, F = X * s, F * s
        if G is not None:
            G *= s  # G is always a fresh array here
    cols = Columns(np.ascontiguousarray(X, dtype=complex), F, w, lc)
    # Only the factorisation is needed here (noise=0 skips the noise estimate).
    basis = spectral_basis(cols.X if G is None else G, noise=0, check_finite=False,
                           method="sequential")
    basis.require_nonsingular()
    return cols, basis, G is not None, check if keep_check else None


def warn_non_unique(basis, R, stacklevel: int = 4, determined: float | None = None):
    """Warn :class:`NonUniqueWarning`: the dynamical rank of ``basis`` is below ``R`` (Eq. 19).

    ``determined``: the fit's largest relative standard deviation, said too.
    """
    noise = f"noise {basis.noise:.3g}{' estimated' if basis.noise_estimated else ''}"
    if basis.joint is not None:
        margins = np.array2string(basis.joint.margins[:basis.rank + 2], precision=3)
        why = (f"judged on all coordinates together, {basis.rank} singular values of the "
               f"noise-whitened X stand above the noise edge (in units of the threshold: "
               f"{margins} ...; {noise}); the data support coordinate(s) "
               f"{sorted(basis.keep)}, and {list(basis.redundant)} add nothing above the "
               f"noise (the paper's sequential test: rank {basis.sequential_rank})")
    else:
        low = np.array2string(basis.residuals[list(basis.redundant)], precision=3)
        why = (f"the basis functions of coordinate(s) {list(basis.redundant)} are at the "
               f"noise level (residuals {low} <= threshold {basis.threshold:.3g}, {noise})")
    fisher = ("" if determined is None else
              f" The fit determines the matrix only to {determined:.2g} (relative standard "
              "deviation).")
    warnings.warn(
        f"the dynamical rank of X is {basis.rank}, below the model order R = {R}: "
        f"{why}.{fisher} The identified matrix "
        "fits this data but is not unique to the structure (Eq. 19, N1 <= R < N2): use "
        "fewer coordinates (coordinates='auto') or a band where more modes respond.",
        NonUniqueWarning,
        stacklevel=stacklevel,
    )


def warn_if_weak(basis, R, stacklevel: int = 4) -> bool:
    """Warn :class:`NonUniqueWarning` when the ``R``-th term of the joint rank test is weak.

    For the linear estimators, which have no fit information to judge by: the rank
    is ``R`` but the weakest term stands under :data:`~specbasis.dynrank.WEAK_MARGIN`
    times its threshold, so the matrix along it is known to about the inverse of
    that. Returns whether it warned.
    """
    if basis.joint is None or basis.rank < R or R < 1:
        return False
    margin = float(basis.joint.margins[R - 1])
    if margin >= WEAK_MARGIN:
        return False
    warnings.warn(
        f"the dynamical rank of X is R = {R}, but the weakest of its terms stands only "
        f"{margin:.2g} x over the noise edge (judged on all coordinates together): the "
        f"matrix along it is known to about 1/{margin:.2g} of itself, so the linear "
        "estimate fits this data but is not unique to the structure (Eq. 19); "
        "refine=True judges it by the fit's information, or use fewer coordinates "
        "(coordinates='auto') or a band where more modes respond.",
        NonUniqueWarning, stacklevel=stacklevel)
    return True


def bracket_pinv(basis, data, force_sign, terms, power, iv=False) -> np.ndarray:
    """``[s F + Σ c_k L_k X Ω^p_k] Ω^power X⁺`` for the equations (20)–(24).

    ``terms`` is a list of ``(c_k, L_k, p_k)``: a scalar, a real (R, R) model
    matrix and a power of ω. The bracket is formed block by block of columns
    and handed to :meth:`SpectralBasis.apply_pinv`, so it is never held
    whole. Forming it first lets the large terms (K X against M X Ω², say)
    cancel column by column at working precision before the pseudoinverse,
    instead of after it where the cancellation would amplify its error.

    With ``iv``, ``basis`` is that of the instrument ``G`` and the result is
    ``(B G⁺)(X G⁺)⁻¹``: the rows of ``X`` ride along with the bracket through
    the same pass, and the R×R system is solved at the end.
    """
    X, F, w = data.X, data.forces, data.omega
    stacked = np.vstack([L for _, L, _ in terms])  # real (n_terms·R, R)
    R = data.R

    def block(cols):
        wb = w[cols]
        # A real matrix times complex data is a real product on the interleaved
        # (re, im) pairs: half the flops of a complex one, and no copies.
        LX = (stacked @ X[:, cols].view(np.float64)).view(complex)
        out = force_sign * F[:, cols] + 0j
        for k, (c, _, p) in enumerate(terms):
            term = LX[k * R : (k + 1) * R]
            term *= c if p == 0 else c * wb**p
            out += term
        if power:
            out *= wb**power
        if iv:
            out = np.vstack([out, X[:, cols]])
        return out

    P = basis.apply_pinv(block)
    if not iv:
        return P
    BG, XG = P[:R], P[R:]
    # W = (B G⁺)(X G⁺)⁻¹  ⇔  (X G⁺)ᵀ Wᵀ = (B G⁺)ᵀ. X G⁺ is I for G = X, near I for a
    # good instrument; singular only if the instrument is unrelated to X.
    if not np.linalg.cond(XG) < 1.0 / np.finfo(float).eps:
        raise SpecbasisError(
            "data: the instruments of the IV estimate are uncorrelated with X (X G⁺ is "
            "singular); use weighting='column-norm'"
        )
    return np.linalg.solve(XG.T, BG.T).T
