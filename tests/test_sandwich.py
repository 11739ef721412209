"""The sandwich covariance and the undetermined directions (specbasis.sandwich, .undetermined).

Coverage by Monte Carlo is in tests/test_coverage.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from specbasis import ResponseData, add_noise
from specbasis.examples import random_system
from specbasis.outputerror import Lines, OutputErrorModel, Unknown
from specbasis.refine import NoiseModel, fit_output_error, inverse_normal
from specbasis.sandwich import (
    block_length,
    line_scores,
    noise_covariance,
    sandwich_covariance,
)
from specbasis.undetermined import undetermined_directions, unseen_entries


@pytest.fixture(scope="module")
def fitted():
    """A refined fit of a random 3-DOF system's C from 2 % noisy FRFs (no model error)."""
    system = random_system(3, rng=4, band=(1.0, 4.0), damping_ratio=0.03)
    w = np.linspace(0.6, 5.0, 150)
    X = add_noise(system.frf(w), 0.02, rng=1)
    lines = Lines.from_data(ResponseData.from_frf(X, w))
    wl = lines.omega
    model = OutputErrorModel(lines, system.K - (wl**2)[:, None, None] * system.M + 0j,
                             [Unknown("C", 1j * wl)])
    fit = fit_output_error(model, model.parameters([system.C]), NoiseModel())
    present = np.broadcast_to(lines.present[:, None, :], fit.Xh.shape)
    W = np.where(present, 1.0 / fit.sigma2, 0.0)
    return model, fit, W, system


def test_line_scores_sum_to_the_gradient(fitted):
    model, fit, W, _ = fitted
    E = model.lines.X - fit.Xh
    g = line_scores(model, fit.H, fit.Xh, W, E)
    assert g.shape == (model.lines.L, model.n_params)
    # Σ_l g_l is 2 Re Jᴴ W e, formed by the library's own (summed) product.
    np.testing.assert_allclose(g.sum(axis=0), model.rhs(fit.H, fit.Xh, W, E), rtol=1e-10,
                               atol=1e-10 * np.abs(g).sum())


def test_noise_covariance_with_the_noise_models_weights_is_the_fisher(fitted):
    model, fit, W, _ = fitted
    # W = 1/σ² and Σ = a² σ²: N⁻¹ (a² N) N⁻¹ = a² N⁻¹, to rounding.
    cov = noise_covariance(model, fit.H, fit.Xh, W, fit.normal, fit.scale * fit.sigma2)
    np.testing.assert_allclose(cov, fit.covariance(), rtol=1e-8,
                               atol=1e-10 * np.abs(fit.covariance()).max())


def test_sandwich_agrees_with_fisher_without_model_error(fitted):
    model, fit, W, _ = fitted
    s = sandwich_covariance(model, fit.H, fit.Xh, W, fit.normal)
    # White noise: the scores are uncorrelated along the lines, no blocks.
    assert s.method == "sandwich" and s.block == 1
    ratio = np.sqrt(np.diag(s.covariance) / np.diag(fit.covariance()))
    # Each variance is estimated from 150 lines' scores: a relative error of about
    # √(2/150) ≈ 12 % in variance, 6 % in std; 30 % is five of those.
    assert np.all(np.abs(ratio - 1) < 0.3), ratio


def test_block_length_grows_with_the_scores_correlation():
    rng = np.random.default_rng(0)
    L = 2000
    white = rng.standard_normal((L, 3))
    assert block_length(white, np.eye(3))[0] == 1
    # AR(1) scores, ρ = 0.8: Andrews' rule gives ⌈1.1447 (α L)^(1/3)⌉ + 1 with
    # α = 4ρ²/((1-ρ)²(1+ρ)²) = 19.75: b = 40 (the estimated ρ moves it a few lines).
    ar = np.zeros((L, 3))
    for t in range(1, L):
        ar[t] = 0.8 * ar[t - 1] + white[t]
    b, rho = block_length(ar, np.eye(3))
    assert abs(rho - 0.8) < 0.05 and 35 <= b <= 46


def test_a_coupling_with_a_wide_variance_is_named_with_its_labels(fitted):
    model, fit, _, system = fitted
    cov = fit.covariance().copy()
    # The coupling C[0, 2] (parameter 2 of the upper triangle 00 01 02 11 12 22) given a
    # standard deviation of the whole matrix's norm.
    p = 2
    cov[p, p] = np.linalg.norm(system.C) ** 2 / 2  # the pair's Frobenius weight is √2
    found = undetermined_directions(model, fit.theta, cov, labels=["a:+Y", "b:+Y", "c:+Y"])
    assert len(found) == 1
    u = found[0]
    assert u.entries[0][0] == (0, 2) and abs(u.entries[0][1]) > 0.99
    assert math.isclose(u.relative_std, np.linalg.norm(system.C) / np.linalg.norm(
        model.matrices(fit.theta)[0]), rel_tol=1e-3)
    assert "coupling C[a:+Y, c:+Y] between a:+Y and c:+Y is not determined" in u.message


def test_well_determined_fit_reports_nothing_and_a_null_direction_is_reported(fitted):
    model, fit, _, _ = fitted
    assert undetermined_directions(model, fit.theta, fit.covariance(), normal=fit.normal) == ()
    # A combination the normal matrix does not see at all: C[0,0] - C[1,1] removed.
    v = np.zeros(model.n_params)
    v[0], v[3] = 1.0, -1.0
    v /= np.linalg.norm(v)
    Pv = np.eye(v.size) - np.outer(v, v)
    N = Pv @ fit.normal @ Pv
    found = undetermined_directions(model, fit.theta, inverse_normal(N), normal=N)
    assert len(found) >= 1 and math.isinf(found[0].std)
    assert {ij for ij, _ in found[0].entries} >= {(0, 0), (1, 1)}
    assert "is not determined by these data at all" in found[0].message
    # Those entries have no finite standard deviation; the others keep theirs.
    std = np.ones((model.lines.R, model.lines.R))
    marked = unseen_entries(std, found, 1)
    assert np.isinf(marked[0, 0]) and np.isinf(marked[1, 1])
    assert np.isfinite(marked).sum() >= marked.size - 2 * len(found) * 4
    assert unseen_entries(std, found, 2) is std  # K + iD: not split by part
