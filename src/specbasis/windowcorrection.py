"""The exponential window undone in the model: the identification at ``s = σ + iω``.

FRFs estimated under an exponential window ``exp(-σt)`` on force and response are the
system's transfer function at ``s = σ + iω`` (:mod:`specbasis.windows`):

.. math:: H_w(ω) = (M s² + C s + K)^{-1},\\quad s = σ + iω,

the FRF of the viscous system ``C' = C + 2σM``, ``K' = K + σC + σ²M``. Every
identification writes its dynamic stiffness as ``Z(ω) = Z_0(ω) + Σ_k c_k(ω) A_k`` with
functions of ``iω`` (``K - ω²M``, ``iω``, ``-ω²`` ...), so the windowed data are fitted
exactly by evaluating them at the complex frequency ``ω - iσ`` (``i(ω - iσ) = s``):
:func:`shifted_problem`. The unknowns come out as the structure's own (``C``, not
``C'``), whichever matrices are known, and the refinement's noise model is unchanged (the
data are not touched). The linear starts see the same equation through a change of
data (:func:`unshifted_data`), exact without noise.

Hysteretic damping, ``Z(ω) = K - ω²M + iD``, has no causal impulse response, so
"the window times the impulse response" has no exact meaning for it. The correction
takes the model's own continuation off the axis, ``Z(s) = M s² + K + iD`` (for ω > 0),
which the windowed FRF then satisfies exactly; written on the axis it is
``K' = K + σ²M`` and ``D'(ω) = D + 2σωM``, a loss growing with frequency that no constant
``D`` absorbs: uncorrected, ``D`` is off by about ``2σω̄M`` (``ω̄`` a mean frequency of
the band). For a real, causal structure that is hysteretic only within the band, the
continuation is itself the approximation, of relative order ``η σ / ω`` (``η`` the loss
factor) and below the data's noise for light damping.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np

from .basis import spectral_basis
from .budget import check_memory
from .data import FRFData, ResponseData
from .errors import SpecbasisError
from .estimators import mean_of, resolve_weighting
from .windows import Window

__all__ = ["correction", "data_window", "seen_through", "shifted_problem", "unshifted_data"]

# Columns of the known part formed at once: (b, R, R) complex blocks of at most 32 MiB.
_BLOCK_BYTES = 1 << 25


def data_window(data) -> Window | None:
    """The window of ``data`` (FRFData, or a sequence of repeats): None for ResponseData
    or FRFs whose window is not known.

    Raises
    ------
    SpecbasisError
        Repeats estimated under different windows (their FRFs are of different
        systems: see :mod:`specbasis.windows`).
    """
    items = [data] if isinstance(data, FRFData) else (
        list(data) if isinstance(data, list | tuple) else [])
    found = [d.window for d in items if isinstance(d, FRFData)]
    if len(set(found)) > 1:
        said = ", ".join("not known" if w is None else w.describe() for w in found)
        raise SpecbasisError(
            f"data: the repeats were estimated under different windows ({said}); an "
            "exponential window's decay is part of the FRF: estimate every repeat alike")
    return found[0] if found else None


def correction(window: Window | None, enabled) -> tuple[float, str | None]:
    """``(σ to undo, the sentence for the result)`` of ``window`` with ``window_correction``.

    ``σ`` is 0 when nothing is to be undone; the sentence is None when the data carry no
    window that shifts poles.
    """
    if not isinstance(enabled, bool | np.bool_):
        raise SpecbasisError(f"window_correction: expected True or False, got {enabled!r}")
    if window is None or not window.shifts_poles:
        return 0.0, None
    if enabled:
        return window.decay, (
            f"the data's {window.describe()} is undone: the model is fitted at "
            f"s = {window.decay:.6g} + i omega (C' = C + 2 sigma M, K' = K + sigma C + "
            "sigma^2 M)")
    return 0.0, (
        f"the data's {window.describe()} is not undone (window_correction=False): the "
        f"identified matrices are those of the windowed FRFs (a viscous C carries the "
        f"window's 2 sigma M = {2 * window.decay:.6g} M, a hysteretic D about "
        "2 sigma omega M)")


def shifted_problem(problem, sigma: float):
    """``problem`` (an :class:`~specbasis.identification.Problem`) for FRFs windowed by
    ``exp(-σt)``: its frequency functions at ``ω - iσ``, its linear estimators on
    :func:`unshifted_data`.

    The Laplace factors of the unknowns (the damped modes of the result) and the checks
    of the known matrices are the structure's, unchanged.
    """
    if sigma == 0:
        return problem

    def at(f):
        return lambda w: f(np.asarray(w, dtype=float) - 1j * sigma)

    def linear(reps, weighting, noise, check):
        moved = tuple(unshifted_data(problem, d, sigma) for d in reps)
        if resolve_weighting(weighting, len(moved)) == "none":
            # The paper's estimator takes the basis of the check: that of the data moved.
            Xm, _ = mean_of(moved)
            check = spectral_basis(Xm, noise=0, check_finite=False, method="sequential")
        return problem.linear(moved, weighting, noise, check)

    swapped, modal = problem.swapped, problem.modal
    return dataclasses.replace(
        problem, known_impedance=at(problem.known_impedance),
        unknowns=tuple((name, at(c), cs) for name, c, cs in problem.unknowns),
        linear=linear,
        # The modes read from windowed data carry the window's decay: taken out.
        modal=None if modal is None else (lambda lines, start: modal(lines, start, sigma)),
        swapped=None if swapped is None else (lambda: shifted_problem(swapped(), sigma)))


def unshifted_data(problem, data: ResponseData, sigma: float) -> ResponseData:
    """Data on which ``problem``'s equation at real ``ω`` is the windowed data's at ``s``.

    With ``c(ω)`` the unknowns' frequency factor (one ratio ``r = c(ω - iσ) / c(ω)`` for
    all of them: ``s / iω`` for ``C``, ``s² / (iω)²`` for ``M``, 1 for ``K`` and ``D``),
    ``X̃ = X r`` and ``F̃ = F - Z_0(ω - iσ) X + Z_0(ω) X̃`` column by column, so that
    ``(Z_0(ω) + c(ω) A) X̃ = F̃``  ⇔  ``(Z_0(s) + c(s) A) X = F``: exact, the noise of
    ``X`` carried into ``F̃`` (a start for the refinement, which fits the data as they are).
    """
    X, F, w = data.X, data.forces, data.omega
    R, N = X.shape
    check_memory(2 * X.nbytes, f"data: the window correction's copies of X and F ({R} x {N})")
    c = problem.unknowns[0][1]
    with np.errstate(divide="ignore", invalid="ignore"):
        cw, cs = c(w + 0j), c(w - 1j * sigma)
        r = np.where(cw != 0, cs / np.where(cw != 0, cw, 1), 1.0)
    Xt = X * r
    Ft = np.array(F, dtype=complex)
    b = max(1, _BLOCK_BYTES // (16 * R * R))
    for a in range(0, N, b):
        cols = slice(a, min(a + b, N))
        Zs = problem.known_impedance(w[cols] - 1j * sigma)
        Zw = problem.known_impedance(w[cols] + 0j)
        Ft[:, cols] -= (np.einsum("brc,cb->rb", Zs, X[:, cols])
                        - np.einsum("brc,cb->rb", Zw, Xt[:, cols]))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the data's spikes were named when they were built
        return ResponseData(Xt, Ft, w, data.load_case)


def seen_through(model, sigma: float):
    """The :class:`~specbasis.System` whose FRF on the axis is ``model``'s at ``s = σ + iω``.

    ``M s² + C s + K + iD`` at ``s = σ + iω`` is ``K' + iD + iω C' - ω² M`` with
    ``C' = C + 2σM`` and ``K' = K + σC + σ²M``: exact for viscous and (the model's own
    continuation of) hysteretic damping alike, dense or sparse, so that a model is
    compared with FRFs windowed by ``exp(-σt)`` as they were measured
    (:func:`specbasis.validate`). ``model`` itself for ``σ = 0``.
    """
    if sigma == 0:
        return model
    M, C = model.M, model.C
    K = model.K + sigma * sigma * M + (0 if C is None else sigma * C)
    C = 2 * sigma * M + (0 if C is None else C)
    return type(model)(M, K, C=C, D=model.D, retained=model.retained)
