"""The shared checks at the door (specbasis._validate) and numerical helpers (specbasis._linalg)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from specbasis import ShapeError, SpecbasisError
from specbasis._linalg import (
    column_norms,
    definiteness,
    real_symmetric_part,
    row_norms,
    symmetric_part,
)
from specbasis._validate import index_array, integer, is_integer

# --------------------------------------------------------------------------- integers


@pytest.mark.parametrize("value", [0, 3, np.int64(3), np.uint8(3), -2])
def test_integers_of_any_integral_type_are_accepted(value):
    assert is_integer(value)
    assert integer("n", value) == int(value) and type(integer("n", value)) is int


@pytest.mark.parametrize("value", [True, np.bool_(False), 3.0, "3", None, np.float64(2)])
def test_bools_floats_and_strings_are_not_integers(value):
    assert not is_integer(value)
    with pytest.raises(SpecbasisError, match=r"^n: expected an integer, got "):
        integer("n", value)


@pytest.mark.parametrize(
    "bounds, value, words",
    [
        ({"minimum": 1}, 0, "a positive integer"),
        ({"minimum": 2}, 1, "an integer >= 2"),
        ({"maximum": 4}, 5, "an integer <= 4"),
        ({"minimum": 1, "maximum": 6}, 7, "an integer in 1..6"),
        ({"minimum": 1, "expected": "a positive integer number of lines"}, -1,
         "a positive integer number of lines"),
    ],
)
def test_integer_bounds_are_inclusive_and_named_in_the_message(bounds, value, words):
    with pytest.raises(SpecbasisError, match=f"^k: expected {words}, got {value}$"):
        integer("k", value, **bounds)
    low, high = bounds.get("minimum"), bounds.get("maximum")
    for edge in (low, high):
        if edge is not None:
            assert integer("k", edge, low, high) == edge


# --------------------------------------------------------------------------- index lists


def test_index_arrays_come_back_as_intp():
    out = index_array("coordinates", np.array([2, 0, 1], dtype=np.int16), 3)
    assert out.dtype == np.intp and out.tolist() == [2, 0, 1]


@pytest.mark.parametrize(
    "values, kwargs, message",
    [
        ([[0, 1]], {"n": 3}, "expected a 1-D sequence of coordinate indices, got shape"),
        ([], {"n": 3}, "is empty; give at least one coordinate index"),
        ([0.0, 1.0], {"n": 3}, "must be integer indices, got dtype float64"),
        ([True, False], {"n": 3}, "must be integer indices, got dtype bool"),
        ([0, 3], {"n": 3, "of": "a model of order n = 3"},
         r"index 3 is out of range; expected indices in 0\.\.2 for a model of order n = 3"),
        ([0, -1], {}, "index -1 is negative; expected indices >= 0"),
        ([1, 2, 1], {"n": 3, "repeated": "why"}, r"index 1 is repeated; .* once \(why\)"),
    ],
)
def test_index_arrays_refuse_each_fault_naming_the_first_offender(values, kwargs, message):
    with pytest.raises(ShapeError, match=f"^c: {message}"):
        index_array("c", values, **kwargs)


def test_index_arrays_may_be_empty_or_repeat_when_asked():
    assert index_array("keep", (), 4, allow_empty=True).size == 0
    assert index_array("inputs", [1, 1], 2, unique=False).tolist() == [1, 1]


# --------------------------------------------------------------------------- numerics


def test_row_and_column_norms_equal_numpys_for_complex_and_real_data():
    rng = np.random.default_rng(0)
    X = rng.standard_normal((4, 7)) + 1j * rng.standard_normal((4, 7))
    for A in (X, X.real):
        np.testing.assert_allclose(row_norms(A), np.linalg.norm(A, axis=1), rtol=1e-14)
        np.testing.assert_allclose(column_norms(A), np.linalg.norm(A, axis=0), rtol=1e-14)


def test_symmetric_parts_are_the_papers_and_idempotent():
    rng = np.random.default_rng(1)
    A = rng.standard_normal((3, 3)) + 1j * rng.standard_normal((3, 3))
    S = symmetric_part(A)
    np.testing.assert_array_equal(S, S.T)
    np.testing.assert_array_equal(symmetric_part(S), S)
    # The paper's ¼(A + Ā + Aᵀ + A^H) is the real part of the symmetric part.
    paper = (A + A.conj() + A.T + A.conj().T) / 4
    np.testing.assert_allclose(real_symmetric_part(A), paper.real, rtol=0, atol=1e-15)
    assert np.isrealobj(real_symmetric_part(A)) and real_symmetric_part(A).flags.c_contiguous


@pytest.mark.parametrize(
    "eigenvalues, definite, semidefinite",
    [([1.0, 2.0, 5.0], True, True), ([0.0, 2.0, 5.0], False, True), ([-1.0, 2.0, 5.0], False,
                                                                       False)],
)
def test_definiteness_of_dense_and_sparse_matrices_agrees_with_the_spectrum(
        eigenvalues, definite, semidefinite):
    Q, _ = np.linalg.qr(np.random.default_rng(2).standard_normal((3, 3)))
    A = symmetric_part(Q @ np.diag(eigenvalues) @ Q.T)
    for form in (A, sp.csr_array(A)):
        assert definiteness(form, strict=True)[0] is definite
        assert definiteness(form, strict=False)[0] is semidefinite
