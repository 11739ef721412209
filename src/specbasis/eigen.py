"""The undamped eigenproblem ``K ψ = λ M ψ`` of dense and large sparse models.

:func:`undamped_modes` is what :meth:`specbasis.System.natural_frequencies`,
:meth:`~specbasis.System.modes` and :meth:`~specbasis.System.undamped_modes`
call. It handles the three cases a structural model brings:

- ``M`` positive definite (consistent mass): ``scipy.linalg.eigh(K, M)``;
- ``M`` positive *semi*-definite (lumped masses, massless rotational DOFs): the
  massless directions carry no inertia, so their static condensation is exact
  (Guyan 1965 with the massless DOFs as the condensed set) and the finite
  eigenvalues are those of the condensed pencil; the infinite ones (one per
  massless direction) are dropped and counted;
- large sparse models: shift-invert Lanczos (``scipy.sparse.linalg.eigsh``)
  about a shift just below zero, which needs neither a Cholesky factor of
  ``M`` nor a non-singular ``K`` (free–free models).

:func:`massless_condensation` is the exact condensation, shared with
:meth:`specbasis.System.damped_modes`.

Conventions: eigenvalues ``λ = ω²`` in rad²/s², natural frequencies in rad/s,
mode shapes as columns, mass-normalised (``ψᵀ M ψ = I``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ._validate import integer
from .errors import MatrixPropertyError, SpecbasisError
from .sweep.runner import one_blas_thread

__all__ = ["MAX_DENSE_EIG", "UndampedModes", "massless_condensation", "undamped_modes"]

#: Largest sparse model densified for the eigenproblem: a dense (2000, 2000) ``eigh`` takes
#: about a second and 64 MB; beyond, the sparse eigensolver computes the lowest modes.
MAX_DENSE_EIG = 2000

_EPS = np.finfo(float).eps
# Shift of the sparse eigensolver, as a fraction of the largest diagonal ratio K_ii / M_ii
# (a Rayleigh quotient, so at most the largest eigenvalue). Far enough below 0 that K - σM
# factorises without a zero pivot when K is singular (cond(K - σM) ~ 1e12-1e13), and close
# enough to 0 that the lowest eigenvalues keep their relative spacing 1 / (λ - σ): with a
# shift far below them (1e-6 s) Lanczos needed 8,000 solves instead of 27 for the lowest
# eight modes of a 3,000-DOF cantilever (λ_max / λ_1 ≈ 1e14).
_SHIFT = 1e-12
# |λ| up to this fraction of the spectrum's scale is a rounded zero: a rigid-body mode.
# Rounding puts the computed λ of a rigid-body mode at ~ε λ_max (dense) and far below it
# (shift-invert); 100 ε keeps the first elastic mode of a 3,000-DOF free–free beam, at
# 2.5e-13 λ_max, elastic.
_RIGID_RTOL = 100 * _EPS
# An eigenvalue below -_NEG_EIG_RTOL times the scale cannot be a rounded rigid-body mode:
# K is then indefinite and the model has no real undamped natural frequencies.
_NEG_EIG_RTOL = 1e-6


@dataclass(frozen=True, eq=False)
class UndampedModes:
    """Undamped modes of a model (:meth:`specbasis.System.undamped_modes`).

    Attributes
    ----------
    natural_frequencies : numpy.ndarray, shape (k,)
        ``sqrt(λ_r)``, rad/s, ascending; exactly 0 for rigid-body modes.
    eigenvalues : numpy.ndarray, shape (k,)
        ``λ_r = ω_r²``, rad²/s² (rigid-body modes 0).
    shapes : numpy.ndarray, shape (n, k), or None
        Column ``r`` is the mode shape of ``natural_frequencies[r]``, with
        ``shapes.T @ M @ shapes = I`` and ``shapes.T @ K @ shapes =
        diag(eigenvalues)``; the largest-magnitude entry of each column is
        positive. None when only the frequencies were asked for.
    n_rigid : int
        Number of rigid-body modes among the ``k`` (``|λ| ≤ 100 ε`` times the
        spectrum's scale).
    n_infinite : int
        Infinite eigenvalues dropped: ``n - rank(M)``, one per massless
        direction (a lumped-mass model's massless rotations). For large
        sparse models (sparse solver) the number of coordinates whose row of
        ``M`` is zero, which is all of them when the masses are lumped.
    method : str
        ``"cholesky"`` (``eigh(K, M)``), ``"massless-condensation"`` (``M``
        singular: exact condensation of its null space, then ``eigh``) or
        ``"shift-invert-lanczos"`` (sparse ``eigsh``).
    shift : float or None
        The shift ``σ`` (rad²/s²) of the sparse solver, else None.
    """

    natural_frequencies: np.ndarray
    eigenvalues: np.ndarray
    shapes: np.ndarray | None
    n_rigid: int
    n_infinite: int
    method: str
    shift: float | None = None

    def __post_init__(self):
        for arr in (self.natural_frequencies, self.eigenvalues, self.shapes):
            if arr is not None:
                arr.setflags(write=False)


def undamped_modes(M, K, n: int | None = None, vectors: bool = True) -> UndampedModes:
    """The lowest undamped modes of ``K ψ = λ M ψ`` (``M`` may be singular).

    Parameters
    ----------
    M, K : numpy.ndarray or scipy.sparse array, shape (N, N)
        Real symmetric mass (positive semi-definite) and stiffness (positive
        semi-definite) matrices, already validated (as a :class:`System`
        holds them).
    n : int, optional
        How many of the lowest modes, ``1 <= n``. Default: every finite mode
        of a dense model or a sparse one of order ``N <= 2000`` (densified);
        required for larger sparse models.
    vectors : bool
        Also compute the mode shapes (the sparse solver always does).

    Returns
    -------
    UndampedModes

    Raises
    ------
    SpecbasisError
        ``n`` is not a positive integer or exceeds the number of finite
        modes (or ``N - 1`` for the sparse solver); ``n`` not given for a
        sparse model with ``N > 2000``; the sparse solver did not converge.
    MatrixPropertyError
        ``M`` is not positive semi-definite; ``K`` is not positive
        semi-definite (an eigenvalue below ``-1e-6`` times the spectrum's
        scale); or the pencil is singular (a direction with neither mass nor
        stiffness, so ``K - σ M`` cannot be factorised).

    Notes
    -----
    **Sparse models** (``N > 2000``). With ``s = max_i K_ii / M_ii`` over the
    coordinates with mass (a Rayleigh quotient, at most ``λ_max``) and the
    shift ``σ = -1e-12 s``, ``K - σ M`` is positive definite for any model
    whose pencil is regular, rigid-body modes included, and is factorised
    once (SuperLU, symmetric mode). ARPACK's shift-invert mode iterates
    ``(K - σ M)^{-1} M`` in the ``M`` (semi-)inner product, which is valid
    for a singular ``M``; infinite eigenvalues map to ``1 / (λ - σ) = 0`` and
    are never among the largest. The Ritz vectors are then purified,
    ``Y = (K - σ M)^{-1} M Φ`` (which removes their rounding components in the
    null space of ``M``; Ericsson & Ruhe 1980, "The spectral transformation
    Lanczos method", Math. Comp. 35), and one Rayleigh–Ritz step on the same
    operator in the basis ``Y`` gives the eigenvalues and ``M``-orthonormal
    shapes. When rigid-body modes are found, their ``1 / |σ|`` dominates the
    operator and leaves the elastic modes ``ε λ_e / |σ|`` relative precision,
    so the solve is repeated about ``σ = -λ_e`` (the lowest elastic
    eigenvalue found), from the first pass's shapes.

    **Singular M, dense.** ``x = T y`` splits the coordinates into ``r``
    directions with mass and ``N - r`` without (``Tᵀ M T = diag(M_R, 0)``):
    the massless coordinates themselves when their rows of ``M`` are zero,
    else the null space of the Jacobi-scaled ``M``. The massless rows of the
    eigenproblem read ``K_0r y_r + K_00 y_0 = 0`` at every ``λ``, so
    ``y_0 = -K_00^{-1} K_0r y_r`` exactly and the ``r`` finite modes are those
    of ``(K_rr - K_r0 K_00^{-1} K_0r, M_R)``: the Guyan reduction onto the
    massive coordinates, exact here.
    """
    N = M.shape[0]
    if n is not None:
        n = integer("n", n, 1, expected="a positive integer number of modes")
    if (sp.issparse(M) or sp.issparse(K)) and N > MAX_DENSE_EIG:
        if n is None:
            raise SpecbasisError(
                f"n: is required for a sparse model of order {N} > {MAX_DENSE_EIG}: all its "
                f"modes would be a dense {N} x {N} eigenproblem; give n=k for the k lowest "
                "modes (shift-invert Lanczos)"
            )
        return _sparse_modes(sp.csc_array(M), sp.csc_array(K), n)
    # One matrix may be sparse and the other dense (a lumped M beside an FE K).
    M, K = (A.toarray() if sp.issparse(A) else np.asarray(A) for A in (M, K))
    return _dense_modes(M, K, n, vectors)


def massless_condensation(M, K, C=None):
    """Exact condensation of the massless directions of a dense model.

    Parameters
    ----------
    M : numpy.ndarray, shape (N, N)
        Real symmetric positive semi-definite mass matrix.
    K : numpy.ndarray, real or complex, shape (N, N)
        Symmetric stiffness (``K + iD`` for a hysteretic model).
    C : numpy.ndarray, shape (N, N), optional
        Viscous damping; it must not act on the massless directions.

    Returns
    -------
    M_R, K_R : numpy.ndarray, shape (r, r)
        The model on the ``r = rank(M)`` directions with mass: ``M_R``
        positive definite, ``K_R = K_rr - K_r0 K_00^{-1} K_0r``.
    C_R : numpy.ndarray, shape (r, r), or None
    expand : callable
        ``expand(Y)`` maps reduced shapes ``(r, k)`` to full ones ``(N, k)``,
        ``x = T [Y; -K_00^{-1} K_0r Y]``.

    Raises
    ------
    MatrixPropertyError
        ``M`` is not positive semi-definite; ``K_00`` is singular (a
        direction with neither mass nor stiffness); ``C`` acts on a
        massless direction (its modes would be first-order, not handled).
    """
    T, r = _massless_basis(M)
    Mt, Kt = _congruence(T, M), _congruence(T, K)
    try:
        G = sla.solve(Kt[r:, r:], Kt[r:, :r], assume_a="sym") if r < M.shape[0] \
            else np.zeros((0, r))
    except (np.linalg.LinAlgError, ValueError):
        raise MatrixPropertyError(
            "K: is singular on the massless coordinates of M: a coordinate (or combination) "
            "with neither mass nor stiffness makes K - λM singular for every λ; restrain it or "
            "give it mass"
        ) from None
    K_R = Kt[:r, :r] - Kt[:r, r:] @ G
    C_R = None
    if C is not None:
        Ct = _congruence(T, C)
        scale = max(float(np.abs(Ct).max()), np.finfo(float).tiny)
        if np.abs(Ct[r:, :]).max(initial=0.0) > 1e-12 * scale:
            raise MatrixPropertyError(
                "C: acts on massless coordinates of M (a dashpot with no mass behind it gives "
                "first-order modes, which are not handled); give those coordinates mass or "
                "move the damping"
            )
        C_R = _symmetric(Ct[:r, :r])

    def expand(Y):
        return _expand(T, np.vstack([Y, -G @ Y]))

    return _symmetric(Mt[:r, :r]), _symmetric(K_R), C_R, expand


# ----------------------------------------------------------------------------- dense


def _dense_modes(M, K, n, vectors) -> UndampedModes:
    N = M.shape[0]
    if n is not None and n > N:
        raise SpecbasisError(f"n: asks for {n} modes but the model has n = {N} coordinates")
    subset = None if n is None else [0, n - 1]
    try:
        out = sla.eigh(K, M, eigvals_only=not vectors, subset_by_index=subset)
    except np.linalg.LinAlgError:
        pass  # M is not positive definite: semi-definite (massless DOFs) or indefinite
    else:
        lam, psi = (out, None) if not vectors else out
        return _finish(lam, psi, _scale(M, K, lam), 0, "cholesky")
    M_R, K_R, _, expand = massless_condensation(M, K)
    r = M_R.shape[0]
    if n is not None and n > r:
        raise SpecbasisError(
            f"n: asks for {n} modes but the model has {r} finite ones: M has rank {r}, and "
            f"its {N - r} massless directions give infinite eigenvalues"
        )
    out = sla.eigh(K_R, M_R, eigvals_only=not vectors,
                   subset_by_index=None if n is None else [0, n - 1])
    lam, psi = (out, None) if not vectors else (out[0], expand(out[1]))
    return _finish(lam, psi, _scale(M, K, lam), N - r, "massless-condensation")


def _massless_basis(M):
    """``(T, r)``: ``x = T y`` with ``Tᵀ M T = diag(M_R, 0)``, ``M_R`` (r, r) positive definite.

    ``T`` is an index array (a permutation: massive coordinates first) when the
    massless directions are coordinates with zero rows of ``M``, else a matrix.
    """
    N = M.shape[0]
    zero = ~np.any(M, axis=1)
    massive = np.flatnonzero(~zero)
    try:
        np.linalg.cholesky(M[np.ix_(massive, massive)])
    except np.linalg.LinAlgError:
        pass
    else:
        return np.concatenate([massive, np.flatnonzero(zero)]), massive.size
    d = np.diag(M)
    # Jacobi scaling makes the rank test blind to units (kg against kg m² of rotations).
    s = np.where(d > 0, 1.0 / np.sqrt(np.where(d > 0, d, 1.0)), 1.0)
    mu, U = np.linalg.eigh(M * s[:, None] * s[None, :])
    tol = max(N, 10) * _EPS * max(float(mu[-1]), 1.0)
    if (d < 0).any() or mu[0] < -tol:
        raise MatrixPropertyError(
            "M: must be positive definite or positive semi-definite (massless coordinates), "
            f"but it has a negative {'diagonal entry' if (d < 0).any() else 'eigenvalue'}"
        )
    order = np.argsort(mu <= tol, kind="stable")  # directions with mass first
    return s[:, None] * U[:, order], int((mu > tol).sum())


def _congruence(T, A):
    return A[np.ix_(T, T)] if T.ndim == 1 else T.T @ A @ T


def _expand(T, Y):
    if T.ndim == 2:
        return T @ Y
    out = np.empty_like(Y)
    out[T] = Y
    return out


def _symmetric(A):
    return (A + A.T) / 2


def _scale(M, K, lam) -> float:
    """The spectrum's scale (rad²/s²): ``max(max λ found, max_i K_ii / M_ii)``."""
    dm, dk = M.diagonal(), K.diagonal()
    pos = dm > 0
    ratio = float(np.max(dk[pos] / dm[pos])) if pos.any() else 0.0
    top = float(np.max(np.abs(lam))) if len(lam) else 0.0
    return max(ratio, top, np.finfo(float).tiny)


def _finish(lam, psi, scale, n_infinite, method, shift=None) -> UndampedModes:
    order = np.argsort(lam)
    lam = np.array(lam[order], dtype=float)
    if lam.size and lam[0] < -_NEG_EIG_RTOL * scale:
        raise MatrixPropertyError(
            f"K: must be positive semi-definite, but the eigenproblem K psi = lambda M psi "
            f"has eigenvalue {lam[0]:.3g} (spectrum's scale {scale:.3g})"
        )
    # Rigid-body modes come out as rounding-level eigenvalues of either sign.
    rigid = lam <= _RIGID_RTOL * scale
    lam[rigid] = 0.0
    if psi is not None:
        psi = psi[:, order]
        # eigh's signs are arbitrary; fix them so results are reproducible across LAPACKs.
        peak = psi[np.argmax(np.abs(psi), axis=0), np.arange(psi.shape[1])]
        psi = psi * np.where(peak < 0, -1.0, 1.0)
    return UndampedModes(np.sqrt(lam), lam, psi, int(rigid.sum()), int(n_infinite), method,
                         shift)


# ----------------------------------------------------------------------------- sparse


def _sparse_modes(M, K, k) -> UndampedModes:
    N = M.shape[0]
    M, K = sp.csc_array(M), sp.csc_array(K)
    dm, dk = M.diagonal(), K.diagonal()
    if (dm < 0).any():
        raise MatrixPropertyError(
            "M: must be positive definite or positive semi-definite (massless coordinates), "
            f"but its diagonal entry {int(np.flatnonzero(dm < 0)[0])} is negative"
        )
    massless = int((abs(M).sum(axis=1) == 0).sum())
    # ARPACK needs k < N; the Krylov space lives in range(M), of dimension N - massless.
    most = min(N - 1, N - massless - 1)
    if k > most:
        raise SpecbasisError(
            f"n: asks for {k} modes but the sparse eigensolver gives at most {most} for this "
            f"model (order {N}, {massless} massless coordinates); ask for fewer"
        )
    pos = dm > 0
    scale = float(np.max(dk[pos] / dm[pos])) if pos.any() else 0.0
    scale = scale if scale > 0 else 1.0  # K = 0 on the massive DOFs: any negative shift
    sigma = -_SHIFT * scale
    with one_blas_thread():  # SuperLU's BLAS calls are small (see one_blas_thread)
        v0 = np.random.default_rng(0).standard_normal(N)  # reproducible Lanczos start
        lam, psi = _lanczos(K, M, k, sigma, v0)
        top = max(scale, float(np.max(np.abs(lam))))
        elastic = lam > _RIGID_RTOL * top
        if elastic.any() and not elastic.all():
            # Rigid-body modes at 1 / |σ| dominate the operator, so the elastic ones carry
            # only ε λ_e / |σ| relative precision (a 2,106-DOF free frame: 2e-9 in λ, 1e-6 in
            # the residual). Again about σ = -λ_e (the lowest elastic eigenvalue) they are
            # within a factor 2 of the rigid ones: residuals 3e-11 (1.5e-9 at 1e5 DOFs), for
            # 1.7x the time.
            sigma = -float(lam[elastic].min())
            lam, psi = _lanczos(K, M, k, sigma, psi.sum(axis=1))
    return _finish(lam, psi, top, massless, "shift-invert-lanczos", sigma)


def _lanczos(K, M, k, sigma, v0):
    """The ``k`` eigenpairs nearest above ``σ``: one LU, ARPACK's shift-invert mode, Ritz step."""
    N = K.shape[0]
    lu = _factor(K, M, sigma)
    OPinv = spla.LinearOperator((N, N), matvec=lambda x: lu.solve(np.ravel(x)), dtype=float)
    try:
        _, phi = spla.eigsh(K, k=k, M=M, sigma=sigma, which="LM", OPinv=OPinv, v0=v0)
    except spla.ArpackError as exc:
        raise SpecbasisError(
            f"n: the sparse eigensolver did not converge for the {k} lowest modes ({exc}); "
            "ask for fewer modes"
        ) from None
    return _ritz(lu, M, phi, sigma)


def _factor(K, M, sigma):
    """Sparse LU of ``K - σ M`` (symmetric mode: the diagonal pivots, the ordering of A + Aᵀ)."""
    try:
        return spla.splu(sp.csc_array(K - sigma * M), permc_spec="MMD_AT_PLUS_A",
                         diag_pivot_thresh=0.1, options={"SymmetricMode": True})
    except RuntimeError:
        raise MatrixPropertyError(
            f"K - sigma M (sigma = {sigma:.3g}) is singular: a coordinate (or combination) "
            "with neither mass nor stiffness makes the eigenproblem singular; restrain it or "
            "give it mass"
        ) from None


def _ritz(lu, M, X, sigma):
    """Eigenpairs from the basis ``X`` (N, k) by one step of ``(K - σM)^{-1} M``.

    ``Y = (K - σM)^{-1} M X`` lies in the range of the operator, free of rounding
    components in the null space of a singular ``M``; the Rayleigh–Ritz step on the same
    operator in the ``M`` inner product, ``nu = 1 / (λ - σ)``, takes its eigenvalues from
    ``M`` and solves only (a Rayleigh quotient of ``K`` would lose ``ε λ_max / λ_1`` of the
    lowest ones) and gives exactly ``M``-orthonormal shapes.
    """
    Y = lu.solve(M @ X)
    MY = M @ Y
    Z = lu.solve(MY)
    nu, W = sla.eigh(_symmetric(MY.T @ Z), _symmetric(Y.T @ MY))
    return sigma + 1.0 / nu, Y @ W
