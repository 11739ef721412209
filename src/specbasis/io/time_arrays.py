"""Time data as plain arrays: NumPy ``.npz`` / ``.npy`` and delimited text ``.csv``.

``.npz``
    Arrays ``data`` and ``fs`` (Hz, 0-d; optional when ``data`` holds a time
    channel), optionally ``labels`` (strings), ``excitation`` (bools),
    ``quantities`` (strings, ``""`` for unknown) and ``t0`` (s), as
    :func:`specbasis.io.write_time` writes them. Opened with
    ``allow_pickle=False``: a file holding Python objects is refused, never
    unpickled.
``.npy``
    One array of channels, 1-D for one channel; it holds no sampling rate, so
    a time channel or ``fs=`` gives it. Written: the samples alone.
``.csv``
    One column per channel, one row per sample (``;``, ``,`` or blanks
    between fields, ``#`` comment lines), an optional header row of labels.
    Written with a ``"time [s]"`` column and labels, values to 17 digits
    (bit-exact); excitation flags and quantities are not stored.

Layout of a 2-D array (``layout=``): ``"auto"`` puts the channels along the axis
as long as an archive's labels (excitation, quantities), else along its shorter
axis (a recording holds more samples than channels; a square array is read as
rows), with a :class:`~specbasis.errors.TimeReadWarning` when that makes the
columns channels of an array whose both axes are 64 or longer (as many channels
as samples is then plausible); ``"rows"`` or ``"columns"`` say it.

The time channel (``time_channel=``): ``"auto"`` takes the channel that is a time
axis (increasing, evenly spaced to a quarter of a sampling interval, of 8 samples or
more; in a CSV file the first column, or the column its header names ``t`` or
``time``, as ``"time [s]"`` or ``"Time (s)"``), if there is one; an index (0-based,
counting the channels as stored) or a label names it; None (``"none"``) says there
is none. The time channel gives ``fs`` and ``t0`` and is taken out: it is never a
signal. Two channels that both look like time axes are refused (name one). A single
channel is never taken as its own time.

Use :func:`specbasis.io.read_time` / :func:`~specbasis.io.write_time`; the
functions here write to the path given, not atomically.
"""

from __future__ import annotations

import io
import re
import warnings

import numpy as np

from ..errors import EmptyDataError, SpecbasisError, TimeReadWarning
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
# An array whose shorter axis is this long could be that many channels or samples: reading
# it as columns by the shorter-axis rule is then said in a warning.
_AMBIGUOUS = 64
# Samples a channel needs before "auto" takes it for a time axis: 8 random samples
# increase with probability 1/8! = 2.5e-5, and evenly spaced far less often.
_MIN_AUTO = 8
_TIME_HEADER = re.compile(r"^\s*(t|time)\s*([\[(/_ ].*)?$", re.IGNORECASE)


#: Layouts of a 2-D array: channels along its shorter axis, along its rows, its columns.
LAYOUTS = ("auto", "rows", "columns")


def read(path, fs=None, time_channel="auto", layout="auto"):
    """The file's time data as a raw dict (data, fs, labels, excitation, quantities, t0).

    Also ``"time_index"``: the file's channel (0-based, as stored) that was the time
    axis and was taken out, or None; ``"n_file_channels"``: channels as stored.
    """
    suffix = path.suffix.lower()
    if suffix == ".csv":
        if layout != "auto":
            raise SpecbasisError(f"layout: {layout!r} applies to .npy/.npz arrays; a CSV file "
                                 "has one column per channel")
        return _read_csv(path, fs, time_channel)
    arrays = _load(path, suffix)
    data = np.asarray(arrays["data"])
    if not (np.issubdtype(data.dtype, np.number) or data.dtype == bool):
        raise SpecbasisError(f"path: {quoted(path)} holds samples of dtype {data.dtype}; "
                             "expected numbers")
    one = data.ndim == 1
    if one:
        data = data[None, :]
    if data.ndim != 2:
        raise SpecbasisError(
            f"path: {quoted(path)} holds an array of shape {data.shape}; expected "
            "(n_channels, n_samples) or (n_samples, n_channels)"
        )
    if _columns(data.shape, layout, _described(arrays, suffix)):
        if layout == "auto" and min(data.shape) >= _AMBIGUOUS:
            warnings.warn(
                f"{quoted(path)}: read as columns of channels: {data.shape[1]} channels of "
                f"{data.shape[0]} samples (channels lie along an array's shorter axis); pass "
                "layout='columns' (--layout columns) to say so, or 'rows' if they are "
                "samples", TimeReadWarning, stacklevel=3)
        data = data.T
    out = {"data": data, "fs": None, "labels": None, "excitation": None, "quantities": None,
           "t0": None}
    if suffix == ".npz":
        if "fs" in arrays:
            out["fs"] = _scalar(path, arrays, "fs")
        if "t0" in arrays:
            out["t0"] = _scalar(path, arrays, "t0")
        if "labels" in arrays:
            out["labels"] = labels_from_strings(arrays["labels"], path)
        if "quantities" in arrays:
            out["quantities"] = [q or None
                                 for q in labels_from_strings(arrays["quantities"], path)]
        if "excitation" in arrays:
            flags = arrays["excitation"]
            if flags.dtype != bool or flags.ndim != 1:
                raise SpecbasisError(
                    f"path: {quoted(path)} has an 'excitation' of dtype {flags.dtype} and "
                    f"shape {flags.shape}; expected one bool per channel"
                )
            out["excitation"] = flags.tolist()
    auto = isinstance(time_channel, str) and time_channel == "auto"
    # One channel alone is a signal, never its own time axis; an archive that stores fs
    # and labels its channels, none of them the time (as write_time's do), holds signals
    # only: an evenly rising one (an encoder's angle, a counter) is not the time.
    signals_only = one or (out["fs"] is not None and out["labels"] is not None
                           and len(out["labels"]) == data.shape[0]
                           and not any(_TIME_HEADER.match(lab) for lab in out["labels"]))
    return _take_time(path, out, None if auto and signals_only else time_channel,
                      fs, out["fs"] is not None)


def _columns(shape, layout, n_described=None) -> bool:
    """Whether a 2-D array's channels are its columns: ``layout``, else the axis as long
    as the archive's per-channel arrays (``n_described``), else its shorter axis."""
    if layout not in LAYOUTS:
        raise SpecbasisError(f"layout: {layout!r} is not a layout; expected one of "
                             + ", ".join(repr(v) for v in LAYOUTS))
    if layout == "auto":
        if n_described is not None and n_described in shape:
            return shape[0] != n_described
        # A recording holds more samples than channels; a square array is read as rows.
        return shape[0] > shape[1]
    return layout == "columns"


def _described(arrays, suffix):
    """How many channels an archive's labels, excitation or quantities describe, or None."""
    if suffix != ".npz":
        return None
    for key in ("labels", "excitation", "quantities"):
        if key in arrays and np.ndim(arrays[key]) == 1:
            return int(np.shape(arrays[key])[0])
    return None


def time_axis(t) -> tuple[float, float] | None:
    """``(fs, t0)`` if ``t`` is a time axis (increasing, uniform to a quarter sample), else None.

    A rate whose whole number reproduces ``t`` to 1e-6 of a sample is returned as that
    whole number (a column written as ``k / 1000`` gives 1000, not its estimate from the
    span, which is off in the last digits).
    """
    n = t.size
    if n < 2:
        return None
    span = float(t[-1] - t[0])
    if not (np.isfinite(span) and span > 0) or not t[1] > t[0] or (n > 2 and not t[2] > t[1]):
        return None   # the first steps, as scalars: most signals end here
    # A few samples first: a signal is rarely increasing there, and then no pass is made.
    probe = t[::max(1, n // 64)]
    # t[k+1] > t[k] is t[k+1] - t[k] > 0 for floats (a difference of two floats is zero only
    # when they are equal), without an array of differences.
    if not np.all(probe[1:] > probe[:-1]) or not np.all(t[1:] > t[:-1]):
        return None
    dt = span / (n - 1)
    if dt == 0 or not np.isfinite((n - 1) / span):
        return None
    grid = _Grid(t)
    if grid.max_off(dt, np.multiply) > 0.25 * dt:
        return None
    rate = (n - 1) / span
    whole = round(rate)
    if whole >= 1 and grid.max_off(whole, np.divide) <= 1e-6 * dt:
        rate = float(whole)
    return rate, float(t[0])


class _Grid:
    """``max |t - (t[0] + k * step)|`` (or ``k / step``) over the samples ``k`` of ``t``.

    For float64 ``t`` in two buffers reused by both checks of :func:`time_axis`, with the
    very operations of the expression written out (so the same values); other dtypes by
    the expression itself, which promotes as numpy does.
    """

    def __init__(self, t):
        self.t = t
        self.k = np.arange(t.size, dtype=np.float64) if t.dtype == np.float64 else None
        self.work = None if self.k is None else np.empty_like(self.k)

    def max_off(self, step, op):
        t, k = self.t, self.k
        if k is None:
            return np.max(np.abs(t - (t[0] + op(np.arange(t.size), step))))
        w = op(k, step, out=self.work)
        if t[0] != 0:   # x + 0 is x (the grid is never -0): a pass saved on most axes
            w += t[0]
        w -= t          # -(t - grid): the same magnitude
        return np.abs(w, out=w).max()


def _take_time(path, out, time_channel, fs, stored_fs, first_only=False):
    """Find the time channel (``time_channel``: "auto", an index, a label, None) and take it out."""
    data, labels = out["data"], out["labels"]
    out["n_file_channels"], out["time_index"] = data.shape[0], None
    if data.size == 0:   # no channel or no sample to judge: refused as empty, not misread
        raise EmptyDataError(
            f"path: {quoted(path)} holds no samples (an empty array: {data.shape[0]} "
            f"channel(s) of {data.shape[1]} sample(s)); it must hold channels of samples")
    if time_channel is None or (isinstance(time_channel, str)
                                and time_channel.strip().lower() == "none"):
        return out
    if isinstance(time_channel, str) and time_channel == "auto":
        named = [i for i, lab in enumerate(labels or ()) if _TIME_HEADER.match(lab)]
        # A CSV file's time comes first; an array's may be any channel, but only one long
        # enough that a signal cannot look like it by chance (3 random samples can).
        scan = named or ([0] if first_only else
                         [i for i in range(data.shape[0]) if data.shape[1] >= _MIN_AUTO])
        axes = {i: time_axis(data[i]) for i in scan}
        found = [i for i in scan if axes[i] is not None]
        if named and not found and fs is not None:
            found = named[:1]  # named the time, and fs= given: its spacing is not checked
        if len(found) > 1:
            raise SpecbasisError(
                f"time_channel: {quoted(path)} has {len(found)} channels that each look like "
                f"a time axis (increasing, evenly spaced): {_names(found, labels)}; name the "
                "time with --time-channel INDEX|LABEL (time_channel=), or none")
        if not found:
            if named and fs is None and not stored_fs:
                raise SpecbasisError(
                    f"fs: {quoted(path)} stores no sampling rate and its time channel "
                    f"{_names(named[:1], labels)} is no time axis: {_why_not(data[named[0]])}"
                    "; resample it, or pass fs= in Hz (command line: --fs)")
            if fs is None and not stored_fs:
                raise SpecbasisError(
                    f"fs: {quoted(path)} stores no sampling rate and no channel is a time "
                    f"axis (increasing, evenly spaced; the first: {_why_not(data[0])}); pass "
                    "fs= in Hz (command line: --fs), or name the time channel "
                    "(--time-channel)")
            return out
        k = found[0]
        axis = axes[k]        # judged once: the scan holds every channel it may take
    else:
        k = _channel(path, time_channel, labels, data.shape[0])
        axis = time_axis(data[k])
    if axis is None and (fs is None or not _named(labels, k, time_channel)):
        raise SpecbasisError(
            f"time_channel: channel {_names([k], labels)} of {quoted(path)} is no time axis: "
            f"{_why_not(data[k])}; resample it, or pass fs= (command line: --fs) with "
            "--time-channel none")
    rate, t0 = axis if axis is not None else (None, float(data[k, 0]))
    if stored_fs and rate is not None and not np.isclose(rate, out["fs"], rtol=1e-3, atol=0):
        raise SpecbasisError(
            f"path: {quoted(path)} stores fs {out['fs']:.9g} Hz, but its time channel "
            f"{_names([k], labels)} is sampled at {rate:.9g} Hz; repair one of them")
    if not stored_fs:
        out["fs"] = rate
    if out["t0"] is None:
        out["t0"] = t0
    elif rate is not None and abs(out["t0"] - t0) > 0.25 / rate:
        # Two clocks for one recording, as for fs: neither is taken over the other.
        raise SpecbasisError(
            f"path: {quoted(path)} stores t0 {out['t0']:.9g} s, but its time channel "
            f"{_names([k], labels)} starts at {t0:.9g} s; repair one of them")
    keep = [i for i in range(data.shape[0]) if i != k]
    if not keep:
        raise SpecbasisError(
            f"path: {quoted(path)} holds only its time axis ({_names([k], labels)}); expected "
            "channels beside it (or pass --time-channel none if it is a channel)")
    # The time first or last: the others are a slice (no copy before TimeData's own).
    rest = data[1:] if k == 0 else data[:-1] if k == data.shape[0] - 1 else data[keep]
    out["data"], out["time_index"] = rest, k
    for key in ("labels", "quantities", "excitation"):
        if out[key] is not None and len(out[key]) == data.shape[0]:
            out[key] = [out[key][i] for i in keep]
    return out


def _named(labels, k, time_channel) -> bool:
    """Whether channel ``k`` is the time by its header label or by an explicit choice."""
    return not (isinstance(time_channel, str) and time_channel == "auto") or bool(
        labels and _TIME_HEADER.match(labels[k]))


def _channel(path, choice, labels, n) -> int:
    """The channel ``choice`` names: an index (int or digits) or a label of the file."""
    text = str(choice).strip()
    if isinstance(choice, int | np.integer) and not isinstance(choice, bool) or text.isdigit():
        k = int(text)
        if 0 <= k < n:
            return k
        raise SpecbasisError(f"time_channel: index {k} is out of range; {quoted(path)} has "
                             f"{n} channels, 0..{n - 1} (the time included)")
    if labels:
        for i, lab in enumerate(labels):
            if lab.strip() == text.removeprefix("="):
                return i
    raise SpecbasisError(
        f"time_channel: {text!r} is no channel of {quoted(path)} (its labels: "
        f"{', '.join(labels) if labels else 'none, give an index 0..' + str(n - 1)}); expected "
        "an index, a label or none")


def _names(indices, labels) -> str:
    return ", ".join(f"{i} ({labels[i]!r})" if labels else str(i) for i in indices)


def _why_not(t) -> str:
    """Why samples ``t`` are no time axis, in words."""
    n = t.size
    if n < 2:
        return "one sample"
    steps = np.diff(t)
    if not np.all(steps > 0):
        k = int(np.argmin(steps > 0))
        return f"it does not increase (row {k + 1}: {t[k + 1]:.9g} after {t[k]:.9g})"
    dt = float(t[-1] - t[0]) / (n - 1)
    if not np.isfinite(1 / dt):
        return (f"its spacing of {dt:.6g} s puts the rate 1/dt beyond the float range "
                "(check the time's units)")
    off = np.abs(t - (t[0] + dt * np.arange(n)))
    k = int(np.argmax(off))
    return (f"not uniformly sampled: row {k} at {t[k]:.9g} s lies {off[k] / dt:.3g} sampling "
            f"intervals off the grid of {dt:.6g} s")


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
        if "data" not in loaded.files:
            raise SpecbasisError(
                f"path: {quoted(path)} lacks the array 'data'; a time-data archive holds "
                f"'data' and 'fs' (or a time channel in 'data'; optionally "
                f"{list(OPTIONAL_KEYS)}), this one {sorted(loaded.files)}"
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


def _read_csv(path, fs, time_channel):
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
    if labels is not None and len(labels) != table.shape[1]:
        raise SpecbasisError(
            f"path: {quoted(path)} has {len(labels)} header fields over {table.shape[1]} "
            "columns; expected one label per column"
        )
    out = {"data": table.T, "excitation": None, "quantities": None, "fs": None, "t0": None,
           "labels": labels}
    if fs is None and table.shape[1] < 2 and time_channel == "auto":
        raise SpecbasisError(
            f"path: {quoted(path)} has one column, taken as the time; expected channels after "
            "it (or pass fs= if the column is a channel)"
        )
    return _take_time(path, out, time_channel, fs, False, first_only=True)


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
