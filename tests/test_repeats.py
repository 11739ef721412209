"""Tests of specbasis.repeats.refuse_identical: copies refused, different data never.

The truth is numpy.array_equal over every pair (what refuse_identical did before it
grouped arrays by fingerprint): the same pairs must be refused, naming the same two.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from specbasis.errors import SpecbasisError
from specbasis.repeats import FINGERPRINT_SAMPLES, fingerprint, refuse_identical


def first_equal_pair(values):
    """The pair the all-pairs rule refuses: the first later array equal to an earlier one."""
    for k in range(len(values)):
        for m in range(k):
            if np.array_equal(values[k], values[m]):
                return k, m
    return None


def refused(values):
    names = [f"run {k}" for k in range(len(values))]
    try:
        refuse_identical(values, names, "samples")
    except SpecbasisError as exc:
        later, _, rest = str(exc).partition(": holds the same samples as ")
        return names.index(later), names.index(rest.partition(";")[0])
    return None


def test_arrays_alike_at_every_fingerprint_sample_but_different_elsewhere_are_not_refused():
    rng = np.random.default_rng(0)
    a = rng.standard_normal((5, 25_600))
    b = a.copy()
    b[2, 1_001] += 1e-12          # off the fingerprint's evenly spaced samples
    assert fingerprint(a) == fingerprint(b)   # so the full compare has to tell them apart
    assert refused([a, b]) is None
    assert refused([a, b, a.copy()]) == (2, 0)


def test_a_byte_copy_is_refused_naming_the_later_run_and_the_first_it_copies():
    rng = np.random.default_rng(1)
    runs = [rng.standard_normal((3, 4_096)) for _ in range(6)]
    runs.insert(4, runs[1].copy())
    runs.append(runs[1].copy())
    assert refused(runs) == first_equal_pair(runs) == (4, 1)
    with pytest.raises(SpecbasisError, match=r"^run 4: holds the same samples as run 1; "):
        refuse_identical(runs, [f"run {k}" for k in range(len(runs))], "samples")


def test_many_distinct_recordings_pass_and_a_copy_among_them_is_found():
    rng = np.random.default_rng(2)
    runs = [rng.standard_normal((5, 2_048)) for _ in range(60)]
    assert refused(runs) is None
    assert refused([*runs, runs[37].copy()]) == (60, 37)


def test_equal_values_in_other_layouts_and_dtypes_are_refused_as_array_equal_says():
    rng = np.random.default_rng(3)
    base = rng.standard_normal((4, 3_000))
    ints = np.arange(12_000).reshape(4, 3_000)
    cases = [
        [base[:, ::2], np.ascontiguousarray(base[:, ::2])],     # a strided view, its copy
        [np.asfortranarray(base), base],                         # another memory order
        [base, base.astype(np.complex128)],                      # real against complex
        [ints, ints.astype(float)],                              # integers against floats
        [base.astype(np.float32), base.astype(np.float32).astype(float)],
        [np.where(base > 0, base, -0.0), np.where(base > 0, base, 0.0)],   # -0 == +0
        [base[:2], base, base[:2].copy()],                       # shapes differ, then equal
        [np.zeros((2, 3)), np.zeros((3, 2))],                    # same values, other shape
        [np.zeros(0), np.zeros(0)],                              # empty
        [np.float64(2.0), np.array(2.0)],                        # 0-d
        [np.full(10, np.nan), np.full(10, np.nan)],              # NaN is equal to nothing
        [np.array(["a", "b"]), np.array(["a", "b"])],            # not numbers
    ]
    for values in cases:
        assert refused(values) == first_equal_pair(values), values


def test_fingerprints_of_equal_arrays_agree_whatever_their_dtype():
    # Exhaustively over pairs of dtypes: wherever numpy calls two arrays equal, their keys
    # agree (a disagreement would let a copy through).
    rng = np.random.default_rng(4)
    values = np.round(rng.standard_normal(FINGERPRINT_SAMPLES * 3) * 50)
    dtypes = [np.int16, np.int64, np.uint8, np.float16, np.float32, np.float64,
              np.longdouble, np.complex64, np.complex128, bool]
    arrays = [np.abs(values).astype(d) if d in (np.uint8, bool) else values.astype(d)
              for d in dtypes]
    arrays += [np.abs(values).astype(np.int64)]
    equal = [(a, b) for a, b in itertools.combinations(arrays, 2) if np.array_equal(a, b)]
    assert len(equal) >= 20   # whole numbers below 2048 are exact in every float type
    for a, b in equal:
        assert fingerprint(a) == fingerprint(b), (a.dtype, b.dtype)
