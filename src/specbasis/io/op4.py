"""Nastran OUTPUT4 (``.op4``) matrices: ASCII and binary, dense and sparse, read here.

An OP4 file holds one or more matrices, each a header (NCOL, NROW, NFORM, NTYPE,
NAME and, in ASCII files, the Fortran format of the values such as ``1P,3E23.16``)
and column records (ICOL, IROW, NW, then the values), ended by a record with
ICOL = NCOL + 1 (MSC Nastran DMAP Programmer's Guide, OUTPUT4). In the dense form
IROW is the first row given; in the sparse form IROW is 0 and the column holds
strings, each a header (one word IS = IROW + 65536 (L + 1), or two words L + 1,
IROW for "BIGMAT" files, whose NROW is negative) and L words of values. NTYPE
1..4 is real single, real double, complex single, complex double.

Written by this reader's own code, not pyNastran's: pyNastran 1.4 needs
numpy < 2 and so cannot be an optional dependency of this package, and the
format is small. OP4 files carry no grid numbers, so no labels: pair an OP4 with
a labelled format, or give coordinates by index. Binary files with 64-bit words
(``-i8`` Nastran builds) are refused.
"""

from __future__ import annotations

import re
from typing import Literal

import numpy as np

from ..errors import SpecbasisError
from ._common import MatrixFormat, check_fe_order, check_text_memory, quoted, select_name

__all__ = ["read_op4", "read_op4_names"]

_DTYPES = {1: np.float32, 2: np.float64, 3: np.float32, 4: np.float64}
_FORMS = {1: "square", 2: "rectangular", 4: "lower triangular", 5: "upper triangular",
          6: "symmetric"}
_FIELD = re.compile(r"(\d*)\s*[EDG](\d+)\.(\d+)", re.IGNORECASE)
_VALUE_LINE = re.compile(r"^[\s0-9.EeDd+-]*\.[\s0-9.EeDd+-]*$")
_DENSE_LIMIT = 4_000_000  # entries: larger dense-form matrices are kept sparse


class _Matrix:
    """One matrix as read: header, and entries (rows, cols, values) gathered by column."""

    def __init__(self, name, ncol, nrow, form, ntype, where):
        self.name, self.ncol, self.nrow, self.form, self.ntype = name, ncol, nrow, form, ntype
        self.where = where  # "line 12" (ASCII) or "byte 480" (binary), of the header
        self.rows, self.cols, self.values = [], [], []
        self.sparse = False
        self.nw_rule: str | None = None  # what an ASCII record's NW counts (see _flush)

    def add(self, icol: int, irow: int, values: np.ndarray) -> None:
        self.rows.append(np.arange(irow - 1, irow - 1 + values.size))
        self.cols.append(np.full(values.size, icol - 1))
        self.values.append(values)


def _error(path, where: str, message: str) -> SpecbasisError:
    return SpecbasisError(f"path: {quoted(path)}: {where}: {message}")


# ---------------------------------------------------------------- ASCII


def _ascii_header(path, line: int, text: str) -> tuple[_Matrix, int | None, bool]:
    try:
        ncol, nrow, form, ntype = (int(text[k: k + 8]) for k in range(0, 32, 8))
    except ValueError:
        raise _error(path, f"line {line}", f"{text[:60]!r} is not an OP4 header "
                     "(NCOL, NROW, NFORM, NTYPE as 4I8, then the name)") from None
    field = _FIELD.search(text[40:])
    matrix = _Matrix(text[32:40].strip().upper(), ncol, abs(nrow), form, ntype, f"line {line}")
    return matrix, int(field[2]) if field else None, nrow < 0 or nrow > 65535


def _values(path, line: int, text: str, width: int | None) -> np.ndarray:
    """The numbers of a value line: fixed fields of the header's width, else by pattern."""
    text = text.rstrip()
    words = ([text[k: k + width] for k in range(0, len(text), width)] if width
             else re.findall(r"[+-]?\d*\.\d*(?:[EeDd][+-]?\d+)?", text))
    try:
        return np.array([float(w.upper().replace("D", "E")) for w in words])
    except ValueError:
        raise _error(path, f"line {line}", f"{text[:80]!r} is not a line of values") from None


def _flush(path, line: int, matrix: _Matrix, icol: int, irow: int, pending: list,
           record: tuple[int, int] | None = None) -> None:
    """Add the values gathered since the last record header to ``matrix``.

    ``record``, for a dense column record, is ``(its line, NW)``: the numbers read must
    be the NW words it states (2 per double; writers also give the count of numbers or
    of values there, as pyNastran does), else a line of values was lost or added.
    """
    if record is not None and icol <= matrix.ncol:
        numbers = sum(v.size for v in pending)
        words = numbers * (2 if matrix.ntype in (2, 4) else 1)
        counts = {"words": words, "numbers": numbers,
                  "values": numbers // 2 if matrix.ntype in (3, 4) else numbers}
        at, nw = record
        # One writer keeps one convention: the first record fixes it for the matrix (so
        # that a column of doubles missing half its values does not pass as words).
        rules = [r for r in counts if counts[r] == nw and matrix.nw_rule in (None, r)]
        if not rules:
            raise _error(path, f"line {at}", f"column {icol}: the record states NW = {nw} "
                         f"words but {numbers} number(s) follow it ({words} words); a line "
                         "of values is missing or extra: the file is damaged")
        matrix.nw_rule = rules[0]
    if not pending:
        return
    v = np.concatenate(pending)
    pending.clear()
    if matrix.ntype in (3, 4):
        if v.size % 2:
            raise _error(path, f"line {line}", "a complex column has an odd number of "
                         "values; expected real, imaginary pairs")
        v = v[0::2] + 1j * v[1::2]
    matrix.add(icol, irow, v)


def _ascii_matrix(path, lines: list[str], k: int) -> tuple[_Matrix, int]:
    """The matrix whose header is ``lines[k]``, and the index of the line after it."""
    matrix, width, big = _ascii_header(path, k + 1, lines[k])
    k += 1
    icol = irow = 0
    pending: list[np.ndarray] = []
    record: tuple[int, int] | None = None  # (line, NW) of the dense record being read
    while k < len(lines):
        text = lines[k]
        if _VALUE_LINE.match(text):
            if icol == 0:
                raise _error(path, f"line {k + 1}", "values before any column record")
            if icol <= matrix.ncol:  # the closing record's dummy value is skipped
                pending.append(_values(path, k + 1, text, width))
            k += 1
            continue
        words = text.split()
        if not words:
            k += 1
            continue
        if len(words) > 3 or not all(re.fullmatch(r"[+-]?\d+", w) for w in words):
            if icol > matrix.ncol:
                break  # the next matrix's header
            raise _error(path, f"line {k + 1}", f"{text[:80]!r} is neither a column record "
                         "(ICOL IROW NW), a string header nor values")
        _flush(path, k, matrix, icol, irow, pending, record)
        record = None
        ints = [int(w) for w in words]
        if len(ints) == 3:
            if icol > matrix.ncol:
                break
            icol, irow = ints[0], ints[1]
            matrix.sparse |= irow == 0
            if irow > 0:
                record = (k + 1, ints[2])
        elif icol == 0 or not matrix.sparse:
            raise _error(path, f"line {k + 1}", "a string header outside a sparse column")
        elif len(ints) == 1 and not big:
            irow = ints[0] % 65536  # IS = IROW + 65536 (L + 1)
        else:
            irow = ints[-1]  # BIGMAT: L + 1, IROW
        k += 1
    if icol <= matrix.ncol:  # said first: the last column is short because the file is
        raise _error(path, f"matrix {matrix.name!r} ({matrix.where})",
                     "ends without its closing record (ICOL = NCOL + 1); the file is cut short")
    _flush(path, k, matrix, icol, irow, pending, record)
    return matrix, k


def _read_ascii(path) -> list[_Matrix]:
    check_text_memory(path, "OP4")
    with open(path, encoding="latin-1") as fh:
        lines = fh.read().splitlines()
    matrices: list[_Matrix] = []
    k = 0
    while k < len(lines):
        if lines[k].strip():
            matrix, k = _ascii_matrix(path, lines, k)
            matrices.append(matrix)
        else:
            k += 1
    return matrices


# ---------------------------------------------------------------- binary


def _records(path, data: bytes, endian: str):
    """Yield ``(offset, payload)`` of each Fortran unformatted record."""
    pos, size = 0, len(data)
    while pos < size:
        if pos + 4 > size:
            raise _error(path, f"byte {pos}", "the file ends inside a record marker")
        length = int(np.frombuffer(data, dtype=f"{endian}i4", count=1, offset=pos)[0])
        end = pos + 4 + length
        if length < 0 or end + 4 > size:
            raise _error(path, f"byte {pos}", f"a record of {length} bytes does not fit the "
                         "file; the file is cut short or damaged")
        tail = int(np.frombuffer(data, dtype=f"{endian}i4", count=1, offset=end)[0])
        if tail != length:
            raise _error(path, f"byte {pos}", f"record markers {length} and {tail} differ; "
                         "the file is damaged")
        yield pos, data[pos + 4: end]
        pos = end + 4


def _read_binary(path, data: bytes, endian: Literal["<", ">"]) -> list[_Matrix]:
    matrices: list[_Matrix] = []
    matrix = None
    for pos, rec in _records(path, data, endian):
        if matrix is None:
            if len(rec) != 24:
                raise _error(path, f"byte {pos}", f"expected a 24-byte matrix header, got "
                             f"{len(rec)} bytes")
            ncol, nrow, form, ntype = (int(v) for v in np.frombuffer(rec[:16], f"{endian}i4"))
            name = rec[16:24].decode("latin-1").strip().upper()
            matrix = _Matrix(name, ncol, abs(nrow), form, ntype, f"byte {pos}")
            big = nrow < 0 or nrow > 65535
            if ntype not in _DTYPES:
                raise _error(path, f"matrix {name!r} (byte {pos})", f"NTYPE {ntype}; "
                             "expected 1-4 (real or complex, single or double)")
            item = np.dtype(_DTYPES[ntype]).newbyteorder(endian)
            per = 2 if ntype in (3, 4) else 1
            continue
        if len(rec) < 12:
            raise _error(path, f"byte {pos}", "a column record shorter than ICOL, IROW, NW")
        icol, irow, nw = (int(v) for v in np.frombuffer(rec[:12], f"{endian}i4"))
        if icol > matrix.ncol:
            matrices.append(matrix)
            matrix = None
            continue
        # The record is the format's unit: ICOL, IROW, NW and exactly NW words. A record
        # holding more or fewer words than NW says is damaged (trusting NW would drop
        # values, trusting the record would shift the strings).
        if nw < 0 or len(rec) != 12 + 4 * nw:
            raise _error(path, f"byte {pos}", f"column {icol}: the record holds "
                         f"{(len(rec) - 12) / 4:g} words after ICOL, IROW, NW but NW is {nw}; "
                         "the file is damaged")
        body = rec[12:]
        if irow > 0 and nw % (item.itemsize * per // 4):
            raise _error(path, f"byte {pos}", f"column {icol}: NW = {nw} words is not a "
                         f"whole number of {item.itemsize * per // 4}-word values; the file "
                         "is damaged")
        if irow > 0:  # dense: the values from row IROW on
            matrix.add(icol, irow, _pairs(np.frombuffer(body, item), per))
            continue
        matrix.sparse = True
        at = 0
        while at < len(body):
            head = np.frombuffer(body, f"{endian}i4", count=2 if big else 1, offset=at)
            if big:
                words, row = int(head[0]) - 1, int(head[1])
            else:
                words = int(head[0]) // 65536 - 1
                row = int(head[0]) - 65536 * (words + 1)
            at += 4 * head.size
            if words < 0 or at + 4 * words > len(body) or row < 1:
                raise _error(path, f"byte {pos}", f"column {icol}: a damaged string header")
            matrix.add(icol, row, _pairs(np.frombuffer(body, item, count=4 * words //
                                                       item.itemsize, offset=at), per))
            at += 4 * words
    if matrix is not None:
        raise _error(path, f"matrix {matrix.name!r} ({matrix.where})",
                     "ends without its closing record; the file is cut short")
    return matrices


def _pairs(v: np.ndarray, per: int) -> np.ndarray:
    v = v.astype(np.float64)
    return v[0::2] + 1j * v[1::2] if per == 2 else v


# ---------------------------------------------------------------- both


def _matrices(path) -> list[_Matrix]:
    with open(path, "rb") as fh:
        data = fh.read()
    endian: Literal["<", ">"]
    for endian in ("<", ">"):
        if len(data) >= 4 and int(np.frombuffer(data[:4], f"{endian}i4")[0]) == 24:
            return _read_binary(path, data, endian)
    if len(data) >= 8 and int(np.frombuffer(data[:8], "<i8")[0]) in (48, 24) or (
            len(data) >= 8 and int(np.frombuffer(data[:8], ">i8")[0]) in (48, 24)):
        raise SpecbasisError(f"path: {quoted(path)}: a binary OP4 with 64-bit words; write "
                             "it with 32-bit words or as ASCII (OUTPUT4 FORMATTED)")
    if b"\0" in data[:512]:
        raise SpecbasisError(f"path: {quoted(path)} is binary but not an OP4 file")
    return _read_ascii(path)


def read_op4_names(path) -> list[str]:
    """Names of the matrices in an OP4 file, in file order."""
    return [m.name for m in _matrices(path)]


def read_op4(path, name=None):
    """Read one matrix of an OP4 file (ASCII or binary, dense or sparse).

    Returns
    -------
    A : ndarray or scipy.sparse.csr_array, shape (NROW, NCOL)
        float64 or complex128. Sparse when the file stores it sparse or it has
        more than 4e6 entries; dense otherwise. A symmetric (NFORM 6) matrix
        stored as one triangle is mirrored.
    labels : None
        OP4 files carry no grid numbers.
    key : str
        The matrix's name.

    Raises
    ------
    SpecbasisError
        A damaged file (the line or byte is named; a binary column record
        holding other than its NW words), an unknown NTYPE or NFORM, entries
        outside NROW x NCOL, a symmetric matrix that is not; ``name`` matching
        none, or missing when the file holds several.
    MemoryBudgetError
        NROW x NCOL beyond ``SPECBASIS_MAX_BYTES``: the reader's index
        pointers and what a model of that order takes to condense
        (:func:`~specbasis.io._common.check_fe_order`), checked before
        allocating.
    """
    import scipy.sparse as sp

    matrices = _matrices(path)
    names = [m.name for m in matrices]
    if len(set(names)) < len(names):
        raise SpecbasisError(f"path: {quoted(path)} holds several matrices called "
                             f"{sorted({n for n in names if names.count(n) > 1})}")
    key = select_name(names, None if name is None else name.upper(), path, "OP4 name")
    m = matrices[names.index(key)]
    where = f"matrix {key!r} (header at {m.where})"
    if m.ntype not in _DTYPES or m.form not in _FORMS or m.ncol < 1 or m.nrow < 1:
        raise _error(path, where, f"NCOL {m.ncol}, NROW {m.nrow}, NFORM {m.form}, NTYPE "
                     f"{m.ntype}; expected sizes >= 1, NTYPE 1-4 and NFORM one of "
                     f"{', '.join(f'{k} ({v})' for k, v in _FORMS.items())}")
    rows, cols, values = (np.concatenate(v) if v else np.zeros(0)
                          for v in (m.rows, m.cols, m.values))
    rows, cols = rows.astype(np.int64), cols.astype(np.int64)
    if rows.size and (rows.max() >= m.nrow or cols.max() >= m.ncol):
        raise _error(path, where, f"an entry beyond its {m.nrow} x {m.ncol} size")
    dtype = complex if m.ntype in (3, 4) else float
    # The header's NROW x NCOL, not the file's size, sizes the index pointers (and what
    # condensing a model of that order takes): a few bytes may claim 1e8 rows.
    dense = not m.sparse and m.nrow * m.ncol <= _DENSE_LIMIT   # handed over as an array
    check_fe_order(m.nrow, m.ncol, rows.size, f"path: {quoted(path)}: OP4 {where}",
                   itemsize=np.dtype(dtype).itemsize, dense=dense)
    A = sp.csr_array(sp.coo_array((values.astype(dtype), (rows, cols)), shape=(m.nrow, m.ncol)))
    A.eliminate_zeros()
    if m.form == 6:
        A = _symmetric(path, where, A)
    if dense:
        return A.toarray(), None, key
    return A, None, key


def _symmetric(path, where, A):
    import scipy.sparse as sp

    if A.shape[0] != A.shape[1]:
        raise _error(path, where, f"symmetric (NFORM 6) but {A.shape[0]} x {A.shape[1]}")
    lower, upper = sp.tril(A, k=-1), sp.triu(A, k=1)
    if lower.nnz == 0 or upper.nnz == 0:  # one triangle stored: mirror it
        return sp.csr_array(A + (lower if upper.nnz == 0 else upper).T)
    gap = abs(A - A.T).max()
    if gap > 1e-9 * abs(A).max():
        raise _error(path, where, f"symmetric (NFORM 6) but A - A^T reaches {gap:.3g}")
    return A


def _no_labels(path, name=None):
    return None


FORMATS = (
    MatrixFormat(".op4", "Nastran OUTPUT4 (ASCII or binary; named, no labels)",
                 read_op4, _no_labels, None, named=True, labels=False, sparse=True),
)
