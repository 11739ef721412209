"""The output-error model: its layout, Jacobian, gradient and normal matrix against identities.

Every derivative is checked against a central finite difference of the model itself
(step 1e-6 on parameters of order 1: truncation ~1e-12, rounding ~1e-10 relative), and
the normal matrix against ``2 Re Jᴴ W J`` formed from Jacobian-vector products.
"""

from __future__ import annotations

import numpy as np
import pytest

from specbasis import ResponseData, add_noise
from specbasis.examples import random_system
from specbasis.outputerror import Lines, OutputErrorModel, Unknown

FD = 1e-6


def _model(kind: str, rng=0):
    s = random_system(4, rng=3, damping="viscous")
    w = np.linspace(0.3, 5.0, 50)
    data = ResponseData.from_frf(add_noise(s.frf(w), 0.01, rng=1), w)
    lines = Lines.from_data(data)
    wl = lines.omega
    gen = np.random.default_rng(rng)
    if kind == "viscous":
        Z0 = s.K[None] - (wl**2)[:, None, None] * s.M[None]
        m = OutputErrorModel(lines, Z0.astype(complex), [Unknown("C", 1j * wl)])
        theta = m.parameters([s.C])
    elif kind == "stiffness":
        Z0 = -(wl**2)[:, None, None] * s.M[None]
        m = OutputErrorModel(lines, Z0.astype(complex),
                             [Unknown("K", np.ones(wl.size) + 0j),
                              Unknown("D", 1j * np.ones(wl.size))])
        theta = m.parameters([s.K, 0.02 * s.K])
    else:  # elements: two dampers
        Z0 = s.K[None] - (wl**2)[:, None, None] * s.M[None]
        B = np.zeros((2, 4, 4))
        B[0, 0, 0] = B[0, 1, 1] = 1.0
        B[0, 0, 1] = B[0, 1, 0] = -1.0
        B[1, 3, 3] = 1.0
        m = OutputErrorModel(lines, Z0.astype(complex), [Unknown("C", 1j * wl, B)])
        theta = np.array([0.4, 0.7])
    theta = theta * (1 + 0.1 * gen.standard_normal(theta.size))
    return m, theta, gen


KINDS = ("viscous", "stiffness", "elements")


def test_lines_regroup_the_columns_and_back():
    m, _, _ = _model("viscous")
    lines = m.lines
    assert lines.X.shape == (50, 4, 4) and lines.present.all()
    s = random_system(4, rng=3, damping="viscous")
    w = np.linspace(0.3, 5.0, 50)
    data = ResponseData.from_frf(add_noise(s.frf(w), 0.01, rng=1), w)
    np.testing.assert_array_equal(lines.to_columns(lines.X), data.X)
    np.testing.assert_array_equal(lines.from_columns(data.X), lines.X)


def test_lines_of_load_cases_on_different_lines_are_padded():
    s = random_system(3, rng=1, damping="viscous")
    w1, w2 = np.linspace(1.0, 3.0, 7), np.linspace(1.5, 3.5, 5)
    d1 = ResponseData.from_frf(s.frf(w1)[:, :, :1], w1, inputs=[0])
    d2 = ResponseData.from_frf(s.frf(w2)[:, :, 2:], w2, inputs=[2])
    data = ResponseData(np.hstack([d1.X, d2.X]), np.hstack([d1.forces, d2.forces]),
                        np.r_[w1, w2], np.r_[d1.load_case, d2.load_case + 1])
    lines = Lines.from_data(data)
    assert lines.L == np.unique(np.r_[w1, w2]).size
    assert int(lines.present.sum()) == data.N
    np.testing.assert_array_equal(lines.to_columns(lines.X), data.X)
    # The model of the exact system reproduces every present column, zero elsewhere.
    Z0 = s.K[None] - (lines.omega**2)[:, None, None] * s.M[None]
    m = OutputErrorModel(lines, Z0.astype(complex), [Unknown("C", 1j * lines.omega)])
    _, Xh = m.predict(m.parameters([s.C]))
    assert np.abs(lines.to_columns(Xh) - data.X).max() < 1e-12 * np.abs(data.X).max()


@pytest.mark.parametrize("kind", KINDS)
def test_jacobian_products_are_the_derivative_of_the_prediction(kind):
    m, theta, gen = _model(kind)
    H, Xh = m.predict(theta)
    v = gen.standard_normal(m.n_params)
    fd = (m.predict(theta + FD * v)[1] - m.predict(theta - FD * v)[1]) / (2 * FD)
    assert np.linalg.norm(m.jvp(H, Xh, v) - fd) <= 1e-7 * np.linalg.norm(fd)


@pytest.mark.parametrize("kind", KINDS)
def test_rhs_is_minus_half_the_gradient_of_the_weighted_misfit(kind):
    m, theta, gen = _model(kind)
    H, Xh = m.predict(theta)
    W = gen.uniform(0.5, 2.0, Xh.shape)
    v = gen.standard_normal(m.n_params)

    def phi(t):
        return np.sum(W * np.abs(m.lines.X - m.predict(t)[1]) ** 2)

    slope = (phi(theta + FD * v) - phi(theta - FD * v)) / (2 * FD)
    b = m.rhs(H, Xh, W, m.lines.X - Xh)
    assert abs(-b @ v - slope) <= 1e-6 * abs(slope)


@pytest.mark.parametrize("kind", KINDS)
def test_normal_matrix_is_2_re_jh_w_j(kind):
    m, theta, gen = _model(kind)
    H, Xh = m.predict(theta)
    W = gen.uniform(0.5, 2.0, Xh.shape)
    N = m.normal(H, Xh, W)
    lin = m.linearize(H, Xh, W)
    P = m.n_params
    cols = np.column_stack([lin.normal_apply(e) for e in np.eye(P)])
    np.testing.assert_allclose(N, cols, rtol=1e-10, atol=1e-12 * np.abs(N).max())
    np.testing.assert_allclose(N, N.T, rtol=0, atol=1e-12 * np.abs(N).max())
    assert np.linalg.eigvalsh(N).min() > 0


def test_separable_kernel_is_exact_for_separable_weights():
    m, theta, gen = _model("viscous")
    H, Xh = m.predict(theta)
    u = gen.uniform(0.5, 2.0, (m.lines.L, 4))
    v = gen.uniform(0.5, 2.0, (m.lines.L, 4))
    W = u[:, :, None] * v[:, None, :]
    np.testing.assert_allclose(m.normal(H, Xh, W, "separable"), m.normal(H, Xh, W),
                               rtol=1e-9)


def test_a_sample_of_lines_with_their_weights_is_the_sum_over_those_lines():
    m, theta, gen = _model("stiffness")
    H, Xh = m.predict(theta)
    W = gen.uniform(0.5, 2.0, Xh.shape)
    lines = np.array([3, 10, 11, 40])
    weights = np.zeros(m.lines.L)
    weights[lines] = [2.0, 1.0, 3.0, 0.5]
    sampled = m.normal(H, Xh, W * weights[:, None, None], lines=lines)
    full = m.normal(H, Xh, W * weights[:, None, None])
    np.testing.assert_allclose(sampled, full, rtol=1e-10, atol=1e-12 * np.abs(full).max())


def test_parameters_of_their_matrices_are_themselves():
    for kind in KINDS:
        m, theta, _ = _model(kind)
        np.testing.assert_allclose(m.parameters(m.matrices(theta)), theta, rtol=1e-12)
