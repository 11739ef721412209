"""Input checks shared by the public functions (validation at the door)."""

from __future__ import annotations

import math
import numbers

import numpy as np
import scipy.sparse as sp

from .errors import (
    EmptyDataError,
    MatrixPropertyError,
    NonFiniteError,
    ShapeError,
    SpecbasisError,
    ZeroFrequencyError,
)


def finite_array(name: str, value, ndim: int | None = None, dtype=None) -> np.ndarray:
    """Return ``value`` as an array, refusing NaN/Inf, wrong rank and emptiness."""
    try:
        arr = np.asarray(value, dtype=dtype)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{name}: cannot be read as a numeric array ({exc})") from None
    if arr.dtype == object or not (
        np.issubdtype(arr.dtype, np.number) or arr.dtype == bool
    ):
        raise ShapeError(f"{name}: expected a numeric array, got dtype {arr.dtype}")
    if ndim is not None and arr.ndim != ndim:
        raise ShapeError(f"{name}: expected a {ndim}-D array, got shape {arr.shape}")
    if arr.size == 0:
        raise EmptyDataError(f"{name}: is empty (shape {arr.shape}); it must hold data")
    check_finite(name, arr)
    return arr


def check_finite(name: str, arr: np.ndarray) -> None:
    """Raise :class:`NonFiniteError` naming where the first bad value is."""
    bad = ~np.isfinite(arr)
    if bad.any():
        where = tuple(int(i) for i in np.argwhere(bad)[0])
        raise NonFiniteError(
            f"{name}: holds {int(bad.sum())} NaN or infinite value(s), the first at "
            f"index {where}; remove or interpolate those lines before identification"
        )


def system_matrix(
    name: str,
    value,
    n: int | None = None,
    symmetric: bool = True,
    real: bool = True,
    allow_sparse: bool = False,
    rtol: float = 1e-8,
):
    """Validate a model matrix: square, of order ``n``, finite, (real,) symmetric.

    Sparse input is kept sparse when ``allow_sparse``; otherwise it is refused.
    """
    if sp.issparse(value):
        if not allow_sparse:
            raise MatrixPropertyError(
                f"{name}: sparse matrices are not accepted here; pass a dense array"
            )
        mat = sp.csr_array(value)
    else:
        mat = finite_array(name, value, ndim=2)
    # Double precision at the door: integers overflow in mat - mat.T and (A + A^T) / 2
    # (int8 100 + 100 = -56, uint64 0 - 1 = 2**64 - 1), float16 is refused by LAPACK.
    target = np.complex128 if np.iscomplexobj(mat) else np.float64
    if mat.dtype != target:
        mat = mat.astype(target)
    data = mat.data if sp.issparse(mat) else mat
    rows, cols = mat.shape
    if rows != cols:
        raise MatrixPropertyError(f"{name}: must be square, got shape {mat.shape}")
    if n is not None and rows != n:
        raise ShapeError(
            f"{name}: has order {rows} but the data has R = {n} coordinates; "
            f"expected shape ({n}, {n})"
        )
    if sp.issparse(mat):
        check_finite(name, data)
    if real and np.iscomplexobj(data):
        if np.any(data.imag != 0):
            raise MatrixPropertyError(f"{name}: must be real, got complex entries")
        mat = mat.real
    if symmetric:
        asym = abs(mat - mat.T)
        scale = abs(mat).max()
        worst = (asym.max() if asym.nnz else 0.0) if sp.issparse(asym) else asym.max()
        if worst > rtol * max(scale, np.finfo(float).tiny):
            raise MatrixPropertyError(
                f"{name}: must be symmetric; max |{name} - {name}.T| = {worst:.3g} "
                f"against max |{name}| = {scale:.3g}"
            )
    return mat


def frequencies(name: str, value, n: int | None = None, nonzero: bool = False) -> np.ndarray:
    """Validate angular frequencies (rad/s): 1-D, finite, real, optionally non-zero."""
    w = finite_array(name, value, ndim=1)
    if np.iscomplexobj(w):
        raise ShapeError(f"{name}: angular frequencies must be real (rad/s), got complex values")
    w = w.astype(float, copy=False)
    if n is not None and w.shape[0] != n:
        raise ShapeError(f"{name}: has {w.shape[0]} entries but {n} are expected (one per column)")
    if nonzero and np.any(w == 0):
        idx = np.flatnonzero(w == 0)
        raise ZeroFrequencyError(
            f"{name}: is 0 rad/s at {idx.size} column(s) (first: {int(idx[0])}), but this "
            "equation divides by omega; drop the 0 Hz line first (command line: start --band "
            "above 0)"
        )
    return w


#: log2 of the largest term ``omega² max|M|`` or ``omega max|C|`` of an impedance let
#: through: room is left beside it for K and for the sums of the solves.
MAX_LOG2_IMPEDANCE = 1020


def impedance_frequencies(name: str, top: float, M, C=None, what: str = "the top line") -> None:
    """Refuse a frequency whose impedance ``K + iωC − ω²M`` leaves the float range.

    Beyond it the impedance is infinite and every answer NaN (or a "singular impedance"
    that says nothing of the cause), so it is refused naming ``name``; ``what`` says
    which value of it ``top`` (rad/s, the largest) is, or ``""`` for a single value.

    Raises
    ------
    SpecbasisError
        ``top`` above ~1.3e154 rad/s (its square overflows, whatever the model), or
        ``top² max|M|`` (``top max|C|``) above ~1e307.
    """
    if not top > 0:
        return
    at = f"{what}, {top:.6g} rad/s," if what else f"{top:.6g} rad/s"
    log_w = math.log2(top)
    if 2 * log_w >= 1024:
        raise SpecbasisError(
            f"{name}: {at} has a square beyond the float range (above "
            f"{math.sqrt(np.finfo(float).max):.3g} rad/s): no model in double precision "
            "resonates near it; check the units (rad/s)")
    for power, A, term in ((2, M, "omega² M"), (1, C, "omega C")):
        peak = 0.0 if A is None or not A.shape[0] else float(abs(A).max())
        if peak > 0 and power * log_w + math.log2(peak) > MAX_LOG2_IMPEDANCE:
            size = (power * log_w + math.log2(peak)) * math.log10(2)
            raise SpecbasisError(
                f"{name}: at {at} {term} reaches about 1e{size:.0f} (max |{term[-1]}| = "
                f"{peak:.3g}), beyond the float range, so the impedance cannot be formed; "
                f"check the units of the frequencies and of {term[-1]}")


def choice(name: str, value, options, what: str = "value") -> str:
    """Return ``value`` if it is one of the string ``options``, else raise naming ``name``.

    ``what`` says what the value is in the message (``"FRF method"``).
    """
    if not isinstance(value, str) or value not in options:
        raise SpecbasisError(
            f"{name}: unknown {what} {value!r}; expected one of "
            + ", ".join(repr(o) for o in options)
        )
    return value


def real_number(name: str, value, minimum: float | None = None, strict: bool = False) -> float:
    """A finite real scalar (not bool), optionally ``>= minimum`` (``> minimum`` if strict)."""
    if (isinstance(value, bool) or not isinstance(value, numbers.Real)
            or not math.isfinite(float(value))):
        raise SpecbasisError(f"{name}: expected a finite real number, got {value!r}")
    value = float(value)
    if minimum is not None and (value <= minimum if strict else value < minimum):
        op = ">" if strict else ">="
        raise SpecbasisError(f"{name}: must be {op} {minimum:g}, got {value:g}")
    return value


def band_ends(band) -> tuple[float, float]:
    """``(low, high)`` rad/s of a ``band=`` argument, an open end (None) as ∓inf.

    Raises
    ------
    SpecbasisError
        Not a pair, an end that is not a real number (or NaN), or low above high.
    """
    if isinstance(band, str | bytes) or not hasattr(band, "__len__") or len(band) != 2:
        raise SpecbasisError(f"band: expected (low, high) in rad/s, got {band!r}")
    ends = []
    for end, default in zip(band, (-np.inf, np.inf), strict=True):
        if end is None:
            ends.append(default)
        elif (isinstance(end, bool) or not isinstance(end, numbers.Real)
              or math.isnan(float(end))):
            raise SpecbasisError(f"band: ends must be real numbers (rad/s), got {band!r}")
        else:
            ends.append(float(end))
    lo, hi = ends
    if lo > hi:
        raise SpecbasisError(f"band: low {lo:g} exceeds high {hi:g} rad/s")
    return lo, hi


def str_sequence(name: str, labels) -> tuple[str, ...]:
    """``labels`` as a tuple of str: refuses a single string, a non-sequence, other entries."""
    if isinstance(labels, str | bytes):
        raise SpecbasisError(
            f"{name}: expected a sequence of str (labels must be one per entry), got a single "
            "string"
        )
    try:
        labels = tuple(labels)
    except TypeError:
        raise SpecbasisError(
            f"{name}: expected a sequence of str, got {type(labels).__name__}"
        ) from None
    bad = [x for x in labels if not isinstance(x, str)]
    if bad:
        raise SpecbasisError(
            f"{name}: expected str entries (labels must be str), got "
            f"{type(bad[0]).__name__} {bad[0]!r}"
        )
    return labels


def dense_square(name: str, A) -> np.ndarray:
    """``A`` (dense or ``scipy.sparse``) as a dense non-empty square array, for display."""
    if hasattr(A, "toarray"):
        A = A.toarray()
    A = np.asarray(A)
    if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] == 0:
        raise ShapeError(f"{name}: expected a non-empty square matrix (R, R), got shape {A.shape}")
    return A


def coordinate_names(name: str, labels, n: int) -> list[str]:
    """``labels`` as ``n`` strings (default ``"1" .. "n"``), checked for length."""
    if labels is None:
        return [str(i + 1) for i in range(n)]
    names = [str(s) for s in labels]
    if len(names) != n:
        raise ShapeError(f"{name}: expected {n} labels, got {len(names)}")
    return names


def is_integer(value) -> bool:
    """Whether ``value`` is an integral scalar (Python or NumPy int), bools excluded."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool | np.bool_)


def integer(
    name: str,
    value,
    minimum: int | None = None,
    maximum: int | None = None,
    expected: str | None = None,
) -> int:
    """``value`` as an int, refusing bools, non-integers and values outside the bounds.

    Parameters
    ----------
    name : str
        Argument or option name, first word of the message.
    value
        The value to check.
    minimum, maximum : int, optional
        Inclusive bounds.
    expected : str, optional
        What is expected, for the message (``"a positive integer number of
        lines per chunk"``); default: said from the bounds.

    Raises
    ------
    SpecbasisError
        ``"{name}: expected {expected}, got {value!r}"``.
    """
    if (
        not is_integer(value)
        or (minimum is not None and value < minimum)
        or (maximum is not None and value > maximum)
    ):
        if expected is None:
            if minimum is not None and maximum is not None:
                expected = f"an integer in {minimum}..{maximum}"
            elif minimum == 1:
                expected = "a positive integer"
            elif minimum is not None:
                expected = f"an integer >= {minimum}"
            elif maximum is not None:
                expected = f"an integer <= {maximum}"
            else:
                expected = "an integer"
        raise SpecbasisError(f"{name}: expected {expected}, got {value!r}")
    return int(value)


def index_array(
    name: str,
    values,
    n: int | None = None,
    *,
    allow_empty: bool = False,
    unique: bool = True,
    of: str | None = None,
    repeated: str | None = None,
) -> np.ndarray:
    """A 1-D array of distinct zero-based integer indices, ``0 <= i < n``.

    Parameters
    ----------
    name : str
        Argument name, first word of the messages.
    values : array_like of int
        The indices.
    n : int, optional
        Number of coordinates: indices must be below it. None: only ``>= 0``.
    allow_empty : bool
        Accept an empty sequence (returned as an empty array).
    unique : bool
        Refuse repeated indices.
    of : str, optional
        What ``n`` counts, for the range message (``"a model of order n = 5"``).
    repeated : str, optional
        Why an index may appear once, for the message.

    Returns
    -------
    numpy.ndarray of intp, shape (k,)

    Raises
    ------
    ShapeError
        Not 1-D, empty (unless allowed), not integers (bools included), an
        index out of range or negative, a repeated index; the message names
        ``name`` and the first offending index.
    """
    arr = np.asarray(values)
    if arr.ndim != 1:
        raise ShapeError(
            f"{name}: expected a 1-D sequence of coordinate indices, got shape {arr.shape}"
        )
    if arr.size == 0:
        if allow_empty:
            return np.zeros(0, dtype=np.intp)
        raise ShapeError(f"{name}: is empty; give at least one coordinate index")
    if arr.dtype == bool or not np.issubdtype(arr.dtype, np.integer):
        raise ShapeError(f"{name}: must be integer indices, got dtype {arr.dtype}")
    if n is None:
        low = arr < 0
        if low.any():
            raise ShapeError(
                f"{name}: index {int(arr[low][0])} is negative; expected indices >= 0"
            )
    else:
        out = (arr < 0) | (arr >= n)
        if out.any():
            raise ShapeError(
                f"{name}: index {int(arr[out][0])} is out of range; expected indices in "
                f"0..{n - 1}" + (f" for {of}" if of else "")
            )
    if unique:
        uniq, counts = np.unique(arr, return_counts=True)
        if (counts > 1).any():
            raise ShapeError(
                f"{name}: index {int(uniq[counts > 1][0])} is repeated; each coordinate may "
                "appear once" + (f" ({repeated})" if repeated else "")
            )
    return arr.astype(np.intp)
