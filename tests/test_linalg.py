"""Tests of the shared numerical helpers in specbasis._linalg."""

from __future__ import annotations

import numpy as np
import pytest

from specbasis._linalg import array_sum


def test_array_sum_adds_arrays_as_plus_does_and_refuses_no_terms():
    rng = np.random.default_rng(0)
    terms = [rng.standard_normal((3, 4)), 1j * rng.standard_normal((3, 4)),
             rng.standard_normal(4)]  # the last broadcasts over rows
    total = array_sum(iter(terms))
    assert isinstance(total, np.ndarray) and total.dtype == complex
    np.testing.assert_array_equal(total, terms[0] + terms[1] + terms[2])
    # One term: itself (not 0 + it, which the builtin sum would give).
    assert array_sum([terms[0]]) is terms[0]
    with pytest.raises(ValueError, match="no terms"):
        array_sum(x for x in ())
