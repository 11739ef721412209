"""Identification on data in any units: computed at unit scale, answered in the user's.

The refinement squares the responses (weights ``1 / |x̂|²``, normal matrices), which
overflow for data near 1e154 and underflow near 1e-154. Data far from unit size are
scaled by a power of two (exact) and the known matrices by its inverse, so that the
equation of motion ``Z X = F`` holds unchanged; the identified matrix, its standard
deviations and covariance are scaled back. Data within :data:`SAFE_EXPONENT` binary
orders of unit size run as they are, bit for bit.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ._linalg import times_pow2, unit_exponent
from .data import ResponseData
from .errors import SpecbasisError
from .estimators import uniqueness_check
from .identification import identify_with_evidence

__all__ = ["SAFE_EXPONENT", "UNITS_GAP", "identify_in_unit_scale", "in_user_units", "unit_scaled"]

#: Data whose largest magnitude lies within 2**±100 (about 1e±30) are not rescaled: every
#: square and product of squares the fit forms stays far inside the float range.
SAFE_EXPONENT = 100


def unit_scaled(reps, variance, matrices):
    """``(e, reps, variance, matrices)`` with ``X · 2**-e``, ``variance · 2**-2e``, ``A · 2**e``.

    Parameters
    ----------
    reps : list of ResponseData
        The repeats (validated).
    variance : numpy.ndarray or None
        Measured variances of ``X`` (any broadcastable shape).
    matrices : sequence of numpy.ndarray or None
        The known matrices (``None`` entries are passed through).

    Returns
    -------
    e : int
        The binary exponent taken out (0: data left as they are).
    reps, variance, matrices
        Scaled (the same objects when ``e`` is 0).
    """
    e = max(unit_exponent(d.X) for d in reps)  # the largest data set the scale
    _check_units(e, reps, matrices)
    if abs(e) <= SAFE_EXPONENT:
        return 0, reps, variance, list(matrices)
    reps = [ResponseData(times_pow2(d.X, -e), d.forces, d.omega, d.load_case) for d in reps]
    if variance is not None:
        variance = times_pow2(np.asarray(variance, dtype=float), -2 * e)
    return e, reps, variance, [None if A is None else times_pow2(A, e) for A in matrices]


#: Decades by which ``|A| |X| / |F|`` may stray from 1 before the units cannot agree:
#: resonance gains (1/ζ), antiresonances and ω² over a wide band stay far inside 10**±60.
UNITS_GAP = 60


def _check_units(x_exponent: int, reps, matrices) -> None:
    """Refuse known matrices and responses whose product cannot be of the forces' size."""
    known = [A for A in matrices if A is not None and np.any(A)]
    if not known:
        return
    a = max(unit_exponent(A) for A in known)
    f = max(unit_exponent(d.forces) for d in reps)
    gap = (x_exponent + a - f) * math.log10(2.0)
    if abs(gap) > UNITS_GAP:
        raise SpecbasisError(
            f"data, known matrices: the responses (|X| ~ 2**{x_exponent}) times the known "
            f"matrices (~ 2**{a}) are 1e{gap:+.0f} times the forces (~ 2**{f}), so no "
            "matrix can satisfy the equation of motion: are the FRFs and the matrices in "
            "the same units?")


def in_user_units(result, e: int, recheck):
    """``result`` of an identification at unit scale, scaled back by ``2**-e``.

    Parameters
    ----------
    result : numpy.ndarray, Identification, or a tuple ``(either, basis)``
        What the identification returned on the scaled data.
    e : int
        From :func:`unit_scaled`.
    recheck : callable
        ``() -> SpectralBasis``: the uniqueness check of the unscaled data (its ``A``
        is in the data's units).

    Returns
    -------
    The same kind of object, in the units of the data given.
    """
    if e == 0:
        return result
    if isinstance(result, tuple):
        return in_user_units(result[0], e, recheck), recheck()
    if isinstance(result, np.ndarray):
        return times_pow2(result, -e)
    # The covariance holds squares of the units: beyond 1e±154 it leaves the float range
    # (inf or 0, while the standard deviations are exact).
    with np.errstate(over="ignore", under="ignore"):
        covariance = times_pow2(result.covariance, -2 * e)
    return dataclasses.replace(
        result, matrix=times_pow2(result.matrix, -e), std=times_pow2(result.std, -e),
        covariance=covariance, basis=recheck())


def identify_in_unit_scale(build, matrices, reps, *, variance, noise, **options):
    """:func:`~specbasis.identification.identify_with_evidence` of ``build(*matrices)``
    on ``reps``, computed at unit scale and answered in the data's units.

    ``build`` makes the :class:`~specbasis.identification.Problem` of the known
    matrices given to it (scaled with the data); ``options`` are passed on.
    """
    e, scaled, variance, known = unit_scaled(reps, variance, matrices)
    result = identify_with_evidence(build(*known), scaled, variance=variance, noise=noise,
                                    **options)
    return in_user_units(result, e, lambda: uniqueness_check(reps, noise, warn=False))
