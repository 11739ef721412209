"""Tests of specbasis.identify: damping, complex stiffness and mass, Eqs. (20)-(24).

The truths are the matrices of systems built here (random well-conditioned models and the
paper's 3-mass chain), and a literal transcription of the paper's formulas with
numpy.linalg.pinv, which checks the streamed semi-normal-equation path independently.

Tolerance of exact recovery: the issue asks for a relative Frobenius error below 1e-9 on
noise-free data. The sources of error are the FRF solve (cond(Z) eps), the cancellation in
F - K X + M X Ω² (which amplifies by about ||K|| / (ω ||C||) ~ 1/(2 ζ) = 25) and the
semi-normal equations (cond(A)² eps, cond bounded by the switch to the explicit Q);
observed errors are below 1e-11, so 1e-9 has a margin of ~100.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.sparse as sp

from helpers import OMEGA, frf_data, rel
from specbasis import (
    ResponseData,
    add_noise,
    identify_complex_stiffness,
    identify_damping,
    identify_mass,
    spectral_basis,
)
from specbasis.errors import (
    EmptyDataError,
    MatrixPropertyError,
    NonFiniteError,
    NonUniqueWarning,
    RedundantCoordinateError,
    ShapeError,
    SpecbasisError,
    ZeroFrequencyError,
)
from specbasis.examples import fabunmi_1988, fabunmi_1988_omega, random_system

EXACT = 1e-9
# random_system puts the natural frequencies in (0.5, 5) rad/s; 0.2-7 rad/s holds them all.




def real_symmetric_part(A):
    """The paper's ¼(A + Ā + Aᵀ + A^H), literally."""
    return ((A + A.conj() + A.T + A.conj().T) / 4).real


# --------------------------------------------------------------------------- exact recovery

SIZES = [2, 5, 12]
NOISE_ARG = [0, None]  # noise-free declared, and estimated from the (noise-free) data


@pytest.mark.parametrize("noise", NOISE_ARG, ids=["noise=0", "noise-estimated"])
@pytest.mark.parametrize("n", SIZES)
def test_eq20_recovers_viscous_damping_exactly(n, noise):
    system = random_system(n, rng=100 + n, damping="viscous")
    C = identify_damping(frf_data(system), system.M, system.K, model="viscous", noise=noise)
    assert rel(C, system.C) < EXACT


@pytest.mark.parametrize("noise", NOISE_ARG, ids=["noise=0", "noise-estimated"])
@pytest.mark.parametrize("n", SIZES)
def test_eq21_recovers_hysteretic_damping_exactly(n, noise):
    system = random_system(n, rng=200 + n, damping="hysteretic")
    D = identify_damping(frf_data(system), system.M, system.K, model="hysteretic", noise=noise)
    assert rel(D, system.D) < EXACT


@pytest.mark.parametrize("noise", NOISE_ARG, ids=["noise=0", "noise-estimated"])
@pytest.mark.parametrize("n", SIZES)
def test_eq22_recovers_complex_stiffness_exactly(n, noise):
    system = random_system(n, rng=300 + n, damping="hysteretic")
    Kc = identify_complex_stiffness(frf_data(system), system.M, noise=noise)
    assert rel(Kc, system.K + 1j * system.D) < EXACT
    # The imaginary part alone is the small (2 % damping) D; it is not swamped by the
    # round-off of K (observed ~1e-15 relative to ||D||).
    assert rel(Kc.imag, system.D) < EXACT


@pytest.mark.parametrize("noise", NOISE_ARG, ids=["noise=0", "noise-estimated"])
@pytest.mark.parametrize("n", SIZES)
def test_eq23_recovers_mass_given_stiffness_and_viscous_damping_exactly(n, noise):
    system = random_system(n, rng=400 + n, damping="viscous")
    M = identify_mass(frf_data(system), system.K, C=system.C, noise=noise)
    assert rel(M, system.M) < EXACT


@pytest.mark.parametrize("noise", NOISE_ARG, ids=["noise=0", "noise-estimated"])
@pytest.mark.parametrize("n", SIZES)
def test_eq24_recovers_mass_given_stiffness_and_hysteretic_damping_exactly(n, noise):
    system = random_system(n, rng=500 + n, damping="hysteretic")
    M = identify_mass(frf_data(system), system.K, D=system.D, noise=noise)
    assert rel(M, system.M) < EXACT


@pytest.mark.parametrize("n", SIZES)
def test_eq23_recovers_mass_of_undamped_system_with_neither_C_nor_D(n):
    system = random_system(n, rng=600 + n, damping=None)
    # No line hits an undamped resonance exactly (the natural frequencies are jittered).
    M = identify_mass(frf_data(system), system.K)
    assert rel(M, system.M) < EXACT


@pytest.mark.parametrize("n", [2, 3, 4])
def test_one_load_case_gives_full_dynamical_rank_and_exact_recovery(n):
    # One unit force at coordinate 0 excites every mode (no mode has a node there), so the
    # R x n_freq response matrix already has dynamical rank R.
    system = random_system(n, rng=700 + n, damping="both")
    data = frf_data(system, inputs=[0])
    assert (data.N, data.n_load_cases) == (OMEGA.size, 1)
    assert spectral_basis(data.X, load_case=data.load_case).rank == n
    K, M, C, D = system.K, system.M, system.C, system.D
    # With both C and D present, each equation gets the other damping folded in as known:
    # F - i D X is the force balanced by the viscous model, and so on.
    viscous = ResponseData(data.X, data.forces - 1j * D @ data.X, data.omega, data.load_case)
    hysteretic = ResponseData(
        data.X, data.forces - 1j * (C @ data.X) * data.omega, data.omega, data.load_case
    )
    assert rel(identify_damping(viscous, M, K), C) < EXACT
    assert rel(identify_mass(viscous, K, C=C), M) < EXACT
    assert rel(identify_damping(hysteretic, M, K, model="hysteretic"), D) < EXACT
    assert rel(identify_complex_stiffness(hysteretic, M), K + 1j * D) < EXACT
    assert rel(identify_mass(hysteretic, K, D=D), M) < EXACT


def test_subset_of_inputs_recovers_exactly():
    system = random_system(5, rng=800, damping="both")
    data = frf_data(system, inputs=[3, 1])
    assert (data.R, data.N, data.n_load_cases) == (5, 2 * OMEGA.size, 2)
    K, M, C, D = system.K, system.M, system.C, system.D
    viscous = ResponseData(data.X, data.forces - 1j * D @ data.X, data.omega, data.load_case)
    assert rel(identify_damping(viscous, M, K, noise=0), C) < EXACT
    assert rel(identify_mass(viscous, K, C=C), M) < EXACT


def test_general_force_vectors_dense_forces_recover_exactly():
    # Two load cases, each a fixed force pattern on all coordinates (not unit FRF forces),
    # so F is dense and X = H(ω) f; frequency lines ascend within each load case.
    system = random_system(4, rng=900, damping="viscous")
    H = system.frf(OMEGA)
    f = np.random.default_rng(901).standard_normal((4, 2))
    X = np.hstack([(H @ f[:, j]).T for j in range(2)])
    F = np.repeat(f, OMEGA.size, axis=1)
    data = ResponseData(X, F, np.tile(OMEGA, 2), np.repeat([0, 1], OMEGA.size))
    assert rel(identify_damping(data, system.M, system.K), system.C) < EXACT
    assert rel(identify_mass(data, system.K, C=system.C), system.M) < EXACT


def test_eqs21_22_accept_a_zero_frequency_line():
    # Eqs. (21)-(22) have no 1/ω; the static line 0 rad/s is valid data for them.
    system = random_system(3, rng=1000, damping="hysteretic")
    omega = np.concatenate([[0.0], OMEGA])
    data = frf_data(system, omega)
    assert rel(identify_damping(data, system.M, system.K, model="hysteretic"), system.D) < EXACT
    assert rel(identify_complex_stiffness(data, system.M), system.K + 1j * system.D) < EXACT


# --------------------------------------------------------------------------- the formulas


@pytest.fixture(scope="module")
def noisy_case():
    """A small noisy case: 3 DOF with both dampings, 1 % noise, all modes in the band."""
    system = random_system(3, rng=1100, damping="both")
    omega = np.linspace(0.2, 7.0, 120)
    H = add_noise(system.frf(omega), 0.01, rng=1101)
    return system, ResponseData.from_frf(H, omega)


def reference_estimates(system, data):
    """Eqs. (20)-(24) transcribed literally, with numpy's SVD pseudoinverse."""
    X, F, w = data.X, data.forces, data.omega
    M, K, C, D = system.M, system.K, system.C, system.D
    Xp = np.linalg.pinv(X)
    return {
        "eq20": -1j * ((F - K @ X + M @ X * w**2) / w) @ Xp,
        "eq21": -1j * ((F + M @ X * w**2) @ Xp - K),
        "eq22": (F + M @ X * w**2) @ Xp,
        "eq23": ((1j * C @ X * w + K @ X - F) / w**2) @ Xp,
        "eq24": (((K + 1j * D) @ X - F) / w**2) @ Xp,
    }


def library_estimates(system, data):
    M, K, C, D = system.M, system.K, system.C, system.D
    return {
        "eq20": identify_damping(data, M, K, model="viscous", weighting="none", refine=False),
        "eq21": identify_damping(data, M, K, model="hysteretic", weighting="none",
                                 refine=False),
        "eq22": identify_complex_stiffness(data, M, weighting="none", refine=False),
        "eq23": identify_mass(data, K, C=C, weighting="none", refine=False),
        "eq24": identify_mass(data, K, D=D, weighting="none", refine=False),
    }


@pytest.mark.parametrize("eq", ["eq20", "eq21", "eq22", "eq23", "eq24"])
def test_weighting_none_is_the_papers_formula_with_a_plain_pseudoinverse(noisy_case, eq):
    system, data = noisy_case
    raw = reference_estimates(system, data)[eq]
    got = library_estimates(system, data)[eq]
    expected = (raw + raw.T) / 2 if eq == "eq22" else real_symmetric_part(raw)
    # QR semi-normal equations against an SVD on cond(X) ~ 10 data: both ~1e-14; the
    # noisy estimate itself is far from the truth, but the two computations of it agree.
    assert rel(got, expected) < 1e-10
    # With noise the raw estimate is not symmetric, so the physical part is a real choice.
    assert rel(raw, raw.T) > 1e-6


@pytest.mark.parametrize("eq", ["eq20", "eq21", "eq23", "eq24"])
def test_damping_and_mass_estimates_are_real_symmetric(noisy_case, eq):
    est = library_estimates(*noisy_case)[eq]
    assert est.dtype == np.float64
    np.testing.assert_array_equal(est, est.T)


def test_complex_stiffness_estimate_is_complex_symmetric_not_hermitian(noisy_case):
    Kc = library_estimates(*noisy_case)["eq22"]
    assert np.iscomplexobj(Kc)
    np.testing.assert_array_equal(Kc, Kc.T)
    # The imaginary part is D (positive definite), so K + iD is not Hermitian.
    assert np.all(np.linalg.eigvalsh(Kc.imag) > 0)


@pytest.mark.parametrize("seed", range(3))
def test_noisy_estimates_are_close_to_the_truth(seed):
    # A plausibility bound, not exactness. (The `noisy_case` system also has viscous damping,
    # which Eqs. 22 and 24 do not model, so a hysteretic-only system is used here.) Over ten
    # draws of 1 % noise the errors were 0.1-0.4 % in K + iD and 1-3.5 % in M; 2 % and 10 %
    # bound other draws.
    system = random_system(3, rng=1110, damping="hysteretic")
    omega = np.linspace(0.2, 7.0, 120)
    data = ResponseData.from_frf(add_noise(system.frf(omega), 0.01, rng=1111 + seed), omega)
    Kc = identify_complex_stiffness(data, system.M)
    assert rel(Kc, system.K + 1j * system.D) < 0.02
    assert rel(identify_mass(data, system.K, D=system.D), system.M) < 0.1


# --------------------------------------------------------------------------- redundancy

IDENTIFIERS = {
    "damping-viscous": lambda d, eye, **kw: identify_damping(d, eye, eye, **kw),
    "damping-hysteretic": lambda d, eye, **kw: identify_damping(
        d, eye, eye, model="hysteretic", **kw
    ),
    "complex-stiffness": lambda d, eye, **kw: identify_complex_stiffness(d, eye, **kw),
    "mass-undamped": lambda d, eye, **kw: identify_mass(d, eye, **kw),
    "mass-viscous": lambda d, eye, **kw: identify_mass(d, eye, C=eye, **kw),
    "mass-hysteretic": lambda d, eye, **kw: identify_mass(d, eye, D=eye, **kw),
}


def with_extra_sensor(data, index, row):
    """Data with one more coordinate (an unloaded sensor) inserted at ``index``."""
    X = np.insert(data.X, index, row, axis=0)
    F = np.insert(data.forces, index, 0.0, axis=0)
    return ResponseData(X, F, data.omega, data.load_case)


@pytest.fixture(scope="module")
def four_dof_data():
    return frf_data(random_system(4, rng=1200, damping="viscous"))


@pytest.mark.parametrize("noise", NOISE_ARG, ids=["noise=0", "noise-estimated"])
@pytest.mark.parametrize("identify", IDENTIFIERS.values(), ids=IDENTIFIERS.keys())
def test_exactly_redundant_sensor_raises_naming_it(four_dof_data, identify, noise):
    X = four_dof_data.X
    data = with_extra_sensor(four_dof_data, 3, 0.7 * X[0] + (0.3 - 1.1j) * X[2])
    b = spectral_basis(data.X, noise=noise, load_case=data.load_case)
    assert 3 in b.redundant and b.singular == (3,) and b.rank == data.R - 1
    with pytest.raises(RedundantCoordinateError, match=r"coordinate\(s\) \[3\]") as info:
        identify(data, np.eye(5), noise=noise)
    assert info.value.coordinates == (3,)


@pytest.mark.parametrize("identify", IDENTIFIERS.values(), ids=IDENTIFIERS.keys())
def test_proportional_sensors_side_by_side_raise_naming_the_second(four_dof_data, identify):
    # A second accelerometer next to coordinate 1, with a 2 % different calibration.
    data = with_extra_sensor(four_dof_data, 4, 1.02 * four_dof_data.X[1])
    with pytest.raises(RedundantCoordinateError, match=r"\[4\]") as info:
        identify(data, np.eye(5))
    assert info.value.coordinates == (4,)


def test_noisy_side_by_side_sensors_are_redundant_but_not_singular_so_they_warn(four_dof_data):
    # With independent 1 % noise on each sensor the repeated one adds only noise: A is
    # invertible (an answer exists) but it is not unique to the structure.
    X = np.vstack([four_dof_data.X, four_dof_data.X[1]])
    F = np.vstack([four_dof_data.forces, np.zeros(four_dof_data.N)])
    data = ResponseData(add_noise(X, 0.01, 1201), F, four_dof_data.omega, four_dof_data.load_case)
    b = spectral_basis(data.X, load_case=data.load_case)
    assert b.redundant == (4,) and b.singular == () and b.rank == 4
    with pytest.warns(NonUniqueWarning, match=r"\[4\] add nothing above the noise"):
        identify_complex_stiffness(data, np.eye(5))


# --------------------------------------------------------------------------- the paper's example


@pytest.fixture(scope="module")
def paper():
    return fabunmi_1988()


PAPER_IDENTIFIERS = {
    "eq21": lambda s, d, **kw: identify_damping(d, s.M, s.K, model="hysteretic", **kw),
    "eq22": lambda s, d, **kw: identify_complex_stiffness(d, s.M, **kw),
    "eq24": lambda s, d, **kw: identify_mass(d, s.K, D=s.D, **kw),
}


@pytest.mark.parametrize("noise", [None, 0.05], ids=["noise-estimated", "noise=0.05"])
@pytest.mark.parametrize("identify", PAPER_IDENTIFIERS.values(), ids=PAPER_IDENTIFIERS.keys())
def test_paper_three_dof_model_over_two_resonance_band_is_not_unique(paper, identify, noise):
    """Only 2 resonances in 0.1-3 rad/s: the paper's 3-DOF linear estimates are not unique.

    The paper's sequential test finds rank 2 < R = 3; judged jointly the third term (the
    6.4 rad/s mode's quasi-static flexibility) is in the data but weak (under 10 x its
    threshold), so the linear estimators, which have no fit information, warn."""
    omega = fabunmi_1988_omega()
    data = ResponseData.from_frf(add_noise(paper.frf(omega), 0.05, 1300), omega)
    with pytest.warns(NonUniqueWarning, match=r"weakest of its terms stands only"):
        identify(paper, data, noise=noise, refine=False)
    b = spectral_basis(data.X, load_case=data.load_case, method="sequential")
    assert b.rank == 2


@pytest.mark.parametrize("identify", PAPER_IDENTIFIERS.values(), ids=PAPER_IDENTIFIERS.keys())
def test_paper_band_refined_verdict_follows_what_the_fit_determines(paper, identify):
    # Refined, the fit's information decides: the damping (Eq. 21) and complex stiffness
    # (Eq. 22) of the 6.4 rad/s mode are barely in 0.1-3 rad/s (relative std 0.25-0.3:
    # non-unique, said); the mass given K and D is determined (std ~3 %), and within
    # 4 standard deviations of the truth.
    omega = fabunmi_1988_omega()
    data = ResponseData.from_frf(add_noise(paper.frf(omega), 0.05, 1300), omega)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = identify(paper, data, full_output=True)
    if r.quantity == "mass":
        assert r.verdict == "consistent"
        assert np.linalg.norm(r.matrix - paper.M) < 4 * np.linalg.norm(r.std)
    else:
        assert r.verdict == "non-unique" and "weakest stands only" in r.reasons[0]


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("identify", PAPER_IDENTIFIERS.values(), ids=PAPER_IDENTIFIERS.keys())
def test_paper_band_holding_all_three_resonances_does_not_warn_at_1_percent(paper, identify, seed):
    omega = np.linspace(0.1, 8.0, 200)  # 0.616, 1.603 and 6.407 rad/s are all inside
    data = ResponseData.from_frf(add_noise(paper.frf(omega), 0.01, 1400 + seed), omega)
    with warnings.catch_warnings():
        warnings.simplefilter("error", NonUniqueWarning)
        identify(paper, data)


def test_paper_band_holding_all_three_resonances_identifies_complex_stiffness(paper):
    omega = np.linspace(0.1, 8.0, 200)
    data = ResponseData.from_frf(add_noise(paper.frf(omega), 0.01, 1500), omega)
    # Observed 1-3 % over seeds at 1 % noise (the weakest basis function, 7 % residual,
    # amplifies the noise); 10 % bounds other draws.
    assert rel(identify_complex_stiffness(data, paper.M), paper.K + 1j * paper.D) < 0.1


def test_paper_noise_free_three_dof_model_is_exact_even_over_two_resonances(paper):
    # Without noise the third mode still leaves its (small) trace in 0.1-3 rad/s: rank 3.
    omega = fabunmi_1988_omega()
    data = ResponseData.from_frf(paper.frf(omega), omega)
    Kc = identify_complex_stiffness(data, paper.M, noise=0)
    # The third basis function's residual is ~5e-4, amplifying round-off by ~1e3 (observed
    # 7e-14), still well inside the exactness bound.
    assert rel(Kc, paper.K + 1j * paper.D) < EXACT


def test_column_order_of_load_cases_does_not_change_the_identification():
    system = random_system(3, rng=1600, damping="viscous")
    data = frf_data(system)
    perm = np.arange(data.N).reshape(3, OMEGA.size).T.ravel()  # 0, 1, 2, 0, 1, 2, ...
    shuffled = ResponseData(
        data.X[:, perm], data.forces[:, perm], data.omega[perm], data.load_case[perm]
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error", NonUniqueWarning)
        C = identify_damping(shuffled, system.M, system.K)
    assert rel(C, system.C) < EXACT


# --------------------------------------------------------------------------- bad input


@pytest.fixture(scope="module")
def good():
    system = random_system(3, rng=1700, damping="both")
    return system, frf_data(system, np.linspace(0.2, 7.0, 60))


ALL_FUNCTIONS = {
    "damping-viscous": lambda s, d, **kw: identify_damping(d, s.M, s.K, **kw),
    "damping-hysteretic": lambda s, d, **kw: identify_damping(
        d, s.M, s.K, model="hysteretic", **kw
    ),
    "complex-stiffness": lambda s, d, **kw: identify_complex_stiffness(d, s.M, **kw),
    "mass": lambda s, d, **kw: identify_mass(d, s.K, C=s.C, **kw),
}


@pytest.mark.parametrize("identify", ALL_FUNCTIONS.values(), ids=ALL_FUNCTIONS.keys())
def test_data_must_be_response_data(good, identify):
    system, data = good
    with pytest.raises(SpecbasisError, match="data: expected a ResponseData"):
        identify(system, data.X)


@pytest.mark.parametrize("identify", ALL_FUNCTIONS.values(), ids=ALL_FUNCTIONS.keys())
def test_unknown_weighting_raises_naming_weighting(good, identify):
    with pytest.raises(SpecbasisError, match="weighting"):
        identify(*good, weighting="optimal")


@pytest.mark.parametrize("identify", ALL_FUNCTIONS.values(), ids=ALL_FUNCTIONS.keys())
@pytest.mark.parametrize("noise", [-0.05, np.nan])
def test_negative_or_nan_noise_raises_naming_noise(good, identify, noise):
    with pytest.raises(SpecbasisError, match="noise"):
        identify(*good, noise=noise)


def test_unknown_damping_model_raises_naming_model(good):
    system, data = good
    with pytest.raises(SpecbasisError, match="model"):
        identify_damping(data, system.M, system.K, model="coulomb")


def test_mass_with_both_viscous_and_hysteretic_damping_raises(good):
    system, data = good
    with pytest.raises(SpecbasisError, match=r"C, D: .*not both"):
        identify_mass(data, system.K, C=system.C, D=system.D)


@pytest.mark.parametrize(
    "call",
    [
        lambda s, d: identify_damping(d, s.M, s.K, model="viscous"),
        lambda s, d: identify_mass(d, s.K),
        lambda s, d: identify_mass(d, s.K, C=s.C),
        lambda s, d: identify_mass(d, s.K, D=s.D),
    ],
    ids=["eq20", "eq23-undamped", "eq23", "eq24"],
)
def test_zero_frequency_raises_where_the_equation_divides_by_omega(good, call):
    system, _ = good
    data = frf_data(system, np.concatenate([[0.0], np.linspace(0.2, 7.0, 60)]))
    with pytest.raises(ZeroFrequencyError, match="omega"):
        call(system, data)


def wrong_order(a):
    return np.pad(a, ((0, 1), (0, 1))) + np.diag([0, 0, 0, 1.0])


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda s, d: identify_damping(d, wrong_order(s.M), s.K), "M"),
        (lambda s, d: identify_damping(d, s.M, wrong_order(s.K)), "K"),
        (lambda s, d: identify_complex_stiffness(d, wrong_order(s.M)), "M"),
        (lambda s, d: identify_mass(d, wrong_order(s.K)), "K"),
        (lambda s, d: identify_mass(d, s.K, C=wrong_order(s.C)), "C"),
        (lambda s, d: identify_mass(d, s.K, D=wrong_order(s.D)), "D"),
    ],
)
def test_matrix_of_the_wrong_order_raises_naming_it(good, call, name):
    with pytest.raises(ShapeError, match=rf"{name}: has order 4 but the data has R = 3"):
        call(*good)


@pytest.mark.parametrize(
    "bad, error, pattern",
    [
        (lambda M: M[:, :2], MatrixPropertyError, "M: must be square"),
        (lambda M: M + np.triu(M, 1), MatrixPropertyError, "M: must be symmetric"),
        (lambda M: M + 1e-3j * np.eye(3), MatrixPropertyError, "M: must be real"),
        (lambda M: np.where(np.eye(3) > 0, np.nan, M), NonFiniteError, "M"),
        (lambda M: M[0], ShapeError, "M"),
    ],
    ids=["non-square", "non-symmetric", "complex", "nan", "1-D"],
)
def test_bad_mass_matrix_raises_naming_M(good, bad, error, pattern):
    system, data = good
    with pytest.raises(error, match=pattern):
        identify_complex_stiffness(data, bad(system.M))


def test_non_symmetric_stiffness_raises_naming_K(good):
    system, data = good
    K = system.K.copy()
    K[0, 2] += 0.1 * np.abs(K).max()
    with pytest.raises(MatrixPropertyError, match="K: must be symmetric"):
        identify_damping(data, system.M, K)
    with pytest.raises(MatrixPropertyError, match="K: must be symmetric"):
        identify_mass(data, K)


def test_sparse_matrices_are_refused_naming_the_argument(good):
    system, data = good
    with pytest.raises(MatrixPropertyError, match="M: sparse"):
        identify_complex_stiffness(data, sp.csr_array(system.M))


def test_fewer_columns_than_coordinates_raises(good):
    system, data = good
    short = ResponseData(data.X[:, :2], data.forces[:, :2], data.omega[:2])
    with pytest.raises(ShapeError, match="X: has 3 coordinates"):
        identify_complex_stiffness(short, system.M, noise=0)


def test_too_few_lines_to_estimate_noise_asks_for_noise(good):
    system, data = good
    short = ResponseData(data.X[:, :10], data.forces[:, :10], data.omega[:10])
    with pytest.raises(EmptyDataError, match="noise="):
        identify_complex_stiffness(short, system.M)


@pytest.mark.parametrize("n", [2, 5])
def test_column_norm_weighting_is_exact_on_noise_free_data(n):
    # Eqs. (5)-(6) hold column by column, so scaling columns keeps the estimator exact.
    system = random_system(n, rng=50 + n, damping="hysteretic")
    data = frf_data(system)
    D = identify_damping(data, system.M, system.K, model="hysteretic", weighting="column-norm")
    assert rel(D, system.D) < EXACT
    M = identify_mass(data, system.K, D=system.D, weighting="column-norm")
    assert rel(M, system.M) < EXACT


def test_column_norm_weighting_cuts_the_noise_bias_on_the_papers_system():
    # Paper's system, 5 % noise, 1,000 lines over a band with all three resonances: the
    # plain estimator is biased by the noise at the resonance peaks (errors of tens of
    # per cent), the column-normalised fit much less. Medians over 10 seeds.
    system = fabunmi_1988()
    w = np.linspace(0.1, 8.0, 1000)
    H = system.frf(w)
    errors = {"none": [], "column-norm": []}
    for seed in range(10):
        data = ResponseData.from_frf(add_noise(H, 0.05, seed), w)
        for weighting in errors:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", NonUniqueWarning)
                D = identify_damping(data, system.M, system.K, "hysteretic", weighting=weighting,
                                     refine=False)
            errors[weighting].append(rel(D, system.D))
    assert np.median(errors["none"]) > 0.1
    assert np.median(errors["column-norm"]) < np.median(errors["none"]) / 3


def test_return_basis_gives_the_uniqueness_check_of_the_data():
    """The basis returned is that of the unweighted X, as spectral_basis computes it."""
    from specbasis import spectral_basis

    system = random_system(4, rng=7, damping="viscous")
    data = frf_data(system)
    C, basis = identify_damping(data, system.M, system.K, return_basis=True, noise=1e-9)
    np.testing.assert_array_equal(C, identify_damping(data, system.M, system.K, noise=1e-9))
    own = spectral_basis(data.X, noise=1e-9, load_case=data.load_case)
    np.testing.assert_allclose(basis.residuals, own.residuals, rtol=1e-12)
    assert basis.rank == own.rank == 4
    Kc, b2 = identify_complex_stiffness(data, system.M, return_basis=True, noise=1e-9)
    M, b3 = identify_mass(data, system.K, C=system.C, return_basis=True, noise=1e-9)
    assert rel(M, system.M) < 1e-8 and b2.rank == b3.rank == 4


def test_warnings_of_the_identification_point_at_the_callers_line():
    # Every layer between the caller and the warning (identify_*, the unit-scale wrapper,
    # the pipeline) is counted: a warning attributed to the library hides where it came from.
    import warnings

    import specbasis
    from specbasis.examples import random_system

    s = random_system(3, rng=0, damping="viscous")
    w = np.linspace(0.3, 6.0, 120)
    data = specbasis.ResponseData.from_frf(specbasis.add_noise(s.frf(w), 0.05, rng=1), w)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        specbasis.identify_damping(data, s.M, -s.K, refine=False)  # an indefinite K
        specbasis.identify_damping(data, s.M, s.K, full_output=True)
    assert caught and {c.filename for c in caught} == {__file__}, [
        (c.category.__name__, c.filename) for c in caught]
