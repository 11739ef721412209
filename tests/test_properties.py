"""Property tests (hypothesis) of the spectral basis, the identification and condensation.

The systems are ``specbasis.examples.random_system(n, rng=seed, ...)``: natural frequencies
spread over 0.5-5 rad/s, mass condition number <= 10, modal damping ratio 2 %. The frequency
grids are drawn by hypothesis to cover every mode (lines from below 0.5 to above 5 rad/s),
and the data are computed from the model, so they satisfy Eqs. (5)-(6) to round-off.

Tolerances
----------
- Moore-Penrose conditions and orthonormality (1e-10, 1e-12): the QR factorisation is
  backward stable, so ``phi phi^H - I`` and ``A phi - X`` are a small multiple of
  ``sqrt(N) eps`` (N <= ~600 here: ~1e-14); the conditions involving ``X⁺`` lose
  ``cond(A)`` more, and cond(A) of the row-normalised data stays below ~1e3 for these
  systems and for Gaussian data with N >= R + 4.
- Exact recovery (1e-8, as the issue asks): the error sources are the FRF solve
  (cond(Z) eps, at most ~1e3 eps at the lines nearest a resonance with 2 % damping), the
  cancellation in the bracket of Eqs. (20)-(24) (a factor ~1/(2 zeta) = 25) and the
  semi-normal equations (cond(A)^2 eps, capped by the switch to the explicit Q at 1e4).
  Observed over 150 random systems and grids of this file's kind (both loadings, both
  weightings): at most 1.2e-13 for C, 3.7e-14 for D, 2.0e-14 for K + iD, 4.1e-13 for M and
  3.9e-11 for M_R of condensation; Moore–Penrose residuals at most 1.3e-14, orthonormality
  and ``A phi - X`` 1.3e-15. So 1e-8 (and 1e-10, 1e-12) leave margins of >= 100.
- Invariance (2e-8): each side of the comparison is an exact recovery within 1e-8 of the
  same matrix, so they agree within twice that; they differ only by round-off because the
  Gram–Schmidt order (permutation) or the scale of the numbers (units) changes.
- Condensation with R = L (1e-8): nothing is condensed out, so K_R = K exactly and M_R is
  the exact recovery of M from undamped receptances (Eq. 32 = Eq. 23 with C = 0).
"""

from __future__ import annotations

import warnings
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from helpers import rel
from specbasis import (
    NonUniqueWarning,
    OvertruncationWarning,
    ResponseData,
    condense,
    identify_complex_stiffness,
    identify_damping,
    identify_mass,
    spectral_basis,
)
from specbasis.examples import random_system

SETTINGS = settings(
    max_examples=40,
    database=None,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)

EXACT = 1e-8



# --------------------------------------------------------------------------- strategies

orders = st.integers(min_value=1, max_value=6)
seeds = st.integers(min_value=0, max_value=2**32 - 1)


@st.composite
def grids(draw):
    """An angular frequency grid covering the band 0.5-5 rad/s of random_system's modes."""
    lo = draw(st.floats(0.05, 0.45))
    hi = draw(st.floats(5.5, 12.0))
    n_freq = draw(st.integers(20, 90))
    spacing = draw(st.sampled_from(["linear", "log", "random"]))
    if spacing == "linear":
        return np.linspace(lo, hi, n_freq)
    if spacing == "log":
        return np.geomspace(lo, hi, n_freq)
    inner = draw(st.lists(st.floats(lo, hi), min_size=n_freq - 2, max_size=n_freq - 2,
                          unique=True))
    # Frequency lines are strictly increasing (from_frf refuses repeated lines).
    return np.unique(np.concatenate([[lo, hi], inner]))


def response_data(system, omega, loading: str, seed: int) -> ResponseData:
    """Noise-free data: one unit-force load case per coordinate, or a random force per line."""
    if loading == "frf":
        return ResponseData.from_frf(system.frf(omega), omega)
    rng = np.random.default_rng(seed)
    n = system.n
    F = rng.standard_normal((n, omega.size)) + 1j * rng.standard_normal((n, omega.size))
    X = np.einsum("fij,jf->if", system.frf(omega), F)
    return ResponseData(X, F, omega)


loadings = st.sampled_from(["frf", "random-forces"])
weightings = st.sampled_from(["none", "column-norm"])


# --------------------------------------------------------------------------- (a) the basis


def _check_basis(X):
    b = spectral_basis(X, noise=0)
    assert b.moore_penrose_errors().max() < 1e-10
    phi, A = b.phi, b.A
    R = X.shape[0]
    assert np.abs(phi @ phi.conj().T - np.eye(R)).max() < 1e-12
    assert rel(A @ phi, X) < 1e-12
    # A is lower triangular with a real non-negative diagonal (Eq. 18: A = X phi^H).
    assert np.abs(np.triu(A, 1)).max() <= 1e-14 * np.abs(A).max()
    assert np.all(np.diag(A).real >= 0) and np.all(np.diag(A).imag == 0)
    assert rel(X @ phi.conj().T, A) < 1e-12
    assert b.rank == R and b.redundant == ()


@SETTINGS
@given(
    R=st.integers(1, 8),
    extra=st.integers(4, 200),
    seed=seeds,
    scale=st.floats(1e-6, 1e6),
)
def test_basis_of_random_data(R, extra, seed, scale):
    rng = np.random.default_rng(seed)
    N = R + extra
    X = scale * (rng.standard_normal((R, N)) + 1j * rng.standard_normal((R, N)))
    _check_basis(X)


@SETTINGS
@given(n=orders, seed=seeds, omega=grids(), loading=loadings)
def test_basis_of_response_data(n, seed, omega, loading):
    system = random_system(n, rng=seed, damping="viscous")
    _check_basis(response_data(system, omega, loading, seed).X)


# --------------------------------------------------------------------------- (b) recovery


@SETTINGS
@given(n=orders, seed=seeds, omega=grids(), loading=loadings, weighting=weightings)
def test_exact_recovery_viscous(n, seed, omega, loading, weighting):
    system = random_system(n, rng=seed, damping="viscous")
    data = response_data(system, omega, loading, seed)
    C = identify_damping(data, system.M, system.K, "viscous", weighting=weighting, noise=0)
    assert rel(C, system.C) < EXACT
    Mi = identify_mass(data, system.K, C=system.C, weighting=weighting, noise=0)
    assert rel(Mi, system.M) < EXACT


@SETTINGS
@given(n=orders, seed=seeds, omega=grids(), loading=loadings, weighting=weightings)
def test_exact_recovery_hysteretic(n, seed, omega, loading, weighting):
    system = random_system(n, rng=seed, damping="hysteretic")
    data = response_data(system, omega, loading, seed)
    D = identify_damping(data, system.M, system.K, "hysteretic", weighting=weighting, noise=0)
    assert rel(D, system.D) < EXACT
    Kc = identify_complex_stiffness(data, system.M, weighting=weighting, noise=0)
    assert rel(Kc, system.K + 1j * system.D) < EXACT
    Mi = identify_mass(data, system.K, D=system.D, weighting=weighting, noise=0)
    assert rel(Mi, system.M) < EXACT


# --------------------------------------------------------------------------- (c) invariance

INVARIANT = 2 * EXACT
# The complex stiffness of viscous data is a model-error fit: an iterative minimum,
# located to the refinement's step tolerance (1e-9) times the conditioning of the
# misfit's flat directions, not an exact solve (measured differences up to 6e-8).
MODEL_ERROR_INVARIANT = 1e-6


def _identify_all(data, system, weighting):
    """Identify C (viscous model) and M from viscous data."""
    C = identify_damping(data, system.M, system.K, "viscous", weighting=weighting, noise=0)
    Mi = identify_mass(data, system.K, C=system.C, weighting=weighting, noise=0)
    return C, Mi


@SETTINGS
@given(
    n=st.integers(2, 6),
    seed=seeds,
    omega=grids(),
    loading=loadings,
    weighting=weightings,
    perm_seed=seeds,
)
@pytest.mark.filterwarnings("ignore::specbasis.NonUniqueWarning")
def test_permutation_invariance(n, seed, omega, loading, weighting, perm_seed):
    system = random_system(n, rng=seed, damping="viscous")
    data = response_data(system, omega, loading, seed)
    p = np.random.default_rng(perm_seed).permutation(n)
    P = np.ix_(p, p)
    permuted = ResponseData(data.X[p], data.forces[p], data.omega, data.load_case)
    permuted_system = SimpleNamespace(M=system.M[P], K=system.K[P], C=system.C[P])

    C, Mi = _identify_all(data, system, weighting)
    Cp, Mp = _identify_all(permuted, permuted_system, weighting)
    assert rel(Cp, C[P]) < INVARIANT
    assert rel(Mp, Mi[P]) < INVARIANT
    Kc = identify_complex_stiffness(data, system.M, weighting=weighting, noise=0)
    Kcp = identify_complex_stiffness(permuted, system.M[P], weighting=weighting, noise=0)
    assert rel(Kcp, Kc[P]) < MODEL_ERROR_INVARIANT


@SETTINGS
@given(
    n=orders,
    seed=seeds,
    omega=grids(),
    loading=loadings,
    weighting=weightings,
    log_a=st.floats(-4, 4),
    log_b=st.floats(-4, 4),
)
def test_unit_invariance(n, seed, omega, loading, weighting, log_a, log_b):
    """X in units a times smaller, forces b: M, K, C all scale by b/a (Eqs. 5-6 are linear)."""
    system = random_system(n, rng=seed, damping="viscous")
    data = response_data(system, omega, loading, seed)
    a, b = 10.0**log_a, 10.0**log_b
    s = b / a
    scaled = ResponseData(a * data.X, b * data.forces, data.omega, data.load_case)
    with warnings.catch_warnings():
        # Uniqueness is not what this property is about (and is scale-free anyway).
        warnings.simplefilter("ignore", NonUniqueWarning)
        C = identify_damping(data, system.M, system.K, weighting=weighting, noise=0)
        Cs = identify_damping(scaled, s * system.M, s * system.K, weighting=weighting, noise=0)
        Ms = identify_mass(scaled, s * system.K, C=s * system.C, weighting=weighting, noise=0)
        Kcs = identify_complex_stiffness(scaled, s * system.M, weighting=weighting, noise=0)
        Kc = identify_complex_stiffness(data, system.M, weighting=weighting, noise=0)
    assert rel(Cs, s * C) < INVARIANT
    assert rel(Ms, s * system.M) < EXACT
    assert rel(Kcs, s * Kc) < MODEL_ERROR_INVARIANT


# --------------------------------------------------------------------------- (d) condensation


@SETTINGS
@given(
    n=st.integers(2, 6), seed=seeds, omega=grids(), method=st.sampled_from(["spectral", "guyan"])
)
def test_condense_nothing_returns_the_model(n, seed, omega, method):
    system = random_system(n, rng=seed, damping=None)
    reduced = condense(system.M, system.K, range(n), omega, method=method)
    assert rel(reduced.K, system.K) < EXACT
    assert rel(reduced.M, system.M) < EXACT
    assert list(reduced.retained) == list(range(n))


@SETTINGS
@given(n=st.integers(2, 6), seed=seeds, omega=grids(), perm_seed=seeds)
def test_condense_to_a_permutation_permutes_the_model(n, seed, omega, perm_seed):
    """R = L in another order: the reduced model is the full one, renumbered."""
    system = random_system(n, rng=seed, damping=None)
    p = np.random.default_rng(perm_seed).permutation(n)
    reduced = condense(system.M, system.K, p, omega)
    P = np.ix_(p, p)
    assert rel(reduced.K, system.K[P]) < EXACT
    assert rel(reduced.M, system.M[P]) < EXACT


# Found by the properties above (fixed since): regression tests.


@pytest.mark.parametrize("method", ["spectral", "guyan"])
def test_condense_one_dof_model(method):
    system = random_system(1, rng=0, damping=None)
    omega = np.linspace(0.25, 6.0, 20)
    try:
        reduced = condense(system.M, system.K, [0], omega, method=method)
    except ValueError as exc:
        if type(exc).__module__.startswith("specbasis"):
            pytest.fail(f"a SpecbasisError for a valid 1-DOF model: {exc}")
        raise
    assert rel(reduced.M, system.M) < EXACT
    assert rel(reduced.K, system.K) < EXACT


@pytest.mark.parametrize("n", [2, 3, 5])
def test_condense_counts_every_mode_in_band(n):
    system = random_system(n, rng=0, damping=None)
    omega = np.linspace(0.25, 6.0, 20)  # all n modes lie in 0.5-5 rad/s
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        _, info = condense(
            system.M, system.K, list(range(n - 1)), omega, method="guyan", return_info=True
        )
    assert info["modes_below_band_top"] == n
    assert any(issubclass(w.category, OvertruncationWarning) for w in caught)


# --------------------------------------------------------------------------- (e) extreme scales


@SETTINGS
@given(n=orders, seed=seeds, omega=grids(), loading=loadings, log_s=st.floats(-250, 250),
       noise_seed=seeds)
def test_basis_is_invariant_from_1e_minus_250_to_1e250(n, seed, omega, loading, log_s,
                                                        noise_seed):
    """Rank, redundant set, residuals and noise estimate of s·X are those of X.

    Squares of values above ~1e154 overflow and below ~1e-154 underflow: the basis is
    computed on X scaled by a power of two (exact), so the answers agree to round-off.
    """
    import specbasis

    system = random_system(n, rng=seed, damping="viscous")
    data = response_data(system, omega, loading, seed)
    X = specbasis.add_noise(data.X, 0.02, noise_seed)
    s = 10.0**log_s
    b, bs = spectral_basis(X), spectral_basis(X * s)
    assert bs.rank == b.rank and bs.redundant == b.redundant
    np.testing.assert_allclose(bs.residuals, b.residuals, rtol=1e-9, atol=1e-15)
    assert bs.noise == pytest.approx(b.noise, rel=1e-9)
    assert rel(bs.A / s, b.A) < 1e-12  # (norms of s·A itself would overflow)
    assert bs.moore_penrose_errors().max() < 1e-9


@settings(max_examples=10, database=None, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(1, 4), seed=seeds, omega=grids(), log_s=st.floats(-250, 250),
       noise_seed=seeds)
@example(n=3, seed=5, omega=np.linspace(0.2, 8.0, 150), log_s=250.0, noise_seed=1)
@example(n=3, seed=5, omega=np.linspace(0.2, 8.0, 150), log_s=-250.0, noise_seed=1)
def test_refined_identification_is_invariant_from_1e_minus_250_to_1e250(n, seed, omega, log_s,
                                                                         noise_seed):
    """The maximum-likelihood fit of noisy s·X, with M, K / s, is the fit of X over s.

    Its noise estimate, weights, Levenberg–Marquardt steps and Fisher standard deviations
    all scale with the data, so each step is that of the unscaled problem to round-off.
    """
    import specbasis

    system = random_system(n, rng=seed, damping="viscous")
    data = ResponseData.from_frf(specbasis.add_noise(system.frf(omega), 0.02, noise_seed),
                                 omega)
    s = 10.0**log_s
    scaled = ResponseData(s * data.X, data.forces, data.omega, data.load_case)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fit = identify_damping(data, system.M, system.K, refine=True, full_output=True)
        fits = identify_damping(scaled, system.M / s, system.K / s, refine=True,
                                full_output=True)
    assert np.isfinite(fits.matrix).all()
    assert rel(fits.matrix * s, fit.matrix) < 1e-6
    assert fits.verdict == fit.verdict
    assert fits.frf_error == pytest.approx(fit.frf_error, rel=1e-6)
    # The steps agree to round-off; the stopping test may take one more of them.
    assert rel(fits.std * s, fit.std) < 1e-4
    if abs(log_s) < 150:  # beyond, the covariance (squares of the units) leaves float range
        assert rel(fits.covariance * s**2, fit.covariance) < 1e-4
    assert rel(fits.basis.A / s, fit.basis.A) < 1e-12
    np.testing.assert_allclose(fits.damping_ratios, fit.damping_ratios, rtol=1e-6)


@SETTINGS
@given(n=orders, seed=seeds, omega=grids(), loading=loadings, log_s=st.floats(-250, 250))
def test_linear_identification_is_invariant_from_1e_minus_250_to_1e250(n, seed, omega, loading,
                                                                        log_s):
    """X → s·X with the forces kept: M, K scale by 1/s, and so do the identified C, M, K + iD.

    The linear estimators (``refine=False``), noise-free data: each side is an exact recovery.
    """
    system = random_system(n, rng=seed, damping="viscous")
    data = response_data(system, omega, loading, seed)
    s = 10.0**log_s
    scaled = ResponseData(s * data.X, data.forces, data.omega, data.load_case)
    M, K, C = system.M / s, system.K / s, system.C / s
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NonUniqueWarning)
        Cs = identify_damping(scaled, M, K, noise=0, refine=False)
        Ms = identify_mass(scaled, K, C=C, noise=0, refine=False)
        Kcs = identify_complex_stiffness(scaled, M, noise=0, refine=False)
        Kc = identify_complex_stiffness(data, system.M, noise=0, refine=False)
    assert np.isfinite(Cs).all() and np.isfinite(Ms).all()
    assert rel(Cs * s, system.C) < EXACT
    assert rel(Ms * s, system.M) < EXACT
    assert rel(Kcs * s, Kc) < MODEL_ERROR_INVARIANT
