"""Tests of the finite-element example models: Hermite beams and planar grid frames."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.optimize import brentq

from specbasis import System
from specbasis.errors import SpecbasisError
from specbasis.examples import (
    beam_node_positions,
    beam_translations,
    clamped_beam,
    grid_frame,
    grid_frame_dof,
)


def _dense(A):
    return A.toarray() if sp.issparse(A) else np.asarray(A)


# Roots of the continuum frequency equations, solved here rather than copied: the cantilever's
# cos(x) cosh(x) = -1 has its k-th root in ((k-1) pi, k pi), the clamped-clamped (and free-free)
# cos(x) cosh(x) = 1 its k-th non-zero root in (k pi, (k+1) pi); dividing by cosh keeps the
# function O(1) so brentq converges to machine precision.
def _beta_l(ends: str) -> np.ndarray:
    sign, shift = (1.0, -1) if ends == "clamped-free" else (-1.0, 0)
    return np.array(
        [
            brentq(
                lambda x: np.cos(x) + sign / np.cosh(x),
                (k + shift) * np.pi + 1e-9,
                (k + shift + 1) * np.pi,
            )
            for k in range(1, 5)
        ]
    )


DOCSTRING_BETA_L = {
    "clamped-free": (1.875104, 4.694091, 7.854757, 10.995541),
    "clamped-clamped": (4.730041, 7.853205, 10.995608, 14.137165),
}


# =========================================================================== beam


@pytest.mark.parametrize("ends", ["clamped-free", "clamped-clamped"])
def test_documented_beta_l_values_are_the_roots_of_the_frequency_equation(ends):
    # The docstring quotes 7 significant digits: rounding leaves at most 5e-7.
    np.testing.assert_allclose(DOCSTRING_BETA_L[ends], _beta_l(ends), atol=5e-7)
    for value in DOCSTRING_BETA_L[ends]:
        assert f"{value:.6f}" in clamped_beam.__doc__


@pytest.mark.parametrize("ends", ["clamped-free", "clamped-clamped", "free-free"])
def test_40_element_beam_first_four_frequencies_match_closed_form_to_1e4(ends):
    L, EI, rho_A = 2.0, 3.0, 0.5
    system = clamped_beam(40, length=L, EI=EI, rho_A=rho_A, ends=ends)
    wn = system.natural_frequencies()
    if ends == "free-free":
        # Two rigid-body modes (translation, rotation) come first.
        np.testing.assert_allclose(wn[:2], 0.0, atol=1e-6 * wn[2])
        wn = wn[2:]
    roots = _beta_l("clamped-free" if ends == "clamped-free" else "clamped-clamped")
    exact = roots**2 * np.sqrt(EI / (rho_A * L**4))
    # Hermite cubics converge as h^4: with h = L/40 the 4th mode is off by ~1e-5, so 1e-4 is a
    # tenfold margin that still catches any wrong element coefficient (those give >= 1e-3).
    np.testing.assert_allclose(wn[:4], exact, rtol=1e-4)
    # The consistent-mass Rayleigh-Ritz model bounds every frequency from above.
    assert np.all(wn[:4] >= exact * (1 - 1e-12))


def test_beam_frequency_error_falls_as_h_to_the_fourth():
    exact = _beta_l("clamped-free") ** 2
    err = [clamped_beam(n).natural_frequencies()[3] / exact[3] - 1 for n in (10, 20)]
    # Halving h divides an O(h^4) error by 16; the ratio is 15.3 here (asymptotic range).
    assert 14.0 < err[0] / err[1] < 17.0


@pytest.mark.parametrize("ends", ["clamped-free", "clamped-clamped", "free-free"])
def test_beam_matrices_are_symmetric_and_definite_as_the_supports_imply(ends):
    system = clamped_beam(12, length=1.5, EI=2.0, rho_A=3.0, ends=ends)
    M, K = system.M, system.K
    # Assembly sums the same element entries in the same order above and below the diagonal.
    np.testing.assert_array_equal(M, M.T)
    np.testing.assert_array_equal(K, K.T)
    assert np.linalg.eigvalsh(M).min() > 0
    ev = np.linalg.eigvalsh(K)
    # Rounding puts a rigid-body eigenvalue near n eps max|ev| ~ 1e-14 max; the smallest
    # elastic one of this K is ~1e-6 max, so 1e-10 separates the two by four decades each.
    n_zero = np.count_nonzero(ev < 1e-10 * ev.max())
    assert n_zero == (2 if ends == "free-free" else 0)
    assert ev.min() > (-1e-10 * ev.max() if ends == "free-free" else 0.0)


def test_free_free_beam_rigid_modes_carry_total_mass_and_end_inertia():
    L, rho_A, n_el = 1.5, 3.0, 12
    M = clamped_beam(n_el, length=L, rho_A=rho_A, ends="free-free").M
    x = beam_node_positions(n_el, length=L, ends="free-free")
    w = beam_translations(n_el, ends="free-free")
    translation = np.zeros(M.shape[0])
    translation[w] = 1.0
    rotation = np.zeros(M.shape[0])  # rigid rotation about x = 0: w = x, theta = 1
    rotation[w] = x
    rotation[w + 1] = 1.0
    # Cubic Hermite interpolation reproduces rigid motion exactly, so the kinetic energies are
    # exact: int rho_A dx = rho_A L and int rho_A x^2 dx = rho_A L^3 / 3 (up to rounding).
    assert translation @ M @ translation == pytest.approx(rho_A * L, rel=1e-13)
    assert rotation @ M @ rotation == pytest.approx(rho_A * L**3 / 3, rel=1e-13)


@pytest.mark.parametrize(
    "ends, drop", [("clamped-free", [0, 1]), ("clamped-clamped", [0, 1, -2, -1])]
)
def test_clamped_beam_is_the_free_free_beam_with_clamped_dofs_removed(ends, drop):
    free = clamped_beam(8, length=2.0, EI=3.0, rho_A=4.0, ends="free-free")
    clamped = clamped_beam(8, length=2.0, EI=3.0, rho_A=4.0, ends=ends)
    keep = np.setdiff1d(np.arange(free.n), np.arange(free.n)[drop])
    # So the clamped model's mass is the total rho_A L minus what the clamped nodes carry.
    np.testing.assert_array_equal(clamped.M, free.M[np.ix_(keep, keep)])
    np.testing.assert_array_equal(clamped.K, free.K[np.ix_(keep, keep)])


def test_single_element_cantilever_is_the_textbook_tip_block():
    L, EI, rho_A = 2.0, 3.0, 5.0
    system = clamped_beam(1, length=L, EI=EI, rho_A=rho_A)
    k = EI / L**3 * np.array([[12.0, -6 * L], [-6 * L, 4 * L**2]])
    m = rho_A * L / 420 * np.array([[156.0, -22 * L], [-22 * L, 4 * L**2]])
    np.testing.assert_allclose(system.K, k, rtol=1e-15)
    np.testing.assert_allclose(system.M, m, rtol=1e-15)


@pytest.mark.parametrize("ends", ["clamped-free", "clamped-clamped", "free-free"])
def test_sparse_beam_equals_dense_beam(ends):
    dense = clamped_beam(15, length=1.3, EI=2.5, rho_A=0.7, ends=ends)
    sparse = clamped_beam(15, length=1.3, EI=2.5, rho_A=0.7, ends=ends, sparse=True)
    assert not dense.is_sparse and sparse.is_sparse
    assert isinstance(sparse.K, sp.csr_array) and isinstance(sparse.M, sp.csr_array)
    np.testing.assert_array_equal(sparse.K.toarray(), dense.K)
    np.testing.assert_array_equal(sparse.M.toarray(), dense.M)
    assert dense.C is None and dense.D is None and sparse.C is None and sparse.D is None


def test_cantilever_static_tip_load_gives_the_elastic_curve_at_beam_translations():
    L, EI, P, n_el = 2.0, 3.0, 0.7, 10
    K = clamped_beam(n_el, length=L, EI=EI).K
    w = beam_translations(n_el)
    x = beam_node_positions(n_el, length=L)
    f = np.zeros(K.shape[0])
    f[w[-1]] = P
    u = np.linalg.solve(K, f)
    # Hermite elements are nodally exact for point loads: w(x) = P x^2 (3L - x) / (6 EI),
    # tip PL^3/(3EI), tip rotation PL^2/(2EI); only the solve's rounding (cond(K) ~ 1e6) is left.
    np.testing.assert_allclose(u[w], P * x**2 * (3 * L - x) / (6 * EI), rtol=1e-9)
    assert u[w[-1]] == pytest.approx(P * L**3 / (3 * EI), rel=1e-9)
    assert u[w[-1] + 1] == pytest.approx(P * L**2 / (2 * EI), rel=1e-9)


def test_clamped_clamped_centre_load_deflects_pl3_over_192ei():
    L, EI, P, n_el = 3.0, 2.0, 1.3, 10
    K = clamped_beam(n_el, length=L, EI=EI, ends="clamped-clamped").K
    x = beam_node_positions(n_el, length=L, ends="clamped-clamped")
    centre = beam_translations(n_el, ends="clamped-clamped")[np.argmin(np.abs(x - L / 2))]
    f = np.zeros(K.shape[0])
    f[centre] = P
    # Nodally exact, as above.
    assert np.linalg.solve(K, f)[centre] == pytest.approx(P * L**3 / (192 * EI), rel=1e-9)


@pytest.mark.parametrize(
    "ends, n_nodes, first_x",
    [("clamped-free", 6, 0.5), ("clamped-clamped", 5, 0.5), ("free-free", 7, 0.0)],
)
def test_beam_translations_and_positions_list_the_remaining_nodes(ends, n_nodes, first_x):
    w = beam_translations(6, ends=ends)
    x = beam_node_positions(6, length=3.0, ends=ends)
    np.testing.assert_array_equal(w, 2 * np.arange(n_nodes))
    assert w.dtype.kind == "i"
    np.testing.assert_allclose(x, first_x + 0.5 * np.arange(n_nodes), rtol=1e-15)
    assert clamped_beam(6, ends=ends).n == 2 * n_nodes


# =========================================================================== grid frame


def _rigid_modes(nx, ny, spacing, support="free"):
    """u translation, v translation and rotation about the origin, built via grid_frame_dof."""
    n = 3 * nx * ny
    modes = np.zeros((3, n))
    for i in range(nx):
        for j in range(ny):
            x, y = i * spacing, j * spacing
            u, v, t = (grid_frame_dof(nx, ny, i, j, c, support) for c in ("u", "v", "theta"))
            modes[0, u] = 1.0
            modes[1, v] = 1.0
            modes[2, [u, v, t]] = (-y, x, 1.0)
    return modes


def test_free_grid_stiffness_annihilates_the_three_rigid_body_motions():
    nx, ny, h = 30, 20, 0.7
    K = grid_frame(nx, ny, spacing=h).K
    for r in _rigid_modes(nx, ny, h):
        # Exact in exact arithmetic; rounding leaves ~ eps * max|K| * max|r| per row.
        assert np.abs(K @ r).max() < 1e-12 * abs(K).max() * np.abs(r).max()


def test_free_grid_has_exactly_three_zero_eigenvalues():
    system = grid_frame(5, 4, spacing=0.8, sparse=False)
    ev = np.linalg.eigvalsh(system.K)
    # Rigid-body eigenvalues are rounding noise (~1e-16 max), the first elastic one ~1e-2 max.
    assert np.count_nonzero(ev < 1e-10 * ev.max()) == 3
    assert np.linalg.matrix_rank(system.K) == system.n - 3
    wn = system.natural_frequencies()
    assert np.all(wn[:3] < 1e-5 * wn[3])


def test_free_grid_rigid_modes_carry_total_member_mass_and_polar_inertia():
    nx, ny, h, rho_A = 6, 4, 0.5, 2.0
    M = grid_frame(nx, ny, spacing=h, rho_A=rho_A).M
    tu, tv, rot = _rigid_modes(nx, ny, h)
    n_members = (nx - 1) * ny + nx * (ny - 1)
    total = rho_A * h * n_members
    # Linear (axial) and cubic (bending) shape functions reproduce rigid motion exactly, so
    # these kinetic energies are exact up to rounding.
    assert tu @ M @ tu == pytest.approx(total, rel=1e-13)
    assert tv @ M @ tv == pytest.approx(total, rel=1e-13)
    assert tu @ M @ tv == pytest.approx(0.0, abs=1e-13 * total)
    # Polar inertia about the origin of the line masses, int rho_A (x^2 + y^2) ds per member:
    # along a member from a to a + h in one coordinate at c in the other it is
    # rho_A (h (a^2 + a h + h^2 / 3) + h c^2).
    coord = h * np.arange(max(nx, ny))

    def member(a, c):
        return rho_A * (h * (a**2 + a * h + h**2 / 3) + h * c**2)

    polar = sum(member(coord[i], coord[j]) for i in range(nx - 1) for j in range(ny))
    polar += sum(member(coord[j], coord[i]) for i in range(nx) for j in range(ny - 1))
    assert rot @ M @ rot == pytest.approx(polar, rel=1e-13)


def test_clamped_edge_grid_stiffness_is_positive_definite():
    system = grid_frame(6, 4, support="clamped-edge", sparse=False)
    assert system.n == 3 * 5 * 4
    ev = np.linalg.eigvalsh(system.K)
    # The smallest eigenvalue is ~3e-4 of the largest here, far above rounding (~1e-15).
    assert ev.min() > 1e-6 * ev.max()
    assert np.linalg.eigvalsh(system.M).min() > 0


def _textbook_frame_stiffness(h, EA, EI, angle):
    """Global stiffness of a 2-D frame element at an angle (e.g. Logan, eq. 5.1.10)."""
    C, S = np.cos(angle), np.sin(angle)
    A, B = EA / h, 12 * EI / h**3
    a, b, c, d = A * C**2 + B * S**2, (A - B) * C * S, A * S**2 + B * C**2, 6 * EI / h**2
    k = np.array(
        [
            [a, b, -d * S, -a, -b, -d * S],
            [b, c, d * C, -b, -c, d * C],
            [-d * S, d * C, 4 * EI / h, d * S, -d * C, 2 * EI / h],
            [-a, -b, d * S, a, b, d * S],
            [-b, -c, -d * C, b, c, -d * C],
            [-d * S, d * C, 2 * EI / h, d * S, -d * C, 4 * EI / h],
        ]
    )
    return np.where(np.abs(k) < 1e-12 * np.abs(k).max(), 0.0, k)


def _textbook_frame_mass_local(h, rho_A):
    m = rho_A * h
    return np.array(
        [
            [m / 3, 0, 0, m / 6, 0, 0],
            [0, 156 * m / 420, 22 * h * m / 420, 0, 54 * m / 420, -13 * h * m / 420],
            [0, 22 * h * m / 420, 4 * h**2 * m / 420, 0, 13 * h * m / 420, -3 * h**2 * m / 420],
            [m / 6, 0, 0, m / 3, 0, 0],
            [0, 54 * m / 420, 13 * h * m / 420, 0, 156 * m / 420, -22 * h * m / 420],
            [0, -13 * h * m / 420, -3 * h**2 * m / 420, 0, -22 * h * m / 420, 4 * h**2 * m / 420],
        ]
    )


def test_single_horizontal_member_equals_the_textbook_frame_element():
    h, EA, EI, rho_A = 2.0, 30.0, 5.0, 7.0
    system = grid_frame(2, 1, spacing=h, EA=EA, EI=EI, rho_A=rho_A)
    np.testing.assert_allclose(
        system.K.toarray(), _textbook_frame_stiffness(h, EA, EI, 0.0), rtol=1e-14, atol=0
    )
    np.testing.assert_allclose(
        system.M.toarray(), _textbook_frame_mass_local(h, rho_A), rtol=1e-14, atol=0
    )


def test_single_vertical_member_equals_the_textbook_element_rotated_by_90_degrees():
    h, EA, EI, rho_A = 2.0, 30.0, 5.0, 7.0
    system = grid_frame(1, 2, spacing=h, EA=EA, EI=EI, rho_A=rho_A)
    np.testing.assert_allclose(
        system.K.toarray(), _textbook_frame_stiffness(h, EA, EI, np.pi / 2), rtol=1e-14, atol=0
    )
    # Local (axial, transverse, rotation) = (v, -u, theta) for a member along +y.
    T = np.zeros((6, 6))
    for node in (0, 3):
        T[node, node + 1] = 1.0
        T[node + 1, node] = -1.0
        T[node + 2, node + 2] = 1.0
    np.testing.assert_allclose(
        system.M.toarray(), T.T @ _textbook_frame_mass_local(h, rho_A) @ T, rtol=1e-14, atol=0
    )


def test_one_row_clamped_edge_grid_is_a_cantilever_under_tip_loads():
    nx, h, EA, EI, P = 9, 0.5, 40.0, 3.0, 0.2
    K = grid_frame(nx, 1, spacing=h, EA=EA, EI=EI, support="clamped-edge").K
    L = (nx - 1) * h
    tip = {c: grid_frame_dof(nx, 1, nx - 1, 0, c, "clamped-edge") for c in ("u", "v", "theta")}
    f = np.zeros(K.shape[0])
    f[tip["u"]] = P
    f[tip["v"]] = P
    x = spla.spsolve(sp.csc_array(K), f, use_umfpack=False)
    # Bar and Hermite beam elements are nodally exact for end loads.
    assert x[tip["u"]] == pytest.approx(P * L / EA, rel=1e-10)
    assert x[tip["v"]] == pytest.approx(P * L**3 / (3 * EI), rel=1e-10)
    assert x[tip["theta"]] == pytest.approx(P * L**2 / (2 * EI), rel=1e-10)


def test_sparse_grid_equals_dense_grid():
    for support in ("free", "clamped-edge"):
        sparse = grid_frame(4, 3, support=support)
        dense = grid_frame(4, 3, support=support, sparse=False)
        assert sparse.is_sparse and not dense.is_sparse
        np.testing.assert_array_equal(sparse.K.toarray(), dense.K)
        np.testing.assert_array_equal(sparse.M.toarray(), dense.M)
        assert sparse.C is None and sparse.D is None


@pytest.mark.parametrize("support", ["free", "clamped-edge"])
def test_grid_frame_dof_numbers_every_dof_once_in_the_documented_order(support):
    nx, ny = 5, 3
    first = 1 if support == "clamped-edge" else 0
    dofs = [
        grid_frame_dof(nx, ny, i, j, c, support)
        for i in range(first, nx)
        for j in range(ny)
        for c in ("u", "v", "theta")
    ]
    # Column by column (j fastest), [u, v, theta] per node: exactly 0, 1, 2, ... in that loop.
    assert dofs == list(range(grid_frame(nx, ny, support=support).n))
    assert all(type(d) is int for d in dofs)


def test_grid_frame_dof_finds_the_interior_node_diagonal_masses():
    nx, ny, h, rho_A = 5, 4, 0.5, 2.0
    M = grid_frame(nx, ny, spacing=h, rho_A=rho_A).M
    i, j = 2, 1
    m = rho_A * h
    # An interior u gets the axial end mass m/3 from each of its 2 horizontal members and the
    # transverse 156 m/420 from each of its 2 vertical members; v the other way round; theta
    # 4 h^2 m / 420 from all 4 members. A wrong ordering or rotation mixes these up.
    expected = {
        "u": 2 * m / 3 + 2 * 156 * m / 420,
        "v": 2 * m / 3 + 2 * 156 * m / 420,
        "theta": 4 * 4 * h**2 * m / 420,
    }
    for c, value in expected.items():
        k = grid_frame_dof(nx, ny, i, j, c)
        assert M[k, k] == pytest.approx(value, rel=1e-14)
    # A bottom-edge node has one vertical member: its u mass is 2 m/3 + 156 m/420.
    k = grid_frame_dof(nx, ny, 2, 0, "u")
    assert M[k, k] == pytest.approx(2 * m / 3 + 156 * m / 420, rel=1e-14)


def test_grid_185_by_185_builds_over_1e5_dofs_with_bounded_rows():
    # Its build time is measured in benchmarks/bench_scale.py, not asserted here.
    system = grid_frame(185, 185)
    assert system.n == 3 * 185**2 >= 1e5
    assert system.is_sparse
    for A in (system.K, system.M):
        # A node couples to itself and its <= 4 neighbours, and of their 15 DOFs only 11 can
        # be non-zero in one row (the axial and transverse patterns do not fill the block).
        assert np.diff(A.indptr).max() <= 11
    for r in _rigid_modes_fast(185, 185, 1.0):
        assert np.abs(system.K @ r).max() < 1e-12 * abs(system.K).max() * np.abs(r).max()


def _rigid_modes_fast(nx, ny, h):
    # Vectorised from the documented ordering 3 (i ny + j) + c (checked against grid_frame_dof).
    x = np.repeat(h * np.arange(nx), ny)
    y = np.tile(h * np.arange(ny), nx)
    tu, tv, rot = np.zeros((3, 3 * nx * ny))
    tu[0::3] = 1.0
    tv[1::3] = 1.0
    rot[0::3], rot[1::3], rot[2::3] = -y, x, 1.0
    return tu, tv, rot


def test_fast_rigid_modes_follow_grid_frame_dof():
    np.testing.assert_array_equal(np.array(_rigid_modes_fast(4, 3, 0.5)), _rigid_modes(4, 3, 0.5))


def test_grid_frame_natural_frequencies_are_in_the_documented_range():
    wn = grid_frame(10, 10).natural_frequencies()
    # The docstring's table: first elastic modes 7.43, 11.10, 11.10, 16.73 rad/s.
    np.testing.assert_allclose(wn[3:7], [7.43, 11.10, 11.10, 16.73], atol=0.006)
    wn = grid_frame(10, 10, support="clamped-edge").natural_frequencies()
    np.testing.assert_allclose(wn[:4], [2.79, 8.48, 12.28, 13.80], atol=0.006)


# =========================================================================== bad input


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"n_elements": 0}, r"n_elements: expected an integer >= 1"),
        ({"n_elements": 2.0}, r"n_elements: expected an integer"),
        ({"n_elements": True}, r"n_elements: expected an integer"),
        ({"n_elements": 1, "ends": "clamped-clamped"}, r"n_elements: .*>= 2 for ends="),
        ({"EI": -1.0}, r"EI: must be a finite number > 0"),
        ({"length": 0.0}, r"length: must be a finite number > 0"),
        ({"rho_A": np.nan}, r"rho_A: must be a finite number > 0"),
        ({"rho_A": "heavy"}, r"rho_A: expected a positive number"),
        ({"ends": "pinned"}, r"ends: unknown value 'pinned'; expected one of 'clamped-free'"),
        ({"sparse": "yes"}, r"sparse: expected True or False"),
        ({"n_elements": 6000}, r"sparse: is False but the model has n = 12000"),
    ],
)
def test_clamped_beam_bad_arguments_are_refused_naming_them(kwargs, match):
    with pytest.raises(SpecbasisError, match=match):
        clamped_beam(**kwargs)


@pytest.mark.parametrize(
    "func, kwargs, match",
    [
        (beam_translations, {"n_elements": -3}, r"n_elements: expected an integer >= 1"),
        (beam_translations, {"ends": "free"}, r"ends: unknown value 'free'"),
        (beam_node_positions, {"length": -1.0}, r"length: must be a finite number > 0"),
    ],
)
def test_beam_helpers_bad_arguments_are_refused_naming_them(func, kwargs, match):
    with pytest.raises(SpecbasisError, match=match):
        func(**kwargs)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"nx": 0, "ny": 3}, r"nx: expected an integer >= 1"),
        ({"nx": 3, "ny": 2.5}, r"ny: expected an integer >= 1"),
        ({"nx": 1, "ny": 1}, r"nx, ny: a 1 x 1 grid has no member"),
        ({"nx": 1, "ny": 4, "support": "clamped-edge"}, r"nx: is 1, but support='clamped-edge'"),
        ({"nx": 3, "ny": 3, "support": "pinned"}, r"support: unknown value 'pinned'"),
        ({"nx": 3, "ny": 3, "EI": -2.0}, r"EI: must be a finite number > 0"),
        ({"nx": 3, "ny": 3, "EA": 0.0}, r"EA: must be a finite number > 0"),
        ({"nx": 3, "ny": 3, "spacing": np.inf}, r"spacing: must be a finite number > 0"),
        ({"nx": 60, "ny": 60, "sparse": False}, r"sparse: is False but the model has n = 10800"),
    ],
)
def test_grid_frame_bad_arguments_are_refused_naming_them(kwargs, match):
    with pytest.raises(SpecbasisError, match=match):
        grid_frame(**kwargs)


@pytest.mark.parametrize(
    "args, match",
    [
        ((4, 3, 4, 0, "u"), r"i: expected an integer node index in 0..3"),
        ((4, 3, 1, -1, "u"), r"j: expected an integer node index in 0..2"),
        ((4, 3, 0, 0, "u", "clamped-edge"), r"i: .* in 1..3 \(clamped-edge nodes i = 0"),
        ((4, 3, 1, 1, "w"), r"component: unknown DOF component 'w'; expected one of 'u'"),
        ((4, 3, 1, 1, "u", "roller"), r"support: unknown value 'roller'"),
    ],
)
def test_grid_frame_dof_bad_arguments_are_refused_naming_them(args, match):
    with pytest.raises(SpecbasisError, match=match):
        grid_frame_dof(*args)


def test_fe_models_are_systems_with_natural_frequencies_from_scipy_eigh():
    system = clamped_beam(10)
    assert isinstance(system, System)
    np.testing.assert_allclose(
        system.natural_frequencies(),
        np.sqrt(sla.eigh(system.K, system.M, eigvals_only=True)),
        rtol=1e-12,
    )
