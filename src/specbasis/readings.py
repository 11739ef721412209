"""The input checks of the identification pipeline, and the fits that confirm them.

:func:`matrix_suspects` and :func:`data_suspects` run the checks that need no fit
(the given matrices, the frequency units against the FRF peaks, the sensors against
the model's mode shapes: :mod:`specbasis.suspects`, :mod:`specbasis.sensorcheck`);
when the verdict is
model error, :func:`confirmed_suspects` fits the data under each other reading of
the input (a quick linear estimate each) and marks a suspicion *decisive* when the
corrected reading explains the data far better (:func:`specbasis.suspects.far_better`).
"""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np

from ._linalg import column_norms
from .data import FRFData, ResponseData
from .estimators import mean_of
from .outputerror import Lines, OutputErrorModel, Unknown
from .sensorcheck import sensor_suspicion
from .suspects import (
    Suspect,
    alternative_readings,
    check_known_matrix,
    far_better,
    frequency_unit_suspicion,
)
from .verdict import residual_statistics

__all__ = ["confirmed_suspects", "data_suspects", "matrix_suspects", "misfits",
           "response_labels", "row_errors", "undamped_modes"]


def misfits(model: OutputErrorModel, theta, lines: Lines, floor: float, power: int):
    """(weighted misfit with the data's multiplicative weights, FRF error) of ``theta``."""
    try:
        Xh = model.responses(theta)
    except np.linalg.LinAlgError:
        return math.inf, math.inf
    present = np.broadcast_to(lines.present[:, None, :], Xh.shape)
    E = np.where(present, lines.X - Xh, 0.0)
    S = np.abs(lines.X) ** 2 + (floor * lines.peaks()) ** 2
    W = np.where(present & (S > 0), 1.0 / np.where(S > 0, S, 1.0), 0.0)
    return float(np.sum(W * np.abs(E) ** 2)), residual_statistics(
        lines, Xh, power, floor).frf_error


def row_errors(lines: Lines, Xh: np.ndarray, power: int) -> np.ndarray:
    """Relative FRF misfit of each response (row), in the measure of ``power``, shape (R,)."""
    present = np.broadcast_to(lines.present[:, None, :], Xh.shape)
    scale = np.abs(lines.omega)[:, None, None] ** (2 * power)
    num = np.sum(scale * np.abs(np.where(present, lines.X - Xh, 0.0)) ** 2, axis=(0, 2))
    den = np.sum(scale * np.abs(np.where(present, lines.X, 0.0)) ** 2, axis=(0, 2))
    return np.sqrt(num / np.where(den > 0, den, np.inf))


def undamped_modes(M, K):
    """``(natural frequencies (R,), shapes (R, R))`` of real symmetric ``M``, ``K``.

    None when ``M`` is not positive definite (reported by its own check).
    """
    import scipy.linalg as sla

    try:
        lam, shapes = sla.eigh(K, M)
    except (np.linalg.LinAlgError, ValueError):
        return None
    return np.sqrt(np.clip(lam, 0.0, None)), shapes


def response_labels(data):
    """The response labels of FRFData (or of the first of repeats), for messages; else None."""
    first = data[0] if isinstance(data, list | tuple) and data else data
    return list(first.responses) if isinstance(first, FRFData) else None


def matrix_suspects(problem) -> list[Suspect]:
    """The given matrices' suspicions (not definite); raises for a negative definite mass.

    ``problem`` is an :class:`~specbasis.identification.Problem`.
    """
    found = [check_known_matrix(name, A, definite) for name, A, definite in problem.checks]
    return [s for s in found if s is not None]


def data_suspects(problem, reps, lines: Lines, labels=None) -> list[Suspect]:
    """The suspicions that need no fit: frequency units (FRF peaks), sensors (mode shapes).

    ``lines`` is the mean of the repeats ``reps`` by line.
    """
    found = []
    if problem.natural_frequencies is not None:
        Xm, Fm = mean_of(reps)
        # Response power per unit force power, line by line: the FRFs' peaks whatever the
        # forces were.
        omega, line = np.unique(reps[0].omega, return_inverse=True)
        # Relative to its peak (only the shape is used), so that no square overflows.
        force = column_norms(Fm)
        ratio = column_norms(Xm) / np.where(force > 0, force, np.inf)
        power_ratio = (ratio / max(float(ratio.max()), np.finfo(float).tiny)) ** 2
        spectrum = np.bincount(line, weights=power_ratio, minlength=omega.size)
        s = frequency_unit_suspicion(omega, spectrum, problem.natural_frequencies)
        if s is not None:
            found.append(s)
    if problem.modes is not None:
        found += sensor_suspicion(lines.X, lines.omega, *problem.modes, labels=labels)
    return found


def _linear_fit(prob, new_reps, floor: float, power: int):
    """The best of two linear fits under a reading: (FRF error, lines, model responses)."""
    Xm, Fm = mean_of(new_reps)
    mean = ResponseData(Xm, Fm, new_reps[0].omega, new_reps[0].load_case)
    lines = Lines.from_data(mean)
    model = OutputErrorModel(
        lines, prob.known_impedance,
        [Unknown(name, coef(lines.omega).astype(complex)) for name, coef, _ in
         prob.unknowns])
    best: tuple[float, Lines, np.ndarray | None] = (math.inf, lines, None)
    # Two linear estimators: neither alone fits every case well (the paper's is biased
    # by noise, the column-normalised one can miss a lightly damped peak).
    for weighting in ("none", "column-norm"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            A = prob.linear(new_reps, weighting, None, None)
        theta = model.parameters(prob.split(A))
        err = misfits(model, theta, lines, floor, power)[1]
        if err < best[0]:
            best = (err, lines, model.responses(theta))
    return best


def _changed(reps, X=None, w_factor=1.0):
    """The repeats with ``X(d)`` for each one's responses and the lines times ``w_factor``."""
    return [ResponseData(d.X if X is None else X(d), d.forces, d.omega * w_factor,
                         d.load_case) for d in reps]


def _readings(problem, reps, floor: float, power: int):
    """``(reading, misfit)`` of each other reading of the input (see ``READINGS``)."""

    def misfit(prob, new_reps):
        return _linear_fit(prob, new_reps, floor, power)[0]

    def rescaled(factor):
        # The file's values (in its kind, power p) are right; receptance came from them
        # divided by (i omega)^p with the wrong omega: scale it back. The kind of the
        # file is the measure, or receptance for data given as such.
        return min(misfit(problem, _changed(reps, lambda d, q=q: d.X / factor**q, factor))
                   for q in sorted({0, power}))

    yield "mobility", lambda: misfit(problem, _changed(reps, lambda d: d.X / (1j * d.omega)))
    yield "accelerance", lambda: misfit(problem, _changed(reps, lambda d: -d.X / d.omega**2))
    if problem.rescalable:
        yield "hz", lambda: rescaled(2 * math.pi)
        yield "2pi-too-high", lambda: rescaled(1 / (2 * math.pi))
    if problem.swapped is not None:
        yield "swap-mk", lambda: misfit(problem.swapped(), reps)


def _sensor_corrected(reps, suspects):
    """The repeats with the responses the sensor suspicions name exchanged or negated."""
    R = reps[0].R
    perm, sign = np.arange(R), np.ones(R)
    for s in suspects:  # in the order found, each after the ones before
        if s.reading == "swap-responses":
            i, j = s.coordinates
            perm[[i, j]] = perm[[j, i]]
            sign[[i, j]] = sign[[j, i]]
        else:
            (i,) = s.coordinates
            sign[i] = -sign[i]
    return _changed(reps, lambda d: d.X[perm] * sign[:, None])


def confirmed_suspects(problem, reps, suspects: list[Suspect], nominal: float,
                       noise_level: float, floor: float, power: int) -> list[Suspect]:
    """``suspects`` with the fits that confirm them, and the other readings that fit.

    Parameters
    ----------
    problem : Problem
    reps : list of ResponseData
        The data as given (at unit scale).
    suspects : list of Suspect
        From :func:`matrix_suspects` and :func:`data_suspects`.
    nominal : float
        FRF misfit of the best linear estimate of the given reading.
    noise_level : float
        Relative noise of the data (the white part of the residual).
    floor : float
        Noise floor (fraction of each FRF's peak).
    power : int
        The measure: 0 receptance, 1 mobility, 2 accelerance.

    Returns
    -------
    list of Suspect
        The frequency-unit and sensor suspicions with their misfits, decisive when
        the corrected reading fits far better; then the best other reading that
        fits far better (``check="reading"``, decisive), if any.
    """
    passing = alternative_readings(nominal, _readings(problem, reps, floor, power),
                                   noise_level)
    by_reading = {s.reading: s for s in passing}
    out = []
    for s in suspects:
        if s.check == "frequency-unit" and s.reading in by_reading:
            fit = by_reading[s.reading]
            s = dataclasses.replace(s, misfit_given=fit.misfit_given,
                                    misfit_corrected=fit.misfit_corrected, decisive=True)
        out.append(s)
    sensors = [s for s in out if s.check == "sensors"]
    if sensors:
        out = [s for s in out if s.check != "sensors"] + _confirm_sensors(
            problem, reps, sensors, noise_level, floor, power)
    if passing:
        out.append(passing[0])
    return out


def _confirm_sensors(problem, reps, sensors, noise_level, floor, power):
    """The sensor suspicions, decisive when the corrected rows fit far better.

    A suspicion with alternatives (findings the mode shapes support as well) becomes
    the one whose correction fits best, each in turn given the ones chosen before it.
    """
    try:
        given, lines, Xh = _linear_fit(problem, reps, floor, power)
        chosen: list[Suspect] = []
        for s in sensors:
            options = [dataclasses.replace(o, alternatives=()) for o in (s, *s.alternatives)]
            fits = [_linear_fit(problem, _sensor_corrected(reps, [*chosen, o]), floor, power)
                    for o in options] if len(options) > 1 else [None]
            best = min(range(len(options)), key=lambda k: fits[k][0] if fits[k] else 0.0)
            chosen.append(options[best])
        sensors = chosen
        corrected, lines_c, Xh_c = _linear_fit(problem, _sensor_corrected(reps, sensors),
                                               floor, power)
    except (ValueError, ArithmeticError, np.linalg.LinAlgError):
        return sensors
    if Xh is None or Xh_c is None:
        return sensors
    rows = sorted({r for s in sensors for r in s.coordinates})
    e_given = row_errors(lines, Xh, power)
    e_corrected = row_errors(lines_c, Xh_c, power)
    # The rows are the same label slots in both: the given data's wrong responses there,
    # the corrected data's right ones.
    before = float(np.sqrt(np.mean(e_given[rows] ** 2)))
    after = float(np.sqrt(np.mean(e_corrected[rows] ** 2)))
    decisive = far_better(before, after, noise_level) and corrected <= given
    return [dataclasses.replace(s, misfit_given=before, misfit_corrected=after,
                                decisive=decisive) for s in sensors]
