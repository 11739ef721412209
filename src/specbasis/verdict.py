"""Whether an identified model is to be trusted: the misfit, its whiteness and the verdict.

After a fit, the residual ``e = x - x̂`` between the measured and the model's
responses says what is left: measurement noise, or something the model cannot
describe. Two things tell them apart (as system identification's residual tests
do):

- **level** — the misfit against the noise: ``a_fit``, the residual's relative rms
  (each value's error over its magnitude, the multiplicative noise model), against
  the noise level when it is known (``noise=``, variances, repeats);
- **structure** — noise is white from line to line, model error is smooth: the
  lag-1 correlation ``ρ`` of the normalised residual along the frequency lines of
  each FRF, and the white part's level ``a_white`` from the differences of
  neighbouring lines, which a smooth error hardly enters (unlike differences of the
  data themselves, which a lightly damped peak a few lines wide inflates).

:func:`verdict` turns them into ``"consistent"``, ``"model-error"`` or
``"non-unique"`` with the reasons in words.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .dynrank import WEAK_MARGIN
from .outputerror import Lines

__all__ = ["UNDETERMINED", "VERDICTS", "ResidualStatistics", "chi2_of_variances",
           "residual_statistics", "verdict"]

#: The verdicts of an identification.
VERDICTS = ("consistent", "model-error", "non-unique")

# A misfit below this is rounding: the data are the model's own.
_EXACT = 1e-8
# Smooth power above this fraction of the residual's (lag-1 correlation): model error.
_SMOOTH = 0.5
# Misfit above this multiple of the known noise level: model error.
_LEVEL = 1.5
#: Relative standard deviation of the identified matrix above which a rank below R means
#: non-unique (:mod:`specbasis.nonunique` judges by it too).
UNDETERMINED = 0.1
_UNDETERMINED = UNDETERMINED
# ... and above which it does whatever the rank.
_UNKNOWN = 0.5


@dataclass(frozen=True)
class ResidualStatistics:
    """What the residual of a fit says (see the module notes).

    Attributes
    ----------
    frf_error : float
        ``‖x̂ - x‖ / ‖x‖`` over the band in the measure's quantity (receptance,
        mobility or accelerance: each line weighted by ``|ω|^power``).
    noise_fit : float
        Relative rms of the residual, ``sqrt(mean |e|² / (|x̂|² + floor²))`` over the
        values above the noise floor.
    noise_white : float
        The same from the differences of neighbouring lines: the white part.
    whiteness : float
        Lag-1 correlation ``ρ`` of the normalised residual along the lines (0:
        white; 1: smooth).
    n_pairs : int
        Neighbouring-line pairs behind ``noise_white`` and ``whiteness``.
    """

    frf_error: float
    noise_fit: float
    noise_white: float
    whiteness: float
    n_pairs: int


def residual_statistics(lines: Lines, Xh: np.ndarray, power: int = 0,
                        floor: float = 1e-5, dof_used: float = 0.0) -> ResidualStatistics:
    """Misfit, noise level and whiteness of the residual ``lines.X - Xh``.

    Parameters
    ----------
    lines : Lines
    Xh : numpy.ndarray, complex, shape (L, R, n)
        The model's responses.
    power : int
        The measure: 0 receptance, 1 mobility, 2 accelerance.
    floor : float
        The noise floor of the normalisation, as a fraction of each FRF's peak.
    dof_used : float
        Real parameters fitted (the misfit's degrees of freedom are reduced by half
        of them per complex value).
    """
    present = np.broadcast_to(lines.present[:, None, :], Xh.shape)
    E = np.where(present, lines.X - Xh, 0.0)
    scale = np.abs(lines.omega)[:, None, None] ** (2 * power)
    num = float(np.sum(scale * (E.real**2 + E.imag**2)))
    den = float(np.sum(scale * np.abs(np.where(present, lines.X, 0.0)) ** 2))
    frf_error = math.sqrt(num / den) if den > 0 else (0.0 if num == 0 else math.inf)
    # The noise level is that of the values the multiplicative model holds for: those
    # above the noise floor (below it the error is the floor's, not a fraction of them).
    level = floor * lines.peaks()
    above = present & (np.abs(Xh) > level)
    if not above.any():
        above = present
    norm = np.abs(Xh) ** 2 + level**2
    norm = np.where(above & (norm > 0), norm, np.inf)
    Z = E / np.sqrt(norm)
    n_above = int(above.sum())
    n_obs = max(n_above - dof_used / 2 * n_above / max(present.sum(), 1), 1.0)
    noise_fit = math.sqrt(float(np.sum(np.abs(Z) ** 2)) / n_obs)
    present = above
    both = present[1:] & present[:-1]
    dZ = np.where(both, Z[1:] - Z[:-1], 0.0)
    pair_power = np.where(both, np.abs(Z[1:]) ** 2 + np.abs(Z[:-1]) ** 2, 0.0)
    n_pairs = int(both.sum())
    diff = float(np.sum(np.abs(dZ) ** 2))
    total = float(np.sum(pair_power))
    noise_white = math.sqrt(diff / (2 * n_pairs)) if n_pairs else math.nan
    whiteness = 1.0 - diff / total if total > 0 else 0.0
    return ResidualStatistics(frf_error, noise_fit, noise_white, whiteness, n_pairs)


def chi2_of_variances(lines, Xh: np.ndarray, variance, n_params: int) -> float | None:
    """``Σ |x - x̂|² / σ²`` per degree of freedom under known variances (None: too few).

    With variances known value by value (coherence, repeats) this is the test of a
    fit: 1 when the model explains the data to their noise, whatever its spread
    (additive noise makes the relative noise vary by decades across a band).

    Parameters
    ----------
    lines : Lines
        The data (``X`` (L, R, n) and which load cases each line has).
    Xh : numpy.ndarray, shape (L, R, n)
        The model's responses.
    variance : array_like, shape (L, R, n)
        The variance of each value.
    n_params : int
        Real parameters fitted (complex values count twice, so half of them per value).
    """
    present = np.broadcast_to(lines.present[:, None, :], Xh.shape)
    var = np.asarray(variance, dtype=float)
    ok = present & (var > 0) & np.isfinite(var)
    n = int(ok.sum())
    if n <= n_params:
        return None
    r2 = np.abs(lines.X - Xh) ** 2
    return float(np.sum(r2[ok] / var[ok]) / (n - n_params / 2))


def verdict(stats: ResidualStatistics, *, rank: int, R: int,
            known_noise: float | None = None, data_noise: float | None = None,
            determined: float | None = None, chi2: float | None = None,
            weakest: float | None = None):
    """``(verdict, reasons, noise_level)`` of an identification.

    Parameters
    ----------
    stats : ResidualStatistics
        Of the fit.
    rank, R : int
        Dynamical rank of the data (the spectral basis of the unweighted ``X``)
        and the model order.
    known_noise : float, optional
        The relative noise level of the data the model was fitted to, when known
        (given, from variances or repeats).
    data_noise : float, optional
        The line-difference estimate from the data (:func:`estimate_noise_level`),
        which errs high near sharp peaks: a misfit far above even it is model error.
    determined : float, optional
        The largest relative standard deviation of the identified matrices (Fisher
        information): how well the data determine them.
    chi2 : float, optional
        ``Σ |x - x̂|² / σ²`` per degree of freedom when the variances of the values
        are known (coherence, repeats): then the misfit is judged by it (1 at the
        noise), not by the relative residual against one noise level.
    weakest : float, optional
        The margin over its threshold of the ``R``-th term of the joint rank test
        (:attr:`SpectralBasis.joint`), when the rank is ``R``: below
        :data:`WEAK_MARGIN` with a matrix undetermined to more than 10 % the
        result is non-unique too.

    Returns
    -------
    verdict : {"consistent", "model-error", "non-unique"}
    reasons : tuple of str
    noise_level : float
        The noise level the verdict judged by: the known one, else the white part of
        the residual.

    Notes
    -----
    Model error is judged first: a misfit far above the noise means the known
    matrices do not describe the structure, unique or not. Against a known noise
    level the misfit must exceed it 1.5 times and be smooth, or exceed it 3
    times; against the residual's own white part, be smooth (lag-1 correlation
    above 0.5). Then uniqueness
    (Eq. 19): ``"non-unique"`` when the spectral basis finds fewer dynamical
    coordinates than ``R`` and the fit leaves the matrix undetermined to more
    than 10 % (relative standard deviation), or whatever the rank when it leaves
    it undetermined to more than 50 %. A rank below ``R`` with a well determined
    matrix (a weak mode under the unweighted basis's threshold, whose
    information the weighted fit still uses) is reported in the reasons.
    """
    noise = known_noise if known_noise is not None else stats.noise_white
    reasons = []
    if stats.frf_error <= _EXACT:
        reasons.append(f"the model reproduces the data to {stats.frf_error:.1g}")
        if rank < R:
            reasons.append(f"the spectral basis finds rank {rank} < R = {R}, at round-off level")
        return "consistent", tuple(reasons), noise
    ratio = stats.noise_fit / noise if noise and noise > 0 else math.inf
    smooth = stats.whiteness >= _SMOOTH
    if chi2 is not None:
        # Variances known value by value: the residual against them, whatever their spread.
        ratio = math.sqrt(max(chi2, 0.0))
        bad = ratio > _LEVEL and (smooth or ratio > 2 * _LEVEL)
        how = f"the noise the given variances predict (chi2 per degree of freedom {chi2:.3g})"
        data_noise = None  # a relative level is no measure of noise that varies by decades
    elif known_noise is not None:
        # A level alone may be a rough guess (noise= is often given for the rank check):
        # well above it, or above it and smooth.
        bad = ratio > _LEVEL and (smooth or ratio > 2 * _LEVEL)
        how = f"the known noise level {known_noise:.3g}"
    else:
        bad = smooth and ratio > math.sqrt(1 + _SMOOTH)
        how = f"the residual's white part {stats.noise_white:.3g}"
    by_data = None   # the rms over the data's typical-line noise, when that alone says so
    if data_noise is not None and data_noise > 0 and stats.noise_fit > 3 * data_noise:
        by_data = None if bad else stats.noise_fit / data_noise
        bad = True
    if bad:
        if by_data is not None:   # the evidence is the data's own estimate, not the above
            ratio, how = by_data, (f"the data's own noise estimate from their typical line "
                                   f"{data_noise:.3g}")
        reasons.append(
            f"the FRF misfit is {stats.frf_error:.3g} and the residual's relative rms "
            f"{stats.noise_fit:.3g} is {ratio:.3g} x {how}"
            + (f"; it is smooth across the lines (lag-1 correlation {stats.whiteness:.2f}), "
               "as model error is, where noise is white" if smooth else "")
            + ": the known matrices do not describe the structure over this band"
        )
        if by_data is not None and not smooth:
            # The rms against the data's typical-line estimate alone: noise that is no fixed
            # fraction of the FRF (additive, at its minima) gives the same figures.
            reasons.append(
                f"but the residual is white (lag-1 correlation {stats.whiteness:.2f}), and "
                "noise that is not a fixed fraction of the FRF (additive noise near its "
                "minima, which a relative rms weighs heavily) gives the same figures; give the "
                "FRFs' variances (coherence, repeats) to tell them apart")
        return "model-error", tuple(reasons), noise
    loose = determined is None or determined > _UNDETERMINED
    weak = (rank >= R and weakest is not None and weakest < WEAK_MARGIN
            and determined is not None and loose)
    if weak:
        reasons.append(
            f"the data hold R = {R} terms above the noise, but the weakest stands only "
            f"{weakest:.2g} x over the noise edge and the fit determines the matrix only to "
            f"{determined:.2g} (relative standard deviation): another data set would give "
            "another matrix that fits as well (Eq. 19: a band where the modes respond "
            "more, or fewer coordinates)")
        return "non-unique", tuple(reasons), noise
    if (rank < R and loose) or (determined is not None and determined > _UNKNOWN):
        reasons.append(
            f"the data support {rank} degrees of freedom over the band but the model has "
            f"R = {R} (Eq. 19)"
            + ("" if determined is None else
               f"; the fit determines the matrix only to {determined:.2g} (relative standard "
               "deviation)")
            + ": another data set would give another matrix that fits as well"
        )
        return "non-unique", tuple(reasons), noise
    if rank < R:
        reasons.append(
            f"the spectral basis of the unweighted X finds rank {rank} < R = {R} (a weak "
            "mode under its noise threshold), but the weighted fit determines the matrix to "
            f"{determined:.2g} (relative standard deviation): unique for these data"
        )
    reasons.append(
        f"the residual (relative rms {stats.noise_fit:.3g}, lag-1 correlation "
        f"{stats.whiteness:.2f}) is at the level of {how}: the model explains the data to "
        "their noise"
    )
    return "consistent", tuple(reasons), noise
