"""Saturated (clipped) channels: flat tops at a recording's extreme.

An amplifier or converter driven past its range holds the largest value it can give
for as long as the signal stays beyond it: runs of equal samples at the recording's
maximum or minimum. The FRFs of such a channel are wrong at every line (the lost
peaks' energy is spread over the band as harmonics), by as much as the clipping cuts
off, with nothing in the coherence of one average to show it.
:func:`find_saturation` finds the runs; :func:`saturation_message` says which FRFs
and averages they touch.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["MIN_RUN", "Clipping", "channel_extremes", "find_saturation", "saturation_message"]

#: A flat top is at least this many equal consecutive samples at the extreme.
MIN_RUN = 3

# The run is entered or left by a step larger than this many times the channel's
# resolution (the closest two of its distinct values): a quantised, oversampled smooth
# peak creeps onto its top code one quantum at a time, a clipped signal arrives at speed.
_STEP_FACTOR = 4.0

# The extreme lies this fraction of the channel's range away from its median: an
# excursion, not the baseline (a noise-free pulse's zeros are the minimum, no clipping).
_EXCURSION = 0.25


@dataclass(frozen=True)
class Clipping:
    """The flat tops of one channel.

    Attributes
    ----------
    channel : int
        Index of the channel in the recording.
    levels : tuple of float
        The extremes the samples are held at (the channel's units).
    runs : tuple of (int, int, int)
        ``(record, first, last)``: samples ``first..last`` (inclusive) of ``record``.
    """

    channel: int
    levels: tuple
    runs: tuple


def channel_extremes(records) -> tuple[np.ndarray, np.ndarray]:
    """Each channel's minimum and maximum over records ``(n_records, n_channels, n_samples)``.

    Returns
    -------
    lo, hi : numpy.ndarray, shape (n_channels,)
        One pass each over the samples (no copy): what :func:`find_saturation` and the
        FRF estimator's unit scaling both start from.
    """
    return records.min(axis=(0, 2)), records.max(axis=(0, 2))


def find_saturation(records, min_run: int = MIN_RUN, *, extremes=None) -> list[Clipping]:
    """The clipped channels of records ``(n_records, n_channels, n_samples)`` of one recording.

    Parameters
    ----------
    records : numpy.ndarray, shape (n_records, n_channels, n_samples)
        The records of one recording (impact records, or one whole recording); the
        extremes are each channel's over all of them.
    min_run : int
        Shortest flat top, samples.
    extremes : (numpy.ndarray, numpy.ndarray), optional
        :func:`channel_extremes` of ``records``, when already found.

    Returns
    -------
    list of Clipping
        One per channel holding a flat top: a run of ``min_run`` or more equal samples
        at the channel's maximum or minimum, that maximum or minimum an excursion (more
        than a quarter of the channel's range from its median) entered or left by a step
        of more than 4 times the channel's resolution (its closest two distinct values).
        A constant channel has none.
    """
    found = []
    lows, highs = channel_extremes(records) if extremes is None else extremes
    at = _extreme_counts(records, lows, highs)
    for c in range(records.shape[1]):
        x = records[:, c]
        hi, lo = float(highs[c]), float(lows[c])
        # A clean channel reaches each extreme once or twice: the median (a copy and a
        # partition of the channel) is only needed where an extreme is held.
        held = [v for v, k in ((lo, at[0, c]), (hi, at[1, c])) if hi != lo and k >= min_run]
        if not held:
            continue
        mid = float(np.median(x))
        runs, levels = [], []
        for level in held:
            if abs(level - mid) <= _EXCURSION * (hi - lo):
                continue
            flat = [(r, a, b) for r in range(x.shape[0])
                    for a, b in _flat_runs(x[r], level, min_run)]
            runs += flat
            levels += [level] if flat else []
        if runs:
            found.append(Clipping(c, tuple(levels), tuple(sorted(runs))))
    return found


def _extreme_counts(records, lows, highs) -> np.ndarray:
    """How many samples of each channel sit at its minimum and at its maximum, (2, n_ch).

    Channels are compared a group at a time (a mask of about 1 MiB: few calls for many
    short records, no mask of a long recording's size), and each one's mask counted by
    ``count_nonzero`` (a reduction of booleans along axes is many times slower).
    """
    n_rec, n_ch, n = records.shape
    per = max(1, 2**20 // (n_rec * n))
    out = np.empty((2, n_ch), np.intp)
    for a in range(0, n_ch, per):
        part = records[:, a:a + per]
        for row, level in enumerate((lows, highs)):
            mask = part == level[a:a + per, None]
            out[row, a:a + mask.shape[1]] = [np.count_nonzero(mask[:, j])
                                             for j in range(mask.shape[1])]
    return out


def _flat_runs(x, level, min_run):
    """``(first, last)`` of the runs of ``x == level`` of ``min_run`` or more, arrived at speed."""
    at = x == level
    if at.sum() < min_run:
        return []
    edges = np.diff(np.concatenate([[0], at.view(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    long = ends - starts + 1 >= min_run
    starts, ends = starts[long], ends[long]
    if starts.size == 0:
        return []
    values = np.unique(x)
    if values.size == 1:
        # Held at the extreme throughout (no way in or out to judge): the whole record.
        return [(0, x.size - 1)]
    # The channel's resolution: the closest two distinct values (a converter's step).
    quantum = float(np.diff(values).min())
    n = x.size
    step_in = np.where(starts > 0, np.abs(x[np.maximum(starts - 1, 0)] - level), 0.0)
    step_out = np.where(ends < n - 1, np.abs(x[np.minimum(ends + 1, n - 1)] - level), 0.0)
    fast = np.maximum(step_in, step_out) > _STEP_FACTOR * quantum
    return list(zip(starts[fast].tolist(), ends[fast].tolist(), strict=True))


def saturation_message(clip: Clipping, label: str, is_reference: bool, record_word: str,
                       n_records: int, segments=None) -> str:
    """One warning: the channel, its flat tops, and the FRFs and averages they make wrong.

    ``record_word`` names the records (``"impact record"``, ``"repeat"``); ``segments``
    is ``(n_seg, step, samples of each record)`` of Welch averaging, or None when each
    record is one average.
    """
    runs = clip.runs
    lengths = [b - a + 1 for _, a, b in runs]
    shown = ", ".join(f"{a}-{b}" + (f" of {record_word} {r}" if n_records > 1 else "")
                      for r, a, b in runs[:5])
    more = f" and {len(runs) - 5} more" if len(runs) > 5 else ""
    frfs = ("every FRF (it is a reference)" if is_reference
            else f"the FRFs of {label!r} (its row)")
    if segments is None:
        touched = sorted({r for r, _, _ in runs})
        share = (f"{len(touched)} of {n_records} {record_word}s ("
                 + ", ".join(map(str, touched[:10])) + (", ..." if len(touched) > 10 else "")
                 + ") hold them")
    else:
        n_seg, step, lengths_of = segments
        per = [(n - n_seg) // step + 1 for n in lengths_of]       # segments of each record
        hit = [np.zeros(p, bool) for p in per]
        for r, a, b in runs:
            # Segment s covers samples s*step .. s*step + n_seg - 1.
            first = max(0, -(-(a - n_seg + 1) // step))
            hit[r][first:min(per[r] - 1, b // step) + 1] = True
        n_hit, total = sum(int(h.sum()) for h in hit), sum(per)
        share = f"{100 * n_hit / total:.3g} % of the {total} segments ({n_hit}) hold them"
    return (f"source: channel {label!r} is clipped: {sum(lengths)} samples held at its "
            f"extreme{'s' if len(clip.levels) > 1 else ''} "
            f"{' and '.join(f'{v:.6g}' for v in clip.levels)} in {len(runs)} flat top(s) of "
            f"{min(lengths)}-{max(lengths)} equal samples (samples {shown}{more}); {share}. "
            f"Clipping spreads the lost peaks over the band, so every line of {frfs} is "
            "wrong there, by as much as the clipping cut off: re-record with more range, or "
            f"leave those {record_word}s out")
