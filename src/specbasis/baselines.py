"""Identification from measured data alone: the methods the spectral basis is compared with.

Two classical estimators that fit *all* the matrices of a model to forced
responses, with no mass or stiffness known beforehand:

:func:`mck_least_squares`
    the simultaneous least-squares fit of ``M``, ``C`` and ``K`` criticised in
    the Appendix of Fabunmi (1988), Eqs. (A1)–(A3);
:func:`impedance_inversion`
    inversion of a square FRF matrix line by line and a fit of the impedance
    ``Z(ω) = K − ω² M + iωC`` over the band (Chen, Ju & Tsuei 1996).

Both return ``(M, C, K)`` for the viscous model and ``(M, D, K)`` for the
hysteretic one, real and symmetric, so they can stand in for the spectral
basis estimators of :mod:`specbasis.identify` in a comparison (see
:func:`specbasis.uniqueness_study`).

References
----------
Fabunmi, J. A., "Spectral Basis Theory for the Identification of Structural
Dynamic Systems", AIAA Journal 26(1), 1988, Appendix, Eqs. (A1)–(A3).

Chen, S. Y., Ju, M. S. and Tsuei, Y. G., "Estimation of mass, stiffness and
damping matrices from frequency response functions", Journal of Vibration
and Acoustics 118(1), 1996, pp. 78–82.
"""

from __future__ import annotations

import numbers
import warnings
from dataclasses import dataclass
from typing import cast

import numpy as np

from ._linalg import symmetric_part
from ._typing import ArrayLike
from ._validate import choice, finite_array, frequencies
from .data import FRF_KINDS, ResponseData, to_receptance
from .errors import NonUniqueWarning, ShapeError, SpecbasisError

__all__ = ["MODELS", "MCKFit", "impedance_inversion", "mck_least_squares"]

#: Damping models of the baselines: viscous ``iωC`` (Eq. 3) or hysteretic ``iD`` (Eq. 4).
MODELS = ("viscous", "hysteretic")

#: Regressor rows streamed per QR step of mck_least_squares: 2**16 rows of 4R doubles keep the
#: temporaries at a few MB for R up to ~100, while each step is still one large LAPACK call.
QR_BLOCK_ROWS = 2**16


@dataclass(frozen=True, eq=False)
class MCKFit:
    """The Appendix fit of ``M``, damping and ``K`` with its rank diagnostics.

    ``mck_least_squares(..., full_output=True)`` returns it.

    Attributes
    ----------
    M, damping, K : numpy.ndarray, shape (R, R)
        The fitted matrices (``damping`` is ``C`` or ``D`` as ``model`` says).
    model : str
        ``"viscous"`` or ``"hysteretic"``.
    rank : int
        Numerical rank of the stacked regressor (at ``rcond``).
    n_unknowns : int
        ``3R``, the unknowns per row of ``Θ`` (full rank means ``rank == 3R``).
    n_independent_forces : int
        ``L``, the rank of the force matrix ``F`` (independent load cases).
    rank_bound : int
        ``min(3R, 2R + L)``, the largest rank noise-free data can have.
    singular_values : numpy.ndarray, shape (3R,)
        Of the regressor with unit-norm columns, descending.
    condition : float
        Their ratio largest / smallest (inf when rank deficient).
    rcond : float
        The cutoff used.
    residual : float
        ``‖Θ Ỹ − F‖_F / ‖F‖_F`` of the unsymmetrised fit.
    """

    M: np.ndarray
    damping: np.ndarray
    K: np.ndarray
    model: str
    rank: int
    n_unknowns: int
    n_independent_forces: int
    rank_bound: int
    singular_values: np.ndarray
    condition: float
    rcond: float
    residual: float

    @property
    def unique(self) -> bool:
        """Whether the fit is unique: the regressor has full rank ``3R``."""
        return self.rank == self.n_unknowns

    def diagnostics(self) -> dict:
        """The rank diagnostics as the dict ``return_diagnostics=True`` returns."""
        names = ("rank", "n_unknowns", "n_independent_forces", "rank_bound", "singular_values",
                 "condition", "rcond", "residual")
        return {name: getattr(self, name) for name in names}


def _model(model) -> str:
    return choice("model", model, MODELS, "damping model")


def _regressor_block(X: np.ndarray, w: np.ndarray, model: str) -> np.ndarray:
    """Real regressor rows of the columns ``X`` (R, n): ``[Re Ỹ, Im Ỹ]ᵀ``, shape (2n, 3R).

    ``Ỹ = [−X Ω²; i X Ω; X]`` (viscous) or ``[−X Ω²; X; i X]`` (hysteretic), so that
    ``Θ Ỹ = F`` with the real unknown ``Θ = [M | C | K]`` or ``[M | K | D]``.
    """
    if model == "viscous":
        Y = np.vstack([-X * w**2, 1j * X * w, X])
    else:
        Y = np.vstack([-X * w**2, X, 1j * X])
    return np.hstack([Y.real, Y.imag]).T


def mck_least_squares(
    data: ResponseData,
    model: str = "viscous",
    rcond: float | None = None,
    return_diagnostics: bool = False,
    full_output: bool = False,
):
    """Fit ``M``, damping and ``K`` together to forced responses, Appendix Eqs. (A1)–(A3).

    Parameters
    ----------
    data : ResponseData
        Receptance responses ``X`` (R, N), forces ``F`` (R, N) and ``omega``
        (N,) rad/s. Only the data are used: no matrix is known beforehand.
    model : {"viscous", "hysteretic"}
        ``"viscous"``: Eq. (5), ``−M X Ω² + iC X Ω + K X = F``.
        ``"hysteretic"``: Eq. (6), ``−M X Ω² + (K + iD) X = F``.
    rcond : float, optional
        Singular values of the (column-normalised) regressor below ``rcond``
        times the largest are treated as zero, both for the reported rank and
        in the solution (which is then the minimum-norm one). Default
        ``max(2N, 3R) · eps``, NumPy's working-precision rank convention.
    return_diagnostics : bool
        Also return a dict describing the rank of the fit (see below); the
        earlier form of ``full_output``, kept for one release.
    full_output : bool
        Return an :class:`MCKFit`: the three matrices with the rank
        diagnostics as named fields.

    Returns
    -------
    M, C, K : numpy.ndarray, float, shape (R, R)
        Viscous model; for ``model="hysteretic"`` the second matrix is ``D``
        (``M, D, K``). Each is the symmetric part ``½(A + Aᵀ)`` of the
        unconstrained least-squares estimate.
    MCKFit
        Instead of the three matrices, with ``full_output=True``.
    diagnostics : dict
        Only with ``return_diagnostics=True``:

        ``"rank"``
            numerical rank of the stacked regressor (at ``rcond``);
        ``"n_unknowns"``
            ``3R``, the unknowns per row of ``Θ`` (full rank means ``rank == 3R``);
        ``"n_independent_forces"``
            ``L``, the rank of the force matrix ``F`` (independent load cases);
        ``"rank_bound"``
            ``min(3R, 2R + L)``, the largest rank noise-free data can have (Notes);
        ``"singular_values"``
            of the regressor with unit-norm columns, descending, shape (3R,);
        ``"condition"``
            their ratio largest/smallest (inf when rank deficient);
        ``"rcond"``
            the cutoff used;
        ``"residual"``
            ``‖Θ Ỹ − F‖_F / ‖F‖_F`` of the unsymmetrised fit.

    Raises
    ------
    SpecbasisError
        ``data`` is not a :class:`ResponseData`, or an option is invalid.

    Warns
    -----
    NonUniqueWarning
        When the fit is not unique: the regressor is rank deficient at
        ``rcond``, or fewer than ``R`` independent force vectors were applied
        (then noise-free data would be rank deficient, and noisy data are
        full rank only through the noise, which then decides the answer).

    Notes
    -----
    Eq. (A1) stacks Eq. (5) as ``(−M | iC | K) Y = F`` with
    ``Y = [X Ω²; X Ω; X]`` (3R × N, Eq. A2), and Eq. (A3) solves it by a right
    pseudoinverse, ``(−M | iC | K) = F Y⁺``. Here the signs and ``i`` are moved
    into the regressor so that the unknown ``Θ = [M | C | K]`` (R × 3R) is
    real: ``Θ Ỹ = F`` with ``Ỹ = [−X Ω²; i X Ω; X]``, and the real and
    imaginary parts of the columns give the real system
    ``Θ [Re Ỹ, Im Ỹ] = [Re F, Im F]`` (3R unknowns per row of ``Θ``, 2N
    equations). It is solved in least squares by a Householder QR of
    ``[Re Ỹ, Im Ỹ]ᵀ``, streamed over blocks of columns (memory independent of
    ``N``), followed by an SVD of the (3R × 3R) triangular factor with unit
    column norms: the normal equations (A8) are never formed, since they
    square the condition number. Hysteretic: ``Θ = [M | K | D]`` with
    ``Ỹ = [−X Ω²; X; i X]``.

    **Rank deficiency.** Let the data be exact, ``Z(ω) x = f`` with
    ``Z(ω) = K − ω² M + iωC``, and let ``g`` be any real vector orthogonal to
    every applied force, ``gᵀ F = 0``. Then ``v = [M g; C g; K g]`` satisfies,
    for every column, ``vᵀ ỹ = gᵀ (−ω² M + iωC + K) x = gᵀ f = 0``: ``v`` is in
    the left null space of ``[Re Ỹ, Im Ỹ]``. These ``g`` form a space of
    dimension ``R − L``, with ``L = rank F`` the number of independent load
    cases, and ``g ↦ v`` is injective (``M g = 0`` implies ``g = 0`` for a
    positive definite ``M``), so

        ``rank [Re Ỹ, Im Ỹ] ≤ 3R − (R − L) = 2R + L``

    however many frequency lines are used, and any ``Θ + Γ [M | C | K]``
    with ``Γ F = 0`` fits the data exactly: an ``R (R − L)``-dimensional
    family of exact solutions. The same holds for the hysteretic model with
    ``v = [M g; K g; D g]``. Each load case's response ``x(ω) = Z(ω)⁻¹ f``
    obeys ``R − 1`` such identities, one per ``g ⊥ f``; only with ``R``
    independent load cases (every coordinate excited, a square FRF) can the
    regressor reach rank ``3R``. For generic systems and enough lines the
    bound is attained (checked on random 3-, 4- and 6-DOF models with
    ``L = 1 … R``: rank exactly ``min(3R, 2R + L)``, singular values past it
    ~1e-16 against ≥ 1e-2 before). With noise the regressor becomes full
    rank, but the ``R − L`` extra directions per row then come from the
    noise, so the estimate changes with the excitation and the noise
    realisation — the Appendix's point; :func:`specbasis.uniqueness_study`
    measures it.

    The Appendix argues from Eqs. (A4)–(A6) that ``Y = X₃ Ω₃`` with a tall
    ``Ω₃`` (3N × N) has no unique right pseudoinverse; the count above is
    the exact statement of that non-uniqueness for frequency-domain data.

    References
    ----------
    Fabunmi, J. A., AIAA Journal 26(1), 1988, Appendix, Eqs. (A1)–(A3) and (A8).
    """
    if not isinstance(data, ResponseData):
        raise SpecbasisError(
            f"data: expected a ResponseData (see ResponseData.from_frf), got {type(data).__name__}"
        )
    model = _model(model)
    for name, flag in (("return_diagnostics", return_diagnostics), ("full_output", full_output)):
        if not isinstance(flag, (bool, np.bool_)):
            raise SpecbasisError(f"{name}: expected True or False, got {flag!r}")
    R, N = data.R, data.N
    n_rows, n_unknowns = 2 * N, 3 * R
    if rcond is None:
        rcond = max(n_rows, n_unknowns) * np.finfo(float).eps
    elif (
        isinstance(rcond, bool)
        or not isinstance(rcond, numbers.Real)
        or not np.isfinite(rcond)
        or not 0 <= rcond < 1
    ):
        raise SpecbasisError(f"rcond: expected a real number in [0, 1), got {rcond!r}")

    # Streamed QR of the augmented matrix [A | B], A = [Re Ỹ, Im Ỹ]ᵀ (2N, 3R) and
    # B = [Re F, Im F]ᵀ (2N, R): its triangular factor is [[R11, R12], [0, R22]] with
    # R12 = Qᵀ B, so min ‖A θ − B‖ reduces to R11 θ ≈ R12 and the residual adds ‖R22‖.
    F = data.forces
    tri = np.zeros((0, n_unknowns + R))
    cols_per_block = max(1, QR_BLOCK_ROWS // 2)
    for start in range(0, N, cols_per_block):
        cols = slice(start, min(start + cols_per_block, N))
        Fb = F[:, cols]
        Fb = np.hstack([Fb.real, Fb.imag] if np.iscomplexobj(Fb) else [Fb, np.zeros_like(Fb)])
        block = np.hstack([_regressor_block(data.X[:, cols], data.omega[cols], model), Fb.T])
        # mode='r' returns R alone (numpy's stubs say a QRResult).
        tri = cast(np.ndarray, np.linalg.qr(np.vstack([tri, block]), mode="r"))
    tri = np.vstack([tri, np.zeros((max(0, n_unknowns + R - tri.shape[0]), n_unknowns + R))])
    R11 = tri[:n_unknowns, :n_unknowns]
    R12 = tri[:n_unknowns, n_unknowns:]
    R22 = tri[n_unknowns:, n_unknowns:]

    # Column norms of R11 are those of A (orthogonal invariance): normalise the unknowns so
    # that M, C and K, whose rows of Ỹ differ by powers of ω, count alike in the rank.
    norms = np.linalg.norm(R11, axis=0)
    scale = np.divide(1.0, norms, out=np.zeros_like(norms), where=norms > 0)
    U, s, Vt = np.linalg.svd(R11 * scale, full_matrices=False)
    keep = s > rcond * s[0] if s[0] > 0 else np.zeros_like(s, dtype=bool)
    rank = int(keep.sum())
    coef = (U[:, keep].T @ R12) / s[keep, None]
    theta = scale[:, None] * (Vt[keep].T @ coef)  # Θᵀ, (3R, R)

    fit_res = R12 - R11 @ theta
    f_norm = np.linalg.norm(F)
    residual = np.sqrt(np.sum(fit_res**2) + np.sum(R22**2)) / f_norm if f_norm > 0 else 0.0
    n_forces = int(np.linalg.matrix_rank(np.hstack([F.real, F.imag]) if np.iscomplexobj(F) else F))
    bound = min(n_unknowns, 2 * R + n_forces)
    if rank < n_unknowns or n_forces < R:
        why = (
            f"the stacked regressor has rank {rank} < 3R = {n_unknowns}"
            if rank < n_unknowns
            else f"the stacked regressor has rank {rank} = 3R only through noise or "
            f"model error (exact data: data: <= 2R + {n_forces} = {bound})"
        )
        theta_name = "[M | C | K]" if model == "viscous" else "[M | K | D]"
        warnings.warn(
            f"mck_least_squares: the simultaneous M, {'C' if model == 'viscous' else 'D'}, K "
            f"fit is not unique: {n_forces} independent force vector(s) for R = {R} "
            f"coordinates, and {why}. Any Θ + Γ {theta_name} with Γ F = 0 fits noise-free "
            "data exactly (Appendix): excite every coordinate, or fix M or K and use the "
            "spectral basis estimators.",
            NonUniqueWarning,
            stacklevel=2,
        )

    Theta = theta.T  # (R, 3R): [M | C | K] or [M | K | D]
    first, second, third = (Theta[:, k * R : (k + 1) * R] for k in range(3))
    if model == "viscous":
        M, damp, K = first, second, third
    else:
        M, K, damp = first, second, third
    out = (symmetric_part(M), symmetric_part(damp), symmetric_part(K))
    if not (return_diagnostics or full_output):
        return out
    with np.errstate(divide="ignore"):
        condition = float(s[0] / s[-1]) if rank == n_unknowns else float("inf")
    fit = MCKFit(
        *out, model=model, rank=rank, n_unknowns=n_unknowns, n_independent_forces=n_forces,
        rank_bound=bound, singular_values=s, condition=condition, rcond=float(rcond),
        residual=float(residual),
    )
    return fit if full_output else (*out, fit.diagnostics())


def impedance_inversion(
    H: ArrayLike, omega: ArrayLike, model: str = "viscous", kind: str = "receptance"
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mass, damping and stiffness by inverting a square FRF matrix (Chen, Ju & Tsuei 1996).

    Parameters
    ----------
    H : array_like, complex, shape (n_freq, n, n)
        FRF matrix measured with every coordinate excited: ``H[f, i, j]`` is
        the response at ``i`` to a unit force at ``j``.
    omega : array_like, shape (n_freq,)
        Angular frequencies of the lines, rad/s; at least two distinct
        ``|ω|`` (to separate ``K`` from ``M``).
    model : {"viscous", "hysteretic"}
        ``"viscous"``: ``Im Z = ω C``; ``"hysteretic"``: ``Im Z = D``.
    kind : {"receptance", "mobility", "accelerance"}
        What ``H`` holds; converted to receptance as in
        :meth:`ResponseData.from_frf`.

    Returns
    -------
    M, C, K : numpy.ndarray, float, shape (n, n)
        Real symmetric parts of the fits; for ``model="hysteretic"`` the
        second matrix is ``D`` (``M, D, K``).

    Raises
    ------
    ShapeError
        ``H`` is not 3-D with square (n, n) slices, or ``omega`` does not
        have one entry per line.
    SpecbasisError
        ``H`` is singular (or numerically singular) at a line — the message
        names it — fewer than two distinct ``|ω|``, a viscous fit with every
        line at 0 rad/s, or an unknown ``model`` or ``kind``.
    ZeroFrequencyError
        A 0 rad/s line with ``kind`` mobility or accelerance.
    NonFiniteError, EmptyDataError
        ``H`` or ``omega`` holds NaN/Inf or nothing.

    Notes
    -----
    The impedance is the inverse of the receptance matrix at each line,
    ``Z(ω_f) = H(ω_f)⁻¹``, computed by one batched LU solve ``H Z = I``.
    For the viscous model ``Z(ω) = K − ω² M + iωC``, so entry by entry

        ``Re Z_ij(ω_f) = K_ij − ω_f² M_ij``,  ``Im Z_ij(ω_f) = ω_f C_ij``,

    linear in the unknowns, fitted over all lines by (unweighted) least
    squares: a 2-column regression ``[1, −ω_f²]`` for ``K`` and ``M`` and a
    1-column regression ``[ω_f]`` for ``C``, solved by QR/SVD for all
    ``n²`` entries at once. For the hysteretic model ``Im Z = D`` and ``D``
    is the mean of ``Im Z`` over the lines. On exact data of a model of the
    same form every line satisfies these equations, so the fit is exact;
    with noise, ``H⁻¹`` amplifies the errors near anti-resonances and where
    ``H`` is ill conditioned (in particular, every coordinate must be
    excited and measured). The method needs no force or response outside
    the square FRF and no prior matrix.

    References
    ----------
    Chen, S. Y., Ju, M. S. and Tsuei, Y. G., "Estimation of mass, stiffness
    and damping matrices from frequency response functions", Journal of
    Vibration and Acoustics 118(1), 1996, pp. 78–82.
    """
    model = _model(model)
    if not isinstance(kind, str) or kind not in FRF_KINDS:
        raise SpecbasisError(f"kind: {kind!r} is not one of {FRF_KINDS}")
    H = finite_array("H", H, ndim=3)
    n_freq, n_out, n_in = H.shape
    if n_out != n_in:
        raise ShapeError(
            f"H: has {n_out} outputs and {n_in} inputs per line; impedance inversion needs a "
            "square FRF matrix (n_freq, n, n) with every coordinate excited"
        )
    w = frequencies("omega", omega, n=n_freq)
    H = H.astype(complex, copy=False)
    H = to_receptance(H, w, kind)
    if np.unique(np.abs(w)).size < 2:
        raise SpecbasisError(
            f"omega: has {np.unique(np.abs(w)).size} distinct |ω| value(s); separating K from "
            "M (Re Z = K − ω² M) needs at least two"
        )
    if model == "viscous" and not np.any(w != 0):
        raise SpecbasisError("omega: every line is 0 rad/s, where Im Z = ω C says nothing of C")

    n = n_out
    cond = np.linalg.cond(H)
    limit = 1.0 / (n * np.finfo(float).eps)
    bad = ~(cond < limit)  # also catches inf/nan
    if bad.any():
        f = int(np.flatnonzero(bad)[0])
        raise SpecbasisError(
            f"H: is singular to working precision at line {f} (omega = {w[f]:.6g} rad/s, "
            f"condition number {cond[f]:.3g}); {int(bad.sum())} line(s) affected. Impedance "
            "inversion needs a nonsingular FRF matrix at every line: drop those lines, or check "
            "that every coordinate is excited and that no response is a combination of others"
        )
    eye = np.broadcast_to(np.eye(n, dtype=complex), H.shape)
    Z = np.linalg.solve(H, eye).reshape(n_freq, n * n)

    # Re Z = K − ω² M over all lines; columns scaled to unit norm for the conditioning.
    A = np.column_stack([np.ones(n_freq), -(w**2)])
    a_norm = np.linalg.norm(A, axis=0)
    sol = np.linalg.lstsq(A / a_norm, Z.real, rcond=None)[0] / a_norm[:, None]
    K = sol[0].reshape(n, n)
    M = sol[1].reshape(n, n)
    if model == "viscous":
        damp = (w @ Z.imag / (w @ w)).reshape(n, n)  # LS of Im Z = ω C: one regressor column
    else:
        damp = Z.imag.mean(axis=0).reshape(n, n)
    return symmetric_part(M), symmetric_part(damp), symmetric_part(K)
