"""Identification of damping, complex stiffness and mass matrices, Eqs. (20)–(24)."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ._linalg import column_norms, real_symmetric_part, symmetric_part
from ._validate import real_number, system_matrix
from .basis import spectral_basis
from .data import ResponseData, require_nonzero_omega
from .errors import EmptyDataError, NonUniqueWarning, ShapeError, SpecbasisError

__all__ = [
    "DEFAULT_WEIGHTING",
    "REPEAT_WEIGHTINGS",
    "SINGLE_MEASUREMENT_WEIGHTINGS",
    "WEIGHTINGS",
    "identify_complex_stiffness",
    "identify_damping",
    "identify_mass",
    "resolve_weighting",
]

#: Estimators accepted by ``weighting=`` of the identify functions; the
#: equations and why each reduces the noise bias are in the Notes of
#: :func:`identify_damping`.
#:
#: ``"auto"`` (default)
#:     ``"iv"`` when ``data`` holds two or more repeats, else ``"column-norm"``.
#: ``"none"``
#:     The paper's estimator, Eqs. (20)–(24) with ``X⁺`` of Eq. (9), exactly.
#: ``"column-norm"``
#:     Each column of ``X`` and ``F`` divided by the norm of the column of ``X``.
#: ``"iv"``
#:     Instrumental variables with independent repeated measurements as the
#:     instruments (``data`` a sequence of at least 2 repeats), column-normalised.
#: ``"lag-iv"``
#:     Instrumental variables with the neighbouring frequency lines of the same
#:     measurement as the instruments, column-normalised (one measurement suffices;
#:     needs several lines per half-power bandwidth, and noise that is not strongly
#:     correlated from line to line).
#:
#: All are exact on noise-free data. With several repeats, every estimator but
#: ``"iv"`` works on the mean of the repeats.
WEIGHTINGS = ("auto", "none", "column-norm", "iv", "lag-iv")

#: The estimators that need at least two independent repeated measurements.
REPEAT_WEIGHTINGS = ("iv",)

#: The estimators that work with a single measurement (for callers, such as
#: condensation, that never have repeats).
SINGLE_MEASUREMENT_WEIGHTINGS = tuple(w for w in WEIGHTINGS if w not in REPEAT_WEIGHTINGS)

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

DAMPING_MODELS = ("viscous", "hysteretic")

# Relative tolerance to which the frequencies of repeats must agree.
_REPEAT_RTOL = 1e-9


@dataclass(frozen=True)
class _Columns:
    """Regression columns: the (weighted) ``X`` and ``F`` of the bracket and their ``ω``."""

    X: np.ndarray
    forces: np.ndarray
    omega: np.ndarray
    load_case: np.ndarray

    @property
    def R(self) -> int:
        return self.X.shape[0]


def _repeats(data) -> tuple[ResponseData, ...]:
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


def _inverse_norms(X: np.ndarray) -> np.ndarray:
    norms = column_norms(X)
    return np.divide(1.0, norms, out=np.zeros_like(norms), where=norms > 0)


def _lag_instrument(X, omega, load_case):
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


def _prepare(reps, weighting: str, noise: float | None, keep_check: bool = False):
    """Check uniqueness on the data; return the regression columns, the basis, the kind
    and (with ``keep_check``, else None) the basis of the uniqueness check.

    With ``iv`` False the estimate is ``B X⁺`` with ``basis`` that of
    ``columns.X`` (Eq. 9); with ``iv`` True it is ``(B G⁺)(X G⁺)⁻¹`` with
    ``basis`` that of the instrument ``G``.
    """
    scheme = resolve_weighting(weighting, len(reps))
    instrument, column_norm = _SCHEMES[scheme]
    if noise is not None:
        noise = real_number("noise", noise, minimum=0.0)
    first = reps[0]
    w, lc = first.omega, first.load_case
    p = len(reps)
    if p == 1:
        Xm, Fm = first.X, first.forces
    else:  # Eqs. (5)-(6) are linear: the mean response answers the mean force.
        Xm = sum(d.X for d in reps) / p
        Fm = sum(d.forces for d in reps) / p
    # Uniqueness (Eq. 19) is a property of the data, not of the estimator: it is
    # always judged on the unweighted X (the mean of the repeats, whose noise is
    # that of one repeat over sqrt(p)), as in the paper.
    check = spectral_basis(
        Xm, noise=None if noise is None else noise / np.sqrt(p), load_case=lc, check_finite=False
    )
    check.require_nonsingular()
    if check.rank < first.R:
        _warn_non_unique(check, first.R)
    if scheme == "none":
        return _Columns(Xm, Fm, w, lc), check, False, check if keep_check else None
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
            order, X, G = _lag_instrument(X, w, lc)
            if order is not None:
                F, w, lc = F[:, order], w[order], lc[order]
    if column_norm:
        s = _inverse_norms(X if G is None else G)
        X, F = X * s, F * s
        if G is not None:
            G *= s  # G is always a fresh array here
    cols = _Columns(np.ascontiguousarray(X, dtype=complex), F, w, lc)
    # Only the factorisation is needed here (noise=0 skips the noise estimate).
    basis = spectral_basis(cols.X if G is None else G, noise=0, check_finite=False)
    basis.require_nonsingular()
    return cols, basis, G is not None, check if keep_check else None


def _with_basis(A, check, return_basis: bool):
    return (A, check) if return_basis else A


def _warn_non_unique(basis, R):
    low = np.array2string(basis.residuals[list(basis.redundant)], precision=3)
    warnings.warn(
        f"the dynamical rank of X is {basis.rank}, below the model order R = {R}: "
        f"the basis functions of coordinate(s) {list(basis.redundant)} are at the noise "
        f"level (residuals {low}"
        f" <= threshold {basis.threshold:.3g}, noise {basis.noise:.3g}"
        f"{' estimated' if basis.noise_estimated else ''}). The identified matrix fits this "
        "data but is not unique to the structure (Eq. 19, N1 <= R < N2): use fewer "
        "coordinates or a band where more modes respond.",
        NonUniqueWarning,
        stacklevel=4,
    )


def _bracket_pinv(basis, data, force_sign, terms, power, iv=False) -> np.ndarray:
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


def identify_damping(
    data: ResponseData | Sequence[ResponseData],
    M,
    K,
    model: str = "viscous",
    weighting: str = DEFAULT_WEIGHTING,
    noise: float | None = None,
    *,
    return_basis: bool = False,
):
    """Damping matrix from forced responses, given mass and stiffness, Eqs. (20)–(21).

    Parameters
    ----------
    data : ResponseData or sequence of ResponseData
        Receptance responses ``X`` (R, N), forces ``F`` (R, N) and ``omega``
        (N,) rad/s; or independent repeated measurements of the same test
        (same shape, ``omega`` and ``load_case`` column by column; the forces
        may differ). Repeats serve as each other's instruments with
        ``weighting="iv"``; every other estimator uses their mean (``X`` and
        ``F``), which satisfies Eqs. (5)-(6) exactly because they are linear.
    M, K : array_like, shape (R, R)
        Known real symmetric mass and stiffness matrices (consistent units,
        e.g. kg and N/m).
    model : {"viscous", "hysteretic"}
        ``"viscous"``: ``C`` of Eq. (3), force ``iωC x`` (units N·s/m).
        ``"hysteretic"``: ``D`` of Eq. (4), force ``iD x`` (units N/m).
    weighting : {"auto", "none", "column-norm", "iv", "lag-iv"}
        The estimator (see Notes of :func:`identify_damping`). ``"auto"``
        (default): ``"iv"`` with two or more repeats, ``"column-norm"`` with
        one measurement. ``"none"`` is the paper's estimator exactly.
    noise : float, optional
        Relative rms noise of one measurement of ``X`` for the dynamical-rank
        check (see :func:`spectral_basis`; with ``p`` repeats their mean is
        checked with ``noise / sqrt(p)``); ``None`` estimates it.
    return_basis : bool
        Also return the :class:`SpectralBasis` of the uniqueness check (of
        the unweighted ``X``, the mean of the repeats), whose ``rank``,
        ``residuals`` and ``redundant`` say whether the result is unique, so
        a caller reporting them need not factorise ``X`` again.

    Returns
    -------
    ndarray, float, shape (R, R)
        The real symmetric part ¼(C + C̄ + Cᵀ + C^H) of the estimate.
    SpectralBasis
        Only with ``return_basis=True``: the uniqueness check's basis.

    Raises
    ------
    RedundantCoordinateError
        When ``X`` is singular to working precision (names the coordinates).
    ZeroFrequencyError
        A 0 rad/s column with the viscous model (Eq. 20 divides by ω).
    SpecbasisError
        Bad shapes or values of ``data``, ``M``, ``K`` or the options; an
        unknown ``weighting``; ``"iv"`` with fewer than 2 repeats;
        ``"lag-iv"`` with a load case of one line; repeats whose ``omega`` or
        ``load_case`` differ (``ShapeError`` when their shapes differ).

    Warns
    -----
    NonUniqueWarning
        When the dynamical rank of ``X`` is below ``R``. The check is made on
        the unweighted ``X`` (the mean of the repeats) whatever the
        estimator: uniqueness is a property of the data (Eq. 19).

    Notes
    -----
    Viscous, Eq. (20): ``C = -i [F - K X + M X Ω²] Ω⁻¹ X⁺``.
    Hysteretic, Eq. (21): ``D = -i {[F + M X Ω²] X⁺ - K}`` (the paper
    prints diag(φ_f²) for diag(ω_f²)). ``X⁺`` is the spectral-basis
    pseudoinverse of Eq. (9), applied without forming it
    (:meth:`SpectralBasis.apply_pinv`).

    **Estimators.** Each of Eqs. (20)–(24) is a linear fit ``Θ X = B``: the
    unknown ``Θ`` (``iC``, ``iD``, ``K + iD`` or ``M``) times the responses
    equals a bracket ``B`` of forces, responses and the known matrices,
    column by column (``B = [F - K X + M X Ω²] Ω⁻¹`` for Eq. 20,
    ``F + M X Ω² - K X`` for Eq. 21, ``F + M X Ω²`` for Eq. 22,
    ``[iC X Ω + (K + iD) X - F] Ω⁻²`` for Eqs. 23–24). On noise-free data
    ``Θ X = B`` holds exactly, so every estimator below returns ``Θ``.

    ``"none"`` — the paper: ``Θ = B X⁺ = B X^H (X X^H)⁻¹``. With measured
    ``X = X₀ + E`` (noise ``e_f`` in column ``f``, forces exact),
    ``B = Θ X - Z E``, where column ``f`` of ``Z E`` is ``Z_f e_f`` scaled by
    the equation's power of ``ω_f`` and ``Z_f = K - ω_f² M + iω_f C + iD`` is
    the dynamic stiffness. So ``B X⁺ = Θ - (Σ_f Z_f e_f x_f^H)(X X^H)⁻¹``,
    and since ``x_f`` contains ``e_f``, ``E[e_f x_f^H] = P_f = E[e_f e_f^H]``
    is not zero: the estimate is biased by about
    ``-(Σ_f Z_f P_f)(Σ_f x_f x_f^H)⁻¹``. Both sums grow like the number of
    lines, so the bias does not shrink with more lines (an errors-in-variables
    least-squares fit). For relative noise, ``P_f ∝ |x_f|²``: the few lines
    at the resonance peaks dominate both sums.

    ``"column-norm"`` — ``Θ = (B S)(X S)⁺ = B S² X^H (X S² X^H)⁻¹`` with
    ``S = diag(1/‖x_f‖)``, so every (line, load case) counts alike. The bias
    becomes ``-(Σ_f Z_f P_f / ‖x_f‖²)(Σ_f x_f x_f^H / ‖x_f‖²)⁻¹``: still
    there and still independent of the number of lines, but no longer
    driven by the resonance peaks, where ``|Z_f| ‖x_f‖`` is large compared
    with the force. It reduces the bias, it does not remove it.

    ``"iv"`` — instrumental variables with repeats: ``p ≥ 2`` independent
    measurements ``X_1 … X_p`` of the same test. Each repeat ``G = X_k``
    is the instrument of the regression of ``X̄_k`` = the mean of the other
    repeats (and ``F̄_k`` likewise); the ``p`` pairs are stacked as columns
    and ``Θ = (B S)(G S)⁺ [(X S)(G S)⁺]⁻¹ = (Σ B S² G^H)(Σ X S² G^H)⁻¹``,
    with ``S = diag(1/‖g_f‖)`` from the instrument. ``(G S)⁺`` is the
    spectral-basis pseudoinverse of Eq. (9) of the instrument,
    ``φ_G^H A_G⁻¹``, so the computation is the paper's with one extra R×R
    solve. For two repeats, ``Θ = (B₂ S₁² X₁^H + B₁ S₂² X₂^H)
    (X₂ S₁² X₁^H + X₁ S₂² X₂^H)⁻¹``. The noise of the regressor is
    independent of the instrument and of its weights, so
    ``E[Z_f e_f s_f² g_f^H] = 0``: the estimator is consistent — its bias
    vanishes as the lines grow (what remains is of order 1/N), its scatter
    falls like ``1/sqrt(N)``. The column normalisation is kept because
    without it the scatter, driven by the peaks, is much larger (measured:
    an unweighted IV gave 6 % median error of D where this gives 1.4 %, the
    paper's system at 5 % noise, 1,000 lines).

    ``"lag-iv"`` — the same with one measurement: the instrument of line
    ``f`` is ``g_f = (x_{f-1} + x_{f+1}) / 2``, the mean of the neighbouring
    lines of the same load case (columns sorted by ``ω`` within each load
    case; the one neighbour at the ends). Consistent when the noise is
    independent from line to line, and strongly correlated with ``x_f`` when
    there are several lines per half-power bandwidth. With coarser lines the
    instrument decorrelates at the peaks and the scatter grows (measured on
    the viscous chain with all resonances in band, 30 lines: C errors of
    8.5 % against 1.6 % for ``"column-norm"`` at 1 % noise). Noise correlated
    between adjacent lines (spectral estimates from windowed FFTs: about
    -2/3 for Hann) correlates the instrument with the noise and brings back
    roughly that fraction of the column-normalised bias (with a Hann-type
    correlation on the paper's system, measured errors stayed below those of
    ``"column-norm"``). Use it with several lines per half-power
    bandwidth: it is then consistent where ``"column-norm"`` is not, which
    matters most for the mass and on bands without all resonances.

    Averaging (any estimator but ``"iv"`` given repeats) — ``X̄`` and ``F̄``
    of ``p`` repeats satisfy ``Θ X̄ = B(X̄, F̄)`` exactly; the noise covariance
    ``P_f`` falls by ``p``, which reduces the bias but does not remove it
    (measured for ``"none"`` with two repeats: 37 % to 24 %, not to half,
    since the noise also inflates ``X X^H``).

    The noise study ``benchmarks/bench_noise.py``
    (``benchmarks/results/noise_study.md``) measures all of them.
    """
    if model not in DAMPING_MODELS:
        raise SpecbasisError(f"model: {model!r} is not one of {DAMPING_MODELS}")
    reps = _repeats(data)
    R = reps[0].R
    M = system_matrix("M", M, n=R)
    K = system_matrix("K", K, n=R)
    if model == "viscous":
        require_nonzero_omega(reps[0], "Eq. (20) (viscous damping)")
    cols, basis, iv, check = _prepare(reps, weighting, noise, return_basis)
    if model == "viscous":
        # Eq. (20): -i [F - K X + M X Ω²] Ω⁻¹ X⁺
        B = _bracket_pinv(basis, cols, 1.0, [(-1.0, K, 0), (1.0, M, 2)], power=-1, iv=iv)
    else:
        # Eq. (21): -i {[F + M X Ω²] X⁺ - K} = -i [F + M X Ω² - K X] X⁺, as X X⁺ = I.
        B = _bracket_pinv(basis, cols, 1.0, [(1.0, M, 2), (-1.0, K, 0)], power=0, iv=iv)
    return _with_basis(real_symmetric_part(-1j * B), check, return_basis)


def identify_complex_stiffness(
    data: ResponseData | Sequence[ResponseData],
    M,
    weighting: str = DEFAULT_WEIGHTING,
    noise: float | None = None,
    *,
    return_basis: bool = False,
):
    """Complex stiffness ``K + iD`` from forced responses, given mass, Eq. (22).

    Parameters
    ----------
    data : ResponseData or sequence of ResponseData
        Receptance responses ``X`` (R, N), forces ``F`` (R, N) and ``omega``
        (N,) rad/s; or independent repeated measurements of the same test
        (same shape, ``omega`` and ``load_case`` column by column; the forces
        may differ). Repeats serve as each other's instruments with
        ``weighting="iv"``; every other estimator uses their mean (``X`` and
        ``F``), which satisfies Eqs. (5)-(6) exactly because they are linear.
    M : array_like, shape (R, R)
        Known real symmetric mass matrix.
    weighting : {"auto", "none", "column-norm", "iv", "lag-iv"}
        The estimator (see Notes of :func:`identify_damping`). ``"auto"``
        (default): ``"iv"`` with two or more repeats, ``"column-norm"`` with
        one measurement. ``"none"`` is the paper's estimator exactly.
    noise : float, optional
        Relative rms noise of one measurement of ``X`` for the dynamical-rank
        check (see :func:`spectral_basis`; with ``p`` repeats their mean is
        checked with ``noise / sqrt(p)``); ``None`` estimates it.
    return_basis : bool
        Also return the :class:`SpectralBasis` of the uniqueness check (of
        the unweighted ``X``, the mean of the repeats), whose ``rank``,
        ``residuals`` and ``redundant`` say whether the result is unique, so
        a caller reporting them need not factorise ``X`` again.

    Returns
    -------
    ndarray, complex, shape (R, R)
        The symmetric part ½(K + Kᵀ) of ``[F + M X Ω²] X⁺``; its real part is
        the stiffness ``K``, its imaginary part the hysteretic damping ``D``.
    SpectralBasis
        Only with ``return_basis=True``: the uniqueness check's basis.

    Raises
    ------
    RedundantCoordinateError, SpecbasisError
        As :func:`identify_damping`.

    Warns
    -----
    NonUniqueWarning
        When the dynamical rank of ``X`` is below ``R`` (as :func:`identify_damping`).

    Notes
    -----
    Eq. (22) is the fit ``(K + iD) X = F + M X Ω²``; the estimators and their
    bias are described in the Notes of :func:`identify_damping`.
    """
    reps = _repeats(data)
    M = system_matrix("M", M, n=reps[0].R)
    cols, basis, iv, check = _prepare(reps, weighting, noise, return_basis)
    Kc = _bracket_pinv(basis, cols, 1.0, [(1.0, M, 2)], power=0, iv=iv)  # Eq. (22)
    return _with_basis(symmetric_part(Kc), check, return_basis)


def identify_mass(
    data: ResponseData | Sequence[ResponseData],
    K,
    C=None,
    D=None,
    weighting: str = DEFAULT_WEIGHTING,
    noise: float | None = None,
    *,
    return_basis: bool = False,
):
    """Mass matrix from forced responses, given stiffness and damping, Eqs. (23)–(24).

    Parameters
    ----------
    data : ResponseData or sequence of ResponseData
        Receptance responses ``X`` (R, N), forces ``F`` (R, N) and ``omega``
        (N,) rad/s; or independent repeated measurements of the same test
        (same shape, ``omega`` and ``load_case`` column by column; the forces
        may differ). Repeats serve as each other's instruments with
        ``weighting="iv"``; every other estimator uses their mean (``X`` and
        ``F``), which satisfies Eqs. (5)-(6) exactly because they are linear. ``omega`` must be
        non-zero.
    K : array_like, shape (R, R)
        Known real symmetric stiffness matrix.
    C : array_like, shape (R, R), optional
        Known viscous damping (Eq. 23).
    D : array_like, shape (R, R), optional
        Known hysteretic damping (Eq. 24). Give at most one of ``C``, ``D``;
        with neither the model is undamped (Eq. 23 with ``C = 0``).
    weighting : {"auto", "none", "column-norm", "iv", "lag-iv"}
        The estimator (see Notes of :func:`identify_damping`). ``"auto"``
        (default): ``"iv"`` with two or more repeats, ``"column-norm"`` with
        one measurement. ``"none"`` is the paper's estimator exactly.
    noise : float, optional
        Relative rms noise of one measurement of ``X`` for the dynamical-rank
        check (see :func:`spectral_basis`; with ``p`` repeats their mean is
        checked with ``noise / sqrt(p)``); ``None`` estimates it.
    return_basis : bool
        Also return the :class:`SpectralBasis` of the uniqueness check (of
        the unweighted ``X``, the mean of the repeats), whose ``rank``,
        ``residuals`` and ``redundant`` say whether the result is unique, so
        a caller reporting them need not factorise ``X`` again.

    Returns
    -------
    ndarray, float, shape (R, R)
        The real symmetric part of ``[iC X Ω + K X - F] Ω⁻² X⁺`` (Eq. 23) or
        of ``[(K + iD) X - F] Ω⁻² X⁺`` (Eq. 24).
    SpectralBasis
        Only with ``return_basis=True``: the uniqueness check's basis.

    Raises
    ------
    ZeroFrequencyError
        A 0 rad/s column (both equations divide by ω²).
    RedundantCoordinateError, SpecbasisError
        As :func:`identify_damping`; also when both ``C`` and ``D`` are given.

    Warns
    -----
    NonUniqueWarning
        When the dynamical rank of ``X`` is below ``R`` (as :func:`identify_damping`).

    Notes
    -----
    Eqs. (23)–(24) are the fit ``M X = [iC X Ω + (K + iD) X - F] Ω⁻²``; the
    estimators and their bias are described in the Notes of
    :func:`identify_damping`. The ``Ω⁻²`` makes the mass the most
    noise-sensitive of the three: the low lines, where ``M X Ω²`` is small
    against ``K X``, carry little information on ``M`` and much noise.
    """
    if C is not None and D is not None:
        raise SpecbasisError(
            "C, D: give the viscous damping C (Eq. 23) or the hysteretic damping D (Eq. 24), "
            "not both"
        )
    reps = _repeats(data)
    R = reps[0].R
    terms = [(1.0, system_matrix("K", K, n=R), 0)]
    if C is not None:
        terms.append((1j, system_matrix("C", C, n=R), 1))  # Eq. (23): i C X Ω
    if D is not None:
        terms.append((1j, system_matrix("D", D, n=R), 0))  # Eq. (24): i D X
    require_nonzero_omega(reps[0], "Eqs. (23)-(24) (mass)")
    cols, basis, iv, check = _prepare(reps, weighting, noise, return_basis)
    # [i C X Ω + (K + iD) X - F] Ω⁻² X⁺
    A = real_symmetric_part(_bracket_pinv(basis, cols, -1.0, terms, power=-2, iv=iv))
    return _with_basis(A, check, return_basis)
