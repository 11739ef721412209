"""Eq. (19) before the expensive work, and the way out at the dynamical coordinates.

The systems are non-unique under any rank test: a 30-mass chain observed at all 30
masses with 5 modes in its band and 2 references has (noise-free) numerical rank 9
(5 modes plus residual terms of the modes above), far below R = 30. The control is
unique whatever the test: every mode in band, every coordinate driven.
"""

import json
import warnings

import numpy as np
import pytest

import specbasis.identification as identification
from specbasis import (
    NonUniqueWarning,
    ResponseData,
    SpecbasisError,
    add_noise,
    identify_damping,
)
from specbasis.examples import chain, random_system

N_MASSES, IN_BAND, REFERENCES = 30, 5, (29, 10)


@pytest.fixture(scope="module")
def long_chain():
    s = chain(np.ones(N_MASSES), 1e4 * np.ones(N_MASSES), viscous=np.full(N_MASSES, 2.0))
    wn = s.natural_frequencies()
    w = np.linspace(0.5 * wn[0], 0.5 * (wn[IN_BAND - 1] + wn[IN_BAND]), 600)
    H = add_noise(s.frf(w)[:, :, list(REFERENCES)], 0.02, rng=1)
    return s, ResponseData.from_frf(H, w, inputs=list(REFERENCES))


def _no_refinement(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("the refinement ran on a non-unique problem")

    for name in ("fit_output_error", "screened_fit", "modal_fit", "covariance_at"):
        monkeypatch.setattr(identification, name, refuse)


def test_eq19_a_rank_below_R_answers_non_unique_without_refining(long_chain, monkeypatch):
    s, data = long_chain
    _no_refinement(monkeypatch)
    with pytest.warns(NonUniqueWarning, match="below the model order R = 30"):
        r = identify_damping(data, s.M, s.K, full_output=True)
    assert r.verdict == "non-unique" and r.basis.rank < N_MASSES
    text = " ".join(r.reasons)
    assert f"support {r.basis.rank} degree" in text and "R = 30" in text
    assert "Eq. (19)" in text and 'coordinates="auto"' in text
    assert r.iterations == 0 and r.estimator == "column-norm" and r.matrix.shape == (30, 30)
    # The linear estimate's own misfit is reported, and nothing claims model error.
    assert np.isfinite(r.frf_error) and "do not describe" not in text
    assert r.to_dict()["verdict"] == "non-unique"


def test_eq19_without_full_output_the_linear_matrix_comes_with_the_warning(long_chain,
                                                                           monkeypatch):
    s, data = long_chain
    _no_refinement(monkeypatch)
    with pytest.warns(NonUniqueWarning):
        C = identify_damping(data, s.M, s.K)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        linear = identify_damping(data, s.M, s.K, refine=False)
    np.testing.assert_array_equal(C, linear)


def test_a_unique_problem_is_still_refined():
    s = random_system(6, rng=4)
    w = np.linspace(0.3, 6.0, 400)  # random_system's modes lie in 0.5-5 rad/s: all in band
    data = ResponseData.from_frf(add_noise(s.frf(w), 0.01, rng=5), w)
    with warnings.catch_warnings():
        warnings.simplefilter("error", NonUniqueWarning)
        r = identify_damping(data, s.M, s.K, full_output=True, noise=0.01)
    assert r.basis.rank == 6 and r.verdict == "consistent" and r.iterations > 0
    assert r.coordinates is None and r.condensation is None


def test_auto_coordinates_keep_the_driven_ones_and_the_band_modes(long_chain):
    s, data = long_chain
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = identify_damping(data, s.M, s.K, full_output=True, refine=False,
                             coordinates="auto")
    kept = r.coordinates
    assert set(REFERENCES) <= set(kept) and list(kept) == sorted(kept)
    # At least N1 = 5 (the modes in band, Eq. 19) and the chosen rows are of full rank.
    assert len(kept) >= IN_BAND and r.basis.rank == len(kept) == r.matrix.shape[0]
    assert r.verdict != "non-unique" and r.condensation == "serep"
    # SEREP keeps the lowest len(kept) modes exactly: what the band misses is the
    # residual of the 25 modes above (about 1 % here), well under 5 %.
    assert 0 < r.condensation_error < 0.05
    assert "band FRF error of the condensation" in r.reasons[-1]
    wn = s.natural_frequencies()[:IN_BAND]
    np.testing.assert_allclose(r.modal.natural_frequencies[:IN_BAND], wn, rtol=1e-3)
    d = r.to_dict()
    assert d["coordinates"] == list(kept) and d["condensation"] == "serep"


@pytest.mark.slow
def test_auto_coordinates_give_the_in_band_damping_ratios(long_chain):
    s, data = long_chain
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = identify_damping(data, s.M, s.K, full_output=True, coordinates="auto")
    truth = s.damped_modes().damping_ratios[:IN_BAND]
    # zeta 0.05-0.46 % at 2 % noise over 600 lines: about 30 lines per mode inside the
    # half-power band of the lightest; measured within 5 % (mode 1), 0.5 % for the others.
    np.testing.assert_allclose(r.damping_ratios[:IN_BAND], truth, rtol=0.1)


def test_given_coordinates_must_hold_the_driven_ones(long_chain):
    s, data = long_chain
    with pytest.raises(SpecbasisError, match=r"forces act at coordinate\(s\) \[10\]"):
        identify_damping(data, s.M, s.K, coordinates=[0, 5, 15, 22, 29])
    with pytest.raises(SpecbasisError, match="condensation"):
        identify_damping(data, s.M, s.K, coordinates="auto", condensation="nope")
    with pytest.raises(SpecbasisError, match="elements"):
        identify_damping(data, s.M, s.K, coordinates="auto", elements=[np.eye(30)])


def test_cli_identify_damping_at_auto_coordinates_names_them(long_chain, tmp_path, capsys):
    from specbasis.cli import main
    from specbasis.io import FRFData, read_matrix, write_frf, write_matrix

    s, data = long_chain
    labels = [f"{k + 1}:+X" for k in range(N_MASSES)]
    H = np.stack([data.X[:, data.load_case == j] for j in range(len(REFERENCES))], axis=2)
    w = data.omega[data.load_case == 0]
    frf = FRFData(np.moveaxis(H, 1, 0), w, "receptance", labels,
                  [labels[i] for i in REFERENCES])
    path = write_frf(tmp_path / "chain.uff", frf, binary=True)
    Mf, Kf = write_matrix(tmp_path / "M.mtx", s.M), write_matrix(tmp_path / "K.mtx", s.K)
    out = tmp_path / "C.npz"
    rc = main([str(a) for a in ("identify", "damping", path, "--mass", Mf, "--stiffness", Kf,
                                "--out", out, "--no-refine", "--coordinates", "auto",
                                "--json")])
    r = json.loads(capsys.readouterr().out)
    assert rc == 0 and r["condensation"] == "serep" and 0 < r["condensation_error"] < 0.05
    kept = r["coordinates"]
    assert {labels[i] for i in REFERENCES} <= set(kept) and r["labels"] == kept
    C, saved = read_matrix(out, with_labels=True)
    assert C.shape == (len(kept), len(kept)) and list(saved) == kept


def test_every_mode_in_band_sends_a_rank_deficit_to_the_fit(monkeypatch):
    # An 8-mass chain driven at its free end, all 8 modes in band, zeta 0.1-30 %: the
    # most damped mode's term falls under the joint test's edge at 2 % noise (rank 7 of
    # 8), yet every mode responds in the band, so the fit's information judges, not the
    # rank: the early answer must not be taken.
    import scipy.linalg as sla

    from specbasis import System, spectral_basis
    from specbasis.nonunique import every_mode_in_band

    rng = np.random.default_rng(0)
    s = chain(rng.uniform(0.5, 1.5, 8), rng.uniform(0.5, 1.5, 8) * 1e4)
    lam, Phi = sla.eigh(s.K, s.M)
    wn = np.sqrt(lam)
    zeta = np.geomspace(1e-3, 0.3, 8)
    rng.shuffle(zeta)
    C = s.M @ Phi @ np.diag(2 * zeta * wn) @ Phi.T @ s.M
    damped = System(s.M, s.K, C=(C + C.T) / 2)
    w = np.linspace(0.7 * wn[0], 1.1 * wn[-1], 600)
    H = add_noise(damped.frf(w)[:, :, [7]], 0.02, rng=1)
    data = ResponseData.from_frf(H, w, inputs=[7])
    assert spectral_basis(data.X, load_case=data.load_case).rank == 7
    assert every_mode_in_band((wn, None), w, 8)
    assert not every_mode_in_band((wn, None), w[w < wn[-1]], 8)
    assert not every_mode_in_band(None, w, 8)

    def refuse(*args, **kwargs):
        raise AssertionError("the early answer was taken")

    monkeypatch.setattr(identification, "answer_at_once", refuse)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = identify_damping(data, s.M, s.K, full_output=True)
    assert r.verdict in ("consistent", "non-unique") and r.estimator.startswith("refined")


def test_responses_that_show_no_mode_are_answered_at_once_even_with_every_mode_in_band(
        monkeypatch):
    # Random responses for a model whose 6 modes all lie in the band: the rank test finds
    # nothing above the noise (rank 0 < R / 2), so no fit is tried.
    system = random_system(6, rng=0)
    rng = np.random.default_rng(0)
    shape = (6, 400)
    X = rng.standard_normal(shape) + 1j * rng.standard_normal(shape)
    F = rng.standard_normal(shape) + 1j * rng.standard_normal(shape)
    data = ResponseData(X, F, np.linspace(0.4, 6.0, 400))
    _no_refinement(monkeypatch)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = identify_damping(data, system.M, system.K, full_output=True)
    assert r.verdict == "non-unique" and r.basis.rank < 3
