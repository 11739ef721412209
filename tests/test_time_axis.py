"""specbasis.io.time_arrays.time_axis against its definition written out plainly.

The truth: increasing (every difference > 0), within a quarter of the mean step of the
span's grid t0 + k dt, and the whole rate when its grid t0 + k / rate holds t to 1e-6
of a step; the same verdict, rate and t0 for every axis and signal below, bit for bit.
"""

from __future__ import annotations

import numpy as np
import pytest

from specbasis.io.time_arrays import time_axis


def definition(t):
    n = t.size
    if n < 2:
        return None
    span = float(t[-1] - t[0])
    if not (np.isfinite(span) and span > 0) or not np.all(np.diff(t) > 0):
        return None
    dt = span / (n - 1)
    if dt == 0 or not np.isfinite((n - 1) / span):
        return None
    if np.max(np.abs(t - (t[0] + dt * np.arange(n)))) > 0.25 * dt:
        return None
    rate = (n - 1) / span
    whole = round(rate)
    if whole >= 1 and np.max(np.abs(t - (t[0] + np.arange(n) / whole))) <= 1e-6 * dt:
        rate = float(whole)
    return rate, float(t[0])


def axes():
    rng = np.random.default_rng(0)
    n = 4096
    k = np.arange(n)
    for fs in (25600.0, 1000.0, 3.0, 1 / 3, 2.5e6, 44100.0 * (1 + 1e-9)):
        for t0 in (0.0, -0.0, 12.5, -3.0, 1e9):
            yield t0 + k / fs
            yield t0 + k * (1 / fs)
            for jitter in (1e-9, 0.1, 0.2499, 0.2501, 0.4):   # in steps
                yield t0 + (k + jitter * rng.uniform(-1, 1, n)) / fs
    yield (k / 1000.0).astype(np.float32)
    yield k.astype(np.int64) * 3
    yield np.r_[k[:100], k[101:]] / 1000.0                         # a missing sample
    yield np.r_[k[:100], k[99:]] / 1000.0                          # a repeated one
    yield np.r_[0.0, 0.5, np.nan, 1.5, 2.0]
    yield np.r_[0.0, 0.5, np.inf, 1.5, 2.0]
    yield np.r_[0.0, 1.0, 0.5, 1.5, 2.0]                           # decreasing at row 2
    yield np.r_[1.0, 0.5, 2.0, 3.0, 4.0]                           # decreasing at row 1
    # Steps below the float spacing at t0: the grid itself rounds into a staircase, so t
    # on it lies on the grid and still does not increase.
    yield 2.0**30 + np.arange(4097) * (3 * 2.0**-24)          # steps of 1, 1, 0, 1, ... ulps
    yield np.r_[0.0, 1e-320, 2e-320, 3e-320]                       # subnormal steps
    yield np.r_[0.0, 1e-300, 2e-300, 3e-300]                       # rate beyond the floats
    yield np.array([1.0, 2.0])
    yield np.array([2.0, 1.0])
    yield np.array([1.0])
    for _ in range(20):                                            # signals
        yield rng.standard_normal(n)
        yield np.cumsum(rng.random(n))                             # increasing, not even


def test_time_axis_answers_as_its_definition_on_axes_and_signals():
    checked = [(t, time_axis(t), definition(t)) for t in axes()]
    for t, got, want in checked:
        assert got == want, (t[:4], t.dtype, got, want)
    verdicts = [got is not None for _, got, _ in checked]
    assert sum(verdicts) > 100 and verdicts.count(False) > 100   # both kinds, many of each


@pytest.mark.filterwarnings("ignore::numpy.exceptions.ComplexWarning")
def test_a_complex_axis_is_judged_as_its_definition_judges_it():
    t = np.arange(64) / 8.0 + 0j
    assert time_axis(t) == definition(t) == (8.0, 0.0)
