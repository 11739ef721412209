"""Simulated measurement noise, as in the numerical example of the paper."""

from __future__ import annotations

import numbers

import numpy as np

from ._typing import ArrayLike, SeedLike
from ._validate import finite_array
from .errors import SpecbasisError

__all__ = ["add_noise"]


def add_noise(H: ArrayLike, level: float, rng: SeedLike = None) -> np.ndarray:
    """Return a noisy copy of ``H`` with multiplicative complex errors.

    Each value is multiplied by its own factor ``(1 + e_r) + i e_i``, with
    ``e_r`` and ``e_i`` independent and uniform in ``[-level, level]``.

    Parameters
    ----------
    H : array_like, any shape
        Finite real or complex values, e.g. an FRF of shape
        ``(n_freq, n_out, n_in)`` or forced responses ``X`` of shape ``(R, N)``.
        Not modified.
    level : float
        Largest error of each factor component, ``>= 0`` (0.05 for "errors of
        up to 5 %" in the paper).
    rng : None, int or numpy.random.Generator, optional
        Source of the random numbers: a Generator is used as is (and
        advanced), an int seeds a new one, None draws fresh OS entropy.

    Returns
    -------
    noisy : numpy.ndarray, complex, same shape as ``H``
        ``H * ((1 + e_r) + 1j * e_i)``. With ``level = 0`` it equals ``H``.

    Raises
    ------
    SpecbasisError
        ``level`` is negative, not finite or not a real scalar, or ``rng``
        cannot seed a Generator.
    ShapeError, NonFiniteError, EmptyDataError
        ``H`` is not a finite, non-empty numeric array.

    Notes
    -----
    The paper's example (Fabunmi 1988, section "Numerical example") prints
    the factor as ``(1 + e_r) + i(1 + e_i)``; read literally that multiplies
    every value by about ``1 + i``, a 45 degree phase shift and a gain of
    ``sqrt(2)``, contradicting the stated intent of "measurement errors of up
    to 5 % of the instantaneous displacements". The misplaced ``1`` is taken
    as a typesetting error and the factor used is ``(1 + e_r) + i e_i``.

    The relative error of each value is ``|factor - 1| = |e_r + i e_i|``:
    at most ``level * sqrt(2)``, with mean 0 (the factor has mean 1) and
    root-mean-square ``level * sqrt(2/3)``, since ``E[e^2] = level^2 / 3``
    for each uniform component.

    Examples
    --------
    >>> import numpy as np
    >>> noisy = add_noise(np.ones(4), 0.05, rng=0)
    >>> bool(np.all(np.abs(noisy - 1) <= 0.05 * np.sqrt(2)))
    True
    """
    values = finite_array("H", H)
    level = _level(level)
    try:
        gen = np.random.default_rng(rng)
    except (TypeError, ValueError) as exc:
        raise SpecbasisError(
            f"rng: cannot make a numpy random Generator from {rng!r} ({exc}); expected None, "
            "an int seed or a numpy.random.Generator"
        ) from None
    # uniform(-level, level) needs the width 2 level as a float: beyond, unit draws scaled
    # (the same numbers drawn, so ordinary levels keep their results bit for bit).
    wide = 2 * level > np.finfo(float).max
    low, high = (-1.0, 1.0) if wide else (-level, level)
    e_r = gen.uniform(low, high, size=values.shape) * (level if wide else 1.0)
    e_i = gen.uniform(low, high, size=values.shape) * (level if wide else 1.0)
    with np.errstate(over="ignore", invalid="ignore"):
        noisy = values * ((1.0 + e_r) + 1j * e_i)
    if not np.isfinite(noisy).all():
        raise SpecbasisError(
            f"level: {level:g} makes noisy values beyond the float range (max |H| = "
            f"{np.abs(values).max():.3g}); a relative error bound is a fraction (0.05 for 5 %)")
    return noisy


def _level(level) -> float:
    if isinstance(level, bool) or not isinstance(level, numbers.Real):
        raise SpecbasisError(
            f"level: expected a real number (relative error bound, e.g. 0.05), got {level!r}"
        )
    level = float(level)
    if not np.isfinite(level) or level < 0:
        raise SpecbasisError(
            f"level: must be a finite number >= 0 (relative error bound, e.g. 0.05), got {level!r}"
        )
    return level
