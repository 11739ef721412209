"""Matrix Market ``.mtx`` files, through :func:`scipy.io.mmread` / :func:`scipy.io.mmwrite`.

Abaqus writes its matrices (``*MATRIX OUTPUT``) to ``.mtx`` files too, in another
text format: a file whose first line is not the ``%%MatrixMarket`` banner but an
Abaqus entry is read by :mod:`.abaqus` (told by content, the suffix being the same).

A ``coordinate`` file is read as a sparse CSR matrix, an ``array`` file as a dense
one; writing keeps the kind of the input. scipy picks symmetric (or hermitian,
skew-symmetric) storage when the matrix is exactly so, which halves the file and
reads back to the same matrix. Values are written in the shortest form that
reads back to the same float64, so they round-trip exactly — except that scipy's
reader (fast_matrix_market, scipy 1.17) turns a stored ``-0`` into ``+0``, equal
but without the sign bit. The format has no names and no labels.

Use :func:`specbasis.io.read_matrix` / :func:`~specbasis.io.write_matrix`; the
functions here assume validated input and write to the path given, not atomically.
"""

from __future__ import annotations

import os

import scipy.io as sio

from ..budget import check_memory
from ..errors import SpecbasisError
from . import abaqus
from ._common import MatrixFormat, check_text_memory, quoted

try:  # scipy's pure-Python Matrix Market reader (private, present in scipy 1.11-1.17)
    from scipy.io._mmio import mmread as _mmread
except ImportError:  # pragma: no cover - a future scipy without it
    _mmread = sio.mmread


def _is_abaqus(path) -> bool:
    """No Matrix Market banner, and the first entry reads as Abaqus matrix text."""
    with open(path, "rb") as fh:
        head = fh.read(4096)
    banner = head.lstrip()[:14].lower() == b"%%matrixmarket"
    return not banner and abaqus.looks_like_abaqus(head)


def read_mtx(path, name=None):
    """Read a Matrix Market file, or an Abaqus matrix file of the same suffix.

    Returns
    -------
    A : ndarray or scipy.sparse array, shape (m, n)
        The stored matrix, unvalidated (sparse for a ``coordinate`` file and
        for Abaqus files).
    labels : list of str or None
        None for Matrix Market; ``"node:+X"`` ... for Abaqus files.
    key : None
    """
    if _is_abaqus(path):
        return abaqus.read_abaqus(path)
    # scipy's fast C++ reader can crash the interpreter on a malformed body and allocates
    # what the size line claims, and the pure-Python one loops forever on a file without a
    # size line: check the header here, then read with the pure-Python reader, which raises.
    layout, claimed, shape, itemsize = _header(path)
    size = os.path.getsize(path)
    if claimed > size // 2 + 1:
        raise SpecbasisError(
            f"path: {quoted(path)}: the size line claims {claimed:,} values but the file has "
            f"only {size:,} bytes; the file is damaged"
        )
    # What the reader and the CSR conversion after it hold at once: a dense array, or the
    # coordinate triplets twice (COO, CSR) and the CSR row pointer of m + 1 entries.
    if layout == "coordinate":
        needed = 2 * claimed * (16 + itemsize) + (shape[0] + 1) * 8
    else:
        needed = shape[0] * shape[1] * itemsize
    check_memory(needed, f"path: {quoted(path)}: the size line's {layout} matrix of "
                 f"{shape[0]:,} x {shape[1]:,}" + (f" with {claimed:,} entries"
                                                    if layout == "coordinate" else ""),
                 "check the size line (rows, columns" + (", entries)" if layout ==
                                                          "coordinate" else ")"))
    check_text_memory(path, "Matrix Market")
    return _mmread(str(path)), None, None


#: Bytes per value of each Matrix Market field, as read (integers and patterns as float64).
_ITEMSIZE = {b"real": 8, b"double": 8, b"integer": 8, b"pattern": 8, b"complex": 16}


def _header(path) -> tuple[str, int, tuple[int, int], int]:
    """``(layout, stored values, (rows, columns), bytes per value)`` from the header, or raise."""
    with open(path, "rb") as fh:
        banner = fh.readline().split()
        if len(banner) < 5 or banner[0].lower() != b"%%matrixmarket":
            raise SpecbasisError(
                f"path: {quoted(path)} has no Matrix Market banner line (and is not Abaqus "
                "matrix text either: 'row node, row dof, column node, column dof, value')"
            )
        layout = banner[2].lower().decode("ascii", "replace")
        for line in fh:
            if line.strip() and not line.lstrip().startswith(b"%"):
                break
        else:
            raise SpecbasisError(f"path: {quoted(path)} ends before its size line")
    try:
        sizes = [int(v) for v in line.split()]
    except ValueError:
        raise SpecbasisError(f"path: {quoted(path)}: bad size line {line[:80]!r}") from None
    want = 3 if layout == "coordinate" else 2
    if len(sizes) != want or min(sizes) < 0:
        raise SpecbasisError(f"path: {quoted(path)}: bad size line {line[:80]!r}")
    shape = (sizes[0], sizes[1])
    itemsize = _ITEMSIZE.get(banner[3].lower(), 16)
    if layout == "coordinate":
        return layout, sizes[2], shape, itemsize
    # A symmetric array stores one triangle only (skew-symmetric: without the diagonal).
    symmetry = banner[4].lower()
    n = sizes[0]
    if symmetry in (b"symmetric", b"hermitian"):
        return layout, n * (n + 1) // 2, shape, itemsize
    if symmetry == b"skew-symmetric":
        return layout, n * (n - 1) // 2, shape, itemsize
    return layout, sizes[0] * sizes[1], shape, itemsize


def read_mtx_labels(path):
    """Matrix Market files carry no labels: None; Abaqus files carry node:dof labels."""
    return abaqus.read_abaqus(path)[1] if _is_abaqus(path) else None


def write_mtx(path, A, name=None, labels=None):
    """Write ``A`` (m, n), dense (``array``) or sparse (``coordinate``), to ``path``.

    ``path`` must end in ``.mtx``, else scipy appends that suffix.
    """
    sio.mmwrite(str(path), A, comment=" written by specbasis")


FORMATS = (
    MatrixFormat(
        ".mtx", "Matrix Market (dense array or sparse coordinate, no labels); read: also "
        "Abaqus matrix text (labelled node:dof, sparse)",
        read_mtx, read_mtx_labels, write_mtx, named=False, labels=False, sparse=True,
    ),
)
