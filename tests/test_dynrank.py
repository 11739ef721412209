"""The joint rank test (specbasis.dynrank): bi-whitened singular values against the noise edge."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from specbasis import ResponseData, System, add_noise, spectral_basis
from specbasis.dynrank import EDGE_MARGIN, biwhiten, noise_variances
from specbasis.examples import FABUNMI_PAIRS, chain, fabunmi_1988, fabunmi_1988_omega


def _complex_noise(rng, shape):
    return (rng.standard_normal(shape) + 1j * rng.standard_normal(shape)) / np.sqrt(2)


def test_biwhitening_makes_every_row_and_column_sum_of_the_variances_equal():
    rng = np.random.default_rng(0)
    V = rng.lognormal(0.0, 3.0, (7, 300))  # variances over six decades
    r, c = biwhiten(V)
    W = r[:, None] * V * c[None, :]
    np.testing.assert_allclose(W.sum(axis=1), 300, rtol=1e-3)
    np.testing.assert_allclose(W.sum(axis=0), 7, rtol=1e-3)


@pytest.mark.parametrize("shape", [(5, 200), (40, 2000)])
def test_noise_alone_gives_rank_zero(shape):
    # Gaussian noise whose variance follows a multiplicative profile over six decades, its
    # level given: the largest noise singular value sits under the edge (0.97 of it for
    # R = 30), so with the 5 % margin a false term is a > 3-sigma Tracy-Widom event.
    rng = np.random.default_rng(1)
    profile = np.exp(rng.uniform(-7, 7, shape))
    ranks = []
    for seed in range(40):
        E = np.sqrt(profile) * _complex_noise(np.random.default_rng(seed), shape)
        # noise=1 of a value |x| ~ sqrt(profile): the variances given are exactly right.
        b = spectral_basis(E, variance=profile, check_finite=False)
        ranks.append(b.rank)
    assert max(ranks) == 0


def test_planted_terms_above_the_edge_count_and_those_below_do_not():
    # X = sum_k s_k u_k v_k^H + white noise of unit variance: a term is seen when s_k
    # exceeds (RN)^(1/4) (the BBP transition), and it then lifts its singular value over
    # the edge by (s^2 + N)(s^2 + R)/s^2 > (sqrt N + sqrt R)^2. Planted at 3x and 0.5x
    # the transition, exactly the first two count.
    R, N = 30, 1500
    rng = np.random.default_rng(2)
    U = np.linalg.qr(_complex_noise(rng, (R, 3)))[0]
    V = np.linalg.qr(_complex_noise(rng, (N, 3)))[0]
    bbp = (R * N) ** 0.25
    S = np.array([3.0, 3.0, 0.5]) * bbp
    X0 = (U * S) @ V.conj().T
    for seed in range(10):
        X = X0 + _complex_noise(np.random.default_rng(100 + seed), (R, N))
        assert spectral_basis(X, variance=1.0, check_finite=False).rank == 2


@pytest.fixture(scope="module")
def light_chain():
    """A 30-mass chain with 5 lightly damped modes in the band (zeta 0.02-0.2 %),
    2 references, 500 lines: the regime of issue 22."""
    rng = np.random.default_rng(0)
    m, k = rng.uniform(0.5, 1.5, 30), rng.uniform(0.5, 1.5, 30) * 1e4
    s = chain(m, k)
    lam, Phi = sla.eigh(s.K, s.M)
    wn = np.sqrt(lam)
    zeta = np.geomspace(2e-4, 2e-3, 30)
    rng.shuffle(zeta)
    C = s.M @ Phi @ np.diag(2 * zeta * wn) @ Phi.T @ s.M
    sysd = System(s.M, s.K, C=(C + C.T) / 2)
    w = np.linspace(0.5 * wn[0], 0.5 * (wn[4] + wn[5]), 500)
    inputs = [0, 29]
    return sysd.frf(w)[:, :, inputs], w, inputs


def _noise_free_terms(H0, w, inputs, level):
    """Terms the data can show at ``level``: singular values of the noise-free X, whitened
    by the true variances, above the BBP transition (RN)^(1/4) — independent of any noise
    draw and of the test's threshold."""
    d = ResponseData.from_frf(H0, w, inputs=inputs)
    power = np.abs(d.X) ** 2
    V = noise_variances(power, level, d.load_case)
    r, c = biwhiten(V)
    s = sla.svdvals(np.sqrt(r)[:, None] * d.X * np.sqrt(c)[None, :])
    R, N = d.X.shape
    return s / (R * N) ** 0.25


def test_many_sensors_light_damping_rank_matches_the_terms_the_data_hold(light_chain):
    H0, w, inputs = light_chain
    level = 0.02
    rms = level * np.sqrt(2 / 3)  # add_noise: uniform +-level in each part
    strength = _noise_free_terms(H0, w, inputs, rms)
    clear = int(np.count_nonzero(strength > 1.5))  # well past the transition: must count
    possible = int(np.count_nonzero(strength > 0.67))  # below it: can never count
    assert clear >= 8  # the 5 modes and quasi-static terms of the modes above the band
    for seed in range(5):
        d = ResponseData.from_frf(add_noise(H0, level, rng=seed), w, inputs=inputs)
        b = spectral_basis(d.X, load_case=d.load_case)
        assert clear <= b.rank <= possible, (seed, b.rank, strength[:12])
        # The paper's test, each coordinate alone, sees a fraction of them.
        assert b.sequential_rank <= 3
        assert len(b.keep) == b.rank and set(b.keep).isdisjoint(b.redundant)
        assert sorted(b.keep + b.redundant) == list(range(30))


def test_kept_coordinates_span_the_data_and_the_first_of_two_side_by_side_is_kept():
    H = fabunmi_1988().frf(np.linspace(0.1, 8.0, 300))  # all three modes in band
    X0 = np.vstack([H[:, :, 0].T, 1.02 * H[:, 1, 0]])  # sensor 3 repeats sensor 1
    for seed in range(5):
        b = spectral_basis(add_noise(X0, 0.01, rng=seed))
        assert b.rank == 3 and b.redundant == (3,), b.joint.margins


def test_paper_example_joint_rank_counts_the_quasi_static_term_of_the_third_mode():
    # The paper's 6 mobilities over 0.1-3 rad/s hold 2 resonances and the flexibility of
    # the 6.4 rad/s mode: noise-free, rank 3 exactly (3 DOF). At 5 % noise that third term
    # stands 2-3 times over the noise edge; the paper's sequential test (and Fig. 3's
    # visual criterion) counts only the 2 resonances.
    s, w = fabunmi_1988(), fabunmi_1988_omega()
    H = s.frf(w)
    Y = np.array([H[:, i, j] for i, j in FABUNMI_PAIRS])
    assert spectral_basis(Y, noise=0).rank == 3
    for seed in range(20):
        b = spectral_basis(add_noise(Y, 0.05, rng=seed))
        assert b.rank == 3 and b.sequential_rank == 2
        assert 1.5 < b.joint.margins[2] < 4 and b.joint.margins[3] < 1


def test_noise_only_frfs_are_whitened_as_noise_whole():
    # Two decoupled 1-DOF oscillators: the cross FRFs are pure noise. Counted with the
    # multiplicative model they would look like signal at 1/level; as noise whole they
    # leave the rank at the 2 resonances.
    w = np.linspace(0.5, 2.0, 400)
    H = np.zeros((w.size, 2, 2), dtype=complex)
    H[:, 0, 0] = 1 / (1 - w**2 + 0.02j)
    H[:, 1, 1] = 1 / (2 - w**2 + 0.03j)
    rng = np.random.default_rng(5)
    H[:, 0, 1] = H[:, 1, 0] = 1e-3 * _complex_noise(rng, w.size)
    d = ResponseData.from_frf(add_noise(H, 0.01, rng=6), w)
    b = spectral_basis(d.X, load_case=d.load_case)
    assert b.noise_only and b.rank == 2


def test_the_method_is_checked_and_sequential_reports_no_joint_findings(light_chain):
    H0, w, inputs = light_chain
    d = ResponseData.from_frf(H0, w, inputs=inputs)
    b = spectral_basis(d.X, load_case=d.load_case, method="sequential")
    assert b.joint is None and b.method == "sequential" and b.rank == b.sequential_rank
    with pytest.raises(ValueError, match="method: 'svd' is not one of"):
        spectral_basis(d.X, method="svd")
    assert EDGE_MARGIN > 1


def test_a_dead_channel_is_redundant_not_a_crash():
    # A row of zeros (a dead channel, or a sensor on a node of every mode) has no noise
    # variance either: it is scaled out of the balancing, and the rank is the others'.
    w = np.linspace(0.5, 2.0, 300)
    X = np.vstack([1 / (1 - w**2 + 0.1j), 1 / (2 - w**2 + 0.1j), 0 * w])
    for noise in (None, 0.01):
        b = spectral_basis(add_noise(X, 0.01, rng=0), noise=noise)
        assert b.rank == 2 and b.redundant == (2,)
