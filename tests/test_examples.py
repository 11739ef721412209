"""Tests of specbasis.examples: chains, the paper's 3-mass system, random systems."""

from __future__ import annotations

import numpy as np
import pytest

from specbasis import examples
from specbasis.errors import NonFiniteError, ShapeError, SpecbasisError
from specbasis.examples import chain, fabunmi_1988, fabunmi_1988_omega, random_system

# --------------------------------------------------------------------------- chain


def test_grounded_two_mass_chain_matches_hand_assembled_matrices():
    system = chain([2.0, 3.0], [5.0, 7.0], viscous=[0.1, 0.2], hysteretic=[0.3, 0.4])
    np.testing.assert_array_equal(system.M, [[2.0, 0.0], [0.0, 3.0]])
    np.testing.assert_array_equal(system.K, [[12.0, -7.0], [-7.0, 7.0]])
    np.testing.assert_allclose(system.C, [[0.3, -0.2], [-0.2, 0.2]], rtol=1e-15)
    np.testing.assert_allclose(system.D, [[0.7, -0.4], [-0.4, 0.4]], rtol=1e-15)


def test_undamped_chain_has_no_damping_matrices():
    system = chain([1.0], [4.0])
    assert system.C is None and system.D is None
    assert system.natural_frequencies() == pytest.approx([2.0])


def test_free_free_chain_matches_hand_assembled_stiffness():
    system = chain([1.0, 2.0, 3.0], [4.0, 5.0], grounded=False)
    np.testing.assert_array_equal(system.K, [[4.0, -4.0, 0.0], [-4.0, 9.0, -5.0], [0.0, -5.0, 5.0]])


def test_free_free_chain_has_exactly_one_zero_natural_frequency():
    system = chain([1.0, 2.0, 3.0], [4.0, 5.0], grounded=False)
    wn, psi = system.modes()
    assert wn[0] == 0.0
    assert np.all(wn[1:] > 0.5)
    # The rigid-body mode moves every mass alike, with psi^T M psi = 1 for total mass 6.
    np.testing.assert_allclose(psi[:, 0], np.full(3, 1 / np.sqrt(6.0)), rtol=1e-10)


def test_free_free_two_mass_chain_frequency_is_sqrt_k_over_reduced_mass():
    m1, m2, k = 1.0, 3.0, 2.0
    wn = chain([m1, m2], [k], grounded=False).natural_frequencies()
    assert wn[1] == pytest.approx(np.sqrt(k * (m1 + m2) / (m1 * m2)), rel=1e-12)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"masses": [1.0, 1.0], "springs": [1.0]}, "springs: has 1 entries but 2 .*grounded"),
        (
            {"masses": [1.0, 1.0], "springs": [1.0, 1.0], "grounded": False},
            "springs: has 2 entries but 1 .*free-free",
        ),
        ({"masses": [1.0, 1.0], "springs": [1.0, 1.0], "viscous": [0.1]}, "viscous: has 1"),
        (
            {"masses": [1.0, 1.0], "springs": [1.0, 1.0], "hysteretic": [0.1, 0.1, 0.1]},
            "hysteretic: has 3",
        ),
        ({"masses": [[1.0, 1.0]], "springs": [1.0, 1.0]}, "masses: expected a 1-D"),
        ({"masses": [], "springs": []}, "masses: is empty"),
    ],
)
def test_chain_with_wrong_lengths_raises_shape_error(kwargs, match):
    with pytest.raises(ShapeError, match=match):
        chain(**kwargs)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"masses": [1.0, -1.0], "springs": [1.0, 1.0]}, "masses: entry 1 is -1; .* > 0"),
        ({"masses": [1.0, 1.0], "springs": [0.0, 1.0]}, "springs: entry 0 is 0; .* > 0"),
        (
            {"masses": [1.0, 1.0], "springs": [1.0, 1.0], "viscous": [0.1, -0.1]},
            "viscous: entry 1 is -0.1; .* >= 0",
        ),
    ],
)
def test_chain_with_non_positive_parameters_raises(kwargs, match):
    with pytest.raises(SpecbasisError, match=match):
        chain(**kwargs)


def test_chain_with_nan_mass_raises():
    with pytest.raises(NonFiniteError, match="masses: holds NaN"):
        chain([1.0, np.nan], [1.0, 1.0])


# --------------------------------------------------------------------------- the paper


def test_fabunmi_system_has_the_papers_masses_and_complex_stiffnesses():
    system = fabunmi_1988()
    np.testing.assert_array_equal(system.M, np.diag([1.0, 0.5, 0.5]))
    # ground-(1 + 0.05i)-m1-(1 + 0.05i)-m2-(10 + 0.5i)-m3
    k = np.array([[2.0, -1.0, 0.0], [-1.0, 11.0, -10.0], [0.0, -10.0, 10.0]])
    np.testing.assert_allclose(system.K + 1j * system.D, k * (1 + 0.05j), rtol=1e-15)
    assert system.C is None


def test_fabunmi_natural_frequencies_are_0616_1603_6407():
    np.testing.assert_allclose(
        fabunmi_1988().natural_frequencies(), [0.616, 1.603, 6.407], atol=1e-3
    )


def test_fabunmi_band_holds_exactly_two_resonances():
    lo, hi = examples.FABUNMI_BAND
    wn = fabunmi_1988().natural_frequencies()
    assert np.count_nonzero((wn >= lo) & (wn <= hi)) == 2


def test_fabunmi_frequency_lines_are_100_between_01_and_3():
    omega = fabunmi_1988_omega()
    assert omega.shape == (examples.FABUNMI_N_FREQ,) == (100,)
    assert omega[0] == 0.1 and omega[-1] == 3.0
    np.testing.assert_allclose(np.diff(omega), 2.9 / 99, rtol=1e-12)


def test_fabunmi_pairs_are_the_six_distinct_mobilities():
    pairs = examples.FABUNMI_PAIRS
    assert len(pairs) == 6
    assert {tuple(sorted(p)) for p in pairs} == {(i, j) for i in range(3) for j in range(i, 3)}
    assert pairs[:3] == ((0, 0), (1, 1), (2, 2))
    assert examples.FABUNMI_NOISE == 0.05


# --------------------------------------------------------------------------- random systems


@pytest.mark.parametrize("damping", ["viscous", "hysteretic", "both", None])
def test_random_system_matrices_are_symmetric_positive_definite(damping):
    system = random_system(10, rng=11, damping=damping)
    for name in ("M", "K", "C", "D"):
        A = getattr(system, name)
        if A is None:
            continue
        np.testing.assert_array_equal(A, A.T)
        assert np.linalg.eigvalsh(A).min() > 0, name
    assert (system.C is not None) == (damping in ("viscous", "both"))
    assert (system.D is not None) == (damping in ("hysteretic", "both"))
    assert np.linalg.cond(system.M) <= 10.0 + 1e-9


@pytest.mark.parametrize("n, band", [(1, (0.5, 5.0)), (12, (0.5, 5.0)), (5, (10.0, 11.0))])
def test_random_system_natural_frequencies_lie_inside_band(n, band):
    wn = random_system(n, rng=n, band=band).natural_frequencies()
    assert wn.shape == (n,)
    assert np.all((wn > band[0]) & (wn < band[1]))
    # Jitter of a quarter cell keeps neighbours at least half a cell apart.
    assert np.all(np.diff(wn) >= 0.5 * (band[1] - band[0]) / n * (1 - 1e-9))


def test_random_system_has_target_modal_damping_and_couples_modes():
    zeta = 0.03
    system = random_system(6, rng=9, damping="both", damping_ratio=zeta)
    wn, psi = system.modes()
    Cm = psi.T @ system.C @ psi
    Dm = psi.T @ system.D @ psi
    np.testing.assert_allclose(np.diag(Cm) / (2 * wn), zeta, rtol=1e-9)
    np.testing.assert_allclose(np.diag(Dm) / wn**2, 2 * zeta, rtol=1e-9)
    off = Cm - np.diag(np.diag(Cm))
    assert np.abs(off).max() > 0.05 * np.abs(np.diag(Cm)).min()


def test_random_system_is_reproducible_from_a_seed():
    a = random_system(4, rng=5, damping="both")
    b = random_system(4, rng=5, damping="both")
    c = random_system(4, rng=6, damping="both")
    for name in ("M", "K", "C", "D"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert not np.array_equal(a.K, c.K)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"n": 0}, "n: expected a positive integer"),
        ({"n": 2.0}, "n: expected a positive integer"),
        ({"n": 3, "damping": "coulomb"}, "damping: unknown kind 'coulomb'"),
        ({"n": 3, "band": (5.0, 1.0)}, r"band: expected finite 0 < low < high"),
        ({"n": 3, "band": 1.0}, "band: expected a pair"),
        ({"n": 3, "damping_ratio": -0.1}, "damping_ratio: must be a finite number >= 0"),
    ],
)
def test_random_system_bad_arguments_are_refused(kwargs, match):
    with pytest.raises(SpecbasisError, match=match):
        random_system(**kwargs)
