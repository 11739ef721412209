"""Delimited text: ``.csv`` (written with commas) and ``.txt`` (written with blanks).

Dense matrices only. On reading, the delimiter is found from the text: ``;`` if
a line holds one (outside quotes), else ``,``, else runs of whitespace. Lines
starting with ``#`` are comments. The first line is a header of labels, one per
column, when one of its fields is not a number; labels are written quoted, so
labels that look like numbers (node numbers) still read back as labels. A first (or
second) line of numbers in notations this reader does not take -- a decimal comma
(``1,5;2,25``) or hexadecimal -- is refused, not taken for labels. Entries are
written with ``'%.17g'`` (``'%.17g%+.17gj'`` for complex), which reads back to the
same float64 bit for bit. Real files read as float64, files with complex
entries (``1.5-2j``) as complex128.

Sparse input is densified by :func:`specbasis.io.write_matrix` when it has at
most :data:`specbasis.io.matrix.DENSIFY_LIMIT` entries and refused above that.

Use :func:`specbasis.io.read_matrix` / :func:`~specbasis.io.write_matrix`; the
functions here assume validated input and write to the path given, not atomically.
"""

from __future__ import annotations

import csv as _csv
import io
import re
import shlex

import numpy as np

from ..errors import EmptyDataError, SpecbasisError
from ._common import MatrixFormat, check_text_memory, quoted

_QUOTED = re.compile(r'"[^"]*"')
# Numbers in notations np.loadtxt does not read: a first line of them must not pass for a
# header of labels (the matrix would silently lose its first row).
_DECIMAL_COMMA = re.compile(r"[+-]?(\d+,\d*|,\d+)([eE][+-]?\d+)?")
_HEX = re.compile(r"[+-]?0[xX][0-9a-fA-F]+")
# '1.000,5': thousands points before a decimal comma.
_THOUSANDS_COMMA = re.compile(r"[+-]?\d{1,3}(\.\d{3})+(,\d*)?")
_SPLIT_THOUSANDS = re.compile(r"0\d\d(\.\d*)?")
# A field of digits and number characters that is not a number: '1.5e', '1+2i', '1,000.5'.
_NUMBERISH = re.compile(r"[\d.,+\-eEdDiIjJ_ \u00a0]*\d[\d.,+\-eEdDiIjJ_ \u00a0]*")


def _content_lines(path) -> list[str]:
    check_text_memory(path, "text")
    # utf-8-sig: spreadsheet programs often start UTF-8 text with a byte-order mark.
    with open(path, encoding="utf-8-sig") as fh:
        lines = [_uncommented(line).strip() for line in fh]
    for number, line in enumerate(lines, 1):
        if "\x00" in line:
            raise SpecbasisError(f"path: {quoted(path)}: line {number} holds a NUL byte; "
                                 "expected text (is it a binary file?)")
    return [line for line in lines if line]


def _uncommented(line: str) -> str:
    """``line`` up to a ``#`` outside quotes (the rest is a comment, as np.loadtxt reads)."""
    at = line.find("#")
    while at >= 0 and line.count('"', 0, at) % 2:
        at = line.find("#", at + 1)
    return line if at < 0 else line[:at]


def _delimiter(lines: list[str]) -> str | None:
    """``;`` if any line holds one outside quotes, else ``,`` likewise, else None (blanks)."""
    unquoted = [_QUOTED.sub("", line) for line in lines]
    for delimiter in (";", ","):
        if any(delimiter in line for line in unquoted):
            return delimiter
    return None


def _is_number(field: str) -> bool:
    try:
        complex(field)
    except ValueError:
        return False
    return True


def _foreign_numbers(line: str, delimiter: str | None, path, which: str) -> None:
    """Refuse a line whose entries are numbers written with a decimal comma or in hex."""
    fields = [f.strip() for f in _QUOTED.sub("", line).split(delimiter)]
    tokens = [t for f in fields for t in f.split()]
    hexes = [t for t in tokens if _HEX.fullmatch(t)]
    if hexes:
        raise SpecbasisError(
            f"path: {quoted(path)}: the {which} line holds {hexes[0]!r}, a hexadecimal "
            "number; write entries as decimal numbers (quote labels that look like numbers)")
    if delimiter == ";":
        commas = [f for f in fields if _DECIMAL_COMMA.fullmatch(f) or _THOUSANDS_COMMA.fullmatch(f)
                  and "," in f]
    elif delimiter == "," and len(tokens) > len(fields):
        # '1,5 2,25': blank-separated entries with a decimal comma, split on the commas.
        blank = _QUOTED.sub("", line).split()
        commas = [t for t in blank if _DECIMAL_COMMA.fullmatch(t)]
        if not all(_DECIMAL_COMMA.fullmatch(t) or _is_number(t) for t in blank):
            commas = []
    else:
        commas = []
    if delimiter == ",":
        # '1,000.5' split on its thousands comma leaves a field '000.5'.
        split = [f for f in fields if _SPLIT_THOUSANDS.fullmatch(f)]
        if split:
            raise SpecbasisError(
                f"path: {quoted(path)}: the {which} line holds {split[0]!r}, the rest of a "
                "number written with a thousands separator ('1,000.5'); write entries "
                "without separators")
    if commas:
        raise SpecbasisError(
            f"path: {quoted(path)}: the {which} line holds {commas[0]!r}, a number written "
            "with a decimal comma; specbasis reads '.' as the decimal point: save the file "
            "with '.' decimals (a spreadsheet's decimal-separator setting) and ',' or ';' "
            "between entries")


def _malformed_numbers(fields: list[str], path) -> None:
    """Refuse a first line of numbers with a typo in one (it is no header of labels)."""
    numbers = [f for f in fields if f and _is_number(f)]
    odd = [f for f in fields if f and not _is_number(f) and _NUMBERISH.fullmatch(f)]
    if odd and (numbers or len(odd) == len([f for f in fields if f])):
        hint = (" (complex entries are written 1+2j)" if odd[0].rstrip().endswith(("i", "I"))
                else "")
        if all(_is_number(t) for t in odd[0].split()):
            hint = (" (blank-separated numbers, while another line holds the delimiter: one "
                    "delimiter throughout, and '.' as the decimal point)")
        raise SpecbasisError(
            f"path: {quoted(path)}: the first line holds {odd[0]!r}, neither a number nor a "
            f"label{hint}; a typo in the first row of numbers? (labels that look like numbers "
            "must be quoted)")


def _split(path) -> tuple[list[str] | None, list[str], str | None]:
    """Split a text file into (labels or None, data lines, delimiter)."""
    lines = _content_lines(path)
    if not lines:
        raise EmptyDataError(f"path: {quoted(path)} holds no data lines")
    delimiter = _delimiter(lines)
    _foreign_numbers(lines[0], delimiter, path, "first")
    if len(lines) > 1:
        _foreign_numbers(lines[1], delimiter, path, "second")
    fields = [f.strip() for f in lines[0].split(delimiter)]
    if all(_is_number(f) for f in fields if f):
        return None, lines, delimiter
    _malformed_numbers(fields, path)
    if delimiter is None:
        labels = shlex.split(lines[0])
    else:
        labels = next(_csv.reader([lines[0]], delimiter=delimiter, skipinitialspace=True))
    return labels, lines[1:], delimiter


def read_csv(path, name=None):
    """Read a delimited text matrix with an optional header of labels.

    Returns
    -------
    A : ndarray, shape (m, n)
        float64, or complex128 if any entry is complex; unvalidated.
    labels : list of str or None
        The header fields, if the file has a header.
    key : None
    """
    labels, lines, delimiter = _split(path)
    if not lines:
        raise EmptyDataError(f"path: {quoted(path)} holds a header but no data lines")
    complex_entries = any("j" in line or "J" in line for line in lines)
    dtype = complex if complex_entries else float
    return np.loadtxt(lines, delimiter=delimiter, dtype=dtype, ndmin=2), labels, None


def read_csv_labels(path):
    """The header labels of a delimited text file, or None if it has no header."""
    return _split(path)[0]


def _write(path, A, labels, delimiter: str):
    # A whitespace header is parsed back by shlex, for which quotes and backslashes are special.
    forbidden = "\r\n" if delimiter != " " else '\r\n"\\'
    for label in labels or ():
        if any(c in label for c in forbidden):
            raise SpecbasisError(
                f"labels: {label!r} cannot go in a header line of this text format; expected "
                f"labels without any of {forbidden!r}"
            )
    n = A.shape[1]
    fmt = ["%.17g%+.17gj"] * n if np.iscomplexobj(A) else "%.17g"
    with open(path, "w", encoding="utf-8", newline="") as fh:
        if labels is not None:
            header = io.StringIO()
            _csv.writer(
                header, delimiter=delimiter, quoting=_csv.QUOTE_ALL, lineterminator="\n"
            ).writerow(labels)
            fh.write(header.getvalue())
        np.savetxt(fh, A, fmt=fmt, delimiter=delimiter, newline="\n")


def write_csv(path, A, name=None, labels=None):
    """Write dense ``A`` (m, n) comma-separated, after a header of labels if given."""
    _write(path, A, labels, ",")


def write_txt(path, A, name=None, labels=None):
    """Write dense ``A`` (m, n) blank-separated, after a header of labels if given."""
    _write(path, A, labels, " ")


FORMATS = (
    MatrixFormat(
        ".csv", "comma-separated text (dense; optional header row of labels)",
        read_csv, read_csv_labels, write_csv, named=False, labels=True, sparse=False,
    ),
    MatrixFormat(
        ".txt", "whitespace-separated text (dense; optional header row of labels)",
        read_csv, read_csv_labels, write_txt, named=False, labels=True, sparse=False,
    ),
)
