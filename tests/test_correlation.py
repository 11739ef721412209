"""Test–analysis correlation: the MAC, one-to-one pairing, and reduced against full models.

Truths: shapes built with known inner products, a known permutation of modes, SEREP
(exact at its modes, so MAC 1 and no frequency error) and Guyan (exact only at 0 rad/s).
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from specbasis import FRFData, ShapeError, SpecbasisError, System, condense
from specbasis.cli import main
from specbasis.correlation import (
    DEFAULT_THRESHOLD,
    ModeCorrelation,
    correlate,
    correlate_shapes,
    mac,
    pair_modes,
)
from specbasis.examples import beam_translations, clamped_beam
from specbasis.io import write_frf, write_matrix
from specbasis.io.model import write_model

N_EL = 40
BEAM = clamped_beam(N_EL)
# Eight translations, every fifth node out to the tip.
RETAINED = beam_translations(N_EL)[4::5]


def reduced(method: str) -> System:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # OvertruncationWarning etc. are not the point here
        return condense(BEAM.M, BEAM.K, RETAINED, method=method)


def random_shapes(R: int, m: int, seed: int, complex_: bool = False) -> np.ndarray:
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((R, m))
    return A + 1j * rng.standard_normal((R, m)) if complex_ else A


# --------------------------------------------------------------------------- the MAC


def test_mac_of_plainly_orthogonal_shapes_with_themselves_is_the_identity():
    Q, _ = np.linalg.qr(random_shapes(12, 5, 1))
    np.testing.assert_allclose(mac(Q), np.eye(5), atol=1e-15)


@pytest.mark.parametrize("complex_", [False, True])
def test_mac_of_any_set_with_itself_has_a_unit_diagonal_and_is_symmetric(complex_):
    phi = random_shapes(9, 6, 2, complex_)
    table = mac(phi)
    np.testing.assert_allclose(np.diag(table), 1.0, rtol=1e-14)
    np.testing.assert_allclose(table, table.T, rtol=1e-14)
    assert table.min() >= 0 and table.max() <= 1


def test_mac_is_not_mass_weighted():
    # Mass-orthonormal modes are not orthogonal in the plain inner product.
    _, psi = System(np.diag([1.0, 4.0]), np.array([[3.0, -1.0], [-1.0, 2.0]])).modes()
    assert psi[:, 0] @ np.diag([1.0, 4.0]) @ psi[:, 1] == pytest.approx(0.0, abs=1e-14)
    assert mac(psi)[0, 1] == pytest.approx(0.072, abs=1e-6)  # not 0


def test_mac_is_blind_to_the_scale_and_the_complex_phase_of_each_shape():
    a = random_shapes(7, 4, 3, complex_=True)
    b = random_shapes(7, 3, 4, complex_=True)
    factors = np.array([2.5, -0.1, 3e4j, np.exp(1.2j)])
    np.testing.assert_allclose(mac(a * factors, b * factors[:3]), mac(a, b), rtol=1e-12)


def test_mac_of_one_pair_by_its_definition():
    a, b = random_shapes(5, 1, 5, True)[:, 0], random_shapes(5, 1, 6, True)[:, 0]
    expected = abs(np.vdot(a, b)) ** 2 / (np.vdot(a, a).real * np.vdot(b, b).real)
    assert mac(a, b)[0, 0] == pytest.approx(expected, rel=1e-13)


def test_mac_refuses_shapes_at_different_coordinates_and_zero_shapes():
    with pytest.raises(ShapeError, match="phi_b: has 4 coordinates but phi_a has 5"):
        mac(np.ones((5, 2)), np.ones((4, 2)))
    with pytest.raises(ShapeError, match="phi_a: mode 1 .* is all zero"):
        mac(np.array([[1.0, 0.0], [2.0, 0.0]]))


# --------------------------------------------------------------------------- pairing


def test_pairing_recovers_a_known_permutation_of_swapped_modes():
    Q, _ = np.linalg.qr(random_shapes(10, 6, 7))
    perm = np.array([1, 0, 2, 4, 3, 5])  # two swapped pairs, as close modes swap in a model
    rng = np.random.default_rng(8)
    model = Q[:, perm] * rng.uniform(0.5, 2.0, 6) + 0.02 * rng.standard_normal((10, 6))
    w_ref = np.array([10.0, 11.0, 20.0, 30.0, 30.5, 40.0])
    w_model = w_ref[perm] * 1.01
    c = pair_modes(model, Q, w_model, w_ref)
    assert isinstance(c, ModeCorrelation) and c.n_pairs == 6
    # Sorted by reference mode: reference j is model mode perm^-1[j].
    np.testing.assert_array_equal(c.pairs[:, 1], np.arange(6))
    np.testing.assert_array_equal(perm[c.pairs[:, 0]], np.arange(6))
    np.testing.assert_allclose(c.frequency_error, 0.01, rtol=1e-12)
    assert c.pair_mac.min() > 0.99 and c.unpaired_model == c.unpaired_reference == ()


def test_pairing_is_one_to_one_where_the_largest_mac_is_not():
    # Both model modes look most like reference 0; one-to-one gives the second to 1.
    ref = np.array([[1.0, 0.0], [0.0, 1.0]])
    model = np.array([[1.0, 1.0], [0.2, 0.9]])
    assert (mac(model, ref).argmax(axis=1) == 0).all()
    c = pair_modes(model, ref, threshold=0.0)
    assert c.pairs.tolist() == [[0, 0], [1, 1]]


def test_modes_under_the_threshold_stay_unpaired():
    Q, _ = np.linalg.qr(random_shapes(8, 5, 9))
    model = Q[:, [0, 1, 2]].copy()
    model[:, 2] = Q[:, 2] + 1.3 * Q[:, 4]  # MAC with mode 2 is 1/(1+1.69) = 0.37
    c = pair_modes(model, Q[:, :4], threshold=DEFAULT_THRESHOLD)
    assert c.pairs.tolist() == [[0, 0], [1, 1]]
    assert c.unpaired_model == (2,) and c.unpaired_reference == (2, 3)
    assert c.frequency_error is None
    assert pair_modes(model, Q[:, :4], threshold=0.3).n_pairs == 3


def test_rigid_body_pairs_have_zero_frequency_error_and_json_has_no_infinity():
    phi = np.eye(3)
    c = pair_modes(phi, phi, [0.0, 5.0, 6.0], [0.0, 0.0, 6.0])
    assert c.frequency_error.tolist() == [0.0, np.inf, 0.0]
    d = json.loads(json.dumps(c.to_dict()))
    assert d["pairs"][1]["frequency_error"] is None
    assert d["mac"] == np.eye(3).tolist() and d["threshold"] == DEFAULT_THRESHOLD


@pytest.mark.parametrize("threshold", [-0.1, 1.5, float("nan")])
def test_a_threshold_outside_0_1_is_refused(threshold):
    with pytest.raises(SpecbasisError, match="threshold"):
        pair_modes(np.eye(2), np.eye(2), threshold=threshold)


def test_frequencies_must_have_one_per_mode():
    with pytest.raises(ShapeError, match="reference_omega: has 2 frequencies but there are 3"):
        pair_modes(np.eye(3), np.eye(3), reference_omega=[1.0, 2.0])


# --------------------------------------------------------------------------- reduced models


def test_a_serep_model_correlates_exactly_with_the_full_model_at_the_retained_coordinates():
    c = correlate(reduced("serep"), BEAM)  # retained recorded by condense
    assert c.n_pairs == RETAINED.size
    np.testing.assert_array_equal(c.pairs, np.column_stack([np.arange(8), np.arange(8)]))
    np.testing.assert_allclose(c.pair_mac, 1.0, atol=1e-10)
    # Zero to the rounding of the full beam's eigensolution (cond 1.5e8: measured 1e-8).
    np.testing.assert_allclose(c.frequency_error, 0.0, atol=1e-7)


def test_a_guyan_model_correlates_less_at_its_higher_modes():
    serep, guyan = correlate(reduced("serep"), BEAM), correlate(reduced("guyan"), BEAM)
    assert guyan.n_pairs == 8
    # Guyan is a Rayleigh-Ritz model: its frequencies bound the full model's from above,
    # and its static shapes are exact only at 0 rad/s. Measured: 3.5e-6 at mode 1,
    # 5.6e-2 at mode 7; MAC 1 - 2e-9 at mode 1, 0.975 at mode 8.
    err = guyan.frequency_error
    assert (err > 0).all() and err[0] < 1e-5 and err[-2:].min() > 1e-2
    assert 1 - guyan.pair_mac[0] < 1e-6 and guyan.pair_mac[-1] < 0.99
    assert guyan.pair_mac[-1] < serep.pair_mac[-1]
    assert np.abs(err).max() > 1e4 * np.abs(serep.frequency_error).max()


def test_correlate_takes_the_retained_coordinates_of_an_unrecorded_model():
    r = reduced("serep")
    bare = System(r.M, r.K)
    with pytest.raises(SpecbasisError, match="retained: is required"):
        correlate(bare, BEAM)
    np.testing.assert_allclose(correlate(bare, BEAM, RETAINED).pair_mac, 1.0, atol=1e-10)
    with pytest.raises(ShapeError, match="retained: has 3 coordinates but the model has 8"):
        correlate(bare, BEAM, RETAINED[:3])


def test_more_full_model_modes_than_the_reduced_model_has():
    c = correlate(reduced("serep"), BEAM, n_modes=12)
    assert c.mac.shape == (8, 12) and c.n_pairs == 8
    assert c.unpaired_reference == (8, 9, 10, 11)


def test_a_large_sparse_full_model_is_correlated_through_the_sparse_eigensolver():
    full = clamped_beam(1100, sparse=True)  # 2,200 DOFs
    t = beam_translations(1100)[109::110]
    r = condense(full.M, full.K, t, method="serep")
    c = correlate(r, full)
    assert c.n_pairs == t.size and c.pair_mac.min() > 1 - 1e-8


def test_measured_shapes_with_arbitrary_phase_and_order():
    wn, psi = BEAM.modes(n=6)
    order = [2, 0, 1, 5, 3, 4]
    rng = np.random.default_rng(11)
    shapes = psi[RETAINED][:, order] * np.exp(1j * rng.uniform(0, 6, 6))
    shapes += 1e-3 * np.abs(shapes).max() * rng.standard_normal(shapes.shape)
    c = correlate_shapes(BEAM, shapes, RETAINED, wn[order] * 1.02)
    # Model mode order[j] pairs with measured column j.
    assert c.pairs[:, 0].tolist() == order and c.pair_mac.min() > 0.999
    # The model's frequencies come from another eigensolve (12 modes, the measured 6): this
    # beam's cond(M^-1 K) = 7.4e8 leaves its lowest frequency determined to eps cond / 2 =
    # 8e-8 relative (solvers differed by 2.9e-8), so the ratio is compared to 2e-7.
    np.testing.assert_allclose(c.frequency_error, 1 / 1.02 - 1, rtol=0, atol=2e-7)
    with pytest.raises(ShapeError, match="shapes: has 8 rows but the model has n = 80"):
        correlate_shapes(BEAM, shapes)


# --------------------------------------------------------------------------- plot


def test_the_mac_plot_shows_the_matrix_and_outlines_the_pairs():
    from specbasis.plots_correlation import plot_mac

    c = correlate(reduced("guyan"), BEAM)
    fig = plot_mac(c.mac, pairs=c.pairs)
    ax = fig.axes[0]
    np.testing.assert_array_equal(ax.images[0].get_array(), c.mac)
    assert len(ax.patches) == c.n_pairs
    with pytest.raises(ShapeError, match="pairs"):
        plot_mac(c.mac, pairs=[[8, 0]])


# --------------------------------------------------------------------------- command line


def _run(capsys, *argv):
    rc = main([str(a) for a in argv])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


@pytest.fixture(scope="module")
def cli_files(tmp_path_factory):
    """A Guyan model of the beam, FRFs of it at its 8 coordinates, the full model's files."""
    d = tmp_path_factory.mktemp("corr")
    model = reduced("guyan")
    w = np.linspace(1.0, 400.0, 300)
    D = 0.02 * model.K
    labels = [f"{k + 1}:+Z" for k in range(RETAINED.size)]
    H = System(model.M, model.K, D=D).frf(w)
    return {
        "dir": d, "model": model, "labels": labels,
        "frf": write_frf(d / "t.uff", FRFData(H, w, "receptance", labels, labels),
                         binary=True),
        "npz": write_model(d / "guyan.npz", System(model.M, model.K, D=D,
                                                   retained=model.retained)),
        "M": write_matrix(d / "M.npy", BEAM.M), "K": write_matrix(d / "K.npy", BEAM.K),
    }


def test_cli_validate_prints_and_jsons_the_paired_modes(cli_files, capsys):
    f = cli_files
    argv = ["validate", f["frf"], "--model", f["npz"], "--full-mass", f["M"],
            "--full-stiffness", f["K"]]
    rc, out, err = _run(capsys, *argv)
    assert rc == 0, err
    assert "mode correlation with the full model (8 retained coordinates): 8 pairs" in out
    assert "MAC" in out and "f reference (Hz)" in out
    rc, out, err = _run(capsys, *argv, "--json")
    r = json.loads(out)
    expected = correlate(f["model"], BEAM)
    np.testing.assert_allclose(r["mac"], expected.mac, rtol=1e-10)
    assert [[p["model"], p["reference"]] for p in r["pairs"]] == expected.pairs.tolist()
    np.testing.assert_allclose([p["frequency_error"] for p in r["pairs"]],
                               expected.frequency_error, rtol=1e-8)
    assert r["correlated_with"]["retained"] == RETAINED.tolist()
    assert r["overall_error"] < 1e-9  # and the FRF validation is still there


def test_cli_validate_report_has_the_mac_matrix(cli_files, capsys):
    f = cli_files
    page = f["dir"] / "v.html"
    rc, _, err = _run(capsys, "validate", f["frf"], "--model", f["npz"], "--full-mass", f["M"],
                      "--full-stiffness", f["K"], "--report", page, "--quiet")
    assert rc == 0, err
    html = page.read_text()
    assert "Mode correlation (MAC)" in html and "paired modes outlined" in html
    assert html.count("data:image/png;base64") == 2  # overlays and the MAC matrix


def test_cli_validate_against_measured_mode_shapes(cli_files, capsys):
    f = cli_files
    wn, psi = BEAM.modes(n=5)
    rows = [3, 0, 6]  # three of the eight measured coordinates, by label, out of order
    path = f["dir"] / "modes.npz"
    np.savez(path, shapes=psi[RETAINED[rows]], frequency_hz=wn / (2 * np.pi),
             labels=np.array([f["labels"][i] for i in rows]))
    rc, out, err = _run(capsys, "validate", f["frf"], "--model", f["npz"], "--modes", path,
                        "--json", "--mac-threshold", "0.9")
    assert rc == 0, err
    r = json.loads(out)
    assert r["correlated_with"]["coordinates"] == [f["labels"][i] for i in rows]
    assert np.asarray(r["mac"]).shape == (8, 5) and r["mac_threshold"] == 0.9
    # Three coordinates tell three modes apart at most: the lowest three pair.
    first = [(p["model"], p["reference"]) for p in r["pairs"]][:2]
    assert first == [(0, 0), (1, 1)]


def test_cli_validate_refuses_a_modes_file_claiming_terabytes(cli_files, capsys):
    import io
    import zipfile

    f = cli_files
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {"descr": "<f8", "fortran_order": False, "shape": (10**7, 10**6)})
    path = f["dir"] / "huge_modes.npz"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("shapes", header.getvalue() + bytes(16))  # no '.npy': read all the same
    rc, _, err = _run(capsys, "validate", f["frf"], "--model", f["npz"], "--modes", path)
    assert rc == 2 and err.count("\n") == 1, err
    assert "--modes: " in err and "array 'shapes' claims 80,000,000,000,000 bytes" in err


@pytest.mark.parametrize(("extra", "message"), [
    (["--full-mass", "{M}"], "--full-mass: needs --full-stiffness"),
    (["--retained", "1,2"], "--retained: goes with --full-mass"),
    (["--n-modes", "3"], "--n-modes: goes with"),
    (["--full-mass", "{M}", "--full-stiffness", "{K}", "--modes", "{M}"], "exclude each other"),
    (["--full-mass", "{M}", "--full-stiffness", "{K}", "--mac-threshold", "2"],
     "--mac-threshold: expected a MAC in"),
])
def test_cli_validate_correlation_option_errors(cli_files, capsys, extra, message):
    f = cli_files
    extra = [a.format(M=f["M"], K=f["K"]) for a in extra]
    rc, _, err = _run(capsys, "validate", f["frf"], "--model", f["npz"], *extra)
    assert rc == 2 and message in err


def test_cli_validate_needs_retained_for_a_model_that_does_not_record_it(cli_files, capsys):
    f = cli_files
    m = f["model"]
    path = write_model(f["dir"] / "bare.npz", System(m.M, m.K))
    argv = ["validate", f["frf"], "--model", path, "--full-mass", f["M"], "--full-stiffness",
            f["K"], "--json"]
    rc, _, err = _run(capsys, *argv)
    assert rc == 2 and "--retained: is required" in err
    rc, out, err = _run(capsys, *argv, "--retained", ",".join(map(str, RETAINED)))
    assert rc == 0, err
    assert len(json.loads(out)["pairs"]) == 8
