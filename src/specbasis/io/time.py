"""Read and write measured time signals, choosing the format from the suffix.

Every format lives in its own module (:mod:`.time_uff` for UFF dataset
58/58b time records, :mod:`.time_arrays` for ``.npz``/``.npy``/``.csv``,
:mod:`.tdms` for LabVIEW TDMS); this module applies one set of rules at the
door (a missing sampling rate, labels and excitation given by the caller,
validation as a :class:`specbasis.TimeData`) and makes every write atomic.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from .._atomic import atomic_path
from .._typing import PathLike
from .._validate import real_number
from ..coordinates import resolve_coordinates, spec_tokens, token_indices
from ..errors import SpecbasisError, TimeFileNotFoundError, TimeReadWarning
from ..timedata import TimeData
from . import tdms, time_arrays, time_uff
from ._common import check_input_file, format_of, quoted

__all__ = [
    "TIME_FORMATS", "TimeData", "TimeFileNotFoundError", "TimeReadWarning", "file_indices",
    "read_time", "write_time",
]

_FORMATS = {s: m for m in (time_uff, time_arrays, tdms) for s in m.SUFFIXES}

#: Supported suffixes (lower case, with the dot) and what each format holds.
TIME_FORMATS = MappingProxyType(
    {s: _FORMATS[s].DESCRIPTIONS[s] for s in sorted(_FORMATS)})

# Any exception from a format reader (numpy, zlib, pyuff, npTDMS raise many unrelated
# classes on a damaged file) means the file cannot be read as that format.
_READ_ERRORS = (Exception,)
# A sampling rate given with fs= may refine the file's (ASCII UFF keeps 6 digits), not
# replace a different one.
_FS_RTOL = 1e-3


def _format_of(path: PathLike) -> tuple[Path, Any]:
    return format_of(path, _FORMATS, "time-data", TIME_FORMATS)


def read_time(
    path: PathLike, *, fs: float | None = None, labels: Sequence[str] | None = None,
    excitation: Sequence[bool] | Sequence[str] | None = None,
    time_channel: int | str | None = "auto", layout: str = "auto",
) -> TimeData:
    """Read a multichannel time recording from a file; the suffix picks the format.

    Parameters
    ----------
    path : str or os.PathLike
        ``.uff``/``.unv`` (UFF dataset 58/58b time records, one per
        channel), ``.npz`` (``data``, ``fs`` and optional ``labels``,
        ``excitation``, ``quantities``, ``t0``, as :func:`write_time` writes
        them), ``.npy`` (one array of channels), ``.csv`` (one column per
        channel; optional header of labels) or ``.tdms`` (LabVIEW; needs
        npTDMS). An array's or CSV file's time channel gives the sampling
        rate and is taken out (``time_channel``).
    fs : float, optional
        Sampling rate, Hz, for files that store none (``.npy`` or ``.csv``
        without a time channel, TDMS without ``wf_increment``). For files
        that store one, or hold a time channel, it must agree to 0.1 % and
        then replaces it (ASCII UFF keeps only 6 digits).
    labels : sequence of str, optional
        Channel labels replacing the file's, one per channel (the time
        channel left out). Default for files without labels: ``"k:+X"``
        with ``k`` the channel's 1-based position in the file, the time
        channel counted (rows time, force, acceleration are ``"2:+X"``,
        ``"3:+X"``).
    excitation : str or sequence of (int or str), optional
        The excitation channels (labels or indices, as
        :meth:`TimeData.with_excitation` takes them), replacing the file's
        marks (UFF: the records of ordinate type 13, excitation force).
        Indices count the file's channels as stored, from 0, the time
        channel included: rows time, force, acceleration have the force at
        index 1.
    time_channel : "auto", int, str or None
        ``.npy``/``.npz``/``.csv`` only: the channel that is the time axis
        (s). ``"auto"``: the one channel that is increasing and evenly
        spaced (to a quarter of a sampling interval), or the CSV column
        named ``t``/``time``; an index (counting the file's channels, from
        0) or label names it; None or ``"none"``: every channel is a signal.
    layout : {"auto", "rows", "columns"}
        ``.npy``/``.npz`` only: the channels of a 2-D array are its rows or
        its columns; ``"auto"``: its shorter axis (rows if square).

    Returns
    -------
    TimeData

    Warns
    -----
    TimeReadWarning
        UFF records other than time records skipped (named); TDMS channels
        without numeric samples skipped (named).

    Raises
    ------
    TimeFileNotFoundError
        No file at ``path`` (also a ``FileNotFoundError``).
    SpecbasisError
        Unknown suffix; a damaged or truncated file (naming the path); a
        file with no time record; channels of different sampling, length or
        start; a file without a sampling rate and no ``fs=`` (the message
        says ``fs=`` / ``--fs``); an ``fs`` that disagrees with the file's;
        labels or excitation that do not fit; TDMS without npTDMS installed;
        a time channel that is none (not increasing, not evenly spaced),
        several channels that each look like one, ``time_channel`` or
        ``layout`` for a format without channels of its own.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> import numpy as np
    >>> from specbasis.timedata import TimeData
    >>> td = TimeData(np.random.default_rng(0).normal(size=(2, 512)), 1024.0,
    ...               ["1:+Z", "2:+Z"], quantities=["force", "acceleration"])
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "hammer.uff"
    >>> back = read_time(write_time(path, td, binary=True))     # UFF dataset 58b, exact
    >>> back
    TimeData(2 channels x 512 samples, fs=1024 Hz (0.5 s), excitation: 1:+Z)
    >>> bool(np.array_equal(back.data, td.data))
    True
    >>> import shutil; shutil.rmtree(path.parent)
    """
    path, fmt = _format_of(path)
    if fs is not None:
        fs = real_number("fs", fs, minimum=0.0, strict=True)
    arrays = fmt is time_arrays
    if not arrays and (layout != "auto" or not (isinstance(time_channel, str)
                                                and time_channel == "auto")):
        what = "layout" if layout != "auto" else "time_channel"
        raise SpecbasisError(f"{what}: applies to .npy, .npz and .csv files; "
                             f"{quoted(path)} stores its time axis itself")
    check_input_file(path, TimeFileNotFoundError, "a time-data file")
    try:
        raw = (fmt.read(path, fs=fs, time_channel=time_channel, layout=layout) if arrays
               else fmt.read(path, fs=fs))
    except SpecbasisError:
        raise
    except _READ_ERRORS as exc:
        raise SpecbasisError(
            f"path: {quoted(path)} cannot be read as {fmt.DESCRIPTIONS[path.suffix.lower()]}: "
            f"{type(exc).__name__}: {exc}"
        ) from exc
    rate = _rate(path, raw["fs"], fs)
    at = raw.get("time_index")
    if labels is None and raw["labels"] is None and at is not None:
        labels = [f"{k + 1}:+X" for k in range(raw["n_file_channels"]) if k != at]
    if excitation is not None and at is not None:
        excitation = file_indices(excitation, at, raw["n_file_channels"])
    flags = raw["excitation"]
    n = np.shape(raw["data"])[0]
    if excitation is not None and _indices_only(excitation):
        # Marked before the channels are checked: a driving point's force and response
        # may share a label only once they are told apart.
        picked = resolve_coordinates(excitation, None, "excitation", n=n)
        flags, excitation = [i in picked for i in range(n)], None
    data = raw["data"]
    if isinstance(data, np.ndarray) and data.dtype == np.float64 and data.flags.c_contiguous:
        data.setflags(write=False)  # the reader's own array: TimeData shares it, no copy
    try:
        td = TimeData(
            data, rate, raw["labels"] if labels is None else labels,
            flags, raw["quantities"],
            0.0 if raw["t0"] is None else raw["t0"],
        )
    except SpecbasisError as exc:  # the file's contents (or labels=) do not fit
        raise type(exc)(f"path: {quoted(path)}: {exc}") from None
    if excitation is not None:
        td = td.with_excitation(excitation)
    return td


def _indices_only(spec) -> bool:
    """Whether every entry of a channel specification is an index or a range of them."""
    return all(token_indices(t, "excitation") is not None
               for t in spec_tokens("excitation", spec))


def file_indices(spec, time_index: int, n_file: int) -> list:
    """Channel indices of ``spec`` counted in the file as indices of the channels read.

    The file's channel ``time_index`` (its time axis) was taken out, so indices
    past it shift down by one; labels are left as they are.

    Raises
    ------
    SpecbasisError
        An index naming the time channel, or beyond the file's channels.
    """
    out: list = []
    for token in spec_tokens("excitation", spec):
        named = token_indices(token, "excitation")
        if named is None:
            out.append(token)   # a label: the channels read carry it
            continue
        for k in named:
            if k == time_index:
                raise SpecbasisError(
                    f"excitation: index {k} is the file's time channel; an excitation is a "
                    f"force channel (indices count the file's channels, 0..{n_file - 1}, the "
                    "time included)")
            if not 0 <= k < n_file:
                raise SpecbasisError(
                    f"excitation: index {k} is out of range; the file has {n_file} channels, "
                    f"0..{n_file - 1}, the time channel ({time_index}) included")
            out.append(k - (k > time_index))
    return out


def _rate(path, stored, given) -> float:
    if stored is None:
        if given is None:
            raise SpecbasisError(
                f"fs: {quoted(path)} stores no sampling rate; pass fs= in Hz (command line: "
                "--fs)"
            )
        return given
    if given is None:
        return stored
    if not np.isclose(given, stored, rtol=_FS_RTOL, atol=0):
        raise SpecbasisError(
            f"fs: {given:.9g} Hz differs from the {stored:.9g} Hz that {quoted(path)} stores; "
            "leave fs out to use the file's rate"
        )
    return given


def write_time(path: PathLike, time_data: TimeData, *, binary: bool = False) -> Path:
    """Write a time recording to a file atomically; the suffix picks the format.

    Parameters
    ----------
    path : str or os.PathLike
        ``.uff``/``.unv``, ``.npz``, ``.npy`` (samples only: ``fs`` and
        labels are lost) or ``.csv``; missing folders are created. Written
        to a temporary file beside it, renamed over ``path`` once complete.
    time_data : TimeData
    binary : bool, default False
        UFF only: write dataset 58b (doubles, sample times exact) instead of
        ASCII 58 (samples to 12 significant digits, the sampling interval
        and start to 6, the format's limit).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    SpecbasisError
        Unknown suffix or ``.tdms`` (read only); ``time_data`` not a
        :class:`TimeData`; labels that UFF cannot hold (it needs
        ``"node:direction"``); ``binary`` for another format.
    """
    path, fmt = _format_of(path)
    if not isinstance(time_data, TimeData):
        raise SpecbasisError(f"time_data: expected a TimeData, got {type(time_data).__name__}")
    if fmt is tdms:
        raise SpecbasisError(f"path: {quoted(path)}: TDMS files are read, not written; write "
                             ".uff, .npz or .csv")
    if binary and fmt is not time_uff:
        raise SpecbasisError(f"binary: only UFF files have a binary variant, not {path.suffix}")
    with atomic_path(path) as tmp:
        fmt.write(tmp, time_data, binary=binary)
    return path
