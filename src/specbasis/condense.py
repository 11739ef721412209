"""Reduction of large FE models to retained coordinates over a band, Eqs. (25)–(32).

One entry point, :func:`condense`, dispatching to one small function per method
(:mod:`specbasis.reductions`); all share :class:`Partition`, which splits the model
into retained (R) and other (S) coordinates and factorises an S–S block once.
Free–free models and mechanisms (a singular ``K_SS``) are handled in
:mod:`specbasis.freefree`; the band FRF error every method is judged by, in
:mod:`specbasis.banderror`.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
import scipy.linalg as sla

from . import progress
from ._choices import METHOD_CHOICES, METHODS
from ._typing import ArrayLike, MatrixLike
from ._validate import (
    MAX_LOG2_IMPEDANCE,
    frequencies,
    impedance_frequencies,
    integer,
    real_number,
    system_matrix,
)
from .autochoice import best_method
from .banderror import BAND_LOSS_FACTOR, band_frf_error
from .bandreference import band_reference
from .errors import (
    NonUniqueWarning,
    NotPositiveDefiniteWarning,
    OvertruncationWarning,
    SpecbasisError,
)
from .freefree import (
    NULL_RTOL,
    OBSERVED_RTOL,
    UnobservedMotionWarning,
    describe_dofs,
    rotate_clusters,
)
from .reductions import LOAD_CASES, REDUCERS, Partition, count_modes_below
from .system import System

__all__ = ["LOAD_CASES", "METHODS", "METHOD_CHOICES", "Condensation", "Partition", "condense"]

# The methods built on the static solve of K_SS, and so on its AUTOSPC constraints.
_STATIC_METHODS = ("spectral", "guyan", "irs", "iterated-irs")


@dataclass(frozen=True, eq=False)
class Condensation:
    """A condensed model and how it was made: ``condense(..., full_output=True)``.

    Attributes
    ----------
    model : System
        The reduced model, ``System(M_R, K_R, retained=retained)``.
    method : str
        The method used (with ``method="auto"``: the one chosen).
    R, L : int
        Orders of the reduced and of the full model.
    basis_residuals : numpy.ndarray, shape (R,), or None
        Spectral method: Gram–Schmidt residual of each retained coordinate in
        the spectral basis of ``X_R``.
    dynamic_rank : int or None
        Spectral method: dynamical rank of ``X_R``.
    load_cases, weighting : str or None
        Spectral method: the load cases and the weighting of the Eq. (32) fit.
    frf_engine : str or None
        Spectral method: how ``X_R`` was computed, ``"modal"`` (fast sweep) or
        ``"exact"``.
    iterations : int or None
        Iterated IRS: iterations taken.
    eigenvalue_changes : tuple of float or None
        Iterated IRS: largest relative change of the reduced eigenvalues per
        iteration.
    serep_modes, serep_skipped : tuple of int or None
        SEREP: the modes kept and those skipped below the highest kept
        (0-based, by frequency) because the retained coordinates do not see them.
    constrained_dofs : tuple of int or None
        DOFs constrained because ``K_SS`` was singular in motions decoupled from
        the retained coordinates (AUTOSPC), one per motion; None when it was not.
    modes_below_band_top : int or None
        Modes of the full model at or below the band top (rigid-body modes
        included): ``N1`` of Eq. (19). None without ``omega``.
    unobserved_modes : int or None
        Of those, the modes whose shapes vanish at the retained coordinates
        (they are not in ``X_R``; Eq. 19 is judged without them).
    rigid_body_modes, reduced_rigid_body_modes : int or None
        Rigid-body (0 rad/s) modes of the full and of the reduced model.
    band_rad_s : tuple of float or None
        ``(min, max)`` of ``omega``, rad/s.
    full_natural_frequencies, reduced_natural_frequencies : numpy.ndarray or None
        Undamped natural frequencies (rad/s) of the full model up to the band
        top, and all of the reduced model's (NaN when ``M_R`` is not positive
        definite).
    band_error : float or None
        Band FRF error of the reduced model at the retained coordinates
        (:class:`specbasis.banderror.BandError`: relative, over all lines and
        entries, both models with ``D = loss_factor K``).
    driving_point_errors : numpy.ndarray, shape (R,), or None
        The same for each driving-point FRF, in the order of the retained coordinates.
    worst_driving_point : int or None
        The retained coordinate (index in the full model) of the largest of them.
    band_errors : dict of str to float, or None
        Band FRF error of every method judged (``method="auto"``), or of the one run.
        With ``"auto"``, the spectral and Kidder methods are judged by stand-ins built
        from the band reference unless chosen (:mod:`specbasis.autochoice`).
    skipped_methods : dict of str to str, or None
        ``method="auto"``: methods not run because another is at least as good by
        construction (iterated IRS, when SEREP kept the lowest R modes), and why.
    failed_methods : dict of str to str, or None
        ``method="auto"``: methods that could not condense the model, and why.
    loss_factor : float or None
        ``eta`` of the damping added to both models for the band errors.
    """

    model: System
    method: str
    R: int
    L: int
    basis_residuals: np.ndarray | None = None
    dynamic_rank: int | None = None
    load_cases: str | None = None
    weighting: str | None = None
    frf_engine: str | None = None
    iterations: int | None = None
    eigenvalue_changes: tuple | None = None
    serep_modes: tuple | None = None
    serep_skipped: tuple | None = None
    constrained_dofs: tuple | None = None
    modes_below_band_top: int | None = None
    unobserved_modes: int | None = None
    rigid_body_modes: int | None = None
    reduced_rigid_body_modes: int | None = None
    band_rad_s: tuple | None = None
    full_natural_frequencies: np.ndarray | None = None
    reduced_natural_frequencies: np.ndarray | None = None
    band_error: float | None = None
    driving_point_errors: np.ndarray | None = None
    worst_driving_point: int | None = None
    band_errors: dict | None = None
    skipped_methods: dict | None = None
    failed_methods: dict | None = None
    loss_factor: float | None = None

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
            elif isinstance(value, dict):
                value = dict(value)
            out[f.name] = value
        return out


def condense(
    M: MatrixLike,
    K: MatrixLike,
    retained: Sequence[int] | ArrayLike,
    omega: ArrayLike | None = None,
    method: str = "spectral",
    *,
    load_cases: str = "per-coordinate",
    weighting: str = "none",
    noise: float | None = 0.0,
    n_modes: int | None = None,
    modes: Any = None,
    frequency: float | None = None,
    max_iter: int = 200,
    tol: float = 1e-10,
    shift: float = 0.0,
    frf_method: str = "auto",
    labels: Sequence[str] | None = None,
    band_error: bool | None = None,
    check: bool = True,
    full_output: bool = False,
    return_info: bool = False,
) -> Any:
    """Reduce a large model (M_L, K_L) to the retained coordinates over a band.

    Parameters
    ----------
    M, K : ndarray or scipy.sparse matrix, shape (L, L)
        Real symmetric mass and stiffness of the large (FE) model.
    retained : sequence of int, length R
        Indices of the coordinates the reduced model keeps, in its order.
    omega : array_like, shape (n_freq,), optional
        Frequency lines of the band ω_1 ≤ ω < ω_F, rad/s, non-zero. Needed
        by ``"spectral"`` (the fit), ``"auto"`` and for the band diagnostics.
    method : {"spectral", "guyan", "irs", "iterated-irs", "serep", "kidder", "auto"}
        ``"spectral"``: the paper's Eqs. (27)–(32); ``"guyan"``: static
        reduction (Guyan 1965); ``"irs"``: improved reduced system
        (O'Callahan 1989); ``"iterated-irs"``: IRS iterated to convergence
        (Friswell, Garvey & Penny 1995), which tends to SEREP of the lowest R
        modes; ``"serep"``: system equivalent reduction–expansion
        (O'Callahan et al. 1989) with the lowest ``n_modes`` modes the
        retained coordinates observe; ``"kidder"``: exact dynamic
        condensation at ``frequency`` (Kidder 1973); ``"auto"``: the method
        whose band FRF error is least, for a few times the cost of running
        that method alone (see Notes). The default is the paper's method, as
        the design contract names it and as calls reproducing the paper rely
        on; the command line defaults to ``"auto"``, which on FE models often
        does better (SEREP on plates: ``specbasis condense``).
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
    modes : sequence of int, optional
        SEREP: the modes to keep (0-based, by frequency), instead of the
        lowest observed ones.
    frequency : float, optional
        Kidder: the frequency (rad/s) at which the reduction is exact
        (default: the median of ``omega``).
    max_iter, tol : int, float
        Iterated IRS: stop when the reduced eigenvalues change by less than
        ``tol`` (relative) or after ``max_iter`` iterations.
    shift : float
        Build the static transformation (Guyan, IRS, and K_R of the spectral
        method) from ``K + shift·M`` instead of ``K`` — for a free–free model
        whose retained coordinates do not restrain a rigid-body motion that
        couples to them (K_SS singular). The reduced matrices are still
        projections of the true M and K; the reduction is then exact at
        ω² = −shift instead of at ω = 0. Unused by SEREP and Kidder.
    frf_method : str
        Spectral method: how X_R is computed (see :meth:`System.frf`);
        ``"auto"``: the modal sweep for models of 1000 DOFs and more (400
        dense), exact solves for smaller ones.
    labels : sequence of str, length L, optional
        Labels of the model's DOFs (``"12:+Z"``), named in messages.
    band_error : bool or None
        Compute the band FRF error of the result at the retained coordinates
        (the full model's receptance there, see Notes). None: with
        ``full_output`` or ``return_info`` when ``omega`` is given;
        ``method="auto"`` always computes it (it chooses by it).
    check : bool
        Validate the matrices (symmetry, shapes, finiteness).
    full_output : bool
        Return a :class:`Condensation`: the reduced model with its
        diagnostics (method, in-band mode count, reduced and full natural
        frequencies in the band, band FRF errors, basis residuals and
        dynamical rank for the spectral method, iterations for iterated IRS,
        the modes SEREP kept and skipped, the DOFs constrained).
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
        K_SS (or Z_SS for Kidder) singular in a motion that couples to the
        retained coordinates: the message names the DOFs it moves most (retain
        one of them, or give ``shift``).
    RedundantCoordinateError
        Spectral: X_R singular (a retained coordinate is redundant). SEREP: the
        retained coordinates do not observe ``n_modes`` independent modes among
        the lowest ``max(2 n_modes, n_modes + 8)``, or the ``modes`` given are
        not independent there.
    SpecbasisError
        Bad arguments; ``"auto"`` when no method condenses the model; a band
        top or ``frequency`` whose square, or whose ``omega² M`` (``shift M``
        for ``shift``), is beyond the float range.

    Warns
    -----
    UnobservedMotionWarning
        K_SS was singular in motions decoupled from the retained coordinates,
        which were constrained (the DOFs are named); SEREP skipped modes the
        retained coordinates do not see (named, and in ``serep_skipped``).
    NonUniqueWarning
        Spectral: the dynamical rank of X_R is below R, or R exceeds the
        number of modes below ω_F (Eq. 19: the extra basis functions carry
        only residual terms, so M_R is not unique to the structure).
    OvertruncationWarning
        Fewer retained coordinates than modes below ω_F that they observe
        (R < N1, Eq. 19): the reduced model cannot reproduce every resonance
        of the band.
    NotPositiveDefiniteWarning
        The reduced mass (or stiffness of a grounded model) is not positive
        definite (semi-definite, for a free–free stiffness).

    Notes
    -----
    Spectral method, Eqs. (27)–(32): ``X_R(ω_f)`` is the response at the
    retained coordinates to unit forces there — the R–R block of
    ``Z_L(ω_f)⁻¹`` (Eq. 27 by Schur complement), computed by solving the
    full model (the fast modal sweep, in real arithmetic for an undamped
    model); ``K_R = K_RR − K_RS K_SS⁻¹ K_SR`` (Eq. 31, static
    reduction, factorising K_SS once); ``M_R`` is the real symmetric part of
    ``[K_R X_R − F_R] Ω⁻² X_R⁺`` (Eq. 32) with the spectral-basis
    pseudoinverse. Modes below the band (rigid-body modes included) are
    counted with the resonances in it for Eq. (19): their terms in Eq. (17)
    are as large there as resonant ones.

    Free–free models: a motion of the condensed-out coordinates without
    stiffness (``K_SS n = 0``) is a rigid-body mode of the full model that
    vanishes at R. When it does not couple to R through M or K it is absent
    from the response there, and it is constrained (one DOF per motion, the
    motion's component removed from the transformation), as Nastran's AUTOSPC
    does; rigid-body modes the retained coordinates see are kept by every
    method.

    Band FRF error: the full model's receptance at R over ``omega``, with
    light hysteretic damping ``D = 0.02 K`` added to it and ``0.02 K_R`` to
    each reduced model so that both are finite at resonance, against the
    reduced model's (small dense solves): ``||H_red − H_full||_F /
    ||H_full||_F`` over all lines, and per driving point. The full model's
    receptance is the modal sum over all modes up to 1000 DOFs; above, a
    Galerkin model on the lowest modes, Guyan's transformation and Krylov
    blocks of ``K_SS⁻¹ M`` (the factorisation the static methods use), to an
    estimated 1e-6 per line (:mod:`specbasis.bandreference`).

    ``"auto"`` (:mod:`specbasis.autochoice`) judges every method so against
    that one reference: SEREP, Guyan and IRS are run; the spectral and Kidder
    methods are judged by stand-ins made from the reference (Eq. 32 fitted
    to its receptance, Kidder's projections from its response at the
    frequency), and run only if they win; iterated IRS, whose limit is
    SEREP's model of the lowest R modes, is not run when SEREP kept those
    (``skipped_methods``). The model returned is the chosen method's own.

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
    >>> best = condense(beam.M, beam.K, middle_and_tip, omega, method="auto",
    ...                 full_output=True)
    >>> best.band_error == min(best.band_errors.values())
    True
    """
    if method not in METHOD_CHOICES:
        raise SpecbasisError(f"method: {method!r} is not one of {METHOD_CHOICES}")
    if check:
        M = system_matrix("M", M, allow_sparse=True)
        K = system_matrix("K", K, n=None, allow_sparse=True)
        if K.shape != M.shape:
            raise SpecbasisError(f"K: has shape {K.shape} but M has shape {M.shape}")
    shift = real_number("shift", shift, minimum=0.0)
    if method in ("iterated-irs", "auto"):
        max_iter = integer("max_iter", max_iter, minimum=1, expected="an integer >= 1")
        tol = real_number("tol", tol, minimum=0.0, strict=True)
    if frequency is not None:
        frequency = real_number("frequency", frequency, minimum=0.0)
    if retained is None:
        raise SpecbasisError("retained: give the indices of the coordinates to keep")
    if labels is not None:
        labels = [str(x) for x in labels]
        if len(labels) != np.shape(K)[0]:
            raise SpecbasisError(
                f"labels: expected one label per DOF of the model ({np.shape(K)[0]}), got "
                f"{len(labels)}"
            )
    w = None if omega is None else frequencies(
        "omega", omega, nonzero=method in ("spectral", "auto"))
    check_scales(M, w, frequency, shift)
    part = Partition(M, K, retained, shift, labels=labels)
    if method == "auto" and w is None:
        raise SpecbasisError(
            "omega: method='auto' picks the method by its band FRF error, so it needs the "
            "band's frequency lines (rad/s)"
        )
    if method == "auto":
        band_error = True  # what it chooses by
    elif band_error is None:
        band_error = w is not None and (full_output or return_info)
    info = {"method": method, "R": part.R, "L": part.L}
    kwargs = dict(omega=w, load_cases=load_cases, weighting=weighting, noise=noise,
                  n_modes=n_modes, modes=modes, frequency=frequency, max_iter=max_iter,
                  tol=tol, frf_method=frf_method)
    ref = None
    if band_error and w is not None:
        # 0 rad/s lines of a free-free model have no receptance: judged without them.
        progress.phase(f"the band reference: the full model's FRFs at {part.R} coordinates "
                       "(for the band error)")
        ref = band_reference(part, w[w > 0])
    if method == "auto":
        assert ref is not None
        Mr, Kr, err = best_method(part, ref, kwargs, info)
    else:
        progress.phase(f"condensing by {method!r}")
        Mr, Kr = REDUCERS[method](part, info=info, **kwargs)
        progress.phase(f"band FRF error of {method!r}")
        err = None if ref is None else band_frf_error(ref.H, Mr, Kr, ref.w)
        if err is not None:
            info["band_errors"] = {method: err.overall}
    if err is not None:
        info.update(band_error=err.overall, driving_point_errors=err.driving_points.tolist(),
                    worst_driving_point=int(part.r[err.worst]), loss_factor=BAND_LOSS_FACTOR)
    if info["method"] in _STATIC_METHODS:
        _report_constrained(part)
    reduced = System(Mr, Kr, retained=part.r.tolist())
    progress.phase("natural frequencies of the full and the reduced model")
    _diagnose(part, w, Mr, Kr, info["method"], info)
    result = _condensation(reduced, info)
    if full_output:
        return result
    return (reduced, result.as_dict()) if return_info else reduced


def check_scales(M, w, frequency, shift) -> None:
    """Refuse frequencies and a shift whose dynamic stiffness leaves the float range.

    Every method forms ``K - omega² M`` (the band error, Kidder at ``frequency``) or
    ``K + shift M``: beyond the float range they are infinite and the answer NaN or a
    traceback (:func:`~specbasis._validate.impedance_frequencies`).
    """
    impedance_frequencies("omega", 0.0 if w is None or not w.size else float(w.max()), M)
    impedance_frequencies("frequency", frequency or 0.0, M, what="")
    peak = float(abs(M).max()) if M.shape[0] else 0.0
    if shift and peak and np.log2(shift) + np.log2(peak) > MAX_LOG2_IMPEDANCE:
        raise SpecbasisError(
            f"shift: {shift:g} times M (max |M| = {peak:.3g}) is beyond the float range: "
            "K + shift M cannot be formed; a shift of the order of the lowest flexible "
            "eigenvalue (rad²/s²) is enough")


def _report_constrained(part: Partition) -> None:
    """The AUTOSPC warning: which decoupled stiffness-free motions were constrained."""
    if part.free is None:
        return
    N = part.free.decoupled
    big = np.abs(N).max(axis=1)
    moved = part.s[big > 1e-6 * big.max()]
    warnings.warn(
        f"K_SS is singular: {N.shape[1]} motion(s) of the condensed-out coordinates have no "
        "stiffness and no coupling to the retained coordinates through K or M (rigid-body "
        "modes of the full model that vanish at the retained coordinates, e.g. the in-plane "
        "motion of a plate condensed to its out-of-plane DOFs); they were constrained, as "
        f"Nastran's AUTOSPC does, at DOFs {describe_dofs(part.constrained, part.labels)}. "
        f"They move DOFs {describe_dofs(moved, part.labels)}, and they are not in the "
        "response at the retained coordinates, so the reduced model leaves them out",
        UnobservedMotionWarning,
        stacklevel=3,
    )


def _condensation(reduced: System, info: dict) -> Condensation:
    """The diagnostics the methods gathered in ``info``, as a frozen :class:`Condensation`."""
    values = dict(info)
    for name in ("basis_residuals", "full_natural_frequencies", "reduced_natural_frequencies",
                 "driving_point_errors"):
        if name in values:
            arr = np.array(values[name], dtype=float)
            arr.setflags(write=False)
            values[name] = arr
    for name in ("eigenvalue_changes", "band_rad_s"):
        if name in values:
            values[name] = tuple(float(v) for v in values[name])
    for name in ("serep_modes", "serep_skipped", "constrained_dofs"):
        if name in values:
            values[name] = tuple(int(v) for v in values[name])
    for name in ("band_errors", "skipped_methods", "failed_methods"):
        if name in values:
            values[name] = dict(values[name])
    return Condensation(model=reduced, **values)


def _diagnose(part: Partition, w, Mr, Kr, method, info):
    """Eq. (19) counts, rigid-body modes and definiteness of the reduced matrices, as warnings."""
    if part.free is not None and method in _STATIC_METHODS:
        info["constrained_dofs"] = part.constrained.tolist()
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
    # Relative to the model's stiffness at R too: a rigid K_R is all rounding.
    k_scale = max(abs(ev_k).max(), float(np.abs(part.K.diagonal()[part.r]).max()), 1e-300)
    if ev_k.min() < -1e-8 * k_scale:
        warnings.warn(
            f"the reduced stiffness K_R of method {method!r} is indefinite (smallest "
            f"eigenvalue {ev_k.min():.3g})",
            NotPositiveDefiniteWarning,
            stacklevel=3,
        )
    if w is None:
        return
    w_top = float(w.max())
    n1, wn_full, psi = count_modes_below(part, w_top, start=part.R + 2)
    lam_full = wn_full**2
    # Unobserved modes (their shapes vanish at R, after rotating repeated eigenvalues'
    # bases) are not in X_R: Eq. (19) is about the modes the data can show.
    lam_rot, psi = rotate_clusters(lam_full, psi, part.r, part.lam_ref,
                                   complete=lam_full.size == part.L)
    below = np.flatnonzero(np.sqrt(lam_rot) <= w_top)
    unseen = sum(np.abs(psi[part.r, j]).max() <= OBSERVED_RTOL * np.abs(psi[:, j]).max()
                 for j in below)
    rigid = NULL_RTOL * part.lam_ref
    try:
        lam_r = sla.eigvalsh(Kr, Mr)
        n_rigid_r = int(np.count_nonzero(lam_r <= rigid))
    except np.linalg.LinAlgError:  # M_R not positive definite: warned above
        lam_r = np.full(part.R, np.nan)
        n_rigid_r = None
    info.update(
        modes_below_band_top=n1,
        unobserved_modes=int(unseen),
        rigid_body_modes=int(np.count_nonzero(lam_full <= rigid)),
        band_rad_s=[float(w.min()), w_top],
        full_natural_frequencies=wn_full[wn_full <= w_top].tolist(),
        reduced_natural_frequencies=np.sqrt(np.clip(lam_r, 0, None)).tolist(),
    )
    if n_rigid_r is not None:
        info["reduced_rigid_body_modes"] = n_rigid_r
    seen = n1 - int(unseen)
    note = f" ({unseen} more vanish at the retained coordinates)" if unseen else ""
    if part.R < seen:
        warnings.warn(
            f"R = {part.R} retained coordinates but {seen} modes of the full model that they "
            f"observe lie at or below the band top {w_top:.4g} rad/s{note}: the reduced model "
            "cannot reproduce all of them (over-truncation, Eq. 19 needs N1 <= R)",
            OvertruncationWarning,
            stacklevel=3,
        )
    elif part.R > seen and method == "spectral" and part.s.size:
        warnings.warn(
            f"R = {part.R} retained coordinates but only {seen} modes of the full model lie at "
            f"or below the band top {w_top:.4g} rad/s{note}: the {part.R - seen} extra basis "
            "function(s) of X_R carry only residual terms of modes above the band, so M_R is "
            "fitted to them and is not unique to the structure (Eq. 19); retain fewer "
            "coordinates or widen the band",
            NonUniqueWarning,
            stacklevel=3,
        )
