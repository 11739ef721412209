"""Common input mistakes, caught before they give a wrong answer.

Each check compares the data with what the given matrices imply and, when the
data fit another reading of the input far better, says which
(:class:`~specbasis.SuspectInputWarning`):

- :func:`check_known_matrix` — a given mass that is not positive definite (an
  error when it is negative definite: a sign slip leaves nothing to identify), a
  given stiffness that is indefinite;
- :func:`frequency_unit_suspicion` — the natural frequencies of the given ``M`` and
  ``K`` sit 2π away from the peaks of the FRFs: frequencies in Hz passed as rad/s
  (or the other way);
- :func:`alternative_readings` — the data read as mobility or accelerance, the
  frequencies scaled by 2π, ``M`` and ``K`` swapped: each reading is fitted with a
  quick linear estimate, and one whose misfit is much lower than the given
  reading's is named.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from .errors import MatrixPropertyError, SuspectInputWarning

__all__ = [
    "alternative_readings",
    "check_known_matrix",
    "frequency_unit_suspicion",
    "warn_suspect",
]

# An alternative reading is named when its misfit is below this fraction of the given
# reading's and at the noise (at least _ALTERNATIVE_MAX is allowed for it).
_ALTERNATIVE_RATIO = 0.2
_ALTERNATIVE_MAX = 0.02
# Relative distance within which a natural frequency "sits at" a peak.
_PEAK_MATCH = 0.05


def warn_suspect(message: str, stacklevel: int = 4) -> str:
    """Issue :class:`SuspectInputWarning` with ``message``; return the message."""
    warnings.warn(message, SuspectInputWarning, stacklevel=stacklevel)
    return message


def check_known_matrix(name: str, A: np.ndarray, definite: bool) -> str | None:
    """Refuse a negative definite known matrix; describe an indefinite one.

    Parameters
    ----------
    name : str
        ``"M"`` or ``"K"`` (for the messages).
    A : numpy.ndarray, shape (R, R)
        Real symmetric (validated).
    definite : bool
        Positive definite expected (mass) rather than semi-definite (stiffness).

    Returns
    -------
    str or None
        The message of a suspicion to warn about, or None.

    Raises
    ------
    MatrixPropertyError
        A mass (``definite``) that is negative definite: every eigenvalue below
        zero, nothing physical to identify the rest against.
    """
    lam = np.linalg.eigvalsh(A)
    scale = max(float(np.abs(lam).max()), np.finfo(float).tiny)
    if lam.max() < 0 and definite:
        raise MatrixPropertyError(
            f"{name}: is negative definite (eigenvalues {lam.min():.3g} .. {lam.max():.3g}); "
            "a physical mass matrix is positive definite — is its sign flipped?"
        )
    low = lam.min() <= 1e-12 * scale if definite else lam.min() < -1e-8 * scale
    if low:
        what = "positive definite" if definite else "positive semi-definite"
        sign = " — is its sign flipped?" if lam.max() < 0 else ""
        return (f"{name}: is not {what} (eigenvalues {lam.min():.3g} .. {lam.max():.3g}); "
                f"the identification goes on with it, but a physical matrix is{sign}")
    return None


def _peaks(omega: np.ndarray, spectrum: np.ndarray) -> np.ndarray:
    """Frequencies of the prominent peaks of a power spectrum.

    A line is a peak when it is a local maximum and rises a factor 2 above the lowest
    line on each side within ``k = max(3, L / 25)`` lines (a windowed prominence).
    """
    from numpy.lib.stride_tricks import sliding_window_view

    s = np.maximum(np.asarray(spectrum, dtype=float), np.finfo(float).tiny)
    L = s.size
    k = max(3, L // 25)
    if L < 2 * k + 1:
        return omega[:0]
    pad = np.pad(s, k, mode="edge")
    windows = sliding_window_view(pad, k)  # windows[j] = pad[j : j + k]
    left = windows[:L].min(axis=1)  # the k lines before each (edge-padded)
    right = windows[k + 1 : k + 1 + L].min(axis=1)  # the k lines after each
    prev = np.r_[s[0], s[:-1]]
    nxt = np.r_[s[1:], s[-1]]
    peak = (s > prev) & (s >= nxt) & (s >= 2 * left) & (s >= 2 * right)
    return omega[np.flatnonzero(peak)]


def _matched(targets: np.ndarray, peaks: np.ndarray) -> float:
    if targets.size == 0:
        return 0.0
    if peaks.size == 0:
        return 0.0
    near = np.min(np.abs(targets[:, None] - peaks[None, :]) / targets[:, None], axis=1)
    return float(np.mean(near <= _PEAK_MATCH))


def frequency_unit_suspicion(omega: np.ndarray, spectrum: np.ndarray,
                             natural_frequencies: np.ndarray) -> str | None:
    """A message when the natural frequencies match the peaks only after scaling by 2π.

    Parameters
    ----------
    omega : numpy.ndarray, shape (L,)
        The lines, as given (rad/s by convention).
    spectrum : numpy.ndarray, shape (L,)
        Summed power of the responses at each line.
    natural_frequencies : numpy.ndarray
        Undamped natural frequencies of the given ``M`` and ``K``, rad/s.
    """
    peaks = _peaks(omega, spectrum)
    if peaks.size == 0:
        return None
    lo, hi = float(omega.min()), float(omega.max())

    def score(factor):
        wn = natural_frequencies * factor
        wn = wn[(wn > lo) & (wn < hi)]
        return _matched(wn, peaks), wn.size

    given, n_given = score(1.0)
    for factor, what in ((1 / (2 * math.pi), "in Hz where rad/s are expected (multiply "
                          "the frequencies by 2π, or read the file with its Hz axis)"),
                         (2 * math.pi, "in rad/s where the matrices expect Hz-based units, "
                          "or divided by 2π once too often")):
        alt, n_alt = score(factor)
        # Two natural frequencies at least: one can sit at a peak by chance.
        if n_alt >= 2 and alt >= 0.5 and alt > given + 0.4:
            shown = ", ".join(f"{v:.4g}" for v in np.sort(natural_frequencies)[:4])
            return (
                f"omega: the FRF peaks ({', '.join(f'{v:.4g}' for v in peaks[:4])} ...) sit at "
                f"the natural frequencies of M and K ({shown} ... rad/s) times "
                f"{factor:.4g}, not at them: the frequencies look {what}"
            )
    return None


def alternative_readings(nominal_error: float, readings, noise_level: float = 0.0) -> str | None:
    """The best of the alternative readings when it fits far better than the given one.

    An alternative is named when its misfit is below a fifth of the given reading's
    and at the data's noise: below ``max(3 noise_level, 0.02)`` (a mistaken input,
    once read right, fits to the noise; a model that merely fits less badly under
    another reading is model error, not a mistake).

    Parameters
    ----------
    nominal_error : float
        FRF misfit of the given reading (linear estimate).
    readings : iterable of (str, callable)
        ``(what, misfit)``: a description of the alternative ("the data are
        mobility ...") and a function returning the misfit of a linear fit under
        it (raising ``ValueError`` when the reading does not apply).

    noise_level : float
        Relative noise level of the data.

    Returns
    -------
    str or None
    """
    best = None
    for what, misfit in readings:
        try:
            err = float(misfit())
        except (ValueError, ArithmeticError, np.linalg.LinAlgError):
            continue
        if not math.isfinite(err):
            continue
        if best is None or err < best[1]:
            best = (what, err)
    if best is None:
        return None
    what, err = best
    near_noise = max(3.0 * noise_level, _ALTERNATIVE_MAX) if math.isfinite(noise_level) else \
        _ALTERNATIVE_MAX
    if err < _ALTERNATIVE_RATIO * nominal_error and err < near_noise:
        return (f"data: the FRF misfit is {nominal_error:.3g} as given but {err:.3g} if "
                f"{what}; check the input")
    return None
