"""Input mistakes seen when a model is compared with measured FRFs (:func:`validate`).

The model is complete, so each other reading of the measured data is checked by
comparing again: the FRFs read as another kind (receptance, mobility,
accelerance), the frequencies scaled by 2π (one more FRF sweep of the model, only
when the misfit as given is large), two responses exchanged or one negated (named
by :func:`specbasis.sensorcheck.sensor_suspicion` from the model's mode shapes at
the responses' coordinates). A reading is decisive when its misfit is below a
fifth of the given one (:func:`specbasis.suspects.far_better`; the noise of the
data is unknown here, so the ratio alone decides).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .data import FRFData
from .eigen import MAX_DENSE_EIG
from .errors import SpecbasisError
from .sensorcheck import sensor_suspicion
from .suspects import READINGS, Suspect, far_better
from .system import System
from .validate import Validation, validate

__all__ = ["RESCALE_ABOVE", "validation_suspects"]

#: The frequency axis is checked for a factor 2π only when the misfit as given is above
#: this (it costs one more sweep of the model): a model off by 2π reproduces nothing.
RESCALE_ABOVE = 0.3

_POWER = {"receptance": 0, "mobility": 1, "accelerance": 2}


def _error(measured: np.ndarray, model: np.ndarray) -> float:
    den = float(np.linalg.norm(measured))
    return float(np.linalg.norm(model - measured)) / den if den > 0 else math.inf


def validation_suspects(model: System, frf: FRFData, v: Validation, *, coordinates=None,
                        reference_coordinates=None) -> list[Suspect]:
    """The readings of the measured FRFs under which ``model`` fits them far better.

    Parameters
    ----------
    model : System
        The model compared.
    frf : FRFData
        The measured FRFs, as given to :func:`~specbasis.validate`.
    v : Validation
        Its result.
    coordinates, reference_coordinates : optional
        As given to :func:`~specbasis.validate` (for the sweep at rescaled lines).

    Returns
    -------
    list of Suspect
        Per reading found: ``check`` ``"reading"`` (``reading`` ``"kind-..."``,
        ``"hz"``, ``"2pi-too-high"``) or ``"sensors"`` (``"swap-responses"``,
        ``"flip-response"``, ``coordinates`` the rows of ``v.responses``), with the
        misfits given and corrected (over every FRF, or over the responses
        concerned for sensors) and ``decisive`` set.
    """
    given = float(v.overall_error)
    found = []
    w = v.omega
    for kind, power in _POWER.items():
        if kind == v.kind:
            continue
        shift = _POWER[v.kind] - power
        corrected = v.measured * (1j * w[None, :]) ** shift
        err = _error(corrected, v.model)
        if far_better(given, err, None):
            found.append(_reading(f"kind-{kind}", given, err, f"read the FRFs as {kind}"))
    if given > RESCALE_ABOVE:
        for reading, factor in (("hz", 2 * math.pi), ("2pi-too-high", 1 / (2 * math.pi))):
            scaled = FRFData(frf.H, frf.omega * factor, frf.kind, frf.responses,
                             frf.references)
            try:
                err = validate(model, scaled, coordinates,
                               reference_coordinates=reference_coordinates).overall_error
            except (SpecbasisError, np.linalg.LinAlgError):
                continue
            if far_better(given, err, None):
                word = "multiply" if factor > 1 else "divide"
                found.append(_reading(reading, given, err, f"{word} the frequencies by 2π"))
    return sorted(found, key=lambda s: s.misfit_corrected) + _sensors(model, v)


def _reading(reading, given, err, correction) -> Suspect:
    return Suspect("reading", f"data: the FRF misfit of the model is {given:.3g} as given "
                   f"but {err:.3g} if {READINGS[reading]}; check the input", correction,
                   reading, misfit_given=given, misfit_corrected=err, decisive=True)


def _sensors(model: System, v: Validation) -> list[Suspect]:
    """Swapped or negated responses, confirmed by the per-response misfits."""
    n_out, n_in = len(v.responses), len(v.references)
    if n_out < 3:
        return []
    try:
        if model.is_sparse and model.n > MAX_DENSE_EIG:
            # The lowest modes up to the band's top, and a few above it.
            n = min(model.n - 1, 4 * n_out, 60)
        else:
            n = None
        wn, shapes = model.modes(n=n)
    except (SpecbasisError, np.linalg.LinAlgError):
        return []
    L = v.omega.size
    X = v.measured.reshape(n_out, n_in, L).transpose(2, 0, 1)
    found = sensor_suspicion(X, v.omega, wn, shapes[list(v.coordinates)],
                             labels=v.responses)
    if not found:
        return []
    measured = v.measured.reshape(n_out, n_in * L)
    model_h = v.model.reshape(n_out, n_in * L)

    def corrected_by(suspects):
        perm, sign = np.arange(n_out), np.ones(n_out)
        for s in suspects:
            if s.reading == "swap-responses":
                i, j = s.coordinates
                perm[[i, j]] = perm[[j, i]]
                sign[[i, j]] = sign[[j, i]]
            else:
                sign[s.coordinates[0]] *= -1
        return measured[perm] * sign[:, None]

    # Of findings the mode shapes support equally (a symmetric structure's mirror pair),
    # the one whose correction fits the model best, each given those chosen before it.
    chosen: list[Suspect] = []
    for s in found:
        options = [dataclasses.replace(o, alternatives=()) for o in (s, *s.alternatives)]
        chosen.append(min(options, key=lambda o: _error(corrected_by([*chosen, o]), model_h)))
    found = chosen
    corrected = corrected_by(found)
    rows = sorted({r for s in found for r in s.coordinates})
    before = _error(measured[rows], model_h[rows])
    after = _error(corrected[rows], model_h[rows])
    decisive = far_better(before, after, None) and \
        _error(corrected, model_h) <= float(v.overall_error)
    return [dataclasses.replace(s, misfit_given=before, misfit_corrected=after,
                                decisive=decisive) for s in found]
