"""Eq. (19) before the expensive work: the non-unique answer at the cost of the linear one.

When the spectral basis of the data finds fewer dynamical coordinates than the model
has (rank < R), no refinement can make the matrix unique to the structure: another
data set would give another matrix that fits as well (Eq. 19, ``N1 <= R < N2``). The
refinement of such a problem wanders along the directions the data leave free, and
its cost has no bound (a 30-coordinate chain with 5 modes in its band: 692 s against
23 s for the linear estimate, and a verdict of model error for want of a minimum).
:func:`answer_at_once` gives instead the linear estimate with the verdict
``"non-unique"``, the coordinates the data do support and what to do next.

A rank below R may also come from a weak mode under the basis's noise threshold,
whose information a weighted fit still uses. Where that is cheap to see (the Fisher
information at the linear estimate of a small problem, :data:`PROBE_BUDGET`), a
matrix the data determine to better than 10 % is handed back to the full pipeline,
as the verdict judges it (:mod:`specbasis.verdict`); for the others the rank decides.
"""

from __future__ import annotations

import warnings

import numpy as np

from .estimators import resolve_weighting
from .fisher import Modal, covariance_at, determined, entry_std
from .outputerror import OutputErrorModel, Unknown
from .refine import NoiseModel
from .verdict import UNDETERMINED, residual_statistics

__all__ = ["PREDICT_BUDGET", "PROBE_BUDGET", "answer_at_once", "every_mode_in_band",
           "supported_coordinates"]

#: Complex multiply-adds the Fisher probe may cost (``L R⁴ (R + n)``: about 0.1 s), so
#: that it runs on small problems only (R up to about 6 over a thousand lines).
PROBE_BUDGET = 1e8

#: The model's FRFs at the linear estimate (``L`` solves of ``R × R``, ``L R³``) are
#: computed for the misfit when they cost at most this multiple of the linear estimate
#: (``R² N``: the QR of X), or at most :data:`PROBE_BUDGET`.
PREDICT_BUDGET = 8.0


def every_mode_in_band(modes, omega, R: int) -> bool:
    """Whether the known model has all ``R`` of its modes in the band of ``omega``.

    ``modes``: ``(natural frequencies, shapes)`` of the known ``M`` and ``K``
    (:attr:`Problem.modes`), or None when they are not both known (then False: the
    rank alone decides).
    """
    if modes is None:
        return False
    w = np.abs(np.asarray(omega))
    wn = np.asarray(modes[0])
    return wn.size == R and bool(np.all((wn >= w.min()) & (wn <= w.max())))


def supported_coordinates(check) -> list[int]:
    """The coordinates the data support: ``check.keep`` (rank-revealing order) when the
    basis gives it, else the non-redundant ones in coordinate order."""
    keep = getattr(check, "keep", None)
    if keep is not None:
        return [int(i) for i in keep]
    redundant = set(int(i) for i in check.redundant)
    return [i for i in range(check.R) if i not in redundant]


def _names(indices, labels) -> str:
    if labels is None:
        return ", ".join(str(i) for i in indices)
    return ", ".join(f"{labels[i]}" for i in indices)


def _model(problem, lines, E):
    return OutputErrorModel(
        lines, problem.known_impedance(lines.omega).astype(complex),
        [Unknown(name, coef(lines.omega).astype(complex), E)
         for name, coef, _ in problem.unknowns])


def answer_at_once(problem, reps, lines, check, *, weighting, noise, floor, power,
                   elements=None, variance=None, labels=None):
    """The linear estimate with the evidence that the data do not make it unique.

    Parameters
    ----------
    problem : Problem
        What is known and sought (:class:`~specbasis.identification.Problem`).
    reps : sequence of ResponseData
        The repeats; ``lines`` their mean by line.
    lines : Lines
        The mean of the repeats, line by line.
    check : SpectralBasis
        The uniqueness check, ``check.rank < R``.
    weighting : str
        ``weighting=`` of the identify function (``"auto"``: ``"iv"`` with repeats,
        ``"column-norm"`` with one measurement).
    noise : float or None
        ``noise=`` of the identify function.
    floor : float
        The noise floor of the multiplicative model.
    power : int
        The measure's power of ``iω`` for the FRF misfit.
    elements : numpy.ndarray, shape (P, R, R), optional
        Validated element matrices.
    variance : numpy.ndarray, optional
        Variances of the mean of the repeats in the line layout.
    labels : sequence of str, optional
        The responses' labels, to name the coordinates.

    Returns
    -------
    dict or None
        The fields of an :class:`~specbasis.identified.Identification` but
        ``measure``, ``warnings`` and ``suspects``; None when the Fisher probe finds
        the matrix determined (then the full pipeline judges it).
    """
    R, N = reps[0].X.shape
    rank = int(check.rank)
    name = resolve_weighting(weighting, len(reps))
    matrix = problem.linear(reps, name, noise, check)
    L = lines.L
    probe = L * float(R) ** 4 * (R + lines.n) <= PROBE_BUDGET
    predict = probe or L * float(R) ** 3 <= max(PREDICT_BUDGET * R * R * N, PROBE_BUDGET)
    model = theta = stats = cov = None
    if predict:
        model = _model(problem, lines, elements)
        theta = model.parameters(problem.split(matrix))
        try:
            _, Xh = model.predict(theta)
        except np.linalg.LinAlgError:
            predict = probe = False
        else:
            stats = residual_statistics(lines, Xh, power, floor, dof_used=model.n_params)
            if elements is not None:
                matrix = problem.join(model.matrices(theta))
    relative = None
    if probe and stats is not None and model is not None:
        nm = (NoiseModel("variance", floor, variance) if variance is not None
              else NoiseModel("multiplicative", floor))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            cov = covariance_at(model, theta, nm, stats.noise_fit)
            relative = determined(model, theta, cov)
        if np.isfinite(relative) and relative <= UNDETERMINED:
            return None
    supported = supported_coordinates(check)
    redundant = [i for i in range(R) if i not in set(supported)]
    reasons = [
        f"the data support {rank} degrees of freedom over the band (the dynamical rank "
        f"of X) but the model has R = {R} coordinates: Eq. (19), N1 <= R < N2, does not "
        "hold, so another data set would give another matrix that fits these data as well"
        + ("" if relative is None else
           f" (the Fisher information at the linear estimate determines it only to "
           f"{relative:.2g}, relative standard deviation)"),
        f"the coordinates the data support: {_names(supported, labels)}; redundant "
        f"(their responses are combinations of the others' to the noise): "
        f"{_names(redundant, labels) or 'none'}",
        "next: identify at the coordinates the data support (coordinates=\"auto\", "
        "command line --coordinates auto: the known matrices condensed to them), use fewer "
        "sensors, or add references or widen the band so that more modes respond",
        f"this is the linear estimate ({name}), not refined: the refinement cannot make "
        "a matrix the data do not determine unique"
        + ("" if stats is None else f"; its FRF misfit is {stats.frf_error:.3g}"),
    ]
    if cov is None or model is None:
        nan = np.full((R, R), np.nan)
        std = problem.join([nan] * len(problem.unknowns))
        cov = np.full((0, 0), np.nan)  # not computed: P² values would dwarf the data
    else:
        std = problem.join(entry_std(model, cov))
    try:
        modes = problem.system(matrix).damped_modes()
        nan = np.full(modes.natural_frequencies.shape, np.nan)
        modal = Modal(modes.natural_frequencies, modes.damping_ratios, modes.eigenvalues,
                      nan, nan)
    except (ValueError, np.linalg.LinAlgError):
        nan = np.full(R, np.nan)
        modal = Modal(nan, nan, nan + 0j, nan, nan)
    level = float(noise) if noise is not None else float(check.noise or np.nan)
    nan_ = float("nan")
    return dict(
        matrix=matrix, std=std, estimator=name, start=name, modal=modal,
        frf_error=stats.frf_error if stats is not None else nan_, noise_level=level,
        verdict="non-unique", reasons=tuple(reasons), quantity=problem.quantity,
        model=problem.model, noise_estimated=noise is None,
        whiteness=stats.whiteness if stats is not None else nan_,
        chi2=stats.noise_fit**2 if stats is not None else nan_, iterations=0,
        converged=True, start_frf_errors={} if stats is None else {name: stats.frf_error},
        covariance=cov, basis=check)
