"""Tests of specbasis.noise.add_noise, the paper's multiplicative error model."""

from __future__ import annotations

import numpy as np
import pytest

from specbasis.errors import NonFiniteError, SpecbasisError
from specbasis.noise import add_noise

LEVEL = 0.05
N_SAMPLES = 200_000


@pytest.fixture(scope="module")
def values():
    rng = np.random.default_rng(123)
    return rng.standard_normal(N_SAMPLES) + 1j * rng.standard_normal(N_SAMPLES)


@pytest.fixture(scope="module")
def factor(values):
    return add_noise(values, LEVEL, rng=2024) / values


def test_noisy_copy_has_the_shape_of_the_input_and_is_complex():
    H = np.ones((7, 3, 2))
    noisy = add_noise(H, LEVEL, rng=0)
    assert noisy.shape == H.shape
    assert np.iscomplexobj(noisy)


def test_factor_components_stay_within_level(factor):
    assert np.all(np.abs(factor.real - 1.0) <= LEVEL)
    assert np.all(np.abs(factor.imag) <= LEVEL)
    # With 2e5 uniform draws the extremes lie within 1e-3 of the bounds, so the whole
    # square [1 - level, 1 + level] x [-level, level] is used, not a smaller one.
    assert factor.real.max() > 1 + LEVEL - 1e-3 and factor.real.min() < 1 - LEVEL + 1e-3
    assert factor.imag.max() > LEVEL - 1e-3 and factor.imag.min() < -LEVEL + 1e-3


def test_relative_error_of_each_value_is_at_most_level_sqrt2(factor):
    assert np.all(np.abs(factor - 1.0) <= LEVEL * np.sqrt(2) * (1 + 1e-12))


def test_factor_has_mean_one_not_one_plus_i(factor):
    # Each component has standard deviation level / sqrt(3), so the sample mean's standard
    # error is level / sqrt(3 N) ~ 6.5e-5; 5 standard errors bound a false failure by ~1e-6.
    tol = 5 * LEVEL / np.sqrt(3 * N_SAMPLES)
    assert abs(factor.real.mean() - 1.0) < tol
    assert abs(factor.imag.mean()) < tol


def test_rms_relative_error_is_level_sqrt_two_thirds(factor):
    # |e|^2 = e_r^2 + e_i^2 has mean 2 level^2 / 3 and variance 8 level^4 / 45 (uniform
    # moments E e^2 = level^2/3, E e^4 = level^4/5); 5 standard errors of the mean.
    mean_sq = np.mean(np.abs(factor - 1.0) ** 2)
    tol = 5 * LEVEL**2 * np.sqrt(8 / 45 / N_SAMPLES)
    assert abs(mean_sq - 2 * LEVEL**2 / 3) < tol
    assert np.sqrt(mean_sq) == pytest.approx(LEVEL * np.sqrt(2 / 3), rel=0.01)


def test_real_and_imaginary_errors_are_uncorrelated(factor):
    # Correlation of 2e5 independent pairs has standard error 1/sqrt(N) ~ 2.2e-3.
    r = np.corrcoef(factor.real, factor.imag)[0, 1]
    assert abs(r) < 5 / np.sqrt(N_SAMPLES)


def test_same_seed_gives_same_noise_and_generator_is_advanced():
    H = np.arange(1.0, 13.0).reshape(3, 4)
    np.testing.assert_array_equal(add_noise(H, LEVEL, rng=7), add_noise(H, LEVEL, rng=7))
    np.testing.assert_array_equal(
        add_noise(H, LEVEL, rng=7), add_noise(H, LEVEL, rng=np.random.default_rng(7))
    )
    assert not np.array_equal(add_noise(H, LEVEL, rng=7), add_noise(H, LEVEL, rng=8))
    gen = np.random.default_rng(7)
    assert not np.array_equal(add_noise(H, LEVEL, rng=gen), add_noise(H, LEVEL, rng=gen))


def test_zero_level_returns_an_equal_copy_and_leaves_input_alone():
    H = np.array([[1.0 + 2.0j, -3.0], [0.5j, 4.0]])
    before = H.copy()
    noisy = add_noise(H, 0.0, rng=1)
    np.testing.assert_array_equal(noisy, H)
    assert noisy is not H and not np.shares_memory(noisy, H)
    np.testing.assert_array_equal(H, before)
    add_noise(H, LEVEL, rng=1)
    np.testing.assert_array_equal(H, before)


def test_zero_values_stay_zero():
    assert np.all(add_noise(np.zeros(5), LEVEL, rng=0) == 0)


@pytest.mark.parametrize("level", [-0.01, np.nan, np.inf])
def test_bad_level_is_refused(level):
    with pytest.raises(SpecbasisError, match="level: must be a finite number >= 0"):
        add_noise(np.ones(3), level)


@pytest.mark.parametrize("level", ["0.05", None, [0.05], True])
def test_non_numeric_level_is_refused(level):
    with pytest.raises(SpecbasisError, match="level: expected a real number"):
        add_noise(np.ones(3), level)


def test_nan_in_data_is_refused():
    with pytest.raises(NonFiniteError, match="H: holds 1 NaN"):
        add_noise(np.array([1.0, np.nan]), LEVEL)


def test_bad_rng_is_refused():
    with pytest.raises(SpecbasisError, match="rng: cannot make a numpy random Generator"):
        add_noise(np.ones(3), LEVEL, rng="seed")


def test_a_level_wider_than_the_float_range_of_its_draws_is_scaled_not_a_traceback():
    # uniform(-level, level) raised OverflowError for level > ~9e307 (its width overflows).
    noisy = add_noise(np.ones(4), 1e308, rng=0)
    assert np.isfinite(noisy).all() and np.abs(noisy).max() > 1e306
    with pytest.raises(SpecbasisError, match=r"level: 1e\+308 makes noisy values beyond the "
                                             r"float range \(max \|H\| = 10\)"):
        add_noise(np.full(4, 10.0), 1e308, rng=0)


def test_ordinary_levels_keep_their_draws():
    H = np.arange(1.0, 7.0)
    g = np.random.default_rng(3)
    before = H * ((1 + g.uniform(-0.05, 0.05, 6)) + 1j * g.uniform(-0.05, 0.05, 6))
    np.testing.assert_array_equal(add_noise(H, 0.05, rng=3), before)
