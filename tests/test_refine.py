"""The maximum-likelihood refinement: exact on noise-free data, efficient under noise.

Efficiency is measured against the Cramér–Rao bound computed at the truth with the
true noise variance (``add_noise``'s uniform errors have variance ``level² · 2/3``
per complex value): ``bound / observed mean-square error``. With 40 seeds the
observed mean-square error of 6 parameters has a relative standard error of about
1/sqrt(40 · 6 / 2) ≈ 9 %, so an efficient estimator lies within 0.75–1.3 of the
bound almost surely; the linear estimators lie 10–200 times below.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import specbasis.refine as rf
from helpers import rel
from specbasis import ResponseData, add_noise
from specbasis.errors import MemoryBudgetError
from specbasis.examples import chain, fabunmi_1988, random_system
from specbasis.outputerror import Lines, OutputErrorModel, Unknown
from specbasis.refine import NoiseModel, fit_output_error, inverse_normal


def _problem(system, w, quantity, X=None):
    data = ResponseData.from_frf(system.frf(w) if X is None else X, w)
    lines = Lines.from_data(data)
    wl = lines.omega
    M, K, C, D = system.M, system.K, system.C, system.D
    one = np.ones(wl.size) + 0j
    if quantity == "viscous":
        Z0, unknowns, truth = K - 0j - (wl**2)[:, None, None] * M, [Unknown("C", 1j * wl)], [C]
        if D is not None:
            Z0 = Z0 + 1j * D
    elif quantity == "hysteretic":
        Z0, unknowns, truth = K - 0j - (wl**2)[:, None, None] * M, [Unknown("D", 1j * one)], [D]
    elif quantity == "stiffness":
        Z0 = -(wl**2)[:, None, None] * M + 0j
        unknowns, truth = [Unknown("K", one), Unknown("D", 1j * one)], [K, D]
    else:  # mass
        Z0 = np.broadcast_to(K + 1j * D, (wl.size,) + K.shape).copy()
        unknowns, truth = [Unknown("M", -(wl**2) + 0j)], [M]
    model = OutputErrorModel(lines, Z0, unknowns)
    return model, model.parameters(truth)


@pytest.mark.parametrize("quantity", ["viscous", "hysteretic", "stiffness", "mass"])
def test_noise_free_data_are_fitted_exactly_from_a_rough_start(quantity):
    system = random_system(4, rng=5, damping="viscous" if quantity == "viscous" else "hysteretic")
    wn = system.natural_frequencies()
    w = np.linspace(0.5 * wn[0], 1.3 * wn[-1], 300)
    model, truth = _problem(system, w, quantity)
    start = truth * (1 + 0.15 * np.random.default_rng(0).standard_normal(truth.size))
    fit = fit_output_error(model, start, NoiseModel())
    assert fit.converged
    # Rounding in the solves, ~1e-14, amplified by cond of the normal matrix (~1e4 here).
    assert np.linalg.norm(fit.theta - truth) <= 1e-8 * np.linalg.norm(truth)


def test_the_multiplicative_noise_level_is_estimated_from_the_residual():
    system = fabunmi_1988()
    w = np.linspace(0.1, 8.0, 600)
    X = add_noise(system.frf(w), 0.05, rng=2)
    model, truth = _problem(system, w, "hysteretic", X)
    fit = fit_output_error(model, truth, NoiseModel())
    # 3 x 3 x 600 values: the variance estimate's relative error is ~1/sqrt(5400) ≈ 1.4 %.
    assert np.sqrt(fit.scale) == pytest.approx(0.05 * np.sqrt(2 / 3), rel=0.05)


def _crb_mse(model, truth, sigma_rel):
    H, Xh = model.predict(truth)
    W = 1.0 / (sigma_rel**2 * np.abs(Xh) ** 2)
    return float(np.trace(model.element_matrices(0).reshape(truth.size, -1).T
                          @ inverse_normal(model.normal(H, Xh, W))
                          @ model.element_matrices(0).reshape(truth.size, -1)))


@pytest.fixture(scope="module")
def paper_monte_carlo():
    system = fabunmi_1988()
    w = np.linspace(0.1, 8.0, 300)
    model, truth = _problem(system, w, "hysteretic")
    bound = _crb_mse(model, truth, 0.05 * np.sqrt(2 / 3))
    refined, linear = [], []
    for seed in range(40):
        X = add_noise(system.frf(w), 0.05, rng=100 + seed)
        m, _ = _problem(system, w, "hysteretic", X)
        data = ResponseData.from_frf(X, w)
        from specbasis import identify_damping

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            lin = identify_damping(data, system.M, system.K, "hysteretic",
                                   weighting="column-norm", refine=False)
        fit = fit_output_error(m, m.parameters([lin]), NoiseModel())
        refined.append(np.sum((m.matrices(fit.theta)[0] - system.D) ** 2))
        linear.append(np.sum((lin - system.D) ** 2))
    return bound, np.mean(refined), np.mean(linear)


def test_refined_damping_attains_the_cramer_rao_bound(paper_monte_carlo):
    bound, refined, linear = paper_monte_carlo
    assert 0.7 <= bound / refined <= 1.4, bound / refined
    assert bound / linear < 0.1  # the linear estimator is far from efficient


def test_a_sampled_normal_matrix_converges_to_the_same_optimum(monkeypatch):
    system = random_system(6, rng=2, damping="viscous")
    wn = system.natural_frequencies()
    w = np.linspace(0.5 * wn[0], 1.2 * wn[-1], 400)
    X = add_noise(system.frf(w), 0.02, rng=4)
    model, truth = _problem(system, w, "viscous", X)
    exact = fit_output_error(model, truth, NoiseModel())
    # A budget of ~40 lines: the sampled matrix preconditions conjugate gradients.
    monkeypatch.setattr(rf, "HESSIAN_BUDGET", 40 * model.normal_cost())
    sample, _ = rf.hessian_sample(model, np.ones(w.size), rf.HESSIAN_BUDGET)
    assert sample is not None and 30 <= sample.size <= 50
    sampled = fit_output_error(model, truth, NoiseModel())
    assert sampled.converged
    assert np.linalg.norm(sampled.theta - exact.theta) <= 1e-5 * np.linalg.norm(exact.theta)


def test_hessian_sample_keeps_the_most_informative_lines_and_weights_the_rest():
    system = random_system(3, rng=2, damping="viscous")
    model, _ = _problem(system, np.linspace(0.2, 5.0, 500), "viscous")
    info = np.ones(500)
    info[[100, 250]] = 1e6  # two dominant lines
    lines, weights = rf.hessian_sample(model, info, 50 * model.normal_cost())
    assert {100, 250} <= set(lines.tolist())
    assert weights[list(lines).index(100)] == 1.0
    # Horvitz–Thompson: the weighted sample sums the information of all lines.
    assert np.sum(info[lines] * weights) == pytest.approx(info.sum(), rel=0.02)


def test_the_psd_constraint_keeps_the_damping_positive_semi_definite():
    # A chain with one dashpot: C has rank 1, so noise makes the free estimate indefinite.
    system = chain([1.0, 1.0, 1.0], [50.0, 40.0, 30.0], viscous=[0.0, 0.0, 0.4])
    w = np.linspace(1.0, 14.0, 200)
    X = add_noise(system.frf(w), 0.02, rng=1)
    model, truth = _problem(system, w, "viscous", X)
    free = fit_output_error(model, truth, NoiseModel())
    constrained = fit_output_error(model, truth, NoiseModel(), psd=True)
    assert np.linalg.eigvalsh(model.matrices(free.theta)[0]).min() < 0
    assert np.linalg.eigvalsh(model.matrices(constrained.theta)[0]).min() >= -1e-12
    assert constrained.chi2 >= free.chi2 * (1 - 1e-9)  # a constraint cannot fit better


def test_element_matrices_are_fitted_as_coefficients():
    system = chain([1.0, 1.2, 0.8], [50.0, 40.0, 30.0], viscous=[0.3, 0.2, 0.5])
    w = np.linspace(1.0, 14.0, 300)
    data = ResponseData.from_frf(system.frf(w), w)
    lines = Lines.from_data(data)
    B = np.zeros((3, 3, 3))  # the three dashpots of the chain: ground-1, 1-2, 2-3
    B[0, 0, 0] = 1.0
    for k, (i, j) in enumerate(((0, 1), (1, 2)), start=1):
        B[k, i, i] = B[k, j, j] = 1.0
        B[k, i, j] = B[k, j, i] = -1.0
    Z0 = system.K - 0j - (lines.omega**2)[:, None, None] * system.M
    model = OutputErrorModel(lines, Z0, [Unknown("C", 1j * lines.omega, B)])
    fit = fit_output_error(model, np.ones(3), NoiseModel())
    np.testing.assert_allclose(fit.theta, [0.3, 0.2, 0.5], rtol=1e-9)
    assert rel(model.matrices(fit.theta)[0], system.C) < 1e-9


def test_a_known_variance_gives_a_chi_square_of_one():
    system = fabunmi_1988()
    w = np.linspace(0.1, 8.0, 400)
    H = system.frf(w)
    gen = np.random.default_rng(3)
    sigma = 0.01 * np.abs(H)  # complex Gaussian noise of known variance per value
    X = H + sigma * (gen.standard_normal(H.shape) + 1j * gen.standard_normal(H.shape)) / np.sqrt(2)
    model, truth = _problem(system, w, "hysteretic", X)
    variance = model.lines.from_columns(ResponseData.from_frf(sigma**2, w).X.real)
    fit = fit_output_error(model, truth, NoiseModel("variance", variance=variance))
    # 3,600 values: chi2 / dof has a standard deviation of ~ sqrt(1/3600) ≈ 1.7 %.
    assert fit.chi2 == pytest.approx(1.0, abs=0.08)
    assert fit.scale == 1.0


def test_a_start_that_makes_the_impedance_singular_is_refused():
    system = chain([1.0], [100.0])  # undamped: singular exactly at 10 rad/s
    w = np.array([5.0, 10.0, 15.0])
    data = ResponseData.from_frf(np.full((3, 1, 1), 1e-3 + 0j), w)
    lines = Lines.from_data(data)
    model = OutputErrorModel(lines, system.K - 0j - (w**2)[:, None, None] * system.M,
                             [Unknown("C", 1j * w)])
    with pytest.raises(rf.SpecbasisError, match="singular"):
        fit_output_error(model, np.zeros(1), NoiseModel())


def test_the_sampled_path_runs_conjugate_gradients(monkeypatch):
    system = random_system(5, rng=2, damping="viscous")
    wn = system.natural_frequencies()
    w = np.linspace(0.5 * wn[0], 1.2 * wn[-1], 300)
    model, truth = _problem(system, w, "viscous", add_noise(system.frf(w), 0.02, rng=4))
    calls = []
    monkeypatch.setattr(rf, "HESSIAN_BUDGET", 30 * model.normal_cost())
    original = rf.conjugate_gradients
    monkeypatch.setattr(rf, "conjugate_gradients",
                        lambda *a, **k: calls.append(1) or original(*a, **k))
    fit = fit_output_error(model, truth, NoiseModel())
    assert calls and fit.converged


def _budget_between(monkeypatch, model):
    """SPECBASIS_MAX_BYTES that holds the fit's arrays but not its P × P matrices."""
    budget = rf.fit_bytes(model) + rf.dense_bytes(model) // 2
    monkeypatch.setenv("SPECBASIS_MAX_BYTES", str(budget))


def test_a_normal_matrix_beyond_the_budget_takes_the_matrix_free_path(monkeypatch):
    # Noise-free data from a rough start: the matrix-free path (conjugate gradients on
    # Jacobian products) must reach the true C, as the dense path does to ~1e-10.
    system = random_system(6, rng=2, damping="viscous")
    wn = system.natural_frequencies()
    w = np.linspace(0.5 * wn[0], 1.2 * wn[-1], 300)
    model, truth = _problem(system, w, "viscous")
    _budget_between(monkeypatch, model)
    start = truth * (1 + 0.3 * np.random.default_rng(1).standard_normal(truth.size))
    fit = fit_output_error(model, start, NoiseModel(), max_iter=200)
    assert fit.hessian == "matrix-free" and fit.normal is None
    # Its stopping rule is a relative step of 1e-5 (an optimisation error far below any
    # statistical one), so the parameters are right to about that.
    assert rel(model.matrices(fit.theta)[0], system.C) < 1e-4
    with pytest.raises(MemoryBudgetError, match="covariance of 21 parameters"):
        fit.covariance()


def test_identify_says_it_ran_matrix_free_and_still_finds_the_damping(monkeypatch):
    import specbasis as sb

    system = random_system(5, rng=4, damping="viscous")
    wn = system.natural_frequencies()
    w = np.linspace(0.5 * wn[0], 1.2 * wn[-1], 200)
    data = ResponseData.from_frf(system.frf(w), w)
    model, _ = _problem(system, w, "viscous")
    _budget_between(monkeypatch, model)
    with pytest.warns(RuntimeWarning, match="matrix-free"):
        result = sb.identify_damping(data, system.M, system.K, full_output=True)
    assert "matrix-free" in result.estimator
    assert rel(result.matrix, system.C) < 1e-4  # noise-free: the stopping rule's 1e-5
    assert np.isnan(result.std).all()  # no covariance within the budget, and it says so
    assert any("std: not formed" in m for m in result.warnings)


def test_a_fit_whose_arrays_exceed_the_budget_names_what_it_needs(monkeypatch):
    system = random_system(4, rng=2, damping="viscous")
    w = np.linspace(0.3, 5.0, 100)
    model, truth = _problem(system, w, "viscous")
    monkeypatch.setenv("SPECBASIS_MAX_BYTES", str(rf.fit_bytes(model) // 2))
    with pytest.raises(MemoryBudgetError, match="fit's arrays over 100 lines"):
        fit_output_error(model, truth, NoiseModel())


def test_the_fit_reports_its_steps_to_a_callback_in_increasing_counts():
    system = random_system(4, rng=2, damping="viscous")
    wn = system.natural_frequencies()
    w = np.linspace(0.5 * wn[0], 1.2 * wn[-1], 200)
    model, truth = _problem(system, w, "viscous", add_noise(system.frf(w), 0.02, rng=3))
    seen = []
    fit = fit_output_error(model, truth * 1.2, NoiseModel(), max_iter=30,
                           progress=lambda *a: seen.append(a))
    steps = [(d, t) for name, d, t in seen if name == "fit"]
    assert steps[0] == (0, 30) and all(t == 30 for _, t in steps)
    done = [d for d, _ in steps]
    assert done == sorted(done) and done[-1] == fit.iterations


def _modal_chain(R, lines, level, seed, model="viscous"):
    """A chain with modal damping (ζ 0.2-10 %) and its data at the two end masses."""
    import scipy.linalg as sla

    from specbasis import System

    rng = np.random.default_rng(seed)
    s = chain(rng.uniform(0.5, 1.5, R), rng.uniform(0.5, 1.5, R) * 1e4)
    lam, phi = sla.eigh(s.K, s.M)
    zeta = np.geomspace(2e-3, 0.1, R)
    rng.shuffle(zeta)
    Mphi = s.M @ phi
    coef = 2 * zeta * (np.sqrt(lam) if model == "viscous" else lam)
    A = (Mphi * coef) @ Mphi.T
    system = System(s.M, s.K, **({"C": (A + A.T) / 2} if model == "viscous"
                                 else {"D": (A + A.T) / 2}))
    w = np.linspace(0.7 * np.sqrt(lam[0]), 1.1 * np.sqrt(lam[-1]), lines)
    H = system.frf(w)[:, :, [0, R - 1]]
    if level:
        H = add_noise(H, level, rng=seed + 1)
    return system, coef, Lines.from_data(ResponseData.from_frf(H, w, inputs=[0, R - 1]))


@pytest.mark.parametrize("model", ["viscous", "hysteretic"])
def test_the_modal_damping_read_from_noise_free_data_is_exact(model):
    from specbasis.starts import modal_damping_estimate

    system, coef, lines = _modal_chain(8, 600, 0.0, 3, model)
    est = modal_damping_estimate(system.M, system.K, lines, model)
    # Every value satisfies the modal equation exactly: only rounding (cond of the
    # modal transform ~1e2, values ~1e-16 relative) is left.
    assert np.max(np.abs(est / coef - 1)) < 1e-9


def test_the_modal_damping_read_from_noisy_data_is_within_the_noise():
    from specbasis.starts import modal_damping_estimate

    system, coef, lines = _modal_chain(12, 1500, 0.02, 5)
    est = modal_damping_estimate(system.M, system.K, lines, "viscous")
    # 2 % noise on each value; each mode's estimate pools the ~10-100 values of its
    # resonance, so its error is a fraction of the noise (measured: 0.5 % at most over
    # seeds 0-9; a mode fitted from the wrong values would be off by tens of %).
    assert np.max(np.abs(est / coef - 1)) < 0.02


def test_the_modal_start_of_identify_is_read_from_the_data_and_needs_no_modal_fit(
        monkeypatch):
    import specbasis as sb
    import specbasis.identification as ident

    system, _, lines = _modal_chain(10, 800, 0.02, 7)
    w = lines.omega
    data = ResponseData.from_frf(add_noise(system.frf(w)[:, :, [0, 9]], 0.02, rng=8), w,
                                 inputs=[0, 9])

    def no_fit(*args, **kwargs):
        raise AssertionError("the modal fit ran")

    monkeypatch.setattr(ident, "modal_fit", no_fit)
    r = sb.identify_damping(data, system.M, system.K, weighting="none", full_output=True)
    assert r.start_frf_errors["modal"] <= 3 * r.noise_level
    # The refined damping within a few of its standard errors of the truth (and far
    # closer than the linear estimate, which starts 40 % off here).
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a weak term: the linear estimate is warned of it
        linear = sb.identify_damping(data, system.M, system.K, weighting="none",
                                     refine=False)
    assert rel(r.matrix, system.C) < 0.2 * rel(linear, system.C), (rel(r.matrix, system.C),
                                                                    rel(linear, system.C))


def test_an_element_model_is_costed_by_its_columns():
    from specbasis.starts import modal_elements

    system = random_system(40, rng=1, damping="viscous")
    w = np.linspace(0.2, 7.0, 4000)
    X = np.ones((40, w.size), dtype=complex)
    data = ResponseData(X, X.copy(), w)
    lines = Lines.from_data(data)
    Z0 = lambda om: system.K[None] - (om**2)[:, None, None] * system.M[None]  # noqa: E731
    full = OutputErrorModel(lines, Z0, [Unknown("C", 1j * w)])
    E, _ = modal_elements(system.M, system.K)
    small = OutputErrorModel(lines, Z0, [Unknown("C", 1j * w, E)])
    # The kernel's n R³ (R + 1) a line against the columns' n R P (R + P) for P = R.
    assert full.normal_cost() == 40**3 * 41
    assert small.normal_cost() == 40 * 40 * 80
    # So the 40 modal coefficients get the exact normal matrix over all 4,000 lines while
    # the 820 parameters of the full matrix are sampled.
    info = np.ones(w.size)
    assert rf.hessian_sample(small, info)[0] is None
    assert rf.hessian_sample(full, info)[0] is not None


def test_a_sampled_fit_stops_well_inside_the_statistical_error(monkeypatch):
    system = random_system(8, rng=3, damping="viscous")
    wn = system.natural_frequencies()
    w = np.linspace(0.5 * wn[0], 1.2 * wn[-1], 600)
    X = add_noise(system.frf(w), 0.02, rng=6)
    model, truth = _problem(system, w, "viscous", X)
    start = truth * (1 + 0.05 * np.random.default_rng(1).standard_normal(truth.size))
    exact = fit_output_error(model, start, NoiseModel(), rtol=1e-12)
    monkeypatch.setattr(rf, "HESSIAN_BUDGET", 60 * model.normal_cost())
    sampled = fit_output_error(model, start, NoiseModel())
    assert sampled.hessian == "exact" and sampled.converged
    # The distance to the exact optimum in the estimate's own metric (Mahalanobis²,
    # expectation P for the estimate's distance to the truth): the stopping rule
    # bounds it by about STAT_DROP · P; 3x that for the rest it foretells.
    d = sampled.theta - exact.theta
    dist = float(d @ exact.normal @ d) / exact.scale
    assert dist < 3 * rf.STAT_DROP * truth.size, dist
    truth_dist = float((exact.theta - truth) @ exact.normal @ (exact.theta - truth)) / exact.scale
    assert dist < 0.05 * truth_dist


def test_inverse_normal_inverts_by_cholesky_and_pseudo_inverts_a_singular_matrix():
    rng = np.random.default_rng(0)
    s = np.geomspace(1, 1e3, 60)
    A = rng.standard_normal((60, 120))
    N = (A @ A.T) * np.outer(s, s)  # badly scaled, well conditioned once Jacobi-scaled
    # Against LAPACK's general inverse; rounding ~1e-16 times cond (~1e6 unscaled).
    np.testing.assert_allclose(inverse_normal(N), np.linalg.inv(N), rtol=1e-8,
                               atol=1e-10 * np.abs(np.linalg.inv(N)).max())
    B = rng.standard_normal((60, 40))
    S = B @ B.T  # rank 40: Cholesky fails, the eigendecomposition's pseudo-inverse
    P = inverse_normal(S)
    np.testing.assert_allclose(S @ P @ S, S, atol=1e-9 * np.abs(S).max())
    np.testing.assert_allclose(P @ S @ P, P, atol=1e-9 * np.abs(P).max())


@pytest.mark.parametrize("model", ["viscous", "hysteretic"])
def test_the_modal_start_of_windowed_data_is_the_structures_damping(model):
    # FRFs under exp(-σt) are the system's at s = σ + iω: each mode read from them
    # carries the window's decay (viscous c_r + 2σ; hysteretic about d_r + 2σω_r). The
    # window-corrected problem's modal start takes it out.
    from specbasis.problems import damping_problem
    from specbasis.windowcorrection import shifted_problem

    system, coef, _ = _modal_chain(6, 800, 0.0, 3, model)
    wn = np.sqrt(np.linalg.eigvalsh(np.linalg.solve(system.M, system.K)))
    sigma = 0.5 * wn[0] * 2e-3        # a decay comparable to the lightest mode's own
    w = np.linspace(0.7 * wn[0], 1.1 * wn[-1], 800)
    s = (sigma + 1j * w)[:, None, None]
    D = 0 if system.D is None else 1j * system.D
    C = 0 if system.C is None else system.C
    H = np.linalg.inv(system.M * s**2 + C * s + system.K + D)[:, :, [0, 5]]
    lines = Lines.from_data(ResponseData.from_frf(H, w, inputs=[0, 5]))
    problem = damping_problem(system.M, system.K, model)
    ((_, plain),) = problem.modal(lines, None)
    ((_, start),) = shifted_problem(problem, sigma).modal(lines, None)
    shift = 2 * sigma * (1.0 if model == "viscous" else wn)
    if model == "viscous":
        # Exactly c_r + 2σ up to what K + σC + σ²M leaves in the real part: the
        # structure's damping to a small fraction of the shift once corrected.
        np.testing.assert_allclose(plain - coef, shift, rtol=0.05)
        assert np.max(np.abs(start - coef) / shift) < 0.05
    else:
        # 2σωM varies across each resonance: the correction is a start's, measured 14x
        # closer to the structure's damping than the modes read as they are.
        assert np.linalg.norm(start - coef) < 0.2 * np.linalg.norm(plain - coef)
