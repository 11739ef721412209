"""What the format modules share: the format record, name selection, label decoding."""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

import numpy as np

from ..budget import check_memory, check_ratio, memory_budget
from ..errors import EmptyDataError, ShapeError, SpecbasisError
from ..labels import label

#: Names tried, in this order, when a file holds several arrays and ``name`` is None.
DEFAULT_NAMES = ("matrix", "A")
#: Name under which a matrix is written when ``name`` is None.
WRITE_NAME = "matrix"
#: Reserved array / variable name of the coordinate labels in .npz and .mat files.
LABELS_KEY = "labels"


@dataclass(frozen=True)
class MatrixFormat:
    """One file format: its suffix, what it can hold, and its reader and writer.

    ``read(path, name) -> (A, labels, key)`` returns the raw matrix (dense or
    sparse, not yet validated), its labels (list of str or None) and the name it
    was stored under (None for formats without names). ``read_labels(path)``
    returns the labels alone. ``write(path, A, name, labels)`` writes validated
    input to ``path`` as given; :func:`specbasis.io.write_matrix` makes it atomic.
    """

    suffix: str
    description: str
    read: Callable
    read_labels: Callable
    write: Callable | None  # None: a format read only
    named: bool  # holds several named arrays; ``name`` selects one
    labels: bool  # carries coordinate labels
    sparse: bool  # keeps sparse matrices sparse


def quoted(path) -> str:
    """The path as it appears in messages."""
    return f"'{path}'"


def listing(names: Sequence[str]) -> str:
    return ", ".join(repr(n) for n in names) if names else "nothing"


def select_name(names: Sequence[str], name: str | None, path, kind: str) -> str:
    """Pick the array called ``name`` among ``names``, or the default one.

    Without ``name``: the only candidate, else exactly one of
    :data:`DEFAULT_NAMES`, else an error listing the candidates.
    """
    names = sorted(names)
    if name is not None:
        if name in names:
            return name
        raise SpecbasisError(
            f"name: no {kind} {name!r} in {quoted(path)}; it holds {listing(names)}"
        )
    if len(names) == 1:
        return names[0]
    if not names:
        raise SpecbasisError(f"path: {quoted(path)} holds no matrix ({kind}s: nothing)")
    defaults = [n for n in DEFAULT_NAMES if n in names]
    if len(defaults) == 1:
        return defaults[0]
    raise SpecbasisError(
        f"name: {quoted(path)} holds {len(names)} {kind}s ({listing(names)}); "
        f"pass name= to pick one"
    )


def labels_from_strings(arr: np.ndarray, path, strip: bool = False) -> list[str]:
    """Decode an array of str (or UTF-8 bytes) into a list of labels."""
    if arr.dtype.kind == "S":
        labels = [bytes(b).decode("utf-8") for b in arr.ravel()]
    elif arr.dtype.kind == "U":
        labels = [str(s) for s in arr.ravel()]
    else:
        raise ShapeError(
            f"path: {quoted(path)} has a {LABELS_KEY!r} entry of dtype {arr.dtype} and shape "
            f"{arr.shape}; expected strings, one label per column"
        )
    return [s.rstrip() for s in labels] if strip else labels


def npy_header(fh) -> tuple[tuple[int, int], tuple, bool, np.dtype] | None:
    """``(version, shape, fortran_order, dtype)`` of the .npy header at the file position.

    None if it is not one numpy reads as an array without pickles (a damaged header or
    an object dtype: np.load reports it). The file is left at the first data byte.
    """
    fmt = np.lib.format
    try:
        version = fmt.read_magic(fh)
        start = fh.tell()
        parsed = _canonical_header(fh, version)
        if parsed is None:
            fh.seek(start)
            read = fmt.read_array_header_1_0 if version[0] == 1 else fmt.read_array_header_2_0
            parsed = read(fh)
        shape, fortran_order, dtype = parsed
    except Exception:  # a damaged header: np.load reports it
        return None
    if dtype.hasobject:
        return None  # refused by allow_pickle=False
    return version, shape, fortran_order, dtype


# The header as numpy writes it: its dict in this order and spelling, padded with blanks
# to a newline. A shape is "()", "(5,)" or "(6, 25600)" (no leading zeros: Python
# refuses "06"), a descr one simple type string.
_CANONICAL = re.compile(
    r"\{'descr': '([<>|=]?[A-Za-z]\d*)', 'fortran_order': (True|False), "
    r"'shape': \((|(?:0|[1-9]\d*),|(?:0|[1-9]\d*)(?:, (?:0|[1-9]\d*))+)\), \} *\n")
# numpy's own limit on a header's length (np.load's max_header_size).
_MAX_HEADER = 10_000


def _canonical_header(fh, version) -> tuple[tuple, bool, np.dtype] | None:
    """``(shape, fortran_order, dtype)`` of a header as numpy writes it, else None.

    What numpy's parser (a Python literal's evaluation, ~60 us) gives for the headers
    it writes, in a regular expression; any other header (None, the file position then
    undefined) is for numpy's parser to judge.
    """
    if version not in ((1, 0), (2, 0)):
        return None
    size = 2 if version == (1, 0) else 4
    length = int.from_bytes(fh.read(size), "little")
    if length > _MAX_HEADER:
        return None
    found = _CANONICAL.fullmatch(fh.read(length).decode("latin1"))
    if found is None:
        return None
    descr, fortran, shape = found.groups()
    return (tuple(int(n) for n in shape.replace(",", " ").split()), fortran == "True",
            np.dtype(descr))


def _npy_header(fh) -> tuple[tuple, np.dtype] | None:
    """``(shape, dtype)`` of the .npy header at the file position (None if it is not one)."""
    header = npy_header(fh)
    return None if header is None else (header[1], header[3])


def _member_header(zf, info) -> tuple[tuple, np.dtype] | None:
    """:func:`_npy_header` of a zip member np.load would read as an array, else None."""
    try:
        with zf.open(info) as fh:
            if fh.read(6) != b"\x93NUMPY":
                return None
            fh.seek(0)
            return _npy_header(fh)
    except Exception:  # one damaged member (np.load reports it) hides none of the others
        return None


def check_npy_claims(path) -> None:
    """Refuse an .npy file, or an .npz member, that would allocate more than is sensible.

    np.load allocates what the header says before reading, so a damaged or hostile
    header could ask for terabytes: the claim must not exceed the data stored (the
    member's inflated size, for an .npz), nor the memory budget
    (:func:`specbasis.budget.check_memory`), and a compressed member must not inflate
    like a decompression bomb (:func:`specbasis.budget.check_ratio`).
    """
    import zipfile

    path = Path(path)
    with open(path, "rb") as fh:
        magic = fh.read(6)
        if magic == b"\x93NUMPY":
            fh.seek(0)
            header = _npy_header(fh)
            size = path.stat().st_size
            members = [(path.name, header, size, size)]
    if magic[:4] == b"PK\x03\x04":
        try:
            with zipfile.ZipFile(path) as zf:
                # np.load reads any member that starts with the magic as an array, whatever
                # its name, and any other member whole as bytes: every one is checked.
                members = [(info.filename, _member_header(zf, info), info.file_size,
                            info.compress_size) for info in zf.infolist()]
        except Exception:  # a damaged archive: np.load reports it
            return
    elif magic != b"\x93NUMPY":
        return
    for name, header, stored, compressed in members:
        if stored != compressed:  # stored whole (an .npy, a member not deflated): ratio 1
            check_ratio(stored, compressed, f"path: {quoted(path)}: array {name!r}")
        if header is not None:
            check_npy_claim(path, name, *header, stored)


def check_npy_claim(path, name: str, shape: tuple, dtype: np.dtype, stored: int) -> None:
    """Refuse an array header claiming more bytes than ``stored`` or than the budget.

    Parameters
    ----------
    path : str or os.PathLike
        The file, for the message.
    name : str
        The array's name in it (the file's name for an .npy).
    shape, dtype
        What its header says.
    stored : int
        Bytes the file (or .npz member, inflated) holds.
    """
    import math

    claimed = math.prod(shape) * dtype.itemsize
    if claimed > stored:
        raise SpecbasisError(
            f"path: {quoted(path)}: array {name!r} claims {claimed:,} bytes of data but "
            f"the file holds only {stored:,}; the file is damaged"
        )
    if claimed > memory_budget():   # the message only for a refusal (~10 us a file)
        check_memory(claimed, f"path: {quoted(path)}: array {name!r} of shape "
                     f"{tuple(shape)} and dtype {dtype}")


#: Bytes of memory per byte of file that the text parsers use at their peak (Python
#: strings and lists of fields before the arrays; measured about 3-5x for CSV and UFF).
TEXT_FACTOR = 6


def check_text_memory(path, kind: str, factor: int = TEXT_FACTOR) -> None:
    """Refuse a text file whose parsing would need more than the memory budget.

    Text is parsed in memory (lines, then fields, then arrays), so the peak is a
    multiple ``factor`` of the file's size; checked before the file is opened.
    """
    try:
        size = Path(path).stat().st_size
    except OSError:
        return  # the reader reports a missing file
    check_memory(size * factor, f"path: {quoted(path)}: reading this {kind} file of "
                 f"{size:,} bytes", "split the file, or keep only the data you need in it")


Fmt = TypeVar("Fmt")


def check_input_file(path: Path, not_found, what: str) -> None:
    """Refuse a missing file (``not_found``, a SpecbasisError and FileNotFoundError), a
    folder, and an empty file, naming ``what`` was expected (``"an FRF file"``)."""
    try:
        open(path, "rb").close()
    except FileNotFoundError as exc:
        raise not_found(f"path: no {what.split(' ', 1)[1]} there ({exc})") from None
    except IsADirectoryError as exc:
        raise SpecbasisError(f"path: is a folder, expected {what} ({exc})") from None
    if path.stat().st_size == 0:
        raise EmptyDataError(f"path: {quoted(path)} is empty (0 bytes); expected {what}")


def format_of(path, formats: dict[str, Fmt], what: str, suffixes) -> tuple[Path, Fmt]:
    """``(Path(path), formats[suffix])``, or a SpecbasisError naming the path and suffixes.

    ``what`` names the kind of file in the message ("matrix", "FRF").
    """
    try:
        path = Path(path)
    except TypeError:
        raise SpecbasisError(
            f"path: expected a file path (str or os.PathLike), got {type(path).__name__}"
        ) from None
    fmt = formats.get(path.suffix.lower())
    if fmt is None:
        raise SpecbasisError(
            f"path: {quoted(path)} has suffix {path.suffix!r}, which names no {what} format; "
            f"expected one of {', '.join(suffixes)}"
        )
    return path, fmt


# ---------------------------------------------------------------- finite-element matrices
# Nastran DMIG, Abaqus matrix text and ANSYS .full files name each coordinate by a node and a
# component (1..6 = X, Y, Z, RX, RY, RZ; 0 = a scalar point). The readers turn their
# entries into arrays and leave the assembly to these helpers, so that every FE format
# orders, labels, mirrors and checks its triangles alike.

#: Relative difference above which the two triangles of a symmetric matrix disagree.
#: Values printed with 16 digits read back within ~1e-16; 1e-9 leaves room for writers
#: that print fewer digits, and still catches a wrong entry.
TRIANGLE_RTOL = 1e-9


#: Largest magnitude of a node number :func:`fe_keys` takes: ``node * 8 + component`` must
#: stay within int64 (2**63), so that no two coordinates share a key or get another's label.
MAX_FE_NODE = 2**59


def fe_keys(nodes: np.ndarray, components: np.ndarray) -> np.ndarray:
    """One int64 sort key per (node, component): node-major, component 0..6 within a node.

    Node numbers beyond :data:`MAX_FE_NODE` in magnitude raise ``OverflowError``: the
    readers refuse them before (each format has a smaller limit of its own).
    """
    nodes = np.asarray(nodes, dtype=np.int64)
    if nodes.size and int(np.abs(nodes).max()) > MAX_FE_NODE:
        raise OverflowError(f"node number {int(np.abs(nodes).max())} beyond {MAX_FE_NODE}")
    return nodes * 8 + np.asarray(components, dtype=np.int64)


class AxisLabels(list):
    """The column labels of a matrix whose rows are other coordinates (``.rows``).

    A list of one label per column, as every reader returns, with the row labels
    beside: a rectangular Nastran DMIG (IFO 2 or 9) couples two sets of coordinates
    and is no model matrix, even when the two sets are as many.
    """

    def __init__(self, columns, rows):
        super().__init__(columns)
        self.rows = list(rows)


def line_place(line: int) -> str:
    """How an entry's ``lines`` value is named in messages by default: ``"line 12"``."""
    return f"line {int(line)}"


#: Index pointers (8 bytes per row) a sparse reader and read_matrix's checks hold at once
#: at their peak: the COO to CSR conversion, its check, a symmetric mirror and the
#: canonical copy (measured: 4.8 x for an OP4 of order 2e6 with 2 entries).
INDEX_COPIES = 6
#: Bytes per coordinate the numerics take at the least for a sparse model of that order:
#: condense holds the partition's index arrays and masks, the factor's permutations and
#: solve vectors, and counts the modes below the band top with a Lanczos basis of at
#: least 2 (R + 2) vectors of that order (a lower bound: measured 3.4-9 KiB per
#: coordinate for chains of 5e4-2e5 coordinates, whose band held 30-130 modes).
CONSUMER_BYTES = 256


def check_fe_order(n_rows: int, n_cols: int, entries: int, what: str, *,
                   itemsize: int = 8, dense: bool = False,
                   remedy: str = "check the size the file claims") -> None:
    """Refuse a matrix size a file claims that would not fit the memory budget.

    Checked before allocating: the reader's peak (index pointers of ``n_rows``, the
    ``entries`` as coordinates and values, or a dense ``n_rows x n_cols`` array) and
    what a model of that order takes when condensed or solved (:data:`CONSUMER_BYTES`
    per coordinate; a dense one: its factors, 3 copies of the matrix).
    """
    n_rows, n_cols, entries = int(n_rows), int(n_cols), int(entries)
    order = max(n_rows, n_cols)
    if dense:
        needed = 4 * n_rows * n_cols * itemsize
    else:
        needed = (INDEX_COPIES * (n_rows + 1) * 8 + 4 * entries * (16 + itemsize)
                  + CONSUMER_BYTES * order)
    check_memory(needed, f"{what}: a {'dense' if dense else 'sparse'} matrix of "
                 f"{n_rows:,} x {n_cols:,}" + ("" if dense else f" with {entries:,} entries"),
                 f"{remedy}; a genuine model of that order needs a larger budget")


def fe_labels(keys: np.ndarray) -> list[str]:
    """Labels of sorted keys from :func:`fe_keys`: ``"12:+X"`` .. ``"12:+RZ"``, ``"12"`` for 0."""
    nodes, components = np.divmod(np.asarray(keys, dtype=np.int64), 8)
    return [label(n, c) for n, c in zip(nodes.tolist(), components.tolist(), strict=True)]


def fe_matrix(rows: np.ndarray, cols: np.ndarray, values: np.ndarray, lines: np.ndarray,
              *, path, what: str, symmetric: bool, square: bool = True,
              place: Callable[[int], str] = line_place):
    """Assemble FE entries keyed by :func:`fe_keys` into a sparse matrix with labels.

    Parameters
    ----------
    rows, cols : ndarray of int64, shape (n_entries,)
        Keys of each entry's row and column coordinates.
    values : ndarray, shape (n_entries,)
        Real or complex values.
    lines : ndarray of int, shape (n_entries,)
        Line of the file each entry was read from, for messages.
    path, what
        The file, and how its entries are named in messages (``"DMIG 'KAAX'"``).
    place : callable
        ``place(lines[k])`` names where entry ``k`` is in messages (default
        ``"line 12"``; a reader following INCLUDE names the file too).
    symmetric : bool
        The format declares the matrix symmetric: one triangle is mirrored, and
        both triangles, where given, must agree.
    square : bool
        Rows and columns share one set of coordinates, the union of both
        (sorted by node, then component); else each axis has its own.

    Returns
    -------
    A : scipy.sparse.csr_array, shape (n_rows, n_cols)
    labels : list of str
        One per column, as :func:`fe_labels`; an :class:`AxisLabels` (with the
        row labels as ``.rows``) when ``square`` is False and the rows are other
        coordinates than the columns.

    Raises
    ------
    SpecbasisError
        An entry given twice, or the two triangles of a symmetric matrix
        disagreeing, naming the coordinates and the lines.
    """
    import scipy.sparse as sp

    if square:
        keys, inverse = np.unique(np.concatenate([rows, cols]), return_inverse=True)
        i, j = inverse[: rows.size], inverse[rows.size:]
        row_keys = col_keys = keys
    else:
        row_keys, i = np.unique(rows, return_inverse=True)
        col_keys, j = np.unique(cols, return_inverse=True)
    shape = (row_keys.size, col_keys.size)

    def where(k: int) -> str:
        (r,), (c,) = fe_labels(row_keys[i[k]: i[k] + 1]), fe_labels(col_keys[j[k]: j[k] + 1])
        return f"(row {r}, column {c}) on {place(lines[k])}"

    order = np.argsort(i * shape[1] + j, kind="stable")
    pair = (i * shape[1] + j)[order]
    twice = np.flatnonzero(pair[1:] == pair[:-1])
    if twice.size:
        a, b = order[twice[0]], order[twice[0] + 1]
        raise SpecbasisError(
            f"path: {quoted(path)}: {what} gives the entry {where(a)} again on "
            f"{place(lines[b])}; each entry may be given once"
        )
    if symmetric:
        i, j, values = _mirrored(i, j, values, lines, where, path, what, place)
    A = sp.csr_array(sp.coo_array((values, (i, j)), shape=shape))
    if square or np.array_equal(row_keys, col_keys):
        return A, fe_labels(col_keys)
    return A, AxisLabels(fe_labels(col_keys), fe_labels(row_keys))


def _mirrored(i, j, values, lines, where, path, what, place):
    """One triangle of a symmetric matrix mirrored; both given must agree (then averaged)."""
    off = i != j
    lo, hi = np.minimum(i, j), np.maximum(i, j)
    n = int(max(i.max(initial=0), j.max(initial=0))) + 1
    canon = lo * n + hi
    order = np.flatnonzero(off)[np.argsort(canon[off], kind="stable")]
    both = np.flatnonzero(canon[order][1:] == canon[order][:-1])
    first, second = order[both], order[both + 1]
    if both.size:
        a, b = values[first], values[second]
        scale = np.maximum(np.abs(a), np.abs(b))
        bad = np.flatnonzero(np.abs(a - b) > TRIANGLE_RTOL * scale)
        if bad.size:
            k, m = first[bad[0]], second[bad[0]]
            raise SpecbasisError(
                f"path: {quoted(path)}: {what} is symmetric but its two triangles disagree "
                f"({bad.size} pair(s)): {where(k)} is {values[k].item()!r}, its mirror on "
                f"{place(lines[m])} is {values[m].item()!r}; give one triangle, or equal values"
            )
        values = values.copy()
        values[first] = (a + b) / 2
    keep = np.ones(i.size, dtype=bool)
    keep[second] = False
    i, j, values = i[keep], j[keep], values[keep]
    off = i != j
    return (np.concatenate([i, j[off]]), np.concatenate([j, i[off]]),
            np.concatenate([values, values[off]]))
