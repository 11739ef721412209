"""Measured time signals: the channels of a test rig's recording, before any spectrum.

:class:`TimeData`
    ``data[channel, sample]`` sampled at ``fs`` Hz, with a label, an
    excitation flag and a physical quantity per channel, as read from files
    (:func:`specbasis.io.read_time`). The FRF estimators take it, or the
    impact records cut from it (:func:`specbasis.impacts.find_impacts`).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ._validate import real_number, str_sequence
from .coordinates import label_index, resolve_coordinates, spec_tokens, token_indices
from .errors import EmptyDataError, NonFiniteError, ShapeError, SpecbasisError
from .labels import label_key

__all__ = ["QUANTITIES", "TimeData"]

#: Physical quantities a channel may hold (None: unknown).
QUANTITIES = ("force", "displacement", "velocity", "acceleration")


def default_labels(n: int) -> list[str]:
    """``"1:+X"``, ``"2:+X"``, ...: the labels of unlabelled data, as :class:`FRFData` uses."""
    return [f"{i + 1}:+X" for i in range(n)]


def unique_labels(what: str, labels, n: int) -> tuple[str, ...]:
    """``labels`` as a tuple of ``n`` str naming ``n`` different channels.

    Labels are compared by :func:`specbasis.labels.label_key`, so ``"12:Z"``
    and ``"12:+Z"`` are one channel (and refused together).
    """
    labels = str_sequence(what, labels)
    if len(labels) != n:
        raise ShapeError(f"{what}: got {len(labels)} labels for {n} channels; expected one each")
    seen: dict = {}
    for text in labels:
        key = label_key(text)
        if key in seen:
            same = "" if seen[key] == text else f" (as {seen[key]!r})"
            raise SpecbasisError(
                f"{what}: {text!r}{same} names more than one channel; labels must be unique"
            )
        seen[key] = text
    return labels


def check_channels(n: int, labels, excitation, quantities):
    """Validated ``(labels, excitation, quantities)`` of ``n`` channels, defaults filled in.

    Shared by :class:`TimeData` and :class:`specbasis.impacts.Impacts`; the
    rules are those of :class:`TimeData`.
    """
    labels = str_sequence("labels", default_labels(n) if labels is None else labels)
    if len(labels) != n:
        raise ShapeError(f"labels: got {len(labels)} labels for {n} channels; expected one each")
    if quantities is None:
        quantities = (None,) * n
    else:
        quantities = _sequence("quantities", quantities, n)
        bad = [q for q in quantities if q is not None and q not in QUANTITIES]
        if bad:
            raise SpecbasisError(
                f"quantities: {bad[0]!r} is not a quantity; expected one of "
                + ", ".join(repr(q) for q in QUANTITIES) + " or None (unknown), one per channel"
            )
    if excitation is None:
        # Force channels drive the structure unless told otherwise (UFF ordinate type 13).
        excitation = tuple(q == "force" for q in quantities)
    else:
        excitation = _sequence("excitation", excitation, n)
        bad = [e for e in excitation if not isinstance(e, bool | np.bool_)]
        if bad:
            raise SpecbasisError(
                f"excitation: expected one bool per channel (True: an excitation channel), "
                f"got {bad[0]!r}"
            )
        excitation = tuple(bool(e) for e in excitation)
    # A driving point has a force and a response at one coordinate: labels are unique
    # among the excitation channels and among the responses, not across the two.
    for role in (True, False):
        unique_labels("labels", [t for t, e in zip(labels, excitation, strict=True)
                                 if e is role], sum(e is role for e in excitation))
    return labels, excitation, tuple(quantities)


def _sequence(what: str, values, n: int) -> tuple:
    if isinstance(values, str | bytes) or not hasattr(values, "__len__"):
        raise SpecbasisError(f"{what}: expected a sequence with one entry per channel, "
                             f"got {type(values).__name__} {values!r}")
    values = tuple(values.tolist() if isinstance(values, np.ndarray) else values)
    if len(values) != n:
        raise ShapeError(f"{what}: got {len(values)} entries for {n} channels; expected one each")
    return values


def signal_array(what: str, value, ndim: int, labels=None) -> np.ndarray:
    """``value`` as a read-only float64 array of rank ``ndim``, finite, non-empty: a
    read-only view of ``value`` when it is a C-contiguous float64 array, else a copy.

    A NaN or Inf is reported with its channel (by label when given) and sample.
    """
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{what}: cannot be read as a numeric array ({exc})") from None
    if arr.dtype == object or not (np.issubdtype(arr.dtype, np.number) or arr.dtype == bool):
        raise ShapeError(f"{what}: expected a numeric array, got dtype {arr.dtype}")
    if np.iscomplexobj(arr):
        raise ShapeError(f"{what}: holds complex values; time signals are real")
    if arr.ndim != ndim:
        shape = "(n_channels, n_samples)" if ndim == 2 else "(n_impacts, n_channels, n_samples)"
        raise ShapeError(f"{what}: expected a {ndim}-D array {shape}, got shape {arr.shape}")
    if arr.size == 0:
        raise EmptyDataError(f"{what}: is empty (shape {arr.shape}); it must hold samples")
    if arr.dtype == np.float64 and arr.flags.c_contiguous:
        # Shared, not copied: a recording of gigabytes is not held twice, and a hammer
        # test's files cost no copy (nor its page faults) each. The view is read-only, so
        # nothing reached through the result changes the samples; the caller's own array
        # keeps its flags, and changing it later changes the recording, as for any view.
        arr = arr.view()
    else:
        arr = np.array(arr, dtype=np.float64)
    # A sum is finite only if every term is (NaN and inf propagate): one pass, no mask of
    # the samples' size; an overflowing sum of finite samples is then checked in full.
    with np.errstate(over="ignore", invalid="ignore"):
        total = np.add.reduce(arr, axis=None)
    if not np.isfinite(total) and not np.isfinite(arr).all():
        bad = ~np.isfinite(arr)
        where = np.argwhere(bad)[0]
        channel = int(where[-2])
        name = f"channel {labels[channel]!r}" if labels is not None else f"channel {channel}"
        raise NonFiniteError(
            f"{what}: holds {int(bad.sum())} NaN or infinite value(s), the first in {name} "
            f"at index {tuple(int(i) for i in where)}; cut or repair those samples first"
        )
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class TimeData:
    """A multichannel recording: samples, sampling rate and what each channel is.

    Parameters
    ----------
    data : array_like, shape (n_channels, n_samples)
        Real, finite samples, one row per channel, in the units of its
        quantity. A C-contiguous float64 array is shared, not copied: ``data``
        is a read-only view of it (the caller's array keeps its own flags;
        changing its samples later changes the recording's, so pass
        ``arr.copy()`` to keep the recording apart). Other arrays are copied
        into float64.
    fs : float
        Sampling rate, Hz (> 0).
    labels : sequence of str, optional
        Unique channel labels, ``"node:direction"`` (``"12:+Z"``) where a
        UFF file gives them, or any text. Labels of one node and direction
        written differently (``"12:Z"``, ``"12:+Z"``) are one channel and
        refused together. Default: ``"1:+X"``, ``"2:+X"``, ...
    excitation : sequence of bool, optional
        True for the channels that measure the excitation (a hammer's or
        shaker's force), one per channel. Default: the channels whose
        quantity is ``"force"``.
    quantities : sequence of (str or None), optional
        What each channel measures: ``"force"``, ``"displacement"``,
        ``"velocity"``, ``"acceleration"``, or None (unknown). Default: all
        unknown.
    t0 : float, default 0.0
        Time of the first sample, s.

    Attributes
    ----------
    n_channels, n_samples : int
    duration : float
        Record length ``n_samples / fs``, s (the period a DFT of the record assumes).
    time : numpy.ndarray, shape (n_samples,)
        ``t0 + k / fs``, s.
    forces, responses : numpy.ndarray of intp
        Indices of the excitation and of the other channels.

    Raises
    ------
    ShapeError, NonFiniteError, EmptyDataError, SpecbasisError
        Shapes, values or channel descriptions that do not fit; the message
        names the argument.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(1000) / 1000.0
    >>> td = TimeData(np.vstack([np.exp(-t / 0.001), np.sin(40 * t)]), fs=1000.0,
    ...               labels=["1:+Z", "2:+Z"], quantities=["force", "acceleration"])
    >>> td
    TimeData(2 channels x 1000 samples, fs=1000 Hz (1 s), excitation: 1:+Z)
    >>> td.forces, td.channel("2:z")
    (array([0]), 1)
    """

    data: np.ndarray
    fs: float
    labels: Sequence[str] = None  # type: ignore[assignment]  # set in __post_init__
    excitation: Sequence[bool] = None  # type: ignore[assignment]  # set in __post_init__
    quantities: Sequence[str] = None  # type: ignore[assignment]  # set in __post_init__
    t0: float = 0.0

    def __post_init__(self):
        n = np.shape(self.data)[0] if np.ndim(self.data) == 2 else None
        labels, excitation, quantities = (self.labels, self.excitation, self.quantities)
        if n is not None:
            labels, excitation, quantities = check_channels(n, labels, excitation, quantities)
        data = signal_array("data", self.data, 2, labels if n is not None else None)
        fs = real_number("fs", self.fs, minimum=0.0, strict=True)
        n_samples = data.shape[1]
        if not (math.isfinite(math.pi * fs) and math.isfinite(n_samples / fs)):
            # A spectrum's lines reach pi fs rad/s; the record lasts n_samples / fs s.
            raise SpecbasisError(
                f"fs: {fs:g} Hz puts the spectrum's top line (pi fs rad/s) or the record's "
                f"length ({n_samples} samples / fs) beyond the float range; check the units "
                "(Hz)")
        t0 = real_number("t0", self.t0)
        object.__setattr__(self, "data", data)
        object.__setattr__(self, "fs", fs)
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "excitation", excitation)
        object.__setattr__(self, "quantities", quantities)
        object.__setattr__(self, "t0", t0)

    @property
    def n_channels(self) -> int:
        return self.data.shape[0]

    @property
    def n_samples(self) -> int:
        return self.data.shape[1]

    @property
    def duration(self) -> float:
        return self.n_samples / self.fs

    @property
    def time(self) -> np.ndarray:
        return self.t0 + np.arange(self.n_samples) / self.fs

    @property
    def forces(self) -> np.ndarray:
        return np.flatnonzero(self.excitation)

    @property
    def responses(self) -> np.ndarray:
        return np.flatnonzero(~np.asarray(self.excitation, dtype=bool))

    def channel(self, label) -> int:
        """Index of the channel named ``label``.

        Parameters
        ----------
        label : str
            A channel label; ``"node:direction"`` labels match on node and
            direction (``"12:z"`` finds ``"12:+Z"``), others exactly.

        Returns
        -------
        int

        Raises
        ------
        SpecbasisError
            No such channel (the message lists the labels there are), or
            ``label`` names the opposite direction of a channel (``"3:-Z"``
            for ``"3:+Z"``: its samples would have the other sign).
        """
        return channel_index(label, self.labels, "label")

    def select(self, channels) -> TimeData:
        """The recording of some channels, in the order given.

        Parameters
        ----------
        channels : str or sequence of (int or str)
            Zero-based indices, inclusive ranges or labels, as
            :func:`specbasis.coordinates.resolve_coordinates` reads them
            (``"0,2-3"``, ``"12:+Z,13:+Z"``, ``[0, "12:+Z"]``).

        Returns
        -------
        TimeData
            Same ``fs`` and ``t0``; labels, excitation flags and quantities
            of the kept channels.

        Raises
        ------
        SpecbasisError
            An unknown channel, one selected twice, an empty selection.
        """
        idx = resolve_coordinates(channels, self.labels, "channels")
        return TimeData(
            self.data[idx], self.fs, [self.labels[i] for i in idx],
            [self.excitation[i] for i in idx], [self.quantities[i] for i in idx], self.t0,
        )

    def with_excitation(self, labels) -> TimeData:
        """A copy with exactly the channels ``labels`` marked as excitation.

        Parameters
        ----------
        labels : str or sequence of (int or str)
            The excitation channels, as :meth:`select` takes them; an empty
            sequence marks none.

        Returns
        -------
        TimeData
            Same samples; ``excitation[i]`` is True for the named channels
            and False for the others.
        """
        marked = np.zeros(self.n_channels, dtype=bool)
        if not (hasattr(labels, "__len__") and not isinstance(labels, str) and len(labels) == 0):
            # A label that a force and a response share (a driving point) means the force.
            forces = [i for i, q in enumerate(self.quantities) if q == "force"]
            if _has_index(labels):
                forces = []  # an index counts every channel, not the force channels
            try:
                picked = [forces[i] for i in resolve_coordinates(
                    labels, [self.labels[i] for i in forces], "excitation")] if forces else None
            except SpecbasisError:
                picked = None
            if picked is None:
                picked = resolve_coordinates(labels, self.labels, "excitation")
            marked[picked] = True
        return TimeData(self.data, self.fs, self.labels, tuple(marked.tolist()),
                        self.quantities, self.t0)

    def __repr__(self) -> str:
        forces = ", ".join(self.labels[i] for i in self.forces) or "none"
        return (
            f"TimeData({self.n_channels} channel{'s' if self.n_channels != 1 else ''} x "
            f"{self.n_samples} samples, fs={self.fs:.6g} Hz ({self.duration:.4g} s), "
            f"excitation: {forces})"
        )


def _has_index(spec) -> bool:
    """Whether a channel specification holds an index or range (``1``, ``"1"``, ``"0 - 2"``)."""
    return any(token_indices(t, "excitation") is not None
               for t in spec_tokens("excitation", spec))


def channel_index(label, labels, what: str, among=None) -> int:
    """Index of the channel ``label`` among ``labels`` (see :meth:`TimeData.channel`).

    ``among`` (indices) are looked in first: a driving point's force and response
    share a label, and the caller knows which role it wants.
    """
    if isinstance(label, numbers.Integral) and not isinstance(label, bool | np.bool_):
        if 0 <= int(label) < len(labels):
            return int(label)
        raise SpecbasisError(
            f"{what}: channel index {label} is out of range; expected 0..{len(labels) - 1}"
        )
    if not isinstance(label, str):
        raise SpecbasisError(f"{what}: expected a channel label (str), got {label!r}")
    if among is not None and len(among):
        sub = [labels[i] for i in among]
        found = label_index(sub).find(label)
        if found is not None and found[1] > 0:
            return int(among[found[0]])
    hit = label_index(labels).find(label)
    available = ", ".join(labels[:12]) + (f", ... ({len(labels) - 12} more)"
                                          if len(labels) > 12 else "")
    if hit is None:
        raise SpecbasisError(f"{what}: no channel {label!r}; the channels are {available}")
    index, sign = hit
    if sign < 0:
        raise SpecbasisError(
            f"{what}: {label!r} names the opposite direction of channel {labels[index]!r}, "
            "whose samples would then have the other sign; name it as it is"
        )
    return index
