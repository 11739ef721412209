"""Time data as plain arrays: NumPy ``.npz`` / ``.npy`` and delimited text ``.csv``.

``.npz``
    Arrays ``data`` (n_channels, n_samples) and ``fs`` (Hz, 0-d), optionally
    ``labels`` (strings), ``excitation`` (bools), ``quantities`` (strings,
    ``""`` for unknown) and ``t0`` (s), as :func:`specbasis.io.write_time`
    writes them. Opened with ``allow_pickle=False``: a file holding Python
    objects is refused, never unpickled.
``.npy``
    One array, (n_channels, n_samples) or 1-D for one channel; it holds no
    sampling rate, so ``fs=`` must be given. Written: the samples alone.
``.csv``
    One column per channel, one row per sample (``;``, ``,`` or blanks
    between fields, ``#`` comment lines), an optional header row of labels.
    The first column is the time in seconds, from which ``fs`` and ``t0``
    are taken (uniform to a quarter of a sample), when no ``fs=`` is given
    or when the header names it ``t`` or ``time`` (``"time [s]"``, ``"Time
    (s)"``); with ``fs=`` and no such header, every column is a channel.
    Written with a ``"time [s]"`` column and labels, values to 17 digits
    (bit-exact); excitation flags and quantities are not stored.

A 2-D array with more channels than samples is read as given, with a
:class:`~specbasis.errors.TimeReadWarning`: it is likely (n_samples,
n_channels) and wants a transpose.

Use :func:`specbasis.io.read_time` / :func:`~specbasis.io.write_time`; the
functions here write to the path given, not atomically.
"""

from __future__ import annotations

import io
import re
import warnings

import numpy as np

from ..errors import SpecbasisError, TimeReadWarning
from ._common import labels_from_strings, quoted
from .csv import read_csv
from .npy import load_plain, refusing_pickles

SUFFIXES = (".npz", ".npy", ".csv")
DESCRIPTIONS = {
    ".npz": "NumPy archive of time data (data, fs, labels, excitation, quantities, t0)",
    ".npy": "NumPy array of samples (n_channels, n_samples); needs fs=",
    ".csv": "comma-separated samples, a time column first (or fs=), optional header of labels",
}
OPTIONAL_KEYS = ("labels", "excitation", "quantities", "t0")
_TIME_HEADER = re.compile(r"^\s*(t|time)\s*([\[(/_ ].*)?$", re.IGNORECASE)


def read(path, fs=None):
    """The file's time data as a raw dict (data, fs, labels, excitation, quantities, t0)."""
    suffix = path.suffix.lower()
    if suffix == ".csv":
        return _read_csv(path, fs)
    arrays = _load(path, suffix)
    data = np.asarray(arrays["data"])
    if not (np.issubdtype(data.dtype, np.number) or data.dtype == bool):
        raise SpecbasisError(f"path: {quoted(path)} holds samples of dtype {data.dtype}; "
                             "expected numbers")
    if data.ndim == 1:
        data = data[None, :]
    if data.ndim != 2:
        raise SpecbasisError(
            f"path: {quoted(path)} holds an array of shape {data.shape}; expected "
            "(n_channels, n_samples)"
        )
    if data.shape[0] > data.shape[1]:
        warnings.warn(
            f"{quoted(path)}: holds {data.shape[0]} channels of {data.shape[1]} samples each; "
            "if the rows are samples, transpose it (the layout is (n_channels, n_samples))",
            TimeReadWarning, stacklevel=3,
        )
    out = {"data": data, "fs": None, "labels": None, "excitation": None, "quantities": None,
           "t0": None}
    if suffix == ".npy":
        return out
    out["fs"] = _scalar(path, arrays, "fs")
    if "t0" in arrays:
        out["t0"] = _scalar(path, arrays, "t0")
    if "labels" in arrays:
        out["labels"] = labels_from_strings(arrays["labels"], path)
    if "quantities" in arrays:
        out["quantities"] = [q or None for q in labels_from_strings(arrays["quantities"], path)]
    if "excitation" in arrays:
        flags = arrays["excitation"]
        if flags.dtype != bool or flags.ndim != 1:
            raise SpecbasisError(
                f"path: {quoted(path)} has an 'excitation' of dtype {flags.dtype} and shape "
                f"{flags.shape}; expected one bool per channel"
            )
        out["excitation"] = flags.tolist()
    return out


def _load(path, suffix) -> dict:
    loaded = load_plain(path)
    if suffix == ".npy":
        if not isinstance(loaded, np.ndarray):
            raise SpecbasisError(f"path: {quoted(path)} is an .npz archive, not one array; "
                                 "rename it to .npz")
        return {"data": loaded}
    if not isinstance(loaded, np.lib.npyio.NpzFile):
        raise SpecbasisError(f"path: {quoted(path)} holds a single array, not an .npz archive")
    with loaded:
        missing = [k for k in ("data", "fs") if k not in loaded.files]
        if missing:
            raise SpecbasisError(
                f"path: {quoted(path)} lacks the array(s) {missing}; a time-data archive holds "
                f"'data' and 'fs' (and optionally {list(OPTIONAL_KEYS)}), this one "
                f"{sorted(loaded.files)}"
            )
        with refusing_pickles(path):
            return {k: loaded[k] for k in ("data", "fs", *OPTIONAL_KEYS) if k in loaded.files}


def _scalar(path, arrays, key) -> float:
    value = arrays[key]
    if value.size != 1 or not np.issubdtype(value.dtype, np.number):
        raise SpecbasisError(
            f"path: {quoted(path)} has a {key!r} of dtype {value.dtype} and shape "
            f"{value.shape}; expected one number"
        )
    return float(value.reshape(()))


def _read_csv(path, fs):
    # The matrix reader's rules: delimiter from the text, '#' comments, a header of labels.
    try:
        table, labels, _ = read_csv(path)
    except ValueError as exc:
        if isinstance(exc, SpecbasisError):
            raise
        raise SpecbasisError(
            f"path: {quoted(path)} is not a table of numbers ({exc}); expected one column "
            "per channel (the time first) and the same number of fields on every line"
        ) from None
    if np.iscomplexobj(table):
        raise SpecbasisError(f"path: {quoted(path)} holds complex numbers; time signals are real")
    has_time = fs is None or (labels is not None and bool(_TIME_HEADER.match(labels[0])))
    if labels is not None and len(labels) != table.shape[1]:
        raise SpecbasisError(
            f"path: {quoted(path)} has {len(labels)} header fields over {table.shape[1]} "
            "columns; expected one label per column"
        )
    out = {"excitation": None, "quantities": None, "fs": None, "t0": None,
           "labels": labels[1:] if has_time and labels is not None else labels}
    if not has_time:
        out["data"] = table.T
        return out
    if table.shape[1] < 2:
        raise SpecbasisError(
            f"path: {quoted(path)} has one column, taken as the time; expected channels after "
            "it (or pass fs= if the column is a channel)"
        )
    t = table[:, 0]
    out["data"], out["t0"] = table[:, 1:].T, float(t[0])
    n = t.size
    span = float(t[-1] - t[0]) if n > 1 else 0.0
    if not (np.isfinite(span) and span > 0):
        raise SpecbasisError(
            f"path: {quoted(path)}: the time column (first) does not increase ({n} rows); "
            "expected seconds, or pass fs= (command line: --fs) if it is a channel"
        )
    dt = span / (n - 1)
    off = np.abs(t - (t[0] + dt * np.arange(n)))
    k = int(np.argmax(off))
    # Given fs, the column only places t0; its spacing is then not checked.
    if fs is None and off[k] > 0.25 * dt:
        raise SpecbasisError(
            f"path: {quoted(path)}: the time column is not uniformly sampled: row {k} at "
            f"{t[k]:.9g} s lies {off[k] / dt:.3g} sampling intervals off the grid of "
            f"{dt:.6g} s; resample it, or pass fs= (command line: --fs) to ignore its spacing"
        )
    out["fs"] = (n - 1) / span
    # A column written from a whole rate (t0 + k / 1000) gives that rate back exactly, not
    # its estimate from the span, which is off in the last digits.
    rate = round(out["fs"])
    if rate >= 1 and np.max(np.abs(t - (t[0] + np.arange(n) / rate))) <= 1e-6 * dt:
        out["fs"] = float(rate)
    return out


def write(path, td, binary=False):
    """Write ``td`` (a :class:`~specbasis.TimeData`) to ``path`` as given, by its suffix."""
    suffix = path.suffix.lower()
    if suffix == ".npy":
        with open(path, "wb") as fh:
            np.save(fh, td.data)
    elif suffix == ".npz":
        with open(path, "wb") as fh:
            np.savez(
                fh, data=td.data, fs=np.float64(td.fs), t0=np.float64(td.t0),
                labels=np.array(td.labels, dtype=str),
                excitation=np.array(td.excitation, dtype=bool),
                quantities=np.array([q or "" for q in td.quantities], dtype=str),
            )
    else:
        _write_csv(path, td)


def _write_csv(path, td):
    import csv as _csv

    bad = [s for s in td.labels if "\r" in s or "\n" in s]
    if bad:
        raise SpecbasisError(
            f"time_data: label {bad[0]!r} cannot go in a CSV header line; expected labels "
            "without line breaks"
        )
    header = io.StringIO()
    _csv.writer(header, quoting=_csv.QUOTE_ALL, lineterminator="\n").writerow(
        ["time [s]", *td.labels])
    table = np.column_stack((td.time, td.data.T))
    with open(path, "w", encoding="utf-8", newline="") as fh:
        fh.write(header.getvalue())
        np.savetxt(fh, table, fmt="%.17g", delimiter=",", newline="\n")
