"""Impact (hammer) tests: the records of single hits cut out of a continuous recording.

:func:`find_impacts` finds the hammer hits on the force channel by a trigger
level, cuts a record of equal length around each (with a pretrigger before
the crossing) from every channel, and rejects double hits; the result,
:class:`Impacts`, holds the records an FRF estimator averages over.
"""

from __future__ import annotations

import statistics
import warnings
from dataclasses import dataclass, field

import numpy as np

from ._validate import choice, integer, real_number
from .errors import DoubleHitWarning, ShapeError, SpecbasisError, TimeReadWarning
from .timedata import TimeData, channel_index, check_channels, signal_array

__all__ = ["DOUBLE_HIT", "Impacts", "find_impacts", "pool_check", "pool_impacts"]

#: What :func:`find_impacts` does with an impact whose record holds a second hit.
DOUBLE_HIT = ("reject", "keep")

# Without a length, pulses closer than this fraction of the typical (median) spacing
# after an impact are its bounces: an operator hits at a steady pace, a bounce comes
# within a small part of it.
_BOUNCE_FRACTION = 0.25


@dataclass(frozen=True, eq=False)
class Impacts:
    """Equal-length records of the impacts of a hammer test, all channels.

    Parameters
    ----------
    records : array_like, shape (n_impacts, n_channels, n_record_samples)
        ``records[i, c, k]``: channel ``c`` at sample ``k`` of impact ``i``'s
        record; the trigger crossing is sample ``pretrigger``. Shared as a
        read-only view when C-contiguous float64, as ``TimeData.data`` is.
    starts : array_like of int, shape (n_impacts,)
        Index in the recording of each record's first sample.
    times : array_like, shape (n_impacts,)
        Trigger time of each impact (the first sample at or above the
        trigger level), s, on the recording's clock.
    rejected : tuple of (float, str)
        Trigger time (s) and reason of each impact left out.
    fs : float
        Sampling rate, Hz.
    labels, excitation, quantities : tuple
        Per channel, as in :class:`~specbasis.TimeData`.
    pretrigger : int, default 0
        Samples before the trigger crossing in each record.
    channel : int, optional
        Index of the force channel the impacts were found on.

    Attributes
    ----------
    n_impacts, n_channels, n_samples : int
        ``records.shape``.
    duration : float
        Length of one record, ``n_samples / fs``, s.
    forces, responses : numpy.ndarray of intp
        Indices of the excitation and of the other channels.
    """

    records: np.ndarray
    starts: np.ndarray
    times: np.ndarray
    rejected: tuple
    fs: float
    labels: tuple
    excitation: tuple
    quantities: tuple
    pretrigger: int = 0
    channel: int | None = field(default=None)

    def __post_init__(self):
        shape = np.shape(self.records)
        n_ch = shape[1] if len(shape) == 3 else None
        meta = (self.labels, self.excitation, self.quantities)
        if n_ch is not None:
            meta = check_channels(n_ch, *meta)
        records = signal_array("records", self.records, 3, meta[0] if n_ch else None)
        n_imp, n_ch, n_rec = records.shape
        starts = np.array(self.starts)
        if starts.shape != (n_imp,) or not np.issubdtype(starts.dtype, np.integer):
            raise ShapeError(
                f"starts: expected {n_imp} integer sample indices (one per record), got "
                f"shape {starts.shape} of dtype {starts.dtype}"
            )
        times = signal_array("times", np.reshape(self.times, (1, -1)), 2)[0]
        if times.shape != (n_imp,):
            raise ShapeError(f"times: expected {n_imp} trigger times, got {times.size}")
        rejected = tuple((float(t), str(why)) for t, why in self.rejected)
        pretrigger = integer("pretrigger", self.pretrigger, 0, n_rec - 1)
        if self.channel is not None:
            integer("channel", self.channel, 0, n_ch - 1)
        starts = starts.astype(np.intp)
        starts.setflags(write=False)
        object.__setattr__(self, "records", records)
        object.__setattr__(self, "starts", starts)
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "rejected", rejected)
        object.__setattr__(self, "fs", real_number("fs", self.fs, 0.0, strict=True))
        object.__setattr__(self, "labels", meta[0])
        object.__setattr__(self, "excitation", meta[1])
        object.__setattr__(self, "quantities", meta[2])
        object.__setattr__(self, "pretrigger", pretrigger)

    @property
    def n_impacts(self) -> int:
        return self.records.shape[0]

    @property
    def n_channels(self) -> int:
        return self.records.shape[1]

    @property
    def n_samples(self) -> int:
        return self.records.shape[2]

    @property
    def duration(self) -> float:
        return self.n_samples / self.fs

    @property
    def forces(self) -> np.ndarray:
        return np.flatnonzero(self.excitation)

    @property
    def responses(self) -> np.ndarray:
        return np.flatnonzero(~np.asarray(self.excitation, dtype=bool))

    def as_time_data(self, i: int) -> TimeData:
        """Impact ``i``'s record as a :class:`~specbasis.TimeData`.

        Its ``t0`` is the time of the record's first sample on the
        recording's clock, ``times[i] - pretrigger / fs``.
        """
        i = integer("i", i, -self.n_impacts, self.n_impacts - 1,
                    expected=f"an impact index in 0..{self.n_impacts - 1}")
        return TimeData(self.records[i], self.fs, self.labels, self.excitation,
                        self.quantities, float(self.times[i]) - self.pretrigger / self.fs)

    def __repr__(self) -> str:
        return (
            f"Impacts({self.n_impacts} impact{'s' if self.n_impacts != 1 else ''} x "
            f"{self.n_channels} channels x {self.n_samples} samples ({self.duration:.4g} s), "
            f"fs={self.fs:.6g} Hz, {len(self.rejected)} rejected)"
        )


def find_impacts(
    time_data: TimeData,
    *,
    channel=None,
    trigger: float = 0.1,
    pretrigger: float = 0.05,
    length: float | None = None,
    double_hit: str = "reject",
    level: float | None = None,
    min_spacing: float | None = None,
) -> Impacts:
    """Find the hammer impacts of a recording and cut one record around each.

    Parameters
    ----------
    time_data : TimeData
        The continuous recording, all channels.
    channel : int or str, optional
        The force channel to trigger on (index or label). Default: the one
        excitation channel. It is marked as excitation in the result.
    trigger : float, default 0.1
        Trigger level as a fraction (0, 1] of the largest force.
    pretrigger : float, default 0.05
        Time kept before each trigger crossing, s (rounded to whole samples).
        A recording that holds one impact (and its bounces) whose crossing
        comes sooner after the start is a triggered record, as an analyser
        saves it: the pretrigger is clamped to what it holds, and the record
        starts at its first sample (``Impacts.pretrigger`` says by how much).
    length : float, optional
        Length of every record, s (rounded to whole samples; more than
        ``pretrigger``). Default: the shortest spacing between the triggers
        of consecutive impacts, so that no record reaches into the next
        impact, clipped to the recording's end: no longer than the time
        from the last record's start to the end (for a single impact, the
        rest of the recording).
    double_hit : {"reject", "keep"}
        What to do with an impact whose record holds a second force pulse:
        leave it out, or keep it. Both warn.
    level : float, optional
        Absolute trigger level in the force channel's units; replaces
        ``trigger`` when given.
    min_spacing : float, optional
        Without ``length`` only: pulses within this time (s) after an
        impact's trigger are its double hits, later ones new impacts.
        Default: a quarter of the median spacing between the force pulses,
        the time from the last pulse to the recording's end counting as one
        spacing (so a single impact's bounce is told apart).

    Returns
    -------
    Impacts
        The accepted impacts in time order, ``records`` of shape
        ``(n_impacts, n_channels, n_record_samples)``.

    Warns
    -----
    DoubleHitWarning
        Per impact with a second pulse in its record, naming the impact
        (index in time order, trigger time) and the second pulse; whether it
        was rejected or kept.
    TimeReadWarning
        When, without ``length``, the last impact comes so close to the
        recording's end that it shortens every record below half the
        shortest spacing (``length=`` that spacing drops it instead). Per
        impact dropped because its record would start before the
        recording (the pretrigger is not recorded, or the force is already
        above the trigger level at the start) or end after it; not for the
        one impact of a triggered record, which is kept with its pretrigger
        clamped.

    Raises
    ------
    SpecbasisError
        No (or several) excitation channels and no ``channel``; a force
        channel without a value above the trigger level (the message gives
        the level and the peak force); every impact rejected (the message
        gives the reasons); options out of range.

    Notes
    -----
    The trigger looks at the force in the direction of its largest peak
    (``s f`` with ``s`` the sign of the largest ``|f|``), so a sensor mounted
    the other way round works, and the undershoot that often follows a hit
    in the other direction does not count as a second one. A force pulse
    starts at the first sample at or above the level and ends when the
    force falls below it again; every later pulse that starts inside an
    impact's record is a double hit of that impact, and the next impact is
    the first pulse after the record's end (as a triggered acquisition
    re-arms after each block).

    Examples
    --------
    >>> import numpy as np
    >>> fs, n = 1000.0, 4500
    >>> force = np.zeros(n)
    >>> force[[500, 1500, 2500, 3500]] = 1.0                  # four hits, 1 s apart
    >>> td = TimeData(np.vstack([force, np.roll(force, 3)]), fs, ["1:+Z", "2:+Z"],
    ...               quantities=["force", "acceleration"])
    >>> imp = find_impacts(td, pretrigger=0.01)
    >>> imp.n_impacts, imp.n_samples, imp.starts.tolist(), imp.times.tolist()
    (4, 1000, [490, 1490, 2490, 3490], [0.5, 1.5, 2.5, 3.5])
    """
    if not isinstance(time_data, TimeData):
        raise SpecbasisError(f"time_data: expected a TimeData, got {type(time_data).__name__}")
    td = time_data
    double_hit = choice("double_hit", double_hit, DOUBLE_HIT, "double-hit policy")
    c = _force_channel(td, channel)
    force = td.data[c]
    # The largest |f| from the two extremes: no |f| array (a copy of the channel).
    top, bottom = int(np.argmax(force)), int(np.argmin(force))
    up, down = force[top], -force[bottom]
    peak_at = top if up > down else bottom if down > up else min(top, bottom)  # the first
    peak = float(force[peak_at])
    if peak == 0:
        raise SpecbasisError(f"channel: the force channel {td.labels[c]!r} is zero throughout")
    if level is None:
        trigger = real_number("trigger", trigger, 0.0, strict=True)
        if trigger > 1:
            raise SpecbasisError(
                f"trigger: {trigger:g} is a fraction of the largest force, expected in (0, 1]; "
                "pass level= for an absolute level"
            )
        level = trigger * abs(peak)
    else:
        level = real_number("level", level, 0.0, strict=True)
    fs, n = td.fs, td.n_samples
    pre = _samples("pretrigger", pretrigger, fs, n)

    above = force >= level if peak > 0 else force <= -level
    onsets = np.flatnonzero(above & ~np.concatenate(([False], above[:-1])))
    if onsets.size == 0:
        raise SpecbasisError(
            f"level: no impact found on {td.labels[c]!r}: the trigger level {level:.6g} lies "
            f"above the peak force {abs(peak):.6g} (at {td.t0 + peak_at / fs:.6g} s); lower it"
        )
    if min_spacing is not None:
        min_spacing = real_number("min_spacing", min_spacing, 0.0, strict=True)
    if length is not None:
        n_rec = _samples("length", length, fs, n, strict=True)
    # Without a length, the pulses that start impacts (the others their bounces) decide
    # both whether the file is one triggered record and how long the records are.
    starting = _grouped(onsets, n, fs, min_spacing) if length is None else []
    if 0 < onsets[0] < pre and _one_impact(onsets, None if length is None else n_rec,
                                          starting):
        # A triggered record: the recorder kept less pretrigger than asked, and the file is
        # the record, from its first sample (as an analyser takes it), not an impact to drop.
        pre = int(onsets[0])
    if length is None:
        n_rec = _default_length(starting, pre, n, fs, td.t0)
        if n_rec <= pre:
            raise SpecbasisError(
                f"pretrigger: {pretrigger:g} s ({pre} samples) is no shorter than the records "
                f"the impacts leave room for, {n_rec / fs:.6g} s (the shortest spacing between "
                "them); shorten it, or pass length= or min_spacing="
            )
    else:
        if n_rec <= pre:
            raise SpecbasisError(
                f"length: {length:g} s ({n_rec} samples) must exceed the pretrigger "
                f"{pretrigger:g} s ({pre} samples)"
            )
    return _cut(td, c, onsets, pre, n_rec, double_hit, level)


def _samples(name: str, seconds, fs: float, n: int, strict: bool = False) -> int:
    """``seconds`` (>= 0, or > 0 if strict) in samples at ``fs``: at most the recording's ``n``."""
    seconds = real_number(name, seconds, 0.0, strict=strict)
    # Compared in seconds: 1e308 s times fs is no integer of samples.
    if seconds > n / fs:
        raise SpecbasisError(
            f"{name}: {seconds:g} s is longer than the recording ({n / fs:.6g} s, {n} samples)")
    return int(round(seconds * fs))


def _force_channel(td: TimeData, channel) -> int:
    if channel is not None:
        return channel_index(channel, td.labels, "channel", among=td.forces)
    forces = td.forces
    if forces.size == 1:
        return int(forces[0])
    if forces.size == 0:
        raise SpecbasisError(
            "channel: the recording has no excitation channel; name the hammer's force "
            f"channel (channel=..., one of {', '.join(td.labels)}) or mark it with "
            "with_excitation"
        )
    raise SpecbasisError(
        f"channel: the recording has {forces.size} excitation channels "
        f"({', '.join(td.labels[i] for i in forces)}); name the one to trigger on (channel=...)"
    )


def _grouped(onsets, n, fs, min_spacing) -> list[int]:
    """The pulses that start impacts (the others are their bounces), without a length."""
    if min_spacing is None:
        spacings = np.diff(np.concatenate((onsets, [n]))).tolist()
        # statistics.median: the same median, without numpy's partition set-up (most
        # recordings hold a few pulses, a triggered record's file one or two).
        gap = _BOUNCE_FRACTION * float(statistics.median(spacings))
    else:
        gap = min_spacing * fs
    impacts = [int(onsets[0])]
    for o in onsets[1:]:  # one step per pulse, not per sample
        if o - impacts[-1] >= gap:
            impacts.append(int(o))
    return impacts


def _one_impact(onsets, n_rec, starting) -> bool:
    """Whether the recording holds one impact (and its bounces): a triggered record.

    With a record length ``n_rec``, every pulse within it from the recording's start is
    that impact's; without, the bounce rule decides (``starting``, :func:`_grouped`'s).
    """
    if n_rec is not None:
        return bool(onsets[-1] < n_rec)
    return len(starting) == 1


def _default_length(impacts, pre, n, fs, t0) -> int:
    """Record length (samples): the shortest spacing between ``impacts`` (after bounces)."""
    # The last record may run to the recording's end, but no further (tail > pre always).
    tail = n - (impacts[-1] - pre)
    if len(impacts) == 1:
        return tail
    spacing = int(np.diff(impacts).min())
    if tail < spacing / 2:
        warnings.warn(
            f"find_impacts: the last impact (trigger at {t0 + impacts[-1] / fs:.6g} s) leaves "
            f"{tail / fs:.6g} s to the recording's end, so every record is cut to that instead "
            f"of the shortest spacing between impacts, {spacing / fs:.6g} s; pass "
            f"length={spacing / fs:.6g} to keep the longer records and drop the last impact",
            TimeReadWarning, stacklevel=3,
        )
    return min(spacing, tail)


def _cut(td, c, onsets, pre, n_rec, double_hit, level) -> Impacts:
    fs, n, t0 = td.fs, td.n_samples, td.t0
    kept, rejected = [], []
    i = number = 0
    while i < onsets.size:
        o = int(onsets[i])
        start, stop = o - pre, o - pre + n_rec
        j = int(np.searchsorted(onsets, stop, side="left"))
        j = max(j, i + 1)
        t = t0 + o / fs
        name = f"impact {number} (trigger at {t:.6g} s)"
        if start < 0 or o == 0:
            why = ("the force is above the trigger level at the recording's start" if o == 0
                   else f"its pretrigger starts {-start / fs:.6g} s before the recording")
            warnings.warn(f"find_impacts: dropped {name}: {why}", TimeReadWarning, stacklevel=3)
            rejected.append((t, why))
        elif stop > n:
            why = (f"its record of {n_rec / fs:.6g} s runs {(stop - n) / fs:.6g} s past the "
                   "recording's end")
            warnings.warn(f"find_impacts: dropped {name}: {why}; a length= of at most "
                          f"{(n - start) / fs:.6g} s keeps it", TimeReadWarning, stacklevel=3)
            rejected.append((t, why))
        elif j > i + 1:
            second = t0 + int(onsets[i + 1]) / fs
            why = (f"double hit: {j - i - 1} more force pulse(s) above {level:.6g} in its "
                   f"record, the first at {second:.6g} s ({second - t:.6g} s after the trigger)")
            action = "rejected" if double_hit == "reject" else "kept, as double_hit='keep' asks"
            warnings.warn(
                f"find_impacts: {name} {action}: {why}; if that pulse is the next impact rather "
                f"than a bounce, pass a length= below {second - t + pre / fs:.6g} s",
                DoubleHitWarning, stacklevel=3,
            )
            if double_hit == "reject":
                rejected.append((t, why))
            else:
                kept.append(start)
        else:
            kept.append(start)
        number += 1
        i = j
    if not kept:
        reasons = "; ".join(f"at {t:.6g} s: {why}" for t, why in rejected)
        raise SpecbasisError(
            f"time_data: no impact left on {td.labels[c]!r}: all {len(rejected)} found were "
            f"rejected ({reasons})"
        )
    starts = np.asarray(kept, dtype=np.intp)
    if starts.size == 1:
        # One record (a triggered record's file): a view of the recording, no copy.
        records = td.data[None, :, starts[0]:starts[0] + n_rec]
    else:
        # (n_channels, n_impacts, n_rec) by one fancy index, then impacts first.
        records = td.data[:, starts[:, None] + np.arange(n_rec)].transpose(1, 0, 2)
    excitation = list(td.excitation)
    excitation[c] = True
    return _built(records, starts, t0 + (starts + pre) / fs, tuple(rejected), fs, td.labels,
                  tuple(excitation), td.quantities, pre, c)


def _built(records, starts, times, rejected, fs, labels, excitation, quantities, pretrigger,
           channel) -> Impacts:
    """An Impacts of records taken from validated TimeData, without copying or checking them.

    The samples come from a TimeData (read-only, finite, float64) or a fresh array made
    of them here; copying them again (``Impacts(...)`` does) would double the job's peak.
    """
    records = np.asarray(records)
    if records.flags.writeable:  # a fresh array made here: nobody else holds it
        records.setflags(write=False)
    starts = np.asarray(starts, dtype=np.intp)
    times = np.asarray(times, dtype=np.float64)
    for a in (starts, times):
        a.setflags(write=False)
    imp = object.__new__(Impacts)
    for name, value in (("records", records), ("starts", starts), ("times", times),
                        ("rejected", tuple(rejected)), ("fs", float(fs)),
                        ("labels", tuple(labels)), ("excitation", tuple(excitation)),
                        ("quantities", tuple(quantities)), ("pretrigger", int(pretrigger)),
                        ("channel", channel)):
        object.__setattr__(imp, name, value)
    return imp


def pool_impacts(found) -> Impacts:
    """The impacts of several recordings (repeats of one test) as one :class:`Impacts`.

    Parameters
    ----------
    found : sequence of Impacts
        Each recording's impacts: one sampling rate, the same channels and
        the same record length.

    Returns
    -------
    Impacts
        Every record, in the order given; ``starts`` and ``times`` stay on
        each recording's own clock; ``pretrigger`` and ``channel`` are the
        first's (a triggered record's pretrigger may be clamped differently
        in each).

    Raises
    ------
    SpecbasisError
        No impacts given, or recordings that differ in sampling rate,
        channels or record length.
    """
    found = pool_check(found)
    first = found[0]
    if len(found) == 1:
        return first
    # The records of Impacts are validated already: one copy (the pooled array), not two.
    return _built(np.concatenate([i.records for i in found]),
                  np.concatenate([i.starts for i in found]),
                  np.concatenate([i.times for i in found]),
                  tuple(r for i in found for r in i.rejected), first.fs, first.labels,
                  first.excitation, first.quantities, first.pretrigger, first.channel)


def pool_check(found, what: str = "found") -> list:
    """``found`` as a list of Impacts that pool: one rate, the same channels and length.

    Raises
    ------
    SpecbasisError
        Naming the first that differs from the first one, and in what.
    """
    found = list(found)
    if not found or not all(isinstance(i, Impacts) for i in found):
        raise SpecbasisError(f"{what}: expected a non-empty sequence of Impacts")
    first = found[0]
    for k, imp in enumerate(found[1:], 1):
        for key in ("fs", "labels", "excitation", "quantities", "n_samples"):
            if getattr(imp, key) != getattr(first, key):
                raise SpecbasisError(
                    f"{what}: impacts {k} differ from impacts 0 in {key} "
                    f"({getattr(imp, key)!r} against {getattr(first, key)!r}); pooled "
                    "impacts need one sampling rate, the same channels and record length")
    return found
