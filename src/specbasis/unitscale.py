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
import warnings

import numpy as np

from ._linalg import times_pow2, unit_exponent
from .data import ResponseData
from .errors import SpecbasisError, SpikeWarning
from .estimators import uniqueness_check
from .identification import identify_with_evidence
from .progress import check, shown

__all__ = ["MAX_LINEAR_OMEGA_EXPONENT", "MAX_OMEGA_EXPONENT", "SAFE_EXPONENT", "UNITS_GAP",
           "check_omega_range", "identify_in_unit_scale", "in_user_units", "unit_scaled"]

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
    with warnings.catch_warnings():
        # The data's spikes were named when they were built; the copies would say it again.
        warnings.simplefilter("ignore", SpikeWarning)
        reps = [ResponseData(times_pow2(d.X, -e), d.forces, d.omega, d.load_case)
                for d in reps]
    if variance is not None:
        variance = times_pow2(np.asarray(variance, dtype=float), -2 * e)
    return e, reps, variance, [None if A is None else times_pow2(A, e) for A in matrices]


#: Decades by which ``|A| |X| / |F|`` may stray from 1 before the units cannot agree:
#: resonance gains (1/ζ), antiresonances and ω² over a wide band stay far inside 10**±60.
UNITS_GAP = 60


def _check_units(x_exponent: int, reps, matrices) -> None:
    """Refuse known matrices and responses whose product cannot be of the forces' size.

    Each known matrix multiplies the responses with a power 0 to 2 of the frequency
    (``K``, ``ω C``, ``ω² M``): the products span from the lowest to the highest of these
    factors; refused when that span lies :data:`UNITS_GAP` decades from the forces.
    """
    known = [A for A in matrices if A is not None and np.any(A)]
    w = np.abs(np.concatenate([d.omega for d in reps]))
    w = w[w > 0]
    if not known or not w.size:
        return
    a = max(unit_exponent(A) for A in known)
    f = max(unit_exponent(d.forces) for d in reps)
    lo = x_exponent + a + 2 * min(0, int(np.frexp(w.min())[1])) - f
    hi = x_exponent + a + 2 * max(0, int(np.frexp(w.max())[1])) - f
    gap = UNITS_GAP / math.log10(2.0)
    if hi < -gap or lo > gap:
        off = (hi if hi < -gap else lo) * math.log10(2.0)
        raise SpecbasisError(
            f"data, known matrices: the responses (|X| ~ 2**{x_exponent}) times the known "
            f"matrices (~ 2**{a}) and the frequencies' powers are 1e{off:+.0f} times the "
            f"forces (~ 2**{f}), so no matrix can satisfy the equation of motion: are the "
            "FRFs, the frequencies and the matrices in the same units?")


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
    matrix = result if isinstance(result, np.ndarray) else result.matrix
    with np.errstate(over="ignore"):
        back = times_pow2(matrix, -e)
    if not np.isfinite(back).all():
        # Found at unit scale, the matrix of data 2**e in size is 2**-e times it.
        raise SpecbasisError(
            f"data: the identified matrix is beyond the float range (its largest entry is "
            f"about 2**{unit_exponent(matrix) - e} in the data's units, the responses about "
            f"2**{e}); give the FRFs and the known matrices in units of one model")
    if isinstance(result, np.ndarray):
        return back
    # The covariance holds squares of the units: beyond 1e±154 it leaves the float range
    # (inf or 0, while the standard deviations are exact).
    with np.errstate(over="ignore", under="ignore"):
        covariance = times_pow2(result.covariance, -2 * e)
    return dataclasses.replace(
        result, matrix=back, std=times_pow2(result.std, -e), covariance=covariance,
        basis=recheck())


#: Frequency lines beyond 2**±200 rad/s (about 1e±60) are refused for the refinement: it
#: forms omega⁴ (the mass term's normal equations), which overflows above about 1e77 rad/s.
MAX_OMEGA_EXPONENT = 200

#: The linear estimators form omega² and its inverse: lines within 2**±510 rad/s.
MAX_LINEAR_OMEGA_EXPONENT = 510


def check_omega_range(reps, refine: bool = True) -> None:
    """Refuse frequency lines (rad/s) whose powers the identification cannot form.

    Raises
    ------
    SpecbasisError
        A non-zero line beyond 2**±200 rad/s (about 1e±60) with the refinement, or
        beyond 2**±510 (about 1e±153) for the linear estimate alone; the message names
        the lines' range.
    """
    w = np.abs(np.concatenate([d.omega for d in reps]))
    w = w[w > 0]
    if not w.size:
        return
    lo, hi = float(w.min()), float(w.max())
    limit = MAX_OMEGA_EXPONENT if refine else MAX_LINEAR_OMEGA_EXPONENT
    if max(abs(np.frexp(lo)[1]), abs(np.frexp(hi)[1])) > limit:
        forms = "omega⁴ (the refinement)" if refine else "omega² and its inverse"
        raise SpecbasisError(
            f"omega: the lines span {lo:.3g}-{hi:.3g} rad/s; identification forms {forms}, "
            f"so it takes lines within {2.0**-limit:.1e}-{2.0**limit:.1e} rad/s: give omega "
            "(and the matrices) in other units")


def identify_in_unit_scale(build, matrices, reps, *, variance, noise, progress=None,
                           **options):
    """:func:`~specbasis.identification.identify_with_evidence` of ``build(*matrices)``
    on ``reps``, computed at unit scale and answered in the data's units.

    ``build`` makes the :class:`~specbasis.identification.Problem` of the known
    matrices given to it (scaled with the data); ``options`` are passed on. Lines
    beyond what the fit can form are refused (:func:`check_omega_range`).
    ``progress`` is the identify function's (:func:`specbasis.progress.shown`).
    """
    check_omega_range(reps, refine=bool(options.get("refine", True)))
    e, scaled, variance, known = unit_scaled(reps, variance, matrices)
    with shown(check(progress)):
        result = identify_with_evidence(build(*known), scaled, variance=variance,
                                        noise=noise, **options)
    return in_user_units(result, e, lambda: uniqueness_check(reps, noise, warn=False))
