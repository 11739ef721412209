"""Tests of specbasis.uncertainty: bootstrap confidence intervals of identified matrices.

Coverage study. The interval is for the estimator's sampling spread; it covers the truth at
its nominal rate only if the estimator's bias is small against that spread. The paper's
estimator (weighting="none") is biased by noise in X (errors in variables); "column-norm"
much less. The study: the paper's 3-mass chain over 0.1–8 rad/s (all three resonances in
band), square 3×3 FRFs (3 load cases) at 100 lines, 1 % noise, 200 independent data sets
(seeds 0..199), 200 resamples each, complex stiffness K + iD: 6 distinct entries, real and
imaginary parts, 12 parameters.

Bounds. Under the hypothesis that the true coverage is 0.95, the pooled coverage over the 12
parameters is a mean of 12 binomial(200, 0.95) proportions; however correlated the entries,
its standard deviation is at most that of one, sqrt(0.95·0.05/200) = 0.0154. Bootstrap
intervals from 100 lines also undercover by about a point (the spread is estimated from the
sample itself). The pooled bound [0.90, 0.99] is then 0.95 − 1 point − 2.6 sd and 0.95 + 2.6
sd (2.6 sd: two-sided 99 %). Per parameter, with a Bonferroni share of the 1 % over 12
(0.04 % each, 3.5 sd = 0.054), the bound is >= 0.95 − 0.01 − 0.054 ≈ 0.885, taken as 0.88.
Observed: pooled 0.938, per parameter 0.90–0.96.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import specbasis.resampling as rs
import specbasis.uncertainty as unc
from specbasis import (
    NonUniqueWarning,
    ResponseData,
    add_noise,
    identify_complex_stiffness,
    identify_damping,
    identify_mass,
)
from specbasis.errors import ShapeError, SpecbasisError
from specbasis.examples import fabunmi_1988, random_system
from specbasis.identify import WEIGHTINGS
from specbasis.uncertainty import BootstrapResult, bootstrap, bootstrap_identify

IU = np.triu_indices(3)


@pytest.fixture(scope="module")
def four_dof():
    """A 4-DOF model with viscous and hysteretic damping and noisy square FRFs."""
    s = random_system(4, rng=3, damping="both")
    w = np.linspace(0.3, 6.0, 150)
    H = s.frf(w)
    reps = [ResponseData.from_frf(add_noise(H, 0.01, k), w) for k in range(3)]
    return s, reps


def cases(s):
    """(function, matrices, options) of every equation the fast path reproduces."""
    return [
        (identify_damping, (s.M, s.K), {"model": "viscous"}),
        (identify_damping, (s.M, s.K), {"model": "hysteretic"}),
        (identify_complex_stiffness, (s.M,), {}),
        (identify_mass, (s.K,), {"C": s.C}),
        (identify_mass, (s.K,), {"D": s.D}),
        (identify_mass, (s.K,), {}),
    ]


# ------------------------------------------------------ the fast path is the identification


@pytest.mark.parametrize("gemm", [True, False], ids=["one-gemm", "per-resample"])
@pytest.mark.parametrize("weighting", ["none", "column-norm"])
def test_unit_weights_reproduce_the_library_estimate(four_dof, weighting, gemm, monkeypatch):
    if not gemm:
        monkeypatch.setattr(rs, "GEMM_MAX_R", 0)
    s, reps = four_dof
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NonUniqueWarning)
        for data in (reps[0], reps):
            for fn, mats, kw in cases(s):
                est = fn(data, *mats, weighting=weighting, refine=False, **kw)
                reg = rs.Regression.build(
                    fn, rs.as_repeats(data), mats, kw, weighting == "column-norm"
                )
                N = reps[0].N
                one = reg.finish(reg.solve(np.ones((1, 1)), np.zeros(N, dtype=np.intp)))[0]
                assert np.linalg.norm(one - est) <= 1e-12 * np.linalg.norm(est)
                # Integer weights: the fit to the data with those columns copied.
                c = np.random.default_rng(0).integers(0, 3, size=N)
                idx = np.repeat(np.arange(N), c)
                copies = [ResponseData(d.X[:, idx], d.forces[:, idx], d.omega[idx],
                                       d.load_case[idx]) for d in rs.as_repeats(data)]
                copies = copies[0] if isinstance(data, ResponseData) else copies
                want = fn(copies, *mats, weighting=weighting, noise=0.0, refine=False, **kw)
                got = reg.finish(reg.solve(c[None, :], np.arange(N)))[0]
                assert np.linalg.norm(got - want) <= 1e-10 * np.linalg.norm(want)


@pytest.mark.parametrize(
    "method, block_length", [("lines", 1), ("columns", 1), ("lines", 4), ("columns", 3)]
)
def test_fast_replicates_equal_copy_and_identify(four_dof, method, block_length):
    s, reps = four_dof
    opts = dict(model="hysteretic", weighting="column-norm", n_resamples=30, rng=5,
                method=method, block_length=block_length)
    fast = bootstrap_identify("damping", reps[0], s.M, s.K, **opts)
    slow = bootstrap(identify_damping, reps[0], s.M, s.K, refine=False, **opts)
    assert fast.method == slow.method
    np.testing.assert_allclose(fast.samples, slow.samples, rtol=0, atol=1e-10)
    np.testing.assert_allclose(fast.estimate, identify_damping(
        reps[0], s.M, s.K, model="hysteretic", weighting="column-norm", refine=False))


def test_lines_keep_load_cases_together_and_columns_keep_each_case_size(four_dof):
    _, reps = four_dof
    d = reps[0]
    units, strata, label = rs.resampling_units(d, "lines")
    assert label == "lines (4 load cases together)" and units.max() + 1 == 150
    counts = rs.unit_counts(np.random.default_rng(0), 150, strata, 50, 1)
    assert np.all(counts.sum(axis=1) == 150)
    units, strata, label = rs.resampling_units(d, "columns")
    assert label.startswith("columns") and len(strata) == 4
    counts = rs.unit_counts(np.random.default_rng(0), units.max() + 1, strata, 50, 5)
    for members in strata:
        assert np.all(counts[:, members].sum(axis=1) == members.size)
    # Load cases on different lines cannot be resampled as lines: falls back to columns.
    shifted = ResponseData(d.X, d.forces, d.omega * (1 + 1e-3 * d.load_case), d.load_case)
    assert rs.resampling_units(shifted, "lines")[2].startswith("columns")


def test_block_bootstrap_draws_runs_of_consecutive_lines():
    counts = rs.unit_counts(np.random.default_rng(1), 40, [np.arange(40)], 200, 5)
    assert np.all(counts.sum(axis=1) == 40)
    # With runs of 5, neighbouring lines are drawn together: their counts are correlated.
    a, b = counts[:, 10], counts[:, 11]
    assert np.corrcoef(a, b)[0, 1] > 0.5


def test_self_check_falls_back_to_copies_when_the_formula_disagrees(four_dof, monkeypatch):
    s, reps = four_dof
    monkeypatch.setattr(unc, "SELF_CHECK_RTOL", -1.0)
    with pytest.warns(RuntimeWarning, match="no longer reproduces"):
        res = bootstrap_identify("complex_stiffness", reps[0], s.M, n_resamples=5, rng=0)
    monkeypatch.undo()
    ref = bootstrap_identify("complex_stiffness", reps[0], s.M, n_resamples=5, rng=0)
    np.testing.assert_allclose(res.samples, ref.samples, atol=1e-10)


# ----------------------------------------------------------------------- coverage study


@pytest.fixture(scope="module")
def coverage_study():
    s = fabunmi_1988()
    w = np.linspace(0.1, 8.0, 100)
    H = s.frf(w)
    truth = s.K + 1j * s.D
    out = {"truth": truth}
    for weighting in ("column-norm", "none"):
        est, std, cover = [], [], []
        for seed in range(200):
            data = ResponseData.from_frf(add_noise(H, 0.01, seed), w)
            r = bootstrap_identify("complex_stiffness", data, s.M, weighting=weighting,
                                   n_resamples=200, rng=10_000 + seed)
            est.append(r.estimate[IU])
            std.append(r.std[IU])
            cover.append(np.concatenate([
                ((r.lower.real <= truth.real) & (truth.real <= r.upper.real))[IU],
                ((r.lower.imag <= truth.imag) & (truth.imag <= r.upper.imag))[IU],
            ]))
            if weighting == "none":
                out.setdefault("results", []).append(r)
        out[weighting] = (np.array(est), np.array(std), np.array(cover))
    return out


def parts(z):
    return np.concatenate([z.real, z.imag], axis=-1)


def test_interval_covers_the_truth_at_its_nominal_rate(coverage_study):
    _, _, cover = coverage_study["column-norm"]
    per_parameter = cover.mean(axis=0)
    assert 0.90 <= cover.mean() <= 0.99, cover.mean()
    assert per_parameter.min() >= 0.88, per_parameter


def test_bootstrap_spread_matches_the_spread_over_data_sets(coverage_study):
    est, std, _ = coverage_study["column-norm"]
    spread = parts(est).std(axis=0, ddof=1)
    ratio = parts(std).mean(axis=0) / spread
    # 200 data sets fix the spread to about ±5 % (chi distribution, 1/sqrt(2·199)).
    assert np.all((ratio > 0.85) & (ratio < 1.15)), ratio


def test_column_norm_bias_is_small_against_the_spread(coverage_study):
    est, _, _ = coverage_study["column-norm"]
    bias = parts(est).mean(axis=0) - parts(coverage_study["truth"][IU])
    spread = parts(est).std(axis=0, ddof=1)
    assert np.all(np.abs(bias) < 0.35 * spread), bias / spread


def test_biased_paper_estimator_misses_the_truth_but_covers_its_expectation(coverage_study):
    # The documented limitation: at 1 % noise the paper's estimator is biased by up to three
    # standard deviations, so intervals around it miss the truth for some entries, yet they
    # cover its expectation (estimated by the mean over the 200 data sets) at about the
    # nominal rate.
    est, _, cover = coverage_study["none"]
    assert cover.mean(axis=0).min() < 0.3
    centre = est.mean(axis=0)
    hits = np.array([
        np.concatenate([
            ((r.lower.real[IU] <= centre.real) & (centre.real <= r.upper.real[IU])),
            ((r.lower.imag[IU] <= centre.imag) & (centre.imag <= r.upper.imag[IU])),
        ])
        for r in coverage_study["results"]
    ])
    assert hits.mean() >= 0.90, hits.mean(axis=0)


# ------------------------------------------------------------- other routes and options


def test_repeats_are_resampled_whole():
    s = fabunmi_1988()
    w = np.linspace(0.1, 8.0, 100)
    H = s.frf(w)
    reps = [ResponseData.from_frf(add_noise(H, 0.02, 50 + k), w) for k in range(10)]
    r = bootstrap_identify("complex_stiffness", reps, s.M, weighting="column-norm",
                           method="repeats", n_resamples=50, rng=1)
    assert r.method == "repeats (10)"
    np.testing.assert_allclose(r.estimate, identify_complex_stiffness(
        reps, s.M, weighting="column-norm", refine=False))
    assert r.samples.shape == (50, 3, 3)
    assert np.all(r.std.real > 0)
    # The spread of the mean of 10 repeats is about that of lines-resampling one mean.
    lines = bootstrap_identify("complex_stiffness", reps, s.M, weighting="column-norm",
                               n_resamples=100, rng=1)
    ratio = np.median(parts(r.std[IU]) / parts(lines.std[IU]))
    assert 0.5 < ratio < 2.0


def test_repeats_need_several_measurements(four_dof):
    s, reps = four_dof
    with pytest.raises(SpecbasisError, match="at least 2"):
        bootstrap_identify("complex_stiffness", reps[0], s.M, method="repeats", n_resamples=5)


@pytest.mark.skipif("iv" not in WEIGHTINGS, reason="identify has no 'iv' estimator")
def test_iv_estimator_is_bootstrapped_over_lines_not_repeats(four_dof):
    s, reps = four_dof
    r = bootstrap_identify("damping", reps, s.M, s.K, model="hysteretic", weighting="iv",
                           n_resamples=10, rng=0)
    np.testing.assert_allclose(r.estimate, identify_damping(
        reps, s.M, s.K, model="hysteretic", weighting="iv", refine=False))
    assert r.samples.shape == (10, 4, 4)
    with pytest.raises(SpecbasisError, match="own instrument"):
        bootstrap_identify("damping", reps, s.M, s.K, model="hysteretic", weighting="iv",
                           method="repeats", n_resamples=5)


@pytest.mark.skipif("lag-iv" not in WEIGHTINGS, reason="identify has no 'lag-iv' estimator")
def test_lag_iv_cannot_be_bootstrapped_over_lines(four_dof):
    s, reps = four_dof
    with pytest.raises(SpecbasisError, match="neighbour"):
        bootstrap_identify("complex_stiffness", reps[0], s.M, weighting="lag-iv",
                           n_resamples=5)
    r = bootstrap_identify("complex_stiffness", reps, s.M, weighting="lag-iv",
                           method="repeats", n_resamples=5, rng=0)
    assert r.samples.shape == (5, 4, 4)


def test_interval_kinds(four_dof):
    s, reps = four_dof
    kw = dict(model="viscous", n_resamples=100, rng=3)
    pct = bootstrap_identify("damping", reps[0], s.M, s.K, **kw)
    basic = bootstrap_identify("damping", reps[0], s.M, s.K, interval="basic", **kw)
    normal = bootstrap_identify("damping", reps[0], s.M, s.K, interval="normal", **kw)
    assert np.all(pct.lower <= pct.upper)
    q = np.quantile(pct.samples, [0.025, 0.975], axis=0)
    np.testing.assert_allclose([pct.lower, pct.upper], q)
    np.testing.assert_allclose(basic.lower, 2 * pct.estimate - pct.upper)
    np.testing.assert_allclose(normal.upper - normal.estimate, normal.estimate - normal.lower)
    np.testing.assert_allclose(normal.upper - normal.estimate, 1.959964 * normal.std, rtol=1e-6)
    np.testing.assert_allclose(pct.bias, pct.samples.mean(axis=0) - pct.estimate)
    assert pct.covers(pct.estimate).shape == (4, 4)
    with pytest.raises(ShapeError, match="truth"):
        pct.covers(np.zeros(3))
    assert isinstance(pct, BootstrapResult) and "n_resamples=100" in repr(pct)
    lean = bootstrap_identify("damping", reps[0], s.M, s.K, keep_samples=False, **kw)
    assert lean.samples is None
    np.testing.assert_allclose(lean.std, pct.std)


def test_same_seed_same_result_and_generator_accepted(four_dof):
    s, reps = four_dof
    a = bootstrap_identify("complex_stiffness", reps[0], s.M, n_resamples=20, rng=7)
    b = bootstrap_identify(identify_complex_stiffness, reps[0], s.M, n_resamples=20,
                           rng=np.random.default_rng(7))
    np.testing.assert_array_equal(a.samples, b.samples)


def test_nonunique_data_warn_once_from_the_plain_identification():
    # The paper's band holds 2 of the 3 resonances: rank 2 < R = 3.
    s = fabunmi_1988()
    w = np.linspace(0.1, 3.0, 100)
    data = ResponseData.from_frf(add_noise(s.frf(w), 0.05, 0), w)
    with pytest.warns(NonUniqueWarning) as record:
        bootstrap_identify("complex_stiffness", data, s.M, n_resamples=20, rng=0)
    assert len([w for w in record if issubclass(w.category, NonUniqueWarning)]) == 1


def test_resamples_with_too_few_lines_raise():
    s = fabunmi_1988()
    w = np.linspace(0.5, 2.0, 4)
    H = s.frf(w)[:, :, :1]
    data = ResponseData.from_frf(H, w, inputs=[0])
    with pytest.raises(SpecbasisError, match="do not determine"):
        bootstrap_identify("complex_stiffness", data, s.M, weighting="none", noise=0.0,
                           n_resamples=50, rng=0)


def test_generic_bootstrap_of_any_estimator(four_dof):
    _, reps = four_dof

    def mean_response(data, scale=1.0):
        return scale * np.abs(data.X).mean(axis=1)

    r = bootstrap(mean_response, reps[0], scale=2.0, n_resamples=40, rng=0)
    assert r.estimate.shape == (4,) and r.samples.shape == (40, 4)
    threaded = bootstrap(mean_response, reps[0], scale=2.0, n_resamples=40, rng=0, workers=2)
    np.testing.assert_array_equal(threaded.samples, r.samples)
    with pytest.raises(ShapeError, match="returned shape"):
        bootstrap(lambda d: np.unique(d.omega), reps[0], n_resamples=10, rng=0)
    with pytest.raises(SpecbasisError, match="estimator"):
        bootstrap("mean", reps[0])
    with pytest.raises(SpecbasisError, match="workers"):
        bootstrap(mean_response, reps[0], workers=0)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"ci": 1.0}, "ci"),
        ({"ci": 0}, "ci"),
        ({"n_resamples": 1}, "n_resamples"),
        ({"n_resamples": 10.0}, "n_resamples"),
        ({"method": "pairs"}, "method"),
        ({"block_length": 0}, "block_length"),
        ({"interval": "bca"}, "interval"),
        ({"rng": "seed"}, "rng"),
        ({"weighting": "magic"}, "weighting"),
    ],
)
def test_bad_options_raise_naming_them(four_dof, kwargs, match):
    s, reps = four_dof
    with pytest.raises(SpecbasisError, match=match):
        bootstrap_identify("complex_stiffness", reps[0], s.M, **kwargs)


def test_bad_quantity_and_data_raise(four_dof):
    s, reps = four_dof
    with pytest.raises(SpecbasisError, match="quantity"):
        bootstrap_identify("stiffness", reps[0], s.M)
    with pytest.raises(SpecbasisError, match="quantity"):
        bootstrap_identify(np.linalg.pinv, reps[0], s.M)
    with pytest.raises(SpecbasisError, match="data"):
        bootstrap_identify("complex_stiffness", reps[0].X, s.M)
