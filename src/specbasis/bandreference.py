"""The full model's receptance at the retained coordinates over a band, built once and shared.

Every band FRF error (:mod:`specbasis.banderror`) compares a reduced model with the
full model's receptance ``H(omega)`` at the retained coordinates R, with the light
hysteretic damping ``D = eta K`` added. :func:`band_reference` computes it from what
the reductions compute anyway, so that judging a method costs little beyond running it:

- models up to 1000 DOFs: the modal sum over all modes (exact; the eigendecomposition is
  the one SEREP and the diagnostics use);
- larger ones: a Galerkin model on the lowest modes (SEREP's, shared), Guyan's static
  transformation ``T_G`` and Krylov blocks ``S M B`` with ``S = [[0, 0], [0, K_SS⁻¹]]``
  (the factorisation of Guyan and IRS, shared; ``S M T_G`` is IRS's correction), grown
  until the change of the last block, times the observed rate, is below ``rtol`` at
  every line — no factorisation of its own;
- when neither applies (``K_SS`` singular in a motion that couples to R, or no
  convergence): the modal sweep of :func:`specbasis.reductions.full_frf`.

The first two are modal sums ``P diag(1 / ((1 + i eta) theta - omega²)) Pᵀ`` of Ritz
pairs; from them :class:`BandReference` also gives the undamped receptance at any line
and a stand-in of Kidder's model, which ``method="auto"`` uses to judge the spectral
and Kidder methods without their own solves of the full model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .banderror import BAND_LOSS_FACTOR, REFERENCE_RTOL
from .errors import MatrixPropertyError, SingularPartitionError, SpecbasisError
from .reductions import FULL_EIG_MAX, Partition, count_modes_below, full_frf, serep_pool

__all__ = ["BandReference", "band_reference"]

# Krylov blocks tried before the Galerkin reference gives way to the modal sweep; on the
# grid frames 2 (clamped) to 4 (free-free) reached 1e-7.
_MAX_BLOCKS = 12
# Per-line changes below this are rounding, not truncation: they say nothing about the rate.
_CHANGE_FLOOR = 1e-11


@dataclass(frozen=True, eq=False)
class BandReference:
    """The full model's receptance at R over the band lines, and how it was made.

    Attributes
    ----------
    w : numpy.ndarray, shape (n_freq,)
        The lines, rad/s (non-zero).
    H : numpy.ndarray, complex, shape (n_freq, R, R)
        Receptance with ``D = loss_factor K`` at the lines.
    loss_factor : float
        ``eta`` of the damping added.
    engine : str
        ``"modes"`` (all modes), ``"galerkin"`` (modes, static and Krylov vectors) or
        the engine of the modal sweep (``"modal"``, ``"exact"``).
    basis_size : int
        Ritz pairs of the modal form (0 for the sweep).
    error_estimate : float or None
        Galerkin: estimated largest relative error of a line; 0 for all modes.
    theta, P : numpy.ndarray or None
        Modal form: eigenvalues (m,) rad²/s² and shapes at R (R, m), mass-normalised;
        None for the sweep.
    """

    w: np.ndarray
    H: np.ndarray
    loss_factor: float
    engine: str
    basis_size: int = 0
    error_estimate: float | None = None
    theta: np.ndarray | None = None
    P: np.ndarray | None = None

    @property
    def modal(self) -> bool:
        """The reference has a modal form (the stand-ins below are available)."""
        return self.theta is not None

    def receptance(self, w: np.ndarray, loss_factor: float = 0.0) -> np.ndarray:
        """Receptance ``(n_freq, R, R)`` of the modal form at ``w`` (rad/s).

        Undamped (``loss_factor=0``), real and infinite exactly at a natural frequency.
        """
        assert self.theta is not None and self.P is not None
        return _modal_sum(self.P, self.theta, np.asarray(w, dtype=float), loss_factor)

    def kidder_model(self, frequency: float) -> tuple[np.ndarray, np.ndarray]:
        """Kidder's reduced ``(M_R, K_R)`` at ``frequency`` (rad/s), from the modal form.

        Kidder's transformation ``T = [I; -Z_SS⁻¹ Z_SR]`` at ω0 is the motion, unit at
        each retained coordinate, loaded only there: in the Ritz coordinates ``c``
        (``T = V U c``), ``(Θ - ω0²) c = Pᵀ f`` with ``P c = I``. This (m + R)-square
        system is solved as it stands: eliminating ``c`` through ``1 / (Θ - ω0²)``
        loses every digit when ω0 is near a natural frequency, where Kidder's
        method is still well defined. Then ``Tᵀ M T = cᵀ c``, ``Tᵀ K T = cᵀ Θ c``.
        Raises ``numpy.linalg.LinAlgError`` when the system is singular (``Z_SS``
        singular at ω0: a natural frequency with R held).
        """
        assert self.theta is not None and self.P is not None
        m, R = self.theta.size, self.P.shape[0]
        d = self.theta - frequency**2
        # Each of the first m rows scaled by its largest entry (row equilibration).
        s = 1.0 / np.maximum(np.maximum(np.abs(d), np.abs(self.P).max(axis=0)),
                             np.finfo(float).tiny)
        A = np.zeros((m + R, m + R))
        A[:m, :m] = np.diag(d * s)
        A[:m, m:] = -(self.P.T * s[:, None])
        A[m:, :m] = self.P
        rhs = np.zeros((m + R, R))
        rhs[m:] = np.eye(R)
        c = sla.solve(A, rhs, check_finite=False)[:m]
        if not np.isfinite(c).all():
            raise np.linalg.LinAlgError("Kidder's system is singular at omega0")
        Mr, Kr = c.T @ c, (c.T * self.theta) @ c
        return 0.5 * (Mr + Mr.T), 0.5 * (Kr + Kr.T)


def band_reference(part: Partition, w: np.ndarray, loss_factor: float = BAND_LOSS_FACTOR,
                   rtol: float = REFERENCE_RTOL) -> BandReference:
    """The full model's receptance at R over ``w``, with ``D = loss_factor K`` added.

    Parameters
    ----------
    part : Partition
        The model and its retained coordinates; its modes, static factorisation and
        Guyan transformation are computed here if not yet, and kept for the methods.
    w : numpy.ndarray, shape (n_freq,)
        Frequency lines, rad/s, non-zero.
    loss_factor : float
        ``eta``.
    rtol : float
        Target relative error of every line of the Galerkin reference (and of the
        modal sweep it may fall back to).

    Returns
    -------
    BandReference
    """
    if part.L <= FULL_EIG_MAX:
        modes = _all_modes(part)
        if modes is not None:
            lam, psi = modes
            P = psi[part.r]
            return BandReference(w, _modal_sum(P, lam, w, loss_factor), loss_factor, "modes",
                                 basis_size=lam.size, error_estimate=0.0, theta=lam, P=P)
    else:
        try:
            ref = _galerkin(part, w, loss_factor, rtol)
        except (SpecbasisError, np.linalg.LinAlgError):  # no modes: the sweep needs none
            ref = None
        if ref is not None:
            return ref
    H, engine = full_frf(part, w, loss_factor=loss_factor, rtol=rtol)
    return BandReference(w, H, loss_factor, engine)


def _all_modes(part: Partition):
    try:
        return part.lowest_modes(part.L)
    except MatrixPropertyError:  # M not definite: the sweep's solves need no Cholesky
        return None


def _modal_sum(P: np.ndarray, theta: np.ndarray, w: np.ndarray, eta: float) -> np.ndarray:
    """``P diag(1 / ((1 + i eta) theta - w_f²)) Pᵀ`` per line, ``(n_freq, R, R)``."""
    scale = (1.0 + 1j * eta) if eta else 1.0
    with np.errstate(divide="ignore"):
        g = 1.0 / (scale * theta[None, :] - (w**2)[:, None])
    return np.einsum("rk,fk,sk->frs", P, g, P, optimize=True)


class _Basis:
    """M-orthonormal basis V, grown block by block, with ``VᵀKV`` and ``VᵀMV``."""

    def __init__(self, M, K, drop_tol: float):
        self.M, self.K = M, K
        self.drop_tol = drop_tol
        self.V = np.zeros((M.shape[0], 0))
        self.Kh = np.zeros((0, 0))
        self.Mh = np.zeros((0, 0))

    @property
    def size(self) -> int:
        return self.V.shape[1]

    def _deflate(self, X):
        for _ in range(2):  # Gram-Schmidt twice: once is not enough in floating point
            if self.size:
                X = X - self.V @ (self.V.T @ (self.M @ X))
        return X

    def _orthonormal(self, X, tol):
        """M-orthonormal columns spanning X, those of relative M-norm below tol dropped."""
        if X.shape[1] == 0:
            return X
        G = X.T @ (self.M @ X)
        s, U = np.linalg.eigh(0.5 * (G + G.T))
        keep = s > tol * tol
        return X @ (U[:, keep] / np.sqrt(s[keep]))

    def add(self, X) -> np.ndarray:
        """Append the part of X's columns not yet in the basis; return the new columns."""
        X = np.array(X, dtype=float)
        norms = np.sqrt(np.maximum(np.einsum("ij,ij->j", X, self.M @ X), 0.0))
        X = X[:, norms > 0] / norms[norms > 0]
        Q = self._orthonormal(self._deflate(X), self.drop_tol)
        if Q.shape[1]:
            # Restores the orthogonality the Gram eigendecomposition loses.
            Q = self._orthonormal(self._deflate(Q), 0.5)
        if Q.shape[1]:
            KQ, MQ = self.K @ Q, self.M @ Q
            self.Kh = _grow(self.Kh, self.V.T @ KQ, Q.T @ KQ)
            self.Mh = _grow(self.Mh, self.V.T @ MQ, Q.T @ MQ)
            self.V = np.concatenate([self.V, Q], axis=1)
        return Q

    def ritz(self, r) -> tuple[np.ndarray, np.ndarray]:
        """Ritz values (m,) and Ritz vectors at the rows ``r`` (R, m), mass-normalised."""
        theta, U = sla.eigh(self.Kh, self.Mh)
        return theta, self.V[r] @ U


def _grow(A, cross, corner):
    corner = 0.5 * (corner + corner.T)
    return np.block([[A, cross], [cross.T, corner]])


def _relchange(H, H0):
    scale = np.linalg.norm(H, axis=(1, 2))
    return np.linalg.norm(H - H0, axis=(1, 2)) / np.where(scale > 0, scale, 1.0)


def _rate(d_new, d_old) -> float:
    """Slowest per-line contraction over lines not yet at rounding level (capped at 1)."""
    ok = d_old > _CHANGE_FLOOR
    if not ok.any():
        return 1.0
    return float(min(1.0, np.max(d_new[ok] / d_old[ok])))


def _galerkin(part: Partition, w, eta: float, rtol: float) -> BandReference | None:
    """The Galerkin reference (module docstring), or None where it cannot be had.

    Why these vectors: the response to forces at R obeys, in its S rows,
    ``K_SS x_S = -K_SR x_R + omega² (M x)_S``, so ``x = T_G x_R + omega² S M x``: it lies
    in the Krylov space of ``S M`` started from ``T_G`` (with ``shift``, ``omega²`` reads
    ``omega² + shift``). ``S M psi = (psi - T_G psi_R) / lambda`` is already in the basis
    for an elastic mode psi, so each block only needs the new vectors of the last — and
    the first needs ``T_G`` whole, whose rigid-body part (lambda = 0) is not covered so.
    """
    # The modes first: the eigensolver's factorisation is freed before K_SS's is made, so
    # that one of them is alive at a time (they are of about the same size).
    w_top = float(w.max())
    count_modes_below(part, w_top, start=min(part.L, serep_pool(part.R, part.L) + 1))
    lam, psi = part.lowest_modes(part.computed_modes)
    try:
        solve = part.static_solve()
    except SingularPartitionError:
        return None
    max_basis = int(min(1000, max(60, part.L // 4)))
    basis = _Basis(part.M, part.K, 1e-2 * math.sqrt(rtol))
    basis.add(psi)
    T = part.guyan_transformation()
    basis.add(T)
    if basis.size > max_basis:
        return None

    def level():
        theta, P = basis.ritz(part.r)
        return theta, P, _modal_sum(P, theta, w, eta)

    try:
        theta, P, H = level()
    except np.linalg.LinAlgError:
        return None
    d_old = None
    X = T
    for _ in range(_MAX_BLOCKS):
        Y = np.zeros_like(X)
        Y[part.s] = solve(np.asarray(part.M @ X)[part.s])
        X = basis.add(Y)
        if basis.size > max_basis:
            return None
        try:
            theta, P, H_new = level()
        except np.linalg.LinAlgError:
            return None
        d = _relchange(H_new, H)
        H = H_new
        if X.shape[1] == 0:
            # Nothing new: the space is invariant under S M and holds T_G, hence the
            # response at every line, up to the directions dropped.
            est = float(np.max(d)) if d_old is None else float(np.max(d * _rate(d, d_old)))
            return _finish(w, H, eta, basis, max(est, basis.drop_tol**2), theta, P, rtol)
        if d_old is not None:
            est = float(np.max(d * _rate(d, d_old)))
            if est <= rtol:
                return _finish(w, H, eta, basis, est, theta, P, rtol)
        d_old = d
    return None


def _finish(w, H, eta, basis, est, theta, P, rtol) -> BandReference | None:
    if not (est <= rtol and np.isfinite(H).all()):
        return None
    return BandReference(w, H, eta, "galerkin", basis_size=basis.size, error_estimate=est,
                         theta=theta, P=P)
