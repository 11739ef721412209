"""Repeated measurements: refusing copies of one run, and the mean of independent repeats.

Repeats average as independent runs only when their noise is independent: the same
data given twice would halve the variance of an average and bias instrumental
variables. :func:`refuse_identical` is the one test, used by :func:`average_frfs` (FRF
files, ``identify``) and by :func:`specbasis.frfestimate.estimate_frf` (time records,
``frf``).
"""

from __future__ import annotations

import numpy as np

from ._linalg import array_sum
from ._validate import choice
from .data import FRFData
from .errors import SpecbasisError

__all__ = ["average_frfs", "refuse_identical"]


def refuse_identical(values, names, what: str = "values") -> None:
    """Refuse repeats that hold the same data: identical noise is no repeat.

    Parameters
    ----------
    values : sequence of numpy.ndarray
        One array per repeat (FRFs, time records).
    names : sequence of str
        What to call each repeat in the message (file names).
    what : str
        What the arrays are, for the message ("values", "samples").

    Raises
    ------
    SpecbasisError
        Two repeats whose arrays are equal (same shape, every element equal), naming
        the later one first.
    """
    # Equal arrays agree in every sample: only arrays whose fingerprints agree are
    # compared in full, so distinct recordings cost O(n), not n^2 / 2 whole compares.
    seen: dict[tuple, list[int]] = {}
    for k, value in enumerate(values):
        arr = np.asarray(value)
        earlier = seen.setdefault(fingerprint(arr), [])
        for m in earlier:
            if np.array_equal(arr, values[m]):
                raise SpecbasisError(
                    f"{names[k]}: holds the same {what} as {names[m]}; repeated measurements "
                    "must be independent runs of the test (averaging a copy would halve the "
                    "variance without new data): give each run once")
        earlier.append(k)


#: Evenly spaced elements an array's fingerprint holds.
FINGERPRINT_SAMPLES = 64


def fingerprint(arr: np.ndarray) -> tuple:
    """A key that two arrays equal under :func:`numpy.array_equal` share.

    Parameters
    ----------
    arr : numpy.ndarray
        Any shape and dtype.

    Returns
    -------
    tuple
        The shape and :data:`FINGERPRINT_SAMPLES` evenly spaced elements (all of a
        smaller array), as complex128 bytes with ``-0.0`` made ``+0.0``: equal values of
        any numeric dtypes give equal bytes (numpy compares them after promotion, which
        complex128 preserves or merges, never splits). Unequal keys mean unequal arrays;
        equal keys need a full compare. Non-numeric arrays all share one key per shape.
    """
    if arr.dtype.kind not in "biufc":   # e.g. strings, objects, timedeltas
        return arr.shape, None
    if arr.size <= FINGERPRINT_SAMPLES:
        picked = arr.ravel()
    else:
        flat = np.linspace(0, arr.size - 1, FINGERPRINT_SAMPLES).astype(np.intp)
        picked = arr[np.unravel_index(flat, arr.shape)]   # no copy of a strided array
    # Adding +0.0 turns -0.0 into +0.0 (which compare equal), leaving every other value.
    return arr.shape, (picked.astype(np.complex128) + 0.0).tobytes()


def average_frfs(frfs, *, names=None, variance: str = "scatter") -> FRFData:
    """The mean of repeated FRF measurements, with the variance of that mean.

    Parameters
    ----------
    frfs : sequence of FRFData
        Independent repeats of one test: the same kind, frequency lines (to 1e-9),
        responses and references.
    names : sequence of str, optional
        What to call each repeat in messages (file names); default ``frfs[k]``.
    variance : {"scatter", "given"}
        ``"scatter"``: the variance of the mean from the repeats' scatter,
        ``Σ_k |H_k - H̄|² / (p (p - 1))`` (unbiased; two repeats give a rough one, each
        value from 2 degrees of freedom); ``"given"``: the mean of the repeats' own
        variances over ``p`` (None unless every repeat carries one).

    Returns
    -------
    FRFData
        ``H̄``, and its variance (for one repeat, that repeat unchanged).

    Raises
    ------
    SpecbasisError
        Repeats that do not describe the same test (kind, lines, labels, window), or
        two holding identical values (identical noise is no repeat).
    """
    variance = choice("variance", variance, ("scatter", "given"))
    frfs = list(frfs)
    if not frfs or not all(isinstance(f, FRFData) for f in frfs):
        raise SpecbasisError("frfs: expected a non-empty sequence of FRFData repeats")
    names = [f"frfs[{k}]" for k in range(len(frfs))] if names is None else list(names)
    first = frfs[0]
    for other, name in zip(frfs[1:], names[1:], strict=True):
        same = (other.responses == first.responses and other.references == first.references
                and other.kind == first.kind and other.omega.shape == first.omega.shape
                and np.allclose(other.omega, first.omega, rtol=1e-9, atol=0))
        if not same:
            raise SpecbasisError(
                f"{name}: is not a repeat of {names[0]}: repeated measurements need the same "
                f"kind, frequency lines, responses and references ({other!r} against "
                f"{first!r})")
        if other.window != first.window:
            # Different exponential windows are FRFs of different systems (poles moved by
            # different sigma): their mean is no one's.
            raise SpecbasisError(
                f"{name}: is not a repeat of {names[0]}: estimated under a different window "
                f"({other.window} against {first.window}); estimate them with the same one")
    refuse_identical([f.H for f in frfs], names)
    if len(frfs) == 1:
        return first
    p = len(frfs)
    H = np.mean([f.H for f in frfs], axis=0)
    var = None
    if variance == "scatter":
        var = array_sum(np.abs(f.H - H) ** 2 for f in frfs) / (p * (p - 1))
    elif all(f.variance is not None for f in frfs):
        var = np.mean([f.variance for f in frfs], axis=0) / p
    return FRFData(H, first.omega, first.kind, first.responses, first.references,
                   variance=var, window=first.window)
