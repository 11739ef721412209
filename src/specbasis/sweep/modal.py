"""The modal engine: a Galerkin model on modes and Krylov vectors, with its error estimate.

Theory, basis and estimate: :func:`specbasis.sweep.run_sweep`, Notes.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .operators import DIAG_PIVOT, Operators, check_conditioning, singular_error, unit_forces
from .runner import Runner, one_blas_thread, split_lines

__all__ = ["ModalOutcome", "modal_sweep"]

# One exact line (complex LU + R solves) costs about this many real factorisations of
# K - sigma M (measured: 2.1 on the 1e5-DOF frame, 2.3 on a 1e4-DOF one).
_EXACT_LINE_PER_FACTOR = 2.0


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
# Sparse models up to this order use a dense symmetric eigensolver for the modes.
_DENSE_EIG_MAX = 1500
_MAX_LEVELS = 12


@dataclass(frozen=True)
class ModalOutcome:
    """What :func:`modal_sweep` produced.

    Either the reduced model's receptance with its error estimate, or — with
    ``failure`` set and nothing else — the reason the exact sweep must be used
    instead.

    Attributes
    ----------
    H : numpy.ndarray, complex, shape (n_freq, R, R), or None
        Receptance at the coordinates.
    line_errors : numpy.ndarray, shape (n_freq,), or None
        Estimated relative error of each line.
    n_modes, basis_size : int
        Undamped modes in the basis, and its size.
    timings : dict of str to float
        Seconds per stage (``"factor"``, ``"modes"``, ``"basis"``).
    failure : str or None
        Why the modal sweep gave up (None when it delivered).
    """

    H: np.ndarray | None = None
    line_errors: np.ndarray | None = None
    n_modes: int = 0
    basis_size: int = 0
    timings: dict = field(default_factory=dict)
    failure: str | None = None

    @property
    def error_estimate(self) -> float | None:
        """Largest estimated line error (None on failure)."""
        return None if self.line_errors is None else float(self.line_errors.max())


class _Basis:
    """M-orthonormal basis V, grown block by block, with its reduced matrices."""

    def __init__(self, ops: Operators, drop_tol: float):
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
            with one_blas_thread():  # see one_blas_thread: SuperLU's BLAS calls are small
                self.lu = spla.splu(sp.csc_array(S), permc_spec="MMD_AT_PLUS_A",
                                    diag_pivot_thresh=DIAG_PIVOT,
                                    options={"SymmetricMode": True})
        else:
            self.lu = sla.lu_factor(S, check_finite=False)

    def solve(self, B: np.ndarray) -> np.ndarray:
        B = np.asarray(B, dtype=float)
        if self.sparse:
            with one_blas_thread():
                return self.lu.solve(B)
        return sla.lu_solve(self.lu, B, check_finite=False)


def _count_below(ops: Operators, lam: float) -> int | None:
    """Number of eigenvalues of K psi = mu M psi below lam, from Sylvester's inertia.

    SuperLU in symmetric mode without pivoting factorises P A P^T = L U with a unit
    lower L, so U's diagonal is the D of an LDL^T: its negative entries count the
    negative eigenvalues of K - lam M. None when pivoting happened (no count then).
    """
    A = sp.csc_array(ops.K - lam * ops.M)
    for _ in range(3):
        try:
            with one_blas_thread():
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


def _modes(ops: Operators, fac: _Factor, sigma: float, lam_cut: float, max_modes: int):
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
    """E^T V (V^T Z V)^{-1} V^T E with the leading m basis vectors, shape (len(wl), R, R).

    Real for an undamped model (a real solve costs a quarter of a complex one), complex
    otherwise.
    """
    E = Er[:, :m]
    Z = red["K"][None, :m, :m] - (wl**2)[:, None, None] * red["M"][None, :m, :m]
    if "D" in red or "C" in red:
        Z = Z.astype(complex)
        if "D" in red:
            Z += 1j * red["D"][None, :m, :m]
        if "C" in red:
            Z += 1j * wl[:, None, None] * red["C"][None, :m, :m]
    Y = np.linalg.solve(Z, np.broadcast_to(E.T.astype(Z.dtype), (wl.size, m, E.shape[0])))
    return E @ Y


def _safe_reduced_solve(red, Er, w, lines, m):
    try:
        return _reduced_solve(red, Er, w[lines], m)
    except np.linalg.LinAlgError:
        for f in lines:
            try:
                _reduced_solve(red, Er, w[[f]], m)
            except np.linalg.LinAlgError:
                raise singular_error(w, int(f)) from None
        raise


def _reduced_chunk(plan: _Reduced, lines: np.ndarray):
    """Final pass: H with the whole basis and with one block fewer (for the estimate)."""
    m_fine, m_coarse = plan.levels[-1], plan.levels[-2]
    H = _safe_reduced_solve(plan.red, plan.Er, plan.w, lines, m_fine)
    inv = None if plan.inv_norm is None else plan.inv_norm[lines]
    check_conditioning(H, plan.znorm[lines], plan.w, lines, inv)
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
        for part in split_lines(missing, 32):  # bounds the (lines, m, m) stack
            H = _safe_reduced_solve(self.basis.red, Er, self.w, part, m)
            for f, h in zip(part, H, strict=True):
                self.cache[(m, int(f))] = h
        return np.stack([self.cache[(m, int(f))] for f in lines])

    def change(self, m_new: int, m_old: int, lines: np.ndarray) -> np.ndarray:
        return _relchange(self.H(m_new, lines), self.H(m_old, lines))


def modal_sweep(ops: Operators, w, coords, rtol, cutoff, max_basis, run: Runner, chunk_size,
                 budget: float | None = None) -> ModalOutcome:
    """Modal (Galerkin) sweep of the lines ``w`` at ``coords`` (see :func:`run_sweep`, Notes).

    ``budget``: give up once the set-up has taken more than this fraction of the
    estimated exact sweep, ``n_freq * _EXACT_LINE_PER_FACTOR * t(S)``.

    Returns
    -------
    ModalOutcome
        The FRFs with their per-line error estimate, or ``failure`` saying why
        the exact sweep is to be used instead.
    """
    timings = {}
    t0 = time.perf_counter()
    bar = run.bar
    wmax = float(np.max(np.abs(w)))
    if wmax == 0.0:
        return ModalOutcome(failure="has no band to reduce over (every line is 0 rad/s)")
    sigma = -((0.5 * wmax) ** 2)
    lam_cut = (cutoff * wmax) ** 2
    bar.stage("modal sweep: factorising K - sigma M")
    try:
        fac = _Factor(ops.K - sigma * ops.M, ops.sparse)
    except (RuntimeError, sla.LinAlgError, ValueError):
        return ModalOutcome(failure=f"could not factorise K + {-sigma:.4g} M (is M positive "
                            "definite and K positive semi-definite?)")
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
        return ModalOutcome(failure=modes)
    if (late := over_budget()) is not None:
        return ModalOutcome(failure=late)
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
    cand = [fac.solve(unit_forces(ops.n, coords, dtype=float))]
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
        parts = run.map(_reduced_chunk, plan, split_lines(np.arange(w.size), size),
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
        return ModalOutcome(failure=f"{reason}; estimated error {shown} vs rtol = {rtol:g} "
                            f"with {basis.size} basis vectors ({n_modes} modes)")
    H_all, line_errors = result
    # Receptances are complex by convention, also those solved in real arithmetic.
    return ModalOutcome(H=H_all.astype(complex, copy=False), line_errors=line_errors,
                        n_modes=n_modes, basis_size=basis.size, timings=timings)
