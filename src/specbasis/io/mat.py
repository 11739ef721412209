"""MATLAB ``.mat`` files (v4 to v7), through :func:`scipy.io.loadmat` / :func:`scipy.io.savemat`.

``name`` picks the variable; the default is the only variable (besides
``labels``), else ``"matrix"`` or ``"A"``, else an error listing the variables.
MATLAB sparse matrices stay sparse. An optional variable ``labels`` — a cell
array of char vectors (as written here) or a char matrix (rows padded with
blanks, stripped on reading) — holds one label per column.

MATLAB v7.3 files are HDF5, which scipy does not read: save them with
``save(..., '-v7')``.

Use :func:`specbasis.io.read_matrix` / :func:`~specbasis.io.write_matrix`; the
functions here assume validated input and write to the path given, not atomically.
"""

from __future__ import annotations

import re
import struct
import zlib

import numpy as np
import scipy.io as sio

from ..budget import check_memory, check_ratio, inflation_limit
from ..errors import SpecbasisError
from ._common import (
    LABELS_KEY,
    WRITE_NAME,
    MatrixFormat,
    labels_from_strings,
    quoted,
    select_name,
)

_MATLAB_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,62}")


_MI_COMPRESSED = 15
_CHUNK = 1 << 20


def _inflated_size(fh, nbytes: int, stop: int) -> int:
    """Bytes the zlib stream of ``nbytes`` at the file position inflates to (up to ``stop``)."""
    inflate, left, total = zlib.decompressobj(), nbytes, 0
    while left > 0 and total < stop:
        data = fh.read(min(_CHUNK, left))
        if not data:
            break
        left -= len(data)
        while data and total < stop:
            total += len(inflate.decompress(data, _CHUNK))
            data = inflate.unconsumed_tail
    return total


def _check_inflation(path) -> None:
    """Refuse a v5 file whose compressed variables inflate beyond the budget or like a bomb.

    scipy inflates a compressed variable whole before reading it, so a few MB of zlib
    stream can ask for gigabytes; each is inflated here in chunks and counted first.
    """
    with open(path, "rb") as fh:
        head = fh.read(128)
        if len(head) < 128 or head[126:128] not in (b"IM", b"MI"):
            return  # v4 (uncompressed, read within the file's size) or not a .mat at all
        endian = "<" if head[126:128] == b"IM" else ">"
        k = 0
        while len(tag := fh.read(8)) == 8:
            mdtype, nbytes = struct.unpack(endian + "II", tag)
            k += 1
            if mdtype != _MI_COMPRESSED:
                fh.seek(nbytes + (-nbytes % 8), 1)
                continue
            start = fh.tell()
            inflated = _inflated_size(fh, nbytes, inflation_limit(nbytes) + 1)
            what = f"path: {quoted(path)}: compressed variable {k} of the file"
            check_ratio(inflated, nbytes, what)
            check_memory(inflated, what)
            fh.seek(start + nbytes)


def _variables(path) -> list[str]:
    _check_inflation(path)
    try:
        found = sio.whosmat(str(path), appendmat=False)
    except NotImplementedError as exc:  # scipy's answer to a v7.3 (HDF5) file
        raise SpecbasisError(
            f"path: {quoted(path)} cannot be read ({exc}); save it in MATLAB with "
            "save(..., '-v7') instead"
        ) from None
    return [n for n, _, _ in found if not n.startswith("__")]


def _load(path, names):
    return sio.loadmat(
        str(path), appendmat=False, variable_names=names, squeeze_me=False,
        chars_as_strings=True,
    )


def _labels(value, path) -> list[str]:
    """Labels from a cell array of char vectors or from a char matrix."""
    if value.dtype != object:
        # Char matrix: rows padded with blanks to a common length.
        return labels_from_strings(value, path, strip=True)
    labels = []
    for cell in value.ravel(order="F"):
        if not isinstance(cell, np.ndarray) or cell.dtype.kind != "U" or cell.size > 1:
            raise SpecbasisError(
                f"path: {quoted(path)} has a {LABELS_KEY!r} cell array with an entry that is "
                "not a char vector; expected a cell array of char vectors, one per column"
            )
        labels.append(str(cell.item()) if cell.size else "")
    return labels


def read_mat(path, name=None):
    """Read one variable of a ``.mat`` file.

    Returns
    -------
    A : ndarray or scipy.sparse array, shape (m, n)
        The variable, unvalidated (sparse if it is sparse in MATLAB).
    labels : list of str or None
        The ``labels`` variable, if present.
    key : str
        The variable read.
    """
    variables = _variables(path)
    key = select_name([v for v in variables if v != LABELS_KEY], name, path, "variable")
    wanted = [key] + ([LABELS_KEY] if LABELS_KEY in variables else [])
    content = _load(path, wanted)
    labels = _labels(content[LABELS_KEY], path) if LABELS_KEY in content else None
    return content[key], labels, key


def read_mat_labels(path):
    """The ``labels`` variable of a ``.mat`` file as a list of str, or None."""
    if LABELS_KEY not in _variables(path):
        return None
    return _labels(_load(path, [LABELS_KEY])[LABELS_KEY], path)


def write_mat(path, A, name=None, labels=None):
    """Write ``A`` (m, n), dense or sparse, to ``path`` as a (compressed) v5 ``.mat`` file.

    The variable is called ``name`` (default ``"matrix"``); labels go to a cell
    array ``labels`` (1, n).
    """
    key = WRITE_NAME if name is None else name
    if key == LABELS_KEY or not _MATLAB_NAME.fullmatch(key):
        raise SpecbasisError(
            f"name: {key!r} cannot name a MATLAB variable; expected a letter followed by "
            f"at most 62 letters, digits or underscores, other than {LABELS_KEY!r}"
        )
    content = {key: A}
    if labels is not None:
        cells = np.empty((1, len(labels)), dtype=object)
        cells[0, :] = labels
        content[LABELS_KEY] = cells
    with open(path, "wb") as fh:
        sio.savemat(fh, content, format="5", do_compression=True)


FORMATS = (
    MatrixFormat(
        ".mat", "MATLAB v4-v7 (variables by name, dense or sparse; labels)",
        read_mat, read_mat_labels, write_mat, named=True, labels=True, sparse=True,
    ),
)
