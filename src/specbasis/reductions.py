"""The reduction methods behind :func:`specbasis.condense`, one small function each.

Every reducer takes a :class:`Partition` (the model split into retained R and
condensed-out S coordinates, Eqs. 25–26, with its S–S factorisation and lowest
modes computed once and shared) and keyword options, and returns the reduced
``(M_R, K_R)``, dense (R, R); diagnostics go into the ``info`` dict it is given.
:data:`REDUCERS` maps the method names of :func:`~specbasis.condense` to them.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ._choices import LOAD_CASES
from ._choices import SINGLE_MEASUREMENT_WEIGHTINGS as WEIGHTINGS
from ._linalg import symmetric_part
from ._validate import frequencies, index_array
from .basis import spectral_basis
from .data import ResponseData
from .eigen import undamped_modes
from .errors import (
    MatrixPropertyError,
    NonUniqueWarning,
    NotPositiveDefiniteWarning,
    RedundantCoordinateError,
    SingularPartitionError,
    SpecbasisError,
    SuspectInputWarning,
    ZeroFrequencyError,
)
from .freefree import (
    NULL_RTOL,
    ConstrainedSolve,
    UnobservedMotionWarning,
    eigenvalue_scale,
    factorise,
    free_motions,
    mechanism_error,
    rotate_clusters,
    select_observed,
)
from .pipeline import inputs
from .problems import mass_problem
from .sweep import SweepWarning
from .system import System
from .unitscale import identify_in_unit_scale

__all__ = [
    "FULL_EIG_MAX", "LOAD_CASES", "REDUCERS", "SPECTRAL_RTOL", "Partition", "count_modes_below",
    "eigh_lowest", "full_frf", "guyan", "irs", "iterated_irs", "kidder", "serep", "serep_pool",
    "spectral", "spectral_fit",
]


#: Target relative error of the modal sweep that gives the spectral method its X_R: the
#: Eq. (32) fit then differs from one on exact solves by about this much.
SPECTRAL_RTOL = 1e-8

# Ψ_R with a singular value below this fraction of its largest is rank deficient: its
# pseudoinverse would be built from rounding.
_SEREP_RCOND = 1e-8

# The spectral method's X_R comes from the modal sweep (real factorisation, small dense
# solves per line) from these orders on, and from exact solves below: at 4.1e3 DOFs the
# exact sweep (a complex LU per line) took 35-54 s for 400 lines against 0.1 s for SEREP.
_MODAL_MIN_ORDER = {True: 1000, False: 1000}  # sparse, dense
_MODAL_MIN_LINES = 30
#: Up to this order the full eigendecomposition (~0.3 s) gives the FRFs as an exact modal sum.
FULL_EIG_MAX = 1000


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
    labels : sequence of str, length L, optional
        DOF labels (``"12:+Z"``), used in messages.

    Notes
    -----
    Blocks are taken once; the static S–S block is factorised once and reused by
    every method and right-hand side (:meth:`static_solve`), and the lowest modes
    are computed once (:meth:`lowest_modes`). Nothing of size S×S is ever inverted
    or densified. When ``K_SS`` is singular only in motions decoupled from the
    retained coordinates they are constrained (:class:`~specbasis.freefree.ConstrainedSolve`);
    :attr:`constrained` then names the DOFs held and :attr:`free` the motions.
    """

    def __init__(self, M, K, retained, shift: float = 0.0, labels=None):
        self.M, self.K = M, K
        self.shift = shift
        self.K_static = K + shift * M if shift else K
        self.L = K.shape[0]
        self.r = index_array("retained", retained, self.L,
                             of=f"the {self.L} coordinates of the model")
        mask = np.ones(self.L, dtype=bool)
        mask[self.r] = False
        self.s = np.flatnonzero(mask)
        self.sparse = sp.issparse(K) or sp.issparse(M)
        self.labels = labels
        self.free = None
        self.constrained = np.zeros(0, dtype=int)
        self._static = None
        self._static_error = None
        self._guyan: np.ndarray | None = None
        self._modes: tuple[np.ndarray, np.ndarray] | None = None
        self._lam_ref: float | None = None

    @property
    def R(self) -> int:
        return self.r.size

    @property
    def lam_ref(self) -> float:
        """Eigenvalue scale of the model (rad²/s²), for tolerances."""
        if self._lam_ref is None:
            self._lam_ref = eigenvalue_scale(self.K, self.M)
        return self._lam_ref

    def block(self, A, rows: str, cols: str):
        """Sub-matrix ``A[rows, cols]`` with rows/cols "r" or "s" (sparse stays sparse)."""
        i, j = getattr(self, rows), getattr(self, cols)
        if sp.issparse(A):
            return sp.csr_array(A)[i][:, j]
        return A[np.ix_(i, j)]

    def _singular(self, what: str, ratio: float) -> SingularPartitionError:
        return SingularPartitionError(
            f"{what}: its block at the {self.s.size} condensed-out coordinates is singular "
            f"(smallest/largest LU pivot {ratio:.1e}): the retained coordinates "
            f"{self.r.tolist()[:12]}{'...' if self.R > 12 else ''} do not hold the rest of "
            "the model (rigid-body motion of the condensed-out part remains). Retain "
            "coordinates that restrain every rigid-body motion, or condense a shifted "
            "stiffness K + sigma M with sigma > 0 (shift=sigma)."
        )

    def factor_ss(self, Z, what: str):
        """A solver ``b -> Z_SS⁻¹ b`` for the S–S block of ``Z`` (factorised now).

        Raises :class:`SingularPartitionError` naming ``what`` when the block is
        singular.
        """
        if self.s.size == 0:  # R = L: nothing condensed out
            return lambda b: np.zeros((0,) + np.shape(b)[1:])
        solve, ratio = factorise(self.block(Z, "s", "s"))
        if solve is None:
            raise self._singular(what, ratio)
        return solve

    def static_solve(self):
        """The solver ``b -> K_SS⁻¹ b`` of the static stiffness, factorised on first use.

        A singular ``K_SS`` (no shift) whose stiffness-free motions are decoupled from
        the retained coordinates is handled by constraining them; coupled ones raise
        :class:`SingularPartitionError` naming the DOFs they move.
        """
        if self._static is not None:
            return self._static
        if self._static_error is not None:  # every method asks again: analysed once
            raise self._static_error
        try:
            self._static = self._static_solver()
        except SingularPartitionError as exc:
            self._static_error = exc
            raise
        return self._static

    def _static_solver(self):
        if self.s.size == 0:
            return self.factor_ss(self.K_static, "K")
        Kss = self.block(self.K_static, "s", "s")
        solve, ratio = factorise(Kss)
        if solve is None:
            what = "K + shift M" if self.shift else "K"
            if self.shift:
                raise self._singular(what, ratio)
            motions = free_motions(self, Kss, self.lam_ref)
            if motions.coupled.shape[1]:
                raise mechanism_error(what, motions, self, self.labels)
            if motions.decoupled.shape[1] == 0:
                raise self._singular(what, ratio)
            solve = ConstrainedSolve(Kss, self.block(self.M, "s", "s"), motions.decoupled)
            if not solve.ok:
                raise self._singular(what, solve.pivot_ratio)
            self.free = motions
            self.constrained = self.s[solve.constrained]
        return solve

    def static_transformation(self, solve_ss, Z) -> np.ndarray:
        """``T = [I; -Z_SS⁻¹ Z_SR]`` (L, R): Guyan for Z = K, Kidder for Z = K − ω0²M."""
        T = np.zeros((self.L, self.R))
        T[self.r, np.arange(self.R)] = 1.0
        Zsr = self.block(Z, "s", "r")
        T[self.s] = -solve_ss(Zsr.toarray() if sp.issparse(Zsr) else Zsr)
        return T

    def guyan_transformation(self) -> np.ndarray:
        """Guyan's ``T_G = [I; -K_SS⁻¹ K_SR]`` (L, R) of the static stiffness, computed once
        (Guyan, IRS, the spectral method's K_R and the band reference share it)."""
        if self._guyan is None:
            self._guyan = self.static_transformation(self.static_solve(), self.K_static)
            self._guyan.setflags(write=False)
        return self._guyan

    def project(self, T) -> tuple[np.ndarray, np.ndarray]:
        """``(Tᵀ M T, Tᵀ K T)``, symmetrised."""
        return symmetric_part(T.T @ (self.M @ T)), symmetric_part(T.T @ (self.K @ T))

    def lowest_modes(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """The lowest ``k`` eigenpairs ``(lam (k,), psi (L, k))``, computed once and shared."""
        k = min(int(k), self.L)
        if self._modes is None or self._modes[0].size < k:
            self._modes = eigh_lowest(self.M, self.K, k, shift=-1e-6 * self.lam_ref)
        lam, psi = self._modes
        return lam[:k], psi[:, :k]

    @property
    def computed_modes(self) -> int:
        """How many of the lowest modes have been computed (and are kept) so far."""
        return 0 if self._modes is None else int(self._modes[0].size)


def eigh_lowest(M, K, n_modes: int, shift: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The lowest ``n_modes`` eigenpairs of ``K ψ = λ M ψ`` (ψᵀ M ψ = I).

    Through :func:`specbasis.eigen.undamped_modes`: shift-invert Lanczos for large
    sparse models (a singular K of a free–free model factorises), and no Cholesky
    factor of M, so massless DOFs (lumped masses) are fine. ``shift`` is kept for
    callers; the solver picks its own.
    """
    del shift  # undamped_modes chooses the shift (and repeats it after rigid-body modes)
    L = K.shape[0]
    n_modes = min(int(n_modes), L)
    m = undamped_modes(M, K, None if n_modes >= L and not sp.issparse(K) else n_modes)
    assert m.shapes is not None  # vectors=True by default
    lam, psi = m.eigenvalues[:n_modes], m.shapes[:, :n_modes]
    return np.clip(lam, 0, None), psi


def count_modes_below(part: Partition, w_max: float, start: int):
    """``(n, wn, psi)``: modes with ω ≤ ``w_max`` (rigid-body ones included), and the
    natural frequencies (rad/s) and shapes of the lowest ones computed, a superset."""
    k = min(max(start, 4), part.L)
    while True:
        lam, psi = part.lowest_modes(k)
        wn = np.sqrt(lam)
        if wn[-1] > w_max or k >= part.L:
            return int(np.count_nonzero(wn <= w_max)), wn, psi
        k = min(2 * k, part.L)


# ---------------------------------------------------------------- methods


def guyan(part: Partition, **_):
    """Static reduction (Guyan 1965): ``T = [I; −K_SS⁻¹ K_SR]``."""
    return part.project(part.guyan_transformation())


def _irs_iterations(part: Partition, max_iter: int, tol: float):
    """O'Callahan's IRS (one step) or its iteration (Friswell et al. 1995)."""
    solve = part.static_solve()
    T_g = part.guyan_transformation()
    T = T_g
    Mr, Kr = part.project(T)
    history = []
    rigid = NULL_RTOL * part.lam_ref
    for _ in range(max_iter):
        # T_{i+1} = T_G + S M T_i M_i⁻¹ K_i,  S = [[0, 0], [0, K_SS⁻¹]].
        MT = part.M @ T
        corr = np.zeros_like(T)
        corr[part.s] = solve(np.asarray(MT)[part.s])
        T_new = T_g + corr @ np.linalg.solve(Mr, Kr)
        Mr_new, Kr_new = part.project(T_new)
        lam_new = sla.eigh(Kr_new, Mr_new, eigvals_only=True)
        lam_old = sla.eigh(Kr, Mr, eigvals_only=True)
        # Rigid-body eigenvalues are rounding around 0 whatever T does: not a measure.
        elastic = np.abs(lam_new) > rigid
        change = (np.max(np.abs(lam_new - lam_old)[elastic] / np.abs(lam_new[elastic]))
                  if elastic.any() else 0.0)
        history.append(float(change))
        T, Mr, Kr = T_new, Mr_new, Kr_new
        if change < tol:
            break
    return Mr, Kr, history, len(history)


def irs(part: Partition, **_):
    """Improved reduced system (O'Callahan 1989): one IRS step from Guyan."""
    Mr, Kr, _, _ = _irs_iterations(part, max_iter=1, tol=0.0)
    return Mr, Kr


def iterated_irs(part: Partition, max_iter=200, tol=1e-10, info=None, **_):
    """IRS iterated to convergence (Friswell, Garvey & Penny 1995)."""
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


def _rank_check(part: Partition, psi_r: np.ndarray, what: str) -> None:
    """Refuse a Ψ_R that is rank deficient, naming the least independent coordinates."""
    m = psi_r.shape[1]
    sv = np.linalg.svd(psi_r, compute_uv=False)
    if sv[-1] > _SEREP_RCOND * sv[0]:
        return
    # Which coordinates: those a pivoted QR of Ψ_Rᵀ leaves last (the least independent).
    rank = int(np.sum(sv > _SEREP_RCOND * sv[0]))
    piv = sla.qr(psi_r.T, pivoting=True, mode="r")[1]
    bad = sorted(int(part.r[i]) for i in piv[rank:]) if m == part.R else []
    raise RedundantCoordinateError(
        f"retained: {what} are not independent at the retained coordinates "
        f"(Ψ_R has rank {rank}, singular values {sv[-1]:.2g} .. {sv[0]:.2g}): some mode "
        "vanishes at all of them or two modes look alike there (symmetry), so SEREP's "
        "T = Ψ Ψ_R⁺ is undefined. Retain coordinates where every mode of the band moves"
        + (f"; the least independent: {bad}" if bad else ""),
        bad,
    )


def _mode_list(idx, wn, limit: int = 10) -> str:
    shown = ", ".join(f"{int(j)} ({wn[j]:.4g} rad/s)" for j in idx[:limit])
    return shown + (f", ... ({len(idx)} in all)" if len(idx) > limit else "")


def serep_pool(m: int, L: int) -> int:
    """Modes SEREP chooses its ``m`` observed ones from: the lowest ``max(2m, m + 8)``."""
    return min(L, max(2 * m, m + 8))


def serep(part: Partition, n_modes=None, modes=None, info=None, **_):
    """SEREP (O'Callahan, Avitabile & Riemer 1989): ``T = Ψ Ψ_R⁺`` for chosen modes.

    By default the modes are the lowest ``n_modes`` (default R) that the retained
    coordinates observe: from the lowest ``max(2 n_modes, n_modes + 8)``, with the
    bases of repeated eigenvalues rotated (:func:`~specbasis.freefree.rotate_clusters`),
    a mode is skipped when its shape at R vanishes or depends on those taken before
    (:func:`~specbasis.freefree.select_observed`). ``modes`` (0-based indices by
    frequency) takes those modes as computed instead.
    """
    m = part.R if n_modes is None else int(n_modes)
    if not 1 <= m <= part.R:
        raise SpecbasisError(
            f"n_modes: SEREP needs 1 <= n_modes <= R = {part.R} modes, got {n_modes}"
        )
    if modes is not None:
        idx = index_array("modes", modes, part.L, of=f"the {part.L} modes of the model")
        if idx.size != m:
            raise SpecbasisError(
                f"modes: SEREP keeps n_modes = {m} modes, got {idx.size} mode indices"
            )
        lam, psi = part.lowest_modes(int(idx.max()) + 1)
        psi = psi[:, idx]
        chosen: list[int] = idx.tolist()
        skipped: list[tuple[int, str]] = []
        _rank_check(part, psi[part.r], f"the modes {chosen}")
    else:
        pool = serep_pool(m, part.L)
        lam, psi = part.lowest_modes(min(part.L, pool + 1))
        lam, psi = rotate_clusters(lam, psi, part.r, part.lam_ref, complete=lam.size == part.L)
        lam, psi = lam[:pool], psi[:, :pool]
        chosen, skipped = select_observed(psi, part.r, m)
        wn = np.where(lam > NULL_RTOL * part.lam_ref, np.sqrt(lam), 0.0)  # rigid: 0 rad/s
        unobs = [j for j, why in skipped if why == "unobserved"]
        dep = [j for j, why in skipped if why == "dependent"]
        if len(chosen) < m:
            # No choice among the candidates helps: name the coordinates that add nothing.
            P = psi[part.r][:, chosen]
            piv = (sla.qr(P.T, pivoting=True, mode="r")[1] if chosen
                   else np.arange(part.R))
            bad = sorted(int(part.r[i]) for i in piv[len(chosen):]) if m == part.R else []
            raise RedundantCoordinateError(
                f"retained: among the lowest {lam.size} modes of the model ({wn[0]:.4g} .. "
                f"{wn[-1]:.4g} rad/s) the retained coordinates observe only {len(chosen)} "
                f"independent ones (modes {chosen}, 0-based by frequency; {len(unobs)} vanish "
                f"at them, {len(dep)} look there like combinations of lower ones), and SEREP "
                f"needs n_modes = {m}. Retain coordinates where the lowest modes move"
                + (f" (the least independent now: {bad})" if bad else "")
                + f", give n_modes <= {len(chosen)}, or name the modes (modes=)",
                bad,
            )
        psi = psi[:, chosen]
        _rank_check(part, psi[part.r], f"the modes {chosen}")
        skipped = [(j, why) for j, why in skipped if j < chosen[-1]]
        unobs = [j for j in unobs if j < chosen[-1]]
        dep = [j for j in dep if j < chosen[-1]]
        if skipped:
            parts = []
            if unobs:
                parts.append(f"{_mode_list(unobs, wn)} vanish at the retained coordinates")
            if dep:
                parts.append(f"{_mode_list(dep, wn)} look there like combinations of lower "
                             "modes")
            warnings.warn(
                f"SEREP skipped mode(s) (0-based, by frequency) {'; '.join(parts)}; it keeps "
                f"modes {chosen} instead of the lowest {m}",
                UnobservedMotionWarning,
                stacklevel=4,
            )
    if info is not None:
        info.update(serep_modes=[int(j) for j in chosen],
                    serep_skipped=[int(j) for j, _ in skipped])
    # T = Ψ Ψ_R⁺: exact for the retained modes whatever the other coordinates do.
    T = psi @ np.linalg.pinv(psi[part.r])
    return part.project(T)


def kidder(part: Partition, frequency=None, omega=None, **_):
    """Exact dynamic condensation at one frequency (Kidder 1973)."""
    if frequency is None:
        if omega is None:
            raise SpecbasisError(
                "frequency: Kidder's method needs the frequency (rad/s) to be exact at"
            )
        frequency = float(np.median(omega))
    Z = part.K - frequency**2 * part.M
    solve = part.factor_ss(Z, f"K - omega0^2 M at omega0 = {frequency:.6g} rad/s")
    return part.project(part.static_transformation(solve, Z))


def full_frf(part: Partition, w: np.ndarray, frf_method: str = "auto", loss_factor: float = 0.0,
             rtol: float = SPECTRAL_RTOL):
    """Receptance of the full model at R over ``w``, ``(n_freq, R, R)``, and how it was made.

    Parameters
    ----------
    part : Partition
        The model and its retained coordinates.
    w : numpy.ndarray, shape (n_freq,)
        Frequency lines, rad/s.
    frf_method : {"auto", "exact", "modal"}
        ``"auto"``: for models up to 1000 DOFs the modal sum over all modes
        (one eigendecomposition, shared with SEREP and the diagnostics; exact for
        an undamped model and for ``D = loss_factor K``, and real when undamped);
        for larger ones the modal sweep (a real factorisation and small dense solves
        per line, estimated error below ``rtol``), or exact solves for fewer than 30
        lines. Otherwise the engine of :meth:`System.frf_sweep`.
    loss_factor : float
        Hysteretic damping ``D = loss_factor K`` added to the model (0: undamped).
    rtol : float
        Target error of the modal sweep.

    Returns
    -------
    H : numpy.ndarray, shape (n_freq, R, R)
        Real for an undamped model by the modal sum, complex otherwise.
    engine : str
        ``"modes"``, ``"modal"`` or ``"exact"`` (a modal sweep that cannot reach
        ``rtol`` falls back to exact solves).
    """
    method = frf_method
    if method == "auto" and part.L <= FULL_EIG_MAX:
        try:
            lam, psi = part.lowest_modes(part.L)
        except MatrixPropertyError:  # M not definite: the sweep's solves need no Cholesky
            pass
        else:
            P = psi[part.r]
            g = 1.0 / ((1.0 + 1j * loss_factor if loss_factor else 1.0) * lam[None, :]
                       - (w**2)[:, None])
            return np.einsum("rk,fk,sk->frs", P, g, P, optimize=True), "modes"
    if method == "auto":
        big = part.L >= _MODAL_MIN_ORDER[part.sparse] and w.size >= _MODAL_MIN_LINES
        method = "modal" if big else "exact"
    with warnings.catch_warnings():
        # The fall-back to exact solves is recorded in the result (frf_engine).
        warnings.simplefilter("ignore", SweepWarning)
        D = loss_factor * part.K if loss_factor else None
        res = System(part.M, part.K, D=D).frf_sweep(w, coordinates=part.r, method=method,
                                                     rtol=rtol)
    return res.H, res.method


def spectral(part, omega, load_cases="per-coordinate", weighting="none", noise=0.0,
             frf_method="auto", info=None, **_):
    """Eqs. (27)–(32): K_R by static reduction, M_R through the spectral basis of X_R."""
    if load_cases not in LOAD_CASES:
        raise SpecbasisError(f"load_cases: {load_cases!r} is not one of {LOAD_CASES}")
    if weighting not in WEIGHTINGS:
        raise SpecbasisError(f"weighting: {weighting!r} is not one of {WEIGHTINGS}")
    if omega is None:
        raise SpecbasisError("omega: the spectral method needs the band's frequency lines (rad/s)")
    w = frequencies("omega", omega, nonzero=True)
    low = float(w.min())
    if low * low < np.finfo(float).tiny:
        # Eq. (32) divides by omega²: 0 (or subnormal) there, M_R would be inf or NaN.
        raise ZeroFrequencyError(
            f"omega: the lowest line, {low:.3g} rad/s, has a square below the smallest "
            f"normal float (at {np.sqrt(np.finfo(float).tiny):.3g} rad/s), and the spectral "
            "method divides by omega²; start the band higher (so far below the model's "
            "frequencies its responses are static, and a static method, guyan, is exact)")
    _, Kr = guyan(part)  # Eq. (31)
    # Eq. (27) by solving the full model (never forming Z_SS⁻¹).
    H, engine = full_frf(part, w, frf_method)
    return spectral_fit(part, w, H, Kr, load_cases, weighting, noise, info, engine)


def spectral_fit(part, w, H, Kr, load_cases="per-coordinate", weighting="none", noise=0.0,
                 info=None, engine=None):
    """Eq. (32) from the undamped receptance ``H`` (n_freq, R, R) at R over ``w`` and K_R.

    What :func:`spectral` does once it has ``X_R``; ``method="auto"`` calls it with the
    receptance of the shared band reference to judge the method without its own sweep.
    """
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
            stacklevel=5,
        )
    with warnings.catch_warnings():
        # Reported above with the global coordinate numbers (and the definiteness of M_R
        # by the diagnostics, for every method).
        warnings.simplefilter("ignore", NonUniqueWarning)
        warnings.simplefilter("ignore", NotPositiveDefiniteWarning)
        warnings.simplefilter("ignore", SuspectInputWarning)
        # Eq. (32) as the paper has it: the linear fit (the refinement is identification's).
        # identify_mass's pipeline (Eq. 32 is Eq. 23 without damping), from below
        # specbasis.identify, which condenses for its coordinates= option.
        given = inputs(data, None, {"K": Kr, "C": None, "D": None}, "Eq. (32) (mass)")
        Mr = identify_in_unit_scale(mass_problem, given.known, given.reps,
                                    weighting=weighting, noise=noise, refine=False,
                                    variance=None)
    if info is not None:
        info.update(
            basis_residuals=basis.residuals.tolist(),
            dynamic_rank=basis.rank,
            load_cases=load_cases,
            weighting=weighting,
            frf_engine=engine,
        )
    return Mr, Kr


#: Method name -> reducer ``(part, **options) -> (M_R, K_R)``.
REDUCERS: dict[str, Callable[..., tuple[np.ndarray, np.ndarray]]] = {
    "spectral": spectral,
    "guyan": guyan,
    "irs": irs,
    "iterated-irs": iterated_irs,
    "serep": serep,
    "kidder": kidder,
}
