"""Reduction of large FE models to retained coordinates over a band, Eqs. (25)–(32).

One entry point, :func:`condense`, dispatching to one small function per
method; all share :class:`Partition`, which splits the model into retained
(R) and other (S) coordinates and factorises an S–S block once.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, fields

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ._linalg import symmetric_part
from ._validate import frequencies, index_array, integer, real_number, system_matrix
from .basis import spectral_basis
from .data import ResponseData
from .errors import (
    MatrixPropertyError,
    NonUniqueWarning,
    NotPositiveDefiniteWarning,
    OvertruncationWarning,
    RedundantCoordinateError,
    SingularPartitionError,
    SpecbasisError,
    SuspectInputWarning,
)
from .identify import SINGLE_MEASUREMENT_WEIGHTINGS as WEIGHTINGS
from .identify import identify_mass
from .system import System

__all__ = ["METHODS", "LOAD_CASES", "Condensation", "Partition", "condense"]

METHODS = ("spectral", "guyan", "irs", "iterated-irs", "serep", "kidder")

#: Load cases of the spectral method: one unit force per retained coordinate,
#: or the paper's single load case with a unit force at every one.
LOAD_CASES = ("per-coordinate", "all-ones")

# Smallest |pivot| of an LU factorisation, relative to the largest, below
# which the factored block is treated as singular (rigid-body motion left).
_PIVOT_RTOL = 1e3 * np.finfo(float).eps


@dataclass(frozen=True, eq=False)
class Condensation:
    """A condensed model and how it was made: ``condense(..., full_output=True)``.

    Attributes
    ----------
    model : System
        The reduced model, ``System(M_R, K_R, retained=retained)``.
    method : str
        The method used.
    R, L : int
        Orders of the reduced and of the full model.
    basis_residuals : numpy.ndarray, shape (R,), or None
        Spectral method: Gram–Schmidt residual of each retained coordinate in
        the spectral basis of ``X_R``.
    dynamic_rank : int or None
        Spectral method: dynamical rank of ``X_R``.
    load_cases, weighting : str or None
        Spectral method: the load cases and the weighting of the Eq. (32) fit.
    iterations : int or None
        Iterated IRS: iterations taken.
    eigenvalue_changes : tuple of float or None
        Iterated IRS: largest relative change of the reduced eigenvalues per
        iteration.
    modes_below_band_top : int or None
        Modes of the full model at or below the band top (rigid-body modes
        included): ``N1`` of Eq. (19). None without ``omega``.
    band_rad_s : tuple of float or None
        ``(min, max)`` of ``omega``, rad/s.
    full_natural_frequencies, reduced_natural_frequencies : numpy.ndarray or None
        Undamped natural frequencies (rad/s) of the full model up to the band
        top, and all of the reduced model's (NaN when ``M_R`` is not positive
        definite).
    """

    model: System
    method: str
    R: int
    L: int
    basis_residuals: np.ndarray | None = None
    dynamic_rank: int | None = None
    load_cases: str | None = None
    weighting: str | None = None
    iterations: int | None = None
    eigenvalue_changes: tuple | None = None
    modes_below_band_top: int | None = None
    band_rad_s: tuple | None = None
    full_natural_frequencies: np.ndarray | None = None
    reduced_natural_frequencies: np.ndarray | None = None

    def as_dict(self) -> dict:
        """The diagnostics as plain Python values (lists, not arrays), without ``model``.

        Only the entries that apply are included; this is the dict that
        ``condense(..., return_info=True)`` returns beside the model.
        """
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "model" or value is None:
                continue
            if isinstance(value, np.ndarray | tuple):
                value = np.asarray(value).tolist()
            out[f.name] = value
        return out


class Partition:
    """A model split into retained coordinates R and the others S, Eqs. (25)–(26).

    Parameters
    ----------
    M, K : ndarray or scipy.sparse matrix, shape (L, L)
        Real symmetric mass and stiffness of the large model.
    retained : sequence of int, length R
        Indices of the retained coordinates, in the order of the reduced model.
    shift : float
        Static reductions use ``K + shift·M`` for their transformation (a
        free–free model whose retained coordinates leave rigid-body motion);
        projections always use the true ``K``.

    Notes
    -----
    Blocks are taken once; an S–S block is factorised once per matrix
    (sparse LU or dense LU) and reused for every right-hand side. Nothing of
    size S×S is ever inverted or densified.
    """

    def __init__(self, M, K, retained, shift: float = 0.0):
        self.M, self.K = M, K
        self.K_static = K + shift * M if shift else K
        self.L = K.shape[0]
        self.r = index_array("retained", retained, self.L,
                             of=f"the {self.L} coordinates of the model")
        mask = np.ones(self.L, dtype=bool)
        mask[self.r] = False
        self.s = np.flatnonzero(mask)
        self.sparse = sp.issparse(K) or sp.issparse(M)

    @property
    def R(self) -> int:
        return self.r.size

    def block(self, A, rows: str, cols: str):
        """Sub-matrix ``A[rows, cols]`` with rows/cols "r" or "s" (sparse stays sparse)."""
        i, j = getattr(self, rows), getattr(self, cols)
        if sp.issparse(A):
            return sp.csr_array(A)[i][:, j]
        return A[np.ix_(i, j)]

    def factor_ss(self, Z, what: str):
        """A solver ``b -> Z_SS⁻¹ b`` for the S–S block of ``Z`` (factorised now).

        Raises :class:`SingularPartitionError` naming ``what`` when the block is
        singular — for a stiffness, when the retained coordinates do not hold
        the rest of the structure against rigid-body motion.
        """
        if self.s.size == 0:  # R = L: nothing condensed out
            return lambda b: np.zeros((0,) + np.shape(b)[1:])
        Zss = self.block(Z, "s", "s")
        if sp.issparse(Zss):
            try:
                lu = spla.splu(sp.csc_array(Zss))
            except RuntimeError:
                lu = None
            piv = np.abs(lu.U.diagonal()) if lu is not None else np.zeros(1)
        else:
            try:
                with warnings.catch_warnings():
                    # Singularity is judged below from the pivots, with a message.
                    warnings.simplefilter("ignore", sla.LinAlgWarning)
                    lu = sla.lu_factor(Zss, check_finite=False)
            except (np.linalg.LinAlgError, ValueError):
                lu = None
            piv = np.abs(np.diag(lu[0])) if lu is not None else np.zeros(1)
        if lu is None or piv.min() <= _PIVOT_RTOL * max(piv.max(), np.finfo(float).tiny):
            raise SingularPartitionError(
                f"{what}: its block at the {self.s.size} condensed-out coordinates is singular "
                f"(smallest/largest LU pivot {piv.min() / max(piv.max(), 1e-300):.1e}): the "
                f"retained coordinates {self.r.tolist()[:12]}{'...' if self.R > 12 else ''} "
                "do not hold the rest of the model (rigid-body motion of the condensed-out part "
                "remains). Retain coordinates that restrain every rigid-body motion, or "
                "condense a shifted stiffness K + sigma M with sigma > 0 (shift=sigma)."
            )
        if sp.issparse(Zss):
            return lambda b: lu.solve(np.asarray(b))
        return lambda b: sla.lu_solve(lu, b, check_finite=False)

    def static_transformation(self, solve_ss, Z) -> np.ndarray:
        """``T = [I; -Z_SS⁻¹ Z_SR]`` (L, R): Guyan for Z = K, Kidder for Z = K − ω0²M."""
        T = np.zeros((self.L, self.R))
        T[self.r, np.arange(self.R)] = 1.0
        Zsr = self.block(Z, "s", "r")
        T[self.s] = -solve_ss(Zsr.toarray() if sp.issparse(Zsr) else Zsr)
        return T

    def project(self, T) -> tuple[np.ndarray, np.ndarray]:
        """``(Tᵀ M T, Tᵀ K T)``, symmetrised."""
        return symmetric_part(T.T @ (self.M @ T)), symmetric_part(T.T @ (self.K @ T))


def _eigh_lowest(M, K, n_modes: int, shift: float | None = None):
    """The lowest ``n_modes`` eigenpairs of ``K ψ = λ M ψ`` (ψᵀ M ψ = I).

    Sparse models use shift-invert Lanczos about a negative shift, so a
    singular K (free–free model) factorises.
    """
    L = K.shape[0]
    if not (sp.issparse(K) or sp.issparse(M)) or L <= 600 or n_modes >= L - 1:
        Kd = K.toarray() if sp.issparse(K) else K
        Md = M.toarray() if sp.issparse(M) else M
        try:
            lam, psi = sla.eigh(Kd, Md, subset_by_index=[0, n_modes - 1])
        except np.linalg.LinAlgError:
            raise MatrixPropertyError(
                "M: must be positive definite for the eigenproblem K psi = lambda M psi "
                "(its Cholesky factorisation failed)"
            ) from None
        return np.clip(lam, 0, None), psi
    Kc, Mc = sp.csc_array(K), sp.csc_array(M)
    if shift is None:
        # A shift below every eigenvalue and of the order of the lowest ones: the
        # Rayleigh quotients of the unit vectors bound the spectrum's scale from above.
        ratio = np.asarray(Kc.diagonal()) / np.asarray(Mc.diagonal())
        shift = -1e-6 * float(np.median(ratio[np.isfinite(ratio) & (ratio > 0)]))
    lam, psi = spla.eigsh(Kc, k=n_modes, M=Mc, sigma=shift, which="LM")
    order = np.argsort(lam)
    return np.clip(lam[order], 0, None), psi[:, order]


def _count_modes_below(M, K, w_max: float, start: int) -> tuple[int, np.ndarray]:
    """Number of natural frequencies ≤ ``w_max`` (rigid-body modes included)."""
    L = K.shape[0]
    k = min(max(start, 4), L)
    while True:
        lam, _ = _eigh_lowest(M, K, k)
        wn = np.sqrt(lam)
        if wn[-1] > w_max or k >= L:
            return int(np.count_nonzero(wn <= w_max)), wn
        k = min(2 * k, L)


# ---------------------------------------------------------------- methods


def _guyan(part: Partition, **_):
    solve = part.factor_ss(part.K_static, "K")
    return part.project(part.static_transformation(solve, part.K_static))


def _irs_iterations(part: Partition, max_iter: int, tol: float):
    """O'Callahan's IRS (one step) or its iteration (Friswell et al. 1995)."""
    solve = part.factor_ss(part.K_static, "K")
    T_g = part.static_transformation(solve, part.K_static)
    T = T_g
    Mr, Kr = part.project(T)
    history = []
    for _ in range(max_iter):
        # T_{i+1} = T_G + S M T_i M_i⁻¹ K_i,  S = [[0, 0], [0, K_SS⁻¹]].
        MT = part.M @ T
        corr = np.zeros_like(T)
        corr[part.s] = solve(np.asarray(MT)[part.s])
        T_new = T_g + corr @ np.linalg.solve(Mr, Kr)
        Mr_new, Kr_new = part.project(T_new)
        lam_new = sla.eigh(Kr_new, Mr_new, eigvals_only=True)
        lam_old = sla.eigh(Kr, Mr, eigvals_only=True)
        change = np.max(np.abs(lam_new - lam_old) / np.maximum(np.abs(lam_new), 1e-300))
        history.append(float(change))
        T, Mr, Kr = T_new, Mr_new, Kr_new
        if change < tol:
            break
    return Mr, Kr, history, len(history)


def _irs(part: Partition, **_):
    Mr, Kr, _, _ = _irs_iterations(part, max_iter=1, tol=0.0)
    return Mr, Kr


def _iterated_irs(part: Partition, max_iter=200, tol=1e-10, info=None, **_):
    Mr, Kr, history, n_iter = _irs_iterations(part, max_iter, tol)
    if info is not None:
        info.update(iterations=n_iter, eigenvalue_changes=history)
    if history[-1] >= tol:
        warnings.warn(
            f"iterated IRS did not converge in {n_iter} iterations (last relative eigenvalue "
            f"change {history[-1]:.2e} >= tol {tol:.1e})",
            RuntimeWarning,
            stacklevel=4,
        )
    return Mr, Kr


# Ψ_R with a singular value below this fraction of its largest is rank deficient: its
# pseudoinverse would be built from rounding.
_SEREP_RCOND = 1e-8


def _serep(part: Partition, n_modes=None, **_):
    m = part.R if n_modes is None else int(n_modes)
    if not 1 <= m <= part.R:
        raise SpecbasisError(
            f"n_modes: SEREP needs 1 <= n_modes <= R = {part.R} modes, got {n_modes}"
        )
    _, psi = _eigh_lowest(part.M, part.K, m)
    psi_r = psi[part.r]
    sv = np.linalg.svd(psi_r, compute_uv=False)
    if sv[-1] <= _SEREP_RCOND * sv[0]:
        # Which coordinates: those a pivoted QR of Ψ_Rᵀ leaves last (the least independent).
        rank = int(np.sum(sv > _SEREP_RCOND * sv[0]))
        piv = sla.qr(psi_r.T, pivoting=True, mode="r")[1]
        bad = sorted(int(part.r[i]) for i in piv[rank:]) if m == part.R else []
        raise RedundantCoordinateError(
            f"retained: the first {m} modes are not independent at the retained coordinates "
            f"(Ψ_R has rank {rank}, singular values {sv[-1]:.2g} .. {sv[0]:.2g}): some mode "
            "vanishes at all of them or two modes look alike there (symmetry), so SEREP's "
            "T = Ψ Ψ_R⁺ is undefined. Retain coordinates where every mode of the band moves"
            + (f"; the least independent: {bad}" if bad else ""),
            bad,
        )
    # T = Ψ Ψ_R⁺: exact for the retained modes whatever the other coordinates do.
    T = psi @ np.linalg.pinv(psi_r)
    return part.project(T)


def _kidder(part: Partition, frequency=None, omega=None, **_):
    if frequency is None:
        if omega is None:
            raise SpecbasisError(
                "frequency: Kidder's method needs the frequency (rad/s) to be exact at"
            )
        frequency = float(np.median(omega))
    Z = part.K - frequency**2 * part.M
    solve = part.factor_ss(Z, f"K - omega0^2 M at omega0 = {frequency:.6g} rad/s")
    return part.project(part.static_transformation(solve, Z))


def _spectral(part, omega, load_cases="per-coordinate", weighting="none", noise=0.0,
              frf_method="auto", info=None, **_):
    """Eqs. (27)–(32): K_R by static reduction, M_R through the spectral basis of X_R."""
    if load_cases not in LOAD_CASES:
        raise SpecbasisError(f"load_cases: {load_cases!r} is not one of {LOAD_CASES}")
    if weighting not in WEIGHTINGS:
        raise SpecbasisError(f"weighting: {weighting!r} is not one of {WEIGHTINGS}")
    if omega is None:
        raise SpecbasisError("omega: the spectral method needs the band's frequency lines (rad/s)")
    w = frequencies("omega", omega, nonzero=True)
    _, Kr = _guyan(part)  # Eq. (31)
    # Eq. (27) by solving the full model (never forming Z_SS⁻¹).
    H = System(part.M, part.K).frf(w, coordinates=part.r, method=frf_method)
    if load_cases == "per-coordinate":
        data = ResponseData.from_frf(H, w)
    else:
        X = H.sum(axis=2).T  # response to a unit force at every retained coordinate
        data = ResponseData(X, np.ones(X.shape), w)
    basis = spectral_basis(data.X, noise=noise, load_case=data.load_case, check_finite=False)
    labels = part.r
    if basis.singular:
        bad = [int(labels[i]) for i in basis.singular]
        raise RedundantCoordinateError(
            f"retained: the responses at retained coordinate(s) {bad} are linear combinations "
            f"of those before them (Gram–Schmidt residual(s) "
            f"{np.array2string(basis.residuals[list(basis.singular)], precision=2)}) with "
            f"load_cases={load_cases!r}: X_R is singular and Eq. (32) has no unique solution. "
            + (
                "With one all-ones load case symmetry can do this; use "
                "load_cases='per-coordinate'."
                if load_cases == "all-ones"
                else "Retain other coordinates."
            ),
            bad,
        )
    if basis.rank < part.R:
        warnings.warn(
            f"the dynamical rank of X_R is {basis.rank} < R = {part.R}: retained coordinate(s) "
            f"{[int(labels[i]) for i in basis.redundant]} add nothing above the noise level "
            f"{basis.noise:.2g}; M_R is not unique to the structure (Eq. 19)",
            NonUniqueWarning,
            stacklevel=4,
        )
    with warnings.catch_warnings():
        # Reported above with the global coordinate numbers (and the definiteness of M_R
        # by _diagnose, for every method).
        warnings.simplefilter("ignore", NonUniqueWarning)
        warnings.simplefilter("ignore", NotPositiveDefiniteWarning)
        warnings.simplefilter("ignore", SuspectInputWarning)
        # Eq. (32) as the paper has it: the linear fit (the refinement is identification's).
        Mr = identify_mass(data, Kr, weighting=weighting, noise=noise, refine=False)
    if info is not None:
        info.update(
            basis_residuals=basis.residuals.tolist(),
            dynamic_rank=basis.rank,
            load_cases=load_cases,
            weighting=weighting,
        )
    return Mr, Kr


_DISPATCH = {
    "spectral": _spectral,
    "guyan": _guyan,
    "irs": _irs,
    "iterated-irs": _iterated_irs,
    "serep": _serep,
    "kidder": _kidder,
}


def condense(
    M,
    K,
    retained,
    omega=None,
    method: str = "spectral",
    *,
    load_cases: str = "per-coordinate",
    weighting: str = "none",
    noise: float | None = 0.0,
    n_modes: int | None = None,
    frequency: float | None = None,
    max_iter: int = 200,
    tol: float = 1e-10,
    shift: float = 0.0,
    frf_method: str = "auto",
    check: bool = True,
    full_output: bool = False,
    return_info: bool = False,
):
    """Reduce a large model (M_L, K_L) to the retained coordinates over a band.

    Parameters
    ----------
    M, K : ndarray or scipy.sparse matrix, shape (L, L)
        Real symmetric mass and stiffness of the large (FE) model.
    retained : sequence of int, length R
        Indices of the coordinates the reduced model keeps, in its order.
    omega : array_like, shape (n_freq,), optional
        Frequency lines of the band ω_1 ≤ ω < ω_F, rad/s, non-zero. Needed
        by ``"spectral"`` (the fit) and for the band diagnostics.
    method : {"spectral", "guyan", "irs", "iterated-irs", "serep", "kidder"}
        ``"spectral"``: the paper's Eqs. (27)–(32); ``"guyan"``: static
        reduction (Guyan 1965); ``"irs"``: improved reduced system
        (O'Callahan 1989); ``"iterated-irs"``: IRS iterated to convergence
        (Friswell, Garvey & Penny 1995), which tends to SEREP of the lowest R
        modes; ``"serep"``: system equivalent reduction–expansion with the
        lowest ``n_modes`` modes (O'Callahan et al. 1989); ``"kidder"``:
        exact dynamic condensation at ``frequency`` (Kidder 1973).
    load_cases : {"per-coordinate", "all-ones"}
        Spectral method: one unit-force load case per retained coordinate
        (default), or the paper's single all-ones load case (Eq. 27).
    weighting : str
        Spectral method: column weighting of the Eq. (32) fit (see
        :func:`identify_mass`).
    noise : float or None
        Spectral method: relative noise level for the rank diagnostics;
        0 (default) for data computed from the model, where only round-off
        counts.
    n_modes : int, optional
        SEREP: number of modes (default R).
    frequency : float, optional
        Kidder: the frequency (rad/s) at which the reduction is exact
        (default: the median of ``omega``).
    max_iter, tol : int, float
        Iterated IRS: stop when the reduced eigenvalues change by less than
        ``tol`` (relative) or after ``max_iter`` iterations.
    shift : float
        Build the static transformation (Guyan, IRS, and K_R of the spectral
        method) from ``K + shift·M`` instead of ``K`` — for a free–free model
        whose retained coordinates do not restrain its rigid-body motion
        (K_SS singular). The reduced matrices are still projections of the
        true M and K; the reduction is then exact at ω² = −shift instead of
        at ω = 0. Unused by SEREP and Kidder.
    frf_method : str
        Spectral method: how X_R is computed (see :meth:`System.frf`).
    check : bool
        Validate the matrices (symmetry, shapes, finiteness).
    full_output : bool
        Return a :class:`Condensation`: the reduced model with its
        diagnostics (method, in-band mode count, reduced and full natural
        frequencies in the band, basis residuals and dynamical rank for the
        spectral method, iterations for iterated IRS).
    return_info : bool
        The earlier form of ``full_output``: return ``(model, info)`` with
        ``info = Condensation.as_dict()``. Kept for one release.

    Returns
    -------
    System or Condensation or (System, dict)
        ``System(M_R, K_R, retained=retained)``, dense (R, R); a
        :class:`Condensation` with ``full_output=True``; the model and its
        diagnostics as a dict with ``return_info=True``.

    Raises
    ------
    SingularPartitionError
        K_SS (or Z_SS for Kidder) singular: rigid-body motion not restrained.
    RedundantCoordinateError
        Spectral: X_R singular (a retained coordinate is redundant). SEREP: the
        retained modes are not independent at the retained coordinates.
    SpecbasisError
        Bad arguments.

    Warns
    -----
    NonUniqueWarning
        Spectral: the dynamical rank of X_R is below R, or R exceeds the
        number of modes below ω_F (Eq. 19: the extra basis functions carry
        only residual terms, so M_R is not unique to the structure).
    OvertruncationWarning
        Fewer retained coordinates than modes below ω_F (R < N1, Eq. 19):
        the reduced model cannot reproduce every resonance of the band.
    NotPositiveDefiniteWarning
        The reduced mass (or stiffness of a grounded model) is not positive
        definite (semi-definite, for a free–free stiffness).

    Notes
    -----
    Spectral method, Eqs. (27)–(32): ``X_R(ω_f)`` is the response at the
    retained coordinates to unit forces there — the R–R block of
    ``Z_L(ω_f)⁻¹`` (Eq. 27 by Schur complement), computed by solving the
    full model; ``K_R = K_RR − K_RS K_SS⁻¹ K_SR`` (Eq. 31, static
    reduction, factorising K_SS once); ``M_R`` is the real symmetric part of
    ``[K_R X_R − F_R] Ω⁻² X_R⁺`` (Eq. 32) with the spectral-basis
    pseudoinverse. Modes below the band (rigid-body modes included) are
    counted with the resonances in it for Eq. (19): their terms in Eq. (17)
    are as large there as resonant ones.

    Examples
    --------
    >>> import numpy as np
    >>> from specbasis import examples
    >>> beam = examples.clamped_beam(20)                     # cantilever, 40 DOFs
    >>> middle_and_tip = examples.beam_translations(20)[[9, 19]]
    >>> omega = np.linspace(0.5, 25.0, 200)                  # rad/s: the first two modes
    >>> result = condense(beam.M, beam.K, middle_and_tip, omega, full_output=True)
    >>> result.method, result.R, result.L, result.modes_below_band_top
    ('spectral', 2, 40, 2)
    >>> wn, wr = result.full_natural_frequencies, result.reduced_natural_frequencies
    >>> bool(np.allclose(wr, wn, rtol=1e-3))
    True
    """
    if method not in METHODS:
        raise SpecbasisError(f"method: {method!r} is not one of {METHODS}")
    if check:
        M = system_matrix("M", M, allow_sparse=True)
        K = system_matrix("K", K, n=None, allow_sparse=True)
        if K.shape != M.shape:
            raise SpecbasisError(f"K: has shape {K.shape} but M has shape {M.shape}")
    shift = real_number("shift", shift, minimum=0.0)
    if method == "iterated-irs":
        max_iter = integer("max_iter", max_iter, minimum=1, expected="an integer >= 1")
        tol = real_number("tol", tol, minimum=0.0, strict=True)
    if frequency is not None:
        frequency = real_number("frequency", frequency, minimum=0.0)
    if retained is None:
        raise SpecbasisError("retained: give the indices of the coordinates to keep")
    part = Partition(M, K, retained, shift)
    w = None if omega is None else frequencies("omega", omega, nonzero=method == "spectral")
    info = {"method": method, "R": part.R, "L": part.L}
    kwargs = dict(omega=w, load_cases=load_cases, weighting=weighting, noise=noise,
                  n_modes=n_modes, frequency=frequency, max_iter=max_iter, tol=tol,
                  frf_method=frf_method, info=info)
    Mr, Kr = _DISPATCH[method](part, **kwargs)
    reduced = System(Mr, Kr, retained=part.r.tolist())
    _diagnose(M, K, part, w, Mr, Kr, method, info)
    result = _condensation(reduced, info)
    if full_output:
        return result
    return (reduced, result.as_dict()) if return_info else reduced


def _condensation(reduced: System, info: dict) -> Condensation:
    """The diagnostics the methods gathered in ``info``, as a frozen :class:`Condensation`."""
    values = dict(info)
    for name in ("basis_residuals", "full_natural_frequencies", "reduced_natural_frequencies"):
        if name in values:
            arr = np.array(values[name], dtype=float)
            arr.setflags(write=False)
            values[name] = arr
    for name in ("eigenvalue_changes", "band_rad_s"):
        if name in values:
            values[name] = tuple(float(v) for v in values[name])
    return Condensation(model=reduced, **values)


def _diagnose(M, K, part, w, Mr, Kr, method, info):
    """Eq. (19) counts and definiteness of the reduced matrices, as warnings."""
    ev_m = np.linalg.eigvalsh(Mr)
    # Rounding can leave a barely positive eigenvalue that Cholesky still refuses.
    if ev_m.min() <= 1e-13 * max(abs(ev_m).max(), 1e-300):
        warnings.warn(
            f"the reduced mass M_R of method {method!r} is not positive definite (smallest "
            f"eigenvalue {ev_m.min():.3g}, largest {ev_m.max():.3g}): it is not a physical "
            "mass matrix",
            NotPositiveDefiniteWarning,
            stacklevel=3,
        )
    ev_k = np.linalg.eigvalsh(Kr)
    if ev_k.min() < -1e-8 * max(abs(ev_k).max(), 1e-300):
        warnings.warn(
            f"the reduced stiffness K_R of method {method!r} is indefinite (smallest "
            f"eigenvalue {ev_k.min():.3g})",
            NotPositiveDefiniteWarning,
            stacklevel=3,
        )
    if w is None:
        return
    w_top = float(w.max())
    n1, wn_full = _count_modes_below(M, K, w_top, start=part.R + 2)
    try:
        lam_r = sla.eigvalsh(Kr, Mr)
    except np.linalg.LinAlgError:  # M_R not positive definite: warned above
        lam_r = np.full(part.R, np.nan)
    info.update(
        modes_below_band_top=n1,
        band_rad_s=[float(w.min()), w_top],
        full_natural_frequencies=wn_full[wn_full <= w_top].tolist(),
        reduced_natural_frequencies=np.sqrt(np.clip(lam_r, 0, None)).tolist(),
    )
    if part.R < n1:
        warnings.warn(
            f"R = {part.R} retained coordinates but {n1} modes of the full model lie at or "
            f"below the band top {w_top:.4g} rad/s: the reduced model cannot reproduce all of "
            "them (over-truncation, Eq. 19 needs N1 <= R)",
            OvertruncationWarning,
            stacklevel=3,
        )
    elif part.R > n1 and method == "spectral" and part.s.size:
        warnings.warn(
            f"R = {part.R} retained coordinates but only {n1} modes of the full model lie at or "
            f"below the band top {w_top:.4g} rad/s: the {part.R - n1} extra basis function(s) of "
            "X_R carry only residual terms of modes above the band, so M_R is fitted to them "
            "and is not unique to the structure (Eq. 19); retain fewer coordinates or widen the "
            "band",
            NonUniqueWarning,
            stacklevel=3,
        )
