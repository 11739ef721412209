"""Nastran DMIG matrices: punch (``.pch``) and bulk data (``.dmig``, ``.bdf``, ``.dat``, ``.nas``).

A DMIG matrix is a header card and column cards (MSC/NX Nastran Quick Reference,
"DMIG")::

    DMIG  NAME  "0"  IFO  TIN  TOUT  POLAR        NCOL
    DMIG  NAME  GJ   CJ        G1    C1     A1    B1
          G2    C2   A2   B2   G3    C3     A3    B3   ...

IFO is the form (6 symmetric, 1 square, 2 or 9 rectangular), TIN the type of the
values (1, 2 real; 3, 4 complex: A + iB, or magnitude A and phase B in degrees
when POLAR = 1), (GJ, CJ) the column's grid and component and (Gi, Ci, Ai, Bi)
its entries. Small field (8 columns), large field (``DMIG*``, 16 columns, the form
Nastran punches) and free field (commas) are read; ``$`` starts a comment, columns
73-80 of a fixed-field line (sequence numbers in punch files) are ignored, cards
other than DMIG are skipped and reading stops at ``ENDDATA``. A file cut short (its
last line, without a line end, stopping inside a field where its other lines fill
every field, as punch files do) is refused: its last value would be read incomplete.

Coordinates are sorted by grid, then component, and labelled ``"grid:+X"`` ..
``"grid:+RZ"`` for components 1..6, ``"grid"`` for a scalar point (component 0).
Use :func:`specbasis.io.read_matrix`; :func:`write_dmig` writes one matrix.
"""

from __future__ import annotations

import re
import warnings

import numpy as np

from ..errors import SpecbasisError, SuspectInputWarning
from ._common import (
    MatrixFormat,
    check_text_memory,
    fe_keys,
    fe_matrix,
    quoted,
    select_name,
)

__all__ = ["read_dmig", "read_dmig_labels", "read_dmig_names", "write_dmig"]

SUFFIXES = (".pch", ".dmig", ".bdf", ".dat", ".nas")
_FORMS = {1: "square", 2: "rectangular", 6: "symmetric", 9: "rectangular"}
# Nastran's short exponent forms: "1.5+4" and "2.-3" mean 1.5E+4 and 2.E-3.
_SHORT_EXPONENT = re.compile(r"^([+-]?[0-9.]+)([+-][0-9]+)$")


class _Card:
    """One DMIG card: its data fields (field 2 on, continuations appended) and their lines."""

    __slots__ = ("fields", "lines")

    def __init__(self, fields: list[str], line: int):
        self.fields = fields
        self.lines = [line] * len(fields)


def _split(text: str) -> tuple[str, list[str], int]:
    """Field 1, the data fields of one line (small, large or free field), and the number
    of fields a free-field line holds beyond the data and the continuation field."""
    if "," in text:
        parts = text.split(",")
        head = parts[0].strip()
        width = 4 if head.endswith("*") or head.startswith("*") else 8
        data = [p.strip() for p in parts[1: 1 + width]]
        extra = sum(1 for p in parts[2 + width:] if p.strip())
        return head, data + [""] * (width - len(data)), extra
    if "\t" in text:
        text = text.expandtabs(8)
    head = text[:8].strip()
    if head.endswith("*") or head.startswith("*"):
        return head, [text[8 + 16 * k: 24 + 16 * k].strip() for k in range(4)], 0
    return head, [text[8 + 8 * k: 16 + 8 * k].strip() for k in range(8)], 0


def _at_field_end(n: int, width: int) -> bool:
    """Whether a fixed-field line of ``n`` columns stops where a field ends (or past 72)."""
    return n <= 8 or n >= 72 or (n - 8) % width == 0


def _check_cut_short(path, ends: list[tuple[int, str, int]]) -> None:
    """Refuse a file cut short in the middle of the field its last line ends in.

    ``ends`` holds ``(line, text, field width)`` of the file's fixed-field DMIG lines,
    the last one being the file's last line, without a line end. Such a line stopping
    inside a field is a truncation when the writer's other lines show it fills every
    field: all padded to one length (as Nastran and write_dmig punch), or all ending
    where a field ends (right-justified values, trailing blanks stripped). Hand-written
    left-justified lines end anywhere, so nothing is concluded from those.
    """
    *others, (line, text, width) = ends
    lengths = [len(t) for _, t, _ in others]
    if not lengths:
        return
    n = len(text)
    padded = min(lengths) == max(lengths) >= 72
    if padded:
        cut = n < lengths[0]
    else:
        cut = not _at_field_end(n, width) and all(_at_field_end(len(t), w)
                                                  for _, t, w in others)
    if not cut:
        return
    if n <= 8:
        start, end = 0, 8
    elif n > 72:
        start, end = 72, 80
    else:
        start = 8 + width * ((n - 9) // width)
        end = start + width
    how = f"are all {lengths[0]} columns long" if padded else "stop where a field ends"
    raise SpecbasisError(
        f"path: {quoted(path)}: line {line}: the file ends, without a line end, at column {n} "
        f"inside the field of columns {start + 1}-{end} ({text[start:].strip()!r}), where its "
        f"other DMIG lines {how}: it looks cut short (a value there, or after it, would be "
        "lost); restore the whole file"
    )


def _cards(path) -> tuple[list[_Card], bool]:
    """The DMIG cards of a file, and whether it has INCLUDE statements (not followed)."""
    cards, current, includes = [], None, False
    ends: list[tuple[int, str, int]] = []  # fixed-field DMIG lines: (line, text, width)
    check_text_memory(path, "Nastran DMIG")
    with open(path, encoding="latin-1") as fh:
        raw = ""
        for line, raw in enumerate(fh, 1):
            text = raw.rstrip("\r\n")
            cut = text.find("$")
            if cut >= 0:
                text = text[:cut]
            if not text.strip():
                continue
            head, fields, extra = _split(text)
            continued = not head or head[0] in "+*"
            if not continued:
                word = head.rstrip("*").strip().upper()
                if word.startswith("ENDDATA"):
                    break
                includes |= word.startswith("INCLUDE")
                current = _Card([], line) if word == "DMIG" else None
                if current is not None:
                    cards.append(current)
            if current is None:  # another card, or executive and case control
                continue
            if extra:
                raise SpecbasisError(
                    f"path: {quoted(path)}: line {line}: a free-field line holds at most "
                    f"{len(fields)} data fields and a continuation field; got "
                    f"{len(fields) + 1 + extra} fields"
                )
            current.fields += fields
            current.lines += [line] * len(fields)
            if cut < 0 and "," not in text:
                ends.append((line, text.expandtabs(8), 16 if len(fields) == 4 else 8))
        else:  # the whole file was read (no ENDDATA): is its last line complete?
            if ends and ends[-1][0] == line and not raw.endswith("\n"):
                _check_cut_short(path, ends)
    return cards, includes


def _int(card: _Card, k: int, path, what: str, blank: int | None = None) -> int:
    text = card.fields[k] if k < len(card.fields) else ""
    if not text and blank is not None:
        return blank
    try:
        return int(text)
    except ValueError:
        line = card.lines[min(k, len(card.lines) - 1)]
        raise SpecbasisError(
            f"path: {quoted(path)}: line {line}: DMIG {card.fields[0]!r}: field {k + 2} "
            f"({what}) is {text!r}; expected an integer"
        ) from None


def _real(text: str) -> float:
    """A Nastran real field: ``1.5E+4``, ``1.5D+4``, ``1.5+4``, ``2.-3``, ``.5``."""
    text = text.upper().replace("D", "E")
    m = _SHORT_EXPONENT.match(text)
    return float(f"{m[1]}E{m[2]}" if m else text)


def _parse(path):
    """Headers ``{name: (line, ifo, tin, polar, ncol)}`` and entries ``{name: lists}``."""
    cards, includes = _cards(path)
    headers: dict[str, tuple] = {}
    entries: dict[str, tuple[list, ...]] = {}
    for card in cards:
        name = card.fields[0].upper()
        if not name:
            raise SpecbasisError(
                f"path: {quoted(path)}: line {card.lines[0]}: DMIG card without a name "
                "(field 2)"
            )
        gj = _int(card, 1, path, "GJ, or 0 on the header")
        if gj == 0:
            if name in headers:
                raise SpecbasisError(
                    f"path: {quoted(path)}: line {card.lines[0]}: a second header card of "
                    f"DMIG {name!r} (the first is on line {headers[name][0]})"
                )
            headers[name] = (card.lines[0], _int(card, 2, path, "IFO"),
                             _int(card, 3, path, "TIN"), _int(card, 5, path, "POLAR", 0),
                             _int(card, 7, path, "NCOL", 0))
            continue
        cj = _int(card, 2, path, "CJ", 0)
        lists = entries.setdefault(name, ([], [], [], [], [], [], [], []))
        for k in range(4, len(card.fields), 4):
            group = card.fields[k: k + 4] + [""] * (k + 4 - len(card.fields))
            if not any(group):
                continue
            line = card.lines[k]
            if not group[0] or not group[2]:
                raise SpecbasisError(
                    f"path: {quoted(path)}: line {line}: DMIG {name!r} column ({gj}, {cj}): "
                    f"entry {group} lacks a grid (Gi) or a value (Ai); expected Gi, Ci, Ai, Bi"
                )
            try:
                gi, ci = int(group[0]), int(group[1] or 0)
                a, b = _real(group[2]), _real(group[3]) if group[3] else 0.0
            except ValueError:
                raise SpecbasisError(
                    f"path: {quoted(path)}: line {line}: DMIG {name!r} column ({gj}, {cj}): "
                    f"entry {group} is not Gi, Ci (integers), Ai, Bi (numbers)"
                ) from None
            for lst, v in zip(lists, (gj, cj, gi, ci, a, b, line, card.lines[0]), strict=True):
                lst.append(v)
    return headers, entries, includes


def _selected(path, name):
    headers, entries, includes = _parse(path)
    names = sorted(set(headers) | set(entries))
    if not names:
        raise SpecbasisError(
            f"path: {quoted(path)} holds no DMIG card"
            + (" (its INCLUDE statements are not followed: read the included file)"
               if includes else "")
        )
    key = select_name(names, None if name is None else name.upper(), path, "DMIG name")
    if key not in headers:
        line = entries[key][7][0]
        raise SpecbasisError(
            f"path: {quoted(path)}: DMIG {key!r} has column cards (from line {line}) but no "
            "header card (DMIG NAME 0 IFO TIN ...); the file is incomplete"
        )
    return key, headers[key], entries.get(key)


def read_dmig(path, name=None):
    """Read one DMIG matrix of a punch or bulk data file.

    Parameters
    ----------
    path : path-like
        The file.
    name : str, optional
        The matrix (DMIG NAME, case-insensitive). Needed when the file holds
        several; the message then lists them.

    Returns
    -------
    A : scipy.sparse.csr_array, shape (m, n)
        float64 (TIN 1, 2) or complex128 (TIN 3, 4). Symmetric form (IFO 6)
        given as one triangle is mirrored; square (IFO 1) and rectangular
        (IFO 2, 9) forms are taken as they stand.
    labels : list of str
        One per column: ``"grid:+X"`` .. ``"grid:+RZ"``, ``"grid"`` for a scalar
        point. Square forms share rows and columns: the union of the
        coordinates of both, sorted by grid and component.
    key : str
        The matrix's name.

    Raises
    ------
    SpecbasisError
        No DMIG in the file, ``name`` matches none or several are there
        without ``name``; a damaged card (the line and field are named); an
        unknown IFO, TIN or POLAR; a component outside 0..6; an entry given
        twice; a symmetric matrix whose two triangles are both given and
        disagree (the entry and both lines are named); a fixed-field file cut
        short inside its last field.

    Warns
    -----
    SuspectInputWarning
        A square (IFO 1) matrix holds only one triangle: Nastran reads it as
        triangular; a symmetric matrix needs IFO 6.
    """
    key, (line, ifo, tin, polar, _ncol), got = _selected(path, name)
    what = f"DMIG {key!r} (header on line {line})"
    if ifo not in _FORMS or tin not in (1, 2, 3, 4) or polar not in (0, 1):
        raise SpecbasisError(
            f"path: {quoted(path)}: {what}: IFO {ifo}, TIN {tin}, POLAR {polar}; expected "
            "IFO 1 (square), 2 or 9 (rectangular), 6 (symmetric), TIN 1-4, POLAR 0 or 1"
        )
    if got is None:
        raise SpecbasisError(f"path: {quoted(path)}: {what} has no column cards: no entries")
    gj, cj, gi, ci, a, b, lines, _ = (np.asarray(v) for v in got)
    for grids, comps, which in ((gj, cj, "column"), (gi, ci, "row")):
        bad = np.flatnonzero((grids <= 0) | (comps < 0) | (comps > 6))
        if bad.size:
            k = bad[0]
            raise SpecbasisError(
                f"path: {quoted(path)}: line {int(lines[k])}: {what}: {which} grid "
                f"{int(grids[k])} component {int(comps[k])}; expected a grid id > 0 and a "
                "component 0 (scalar point) to 6"
            )
    if tin <= 2:
        values = a.astype(float)
    elif polar:
        values = a * np.exp(1j * np.deg2rad(b))
    else:
        values = a + 1j * b
    rows, cols = fe_keys(gi, ci), fe_keys(gj, cj)
    A, labels = fe_matrix(rows, cols, values, lines, path=path, what=what,
                          symmetric=ifo == 6, square=ifo in (1, 6))
    if ifo == 1 and A.shape[0] > 1:
        coo = A.tocoo()
        lower, upper = (coo.row > coo.col).any(), (coo.row < coo.col).any()
        if lower != upper:
            warnings.warn(
                f"{quoted(path)}: {what} is square (IFO 1) but holds only its "
                f"{'lower' if lower else 'upper'} triangle; it is read as it stands (as "
                "Nastran does). A symmetric matrix given by one triangle needs IFO 6",
                SuspectInputWarning, stacklevel=3,
            )
    return A, labels, key


def read_dmig_labels(path, name=None):
    """The coordinate labels of one DMIG matrix (as :func:`read_dmig`, which it calls)."""
    return read_dmig(path, name)[1]


def read_dmig_names(path) -> list[str]:
    """Names of the DMIG matrices in a file, sorted."""
    headers, entries, _ = _parse(path)
    return sorted(set(headers) | set(entries))


def _field16(v: float) -> str:
    """``v`` in a 16-column large field with as many digits as fit (10 or 11)."""
    for digits in range(10, 4, -1):
        text = f"{v:.{digits}E}"
        if len(text) <= 16:
            return f"{text:>16}"
    raise SpecbasisError(f"A: value {v!r} does not fit a 16-column Nastran field")


def write_dmig(path, A, name="K", labels=None):
    """Write one matrix as a DMIG in large field, as Nastran punches it (atomically).

    Parameters
    ----------
    path : path-like
        The target (``.pch``, ``.dmig``, ``.bdf``, ...); written through a
        temporary file renamed over it when complete.
    A : array_like or scipy.sparse, shape (n, n)
        Square, real or complex (TIN 4), finite. An exactly symmetric matrix is
        written as its lower triangle with IFO 6, any other as IFO 1.
    name : str
        DMIG name: 1 to 8 letters and digits, starting with a letter.
    labels : sequence of str, optional
        One per coordinate: ``"grid:+X"`` .. ``"grid:+RZ"`` or ``"grid"`` (a
        scalar point). By default scalar points 1..n.

    Returns
    -------
    Path

    Notes
    -----
    Values keep 10 (negative) or 11 significant digits, all a 16-column field
    holds, as in Nastran's own punch output: relative rounding at most 5e-10.
    """
    import scipy.sparse as sp

    from .._atomic import write_text
    from ..labels import node_direction

    A = sp.csr_array(A) if sp.issparse(A) else sp.csr_array(np.atleast_2d(np.asarray(A)))
    n = A.shape[0]
    if A.ndim != 2 or A.shape[1] != n or n == 0:
        raise SpecbasisError(f"A: a DMIG written here is square and not empty; got shape "
                             f"{A.shape}")
    if not np.issubdtype(A.dtype, np.number) or not np.isfinite(A.data).all():
        raise SpecbasisError("A: expected finite numbers (real or complex)")
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z][A-Za-z0-9]{0,7}", name):
        raise SpecbasisError(f"name: {name!r} cannot name a DMIG; expected 1-8 letters and "
                             "digits starting with a letter")
    if labels is None:
        grids, comps = np.arange(1, n + 1), np.zeros(n, dtype=int)
    else:
        if len(labels) != n:
            raise SpecbasisError(f"labels: got {len(labels)} for {n} coordinates")
        pairs = [node_direction(s) for s in labels]
        grids, comps = (np.array(v) for v in zip(*pairs, strict=True))
        if (grids <= 0).any() or (comps < 0).any():
            k = int(np.flatnonzero((grids <= 0) | (comps < 0))[0])
            raise SpecbasisError(f"labels: {labels[k]!r} has no DMIG grid and component "
                                 "(a grid id > 0 and a positive direction)")
    coo = sp.coo_array(A)
    coo.sum_duplicates()
    symmetric = abs(A - A.T).max() == 0
    keep = coo.row >= coo.col if symmetric else np.ones(coo.nnz, dtype=bool)
    row, col, val = coo.row[keep], coo.col[keep], coo.data[keep]
    order = np.lexsort((row, col))
    row, col, val = row[order], col[order], val[order]
    complex_ = np.iscomplexobj(val)
    tin = 4 if complex_ else 2
    out = [f"$ DMIG {name} written by specbasis",
           f"DMIG*   {name:>16}{0:>16}{6 if symmetric else 1:>16}{tin:>16}",
           f"*       {tin:>16}{0:>16}{'':>16}{0:>16}"]
    starts = np.flatnonzero(np.r_[True, col[1:] != col[:-1]])
    for s, e in zip(starts, np.r_[starts[1:], col.size], strict=True):
        j = col[s]
        out.append(f"DMIG*   {name:>16}{grids[j]:>16}{comps[j]:>16}{'':>16}")
        for i, v in zip(row[s:e], val[s:e], strict=True):
            b = _field16(v.imag) if complex_ else f"{'':>16}"
            out.append(f"*       {grids[i]:>16}{comps[i]:>16}{_field16(v.real)}{b}")
    return write_text(path, "\n".join(out) + "\n")


FORMATS = tuple(
    MatrixFormat(
        suffix, "Nastran DMIG (punch or bulk data; named, labelled grid:component, sparse)",
        read_dmig, read_dmig_labels, None, named=True, labels=True, sparse=True,
    )
    for suffix in SUFFIXES
)
