"""NumPy ``.npy`` (one dense array) and ``.npz`` (named dense arrays, or one sparse matrix).

An ``.npz`` holds either dense arrays under names (``name`` picks one; the
default is the only array, else ``"matrix"`` or ``"A"``) or one sparse matrix
in the layout of :func:`scipy.sparse.save_npz` (arrays ``format``, ``shape``,
``data`` and ``indices``/``indptr`` or ``row``/``col``), recognised by its keys.
Either kind may carry an optional ``labels`` array of str, one per column.
Sparse matrices are written in that layout as CSR, so ``scipy.sparse.load_npz``
reads them too.

Files are always opened with ``allow_pickle=False``: a file holding Python
objects is refused before anything in it is unpickled, since unpickling runs
code chosen by whoever wrote the file.

Use :func:`specbasis.io.read_matrix` / :func:`~specbasis.io.write_matrix`; the
functions here assume validated input and write to the path given, not atomically.
"""

from __future__ import annotations

import contextlib
import math
import os
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from ..errors import ShapeError, SpecbasisError
from . import npy_block
from ._common import (
    LABELS_KEY,
    WRITE_NAME,
    MatrixFormat,
    check_npy_claim,
    check_npy_claims,
    labels_from_strings,
    npy_header,
    quoted,
    select_name,
)

#: Keys every :func:`scipy.sparse.save_npz` archive has.
SPARSE_KEYS = frozenset({"format", "shape", "data"})


_NPY_MAGIC = b"\x93NUMPY"
_ZIP_MAGIC = b"PK\x03\x04"


@contextlib.contextmanager
def refusing_pickles(path):
    """Turn numpy's allow_pickle refusal into a SpecbasisError naming the file."""
    try:
        yield
    except ValueError as exc:
        if "allow_pickle" not in str(exc) or isinstance(exc, SpecbasisError):
            raise
        with open(path, "rb") as fh:
            magic = fh.read(len(_NPY_MAGIC))
        if not magic.startswith((_NPY_MAGIC, _ZIP_MAGIC)):
            # numpy takes any file that is neither .npy nor .npz for a pickle.
            raise SpecbasisError(
                f"path: {quoted(path)} is neither an .npy array nor an .npz archive (it does "
                "not start with their signature); if it is a pickle, specbasis will not "
                "unpickle it, as that can run arbitrary code"
            ) from None
        raise SpecbasisError(
            f"path: {quoted(path)} holds pickled Python objects ({exc}); specbasis never "
            "unpickles files, as that can run arbitrary code; save a numeric array instead"
        ) from None


def load_plain(path):
    """``np.load`` of an ``.npy``/``.npz`` file, never unpickling, its size claims checked.

    The members of an ``.npz`` are read lazily: read them inside :func:`refusing_pickles`.
    """
    with open(path, "rb") as fh:
        if fh.read(len(_NPY_MAGIC)) == _NPY_MAGIC:
            fh.seek(0)
            header = npy_header(fh)
            if header is not None and header[0] in _PLAIN_VERSIONS:
                # One array: its header read once, its claim checked, then its data read
                # from where the header ends, as np.load would.
                _, shape, fortran_order, dtype = header
                check_npy_claim(path, Path(path).name, shape, dtype, os.fstat(fh.fileno()).st_size)
                return _npy_data(fh, shape, fortran_order, dtype)
    check_npy_claims(path)
    with refusing_pickles(path):
        return np.load(path, allow_pickle=False)


# Versions whose header numpy reads as the 1.0 / 2.0 layouts (3.0's is UTF-8: np.load).
_PLAIN_VERSIONS = ((1, 0), (2, 0))


def _npy_data(fh, shape, fortran_order, dtype) -> np.ndarray:
    """The samples after an .npy header, in its shape and order (:func:`numpy.load`'s)."""
    count = math.prod(shape)
    array = _into_block(fh, dtype, count)
    if array is None:
        array = np.fromfile(fh, dtype=dtype, count=count)
    if array.size != count:
        raise ValueError(f"Failed to read all data for array. Expected {shape} = {count} "
                         f"elements, could only read {array.size} elements. (file seems not "
                         "fully written?)")   # numpy's words
    if fortran_order:
        return array.reshape(shape[::-1]).transpose()
    return array.reshape(shape)


def _into_block(fh, dtype, count) -> np.ndarray | None:
    """The ``count`` samples read into the open :func:`~.npy_block.one_block`, or None."""
    if dtype.kind not in "biufc" or dtype.itemsize == 0:
        return None
    raw = npy_block.take(count * dtype.itemsize)
    if raw is None:
        return None
    got, view = 0, raw.data    # a memoryview of the bytes
    while got < raw.size:
        n = fh.readinto(view[got:])
        if not n:
            break
        got += n
    return raw[:got - got % dtype.itemsize].view(dtype)


def read_npy(path, name=None):
    """Read the single array of an ``.npy`` file.

    Returns
    -------
    A : ndarray
        The stored array, unvalidated.
    labels : None
    key : None
    """
    arr = load_plain(path)
    if isinstance(arr, np.lib.npyio.NpzFile):
        arr.close()
        raise SpecbasisError(
            f"path: {quoted(path)} is an .npz archive, not a single .npy array; "
            "rename it to .npz"
        )
    return arr, None, None


def read_npy_labels(path):
    """``.npy`` files carry no labels: always None."""
    return None


def write_npy(path, A, name=None, labels=None):
    """Write dense ``A`` (m, n) to ``path`` as ``.npy``."""
    with open(path, "wb") as fh:
        np.save(fh, A, allow_pickle=False)


def _open_npz(path):
    archive = load_plain(path)
    if not isinstance(archive, np.lib.npyio.NpzFile):
        raise SpecbasisError(
            f"path: {quoted(path)} is a single .npy array, not an .npz archive; "
            "rename it to .npy"
        )
    return archive


def _npz_labels(archive, path):
    if LABELS_KEY not in archive.files:
        return None
    with refusing_pickles(path):
        return labels_from_strings(archive[LABELS_KEY], path)


def read_npz(path, name=None):
    """Read a dense array (by name) or the sparse matrix of an ``.npz`` archive.

    Returns
    -------
    A : ndarray or scipy.sparse array
        The stored matrix, unvalidated.
    labels : list of str or None
        The ``labels`` array, if present.
    key : str or None
        The name of the dense array read; None for a sparse archive.
    """
    with _open_npz(path) as archive:
        keys = set(archive.files)
        labels = _npz_labels(archive, path)
        if SPARSE_KEYS <= keys:
            if name is not None:
                raise SpecbasisError(
                    f"name: {quoted(path)} holds one unnamed sparse matrix "
                    f"(scipy.sparse.save_npz layout), so there is no array {name!r} to "
                    "pick; pass name=None"
                )
            return _sparse(archive, path), labels, None
        key = select_name(sorted(keys - {LABELS_KEY}), name, path, "array")
        with refusing_pickles(path):
            return archive[key], labels, key


#: The index arrays of each :func:`scipy.sparse.save_npz` layout (COO: either form).
_INDEX_ARRAYS = {"csr": ("indices", "indptr"), "csc": ("indices", "indptr"),
                 "bsr": ("indices", "indptr"), "coo": ("row", "col", "coords"),
                 "dia": ("offsets",)}


def _sparse(archive, path):
    """The sparse matrix of a :func:`scipy.sparse.save_npz` archive, its index arrays checked.

    As :func:`scipy.sparse.load_npz`, from the archive already open, but refusing what
    scipy would quietly change: index arrays that are not integers (scipy truncates a
    row index 0.5 to 0) and a compressed matrix whose ``indptr`` ends short of the
    entries stored (scipy drops the entries beyond it).
    """
    with refusing_pickles(path):
        arrays = {k: archive[k] for k in archive.files if k != LABELS_KEY}
    layout = arrays["format"]
    layout = layout.item() if layout.size == 1 else None
    if isinstance(layout, bytes):
        layout = layout.decode("ascii", "replace")
    if layout not in _INDEX_ARRAYS:
        raise SpecbasisError(
            f"path: {quoted(path)} holds a sparse matrix of format {layout!r}, which specbasis "
            f"does not read; expected one of {', '.join(_INDEX_ARRAYS)}"
        )
    what = f"path: {quoted(path)}: the sparse {layout.upper()} matrix"
    for key in ("shape", *_INDEX_ARRAYS[layout]):
        if key in arrays and arrays[key].dtype.kind not in "iu":
            raise ShapeError(
                f"{what} has {key!r} of dtype {arrays[key].dtype}; expected integers (an "
                "index or size such as 0.5 would be truncated); the file is damaged"
            )
    if "shape" not in arrays or arrays["shape"].ndim != 1:
        raise ShapeError(f"{what} has no 'shape' of (rows, columns)")
    shape = tuple(int(n) for n in arrays["shape"])
    cls = getattr(sp, f"{layout}_array")
    data = arrays["data"]
    if layout in ("csr", "csc", "bsr"):
        indices, indptr = arrays["indices"], arrays["indptr"]
        flat = indptr.ndim == indices.ndim == 1 and data.ndim == (3 if layout == "bsr" else 1)
        if flat and indptr.size and {len(indices), len(data)} != {int(indptr[-1])}:
            raise ShapeError(
                f"{what} stores {len(indices):,} indices and {len(data):,} values but its "
                f"indptr ends at {int(indptr[-1]):,}; the file is damaged: expected indptr to "
                "end at the number of entries stored (else entries would be dropped)"
            )
        return cls((data, indices, indptr), shape=shape)
    if layout == "dia":
        return cls((data, arrays["offsets"]), shape=shape)
    if "coords" in arrays:
        return cls((data, tuple(arrays["coords"])), shape=shape)
    return cls((data, (arrays["row"], arrays["col"])), shape=shape)


def read_npz_labels(path):
    """The ``labels`` array of an ``.npz`` archive as a list of str, or None."""
    with _open_npz(path) as archive:
        return _npz_labels(archive, path)


def write_npz(path, A, name=None, labels=None):
    """Write ``A`` (m, n) to ``path`` as a compressed ``.npz``.

    Dense ``A`` is stored under ``name`` (default ``"matrix"``); sparse ``A`` in
    the :func:`scipy.sparse.save_npz` CSR layout, which has no name.
    """
    if sp.issparse(A):
        if name is not None:
            raise SpecbasisError(
                f"name: a sparse matrix is written to .npz in the scipy.sparse.save_npz "
                f"layout, which holds one unnamed matrix; got name={name!r}, expected None"
            )
        # The layout of scipy.sparse.save_npz, written here so labels can sit beside it.
        arrays = {
            "format": np.array("csr".encode("ascii")),
            "shape": np.array(A.shape),
            "data": A.data,
            "indices": A.indices,
            "indptr": A.indptr,
            "_is_array": np.array(True),
        }
    else:
        key = WRITE_NAME if name is None else name
        if key == LABELS_KEY or not key:
            raise SpecbasisError(
                f"name: {key!r} cannot name the matrix ({LABELS_KEY!r} is reserved for the "
                "labels); expected another non-empty string"
            )
        arrays = {key: A}
    if labels is not None:
        arrays[LABELS_KEY] = np.array(labels, dtype=str)
    with open(path, "wb") as fh:
        np.savez_compressed(fh, **arrays)


FORMATS = (
    MatrixFormat(
        ".npy", "NumPy array (dense, no labels)", read_npy, read_npy_labels, write_npy,
        named=False, labels=False, sparse=False,
    ),
    MatrixFormat(
        ".npz",
        "NumPy archive (dense arrays by name, or a scipy.sparse.save_npz matrix; labels)",
        read_npz, read_npz_labels, write_npz, named=True, labels=True, sparse=True,
    ),
)
