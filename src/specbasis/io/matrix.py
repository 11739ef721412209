"""Read and write model matrices, choosing the file format from the suffix.

Every format lives in its own module (:mod:`.mtx`, :mod:`.npy`, :mod:`.mat`,
:mod:`.csv`; the finite-element formats :mod:`.nastran`, :mod:`.op4`,
:mod:`.abaqus` (through :mod:`.mtx`) and :mod:`.ansys`, which are read only); this
module validates at the door — one set of rules for every format — and makes
every write atomic.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import scipy.sparse as sp

from .._atomic import atomic_path
from .._typing import MatrixLike, PathLike
from .._validate import str_sequence
from ..budget import check_memory
from ..errors import (
    EmptyDataError,
    MatrixFileNotFoundError,
    NonFiniteError,
    ShapeError,
    SpecbasisError,
)
from . import ansys, csv, mat, mtx, nastran, npy, op4
from ._common import MatrixFormat, check_input_file, format_of, quoted

__all__ = [
    "DENSIFY_LIMIT", "FE_MATRIX_FORMATS", "MATRIX_FORMATS", "carries_labels", "read_matrix",
    "read_matrix_labels", "write_matrix",
]

_FORMATS: dict[str, MatrixFormat] = {
    f.suffix: f for module in (csv, mat, mtx, npy) for f in module.FORMATS
}
# Finite-element programs' files: read here, written by the programs (and write_dmig).
_READ_ONLY: dict[str, MatrixFormat] = {
    f.suffix: f for module in (nastran, op4, ansys) for f in module.FORMATS
}
_READABLE = {**_FORMATS, **_READ_ONLY}

#: Suffixes read and written (lower case, with the dot) and what each format holds.
MATRIX_FORMATS = MappingProxyType({s: _FORMATS[s].description for s in sorted(_FORMATS)})

#: Suffixes of finite-element programs' files, read only, and what each holds
#: (``.mtx`` files of Abaqus are read through :data:`MATRIX_FORMATS`' ``.mtx``).
FE_MATRIX_FORMATS = MappingProxyType(
    {s: _READ_ONLY[s].description for s in sorted(_READ_ONLY)}
)
_READ_SUFFIXES = (*MATRIX_FORMATS, *(f"(read only) {s}" for s in FE_MATRIX_FORMATS))

#: Largest number of entries (rows x columns) of a sparse matrix that is densified
#: to be written to a dense-only format (.csv, .txt, .npy); larger ones are refused.
DENSIFY_LIMIT = 1_000_000

# numpy, scipy and zlib raise a dozen unrelated classes on a damaged or foreign file
# (ValueError, OverflowError, zlib.error, tokenize.TokenError, MatReadError, BadZipFile,
# ...): any exception from a format reader means the file cannot be read as that format.
_READ_ERRORS = (Exception,)


def _format_of(path, read: bool = False) -> tuple[Path, MatrixFormat]:
    path, fmt = format_of(path, _READABLE, "matrix", _READ_SUFFIXES if read else MATRIX_FORMATS)
    if not read and fmt.suffix in _READ_ONLY:
        raise SpecbasisError(
            f"path: {quoted(path)}: {fmt.suffix} files ({fmt.description}) are read here, "
            f"not written; write one of {', '.join(MATRIX_FORMATS)}"
            + (" (or a DMIG with specbasis.io.nastran.write_dmig)"
               if fmt.suffix in nastran.SUFFIXES else "")
        )
    return path, fmt


def _check_name(name, fmt: MatrixFormat) -> None:
    if name is None:
        return
    if not isinstance(name, str):
        raise SpecbasisError(f"name: expected a str or None, got {type(name).__name__}")
    if not fmt.named:
        named = sorted({s for s, f in _READABLE.items() if f.named} - set(nastran.SUFFIXES))
        raise SpecbasisError(
            f"name: a {fmt.suffix} file holds one unnamed matrix, so name={name!r} picks "
            f"nothing; pass name=None, or use a format with names ("
            f"{', '.join(named)}, Nastran DMIG {', '.join(nastran.SUFFIXES)})"
        )


def _reading(path: Path, fmt: MatrixFormat, reader, *args):
    """Call ``reader(path, *args)``, turning library errors into SpecbasisErrors."""
    check_input_file(path, MatrixFileNotFoundError, "a matrix file")
    try:
        return reader(path, *args)
    except SpecbasisError:
        raise
    except _READ_ERRORS as exc:
        raise SpecbasisError(
            f"path: {quoted(path)} cannot be read as {fmt.suffix} ({fmt.description}): "
            f"{type(exc).__name__}: {exc}"
        ) from exc


def as_float64(A):
    """``A`` in float64 (complex128 if complex): integers overflow in ``(A + A.T) / 2``,
    float16 is refused by LAPACK, and the numerics assume double precision."""
    target = np.complex128 if np.iscomplexobj(A) else np.float64
    return A if A.dtype == target else A.astype(target)


def _check_sparse_structure(what: str, A) -> None:
    """Refuse a sparse matrix whose index arrays are inconsistent, or too large to convert.

    A CSR/CSC matrix with an index out of range, or a non-monotone ``indptr``, would
    otherwise lose entries silently or crash inside scipy's C++ code; converting a
    sparse matrix of 3e9 rows to CSR allocates its ``indptr`` of 24 GB.
    """
    nnz = int(getattr(A, "nnz", 0))
    itemsize = np.dtype(A.dtype).itemsize if A.dtype.kind in "biufc" else 8
    check_memory((int(A.shape[0]) + 1) * 8 + nnz * (max(itemsize, 8) + 16) * 2,
                 f"{what}: a sparse matrix of shape {A.shape} with {nnz:,} stored entries")
    try:
        if A.format in ("csr", "csc", "bsr"):
            A.check_format(full_check=True)
        elif A.format == "coo":
            for axis, index in enumerate(A.coords):
                if index.size and (index.min() < 0 or index.max() >= A.shape[axis]):
                    raise ValueError(f"{'row' if axis == 0 else 'column'} index out of range "
                                     f"0..{A.shape[axis] - 1}")
    except (ValueError, TypeError, IndexError) as exc:
        raise ShapeError(
            f"{what}: the sparse {A.format.upper()} matrix of shape {A.shape} is inconsistent "
            f"({exc}); the file is damaged: expected indices within the shape and a "
            "non-decreasing indptr of length n + 1 ending at the number of entries"
        ) from None


def _checked_matrix(what: str, A):
    """``A`` as a 2-D numeric finite ndarray or csr_array, else a SpecbasisError."""
    if sp.issparse(A):
        if A.ndim != 2:
            raise ShapeError(f"{what}: expected a 2-D matrix, got a sparse array of shape "
                             f"{A.shape}")
        _check_sparse_structure(what, A)
        A = sp.csr_array(A)
        values = A.data
    else:
        try:
            A = np.asarray(A)
        except (TypeError, ValueError) as exc:
            raise ShapeError(f"{what}: cannot be read as a numeric matrix ({exc})") from None
        if A.ndim != 2:
            raise ShapeError(f"{what}: expected a 2-D matrix, got shape {A.shape}")
        values = A
    if not np.issubdtype(A.dtype, np.number):
        raise ShapeError(
            f"{what}: expected a numeric (integer, real or complex) matrix, got dtype {A.dtype}"
        )
    if 0 in A.shape:
        raise EmptyDataError(f"{what}: is empty (shape {A.shape}); it must hold data")
    A = as_float64(A)
    values = A.data if sp.issparse(A) else A
    bad = ~np.isfinite(values)
    if bad.any():
        if sp.issparse(A):
            coo = A.tocoo()
            first = int(np.flatnonzero(~np.isfinite(coo.data))[0])
            where: tuple[int, ...] = (int(coo.row[first]), int(coo.col[first]))
        else:
            where = tuple(int(i) for i in np.argwhere(bad)[0])
        raise NonFiniteError(
            f"{what}: holds {int(bad.sum())} NaN or infinite value(s), the first at "
            f"(row, column) {where}; expected finite values"
        )
    return A


def _checked_labels(labels, n_columns: int) -> list[str] | None:
    if labels is None:
        return None
    labels = str_sequence("labels", labels)
    if len(labels) != n_columns:
        raise ShapeError(
            f"labels: got {len(labels)} labels for a matrix with {n_columns} columns; "
            "expected one per column (coordinate)"
        )
    return list(labels)


def read_matrix(path: PathLike, name: str | None = None, *, with_labels: bool = False) -> Any:
    """Read a model matrix from a file; the suffix (and for ``.mtx`` the content) picks the format.

    Parameters
    ----------
    path : str or os.PathLike
        The file; its suffix (case-insensitive) is one of :data:`MATRIX_FORMATS`
        (``.mtx``, ``.npy``, ``.npz``, ``.mat``, ``.csv``, ``.txt``) or of
        :data:`FE_MATRIX_FORMATS`: Nastran DMIG in punch or bulk data files
        (``.pch``, ``.dmig``, ``.bdf``, ``.dat``, ``.nas``), Nastran OUTPUT4
        (``.op4``), ANSYS ``.full``. A ``.mtx`` file without the Matrix Market
        banner is read as Abaqus ``*MATRIX OUTPUT`` text.
    name : str, optional
        Which array (``.npz``), variable (``.mat``), DMIG or OP4 matrix
        (``"KAAX"``, case-insensitive) or ``.full`` matrix (``"K"``, ``"M"``) to
        read. By default the only one (besides ``labels``), else the one called
        ``"matrix"`` or ``"A"``; several others are an error listing them.
        Formats holding one unnamed matrix refuse a name.
    with_labels : bool, default False
        Also return the coordinate labels the file carries.

    Returns
    -------
    A : ndarray or scipy.sparse.csr_array, shape (m, n)
        Dense as stored, or sparse (CSR, canonical) where the file stores it
        sparse (``.mtx`` coordinate, sparse ``.npz``, MATLAB sparse, sparse OP4)
        and always for DMIG, Abaqus and ANSYS files. float64, or complex128
        if the file stores complex values: integer, float16 and float32 files are
        cast on reading (integers would overflow in ``(A + Aᵀ)/2``). A symmetric
        FE matrix stored as one triangle comes back whole.
    labels : list of str or None
        Only with ``with_labels=True``: one label per column, from the ``labels``
        array (``.npz``) or variable (``.mat``) or the header row (``.csv``,
        ``.txt``), or the FE file's node and component: ``"12:+X"`` ..
        ``"12:+RZ"`` for components 1..6, ``"12"`` for a scalar point (DMIG,
        Abaqus, ANSYS); None if the file has none or its format carries none
        (Matrix Market, ``.npy``, OP4).

    Raises
    ------
    SpecbasisError
        Unknown suffix; the file is missing (then also a ``FileNotFoundError``),
        damaged (FE text files: the line and card are named) or holds pickled
        Python objects (never unpickled); a symmetric FE matrix whose two
        triangles are both given and disagree, or an entry given twice; ``name``
        matches nothing, or is needed because the file holds several matrices
        (the message lists them); the matrix is not 2-D numeric, empty, or holds
        NaN/Inf (:class:`~specbasis.NonFiniteError`); the labels do not match
        the columns.

    Examples
    --------
    >>> import numpy as np, tempfile, pathlib
    >>> from specbasis.io import read_matrix, write_matrix
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "K.csv"
    >>> _ = write_matrix(path, np.array([[2.0, -1.0], [-1.0, 1.0]]), labels=["1X", "2X"])
    >>> K, labels = read_matrix(path, with_labels=True)
    >>> K.tolist(), labels
    ([[2.0, -1.0], [-1.0, 1.0]], ['1X', '2X'])
    """
    path, fmt = _format_of(path, read=True)
    _check_name(name, fmt)
    A, labels, key = _reading(path, fmt, fmt.read, name)
    what = f"path: {quoted(path)}" + ("" if key is None else f" ({key!r})")
    A = _checked_matrix(what, A)
    if sp.issparse(A):
        A.sum_duplicates()
    if labels is not None and len(labels) != A.shape[1]:
        raise ShapeError(
            f"{what}: holds {len(labels)} labels for a matrix with {A.shape[1]} columns; "
            "expected one label per column"
        )
    return (A, labels) if with_labels else A


def read_matrix_labels(path: PathLike, name: str | None = None) -> list[str] | None:
    """Read only the coordinate labels of a matrix file.

    Parameters
    ----------
    path : str or os.PathLike
        A file of one of :data:`MATRIX_FORMATS` or :data:`FE_MATRIX_FORMATS`.
    name : str, optional
        The matrix of a file holding several (FE formats), as in
        :func:`read_matrix`.

    Returns
    -------
    labels : list of str or None
        One label per column as stored, or None if the file has none (always
        None for Matrix Market ``.mtx``, ``.npy`` and OP4). Unlike
        ``read_matrix(path, with_labels=True)`` this does not read the matrix
        (FE formats excepted, whose labels come with the entries), so the count
        is not checked against its columns.

    Raises
    ------
    SpecbasisError
        As :func:`read_matrix`, for the path and the labels.
    """
    path, fmt = _format_of(path, read=True)
    _check_name(name, fmt)
    return _reading(path, fmt, fmt.read_labels, *(() if name is None else (name,)))


def carries_labels(path) -> bool:
    """Whether the format of ``path`` (from its suffix) stores coordinate labels.

    Raises
    ------
    SpecbasisError
        The suffix is not a matrix format.
    """
    return bool(_format_of(path)[1].labels)


def write_matrix(
    path: PathLike, A: MatrixLike, name: str | None = None, labels: Sequence[str] | None = None
) -> Path:
    """Write a model matrix to a file atomically; the suffix picks the format.

    Parameters
    ----------
    path : str or os.PathLike
        The target; its suffix is one of :data:`MATRIX_FORMATS`. Missing
        folders are created. The matrix goes to a temporary file beside it that
        is renamed over ``path`` only once complete, so an interrupted write
        leaves any earlier file intact and no partial one.
    A : array_like or scipy.sparse matrix/array, shape (m, n)
        Integer, real or complex, finite. Sparse input stays sparse in ``.mtx``,
        ``.npz`` and ``.mat``; the dense-only ``.npy``, ``.csv`` and ``.txt`` get
        it densified if it has at most :data:`DENSIFY_LIMIT` entries, and refuse
        it otherwise.
    name : str, optional
        Array (``.npz``, dense only) or variable (``.mat``) name; default
        ``"matrix"``. ``"labels"`` is reserved. Other formats refuse a name.
    labels : sequence of str, optional
        One label per column (coordinate), for ``.npz`` (a ``labels`` array),
        ``.mat`` (a ``labels`` cell array) and ``.csv``/``.txt`` (a quoted
        header row). Other formats refuse labels.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    SpecbasisError
        Unknown suffix; ``A`` not 2-D numeric, empty or not finite; a sparse
        ``A`` too large for a dense-only format; ``name`` or ``labels`` given
        to a format that cannot hold them, or not fitting it.

    Notes
    -----
    Values round-trip exactly: binary formats store the bits, Matrix Market
    the shortest decimal that reads back to the same float64, text files
    ``'%.17g'`` (enough digits for any float64).
    """
    path, fmt = _format_of(path)
    _check_name(name, fmt)
    A = _checked_matrix("A", A)
    labels = _checked_labels(labels, A.shape[1])
    if labels is not None and not fmt.labels:
        raise SpecbasisError(
            f"labels: a {fmt.suffix} file cannot carry labels; pass labels=None, or use a "
            f"format with labels ({', '.join(s for s, f in _FORMATS.items() if f.labels)})"
        )
    if sp.issparse(A) and not fmt.sparse:
        if A.shape[0] * A.shape[1] > DENSIFY_LIMIT:
            raise SpecbasisError(
                f"A: is sparse with shape {A.shape}; the dense-only {fmt.suffix} format would "
                f"need {A.shape[0] * A.shape[1]} entries (limit {DENSIFY_LIMIT}); use one of "
                f"{', '.join(s for s, f in _FORMATS.items() if f.sparse)}"
            )
        A = A.toarray()
    assert fmt.write is not None  # _format_of refused the read-only formats
    with atomic_path(path) as tmp:
        fmt.write(tmp, A, name, labels)
    return path
