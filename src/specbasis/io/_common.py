"""What the format modules share: the format record, name selection, label decoding."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ShapeError, SpecbasisError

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
    write: Callable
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


def _claimed_nbytes(fh) -> int | None:
    """Bytes the .npy header at the file position claims (None if it is not a header)."""
    fmt = np.lib.format
    try:
        major, _ = fmt.read_magic(fh)
        read = fmt.read_array_header_1_0 if major == 1 else fmt.read_array_header_2_0
        shape, _, dtype = read(fh)
    except Exception:  # a damaged header: np.load reports it
        return None
    if dtype.hasobject:
        return None  # refused by allow_pickle=False
    return int(np.prod(shape, dtype=object)) * dtype.itemsize


def check_npy_claims(path) -> None:
    """Refuse an .npy file, or an .npz member, whose header claims more data than it holds.

    np.load allocates what the header says before reading, so a damaged or hostile
    header could ask for terabytes; this compares the claim with the stored size.
    """
    import zipfile

    path = Path(path)
    size = path.stat().st_size
    with open(path, "rb") as fh:
        magic = fh.read(6)
    if magic == b"\x93NUMPY":
        with open(path, "rb") as fh:
            claimed = _claimed_nbytes(fh)
        members = [(path.name, claimed, size)]
    elif magic[:4] == b"PK\x03\x04":
        members = []
        try:
            with zipfile.ZipFile(path) as zf:
                for info in zf.infolist():
                    if info.filename.endswith(".npy"):
                        with zf.open(info) as fh:
                            members.append((info.filename, _claimed_nbytes(fh), info.file_size))
        except Exception:  # a damaged archive: np.load reports it
            return
    else:
        return
    for name, claimed, stored in members:
        if claimed is not None and claimed > stored:
            raise SpecbasisError(
                f"path: {quoted(path)}: array {name!r} claims {claimed:,} bytes of data but "
                f"the file holds only {stored:,}; the file is damaged"
            )


def format_of(path, formats: dict, what: str, suffixes) -> tuple[Path, object]:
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
