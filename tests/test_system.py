"""Tests of specbasis.system: the model object, its FRF and its modes."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from specbasis.errors import (
    MatrixPropertyError,
    NonFiniteError,
    ShapeError,
    SpecbasisError,
)
from specbasis.examples import chain, fabunmi_1988, random_system
from specbasis.system import System

OMEGA = np.linspace(0.1, 3.0, 50)


def sparse_copy(system: System) -> System:
    def conv(a):
        return None if a is None else sp.csr_array(a)

    return System(conv(system.M), conv(system.K), C=conv(system.C), D=conv(system.D))


# --------------------------------------------------------------------------- closed forms


def test_frf_of_one_dof_viscous_system_is_one_over_k_minus_omega2_m_plus_i_omega_c():
    m, k, c = 2.0, 50.0, 0.3
    H = System([[m]], [[k]], C=[[c]]).frf(OMEGA)
    assert H.shape == (OMEGA.size, 1, 1)
    np.testing.assert_allclose(H[:, 0, 0], 1.0 / (k - OMEGA**2 * m + 1j * OMEGA * c), rtol=1e-13)


def test_frf_of_one_dof_hysteretic_system_is_one_over_k_plus_i_d_minus_omega2_m():
    m, k, d = 0.5, 2.0, 0.1
    H = System([[m]], [[k]], D=[[d]]).frf(OMEGA)
    np.testing.assert_allclose(H[:, 0, 0], 1.0 / (k + 1j * d - OMEGA**2 * m), rtol=1e-13)


def test_frf_of_two_dof_system_equals_adjugate_over_determinant():
    M = np.diag([2.0, 3.0])
    K = np.array([[12.0, -7.0], [-7.0, 7.0]])
    C = np.array([[0.3, -0.2], [-0.2, 0.2]])
    D = np.array([[0.7, -0.4], [-0.4, 0.4]])
    w = OMEGA
    z11 = K[0, 0] + 1j * D[0, 0] + 1j * w * C[0, 0] - w**2 * M[0, 0]
    z22 = K[1, 1] + 1j * D[1, 1] + 1j * w * C[1, 1] - w**2 * M[1, 1]
    z12 = K[0, 1] + 1j * D[0, 1] + 1j * w * C[0, 1]
    det = z11 * z22 - z12**2
    adjugate = np.stack([np.stack([z22, -z12], -1), np.stack([-z12, z11], -1)], -2)
    expected = adjugate / det[:, None, None]
    H = System(M, K, C=C, D=D).frf(w)
    np.testing.assert_allclose(H, expected, rtol=1e-12)


def test_undamped_frf_equals_modal_sum_of_mass_normalised_modes():
    # Eq. (15) without damping: H(w) = sum_r psi_r psi_r^T / (w_r^2 - w^2).
    system = random_system(5, rng=3, damping=None)
    wn, psi = system.modes()
    w = np.linspace(0.3, 6.0, 40)
    expected = np.einsum("ir,jr,fr->fij", psi, psi, 1.0 / (wn**2 - w[:, None] ** 2))
    np.testing.assert_allclose(system.frf(w), expected, rtol=1e-9, atol=1e-12)


def test_frf_at_zero_frequency_is_the_static_flexibility():
    system = fabunmi_1988()
    H0 = system.frf([0.0])[0]
    np.testing.assert_allclose(H0 @ (system.K + 1j * system.D), np.eye(3), atol=1e-13)


# --------------------------------------------------------------------------- identities


@pytest.mark.parametrize("system", [fabunmi_1988(), random_system(8, rng=0, damping="both")])
def test_frf_times_impedance_is_identity(system):
    w = np.linspace(0.1, 6.0, 64)
    H = system.frf(w)
    Z = system.impedance(w)
    assert np.abs(H @ Z - np.eye(system.n)).max() < 1e-12
    assert np.abs(Z @ H - np.eye(system.n)).max() < 1e-12


def test_impedance_matches_its_definition_at_one_frequency():
    system = random_system(4, rng=1, damping="both")
    w = 1.7
    Z = system.impedance([w])[0]
    expected = system.K + 1j * system.D + 1j * w * system.C - w**2 * system.M
    np.testing.assert_allclose(Z, expected, rtol=0, atol=1e-14 * np.abs(expected).max())


def test_frf_is_reciprocal():
    H = random_system(6, rng=2, damping="both").frf(OMEGA)
    np.testing.assert_allclose(H, H.transpose(0, 2, 1), rtol=1e-12, atol=1e-14 * np.abs(H).max())


def test_frf_at_coordinates_equals_slice_of_full_frf():
    system = random_system(6, rng=4, damping="viscous")
    full = system.frf(OMEGA)
    coords = [4, 0, 2]
    sub = system.frf(OMEGA, coordinates=coords)
    assert sub.shape == (OMEGA.size, 3, 3)
    # sub[f, i, j]: response at coords[i] to a unit force at coords[j].
    np.testing.assert_allclose(sub, full[:, coords][:, :, coords], rtol=1e-12)
    assert sub[5, 0, 1] == pytest.approx(full[5, 4, 0], rel=1e-12)


def test_method_exact_equals_auto():
    system = fabunmi_1988()
    np.testing.assert_array_equal(system.frf(OMEGA, method="exact"), system.frf(OMEGA))


# --------------------------------------------------------------------------- sparse


def test_sparse_model_stays_sparse():
    system = sparse_copy(fabunmi_1988())
    assert system.is_sparse
    assert sp.issparse(system.M) and sp.issparse(system.K) and sp.issparse(system.D)
    assert system.C is None
    assert not fabunmi_1988().is_sparse


def test_mixing_sparse_and_dense_matrices_gives_a_sparse_model():
    dense = fabunmi_1988()
    mixed = System(sp.csr_array(dense.M), dense.K, D=dense.D)
    assert mixed.is_sparse and sp.issparse(mixed.K)


@pytest.mark.parametrize("coordinates", [None, [5, 1, 17]])
def test_sparse_and_dense_frf_agree(coordinates):
    dense = random_system(20, rng=5, damping="both")
    H_dense = dense.frf(OMEGA, coordinates=coordinates)
    H_sparse = sparse_copy(dense).frf(OMEGA, coordinates=coordinates)
    assert np.abs(H_sparse - H_dense).max() <= 1e-12 * np.abs(H_dense).max()


def test_sparse_natural_frequencies_equal_dense():
    dense = random_system(7, rng=6)
    np.testing.assert_allclose(
        sparse_copy(dense).natural_frequencies(), dense.natural_frequencies(), rtol=1e-12
    )


def test_sparse_impedance_is_refused():
    with pytest.raises(SpecbasisError, match="impedance: .*sparse"):
        sparse_copy(fabunmi_1988()).impedance(OMEGA)


def test_large_sparse_eigenproblem_asks_how_many_modes():
    # All the modes of a large sparse model would be a dense eigenproblem: n=k is required
    # (the sparse solver itself is tested in test_system_eigen.py).
    n = 2001
    system = System(sp.eye_array(n, format="csr"), sp.eye_array(n, format="csr"))
    with pytest.raises(SpecbasisError, match="n: is required .* give n=k"):
        system.natural_frequencies()


# --------------------------------------------------------------------------- singular lines


@pytest.mark.parametrize("to_sparse", [False, True])
def test_zero_frequency_of_free_free_model_raises_naming_the_frequency(to_sparse):
    system = chain([1.0, 2.0, 3.0], [1.0, 2.0], grounded=False)
    if to_sparse:
        system = sparse_copy(system)
    with pytest.raises(SpecbasisError, match=r"omega\[0\] = 0 rad/s"):
        system.frf([0.0, 1.0])
    assert np.isfinite(system.frf([0.5, 1.0])).all()


@pytest.mark.parametrize("to_sparse", [False, True])
def test_undamped_model_at_a_natural_frequency_raises_naming_it(to_sparse):
    # sqrt(k/m) = 2 exactly, so the impedance is exactly zero there.
    system = System([[1.0]], [[4.0]])
    if to_sparse:
        system = sparse_copy(system)
    with pytest.raises(SpecbasisError, match=r"omega\[1\] = 2 rad/s"):
        system.frf([1.0, 2.0, 3.0])


# --------------------------------------------------------------------------- modes


def test_one_dof_natural_frequency_is_sqrt_k_over_m():
    assert System([[2.0]], [[8.0]]).natural_frequencies() == pytest.approx([2.0], rel=1e-14)


def test_modes_are_mass_normalised_and_stiffness_orthogonal():
    system = random_system(6, rng=7, damping="hysteretic")
    wn, psi = system.modes()
    np.testing.assert_allclose(psi.T @ system.M @ psi, np.eye(6), atol=1e-12)
    np.testing.assert_allclose(psi.T @ system.K @ psi, np.diag(wn**2), atol=1e-11)
    np.testing.assert_allclose(wn, system.natural_frequencies(), rtol=1e-13)
    assert np.all(np.diff(wn) > 0)


def test_mode_signs_make_largest_entry_positive():
    _, psi = fabunmi_1988().modes()
    peaks = psi[np.argmax(np.abs(psi), axis=0), np.arange(3)]
    assert np.all(peaks > 0)


def test_rigid_body_mode_is_clipped_to_zero_frequency():
    wn = chain([1.0, 1.0], [3.0], grounded=False).natural_frequencies()
    assert wn[0] == 0.0
    assert wn[1] == pytest.approx(np.sqrt(6.0), rel=1e-12)


def test_indefinite_stiffness_is_refused():
    with pytest.raises(MatrixPropertyError, match="K: must be positive semi-definite"):
        System(np.eye(2), np.diag([1.0, -1.0])).natural_frequencies()


def test_indefinite_mass_is_refused():
    with pytest.raises(MatrixPropertyError, match="M: must be positive definite"):
        System(np.diag([1.0, -1.0]), np.eye(2)).natural_frequencies()


# --------------------------------------------------------------------------- construction


def test_attributes_and_repr():
    system = System(np.eye(3, dtype=int), 2 * np.eye(3), retained=np.array([7, 2, 9]))
    assert system.n == 3
    assert system.M.dtype == float
    assert system.C is None and system.D is None
    assert system.retained == (7, 2, 9)
    assert all(type(i) is int for i in system.retained)
    assert "n=3" in repr(system) and "dense" in repr(system)


def test_non_square_mass_is_refused():
    with pytest.raises(MatrixPropertyError, match="M: must be square"):
        System(np.ones((2, 3)), np.eye(2))


def test_non_symmetric_stiffness_is_refused():
    with pytest.raises(MatrixPropertyError, match="K: must be symmetric"):
        System(np.eye(2), np.array([[2.0, -1.0], [0.0, 2.0]]))


def test_stiffness_of_other_order_is_refused():
    with pytest.raises(ShapeError, match=r"K: has shape \(3, 3\) but M has shape \(2, 2\)"):
        System(np.eye(2), np.eye(3))


def test_nan_in_damping_is_refused():
    with pytest.raises(NonFiniteError, match="C: holds 1 NaN"):
        System(np.eye(2), np.eye(2), C=np.array([[np.nan, 0.0], [0.0, 1.0]]))


def test_complex_hysteretic_matrix_is_refused():
    with pytest.raises(MatrixPropertyError, match="D: must be real"):
        System(np.eye(2), np.eye(2), D=np.eye(2) * (1 + 1j))


@pytest.mark.parametrize(
    "retained, match",
    [
        ([0.0, 1.0], "integer"),
        ([0, 1, 2], "has 3 indices"),
        ([0, -1], "negative"),
        ([3, 3], "repeated"),
    ],
)
def test_bad_retained_is_refused(retained, match):
    with pytest.raises(ShapeError, match=f"retained: .*{match}"):
        System(np.eye(2), np.eye(2), retained=retained)


# --------------------------------------------------------------------------- frf arguments


def test_unknown_method_is_refused_naming_the_choices():
    # "modal" became a method with the sweep engines (specbasis.sweep); use an unknown name.
    with pytest.raises(
        SpecbasisError, match="method: unknown FRF method 'lanczos'.*'auto', 'exact', 'modal'"
    ):
        fabunmi_1988().frf(OMEGA, method="lanczos")


@pytest.mark.parametrize(
    "omega, error, match",
    [
        ([0.1, np.nan], NonFiniteError, "omega: holds 1 NaN"),
        (np.ones((2, 2)), ShapeError, "omega: expected a 1-D array"),
        ([1.0 + 1j], ShapeError, "omega: angular frequencies must be real"),
    ],
)
def test_bad_omega_is_refused(omega, error, match):
    with pytest.raises(error, match=match):
        fabunmi_1988().frf(omega)


@pytest.mark.parametrize(
    "coordinates, match",
    [
        ([0, 3], "index 3 is out of range; expected indices in 0..2"),
        ([-1], "index -1 is out of range"),
        ([1, 1], "index 1 is repeated"),
        ([0.0, 1.0], "must be integer indices"),
        ([[0, 1]], "expected a 1-D sequence"),
        ([], "is empty"),
    ],
)
def test_bad_coordinates_are_refused(coordinates, match):
    with pytest.raises(ShapeError, match=f"coordinates: {match}"):
        fabunmi_1988().frf(OMEGA, coordinates=coordinates)
