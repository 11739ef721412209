"""Undamped modes of large sparse models and of models with a singular (lumped) mass matrix.

The truths are independent of the solver under test: closed forms (a uniform spring chain,
the clamped beam's beta_n L), a dense LAPACK solve of the same model, and the Guyan
reduction onto the massive coordinates, which is exact when the other coordinates have
no mass.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp

from specbasis import MatrixPropertyError, SpecbasisError, System, condense
from specbasis.examples import beam_translations, chain, clamped_beam, grid_frame

# Roots of cos(bL) cosh(bL) = -1: the cantilever's beta_n L.
CANTILEVER_BL = np.array([1.875104068711961, 4.694091132974175, 7.854757438237613,
                          10.99554073487547])


def spring_chain(n: int, grounded: bool = True, k: float = 4.0, m: float = 2.0) -> System:
    """n equal masses m joined by springs k, the first tied to ground (or free-free), sparse."""
    main = np.full(n, 2 * k)
    main[-1] = k
    if not grounded:
        main[0] = k
    K = sp.diags_array([main, np.full(n - 1, -k), np.full(n - 1, -k)], offsets=[0, 1, -1],
                       format="csr")
    return System(m * sp.eye_array(n, format="csr"), K)


def lumped(system: System, translations) -> System:
    """The model with its consistent mass lumped onto the translations; rotations massless.

    A consistent mass reproduces rigid translation, so ``M @ r`` (r = 1 on the
    translations of one direction) holds each node's share of the mass.
    """
    M = system.M.toarray() if system.is_sparse else system.M
    m = np.zeros(system.n)
    for dofs in translations:
        r = np.zeros(system.n)
        r[dofs] = 1.0
        m[dofs] = (M @ r)[dofs]
    Ml = sp.diags_array(m, format="csr") if system.is_sparse else np.diag(m)
    return System(Ml, system.K)


def frame_translations(system_n: int):
    u = np.arange(0, system_n, 3)
    return u, u + 1


# --------------------------------------------------------------------------- large sparse


def test_the_old_refusal_of_large_sparse_models_is_gone():
    s = spring_chain(2001)
    assert s.natural_frequencies(n=3).shape == (3,)
    with pytest.raises(SpecbasisError, match="n: is required for a sparse model") as info:
        s.natural_frequencies()
    assert "band-limited" not in str(info.value)


@pytest.mark.parametrize("n", [10_000, 100_000])
def test_a_grounded_chain_of_1e5_dofs_matches_its_closed_form(n):
    # omega_j = 2 sqrt(k/m) sin((2j - 1) pi / (2 (2n + 1))) for the fixed-free chain.
    s = spring_chain(n)
    m = s.undamped_modes(n=6)
    j = np.arange(1, 7)
    exact = 2 * np.sqrt(4.0 / 2.0) * np.sin((2 * j - 1) * np.pi / (2 * (2 * n + 1)))
    # The spectrum spans (4n / pi)^2 = 1.6e10 at 1e5 DOFs: 1e-6 is what double precision
    # leaves of the lowest frequency (measured 3.7e-7 at 1e5, 4e-9 at 1e4).
    np.testing.assert_allclose(m.natural_frequencies, exact, rtol=1e-6)
    assert m.method == "shift-invert-lanczos" and m.shift < 0 and m.n_rigid == 0
    np.testing.assert_allclose(m.shapes.T @ (s.M @ m.shapes), np.eye(6), atol=1e-12)


def test_a_free_free_chain_has_its_rigid_body_mode_at_exactly_zero():
    n = 20_000
    wn = spring_chain(n, grounded=False).natural_frequencies(n=5)
    exact = 2 * np.sqrt(2.0) * np.sin(np.arange(5) * np.pi / (2 * n))
    assert wn[0] == 0.0
    np.testing.assert_allclose(wn[1:], exact[1:], rtol=1e-7)


def test_sparse_lanczos_equals_a_dense_solve_of_the_same_frame():
    frame = grid_frame(26, 26)  # 2,028 DOFs: above the densifying limit, small enough to check
    assert frame.n > 2000
    m = frame.undamped_modes(n=12)
    lam = sla.eigh(frame.K.toarray(), frame.M.toarray(), eigvals_only=True,
                   subset_by_index=[0, 11])
    assert m.method == "shift-invert-lanczos" and m.n_rigid == 3
    np.testing.assert_array_equal(m.natural_frequencies[:3], 0.0)
    # Measured: 1e-12 relative, the rounding of the dense solve itself.
    np.testing.assert_allclose(m.eigenvalues[3:], lam[3:], rtol=1e-10)
    psi = m.shapes
    residual = frame.K @ psi - (frame.M @ psi) * m.eigenvalues
    assert np.abs(residual).max() < 1e-9 * m.eigenvalues.max() * np.abs(frame.M @ psi).max()
    np.testing.assert_allclose(psi.T @ (frame.M @ psi), np.eye(12), atol=1e-12)
    np.testing.assert_allclose(psi.T @ (frame.K @ psi), np.diag(m.eigenvalues),
                               atol=1e-9 * m.eigenvalues.max())


def test_a_free_frame_of_1e4_dofs_has_three_rigid_body_modes_at_zero():
    frame = grid_frame(58, 58)  # 10,092 DOFs
    wn, psi = frame.modes(n=8)
    np.testing.assert_array_equal(wn[:3], 0.0)
    assert wn[3] > 1.0  # the first elastic mode, 1.209 rad/s
    # The three rigid-body shapes span u, v and the in-plane rotation: K annihilates them.
    assert np.abs(frame.K @ psi[:, :3]).max() < 1e-8 * np.abs(frame.K @ psi[:, 3:]).max()


@pytest.mark.slow
def test_a_free_frame_of_1e5_dofs_in_seconds():
    frame = grid_frame(185, 185)  # 102,675 DOFs
    m = frame.undamped_modes(n=10)
    assert m.n_rigid == 3 and m.natural_frequencies[3] == pytest.approx(0.37634, abs=1e-5)
    np.testing.assert_allclose(m.shapes.T @ (frame.M @ m.shapes), np.eye(10), atol=1e-12)


def test_a_cantilever_above_the_dense_limit_matches_beta_n_l():
    beam = clamped_beam(1001, sparse=True)  # 2,002 DOFs
    wn = beam.natural_frequencies(n=4)
    exact = CANTILEVER_BL**2  # EI = rho A = L = 1
    # The FE model is converged (h^4: < 1e-12); rounding is not: its spectrum spans
    # 60 N^4 = 6e13, which leaves about 1e-5 of omega_1 (measured 1e-7 to 4e-5 with the
    # shift between 0 and -2000; a dense eigh(K, M) of the same model is off by 1.3e-2).
    np.testing.assert_allclose(wn, exact, rtol=1e-3)
    np.testing.assert_allclose(wn[1:], exact[1:], rtol=1e-5)


def test_a_subset_of_a_dense_model_is_the_lowest_of_all():
    s = clamped_beam(30)
    # LAPACK's subset and full solvers round differently: 2e-9 at omega_1 (cond 5e7).
    np.testing.assert_allclose(s.natural_frequencies(n=5), s.natural_frequencies()[:5],
                               rtol=1e-7)
    wn, psi = s.modes(n=3)
    assert psi.shape == (60, 3)


@pytest.mark.parametrize("bad", [0, -1, 2.5, True])
def test_n_must_be_a_positive_integer(bad):
    with pytest.raises(SpecbasisError, match="n: expected a positive integer"):
        chain([1.0, 2.0], [3.0, 4.0]).natural_frequencies(n=bad)


def test_more_modes_than_a_model_has_are_refused():
    with pytest.raises(SpecbasisError, match="n: asks for 3 modes"):
        chain([1.0, 2.0], [3.0, 4.0]).natural_frequencies(n=3)
    with pytest.raises(SpecbasisError, match="n: asks for 2001 modes"):
        spring_chain(2001).natural_frequencies(n=2001)


# --------------------------------------------------------------------------- singular mass


def test_massless_rotations_give_the_frequencies_of_the_guyan_translational_model():
    # Guyan reduction is exact for massless condensed DOFs: the two must agree.
    beam = clamped_beam(20)
    t = beam_translations(20)
    full = lumped(beam, [t])
    with pytest.raises(np.linalg.LinAlgError):
        np.linalg.cholesky(full.M)  # the case the old solver refused
    m = full.undamped_modes()
    reduced = condense(full.M, full.K, t, method="guyan")
    wn_reduced = reduced.natural_frequencies()
    assert m.method == "massless-condensation" and m.n_infinite == 20
    assert m.natural_frequencies.shape == (20,)
    np.testing.assert_allclose(m.natural_frequencies, wn_reduced, rtol=1e-10)
    # Lumping costs accuracy, but not much: the cantilever's omega_1 within 0.2 %.
    assert m.natural_frequencies[0] == pytest.approx(CANTILEVER_BL[0] ** 2, rel=2e-3)
    psi = m.shapes
    np.testing.assert_allclose(psi.T @ full.M @ psi, np.eye(20), atol=1e-12)
    np.testing.assert_allclose(psi.T @ full.K @ psi, np.diag(m.eigenvalues),
                               atol=1e-9 * m.eigenvalues.max())


def test_a_massless_model_with_a_general_singular_mass_matrix():
    # M = v v^T singular without zero rows: the null space is not made of coordinates.
    v = np.array([1.0, 2.0, 3.0])
    K = np.diag([2.0, 3.0, 4.0])
    m = System(np.outer(v, v), K).undamped_modes()
    # One finite mode: the static shape x = K^-1 v, at lambda = 1 / (v^T K^-1 v).
    lam = 1.0 / (v @ np.linalg.solve(K, v))
    assert m.n_infinite == 2 and m.eigenvalues == pytest.approx([lam], rel=1e-12)
    x = np.linalg.solve(K, v)
    np.testing.assert_allclose(m.shapes[:, 0], x / np.sqrt((v @ x) ** 2), rtol=1e-10)


def test_a_sparse_frame_with_massless_rotations_matches_its_guyan_model():
    frame = grid_frame(30, 25, support="clamped-edge")  # 2,175 DOFs: the sparse solver
    u, v = frame_translations(frame.n)
    full = lumped(frame, [u, v])
    m = full.undamped_modes(n=8)
    t = np.sort(np.concatenate([u, v]))
    wn_reduced = condense(full.M, full.K, t, method="guyan").natural_frequencies(n=8)
    assert m.method == "shift-invert-lanczos" and m.n_infinite == frame.n // 3
    np.testing.assert_allclose(m.natural_frequencies, wn_reduced, rtol=1e-9)
    np.testing.assert_allclose(m.shapes.T @ (full.M @ m.shapes), np.eye(8), atol=1e-12)


def test_a_free_free_lumped_beam_has_two_rigid_body_modes_at_zero():
    beam = clamped_beam(16, ends="free-free")
    t = beam_translations(16, ends="free-free")
    wn = lumped(beam, [t]).natural_frequencies()
    np.testing.assert_array_equal(wn[:2], 0.0)
    assert wn.size == t.size and wn[2] > 10.0  # the first elastic mode, about 22.4 rad/s


def test_a_coordinate_with_neither_mass_nor_stiffness_is_named():
    M = np.diag([1.0, 0.0])
    K = np.diag([1.0, 0.0])
    with pytest.raises(MatrixPropertyError, match="neither mass nor stiffness"):
        System(M, K).natural_frequencies()


def test_an_indefinite_mass_is_still_refused():
    with pytest.raises(MatrixPropertyError, match="M: must be positive definite or positive "
                                                  "semi-definite"):
        System(np.diag([1.0, -1.0, 0.0]), np.eye(3)).natural_frequencies()


def test_more_finite_modes_than_the_mass_has_rank_are_refused():
    with pytest.raises(SpecbasisError, match="2 finite ones.*1 massless"):
        System(np.diag([1.0, 2.0, 0.0]), np.diag([1.0, 2.0, 3.0])).natural_frequencies(n=3)


# --------------------------------------------------------------------------- damped modes


def test_damped_modes_of_a_model_with_massless_rotations_are_those_of_its_guyan_model():
    beam = clamped_beam(12)
    t = beam_translations(12)
    full = lumped(beam, [t])
    # Hysteretic damping proportional to K condenses exactly to 0.02 K_R; viscous
    # damping proportional to the (massive) mass stays on the translations.
    red = condense(full.M, full.K, t, method="guyan")
    a = System(full.M, full.K, C=0.1 * full.M, D=0.02 * full.K).damped_modes()
    b = System(red.M, red.K, C=0.1 * red.M, D=0.02 * red.K).damped_modes()
    assert a.shapes.shape == (beam.n, t.size)
    np.testing.assert_allclose(a.eigenvalues, b.eigenvalues, rtol=1e-9)
    np.testing.assert_allclose(a.damping_ratios, b.damping_ratios, rtol=1e-8)
    # The translations of each shape are the reduced model's, up to the unit scaling.
    ratio = a.shapes[t] / b.shapes
    np.testing.assert_allclose(ratio / ratio[0], 1.0, atol=1e-7)


def test_damped_modes_find_the_rigid_body_modes_of_a_lumped_free_free_beam():
    beam = clamped_beam(10, ends="free-free")
    t = beam_translations(10, ends="free-free")
    full = lumped(beam, [t])
    modes = System(full.M, full.K, C=0.01 * full.M).damped_modes()
    np.testing.assert_array_equal(modes.natural_frequencies[:2], 0.0)
    assert np.isnan(modes.damping_ratios[:2]).all()


def test_a_dashpot_on_a_massless_coordinate_is_refused():
    M = np.diag([1.0, 0.0])
    K = np.array([[2.0, -1.0], [-1.0, 1.0]])
    with pytest.raises(MatrixPropertyError, match="C: acts on massless"):
        System(M, K, C=np.diag([0.0, 0.1])).damped_modes()


def test_damped_modes_of_a_positive_definite_model_are_unchanged():
    # The condensation is the identity for a positive definite M: undamped limit check.
    s = chain([1.0, 0.8, 0.6], [900.0, 700.0, 500.0], viscous=[1e-9, 1e-9, 1e-9])
    np.testing.assert_allclose(s.damped_modes().natural_frequencies, s.natural_frequencies(),
                               rtol=1e-8)
