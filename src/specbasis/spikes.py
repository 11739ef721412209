"""Isolated spikes in frequency responses: one value far above the lines beside it.

A structural FRF is smooth between lines; a single value orders of magnitude above
its neighbours, where the other responses show nothing, is a corrupted value (a
dropout in the force channel, an overload, a unit slip in one entry of a file), not
dynamics. Left in, it dominates the spectral basis and every least-squares fit (one
value of 1e308 made every sensor "redundant"). :func:`check_spikes` warns
(:class:`~specbasis.SpikeWarning`) naming each one, and refuses values so far above
their neighbours that no structure could produce them.
"""

from __future__ import annotations

import os
import sys
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .errors import SpecbasisError, SpikeWarning

__all__ = ["REFUSE_FACTOR", "SPIKE_FACTOR", "Spike", "check_frf_spikes", "check_spikes",
           "find_spikes"]

#: A value this many times the largest of the (up to four) lines beside it, in a response
#: whose neighbours at that line show no such peak, is a spike. A lightly damped
#: resonance sampled at its peak stands ``Δω / (ζ ω)`` above the lines ``Δω`` away:
#: 1e3 needs ζ below 1e-5 at 1 % line spacing, lighter than any built structure.
SPIKE_FACTOR = 1e3
#: A spike this many times its neighbours is refused (where the check refuses).
REFUSE_FACTOR = 1e8
# A response "peaks too" at a line when it stands this far above its own neighbours;
# a spike is a resonance when at least half the other responses peak there too.
_PEAK = 10.0
_HALF_WIDTH = 2  # lines each side that form the envelope
_CHUNK = 1 << 22  # values per block of rows, to bound the temporaries


@dataclass(frozen=True)
class Spike:
    """One isolated spike: ``X[row, column]``, ``factor`` times the lines beside it.

    ``load_case`` is the load case's rank (0, 1, ... in ascending order) and
    ``line`` the value's position among that load case's lines in ascending
    frequency: for FRFs ``H[line, row, load_case]``.
    """

    row: int
    column: int
    load_case: int
    line: int
    value: float
    factor: float


def _ordering(N: int, load_case, omega):
    """Columns in (load case, frequency) order, each one's load-case rank and position."""
    lc = np.zeros(N, dtype=np.intp) if load_case is None else np.asarray(load_case)
    key = np.arange(N) if omega is None else np.asarray(omega)
    order = np.lexsort((key, lc))
    rank = np.unique(lc, return_inverse=True)[1].reshape(-1)[order]
    first = np.r_[True, rank[1:] != rank[:-1]]
    starts = np.maximum.accumulate(np.where(first, np.arange(N), 0))
    return order, rank, np.arange(N) - starts


def _factors(a: np.ndarray, rank: np.ndarray):
    """Each value over the largest of the lines beside it in its load case (NaN: no basis)."""
    env = np.zeros_like(a)
    count = np.zeros(a.shape[1], dtype=np.intp)
    N = a.shape[1]
    for k in range(1, _HALF_WIDTH + 1):
        if k >= N:
            break
        same = rank[k:] == rank[:-k]
        np.maximum(env[:, :-k], np.where(same, a[:, k:], 0.0), out=env[:, :-k])
        np.maximum(env[:, k:], np.where(same, a[:, :-k], 0.0), out=env[:, k:])
        count[:-k] += same
        count[k:] += same
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        factor = np.where((env > 0) & (count >= 2), a / env, np.nan)
    return factor


def find_spikes(X, load_case=None, omega=None) -> list[Spike]:
    """The isolated spikes of forced responses or FRFs, largest factor first.

    Parameters
    ----------
    X : array_like, complex, shape (R, N)
        Responses, a row per coordinate and a column per (line, load case);
        finite (checked by the caller).
    load_case : array_like of int, shape (N,), optional
        Load case of each column (default: one).
    omega : array_like, shape (N,), optional
        Frequency of each column, to order the lines of each load case; default:
        the columns' order.

    Returns
    -------
    list of Spike
        Values at least :data:`SPIKE_FACTOR` times the largest of the up to
        ``2 × 2`` lines beside them in their load case, at lines where fewer than
        half of the other (nonzero) responses stand 10 times above
        their own neighbours (where most do, it is a resonance sampled at its
        peak, however sharp: an undamped model evaluated at a natural frequency).
    """
    X = np.asarray(X)
    R, N = X.shape
    order, rank, position = _ordering(N, load_case, omega)
    peaks = np.zeros(N, dtype=np.intp)
    alive = np.zeros(N, dtype=np.intp)
    found = []
    step = max(1, _CHUNK // max(N, 1))
    for r0 in range(0, R, step):
        # |x| of complex values does not overflow or square: the check is scale-free.
        a = np.abs(X[r0:r0 + step][:, order])
        factor = _factors(a, rank)
        peaks += np.sum(factor > _PEAK, axis=0)
        alive += np.sum(a > 0, axis=0)
        for i, j in zip(*np.nonzero(factor >= SPIKE_FACTOR), strict=True):
            found.append((r0 + int(i), int(j), float(a[i, j]), float(factor[i, j])))
    spikes = []
    for row, j, value, factor in found:
        others = alive[j] - 1
        resonance = others > 0 and (peaks[j] - 1) >= 0.5 * others
        if not resonance:
            spikes.append(Spike(row, int(order[j]), int(rank[j]), int(position[j]), value,
                                factor))
    return sorted(spikes, key=lambda s: -s.factor)


def _default_name(spike: Spike, omega) -> str:
    at = f"X[{spike.row}, {spike.column}] (coordinate {spike.row}, load case {spike.load_case}"
    if omega is not None:
        w = float(np.asarray(omega)[spike.column])
        at += f", ω = {w:.6g} rad/s = {w / (2 * np.pi):.6g} Hz"
    return at + ")"


def _outside_stacklevel() -> int:
    """``stacklevel`` for a warning issued by the caller of this function that names the
    first frame outside specbasis (ResponseData is built by users, by ``from_frf`` and by
    the library itself, each a different depth below the user's line)."""
    package = os.path.dirname(os.path.abspath(__file__))
    frame, level = sys._getframe(1), 1
    # "<string>": the __init__ that dataclasses generate for ResponseData.
    while frame.f_back is not None and (frame.f_code.co_filename.startswith(package)
                                        or frame.f_code.co_filename == "<string>"):
        frame, level = frame.f_back, level + 1
    return level


def check_spikes(X, load_case=None, omega=None, *, what: str = "X",
                 name: Callable[[Spike], str] | None = None, refuse: bool = True,
                 stacklevel: int | None = None) -> list[Spike]:
    """Warn about the isolated spikes of ``X``; refuse those no structure could give.

    Parameters
    ----------
    X, load_case, omega
        As for :func:`find_spikes`.
    what : str
        The argument's name, for the messages.
    name : callable, optional
        ``name(spike) -> str`` saying where a spike is (FRF labels, say); default:
        its row, column, load case and frequency.
    refuse : bool
        Raise on spikes of :data:`REFUSE_FACTOR` or more (else only warn).
    stacklevel : int, optional
        Passed on to :func:`warnings.warn`; default: the first frame outside specbasis.

    Returns
    -------
    list of Spike
        What was found (and warned about).

    Raises
    ------
    SpecbasisError
        ``refuse`` and a value at least :data:`REFUSE_FACTOR` times its neighbours.
    """
    spikes = find_spikes(X, load_case, omega)
    if not spikes:
        return spikes
    where = name or (lambda s: _default_name(s, omega))
    top = spikes[0]
    head = (f"{what}: {len(spikes)} isolated spike(s), the largest at {where(top)}: "
            f"|value| {top.value:.3g}, {top.factor:.3g} times the largest of the lines "
            "beside it")
    more = "; ".join(where(s) for s in spikes[1:6]) + ("; ..." if len(spikes) > 6 else "")
    tail = (f" (also at {more})" if more else "") + (
        " — a corrupted value (a force dropout, an overload, a unit slip in one entry), "
        "not dynamics")
    if refuse and top.factor >= REFUSE_FACTOR:
        raise SpecbasisError(
            f"{head}{tail}: no structure's response peaks like that, and it would decide "
            "the basis and every fit alone; remove or re-measure that line")
    warnings.warn(SpikeWarning(
        f"{head}{tail}: the other responses show no resonance there; it dominates the basis "
        "and every fit: remove or re-measure that line", spikes),
        stacklevel=_outside_stacklevel() if stacklevel is None else stacklevel)
    return spikes


def check_frf_spikes(H, omega, responses, references, *, what: str = "H",
                     refuse: bool = True, stacklevel: int | None = None) -> list[Spike]:
    """:func:`check_spikes` on FRFs, naming each spike by its labels and frequency.

    Parameters
    ----------
    H : numpy.ndarray, complex, shape (n_freq, n_out, n_in)
        FRFs, lines in ascending frequency; finite.
    omega : numpy.ndarray, shape (n_freq,)
        Frequencies, rad/s.
    responses, references : sequence of str
        Labels of the outputs and inputs.
    what, refuse, stacklevel
        As for :func:`check_spikes`.

    Returns
    -------
    list of Spike
        ``row`` the response, ``load_case`` the reference, ``line`` the frequency
        line of each spike.
    """
    n_freq, n_out, n_in = H.shape
    X = np.moveaxis(H, 0, -1).reshape(n_out, n_in * n_freq)

    def name(s: Spike) -> str:
        w = float(omega[s.line])
        return (f"response {responses[s.row]}, reference {references[s.load_case]}, "
                f"line {s.line + 1} of {n_freq} ({w / (2 * np.pi):.6g} Hz)")

    return check_spikes(X, np.repeat(np.arange(n_in), n_freq), np.tile(omega, n_in),
                        what=what, name=name, refuse=refuse, stacklevel=stacklevel)
