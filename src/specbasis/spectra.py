"""Auto- and cross-spectral matrices of time records: segments, windows and averages.

:func:`cross_spectra` turns excitation and response records into the averaged
spectral matrices ``G_xx``, ``G_yx`` and ``G_yy`` that the FRF estimators of
:mod:`specbasis.frfestimate` divide. Averages are taken over records (the
impacts of a hammer test, the repeats of a measurement) and over overlapped
segments of each record (Welch's method, for random excitation).
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field

import numpy as np

from . import progress
from ._validate import choice, finite_array, integer, real_number
from .budget import check_memory, memory_budget
from .errors import ShapeError, SpecbasisError

__all__ = ["DETRENDS", "SPECTRA_WINDOWS", "Spectra", "cross_spectra", "record_spectra"]

#: Windows :func:`cross_spectra` applies ("none" and "rect" are the same).
SPECTRA_WINDOWS = ("hann", "none", "rect", "force", "exponential", "force+exponential")

#: Trend removal per segment before the window: the segment's mean, or nothing.
DETRENDS = ("constant", None)

#: Decay of the exponential window at the record's end when none is given.
DEFAULT_DECAY = 0.01

# Without force_window, the force window ends one pulse width after the pulse, the
# pulse being where |f| stays above this fraction of its peak.
_PULSE_LEVEL = 0.05


@dataclass(frozen=True, eq=False)
class Spectra:
    """Averaged one-sided spectral matrices of excitations ``x`` and responses ``y``.

    With ``X`` and ``Y`` the DFTs of a windowed segment, ``G_uv = E[U V^H]``
    averaged over segments, so ``G_uv[f, i, j] = E[U_i conj(V_j)]`` and
    ``y = H x`` gives ``G_yx = H G_xx``.

    Attributes
    ----------
    frequencies : numpy.ndarray, shape (n_freq,)
        Frequency lines, Hz, from 0 to the Nyquist frequency.
    Gxx : numpy.ndarray, complex, shape (n_freq, n_in, n_in)
        Excitation spectral matrix (Hermitian at every line).
    Gyx : numpy.ndarray, complex, shape (n_freq, n_out, n_in)
        Cross spectra of the responses with the excitations.
    Gyy : numpy.ndarray, real, shape (n_freq, n_out)
        Response auto-spectra.
    n_averages : int
        Number of segments averaged (records times segments per record).
    window : str
        The windows applied, in words (with the force window's cut-off and
        the exponential window's decay).
    decay_rate : float
        Decay rate ``σ`` of the exponential window, 1/s (0 without one):
        ``w(t) = exp(-σ t)``.
    Gyy_matrix : numpy.ndarray, complex, shape (n_freq, n_out, n_out), optional
        Full response spectral matrix, when asked for (``response_matrix=True``).

    Notes
    -----
    The scaling is that of a one-sided spectral density (``scipy.signal.csd``
    with ``scaling="density"``): ``2 / (fs Σ w²)`` with ``w`` the response
    channels' window, halved at 0 Hz and at the Nyquist line. One scalar
    scales every channel, so FRFs and coherences do not depend on it.
    """

    frequencies: np.ndarray
    Gxx: np.ndarray
    Gyx: np.ndarray
    Gyy: np.ndarray
    n_averages: int
    window: str = "rect"
    decay_rate: float = 0.0
    Gyy_matrix: np.ndarray | None = field(default=None)

    @property
    def n_in(self) -> int:
        return self.Gxx.shape[1]

    @property
    def n_out(self) -> int:
        return self.Gyx.shape[1]

    def positive_lines(self) -> Spectra:
        """The spectra without the 0 Hz line (where detrended records carry nothing)."""
        return self.lines(self.frequencies > 0)

    def lines(self, keep) -> Spectra:
        """The spectra at some lines: ``keep`` a boolean mask or indices of ``frequencies``."""
        full = None if self.Gyy_matrix is None else self.Gyy_matrix[keep]
        return Spectra(self.frequencies[keep], self.Gxx[keep], self.Gyx[keep], self.Gyy[keep],
                       self.n_averages, self.window, self.decay_rate, full)

    def __repr__(self) -> str:
        return (
            f"Spectra({self.n_out} responses x {self.n_in} excitations, "
            f"{self.frequencies.size} lines to {self.frequencies[-1]:.6g} Hz, "
            f"{self.n_averages} averages, window {self.window})"
        )


def cross_spectra(
    x,
    y,
    fs: float,
    *,
    window: str = "hann",
    segment: int | None = None,
    overlap: float = 0.5,
    detrend: str | None = "constant",
    force_window: float | None = None,
    exponential_decay: float | None = None,
    response_matrix: bool = False,
) -> Spectra:
    """Averaged auto- and cross-spectral matrices of excitation and response records.

    Parameters
    ----------
    x : array_like, shape (n_samples,), (n_in, n_samples) or (n_records, n_in, n_samples)
        Excitation signals (forces), real, one row per channel; a leading
        axis holds records (impacts, repeats) that are averaged.
    y : array_like, shape of ``x`` with n_out channels
        Response signals recorded with ``x``.
    fs : float
        Sampling rate, Hz.
    window : {"hann", "none", "rect", "force", "exponential", "force+exponential"}
        ``"hann"`` for random excitation; ``"none"``/``"rect"`` for periodic,
        burst or transient signals that fit the segment; ``"force"``: the
        excitation unity up to ``force_window`` seconds, then zero (the
        responses untouched); ``"exponential"``: every channel times
        ``exponential_decay ** (k / (n - 1))``; ``"force+exponential"``: both.
    segment : int, optional
        Samples per segment (Welch averaging). Default: each record is one
        segment.
    overlap : float, default 0.5
        Fraction in [0, 1) by which consecutive segments overlap
        (``round(overlap * segment)`` samples).
    detrend : {"constant", None}
        Subtract each segment's mean before the window (``scipy.signal.csd``'s
        default), or not.
    force_window : float, optional
        Cut-off of the force window, s from the record's start (samples
        ``k < force_window * fs`` are kept). Default: one pulse width after
        the end of the latest force pulse (where ``|x|`` falls below 5 % of
        its peak) of any record; needs whole records (no ``segment``).
    exponential_decay : float, optional
        Value in (0, 1] of the exponential window at the record's last
        sample (default 0.01).
    response_matrix : bool
        Also form the full response matrix ``Gyy_matrix`` (for the square
        MIMO H2 estimator).

    Returns
    -------
    Spectra

    Raises
    ------
    SpecbasisError
        Shapes that disagree, a segment longer than the records, an overlap
        outside [0, 1), window options that do not fit the window.

    Notes
    -----
    Segments start every ``segment - round(overlap * segment)`` samples and
    the last incomplete one is dropped, as in ``scipy.signal.csd``; every
    segment of every record counts as one average. See :class:`Spectra` for
    the scaling. The segments are transformed ``CHUNK_BYTES`` (8 MiB) at a time
    (fewer under a small memory budget) and their products summed, so the
    memory needed is that of the spectral matrices and one chunk, whatever the
    records' length; a refusal names the segment, whose lines set it. ``x`` and
    ``y`` are first joined into one array of records (a copy, within the
    budget); :func:`~specbasis.frfestimate.estimate_frf` reads its records where
    they lie.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> x = rng.standard_normal(4096)
    >>> y = np.convolve(x, [0.5, 0.25])[:4096]                 # y[k] = 0.5 x[k] + 0.25 x[k-1]
    >>> sp = cross_spectra(x, y, fs=100.0, segment=256)
    >>> sp.n_averages, sp.Gyx.shape
    (31, (129, 1, 1))
    >>> H1 = sp.Gyx[:, 0, 0] / sp.Gxx[:, 0, 0].real
    >>> bool(np.allclose(H1[10], 0.5 + 0.25 * np.exp(-2j * np.pi * 10 / 256), atol=0.02))
    True
    """
    x = _records("x", x)
    y = _records("y", y)
    if x.shape[0] != y.shape[0] or x.shape[2] != y.shape[2]:
        raise ShapeError(
            f"y: shape {y.shape} does not fit x {x.shape}; expected the same records and "
            "samples (records, channels, samples)"
        )
    fs = real_number("fs", fs, 0.0, strict=True)
    n_in = x.shape[1]
    check_memory(x.nbytes + y.nbytes, f"x, y: their records joined ({x.shape[0]} records "
                 f"of {n_in + y.shape[1]} channels x {x.shape[2]:,} samples)")
    return record_spectra([np.concatenate([x, y], axis=1)], range(n_in),
                          range(n_in, n_in + y.shape[1]), fs, window=window, segment=segment,
                          overlap=overlap, detrend=detrend, force_window=force_window,
                          exponential_decay=exponential_decay, response_matrix=response_matrix)


#: Segment DFTs are formed this many bytes at a time (a chunk of segments of every
#: channel, with the work space of their products), and the spectral matrices accumulated
#: chunk by chunk: the peak follows the spectral matrices, not the recording. The chunk's
#: buffers are made once and refilled; 8 MiB holds a few hammer records of a few channels
#: (or hundreds of short Welch segments) per pass.
CHUNK_BYTES = 8 * 2**20

# NumPy >= 2.0 writes a transform into a given array (a chunk's buffer, refilled).
_RFFT_OUT = "out" in inspect.signature(np.fft.rfft).parameters


@progress.scoped
def record_spectra(blocks, refs, outs, fs, *, window, segment, overlap, detrend, force_window,
                   exponential_decay, response_matrix, per_hz: bool = True,
                   exponents=None) -> Spectra:
    """:func:`cross_spectra` of validated blocks ``(n_records, n_ch, n_samples)`` of any lengths.

    ``refs`` and ``outs`` index the excitation and response channels of every block
    (the blocks are not copied: segments are taken, a chunk at a time, from them).
    Segments of all blocks are pooled; without ``segment`` the blocks must have equal
    lengths (each record is one segment). ``per_hz=False`` leaves out the density's
    ``1 / fs`` (the spectra are ``fs`` times the density): the FRF estimators' ratios do
    not depend on it, and at unit-scale signals the spectra then stay far inside the
    float range whatever ``fs``. ``exponents`` (one integer per channel of the blocks)
    scales each channel by ``2**-e`` (exact) as its segments are taken.
    """
    window = choice("window", window, SPECTRA_WINDOWS, "window")
    detrend = _detrend(detrend)
    refs, outs = np.asarray(refs, dtype=int), np.asarray(outs, dtype=int)
    lengths = sorted({b.shape[2] for b in blocks})
    if segment is None:
        if len(lengths) > 1:
            raise SpecbasisError(
                f"segment: the records have different lengths ({', '.join(map(str, lengths))} "
                "samples), so they cannot each be one average; give segment= (samples) to "
                "cut equal segments"
            )
        n_seg, n_overlap = lengths[0], 0
    else:
        n_seg = integer("segment", segment, 2, expected="an integer number of samples >= 2")
        if n_seg > lengths[0]:
            raise SpecbasisError(
                f"segment: {n_seg} samples is longer than the shortest record "
                f"({lengths[0]} samples, {lengths[0] / fs:.6g} s)"
            )
        overlap = real_number("overlap", overlap, 0.0)
        if overlap >= 1:
            raise SpecbasisError(f"overlap: must be a fraction in [0, 1), got {overlap:g}")
        n_overlap = min(int(round(overlap * n_seg)), n_seg - 1)
    uses_force, uses_exp = "force" in window, "exponential" in window
    if force_window is not None and not uses_force:
        raise SpecbasisError(f"force_window: only applies to a force window, not {window!r}")
    if exponential_decay is not None and not uses_exp:
        raise SpecbasisError(
            f"exponential_decay: only applies to an exponential window, not {window!r}")
    if uses_force and force_window is None:
        if n_seg != lengths[0] or len(lengths) > 1:
            raise SpecbasisError(
                "force_window: a force window on segments needs its cut-off (s) given; the "
                "default is found from the pulses of whole records"
            )
        force_window = _default_force_window([b[:, refs] for b in blocks], fs, detrend)
    wx, wy, described, rate = _windows(window, n_seg, fs, force_window, exponential_decay)

    step = n_seg - n_overlap
    # Every channel from the lowest used to the highest is transformed, in the blocks' order
    # (the callers use them all), so that segments are read where they lie, not gathered.
    lo, hi = int(min(refs.min(), outs.min())), int(max(refs.max(), outs.max())) + 1
    rect = bool((wx == 1).all() and (wy == 1).all())
    staged = not rect or exponents is not None
    ri, oi = _rows(refs - lo), _rows(outs - lo)
    # Rows that are no run of the transformed ones are gathered (copied) chunk by chunk.
    gathered = sum(rows.size for rows in (ri, oi) if isinstance(rows, np.ndarray))
    chunk = _check_spectra_memory(blocks, hi - lo, refs.size, outs.size, n_seg, step,
                                  response_matrix, staged, gathered)
    n_freq, n_in, n_out = n_seg // 2 + 1, refs.size, outs.size
    w = None if rect else _window_rows(wx, wy, refs - lo, hi - lo)
    scale2 = None if exponents is None else -np.asarray(exponents)[lo:hi][:, None, None]
    # The chunk's buffers, made once and refilled: fresh arrays of a chunk's size per chunk
    # would cost their page faults every time (more than the products on some machines).
    F = np.empty((hi - lo, chunk, n_freq), complex)
    T = np.empty((hi - lo, chunk, n_seg)) if staged else None
    P = np.empty((max(n_in, n_out), chunk, n_freq), complex)
    C = np.empty((n_in, chunk, n_freq), complex)
    R = np.empty((max(n_in, n_out), n_freq), complex)
    # Sums with the lines last, as the DFTs have them (every product is elementwise over
    # contiguous lines); Gyy as squares of the real and imaginary parts, side by side.
    sums = [np.zeros((n_in, n_in, n_freq), complex), np.zeros((n_out, n_in, n_freq), complex),
            np.zeros((n_out, 2 * n_freq))]
    if response_matrix:   # lines first: a product per line (n_out x m by m x n_out)
        sums.append(np.zeros((n_freq, n_out, n_out), complex))
    n_avg = 0
    spans = [(b[r, lo:hi], a, min(a + chunk, (b.shape[2] - n_seg) // step + 1))
             for b in blocks for r in range(b.shape[0])
             for a in range(0, (b.shape[2] - n_seg) // step + 1, chunk)]
    groups = _grouped(spans, chunk)
    tail = _force_tail(wx) if detrend else None
    phase = progress.phase("cross-spectra", total=len(groups))  # per chunk of segments
    for group in groups:
        D = _segment_dfts(group, F, T, n_seg, step, detrend, w, scale2, ri, tail)
        n_avg += D.shape[1]
        _add_products(D[ri], D[oi], P, C, R, sums)
        phase.advance()
    freqs = np.fft.rfftfreq(n_seg, 1.0 / fs)
    scale = np.full(freqs.size, 2.0 / ((fs if per_hz else 1.0) * float(np.sum(wy * wy)) * n_avg))
    scale[0] /= 2
    if n_seg % 2 == 0:
        scale[-1] /= 2
    def lines_first(s):
        return np.multiply(s.transpose(2, 0, 1), scale[:, None, None], order="C")

    full = sums[3] * scale[:, None, None] if response_matrix else None
    Gyy = (sums[2][:, 0::2] + sums[2][:, 1::2]).T * scale[:, None]
    return Spectra(freqs, lines_first(sums[0]), lines_first(sums[1]), np.ascontiguousarray(Gyy),
                   n_avg, described, rate, full)


def _check_spectra_memory(blocks, n_ch, n_in, n_out, n_seg, step, response_matrix,
                          staged, gathered=0) -> int:
    """Segments per chunk, after refusing spectral matrices that exceed the memory budget.

    Per segment of a chunk: the DFTs of its ``n_ch`` channels, their products with one
    channel's conjugate (the larger of the reference and response groups), the
    references' conjugates, the ``gathered`` channels' copies (rows that are no run of
    the transformed ones), for the responses' full matrix their transposed copies (two),
    and when ``staged`` the samples scaled and windowed before the transform. The sums of
    the spectral matrices are held beside them. The records themselves are not copied.
    """
    n_freq = n_seg // 2 + 1
    wide = max(n_in, n_out)
    per_segment = 16 * n_freq * (n_ch + wide + n_in + gathered
                                 + (2 * n_out if response_matrix else 0)) \
        + (8 * n_seg * n_ch if staged else 0)
    # Chunks gather segments across records (a hammer test's records are one segment
    # each: one batch of products per chunk, not per record).
    per_block = sum(b.shape[0] * ((b.shape[2] - n_seg) // step + 1) for b in blocks)
    sums = 16 * n_freq * (n_in * (n_in + n_out) + (n_out ** 2 if response_matrix else 0)
                          + n_out + wide)
    # The sums are turned (lines first) and scaled into new arrays at the end: twice the
    # sums. The chunk shrinks to half of what the budget leaves (the FFT's own work space
    # and the estimators' arrays need the rest), down to one segment: then the need is
    # refused.
    room = (memory_budget() // 2 - 2 * sums) // per_segment
    # The responses' full matrix (lines x n_out²) is added to once per chunk: 16 segments
    # or more a chunk keep that traffic under the products' own (as far as the budget lets).
    want = max(CHUNK_BYTES // per_segment, 16 if response_matrix else 1)
    chunk = max(1, min(per_block, want, room))
    needed = chunk * per_segment + 2 * sums
    remedy = ("give a shorter segment (fewer lines: the spectral matrices and each segment's "
              "DFT shrink with it)")
    if response_matrix:
        remedy += " or use H1 (H2 needs the responses' full spectral matrix)"
    check_memory(needed, f"segment: {n_seg:,} samples ({n_freq:,} lines) of {n_ch} "
                 f"channels, {chunk:,} segment(s) at a time", remedy)
    return chunk


def _records(name: str, value) -> np.ndarray:
    arr = finite_array(name, value)
    if np.iscomplexobj(arr):
        raise ShapeError(f"{name}: holds complex values; time signals are real")
    if arr.ndim not in (1, 2, 3):
        raise ShapeError(
            f"{name}: expected shape (n_samples,), (n_channels, n_samples) or "
            f"(n_records, n_channels, n_samples), got {arr.shape}"
        )
    return np.asarray(arr, dtype=float).reshape((1,) * (3 - arr.ndim) + arr.shape)


def _detrend(detrend):
    if detrend is None or detrend is False:
        return None
    return choice("detrend", detrend, ("constant",), "detrend")


def _grouped(spans, chunk: int) -> list[list]:
    """Consecutive ``(record, a, b)`` spans gathered into groups of at most ``chunk``
    segments (a span is never split: each holds at most ``chunk``)."""
    groups: list[list] = []
    size = chunk
    for span in spans:
        n = span[2] - span[1]
        if size + n > chunk:
            groups.append([])
            size = 0
        groups[-1].append(span)
        size += n
    return groups


def _rows(index) -> slice | np.ndarray:
    """``index`` as a slice when it is a run of consecutive rows (a view, not a copy)."""
    if index.size and (np.diff(index) == 1).all():
        return slice(int(index[0]), int(index[-1]) + 1)
    return index


def _window_rows(wx, wy, refs, n_ch) -> np.ndarray:
    """Each transformed channel's window ``(n_ch, 1, n_seg)``: ``wx`` for the references."""
    w = np.repeat(wy[None], n_ch, axis=0)
    w[refs] = wx
    return w


def _force_tail(wx) -> int | None:
    """Where a force window's zero tail starts (its baseline), or None without one."""
    zero = wx.ravel() == 0
    n_zero = zero.size - int(np.flatnonzero(~zero)[-1]) - 1 if (~zero).any() else zero.size
    return zero.size - n_zero if n_zero > 1 else None      # Hann's one zero is no tail


def _rfft_into(x, out) -> None:
    if _RFFT_OUT:
        np.fft.rfft(x, axis=-1, out=out)
    else:                                                      # NumPy < 2.0
        out[...] = np.fft.rfft(x, axis=-1)


def _segment_dfts(group, F, T, n_seg, step, detrend, w, scale2, refs, tail) -> np.ndarray:
    """DFTs of the windowed segments ``a:b`` of each ``(record, a, b)`` of ``group``:
    ``F[:, :m]`` filled, (n_ch, m, n_freq), the group's m segments in order.

    Segments are transformed where they lie unless they must first be scaled by the
    binary exponents ``scale2`` (n_ch, 1, 1) or windowed by ``w`` (n_ch, 1, n_seg): then
    they are staged in ``T``. ``refs`` are the excitation rows; ``tail`` where their force
    window's zero tail starts (its level is their offset), or None.
    """
    m = sum(b - a for _, a, b in group)
    k = 0
    for record, a, b in group:
        if b - a == 1:                     # one segment (a hammer record): a plain slice
            view = record[:, None, a * step:a * step + n_seg]
        else:
            view = np.lib.stride_tricks.sliding_window_view(record, n_seg, axis=-1)
            view = view[:, a * step:(b - 1) * step + 1:step]
        if T is None:
            _rfft_into(view, F[:, k:k + b - a])
        elif scale2 is not None:
            np.ldexp(view, scale2, out=T[:, k:k + b - a])
        else:
            T[:, k:k + b - a] = view
        k += b - a
    if T is not None:
        seg = T[:, :m]
        if detrend == "constant" and w is not None:
            offset = seg.mean(axis=-1, keepdims=True)
            if tail is not None:
                # A force window says there is no force where it is zero: the offset is the
                # level there (the baseline), not the record's mean, which holds the pulse.
                offset[refs] = seg[refs, :, tail:].mean(axis=-1, keepdims=True)
            seg -= offset
        if w is not None:
            seg *= w
        _rfft_into(seg, F[:, :m])
    D = F[:, :m]
    if detrend == "constant" and w is None:
        # Unwindowed, a segment's mean is its DFT's 0 Hz line alone: removing it zeroes that
        # line (exactly; subtracting it first would leave its round-off there).
        D[..., 0] = 0
    return D


def _add_products(X, Y, P, C, R, sums) -> None:
    """Add the segments' products to ``sums`` (lines last; the responses' full matrix, a
    product per line, lines first): ``X`` (n_in, m, n_freq) the references' DFTs, ``Y``
    (n_out, m, n_freq) the responses'; ``P``, ``C``, ``R`` work space (products,
    conjugates, their sums over the segments)."""
    m, n_in, n_out = X.shape[1], X.shape[0], Y.shape[0]
    Xc = np.conjugate(X, out=C[:n_in, :m])
    _products(sums[0], X, Xc, P, R)
    _products(sums[1], Y, Xc, P, R)
    if len(sums) > 3:
        # (n_freq, n_out, m) contiguous, so that each line's product is one BLAS call.
        Yt = np.ascontiguousarray(Y.transpose(2, 0, 1))
        sums[3] += np.matmul(Yt, Yt.conj().transpose(0, 2, 1))
    # |Y|^2 as the squares of the real and imaginary parts (interleaved, last axis).
    sq = np.square(Y.view(np.float64), out=P[:n_out, :m].view(np.float64))
    sums[2] += np.add.reduce(sq, axis=1, out=R[:n_out].view(np.float64))


def _products(acc, A, Bc, P, R) -> None:
    """``acc[:, j] += sum over segments of A * Bc[j]``, one column ``j`` at a time.

    Elementwise over contiguous lines and summed over the segments: no transposition of
    the DFTs and no batch of tiny matrix products (a product per line).
    """
    n, m = A.shape[0], A.shape[1]
    for j in range(Bc.shape[0]):
        if m == 1:                 # one segment (many channels): nothing to sum over
            acc[:, j] += np.multiply(A[:, 0], Bc[j, 0], out=R[:n])
            continue
        prod = np.multiply(A, Bc[j], out=P[:n, :m])
        acc[:, j] += np.add.reduce(prod, axis=1, out=R[:n])


def _windows(window, n, fs, force_window, decay):
    """Excitation and response window rows (1, n), their description and σ (1/s)."""
    ones = np.ones((1, n))
    if window == "hann":
        # Periodic Hann (scipy.signal.get_window's default for spectra).
        w = 0.5 - 0.5 * np.cos(2 * np.pi * np.arange(n) / n)
        return w[None], w[None], "hann", 0.0
    if window in ("none", "rect"):
        return ones, ones, "rect", 0.0
    wx, wy, words, rate = ones.copy(), ones.copy(), [], 0.0
    if "force" in window:
        cut = real_number("force_window", force_window, 0.0, strict=True)
        if cut > n / fs * (1 + 1e-12):
            raise SpecbasisError(
                f"force_window: {cut:g} s lies beyond the record's end ({n / fs:.6g} s)")
        kept = min(n, int(np.ceil(cut * fs - 1e-9)))
        if kept == 0:
            raise SpecbasisError(
                f"force_window: {cut:g} s keeps no sample of the force (they are "
                f"{1 / fs:.6g} s apart); give the pulse's length or more")
        wx[:, kept:] = 0.0
        words.append(f"force (cut-off {kept / fs:.6g} s, {kept} samples)")
    if "exponential" in window:
        d = DEFAULT_DECAY if decay is None else real_number("exponential_decay", decay, 0.0,
                                                           strict=True)
        if d > 1:
            raise SpecbasisError(
                f"exponential_decay: the window's value at the record's end must lie in "
                f"(0, 1], got {d:g}")
        k = np.arange(n)
        e = d ** (k / max(n - 1, 1))
        rate = -np.log(d) * fs / max(n - 1, 1)
        wx *= e
        wy *= e
        words.append(f"exponential (to {d:g} at {(n - 1) / fs:.6g} s, decay rate "
                     f"{rate:.6g} 1/s)")
    return wx, wy, " + ".join(words), float(rate)


def _default_force_window(xs, fs, detrend) -> float:
    """Cut-off (s): one pulse width after the latest end of a force pulse in any record."""
    cut = 0
    for block in xs:
        f = block - (block.mean(axis=-1, keepdims=True) if detrend else 0.0)
        a = np.abs(f)                                           # (n_rec, n_in, n)
        peak = a.argmax(axis=-1)
        low = a < _PULSE_LEVEL * np.take_along_axis(a, peak[..., None], -1)
        k = np.arange(a.shape[-1])
        after = low & (k > peak[..., None])
        before = low & (k < peak[..., None])
        end = np.where(after.any(-1), after.argmax(-1), a.shape[-1])
        begin = np.where(before.any(-1), a.shape[-1] - 1 - before[..., ::-1].argmax(-1), -1) + 1
        cut = max(cut, int((2 * end - begin).max()))
    return min(cut, xs[0].shape[-1]) / fs
