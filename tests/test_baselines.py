"""Tests of specbasis.baselines: the Appendix's simultaneous M, C, K fit and impedance inversion.

Exact recovery (relative Frobenius error < 1e-8) is asserted on noise-free FRFs with every
coordinate excited. The sources of error are the FRF solve and the least squares, both
backward stable: observed errors are 2e-15 to 2e-14 (random 4-DOF models, cond of the
column-normalised regressor ~1.4e2), so 1e-8 leaves a margin of 1e5.

Rank deficiency: with L < R driven coordinates, every ``g`` with ``gᵀ F = 0`` gives the null
vector ``[M g; C g; K g]`` of the stacked regressor, so its rank is at most 2R + L < 3R (see
:func:`specbasis.baselines.mck_least_squares`). Observed on these models: rank exactly 2R + L,
with the singular values past it at ~1e-16 of the largest and those before it >= 7e-3.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from helpers import rel
from specbasis import ResponseData, add_noise
from specbasis.baselines import QR_BLOCK_ROWS, impedance_inversion, mck_least_squares
from specbasis.errors import (
    EmptyDataError,
    NonFiniteError,
    NonUniqueWarning,
    ShapeError,
    SpecbasisError,
    ZeroFrequencyError,
)
from specbasis.examples import chain, fabunmi_1988, random_system

TOL = 1e-8



def damping_of(system, model):
    return system.C if model == "viscous" else system.D


@pytest.fixture(scope="module", params=["viscous", "hysteretic"])
def model_case(request):
    model = request.param
    system = random_system(4, rng=2, damping=model)
    omega = np.linspace(0.3, 6.0, 200)
    return model, system, omega, system.frf(omega)


# --------------------------------------------------------------- mck_least_squares


def test_mck_exact_with_every_coordinate_excited(model_case):
    model, system, omega, H = model_case
    data = ResponseData.from_frf(H, omega)
    M, Dm, K, info = mck_least_squares(data, model=model, return_diagnostics=True)
    assert rel(M, system.M) < TOL
    assert rel(Dm, damping_of(system, model)) < TOL
    assert rel(K, system.K) < TOL
    assert info["rank"] == info["n_unknowns"] == 12
    assert info["n_independent_forces"] == 4
    assert info["rank_bound"] == 12
    assert info["residual"] < TOL
    assert np.isfinite(info["condition"])
    assert info["singular_values"].shape == (12,)
    for A in (M, Dm, K):
        assert A.dtype == float and np.array_equal(A, A.T)


@pytest.mark.parametrize("L", [1, 2, 3])
def test_mck_rank_deficient_with_fewer_load_cases(model_case, L):
    model, system, omega, H = model_case
    R = system.n
    inputs = np.arange(L)
    data = ResponseData.from_frf(H[:, :, inputs], omega, inputs=inputs)
    with pytest.warns(NonUniqueWarning, match=r"rank \d+ < 3R = 12"):
        M, Dm, K, info = mck_least_squares(data, model=model, return_diagnostics=True)
    # The bound 2R + L is attained and the gap is clean: measured s[2R+L-1] >= 7.4e-3, the
    # rest <= 3e-16.
    assert info["rank"] == 2 * R + L == info["rank_bound"] < 3 * R
    s = info["singular_values"] / info["singular_values"][0]
    assert s[2 * R + L - 1] > 1e-3
    assert np.all(s[2 * R + L :] < 1e-12)
    assert info["condition"] == np.inf
    # It still fits the data exactly, but the matrices are not the structure's (measured
    # errors 0.44 to 1.0).
    assert info["residual"] < TOL
    assert min(rel(M, system.M), rel(K, system.K), rel(Dm, damping_of(system, model))) > 0.1


def test_rank_deficiency_null_vectors_are_exact(model_case):
    """The derivation itself: [M g; C g; K g] with gᵀF = 0 annihilates the regressor,
    and the truth plus Γ [M | C | K] with Γ F = 0 fits the data exactly."""
    model, system, omega, H = model_case
    inputs = np.array([0, 2])
    data = ResponseData.from_frf(H[:, :, inputs], omega, inputs=inputs)
    X, w, F = data.X, data.omega, data.forces
    D = damping_of(system, model)
    if model == "viscous":
        Y = np.vstack([-X * w**2, 1j * X * w, X])
        Theta = np.hstack([system.M, D, system.K])
    else:
        Y = np.vstack([-X * w**2, X, 1j * X])
        Theta = np.hstack([system.M, system.K, D])
    rng = np.random.default_rng(0)
    P = np.eye(4) - F @ np.linalg.pinv(F)  # projector onto the complement of the forces
    Gamma = rng.standard_normal((4, 4)) @ P
    assert np.abs(Gamma @ F).max() < 1e-12
    assert rel(Theta @ Y, F) < 1e-12
    assert rel((Theta + Gamma @ Theta) @ Y, F) < 1e-12  # a different exact solution
    g = P[:, 1]  # coordinate 1 is not driven
    v = Theta.T @ g  # [M g; C g; K g] (or [M g; K g; D g])
    assert np.abs(v @ Y).max() < 1e-12 * np.abs(v).max() * np.abs(Y).max()


def test_mck_noisy_partial_excitation_full_rank_but_still_warns():
    system = chain([1.0, 0.8, 1.2, 0.6], [10.0, 8.0, 12.0, 6.0], viscous=[0.6, 0.2, 0.5, 0.3])
    omega = np.linspace(0.5, 8.0, 200)
    H = add_noise(system.frf(omega)[:, :, [0]], 0.02, rng=1)
    data = ResponseData.from_frf(H, omega, inputs=[0])
    with pytest.warns(NonUniqueWarning, match="only through noise"):
        _, C, _, info = mck_least_squares(data, return_diagnostics=True)
    assert info["rank"] == 12 and info["rank_bound"] == 9
    assert rel(C, system.C) > 0.5  # measured 0.88


def test_mck_streamed_blocks_match_one_block(model_case, monkeypatch):
    model, system, omega, H = model_case
    data = ResponseData.from_frf(add_noise(H, 0.01, rng=3), omega)
    one = mck_least_squares(data, model=model)
    monkeypatch.setattr("specbasis.baselines.QR_BLOCK_ROWS", 14)  # 7 columns per block
    many = mck_least_squares(data, model=model)
    assert QR_BLOCK_ROWS > data.N * 2  # the default is a single block here
    for a, b in zip(one, many, strict=True):
        assert rel(b, a) < 1e-10


def test_mck_zero_frequency_line_is_fine():
    system = random_system(3, rng=5, damping="viscous")
    omega = np.linspace(0.0, 6.0, 150)
    data = ResponseData.from_frf(system.frf(omega), omega)
    M, C, K = mck_least_squares(data)
    assert rel(M, system.M) < TOL and rel(C, system.C) < TOL and rel(K, system.K) < TOL


def test_mck_rcond_truncates():
    system = random_system(3, rng=5, damping="viscous")
    omega = np.linspace(0.3, 6.0, 150)
    data = ResponseData.from_frf(system.frf(omega), omega)
    with pytest.warns(NonUniqueWarning):
        *_, info = mck_least_squares(data, rcond=0.5, return_diagnostics=True)
    assert info["rank"] < 9 and info["rcond"] == 0.5


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"model": "coulomb"}, "model"),
        ({"rcond": -1.0}, "rcond"),
        ({"rcond": 1.5}, "rcond"),
        ({"rcond": "small"}, "rcond"),
        ({"return_diagnostics": "yes"}, "return_diagnostics"),
    ],
)
def test_mck_bad_options(kwargs, match):
    system = random_system(2, rng=0)
    omega = np.linspace(0.5, 5.0, 20)
    data = ResponseData.from_frf(system.frf(omega), omega)
    with pytest.raises(SpecbasisError, match=match):
        mck_least_squares(data, **kwargs)


def test_mck_needs_response_data():
    with pytest.raises(SpecbasisError, match="data: expected a ResponseData"):
        mck_least_squares(np.ones((2, 10)))


# ------------------------------------------------------------- impedance_inversion


def test_impedance_exact(model_case):
    model, system, omega, H = model_case
    M, Dm, K = impedance_inversion(H, omega, model=model)
    assert rel(M, system.M) < TOL
    assert rel(Dm, damping_of(system, model)) < TOL
    assert rel(K, system.K) < TOL
    for A in (M, Dm, K):
        assert A.dtype == float and np.array_equal(A, A.T)


@pytest.mark.parametrize("kind", ["mobility", "accelerance"])
def test_impedance_kinds(kind):
    system = fabunmi_1988()
    omega = np.linspace(0.1, 8.0, 80)
    H = system.frf(omega)
    factor = 1j * omega if kind == "mobility" else -(omega**2)
    M, D, K = impedance_inversion(H * factor[:, None, None], omega, "hysteretic", kind=kind)
    assert rel(M, system.M) < TOL and rel(D, system.D) < TOL and rel(K, system.K) < TOL


def test_impedance_non_square():
    system = random_system(3, rng=1)
    omega = np.linspace(0.5, 5.0, 30)
    with pytest.raises(ShapeError, match=r"H: has 3 outputs and 2 inputs.*square"):
        impedance_inversion(system.frf(omega)[:, :, :2], omega)


def test_impedance_singular_line_is_named():
    system = random_system(3, rng=1)
    omega = np.linspace(0.5, 5.0, 30)
    H = system.frf(omega)
    H[7, 2] = H[7, 1]  # two equal rows: singular at line 7
    with pytest.raises(SpecbasisError, match=r"H: is singular.*line 7 \(omega = 1\.586"):
        impedance_inversion(H, omega)


@pytest.mark.parametrize(
    "H, omega, kwargs, error, match",
    [
        (np.ones((4, 2)), np.arange(1.0, 5.0), {}, ShapeError, "H: expected a 3-D"),
        (np.ones((4, 2, 2)), np.arange(1.0, 4.0), {}, ShapeError, "omega: has 3 entries"),
        (np.full((4, 2, 2), np.nan), np.arange(1.0, 5.0), {}, NonFiniteError, "H: holds"),
        (np.ones((0, 2, 2)), np.ones(0), {}, EmptyDataError, "H: is empty"),
        (None, np.full(4, 2.0), {}, SpecbasisError, "at least two"),
        (None, np.zeros(4), {"model": "viscous"}, SpecbasisError, "omega"),
        (None, np.arange(0.0, 4.0), {"kind": "mobility"}, ZeroFrequencyError, "line 0"),
        (None, np.arange(1.0, 5.0), {"kind": "velocity"}, SpecbasisError, "kind"),
        (None, np.arange(1.0, 5.0), {"model": "coulomb"}, SpecbasisError, "model"),
    ],
)
def test_impedance_bad_input(H, omega, kwargs, error, match):
    if H is None:
        H = np.stack([np.eye(2) * (1 + 1j * k) for k in range(4)])
    with pytest.raises(error, match=match):
        impedance_inversion(H, omega, **kwargs)


def test_impedance_noise_degrades_gracefully():
    """Not exact with noise, but close when every coordinate is excited (2 % noise)."""
    system = chain([1.0, 0.8, 1.2, 0.6], [10.0, 8.0, 12.0, 6.0], viscous=[0.6, 0.2, 0.5, 0.3])
    omega = np.linspace(0.5, 8.0, 200)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        M, C, K = impedance_inversion(add_noise(system.frf(omega), 0.02, rng=0), omega)
    # measured 0.013 (C), 0.011 (M), 0.020 (K) with this seed
    assert rel(C, system.C) < 0.05 and rel(M, system.M) < 0.05 and rel(K, system.K) < 0.05


def test_full_output_is_an_mck_fit_with_the_diagnostics_as_fields():
    from specbasis.baselines import MCKFit

    s = random_system(3, rng=7, damping="viscous")
    w = np.linspace(0.2, 4.0, 60)
    data = ResponseData.from_frf(s.frf(w), w)
    fit = mck_least_squares(data, full_output=True)
    M, C, K, info = mck_least_squares(data, return_diagnostics=True)
    assert isinstance(fit, MCKFit) and fit.model == "viscous" and fit.unique
    for a, b in ((fit.M, M), (fit.damping, C), (fit.K, K)):
        np.testing.assert_array_equal(a, b)
    assert rel(fit.damping, s.C) < 1e-8
    got = fit.diagnostics()
    assert got.keys() == info.keys()
    np.testing.assert_array_equal(got.pop("singular_values"), info.pop("singular_values"))
    assert got == info
    with pytest.raises(SpecbasisError, match="full_output"):
        mck_least_squares(data, full_output="yes")
