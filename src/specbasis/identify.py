"""Identification of damping, complex stiffness and mass matrices, Eqs. (20)–(24)."""

from __future__ import annotations

import warnings

import numpy as np

from ._validate import system_matrix
from .basis import spectral_basis
from .data import ResponseData, require_nonzero_omega
from .errors import NonUniqueWarning, SpecbasisError

__all__ = [
    "WEIGHTINGS",
    "identify_complex_stiffness",
    "identify_damping",
    "identify_mass",
]

#: Column weightings accepted by the identify functions. "none" is the paper's
#: estimator; "column-norm" divides each column of X and F by the norm of the
#: column of X, so that every (frequency line, load case) counts alike in the
#: least-squares fit instead of the few lines at resonance peaks. Either is
#: exact on noise-free data, since Eqs. (5)–(6) hold column by column.
WEIGHTINGS = ("none", "column-norm")

DAMPING_MODELS = ("viscous", "hysteretic")


def _order_of(data) -> int:
    if not isinstance(data, ResponseData):
        raise SpecbasisError(
            f"data: expected a ResponseData (see ResponseData.from_frf), got {type(data).__name__}"
        )
    return data.R


def _weighted(data: ResponseData, weighting: str) -> ResponseData:
    if weighting not in WEIGHTINGS:
        raise SpecbasisError(f"weighting: {weighting!r} is not one of {WEIGHTINGS}")
    if weighting == "none":
        return data
    norms = np.sqrt(np.einsum("ij,ij->j", data.X.real, data.X.real)
                    + np.einsum("ij,ij->j", data.X.imag, data.X.imag))
    w = np.divide(1.0, norms, out=np.zeros_like(norms), where=norms > 0)
    return ResponseData(data.X * w, data.forces * w, data.omega, data.load_case)


def _basis_of(data, weighting: str, noise: float | None):
    """Weight the columns, decompose X and report non-uniqueness.

    Returns the (weighted) data and its spectral basis.
    """
    data = _weighted(data, weighting)
    basis = spectral_basis(data.X, noise=noise, load_case=data.load_case, check_finite=False)
    basis.require_nonsingular()
    if basis.rank < data.R:
        low = np.array2string(basis.residuals[list(basis.redundant)], precision=3)
        warnings.warn(
            f"the dynamical rank of X is {basis.rank}, below the model order R = {data.R}: "
            f"the basis functions of coordinate(s) {list(basis.redundant)} are at the noise "
            f"level (residuals {low}"
            f" <= threshold {basis.threshold:.3g}, noise {basis.noise:.3g}"
            f"{' estimated' if basis.noise_estimated else ''}). The identified matrix fits this "
            "data but is not unique to the structure (Eq. 19, N1 <= R < N2): use fewer "
            "coordinates or a band where more modes respond.",
            NonUniqueWarning,
            stacklevel=3,
        )
    return data, basis


def _bracket_pinv(basis, data, force_sign, terms, power) -> np.ndarray:
    """``[s F + Σ c_k L_k X Ω^p_k] Ω^power X⁺`` for the equations (20)–(24).

    ``terms`` is a list of ``(c_k, L_k, p_k)``: a scalar, a real (R, R) model
    matrix and a power of ω. The bracket is formed block by block of columns
    and handed to :meth:`SpectralBasis.apply_pinv`, so it is never held
    whole. Forming it first lets the large terms (K X against M X Ω², say)
    cancel column by column at working precision before the pseudoinverse,
    instead of after it where the cancellation would amplify its error.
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
        return out

    return basis.apply_pinv(block)


def _real_symmetric(A: np.ndarray) -> np.ndarray:
    # ¼(A + Ā + Aᵀ + A^H) of the paper is the real part of the symmetric part.
    return np.ascontiguousarray(((A + A.T) / 2).real)


def identify_damping(
    data: ResponseData,
    M,
    K,
    model: str = "viscous",
    weighting: str = "none",
    noise: float | None = None,
) -> np.ndarray:
    """Damping matrix from forced responses, given mass and stiffness, Eqs. (20)–(21).

    Parameters
    ----------
    data : ResponseData
        Receptance responses ``X`` (R, N), forces ``F`` (R, N) and ``omega``
        (N,) rad/s.
    M, K : array_like, shape (R, R)
        Known real symmetric mass and stiffness matrices (consistent units,
        e.g. kg and N/m).
    model : {"viscous", "hysteretic"}
        ``"viscous"``: ``C`` of Eq. (3), force ``iωC x`` (units N·s/m).
        ``"hysteretic"``: ``D`` of Eq. (4), force ``iD x`` (units N/m).
    weighting : {"none", "column-norm"}
        Column weighting of the fit (see ``WEIGHTINGS``); ``"none"`` is the
        paper's estimator.
    noise : float, optional
        Relative rms noise of ``X`` for the dynamical-rank check (see
        :func:`spectral_basis`); ``None`` estimates it.

    Returns
    -------
    ndarray, float, shape (R, R)
        The real symmetric part ¼(C + C̄ + Cᵀ + C^H) of the estimate.

    Raises
    ------
    RedundantCoordinateError
        When ``X`` is singular to working precision (names the coordinates).
    ZeroFrequencyError
        A 0 rad/s column with the viscous model (Eq. 20 divides by ω).
    SpecbasisError
        Bad shapes or values of ``data``, ``M``, ``K`` or the options.

    Warns
    -----
    NonUniqueWarning
        When the dynamical rank of ``X`` is below ``R``.

    Notes
    -----
    Viscous, Eq. (20): ``C = -i [F - K X + M X Ω²] Ω⁻¹ X⁺``.
    Hysteretic, Eq. (21): ``D = -i {[F + M X Ω²] X⁺ - K}`` (the paper
    prints diag(φ_f²) for diag(ω_f²)). ``X⁺`` is the spectral-basis
    pseudoinverse of Eq. (9), applied without forming it
    (:meth:`SpectralBasis.apply_pinv`).
    """
    if model not in DAMPING_MODELS:
        raise SpecbasisError(f"model: {model!r} is not one of {DAMPING_MODELS}")
    R = _order_of(data)
    M = system_matrix("M", M, n=R)
    K = system_matrix("K", K, n=R)
    if model == "viscous":
        require_nonzero_omega(data, "Eq. (20) (viscous damping)")
    data, basis = _basis_of(data, weighting, noise)
    if model == "viscous":
        # Eq. (20): -i [F - K X + M X Ω²] Ω⁻¹ X⁺
        B = _bracket_pinv(basis, data, 1.0, [(-1.0, K, 0), (1.0, M, 2)], power=-1)
    else:
        # Eq. (21): -i {[F + M X Ω²] X⁺ - K} = -i [F + M X Ω² - K X] X⁺, as X X⁺ = I.
        B = _bracket_pinv(basis, data, 1.0, [(1.0, M, 2), (-1.0, K, 0)], power=0)
    return _real_symmetric(-1j * B)


def identify_complex_stiffness(
    data: ResponseData, M, weighting: str = "none", noise: float | None = None
) -> np.ndarray:
    """Complex stiffness ``K + iD`` from forced responses, given mass, Eq. (22).

    Parameters
    ----------
    data : ResponseData
        Receptance responses, forces and ``omega`` (rad/s).
    M : array_like, shape (R, R)
        Known real symmetric mass matrix.
    weighting : {"none", "column-norm"}
        Column weighting (see ``WEIGHTINGS``); ``"none"`` is the paper's
        estimator.
    noise : float, optional
        Relative rms noise of ``X`` for the dynamical-rank check.

    Returns
    -------
    ndarray, complex, shape (R, R)
        The symmetric part ½(K + Kᵀ) of ``[F + M X Ω²] X⁺``; its real part is
        the stiffness ``K``, its imaginary part the hysteretic damping ``D``.

    Raises
    ------
    RedundantCoordinateError, SpecbasisError
        As :func:`identify_damping`.

    Warns
    -----
    NonUniqueWarning
        When the dynamical rank of ``X`` is below ``R``.
    """
    R = _order_of(data)
    M = system_matrix("M", M, n=R)
    data, basis = _basis_of(data, weighting, noise)
    Kc = _bracket_pinv(basis, data, 1.0, [(1.0, M, 2)], power=0)  # Eq. (22)
    return (Kc + Kc.T) / 2


def identify_mass(
    data: ResponseData,
    K,
    C=None,
    D=None,
    weighting: str = "none",
    noise: float | None = None,
) -> np.ndarray:
    """Mass matrix from forced responses, given stiffness and damping, Eqs. (23)–(24).

    Parameters
    ----------
    data : ResponseData
        Receptance responses, forces and ``omega`` (rad/s, non-zero).
    K : array_like, shape (R, R)
        Known real symmetric stiffness matrix.
    C : array_like, shape (R, R), optional
        Known viscous damping (Eq. 23).
    D : array_like, shape (R, R), optional
        Known hysteretic damping (Eq. 24). Give at most one of ``C``, ``D``;
        with neither the model is undamped (Eq. 23 with ``C = 0``).
    weighting : {"none", "column-norm"}
        Column weighting (see ``WEIGHTINGS``); ``"none"`` is the paper's
        estimator.
    noise : float, optional
        Relative rms noise of ``X`` for the dynamical-rank check.

    Returns
    -------
    ndarray, float, shape (R, R)
        The real symmetric part of ``[iC X Ω + K X - F] Ω⁻² X⁺`` (Eq. 23) or
        of ``[(K + iD) X - F] Ω⁻² X⁺`` (Eq. 24).

    Raises
    ------
    ZeroFrequencyError
        A 0 rad/s column (both equations divide by ω²).
    RedundantCoordinateError, SpecbasisError
        As :func:`identify_damping`; also when both ``C`` and ``D`` are given.

    Warns
    -----
    NonUniqueWarning
        When the dynamical rank of ``X`` is below ``R``.
    """
    if C is not None and D is not None:
        raise SpecbasisError(
            "C, D: give the viscous damping C (Eq. 23) or the hysteretic damping D (Eq. 24), "
            "not both"
        )
    R = _order_of(data)
    terms = [(1.0, system_matrix("K", K, n=R), 0)]
    if C is not None:
        terms.append((1j, system_matrix("C", C, n=R), 1))  # Eq. (23): i C X Ω
    if D is not None:
        terms.append((1j, system_matrix("D", D, n=R), 0))  # Eq. (24): i D X
    require_nonzero_omega(data, "Eqs. (23)-(24) (mass)")
    data, basis = _basis_of(data, weighting, noise)
    # [i C X Ω + (K + iD) X - F] Ω⁻² X⁺
    return _real_symmetric(_bracket_pinv(basis, data, -1.0, terms, power=-2))
