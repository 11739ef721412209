"""Tests of specbasis.uniqueness: does an identified matrix depend on the excitation?

The claims (issue item 4), each on fixed seeds with thresholds set from measured numbers
(quoted next to each assertion; 10 seeds, numbers for 20 seeds in
benchmarks/results/uniqueness.md):

(a) spectral-basis damping given M and K is stable across driving points and noise;
(b) the Appendix's simultaneous M, C, K fit, on the same noisy FRFs, is not;
(c) a model order R above the dynamical rank (the paper's 3-mass model over 0.1–3.0 rad/s,
    two resonances) scatters, while R = 3 over 0.1–8.0 rad/s (all three in band,
    N1 <= R < N2) does not.

The spectral estimates use ``weighting="column-norm"``. The paper's estimator
(``"none"``) weights each (line, load case) by |x|², so a few resonance lines dominate
its fit; where that leaves the last basis function at the noise level it issues a
NonUniqueWarning, and those are exactly the runs where it is far off (checked below).
"""

from __future__ import annotations

import numpy as np
import pytest

import specbasis as sb
from specbasis.errors import ShapeError, SpecbasisError
from specbasis.examples import chain, fabunmi_1988
from specbasis.uniqueness import UniquenessResult, uniqueness_study

SEEDS = range(10)
PARTIAL = [(0,), (1,), (0, 2), (1, 3)]
FABUNMI_SETS = [(0,), (1,), (2,), (0, 1, 2)]


def chain4() -> sb.System:
    """4-DOF grounded chain, non-proportional viscous damping (modal ζ 2.5–11 %),
    natural frequencies 1.14, 3.31, 4.35, 6.07 rad/s."""
    return chain([1.0, 0.8, 1.2, 0.6], [10.0, 8.0, 12.0, 6.0], viscous=[0.6, 0.2, 0.5, 0.3])


@pytest.fixture(scope="module")
def chain_studies():
    system = chain4()
    omega = np.linspace(0.5, 8.0, 200)
    common = dict(excitations=PARTIAL, noise=0.02, seeds=SEEDS)
    return {
        "spectral": uniqueness_study(
            system, omega, "damping", "spectral", weighting="column-norm", **common
        ),
        "paper": uniqueness_study(system, omega, "damping", "spectral", weighting="none", **common),
        "mck": uniqueness_study(system, omega, "damping", "mck", **common),
    }


# ----------------------------------------------------------------- (a) and (b)


def test_a_spectral_damping_is_stable_across_excitations(chain_studies):
    r = chain_studies["spectral"]
    assert r.n_runs == len(PARTIAL) * len(SEEDS)
    assert r.spread < 0.15  # measured 0.047
    assert r.rms_spread < 0.07  # measured 0.022
    assert r.excitation_spread < 0.05  # measured 0.011: the choice of driving points hardly matters
    assert r.max_error < 0.15  # measured 0.049
    assert r.bias < 0.02  # measured 0.0033


def test_b_simultaneous_fit_is_not_unique_on_the_same_data(chain_studies):
    spectral, mck = chain_studies["spectral"], chain_studies["mck"]
    # The same runs: same noisy FRFs, same driving points.
    assert mck.excitations == spectral.excitations and mck.seeds == spectral.seeds
    assert mck.non_unique.all()  # fewer driven coordinates than R = 4 in every run
    assert mck.spread > 0.8  # measured 1.58
    assert mck.excitation_spread > 0.6  # measured 1.24: the answer depends on the excitation
    assert mck.median_error > 0.6  # measured 0.94
    assert mck.errors.min() > 0.5  # measured 0.85: no run is close to the structure
    assert mck.spread > 10 * spectral.spread  # measured ratio 34
    assert mck.median_error > 20 * spectral.median_error  # measured ratio 64


def test_paper_estimator_flags_its_non_unique_runs(chain_studies):
    """weighting='none': large errors only in the runs it flags (driving point 1 alone)."""
    r = chain_studies["paper"]
    flagged = {r.excitations[i] for i in np.flatnonzero(r.non_unique)}
    assert flagged == {(1,)}
    assert r.errors[~r.non_unique].max() < 0.3  # measured 0.158
    assert r.errors[r.non_unique].min() > 0.35  # measured 0.70 (median 1.27)
    assert np.median(r.errors[~r.non_unique]) < 0.5 * chain_studies["mck"].errors.min()


# ----------------------------------------------------------------------- (c)


@pytest.fixture(scope="module")
def fabunmi_studies():
    system = fabunmi_1988()
    out = {}
    for band in ((0.1, 3.0), (0.1, 8.0)):
        omega = np.linspace(*band, 100)
        out[band] = uniqueness_study(
            system,
            omega,
            "complex_stiffness",
            "spectral",
            excitations=FABUNMI_SETS,
            noise=0.02,
            seeds=SEEDS,
            weighting="column-norm",
        )
    return out


def test_c_R_above_dynamical_rank_scatters(fabunmi_studies):
    r = fabunmi_studies[(0.1, 3.0)]
    assert r.R == 3 and r.model == "hysteretic"
    assert r.non_unique.all()  # dynamical rank 2 < R = 3 in every run (the paper's Fig. 3)
    assert r.spread > 0.4  # measured 0.89
    assert r.excitation_spread > 0.4  # measured 0.87
    assert r.max_error > 0.5  # measured 0.92 (driving mass 1 alone)


def test_c_R_within_N1_N2_is_stable(fabunmi_studies):
    stable, scattered = fabunmi_studies[(0.1, 8.0)], fabunmi_studies[(0.1, 3.0)]
    assert stable.spread < 0.08  # measured 0.023
    assert stable.excitation_spread < 0.02  # measured 0.003
    assert stable.max_error < 0.08  # measured 0.024
    assert scattered.spread > 10 * stable.spread  # measured ratio 38
    for ex in [(1,), (2,), (0, 1, 2)]:
        runs = np.array([e == ex for e in stable.excitations])
        assert not stable.non_unique[runs].any()


def test_c_paper_example_as_printed_is_non_unique():
    """The paper's own setting: 5 % noise, 0.1–3.0 rad/s, its estimator, R = 3."""
    r = uniqueness_study(
        fabunmi_1988(),
        sb.examples.fabunmi_1988_omega(),
        "complex_stiffness",
        "spectral",
        excitations=FABUNMI_SETS,
        noise=sb.examples.FABUNMI_NOISE,
        seeds=range(5),
        weighting="none",
    )
    assert r.non_unique.all()
    assert r.median_error > 0.5  # measured 0.95
    assert r.errors.min() > 0.4  # measured 0.83


# --------------------------------------------------------------------- the API


def test_result_layout_and_summary():
    system = chain4()
    omega = np.linspace(0.5, 8.0, 60)
    r = uniqueness_study(system, omega, excitations=[(0,), (2, 3)], seeds=[4, 7], noise=0.01)
    assert isinstance(r, UniquenessResult)
    assert r.estimates.shape == (4, 4, 4) and r.estimates.dtype == float
    assert r.excitations == ((0,), (2, 3), (0,), (2, 3))
    assert r.seeds == (4, 4, 7, 7)
    assert r.excitation_sets == ((0,), (2, 3))
    assert r.excitation_means.shape == (2, 4, 4)
    np.testing.assert_allclose(r.mean, r.estimates.mean(axis=0))
    np.testing.assert_allclose(r.std, r.estimates.std(axis=0))
    np.testing.assert_array_equal(r.truth, system.C)
    dev = [np.linalg.norm(e - r.mean) / np.linalg.norm(r.mean) for e in r.estimates]
    assert r.spread == pytest.approx(max(dev))
    err = [np.linalg.norm(e - system.C) / np.linalg.norm(system.C) for e in r.estimates]
    np.testing.assert_allclose(r.errors, err)
    s = r.summary()
    assert s["n_runs"] == 4 and s["R"] == 4 and s["method"] == "spectral"
    assert set(s) >= {"spread", "rms_spread", "excitation_spread", "max_error", "bias"}
    assert "UniquenessResult('damping' by 'spectral'" in repr(r)
    # Reproducible: the same seeds give the same estimates.
    again = uniqueness_study(system, omega, excitations=[(0,), (2, 3)], seeds=[4, 7], noise=0.01)
    np.testing.assert_array_equal(again.estimates, r.estimates)


@pytest.mark.parametrize(
    "quantity, method",
    [
        ("damping", "spectral"),
        ("mass", "spectral"),
        ("damping", "impedance"),
        ("mass", "impedance"),
        ("damping", "mck"),
    ],
)
def test_noise_free_is_exact_and_unique(quantity, method):
    system = chain4()
    omega = np.linspace(0.5, 8.0, 80)
    exc = [(0, 1, 2, 3)] if method != "spectral" else [(0,), (1, 3), (0, 1, 2, 3)]
    r = uniqueness_study(system, omega, quantity, method, excitations=exc, noise=0.0, seeds=[0])
    assert r.max_error < 1e-8
    assert r.spread < 1e-8
    assert not r.non_unique.any()


def test_complex_stiffness_truth_and_default_excitations():
    system = fabunmi_1988()
    r = uniqueness_study(
        system, np.linspace(0.1, 8.0, 50), "complex_stiffness", noise=0.0, seeds=[0]
    )
    assert r.excitation_sets == ((0,), (1,), (2,), (0, 1, 2))
    assert r.estimates.dtype == complex
    np.testing.assert_allclose(r.truth, system.K + 1j * system.D)
    assert r.max_error < 1e-8
    imp = uniqueness_study(
        system, np.linspace(0.1, 8.0, 50), "complex_stiffness", "impedance", noise=0.0, seeds=[0]
    )
    assert imp.excitation_sets == ((0, 1, 2),)
    assert imp.max_error < 1e-8


def test_permuted_coordinates_and_reference():
    system = fabunmi_1988()
    omega = np.linspace(0.1, 8.0, 50)
    r = uniqueness_study(
        system,
        omega,
        "complex_stiffness",
        coordinates=[2, 0, 1],
        excitations=[(2,), (0, 1)],
        noise=0.0,
        seeds=[0],
    )
    p = [2, 0, 1]
    np.testing.assert_allclose(r.truth, (system.K + 1j * system.D)[np.ix_(p, p)])
    assert r.coordinates == (2, 0, 1) and r.max_error < 1e-8
    # A strict subset needs the model it supports.
    with pytest.raises(SpecbasisError, match="reference: the coordinates"):
        uniqueness_study(system, omega, R=2)
    ref = sb.System(system.M[:2, :2], system.K[:2, :2], D=system.D[:2, :2])
    sub = uniqueness_study(system, omega, R=2, reference=ref, excitations=[(0,)], seeds=[0])
    assert sub.coordinates == (0, 1) and sub.estimates.shape == (1, 2, 2)
    np.testing.assert_array_equal(sub.truth, ref.D)


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        ({"quantity": "stiffness"}, SpecbasisError, "quantity"),
        ({"method": "modal"}, SpecbasisError, "method"),
        ({"weighting": "heavy"}, SpecbasisError, "weighting"),
        ({"noise": -0.1}, SpecbasisError, "noise"),
        ({"noise": True}, SpecbasisError, "noise"),
        ({"seeds": []}, SpecbasisError, "seeds: is empty"),
        ({"seeds": [1.5]}, SpecbasisError, "seeds"),
        ({"excitations": []}, SpecbasisError, "excitations: is empty"),
        ({"excitations": [(0, 0)]}, SpecbasisError, "excitations: entry 0"),
        ({"excitations": [(7,)]}, SpecbasisError, "excitations: entry 0"),
        ({"excitations": "01"}, SpecbasisError, "excitations"),
        ({"method": "impedance", "excitations": [(0, 1)]}, SpecbasisError, "every coordinate"),
        ({"quantity": "complex_stiffness"}, SpecbasisError, "hysteretic model"),
        ({"R": 0}, SpecbasisError, "R: expected"),
        ({"R": 3, "coordinates": [0, 1]}, ShapeError, "R: is 3"),
        ({"coordinates": [0, 0]}, SpecbasisError, "coordinates"),
        ({"coordinates": [0, 9]}, SpecbasisError, "coordinates"),
        ({"model": "coulomb"}, SpecbasisError, "model"),
    ],
)
def test_bad_arguments(kwargs, error, match):
    with pytest.raises(error, match=match):
        uniqueness_study(chain4(), np.linspace(0.5, 8.0, 20), **kwargs)


def test_bad_system_and_mixed_damping():
    with pytest.raises(SpecbasisError, match="system: expected a specbasis.System"):
        uniqueness_study(np.eye(2), np.linspace(0.5, 8.0, 20))
    s = chain4()
    both = sb.System(s.M, s.K, C=s.C, D=0.02 * s.K)
    with pytest.raises(SpecbasisError, match="model: the system has both"):
        uniqueness_study(both, np.linspace(0.5, 8.0, 20))
    r = uniqueness_study(
        both, np.linspace(0.5, 8.0, 20), model="viscous", seeds=[0], excitations=[(0, 1, 2, 3)]
    )
    np.testing.assert_array_equal(r.truth, s.C)
