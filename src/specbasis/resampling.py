"""What the bootstrap resamples and how it refits fast: resampling units and the weighted fit.

:func:`resampling_units` and :func:`unit_counts` draw the resamples of
:mod:`specbasis.uncertainty` — frequency lines (all load cases of a line
together), columns within each load case, or runs of consecutive lines (circular
block bootstrap) — as integer multiplicities per unit. :class:`Regression` is
the fast path of the least-squares estimators (``weighting="none"`` and
``"column-norm"``): the column-weighted fit ``W_c = (B c Q) H⁻¹ Rq⁻ᴴ`` for all
resamples at once, from the QR factorisation ``Xᴴ = Q Rq`` of the plain
identification (see :mod:`specbasis.uncertainty` for the derivation and its
measured speed).
"""

from __future__ import annotations

import inspect
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ._linalg import column_norms
from ._validate import system_matrix
from .data import ResponseData
from .errors import SpecbasisError
from .estimators import mean_of, measured
from .identify import identify_complex_stiffness, identify_damping
from .windowcorrection import correction, data_window, unshifted_data

__all__ = [
    "GEMM_MAX_R", "Regression", "as_repeats", "equation_terms", "resampling_units", "unit_counts",
    "window_free",
]

# Complex values per block of per-column outer products (4 MiB).
BLOCK_ELEMENTS = 2**18

# Largest model order for which all resamples are formed by one real GEMM of the
# counts with the per-column outer products (n_b × 1.5 R² outputs); above, one
# resample at a time (measured: the GEMM is 2–2.6x faster at R = 20 and 60,
# slower at R = 100 where its blocks get skinny).
GEMM_MAX_R = 64

# A resample whose H = Qᴴ c Q has an eigenvalue ratio below this is singular.
SINGULAR_RTOL = 1e-12


def as_repeats(data) -> tuple[ResponseData, ...]:
    """``data`` (one ResponseData or a sequence of repeats) as a tuple of repeats."""
    if isinstance(data, ResponseData):
        return (data,)
    if isinstance(data, Sequence) and not isinstance(data, (str, bytes)) and len(data) > 0:
        if all(isinstance(d, ResponseData) for d in data):
            return tuple(data)
    raise SpecbasisError(
        "data: expected a ResponseData or a non-empty sequence of ResponseData repeats, got "
        f"{type(data).__name__}"
    )


def resampling_units(first: ResponseData, method: str):
    """Resampling unit of each data column, strata of units, and a label.

    Returns ``units`` (N,) with values ``0..n_units-1`` numbered in frequency
    order within each stratum, and ``strata`` as a list of unit-index arrays.
    """
    w, lc = first.omega, first.load_case
    cases = np.unique(lc)
    if method == "lines":
        uniq, line = np.unique(w, return_inverse=True)
        pair = lc.astype(np.int64) * uniq.size + line
        if np.all(np.bincount(line) == cases.size) and np.unique(pair).size == lc.size:
            label = "lines" if cases.size == 1 else f"lines ({cases.size} load cases together)"
            return line, [np.arange(uniq.size)], label
        method = "columns"
    # Columns, stratified by load case; units numbered by (load case, omega).
    order = np.lexsort((w, lc))
    units = np.empty(lc.size, dtype=np.intp)
    units[order] = np.arange(lc.size)
    sizes = np.array([np.count_nonzero(lc == c) for c in cases])
    bounds = np.concatenate([[0], np.cumsum(sizes)])
    strata = [np.arange(bounds[k], bounds[k + 1]) for k in range(cases.size)]
    label = "columns" if cases.size == 1 else f"columns (within each of {cases.size} load cases)"
    return units, strata, label


def unit_counts(gen, n_units, strata, n_resamples, L) -> np.ndarray:
    """Multiplicities (n_resamples, n_units) of a (circular block) bootstrap per stratum.

    Each stratum of ``n`` units receives exactly ``n`` draws: ``ceil(n / L)``
    runs of ``L`` consecutive units (wrapping around), the last one cut.
    """
    flat = []
    offsets = (np.arange(n_resamples) * n_units)[:, None]
    for members in strata:
        n = members.size
        Lk = min(L, n)
        n_blocks = -(-n // Lk)
        starts = gen.integers(0, n, size=(n_resamples, n_blocks))
        pos = (starts[:, :, None] + np.arange(Lk)).reshape(n_resamples, -1)[:, :n] % n
        flat.append((members[pos] + offsets).ravel())
    counts = np.bincount(np.concatenate(flat), minlength=n_resamples * n_units)
    return counts.reshape(n_resamples, n_units).astype(np.int32)


@dataclass
class Regression:
    """Least-squares columns of the fit and how to finish the estimate.

    ``B`` (R, N) is the bracket of the equation, ``Xᴴ = Q Rq`` the economic QR
    of the (weighted) responses (``Q`` is ``φᴴ``, ``Rq`` is ``Aᴴ``). With
    column weights ``c``, ``X c Q = Rqᴴ H`` with ``H = Qᴴ c Q`` Hermitian, so

        W_c = (B c Xᴴ)(X c Xᴴ)⁻¹ = (B c Q) H⁻¹ Rq⁻ᴴ,

    and with ``c = 1`` (``H = I``) this is ``B φᴴ A⁻¹ = B X⁺`` of Eq. (9).
    """

    B: np.ndarray
    Q: np.ndarray
    Rq: np.ndarray
    finish_kind: str

    @classmethod
    def build(cls, fn, reps, matrices, kwargs, column_norm: bool):
        """Least-squares columns (weighting "none" or "column-norm") as identify.py has them.

        With repeats, the fit is to the mean response and the mean force.
        """
        first = reps[0]
        terms, force_sign, power, finish = equation_terms(fn, first.R, matrices, kwargs)
        X, F = mean_of(reps)
        w = first.omega
        if column_norm:
            norms = column_norms(X)
            s = np.divide(1.0, norms, out=np.zeros_like(norms), where=norms > 0)
            X, F = X * s, F * s
        X = np.asarray(X, dtype=complex)
        B = force_sign * F + 0j
        for c, L, pw in terms:
            B += (L @ X) * (c if pw == 0 else c * w**pw)
        if power:
            B *= w**power
        Q, Rq = sla.qr(X.conj().T, mode="economic", check_finite=False)
        return cls(np.ascontiguousarray(B.T), np.ascontiguousarray(Q), Rq, finish)

    def solve(self, counts: np.ndarray, unit_of_col: np.ndarray) -> np.ndarray:
        """``W_b`` for each row of ``counts`` (n_b, n_units), column f weighted by
        ``counts[b, unit_of_col[f]]``; returns (n_b, R, R)."""
        R = self.Q.shape[1]
        n_b = counts.shape[0]
        if R <= GEMM_MAX_R:
            PB, H = self._products_gemm(counts, unit_of_col)
        else:
            PB, H = self._products_loop(counts, unit_of_col)
        lam = np.linalg.eigvalsh(H)
        bad = lam[:, 0] <= SINGULAR_RTOL * lam[:, -1]
        if bad.any():
            raise SpecbasisError(
                f"data: {int(bad.sum())} of {n_b} bootstrap resamples do not determine the "
                "matrix (their X X^H is singular): too few distinct frequency lines for the "
                f"model order R = {R}; use more lines, or block_length=1"
            )
        # Wp = PB H⁻¹  ⇔  Hᵀ Wpᵀ = PBᵀ, Hᵀ = conj(H).
        Wp = np.linalg.solve(H.conj(), PB.transpose(0, 2, 1)).transpose(0, 2, 1)
        # W = Wp Rq⁻ᴴ  ⇔  Rq Wᴴ = Wpᴴ, all resamples in one triangular solve.
        WH = sla.solve_triangular(self.Rq, Wp.reshape(n_b * R, R).conj().T, lower=False,
                                  check_finite=False)
        return WH.conj().T.reshape(n_b, R, R)

    def _products_gemm(self, counts, unit_of_col):
        """All resamples at once: per-column outer products, summed over each unit,
        times the (real) counts — one real GEMM per block of columns."""
        BT, Q = self.B, self.Q  # (N, R) each
        N, R = Q.shape
        n_b = counts.shape[0]
        iu, ju = np.triu_indices(R)
        width = R * R + iu.size
        order = np.argsort(unit_of_col, kind="stable")
        units = unit_of_col[order]
        step = max(16, BLOCK_ELEMENTS // width)
        P = np.zeros((n_b, width), dtype=complex)
        cnt = counts.astype(float)
        for c0 in range(0, N, step):
            cols = order[c0 : c0 + step]
            u = units[c0 : c0 + step]
            Qb = Q[cols]
            Z = np.empty((cols.size, width), dtype=complex)
            Z[:, : R * R] = np.einsum("fi,fj->fij", BT[cols], Qb).reshape(cols.size, R * R)
            Z[:, R * R :] = Qb.conj()[:, iu] * Qb[:, ju]
            starts = np.flatnonzero(np.r_[True, u[1:] != u[:-1]])
            if starts.size < cols.size:
                Z = np.add.reduceat(Z, starts, axis=0)
            P += (cnt[:, u[starts]] @ Z.view(np.float64)).view(complex)
        PB = P[:, : R * R].reshape(n_b, R, R)
        H = np.zeros((n_b, R, R), dtype=complex)
        H[:, iu, ju] = P[:, R * R :]
        H[:, ju, iu] = P[:, R * R :].conj()
        return PB, H

    def _products_loop(self, counts, unit_of_col):
        """One resample at a time (large R, where the outer products would not fit)."""
        BT, Q = self.B, self.Q
        N, R = Q.shape
        n_b = counts.shape[0]
        PB = np.empty((n_b, R, R), dtype=complex)
        H = np.empty((n_b, R, R), dtype=complex)
        QH = np.ascontiguousarray(Q.conj().T)
        for b in range(n_b):
            c = counts[b, unit_of_col].astype(float)
            Qc = Q * c[:, None]
            PB[b] = BT.T @ Qc
            H[b] = QH @ Qc
        return PB, H

    def finish(self, W: np.ndarray) -> np.ndarray:
        """The physical part of each ``W``: real symmetric damping or mass, symmetric K + iD."""
        Wt = W.transpose(0, 2, 1)
        if self.finish_kind == "damping":
            return np.ascontiguousarray(((-1j * (W + Wt)) / 2).real)
        if self.finish_kind == "complex":
            return (W + Wt) / 2
        return np.ascontiguousarray(((W + Wt) / 2).real)


def equation_terms(fn, R, matrices, kwargs):
    """Bracket of Eqs. (20)–(24) as in identify.py: terms, force sign, ω power, finish."""
    bound = inspect.signature(fn).bind(None, *matrices, **kwargs)
    bound.apply_defaults()
    a = bound.arguments
    if fn is identify_damping:
        M = system_matrix("M", a["M"], n=R)
        K = system_matrix("K", a["K"], n=R)
        if a["model"] == "viscous":  # Eq. (20): -i [F - K X + M X Ω²] Ω⁻¹ X⁺
            return [(-1.0, K, 0), (1.0, M, 2)], 1.0, -1, "damping"
        return [(1.0, M, 2), (-1.0, K, 0)], 1.0, 0, "damping"  # Eq. (21)
    if fn is identify_complex_stiffness:  # Eq. (22): [F + M X Ω²] X⁺
        return [(1.0, system_matrix("M", a["M"], n=R), 2)], 1.0, 0, "complex"
    # identify_mass, Eqs. (23)-(24): [i C X Ω + (K + iD) X - F] Ω⁻² X⁺
    terms = [(1.0, system_matrix("K", a["K"], n=R), 0)]
    if a.get("C") is not None:
        terms.append((1j, system_matrix("C", a["C"], n=R), 1))
    if a.get("D") is not None:
        terms.append((1j, system_matrix("D", a["D"], n=R), 0))
    return terms, -1.0, -2, "mass"


def window_free(fn, data, matrices, kwargs):
    """``data`` as ResponseData (one, or a list of repeats) on which ``fn``'s own equation
    at real ω is the one it fits: what the resamples are drawn from.

    FRFData are converted (:meth:`~specbasis.FRFData.to_response_data`). FRFs estimated
    under an exponential window, which ``fn`` undoes (``window_correction``, default
    True: :mod:`specbasis.windowcorrection`), are moved by
    :func:`~specbasis.windowcorrection.unshifted_data`, as ``fn``'s linear estimators
    move them: a resample's fit is then ``fn``'s on the resampled lines, the window's
    ``2σM`` left out of every replicate as it is of the estimate.
    """
    sigma, _ = correction(data_window(data), kwargs.get("window_correction", True))
    converted, variance = measured(data, None)
    if kwargs.get("refine") and (sigma or variance is not None):
        # A refined resample would be fitted to data without the variances that weight
        # the estimate, or (windowed) to the moved data, which are a start only.
        raise SpecbasisError(
            "refine: the bootstrap refits every resample, and a refined fit of FRFs that "
            "carry " + ("an exponential window" if sigma else "variances") + " cannot be "
            "redone on resampled lines here; bootstrap the linear estimate (refine=False, "
            "the default), or use the refined fit's own standard deviations "
            "(full_output=True: Identification.std)")
    if sigma == 0:
        return converted
    reps = as_repeats(converted)
    problem = _problem(fn, reps[0].R, matrices, kwargs)
    moved = [unshifted_data(problem, d, sigma) for d in reps]
    return moved[0] if isinstance(converted, ResponseData) else moved


def _problem(fn, R, matrices, kwargs):
    """The :class:`~specbasis.identification.Problem` ``fn`` builds of its known matrices."""
    from .problems import damping_problem, mass_problem, stiffness_problem

    bound = inspect.signature(fn).bind(None, *matrices, **kwargs)
    bound.apply_defaults()
    a = bound.arguments

    def known(name):
        return None if a.get(name) is None else system_matrix(name, a[name], n=R)

    if fn is identify_damping:
        return damping_problem(known("M"), known("K"), a["model"])
    if fn is identify_complex_stiffness:
        return stiffness_problem(known("M"))
    return mass_problem(known("K"), known("C"), known("D"))
