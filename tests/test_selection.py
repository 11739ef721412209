"""Tests of specbasis.selection: the dynamical rank without a given noise level, and the
choice of the most independent coordinates.

The expected rank comes from the theory (Eq. 17), computed on noise-free data: the band's
modal terms plus the out-of-band modes' contribution (static residual flexibility and its
ω² corrections), each counted when it stands above the detection threshold. With
``ε`` the relative rms noise (``level·sqrt(2/3)`` for ``add_noise``), a term of noise-free
singular value ``σ`` shows as ``sqrt(σ² + ε²)``, which passes the threshold ``3 ε`` when
``σ > sqrt(8) ε``. A term within a factor 1.5 of that (``1.9 ε < σ < 4.2 ε``) goes either way
from one realisation to the next; such cases are excluded from the pass/fail checks (and
reported by ``RankEstimate.margins``). Seeds are fixed.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from specbasis import add_noise, spectral_basis
from specbasis.errors import EmptyDataError, ShapeError, SpecbasisError
from specbasis.examples import FABUNMI_PAIRS, chain, fabunmi_1988, fabunmi_1988_omega
from specbasis.selection import RankEstimate, estimate_rank, select_coordinates

RMS = np.sqrt(2 / 3)  # rms of add_noise's relative error per unit level
PASS = np.sqrt(8.0)  # noise-free σ / ε above which a term passes 3 ε
AMBIGUOUS = (1.9, 4.2)  # σ / ε within a factor 1.5 of PASS


def normalised_sv(X):
    return np.linalg.svd(X / np.linalg.norm(X, axis=1, keepdims=True), compute_uv=False)


def paper_mobilities(seed, level=0.05):
    system = fabunmi_1988()
    H = system.frf(fabunmi_1988_omega())
    rows, cols = np.array(FABUNMI_PAIRS).T
    return add_noise(H, level, seed)[:, rows, cols].T


# ---------------------------------------------------------------------- the chain's theory

N_MASSES = 10
ETA = 0.05


@pytest.fixture(scope="module")
def uniform_chain():
    return chain(np.ones(N_MASSES), np.ones(N_MASSES), hysteretic=ETA * np.ones(N_MASSES))


def chain_band(system, k, n_lines=300):
    """Half the first natural frequency up to between resonances k and k + 1."""
    wn = system.natural_frequencies()
    return np.linspace(0.5 * wn[0], np.sqrt(wn[k - 1] * wn[k]), n_lines)


def theory_rank(system, omega, drive, eps):
    """Expected rank from the modal split of Eq. (17), and whether it is unambiguous.

    With D = ηK the receptance is Σ_r φ_r φ_rᵀ f / (ω_r²(1 + iη) − ω²). The in-band terms
    count by the singular values of their sum; the out-of-band modes count by the
    singular values of their sum's part outside the in-band row space (the quasi-static
    term first, then its ω² correction, ...).
    """
    wn, phi = system.modes()
    terms = phi[:, :, None] * phi[drive][None, :, None] / (
        wn[None, :, None] ** 2 * (1 + 1j * ETA) - omega[None, None, :] ** 2
    )
    inside = (wn >= omega[0]) & (wn <= omega[-1])
    X_in, X_out = terms[:, inside].sum(axis=1), terms[:, ~inside].sum(axis=1)
    scale = np.linalg.norm(X_in + X_out, axis=1, keepdims=True)
    s_in = np.linalg.svd(X_in / scale, compute_uv=False)
    Q = sla.orth((X_in / scale).conj().T)
    P = X_out / scale - (X_out / scale) @ Q @ Q.conj().T
    s_out = np.linalg.svd(P, compute_uv=False)
    s = np.concatenate([s_in, s_out]) / eps
    expected = int(np.count_nonzero(s_in / eps > PASS) + np.count_nonzero(s_out / eps > PASS))
    clean = not np.any((s > AMBIGUOUS[0]) & (s < AMBIGUOUS[1]))
    return expected, clean, int(np.count_nonzero(inside))


def test_theory_split_agrees_with_the_noise_free_data(uniform_chain):
    # The modal split counts the same terms as the singular values of the whole noise-free X.
    for drive in (0, N_MASSES - 1):
        for k in range(2, 9):
            w = chain_band(uniform_chain, k)
            X0 = uniform_chain.frf(w)[:, :, drive].T
            for level in (0.01, 0.03, 0.05):
                eps = level * RMS
                expected, clean, in_band = theory_rank(uniform_chain, w, drive, eps)
                assert in_band == k
                if clean:
                    assert expected == np.count_nonzero(normalised_sv(X0) > PASS * eps)


def test_shaker_near_the_support_shows_every_mode_plus_one_quasi_static_term(uniform_chain):
    # Shaker at the mass next to the ground: the in-band modes respond weakly and the static
    # residual of the modes above the band is a visible basis function — rank k + 1 at 3 %
    # noise for k = 2..7 (for k = 8 it is within the ambiguity band).
    eps = 0.03 * RMS
    for k in range(2, 8):
        w = chain_band(uniform_chain, k)
        expected, clean, _ = theory_rank(uniform_chain, w, 0, eps)
        assert (expected, clean) == (k + 1, True)
        X0 = uniform_chain.frf(w)[:, :, 0].T
        ranks = [estimate_rank(add_noise(X0, 0.03, 100 * k + s)).rank for s in range(10)]
        assert ranks == [k + 1] * 10


def test_shaker_at_the_free_end_shows_k_modes_and_no_residual(uniform_chain):
    # Shaker at the free end: the static residual stays below 3-5 % noise, rank k. (At 1 %
    # it shows, k + 1; at 5 % the dense top modes of k >= 5 fall below the noise, rank < k.)
    for k, level in ((4, 0.03), (5, 0.03), (3, 0.05), (4, 0.05)):
        w = chain_band(uniform_chain, k)
        expected, clean, _ = theory_rank(uniform_chain, w, N_MASSES - 1, level * RMS)
        assert (expected, clean) == (k, True)
        X0 = uniform_chain.frf(w)[:, :, N_MASSES - 1].T
        ranks = [estimate_rank(add_noise(X0, level, 200 * k + s)).rank for s in range(10)]
        assert ranks == [k] * 10


@pytest.mark.parametrize("method", ["differences", "repeats", "floor"])
def test_chain_rank_matches_theory_over_bands_and_noise(uniform_chain, method):
    # k = 2..8 in-band modes, shaker at either end, 1, 3, 5 % noise, 8 seeds per case, the
    # unambiguous cases only. Fuller runs (200 seeds at 1, 2, 3, 5 %: 28 unambiguous cases)
    # found the expected rank in every realisation with each of the three references.
    n_seeds = 8
    results = []
    for drive in (0, N_MASSES - 1):
        for k in range(2, 9):
            w = chain_band(uniform_chain, k)
            X0 = uniform_chain.frf(w)[:, :, drive].T
            for level in (0.01, 0.03, 0.05):
                # Two repeats: the rank is that of their mean, noise ε / sqrt(2).
                eps = level * RMS / (np.sqrt(2) if method == "repeats" else 1)
                expected, clean, _ = theory_rank(uniform_chain, w, drive, eps)
                if not clean:
                    continue
                hits = 0
                for s in range(n_seeds):
                    seed = 10_000 * drive + 1000 * k + int(level * 100) * 10 + s
                    X = add_noise(X0, level, seed)
                    if method == "repeats":
                        est = estimate_rank(X, repeats=[add_noise(X0, level, seed + 7_777_777)])
                    else:
                        est = estimate_rank(X, method=method)
                    hits += est.rank == expected
                results.append(hits / n_seeds)
    assert len(results) >= 15
    assert min(results) == 1.0, results


# ------------------------------------------------------------------- the paper's example


def test_paper_example_rank_is_two_in_at_least_95_percent_of_seeds():
    # The requirement is >= 95 %; observed 1000 of 1000 seeds with "differences". 200 seeds
    # give the binomial one-sided 99.9 % bound: if the true rate were 0.95, at most ~198.
    ranks = np.array([estimate_rank(paper_mobilities(s)).rank for s in range(200)])
    assert np.mean(ranks == 2) >= 0.95
    assert np.all(ranks == 2)


def test_paper_example_rank_from_two_repeats():
    ranks = [
        estimate_rank(paper_mobilities(s), repeats=[paper_mobilities(5000 + s)]).rank
        for s in range(100)
    ]
    assert np.mean(np.array(ranks) == 2) >= 0.95


def test_paper_example_rank_from_the_noise_floor():
    # The floor needs noise-only coordinates (4 of 6 here); observed 938 of 1000 seeds.
    ranks = np.array([estimate_rank(paper_mobilities(s), method="floor").rank
                      for s in range(200)])
    assert np.mean(ranks == 2) >= 0.88
    assert set(ranks.tolist()) <= {2, 3}


def test_repeat_noise_is_the_rms_difference_over_sqrt2():
    X1, X2 = paper_mobilities(1), paper_mobilities(2)
    est = estimate_rank(X1, repeats=[X2])
    assert est.method == "repeats"
    d = X1 - X2
    mean = (X1 + X2) / 2
    one_repeat = np.linalg.norm(d, axis=1) / np.sqrt(2) / np.linalg.norm(mean, axis=1)
    np.testing.assert_allclose(est.row_noise, one_repeat / np.sqrt(2), rtol=1e-12)
    # add_noise at 5 % has rms 0.05·sqrt(2/3) per value; one row's estimate, weighted by
    # |x|² over 100 peaky lines, scatters by ±25 %, the rms over the six rows much less.
    np.testing.assert_allclose(est.row_noise * np.sqrt(2), 0.05 * RMS, rtol=0.35)
    np.testing.assert_allclose(est.noise * np.sqrt(2), 0.05 * RMS, rtol=0.1)
    # A 3-D stack is the same as X plus repeats.
    same = estimate_rank(np.stack([X1, X2]))
    np.testing.assert_allclose(same.singular_values, est.singular_values)


def test_repeats_judge_each_sensor_by_its_own_noise():
    # One sensor twenty times noisier than the others: whitening by the measured noise keeps
    # it from adding a spurious dynamical function; one noise level for all rows (the
    # difference estimate, a median dominated by the good rows) counts it.
    base = fabunmi_1988().frf(fabunmi_1988_omega())
    rows, cols = np.array(FABUNMI_PAIRS).T
    clean = base[:, rows, cols].T
    rng = np.random.default_rng(3)

    def measure():
        X = add_noise(clean, 0.01, rng)
        X[5] = add_noise(clean[5], 0.2, rng)
        return X

    runs = [measure() for _ in range(3)]
    est = estimate_rank(runs[0], repeats=runs[1:])
    assert est.rank == 2
    assert est.row_noise[5] > 8 * np.median(est.row_noise[:5])
    assert estimate_rank(sum(runs) / 3).rank == 3


def test_floor_can_never_return_full_rank():
    w = np.linspace(0.5, 2.0, 200)
    X = np.vstack([1 / (1 - w**2 + 0.05j), 1 / (2 - w**2 + 0.05j)])
    est = estimate_rank(add_noise(X, 0.01, 0), method="floor")
    assert est.rank < 2  # documented failure mode: no noise-only coordinate
    assert estimate_rank(add_noise(X, 0.01, 0)).rank == 2


def test_rank_estimate_reports_margins():
    est = estimate_rank(paper_mobilities(0))
    assert isinstance(est, RankEstimate)
    assert est.method == "differences"
    np.testing.assert_allclose(est.margins, est.singular_values / est.threshold)
    assert est.margins[1] > 1 > est.margins[2]
    np.testing.assert_allclose(est.threshold, 3 * est.noise)
    assert "rank=2" in repr(est)


def test_estimate_rank_accepts_response_data():
    from specbasis import ResponseData

    s = fabunmi_1988()
    w = np.linspace(0.1, 8.0, 200)
    data = ResponseData.from_frf(add_noise(s.frf(w), 0.01, 0), w)
    assert estimate_rank(data).rank == 3
    twice = [data, ResponseData.from_frf(add_noise(s.frf(w), 0.01, 1), w)]
    assert estimate_rank(twice).method == "repeats"


# ---------------------------------------------------------------------------- errors


def test_rank_errors():
    X = paper_mobilities(0)
    with pytest.raises(SpecbasisError, match="method"):
        estimate_rank(X, method="guess")
    with pytest.raises(SpecbasisError, match="at least 2 measurements"):
        estimate_rank(X, method="repeats")
    with pytest.raises(SpecbasisError, match="identical"):
        estimate_rank(X, repeats=[X.copy()])
    with pytest.raises(ShapeError, match="repeats"):
        estimate_rank(X, repeats=[X[:, :50]])
    with pytest.raises(EmptyDataError, match="repeats"):
        estimate_rank(X, repeats=[])
    with pytest.raises(ShapeError, match="columns"):
        estimate_rank(X[:, :4])
    with pytest.raises(EmptyDataError, match="floor"):
        estimate_rank(X[:, :9])
    assert estimate_rank(X[:, :9], method="floor").method == "floor"
    with pytest.raises(ShapeError, match="X"):
        estimate_rank(np.ones((2, 3, 4, 5)))
    with pytest.raises(ShapeError, match="load_case"):
        estimate_rank(X, load_case=np.zeros(3, dtype=int))
    Z = X.copy()
    Z[2] = 0
    with pytest.raises(SpecbasisError, match="zero"):
        estimate_rank(Z)


# ------------------------------------------------------------------ select_coordinates


def independent_sensors(seed, n_sensors=5, n_lines=400):
    """Responses of a 5-mode structure at generic sensors (rank 5, well conditioned)."""
    rng = np.random.default_rng(seed)
    w = np.linspace(0.5, 6.0, n_lines)
    wn = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    modal = 1 / (wn[:, None] ** 2 * (1 + 0.04j) - w[None, :] ** 2)
    modal /= np.linalg.norm(modal, axis=1, keepdims=True)
    shapes = np.linalg.qr(rng.standard_normal((max(n_sensors, 5), 5)))[0][:n_sensors]
    return shapes @ modal


@pytest.mark.parametrize("method", ["subspace", "pivoted"])
def test_redundant_sensors_are_never_picked_ahead_of_independent_ones(method):
    for seed in range(20):
        X = independent_sensors(seed)
        copy = X[2] * 1.7  # the same response, another gain
        combo = 0.6 * X[0] - 0.8 * X[1]
        rng = np.random.default_rng(100 + seed)
        order = rng.permutation(7)  # shuffle so position does not favour anyone
        Y = add_noise(np.vstack([X, copy, combo])[order], 0.01, seed)
        where = {orig: pos for pos, orig in enumerate(order)}
        copy_pair = {where[2], where[5]}
        triple = {where[0], where[1], where[6]}

        sel = select_coordinates(Y, 5, method=method)
        assert len(set(sel.tolist())) == 5
        assert len(copy_pair & set(sel.tolist())) == 1
        assert len(triple & set(sel.tolist())) == 2
        assert spectral_basis(Y[sel]).rank == 5
        # Asked for all seven, the two redundant ones come last.
        full = select_coordinates(Y, 7, method=method)
        assert spectral_basis(Y[full[:5]]).rank == 5
        # The paper's test judges them in this order: the two come last.
        b = spectral_basis(Y[full], method="sequential")
        assert b.rank == 5 and b.redundant == (5, 6)
        # Judged together, one of each redundant group is left out, whichever.
        j = spectral_basis(Y[full])
        assert j.rank == 5 and len(j.redundant) == 2
        assert len({full[i] for i in j.redundant} & copy_pair) == 1
        assert len({full[i] for i in j.redundant} & triple) == 1


def test_chain_with_r_modes_in_band_gets_full_dynamical_rank(uniform_chain):
    # Shaker at the free end, bands of R = 3..5 modes at noise levels where the theory
    # rank is exactly R: the chosen R of 10 sensors have full dynamical rank in every
    # realisation; taking the first R sensors (next to the support) fails in most.
    fails = []
    for R, level in ((3, 0.05), (4, 0.05), (4, 0.03), (5, 0.03)):
        w = chain_band(uniform_chain, R)
        X0 = uniform_chain.frf(w)[:, :, N_MASSES - 1].T
        assert theory_rank(uniform_chain, w, N_MASSES - 1, level * RMS)[:2] == (R, True)
        pivoted_fails = first_fails = 0
        for s in range(20):
            X = add_noise(X0, level, 300 * R + s)
            sel = select_coordinates(X, R)
            # The paper's sequential test, which depends on the order and the choice.
            seq = {"method": "sequential"}
            assert spectral_basis(X[sel], **seq).rank == R
            assert spectral_basis(X[np.sort(sel)], **seq).rank == R
            pivoted_fails += spectral_basis(X[select_coordinates(X, R, method="pivoted")],
                                            **seq).rank < R
            first_fails += spectral_basis(X[:R], **seq).rank < R
        assert first_fails >= 10
        fails.append(pivoted_fails)
    # The raw-row pivoting, by contrast, falls short in some: [0, 2, 0, 6] of the 20 with
    # one LAPACK build, [0, 1, 0, 9] with another (it breaks near-ties of its pivots by
    # round-off), so only that it fails at all, and not rarely, is asserted.
    assert sum(fails) >= 4


def test_pivot_order_gives_non_increasing_residuals():
    Y = add_noise(independent_sensors(0, n_sensors=8), 0.01, 0)
    for method in ("subspace", "pivoted"):
        sel = select_coordinates(Y, 8, method=method)
        r = spectral_basis(Y[sel]).residuals
        assert np.all(np.diff(r) <= 1e-12)


def test_keep_comes_first_and_the_rest_adds_most():
    X = independent_sensors(1)
    Y = add_noise(np.vstack([X, X[3] * 2.0]), 0.01, 1)  # row 5 copies row 3
    for method in ("subspace", "pivoted"):
        sel = select_coordinates(Y, 5, keep=[5, 0], method=method)
        assert sel[:2].tolist() == [5, 0]
        assert 3 not in sel.tolist()  # its copy is kept
        assert spectral_basis(Y[sel]).rank == 5
        assert select_coordinates(Y, 2, keep=[5, 0], method=method).tolist() == [5, 0]


def test_default_R_is_the_estimated_rank():
    Y = add_noise(np.vstack([independent_sensors(2), independent_sensors(2)[:2] * 3]), 0.01, 2)
    sel = select_coordinates(Y)
    assert len(sel) == estimate_rank(Y).rank == 5


@pytest.mark.parametrize("R", [0, -1, 8, 2.5, True, "3"])
def test_bad_R_raises_naming_R(R):
    Y = add_noise(independent_sensors(0, n_sensors=7), 0.01, 0)
    with pytest.raises(SpecbasisError, match="R:"):
        select_coordinates(Y, R)


def test_R_above_the_number_of_columns_raises():
    Y = add_noise(independent_sensors(0, n_sensors=7, n_lines=5), 0.01, 0)
    with pytest.raises(SpecbasisError, match="R:.*5 columns"):
        select_coordinates(Y, 6)


def test_selection_errors():
    Y = add_noise(independent_sensors(0), 0.01, 0)
    with pytest.raises(SpecbasisError, match="keep"):
        select_coordinates(Y, 2, keep=[0, 1, 2])
    with pytest.raises(SpecbasisError, match="keep"):
        select_coordinates(Y, 3, keep=[0, 0])
    with pytest.raises(SpecbasisError, match="keep"):
        select_coordinates(Y, 3, keep=[9])
    with pytest.raises(SpecbasisError, match="method"):
        select_coordinates(Y, 3, method="best")
    Z = Y.copy()
    Z[1] = 0
    with pytest.raises(SpecbasisError, match="zero"):
        select_coordinates(Z, 3)
    with pytest.raises(ShapeError):
        select_coordinates(np.ones(5), 1)
