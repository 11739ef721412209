"""The choices of string options that the command line's parsers offer too.

Defined here, importing nothing, so that building the parsers (``specbasis --help``)
loads no NumPy; their homes (:mod:`specbasis.estimators`, :mod:`specbasis.condense`,
:mod:`specbasis.reductions`, :mod:`specbasis.frfestimate`) import them from here.
"""

from __future__ import annotations

__all__ = ["ESTIMATORS", "LOAD_CASES", "METHODS", "METHOD_CHOICES", "REPEAT_WEIGHTINGS",
           "SINGLE_MEASUREMENT_WEIGHTINGS", "WEIGHTINGS"]

#: Estimators accepted by ``weighting=`` of the identify functions; the
#: equations and why each reduces the noise bias are in the Notes of
#: :func:`identify_damping`.
#:
#: ``"auto"`` (default)
#:     ``"iv"`` when ``data`` holds two or more repeats, else ``"column-norm"``.
#: ``"none"``
#:     The paper's estimator, Eqs. (20)–(24) with ``X⁺`` of Eq. (9), exactly.
#: ``"column-norm"``
#:     Each column of ``X`` and ``F`` divided by the norm of the column of ``X``.
#: ``"iv"``
#:     Instrumental variables with independent repeated measurements as the
#:     instruments (``data`` a sequence of at least 2 repeats), column-normalised.
#: ``"lag-iv"``
#:     Instrumental variables with the neighbouring frequency lines of the same
#:     measurement as the instruments, column-normalised (one measurement suffices;
#:     needs several lines per half-power bandwidth, and noise that is not strongly
#:     correlated from line to line).
#:
#: All are exact on noise-free data. With several repeats, every estimator but
#: ``"iv"`` works on the mean of the repeats.
WEIGHTINGS = ("auto", "none", "column-norm", "iv", "lag-iv")

#: The estimators that need at least two independent repeated measurements.
REPEAT_WEIGHTINGS = ("iv",)

#: The estimators that work with a single measurement (for callers, such as
#: condensation, that never have repeats).
SINGLE_MEASUREMENT_WEIGHTINGS = tuple(w for w in WEIGHTINGS if w not in REPEAT_WEIGHTINGS)

#: Reduction methods of :func:`specbasis.condense`.
METHODS = ("spectral", "guyan", "irs", "iterated-irs", "serep", "kidder")
#: What ``method=`` accepts: a method, or ``"auto"`` for the one of least band FRF error.
METHOD_CHOICES = ("auto",) + METHODS

#: Load cases of the spectral method: one unit force per retained coordinate,
#: or the paper's single load case with a unit force at every one.
LOAD_CASES = ("per-coordinate", "all-ones")

#: FRF estimators of :func:`specbasis.estimate_frf`.
ESTIMATORS = ("H1", "H2", "Hv")
