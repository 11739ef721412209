"""Common input mistakes, caught before they give a wrong answer.

Each check compares the data with what the given matrices imply and, when the
data fit another reading of the input far better, says which
(:class:`~specbasis.SuspectInputWarning`), as a :class:`Suspect`:

- :func:`check_known_matrix` — a given mass that is not positive definite (an
  error when it is negative definite: a sign slip leaves nothing to identify), a
  given stiffness that is indefinite;
- :func:`frequency_unit_suspicion` — the natural frequencies of the given ``M`` and
  ``K`` sit 2π away from the peaks of the FRFs: frequencies in Hz passed as rad/s
  (or the other way);
- :func:`alternative_readings` — the data read as mobility or accelerance, the
  frequencies scaled by 2π, ``M`` and ``K`` swapped, two responses exchanged: each
  reading is fitted with a quick linear estimate, and one whose misfit is much lower
  than the given reading's is named;
- :func:`specbasis.sensorcheck.sensor_suspicion` — responses whose labels look
  swapped (or one whose sign looks flipped), from the mode shapes the data show.

A suspicion is *decisive* (:attr:`Suspect.decisive`) when the fit under the
corrected reading explains the data far better than the given one: the command
line stops on those (exit code 3) unless told ``--force``.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from .errors import MatrixPropertyError, SuspectInputWarning

__all__ = [
    "READINGS",
    "Suspect",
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

#: The corrected readings a :class:`Suspect` can name (its ``reading``), and what each
#: changes in the input.
READINGS = {
    "mobility": "the data are mobility (velocity per force), passed as receptance",
    "accelerance": "the data are accelerance (acceleration per force), passed as receptance",
    "hz": "the frequencies are in Hz, passed as rad/s",
    "2pi-too-high": "the frequencies are 2π times too high (converted to rad/s twice)",
    "swap-mk": "M and K are swapped",
    "swap-responses": "two responses are exchanged (their labels swapped)",
    "flip-response": "a response has the wrong sign (a sensor mounted the other way)",
    "kind-receptance": "the FRFs are receptance, not what the file says",
    "kind-mobility": "the FRFs are mobility, not what the file says",
    "kind-accelerance": "the FRFs are accelerance, not what the file says",
}

_CORRECTIONS = {
    "mobility": "read the FRFs as mobility (kind='mobility')",
    "accelerance": "read the FRFs as accelerance (kind='accelerance')",
    "hz": "multiply the frequencies by 2π (omega in rad/s)",
    "2pi-too-high": "divide the frequencies by 2π",
    "swap-mk": "exchange M and K",
}


@dataclass(frozen=True)
class Suspect:
    """One input that looks like a mistake, and what would fix it.

    Attributes
    ----------
    check : {"known-matrix", "frequency-unit", "reading", "sensors"}
        The check that raised it: a given matrix not definite; the FRF peaks 2π
        from the natural frequencies of ``M`` and ``K``; another reading of the
        input fitting far better; responses whose mode shapes look exchanged
        (:mod:`specbasis.sensorcheck`).
    message : str
        What was found, in words (the :class:`~specbasis.SuspectInputWarning`'s).
    correction : str
        What to change in the input (``"multiply the frequencies by 2π"``), empty
        when the check sees the mistake but not its fix.
    reading : str or None
        The corrected reading, a key of :data:`READINGS` (``"hz"``,
        ``"accelerance"``, ``"swap-responses"`` ...), None for a matrix check.
    coordinates : tuple of int
        The responses concerned (zero-based rows of ``X``), for ``"sensors"``.
    misfit_given, misfit_corrected : float
        Relative FRF misfit of a linear fit under the given and under the corrected
        reading (over every FRF, or over the responses concerned for
        ``"sensors"``); NaN when no fit was made (a check that only warns).
    decisive : bool
        The corrected reading explains the data far better: ``misfit_corrected``
        below a fifth of ``misfit_given`` and at the noise. The input is then
        almost surely wrong: the command line stops (exit code 3) unless
        ``--force``.
    alternatives : tuple of Suspect
        Other findings of the same check that the mode shapes support as well (for a
        symmetric structure, the mirror image of a swapped pair shows the same shapes
        up to sign); the fit that confirms the finding picks among them, and the
        confirmed one has none.
    """

    check: str
    message: str
    correction: str = ""
    reading: str | None = None
    coordinates: tuple = ()
    misfit_given: float = math.nan
    misfit_corrected: float = math.nan
    decisive: bool = False
    alternatives: tuple = ()

    def to_dict(self) -> dict:
        """The fields as plain values (NaN misfits as None), for :func:`json.dump`."""
        def num(x):
            return float(x) if math.isfinite(x) else None

        return {"check": self.check, "message": self.message, "correction": self.correction,
                "reading": self.reading, "coordinates": [int(c) for c in self.coordinates],
                "misfit_given": num(self.misfit_given),
                "misfit_corrected": num(self.misfit_corrected),
                "decisive": bool(self.decisive),
                "alternatives": [[int(c) for c in a.coordinates] for a in self.alternatives]}


def warn_suspect(message: str, stacklevel: int = 4) -> str:
    """Issue :class:`SuspectInputWarning` with ``message``; return the message."""
    warnings.warn(message, SuspectInputWarning, stacklevel=stacklevel)
    return message


def far_better(given: float, corrected: float, noise_level: float | None = 0.0) -> bool:
    """Whether a misfit of ``corrected`` explains the data far better than ``given``.

    Below a fifth of ``given`` and at the data's noise: below
    ``max(3 noise_level, 0.02)`` (a mistaken input, once read right, fits to the
    noise; a model that merely fits less badly under another reading is model error,
    not a mistake). ``noise_level=None`` (unknown, as when a finished model is compared
    with data) leaves the ratio alone.
    """
    if not (math.isfinite(given) and math.isfinite(corrected)):
        return False
    if corrected >= _ALTERNATIVE_RATIO * given:
        return False
    if noise_level is None:
        return True
    near_noise = max(3.0 * noise_level, _ALTERNATIVE_MAX) if math.isfinite(noise_level) \
        else _ALTERNATIVE_MAX
    return corrected < near_noise


def check_known_matrix(name: str, A: np.ndarray, definite: bool) -> Suspect | None:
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
    Suspect or None
        The suspicion to warn about (never decisive: no reading fixes it), or None.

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
        return Suspect(
            "known-matrix",
            f"{name}: is not {what} (eigenvalues {lam.min():.3g} .. {lam.max():.3g}); "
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


def _near(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Which of ``a`` lie within :data:`_PEAK_MATCH` (relative) of one of ``b``."""
    if a.size == 0 or b.size == 0:
        return np.zeros(a.size, dtype=bool)
    return np.min(np.abs(a[:, None] - b[None, :]), axis=1) <= _PEAK_MATCH * np.abs(a)


def frequency_unit_suspicion(omega: np.ndarray, spectrum: np.ndarray,
                             natural_frequencies: np.ndarray) -> Suspect | None:
    """A suspicion when the natural frequencies match the peaks only after scaling by 2π.

    The match of a reading counts both ways: the natural frequencies in the band
    that sit at a peak and the peaks that sit at a natural frequency, so that one
    natural frequency in the band at a peak by chance does not make the given
    reading look right. The suspicion is not decisive: a coincidence of peaks is
    confirmed by a fit under the corrected reading (:func:`alternative_readings`).

    Parameters
    ----------
    omega : numpy.ndarray, shape (L,)
        The lines, as given (rad/s by convention).
    spectrum : numpy.ndarray, shape (L,)
        Summed power of the responses at each line.
    natural_frequencies : numpy.ndarray
        Undamped natural frequencies of the given ``M`` and ``K``, rad/s.

    Returns
    -------
    Suspect or None
        ``reading`` ``"hz"`` (the frequencies look in Hz) or ``"2pi-too-high"``.
    """
    peaks = _peaks(omega, spectrum)
    if peaks.size == 0:
        return None
    lo, hi = float(omega.min()), float(omega.max())
    wn_all = np.asarray(natural_frequencies, dtype=float)

    def score(factor):
        wn = wn_all * factor
        wn = wn[(wn > lo) & (wn < hi)]
        matched = int(_near(wn, peaks).sum()) + int(_near(peaks, wn).sum())
        return matched / (wn.size + peaks.size), wn.size

    given, _ = score(1.0)
    for factor, reading in ((1 / (2 * math.pi), "hz"), (2 * math.pi, "2pi-too-high")):
        alt, n_alt = score(factor)
        # Two natural frequencies at least: one can sit at a peak by chance.
        if n_alt >= 2 and alt >= 0.5 and alt > given + 0.4:
            shown = ", ".join(f"{v:.4g}" for v in np.sort(wn_all)[:4])
            what = ("in Hz where rad/s are expected" if reading == "hz" else
                    "2π times too high (converted from Hz to rad/s twice?)")
            return Suspect(
                "frequency-unit",
                f"omega: the FRF peaks ({', '.join(f'{v:.4g}' for v in peaks[:4])} ...) sit "
                f"at the natural frequencies of M and K ({shown} ... rad/s) times "
                f"{factor:.4g}, not at them: the frequencies look {what}",
                _CORRECTIONS[reading], reading)
    return None


def alternative_readings(nominal_error: float, readings,
                         noise_level: float = 0.0) -> list[Suspect]:
    """The alternative readings that fit far better than the given one, best first.

    An alternative passes when its misfit is below a fifth of the given reading's
    and at the data's noise (:func:`far_better`).

    Parameters
    ----------
    nominal_error : float
        FRF misfit of the given reading (linear estimate).
    readings : iterable of (str, callable)
        ``(reading, misfit)``: a key of :data:`READINGS` and a function returning
        the misfit of a linear fit under it (raising ``ValueError`` when the
        reading does not apply).
    noise_level : float
        Relative noise level of the data.

    Returns
    -------
    list of Suspect
        Decisive suspicions (``check="reading"``) with their misfits, lowest
        misfit first; empty when none passes.
    """
    found = []
    for reading, misfit in readings:
        try:
            err = float(misfit())
        except (ValueError, ArithmeticError, np.linalg.LinAlgError):
            continue
        if far_better(nominal_error, err, noise_level):
            found.append(Suspect(
                "reading",
                f"data: the FRF misfit is {nominal_error:.3g} as given but {err:.3g} if "
                f"{READINGS[reading]}; check the input", _CORRECTIONS.get(reading, ""),
                reading, misfit_given=float(nominal_error), misfit_corrected=err,
                decisive=True))
    return sorted(found, key=lambda s: s.misfit_corrected)
