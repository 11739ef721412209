"""Isolated spikes in responses: found where they are, not at resonances, at any scale."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

import specbasis
from specbasis import FRFData, ResponseData, SpikeWarning, spectral_basis
from specbasis.cli import main
from specbasis.errors import SpecbasisError
from specbasis.examples import fabunmi_1988, random_system
from specbasis.spikes import REFUSE_FACTOR, SPIKE_FACTOR, check_frf_spikes, find_spikes

SYS = random_system(4, rng=3, damping="viscous")
W = np.linspace(0.3, 6.0, 120)
H = SYS.frf(W)
DATA = ResponseData.from_frf(H, W)
LABELS = ["1:+Z", "2:+Z", "3:+Z", "4:+Z"]
BEAM = Path(__file__).resolve().parents[1] / "data" / "beam-accelerance"


def _spiked(factor, where=(60, 2, 1)):
    """H with one value made ``factor`` times the largest of the lines beside it."""
    f, i, j = where
    out = H.copy()
    beside = np.abs(H[[f - 2, f - 1, f + 1, f + 2], i, j]).max()
    out[f, i, j] = factor * beside * np.exp(1j * np.angle(H[f, i, j]))
    return out


def test_a_spike_is_found_at_its_frfs_line_with_its_factor():
    Hs = _spiked(5e3)
    with pytest.warns(SpikeWarning, match=r"coordinate 2, load case 1") as record:
        data = ResponseData.from_frf(Hs, W)
    (spike,) = record[0].message.spikes
    # from_frf lays out column j*n_freq + f for line f of load case j.
    assert (spike.row, spike.column, spike.load_case, spike.line) == (2, 1 * W.size + 60, 1, 60)
    np.testing.assert_allclose(spike.factor, 5e3, rtol=1e-12)
    assert find_spikes(data.X, data.load_case, data.omega) == [spike]


def test_clean_frfs_and_the_measured_beam_hold_no_spike():
    assert find_spikes(DATA.X, DATA.load_case, DATA.omega) == []
    paper = fabunmi_1988().frf(np.linspace(0.1, 3.0, 100))
    assert find_spikes(np.moveaxis(paper, 0, -1).reshape(3, -1)) == []
    beam = np.array([np.genfromtxt(BEAM / f"meas_point_{j}.txt", dtype=complex)[1:]
                     for j in (1, 2, 3)])
    assert find_spikes(beam) == []


def test_a_resonance_sampled_at_its_peak_is_not_a_spike():
    # Damping so light (zeta ~ 1e-7) that the line on the resonance stands far more than
    # SPIKE_FACTOR above its neighbours -- in every response, which a spike is not.
    M, K = np.diag([1.0, 2.0]), np.array([[3.0, -1.0], [-1.0, 1.0]])
    lam, _ = np.linalg.eig(np.linalg.solve(M, K))
    wn = np.sqrt(np.sort(lam.real))
    w = np.sort(np.r_[np.linspace(0.2, 2.5, 60), wn[0]])
    sys = specbasis.System(M, K, C=1e-7 * K)
    X = np.moveaxis(sys.frf(w), 0, -1).reshape(2, -1)
    lc = np.repeat([0, 1], w.size)
    k = int(np.searchsorted(w, wn[0]))
    a = np.abs(X[:, k])
    beside = np.abs(X[:, [k - 2, k - 1, k + 1, k + 2]]).max(axis=1)
    assert (a / beside > SPIKE_FACTOR).all()  # the rule has something to decide
    assert (a / beside < REFUSE_FACTOR).all()
    assert find_spikes(X, lc) == []
    # The same line in one response only is a spike.
    X1 = X.copy()
    X1[1, k] = X[1, k + 1]
    X1[0, k + w.size] = X[0, k + w.size + 1]
    X1[1, k + w.size] = X[1, k + w.size + 1]
    assert [(s.row, s.column) for s in find_spikes(X1, lc)] == [(0, k)]


def test_an_undamped_model_at_its_natural_frequency_is_not_refused():
    # Every response stands ~1e15 above its neighbours there: a resonance, not a spike.
    M, K = np.diag([1.0, 2.0]), np.array([[3.0, -1.0], [-1.0, 1.0]])
    wn = np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real))
    w = np.sort(np.r_[np.linspace(0.2, 2.5, 60), wn[1] * (1 + 1e-12)])
    H = specbasis.System(M, K).frf(w)
    k = int(np.searchsorted(w, wn[1]))
    assert np.abs(H[k]).min() > REFUSE_FACTOR * np.abs(H[[k - 1, k + 1]]).max()
    with warnings.catch_warnings():
        warnings.simplefilter("error", SpikeWarning)
        ResponseData.from_frf(H, w)


def test_lines_of_different_load_cases_are_not_neighbours():
    # Load case 1 holds one line, its first response at 1e9 times load case 0's last;
    # beside load case 0's last lines it would be a spike, but no window straddles two
    # load cases.
    n = W.size
    X = np.hstack([DATA.X[:, :n], DATA.X[:, n - 1:n]])
    X[0, n] *= 1e9
    lc = np.r_[np.zeros(n, dtype=int), 1]
    assert find_spikes(X, lc) == []
    assert {s.column for s in find_spikes(X)} == {n}  # as one load case it is


@pytest.mark.parametrize("scale", [1e-250, 1e-150, 1.0, 1e150, 1e250])
def test_spikes_do_not_depend_on_the_units(scale):
    Hs = _spiked(2e4)
    X = np.moveaxis(Hs, 0, -1).reshape(4, -1)
    lc = np.repeat(np.arange(4), W.size)
    ref = find_spikes(X, lc)
    got = find_spikes(X * scale, lc)
    assert [(s.row, s.column) for s in got] == [(s.row, s.column) for s in ref] != []
    np.testing.assert_allclose([s.factor for s in got], [s.factor for s in ref], rtol=1e-12)


def test_a_value_no_structure_gives_is_refused_by_the_computations():
    Hs = _spiked(1e9)
    with pytest.raises(SpecbasisError, match=r"no structure's response peaks like that"):
        ResponseData.from_frf(Hs, W)
    X = np.moveaxis(Hs, 0, -1).reshape(4, -1)
    with pytest.raises(SpecbasisError, match=r"X\[2, 180\]"):
        spectral_basis(X)
    # Read from a file it is only warned about: the user can still look at it.
    with pytest.warns(SpikeWarning, match=r"response 3:\+Z, reference 2:\+Z, line 61 of 120"):
        check_frf_spikes(Hs, W, LABELS, LABELS, refuse=False)


def test_reading_warns_naming_the_frf_and_the_command_line_says_it_once(tmp_path, capsys):
    path = specbasis.write_frf(tmp_path / "spiky.uff",
                               FRFData(_spiked(3e3), W, "receptance", LABELS, LABELS),
                               binary=True)
    with pytest.warns(SpikeWarning, match=r"response 3:\+Z, reference 2:\+Z, line 61 of 120 "
                                          r"\(0\.\d+ Hz\)"):
        specbasis.read_frf(path)
    specbasis.io.write_matrix(tmp_path / "M.npy", SYS.M)
    specbasis.io.write_matrix(tmp_path / "K.npy", SYS.K)
    for argv in (["basis", str(path)],
                 ["identify", "damping", str(path), "--mass", str(tmp_path / "M.npy"),
                  "--stiffness", str(tmp_path / "K.npy"), "--out", str(tmp_path / "C.npy"),
                  "--no-refine"]):
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # nothing may escape the command's own report
            assert main([*argv, "--json"]) == 0
        found = [w for w in json.loads(capsys.readouterr().out)["warnings"]
                 if w.startswith("SpikeWarning")]
        assert len(found) == 1, found
        assert "response 3:+Z, reference 2:+Z" in found[0]


def test_a_spike_outside_the_band_is_not_reported(tmp_path, capsys):
    path = specbasis.write_frf(tmp_path / "spiky.uff",
                               FRFData(_spiked(1e9), W, "receptance", LABELS, LABELS),
                               binary=True)
    band = f"{W[0]}:{W[50]}"
    assert main(["basis", str(path), "--band", band, "--json"]) == 0
    assert not any(w.startswith("SpikeWarning")
                   for w in json.loads(capsys.readouterr().out)["warnings"])
    assert main(["basis", str(path)]) == 2
    assert "isolated spike" in capsys.readouterr().err


def test_the_warning_points_at_the_callers_line_whatever_the_route(tmp_path):
    # ResponseData is built directly, by from_frf and by to_response_data: each a different
    # depth below the user's line (the dataclass __init__ pointed the warning at "<string>").
    Hs = _spiked(5e3)
    path = specbasis.write_frf(tmp_path / "s.npz", FRFData(Hs, W, "receptance", LABELS, LABELS))
    X = np.moveaxis(Hs, 0, -1).reshape(4, -1)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", SpikeWarning)
        ResponseData.from_frf(Hs, W)
        ResponseData(X, np.ones_like(X), np.tile(W, 4))
        spectral_basis(X)
        specbasis.read_frf(path).to_response_data()
    assert len(caught) == 5
    assert {c.filename for c in caught} == {__file__}
