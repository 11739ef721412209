"""Tests of the estimators of specbasis.identify (``weighting=``) and of repeated measurements.

Truths are the matrices of systems built here. Noise-free data must give every estimator
exactly (relative error below 1e-9, as tests/test_identify.py: observed errors are 1e-14 to
1e-11). On noisy data each estimator must beat the paper's estimator ("none") by margins
taken from measurements (see the comments at each test and benchmarks/bench_noise.py), and the
instrumental-variable estimators must converge as lines are added. The streamed
implementation is also checked against literal numpy transcriptions of the IV formulas.
"""

from __future__ import annotations

import warnings
from functools import partial

import numpy as np
import pytest

from helpers import OMEGA, frf_data, rel
from specbasis import (
    EmptyDataError,
    NonUniqueWarning,
    ResponseData,
    ShapeError,
    SpecbasisError,
    add_noise,
)
from specbasis import identify_complex_stiffness as _identify_complex_stiffness
from specbasis import identify_damping as _identify_damping
from specbasis import identify_mass as _identify_mass
from specbasis.examples import chain, fabunmi_1988, fabunmi_1988_omega, random_system
from specbasis.identify import DEFAULT_WEIGHTING, REPEAT_WEIGHTINGS, WEIGHTINGS

# This module tests the linear estimators (weighting=), which refine=False returns as
# they are; the refinement has its own tests (test_refine.py).
identify_damping = partial(_identify_damping, refine=False)
identify_complex_stiffness = partial(_identify_complex_stiffness, refine=False)
identify_mass = partial(_identify_mass, refine=False)

EXACT = 1e-9

ESTIMATORS = ("none", "column-norm", "iv", "lag-iv", "auto")




def scaled(data, factor):
    """The same test driven with ``factor`` times the forces (noise-free: X scales too)."""
    return ResponseData(data.X * factor, data.forces * factor, data.omega, data.load_case)


def noise_free_input(data, weighting):
    """Noise-free repeats for "iv" (forces differ, so the instrument is not the regressor)."""
    if weighting in REPEAT_WEIGHTINGS:
        return [data, scaled(data, 1.7), scaled(data, 0.8 - 0.6j)]
    return data


def quiet(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NonUniqueWarning)
        return fn(*args, **kwargs)


def test_weightings_listed_and_default_documented():
    assert WEIGHTINGS == ("auto", "none", "column-norm", "iv", "lag-iv")
    assert DEFAULT_WEIGHTING == "auto"
    assert set(REPEAT_WEIGHTINGS) <= set(WEIGHTINGS)


# --------------------------------------------------------------------------- exact recovery


@pytest.mark.parametrize("weighting", ESTIMATORS)
@pytest.mark.parametrize("n", [2, 5, 12])
def test_every_estimator_is_exact_on_noise_free_viscous_data(n, weighting):
    system = random_system(n, rng=2000 + n, damping="viscous")
    data = noise_free_input(frf_data(system), weighting)
    C = identify_damping(data, system.M, system.K, "viscous", weighting=weighting, noise=0)
    assert rel(C, system.C) < EXACT
    M = identify_mass(data, system.K, C=system.C, weighting=weighting, noise=0)
    assert rel(M, system.M) < EXACT


@pytest.mark.parametrize("weighting", ESTIMATORS)
@pytest.mark.parametrize("n", [2, 5, 12])
def test_every_estimator_is_exact_on_noise_free_hysteretic_data(n, weighting):
    system = random_system(n, rng=2100 + n, damping="hysteretic")
    data = noise_free_input(frf_data(system), weighting)
    D = identify_damping(data, system.M, system.K, "hysteretic", weighting=weighting, noise=0)
    assert rel(D, system.D) < EXACT
    Kc = identify_complex_stiffness(data, system.M, weighting=weighting, noise=0)
    assert rel(Kc, system.K + 1j * system.D) < EXACT
    assert rel(Kc.imag, system.D) < EXACT
    M = identify_mass(data, system.K, D=system.D, weighting=weighting, noise=0)
    assert rel(M, system.M) < EXACT


@pytest.mark.parametrize("weighting", ESTIMATORS)
def test_every_estimator_is_exact_on_the_papers_system(weighting):
    paper = fabunmi_1988()
    omega = np.linspace(0.1, 8.0, 300)
    data = noise_free_input(ResponseData.from_frf(paper.frf(omega), omega), weighting)
    D = identify_damping(data, paper.M, paper.K, "hysteretic", weighting=weighting, noise=0)
    assert rel(D, paper.D) < EXACT
    assert rel(identify_mass(data, paper.K, D=paper.D, weighting=weighting), paper.M) < EXACT


@pytest.mark.parametrize("weighting", ESTIMATORS)
def test_exact_with_one_load_case_and_noise_estimated(weighting):
    # One shaker (one load case); the noise level is estimated from the noise-free data.
    system = random_system(4, rng=2200, damping="viscous")
    data = noise_free_input(frf_data(system, inputs=[0]), weighting)
    C = identify_damping(data, system.M, system.K, weighting=weighting)
    assert rel(C, system.C) < EXACT


@pytest.mark.parametrize("weighting", ESTIMATORS)
def test_exact_with_columns_in_scrambled_order(weighting):
    # "lag-iv" must sort the lines itself. (noise=0: the noise estimate, not the estimators,
    # needs the lines in frequency order.)
    system = random_system(4, rng=2200, damping="viscous")
    data = frf_data(system, inputs=[0])
    perm = np.random.default_rng(2201).permutation(data.N)
    data = ResponseData(data.X[:, perm], data.forces[:, perm], data.omega[perm],
                        data.load_case[perm])
    data = noise_free_input(data, weighting)
    C = identify_damping(data, system.M, system.K, weighting=weighting, noise=0)
    assert rel(C, system.C) < EXACT


@pytest.mark.parametrize("weighting", ESTIMATORS)
def test_exact_with_two_load_cases_interleaved(weighting):
    system = random_system(5, rng=2300, damping="hysteretic")
    data = frf_data(system, inputs=[3, 1])
    perm = np.arange(data.N).reshape(2, OMEGA.size).T.ravel()  # 0, 400, 1, 401, ...
    data = ResponseData(data.X[:, perm], data.forces[:, perm], data.omega[perm],
                        data.load_case[perm])
    data = noise_free_input(data, weighting)
    D = identify_damping(data, system.M, system.K, "hysteretic", weighting=weighting, noise=0)
    assert rel(D, system.D) < EXACT


# --------------------------------------------------------------------------- the formulas


@pytest.fixture(scope="module")
def noisy_pair():
    """Two independent 2 % noisy repeats of a 3-DOF hysteretic model, 150 lines."""
    system = random_system(3, rng=2400, damping="hysteretic")
    omega = np.linspace(0.2, 7.0, 150)
    H = system.frf(omega)
    reps = [ResponseData.from_frf(add_noise(H, 0.02, 2401 + k), omega) for k in range(2)]
    return system, reps


def bracket21(system, X, F, w):
    """Eq. (21)'s bracket F + M X Ω² - K X, so that i D X = B."""
    return F + system.M @ X * w**2 - system.K @ X


def inverse_norms(X):
    return 1.0 / np.linalg.norm(X, axis=0)


def test_iv_is_the_literal_two_repeat_formula(noisy_pair):
    system, (d1, d2) = noisy_pair
    X1, X2, F, w = d1.X, d2.X, d1.forces, d1.omega
    s1, s2 = inverse_norms(X1) ** 2, inverse_norms(X2) ** 2
    num = (bracket21(system, X2, F, w) * s1) @ X1.conj().T + (
        bracket21(system, X1, F, w) * s2) @ X2.conj().T
    den = (X2 * s1) @ X1.conj().T + (X1 * s2) @ X2.conj().T
    raw = -1j * num @ np.linalg.inv(den)
    expected = ((raw + raw.T) / 2).real
    got = quiet(identify_damping, [d1, d2], system.M, system.K, "hysteretic", weighting="iv")
    assert rel(got, expected) < 1e-10
    # The repeats enter symmetrically.
    swapped = quiet(identify_damping, [d2, d1], system.M, system.K, "hysteretic", weighting="iv")
    assert rel(swapped, got) < 1e-12


def test_iv_with_three_repeats_uses_leave_one_out_means(noisy_pair):
    system, (d1, d2) = noisy_pair
    d3 = ResponseData.from_frf(add_noise(system.frf(d1.omega[:150]), 0.02, 2409), d1.omega[:150])
    reps = [d1, d2, d3]
    F, w = d1.forces, d1.omega
    num = den = 0
    for k, dk in enumerate(reps):
        others = sum(d.X for j, d in enumerate(reps) if j != k) / 2
        s = inverse_norms(dk.X) ** 2
        num = num + (bracket21(system, others, F, w) * s) @ dk.X.conj().T
        den = den + (others * s) @ dk.X.conj().T
    Kc_raw = (num @ np.linalg.inv(den)) + system.K  # K + iD = [F + M X Ω²] G⁺ (X G⁺)⁻¹
    got = quiet(identify_complex_stiffness, reps, system.M, weighting="iv")
    assert rel(got, (Kc_raw + Kc_raw.T) / 2) < 1e-10


def test_lag_iv_is_the_literal_neighbour_formula(noisy_pair):
    system, (d1, _) = noisy_pair
    X, F, w = d1.X, d1.forces, d1.omega
    n = d1.N // 3
    G = np.empty_like(X)
    for c in range(3):  # load cases are contiguous blocks of n lines
        blk = slice(c * n, (c + 1) * n)
        Xc = X[:, blk]
        Gc = np.empty_like(Xc)
        Gc[:, 1:-1] = (Xc[:, :-2] + Xc[:, 2:]) / 2
        Gc[:, 0], Gc[:, -1] = Xc[:, 1], Xc[:, -2]
        G[:, blk] = Gc
    s = inverse_norms(G) ** 2
    B = F + system.M @ X * w**2
    raw = ((B * s) @ G.conj().T) @ np.linalg.inv((X * s) @ G.conj().T)
    got = quiet(identify_complex_stiffness, d1, system.M, weighting="lag-iv")
    assert rel(got, (raw + raw.T) / 2) < 1e-10


def test_averaging_is_the_estimator_on_the_mean_of_the_repeats(noisy_pair):
    system, (d1, d2) = noisy_pair
    d2 = scaled(d2, 1.3)  # different forces are allowed: the mean answers the mean force
    mean = ResponseData((d1.X + d2.X) / 2, (d1.forces + d2.forces) / 2, d1.omega, d1.load_case)
    for weighting in ("none", "column-norm", "lag-iv"):
        got = quiet(identify_mass, [d1, d2], system.K, D=system.D, weighting=weighting,
                    noise=0.02)
        # The uniqueness check of the mean uses noise / sqrt(2); it does not change the estimate.
        ref = quiet(identify_mass, mean, system.K, D=system.D, weighting=weighting, noise=0.02)
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=0)


def test_a_single_repeat_in_a_sequence_is_the_measurement_itself(noisy_pair):
    system, (d1, _) = noisy_pair
    for weighting in ("none", "column-norm", "lag-iv"):
        np.testing.assert_array_equal(
            quiet(identify_complex_stiffness, [d1], system.M, weighting=weighting),
            quiet(identify_complex_stiffness, d1, system.M, weighting=weighting),
        )


def test_auto_is_column_norm_for_one_measurement_and_iv_for_repeats(noisy_pair):
    system, reps = noisy_pair
    M, K = system.M, system.K
    np.testing.assert_array_equal(
        quiet(identify_damping, reps[0], M, K, "hysteretic"),
        quiet(identify_damping, reps[0], M, K, "hysteretic", weighting="column-norm"),
    )
    np.testing.assert_array_equal(
        quiet(identify_damping, reps, M, K, "hysteretic"),
        quiet(identify_damping, reps, M, K, "hysteretic", weighting="iv"),
    )


def test_lag_iv_does_not_depend_on_the_column_order(noisy_pair):
    system, (d1, _) = noisy_pair
    perm = np.random.default_rng(2402).permutation(d1.N)
    shuffled = ResponseData(d1.X[:, perm], d1.forces[:, perm], d1.omega[perm],
                            d1.load_case[perm])
    a = quiet(identify_mass, d1, system.K, D=system.D, weighting="lag-iv")
    b = quiet(identify_mass, shuffled, system.K, D=system.D, weighting="lag-iv")
    assert rel(b, a) < 1e-12


@pytest.mark.parametrize("weighting", ESTIMATORS)
def test_estimates_are_real_symmetric_and_complex_symmetric(noisy_pair, weighting):
    system, reps = noisy_pair
    data = reps if weighting in REPEAT_WEIGHTINGS or weighting == "auto" else reps[0]
    D = quiet(identify_damping, data, system.M, system.K, "hysteretic", weighting=weighting)
    assert D.dtype == np.float64
    np.testing.assert_array_equal(D, D.T)
    Kc = quiet(identify_complex_stiffness, data, system.M, weighting=weighting)
    assert np.iscomplexobj(Kc)
    np.testing.assert_array_equal(Kc, Kc.T)


@pytest.mark.parametrize("weighting", ESTIMATORS)
def test_uniqueness_is_judged_on_the_data_whatever_the_estimator(weighting):
    # The paper's band holds 2 of 3 resonances: every estimator warns the same way.
    paper = fabunmi_1988()
    omega = fabunmi_1988_omega()
    H = paper.frf(omega)
    reps = [ResponseData.from_frf(add_noise(H, 0.05, 2500 + k), omega) for k in range(2)]
    data = reps if weighting in REPEAT_WEIGHTINGS else reps[0]
    # Judged jointly the rank is 3, the quasi-static term of the third mode weak.
    with pytest.warns(NonUniqueWarning, match=r"rank of X is R = 3, but the weakest"):
        identify_complex_stiffness(data, paper.M, weighting=weighting)


# --------------------------------------------------------------------------- noisy data


def paper_errors(weightings, n_lines=1000, level=0.05, seeds=range(10), quantity="D"):
    """Median relative errors over seeds on the paper's system, all resonances in band."""
    paper = fabunmi_1988()
    omega = np.linspace(0.1, 8.0, n_lines)
    H = paper.frf(omega)
    errors = {w: [] for w in weightings}
    for seed in seeds:
        rng = np.random.default_rng([3000, seed])
        reps = [ResponseData.from_frf(add_noise(H, level, rng), omega) for _ in range(2)]
        for w in weightings:
            data = reps if w in REPEAT_WEIGHTINGS else reps[0]
            if quantity == "D":
                est = quiet(identify_damping, data, paper.M, paper.K, "hysteretic", weighting=w,
                            noise=level)
                errors[w].append(rel(est, paper.D))
            else:
                est = quiet(identify_mass, data, paper.K, D=paper.D, weighting=w, noise=level)
                errors[w].append(rel(est, paper.M))
    return {w: float(np.median(e)) for w, e in errors.items()}


@pytest.fixture(scope="module")
def paper_damping_errors():
    return paper_errors(("none", "column-norm", "lag-iv", "iv"))


def test_papers_estimator_is_biased_at_5_percent_noise(paper_damping_errors):
    # Measured over these 10 seeds: 37 % (50 seeds in the noise study: 37 %, p90 45 %).
    assert paper_damping_errors["none"] > 0.25


@pytest.mark.parametrize("weighting", ["column-norm", "lag-iv", "iv"])
def test_every_estimator_meets_the_3_percent_goal_at_5_percent_noise(
    paper_damping_errors, weighting
):
    # Paper's system, 5 % noise, 1,000 lines, all resonances in band, median over 10 seeds.
    # Measured on these seeds: column-norm 2.26 %, lag-iv 2.22 %, iv 1.72 %, none 37 %
    # (50 seeds in the noise study: 2.5, 2.45, 1.7 and 37 %). Asserted: below the 3 % goal
    # and 8x below "none" (measured ratios 16-21).
    assert paper_damping_errors[weighting] < 0.03
    assert paper_damping_errors[weighting] < paper_damping_errors["none"] / 8


def test_averaging_two_repeats_reduces_the_papers_bias_by_about_half():
    # Averaging halves the noise covariance, which cuts the bias of "none" (not to half: the
    # noise in X X^H dilutes it too). Measured on these 20 seeds 37.7 % -> 23.5 % (ratio
    # 0.62; 50 seeds in the noise study: 37.3 % -> 23.9 %, 0.64). Asserted: ratio below 0.75.
    paper = fabunmi_1988()
    omega = np.linspace(0.1, 8.0, 1000)
    H = paper.frf(omega)
    single, mean = [], []
    for seed in range(20):
        rng = np.random.default_rng([3100, seed])
        reps = [ResponseData.from_frf(add_noise(H, 0.05, rng), omega) for _ in range(2)]
        for out, data in ((single, reps[0]), (mean, reps)):
            D = quiet(identify_damping, data, paper.M, paper.K, "hysteretic", weighting="none",
                      noise=0.05)
            out.append(rel(D, paper.D))
    assert np.median(mean) < 0.75 * np.median(single)


def test_viscous_chain_every_estimator_beats_none():
    # 6-DOF viscous chain of the noise study, 5 % noise, 1,000 lines, all resonances in band.
    # Measured medians of C on these 10 seeds: none 105 %, column-norm 1.30 %, lag-iv 1.29 %,
    # iv 0.87 % (50 seeds in the noise study: 112, 1.19, 1.15, 0.76 %). Asserted: below 3 %
    # and 20x below "none" (measured ratios 80-120).
    k = np.array([40.0, 30.0, 35.0, 25.0, 30.0, 20.0])
    system = chain([1.0, 1.2, 0.8, 1.0, 1.5, 0.7], k, viscous=[1.2, 0.6, 0.3, 0.3, 0.2, 0.15])
    omega = np.linspace(0.5, 13.5, 1000)
    H = system.frf(omega)
    errors = {w: [] for w in ("none", "column-norm", "lag-iv", "iv")}
    for seed in range(10):
        rng = np.random.default_rng([3200, seed])
        reps = [ResponseData.from_frf(add_noise(H, 0.05, rng), omega) for _ in range(2)]
        for w in errors:
            data = reps if w in REPEAT_WEIGHTINGS else reps[0]
            C = quiet(identify_damping, data, system.M, system.K, weighting=w, noise=0.05)
            errors[w].append(rel(C, system.C))
    med = {w: np.median(e) for w, e in errors.items()}
    for w in ("column-norm", "lag-iv", "iv"):
        assert med[w] < 0.03
        assert med[w] < med["none"] / 20


def test_iv_error_falls_as_lines_grow_where_the_column_norm_bias_stays():
    # Mass of the paper's system at 5 % noise: the column-normalised fit keeps a bias of
    # about 5 % however many lines (noise study, 50 seeds: 7.5 % at 1,000 lines, 4.9 % at
    # 10,000), while the IV estimators converge (iv 4.7 % -> 1.2 %, lag-iv 6.0 % -> 1.5 %).
    # Measured at 10,000 lines on these 10 seeds: column-norm 5.1 %, lag-iv 2.1 %, iv 0.6 %.
    # Asserted: both IV medians below 0.75 of the column-norm one (measured 0.42 and 0.12).
    err = paper_errors(("column-norm", "lag-iv", "iv"), n_lines=10_000, quantity="M")
    assert err["iv"] < 0.75 * err["column-norm"]
    assert err["lag-iv"] < 0.75 * err["column-norm"]


def test_iv_damping_error_falls_with_more_lines():
    # Consistency: the IV scatter falls like 1/sqrt(N) (0.32 for 10x the lines); measured D
    # medians on these seeds 1.72 % at 1,000 lines and 0.67 % at 10,000 (ratio 0.39; noise
    # study: 1.68 % and 0.45 %, 0.27). Asserted: ratio below 0.6.
    coarse = paper_errors(("iv",), n_lines=1000)["iv"]
    fine = paper_errors(("iv",), n_lines=10_000)["iv"]
    assert fine < 0.6 * coarse


# --------------------------------------------------------------------------- bad input

FUNCTIONS = {
    "damping": lambda s, d, **kw: identify_damping(d, s.M, s.K, "hysteretic", **kw),
    "complex-stiffness": lambda s, d, **kw: identify_complex_stiffness(d, s.M, **kw),
    "mass": lambda s, d, **kw: identify_mass(d, s.K, D=s.D, **kw),
}


@pytest.fixture(scope="module")
def good():
    system = random_system(3, rng=4000, damping="hysteretic")
    return system, frf_data(system, np.linspace(0.2, 7.0, 60))


@pytest.mark.parametrize("identify", FUNCTIONS.values(), ids=FUNCTIONS.keys())
@pytest.mark.parametrize("bad", ["optimal", "IV", None, 3])
def test_unknown_weighting_names_the_choices(good, identify, bad):
    with pytest.raises(SpecbasisError, match="weighting") as info:
        identify(*good, weighting=bad)
    for name in WEIGHTINGS:
        assert repr(name) in str(info.value)


@pytest.mark.parametrize("identify", FUNCTIONS.values(), ids=FUNCTIONS.keys())
@pytest.mark.parametrize("as_list", [False, True], ids=["ResponseData", "list-of-one"])
def test_iv_without_repeats_raises_naming_data(good, identify, as_list):
    system, data = good
    with pytest.raises(SpecbasisError, match=r"data: weighting='iv' needs at least 2"):
        identify(system, [data] if as_list else data, weighting="iv")


@pytest.mark.parametrize("identify", FUNCTIONS.values(), ids=FUNCTIONS.keys())
def test_empty_sequence_of_repeats_raises(good, identify):
    with pytest.raises(EmptyDataError, match="data: the sequence of repeats is empty"):
        identify(good[0], [])


@pytest.mark.parametrize("identify", FUNCTIONS.values(), ids=FUNCTIONS.keys())
def test_repeat_that_is_not_response_data_raises_naming_its_index(good, identify):
    system, data = good
    with pytest.raises(SpecbasisError, match=r"data\[1\]: expected a ResponseData"):
        identify(system, [data, data.X], weighting="iv")


@pytest.mark.parametrize("identify", FUNCTIONS.values(), ids=FUNCTIONS.keys())
def test_repeats_of_different_shapes_raise(good, identify):
    system, data = good
    short = ResponseData(data.X[:, :-3], data.forces[:, :-3], data.omega[:-3],
                         data.load_case[:-3])
    with pytest.raises(ShapeError, match=r"data\[1\]: X has shape \(3, 177\)"):
        identify(system, [data, short], weighting="iv")


@pytest.mark.parametrize("identify", FUNCTIONS.values(), ids=FUNCTIONS.keys())
@pytest.mark.parametrize("weighting", ["iv", "none"])
def test_repeats_at_other_frequencies_raise_naming_omega(good, identify, weighting):
    system, data = good
    other = ResponseData(data.X, data.forces, data.omega * 1.01, data.load_case)
    with pytest.raises(SpecbasisError, match=r"data\[2\]\.omega: differs from data\[0\]"):
        identify(system, [data, data, other], weighting=weighting)


@pytest.mark.parametrize("identify", FUNCTIONS.values(), ids=FUNCTIONS.keys())
def test_repeats_with_other_load_cases_raise_naming_load_case(good, identify):
    system, data = good
    lc = data.load_case.copy()
    lc[:2] = lc[-1]
    other = ResponseData(data.X, data.forces, data.omega, lc)
    with pytest.raises(SpecbasisError, match=r"data\[1\]\.load_case: differs"):
        identify(system, [data, other], weighting="iv")


@pytest.mark.parametrize("identify", FUNCTIONS.values(), ids=FUNCTIONS.keys())
def test_lag_iv_with_a_load_case_of_one_line_raises(good, identify):
    system, data = good
    lc = data.load_case.copy()
    lc[0] = 7  # column 0 alone in load case 7
    lonely = ResponseData(data.X, data.forces, data.omega, lc)
    with pytest.raises(SpecbasisError, match=r"data: load case 7 has a single frequency line"):
        identify(system, lonely, weighting="lag-iv")


@pytest.mark.parametrize("identify", FUNCTIONS.values(), ids=FUNCTIONS.keys())
def test_data_that_is_not_response_data_or_a_sequence_raises(good, identify):
    with pytest.raises(SpecbasisError, match="data: expected a ResponseData .* or a sequence"):
        identify(good[0], {"X": good[1].X})


@pytest.mark.parametrize("noise", [-0.05, np.nan])
def test_bad_noise_raises_naming_noise_with_repeats(good, noise):
    system, data = good
    with pytest.raises(SpecbasisError, match="noise"):
        identify_complex_stiffness([data, data], system.M, weighting="iv", noise=noise)
