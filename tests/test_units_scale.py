"""Data in any units, end to end: the same answers from 1e-310 (subnormal) to 1e300.

The property tests (test_properties.py) cover the basis and the identification; these
cover what surrounds them: the choice of coordinates, the validation metrics, the
Moore–Penrose check, and the command line on files written in such units.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

import specbasis
from specbasis import FRFData, ResponseData, select_coordinates, spectral_basis, validate
from specbasis.cli import main
from specbasis.errors import NonFiniteError
from specbasis.examples import random_system

SYS = random_system(3, rng=0, damping="viscous")
W = np.linspace(0.3, 6.0, 200)
H = specbasis.add_noise(SYS.frf(W), 0.01, rng=0)
X = ResponseData.from_frf(H, W).X
LABELS = ["1:+X", "2:+X", "3:+X"]
SCALES = [1e-310, 1e-300, 1e-150, 1e150, 1e300]


@pytest.mark.parametrize("scale", SCALES)
def test_coordinates_chosen_do_not_depend_on_the_units(scale):
    X4 = np.vstack([X, X[0] + 0.5 * X[2]])
    # Sensor 3 is a combination of 0 and 2, so several sets are nearly as good: the
    # rounding of X * scale may reorder near ties, never change what is chosen.
    for R in (1, 2, 3):
        ref = set(select_coordinates(X4, R=R).tolist())
        assert set(select_coordinates(X4 * scale, R=R).tolist()) == ref


@pytest.mark.parametrize("scale", [1e-300, 1e-150, 1e150, 1e300])  # M / 1e-310 overflows
def test_validation_metrics_do_not_depend_on_the_units(scale):
    model = specbasis.System(SYS.M * 1.02, SYS.K, C=SYS.C)
    ref = validate(model, FRFData(H, W))
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # no overflow on the way
        got = validate(specbasis.System(model.M / scale, model.K / scale, C=model.C / scale),
                       FRFData(H * scale, W))
    tol = 1e-9
    np.testing.assert_allclose(got.relative_error, ref.relative_error, rtol=tol)
    np.testing.assert_allclose(got.frac, ref.frac, rtol=tol)
    np.testing.assert_allclose(got.db_rms, ref.db_rms, rtol=tol, atol=1e-9)
    assert got.overall_error == pytest.approx(ref.overall_error, rel=tol)


def test_moore_penrose_check_of_subnormal_data_and_a_pseudoinverse_beyond_range():
    b = spectral_basis(X * 1e-310, noise=0.01)
    # X⁺ of data near 1e-310 is near 1e310, beyond the float range: refused, while the
    # conditions, evaluated at unit scale, hold to the precision the data still have.
    assert b.moore_penrose_errors().max() < 1e-9
    with pytest.raises(NonFiniteError, match=r"X⁺: overflows .* rescale X"):
        b.pinv()
    assert np.isfinite(spectral_basis(X * 1e-300, noise=0.01).pinv()).all()


@pytest.mark.parametrize("scale", [1e-310, 1e300])
def test_command_line_basis_on_a_file_in_extreme_units(tmp_path, capsys, scale):
    path = specbasis.write_frf(tmp_path / "x.uff", FRFData(H * scale, W, "receptance",
                                                          LABELS, LABELS), binary=True)
    ref = specbasis.write_frf(tmp_path / "ref.uff", FRFData(H, W, "receptance", LABELS, LABELS),
                              binary=True)
    results = []
    for p in (ref, path):
        assert main(["basis", str(p), "--json", "--plot", str(tmp_path / "b.png")]) == 0
        results.append(json.loads(capsys.readouterr().out))
    ref_r, got = results
    assert got["dynamic_rank"] == ref_r["dynamic_rank"]
    assert got["redundant"] == ref_r["redundant"]
    assert got["suggested"] == ref_r["suggested"]
    np.testing.assert_allclose(got["residuals"], ref_r["residuals"], rtol=1e-6)
    assert got["moore_penrose_max_error"] < 1e-9


def test_command_line_identification_in_units_of_1e300(tmp_path, capsys):
    s = 1e300
    path = specbasis.write_frf(tmp_path / "x.uff", FRFData(H * s, W, "receptance",
                                                          LABELS, LABELS), binary=True)
    specbasis.io.write_matrix(tmp_path / "M.npy", SYS.M / s)
    specbasis.io.write_matrix(tmp_path / "K.npy", SYS.K / s)
    with warnings.catch_warnings():
        # No RuntimeWarning of an overflow escapes (other libraries' deprecations, such as
        # pyparsing's under matplotlib 3.8 drawing the report, are not the point).
        warnings.simplefilter("error", RuntimeWarning)
        rc = main(["identify", "damping", str(path), "--mass", str(tmp_path / "M.npy"),
                   "--stiffness", str(tmp_path / "K.npy"), "--out", str(tmp_path / "C.npy"),
                   "--report", str(tmp_path / "C.html"), "--json"])
    assert rc == 0
    result = json.loads(capsys.readouterr().out)
    C = np.load(tmp_path / "C.npy") * s
    # 1 % noise on 200 lines: the refined C is within a few tenths of a per cent.
    assert np.linalg.norm(C - SYS.C) < 0.01 * np.linalg.norm(SYS.C)
    assert result["verdict"] == "consistent"


@pytest.mark.parametrize("scale", [1e-200, 1e-160, 1e160, 1e200])
def test_mac_does_not_depend_on_the_shapes_scale(scale):
    rng = np.random.default_rng(1)
    A = rng.standard_normal((6, 3))
    B = A + 0.01 * rng.standard_normal((6, 3))
    ref = specbasis.mac(A, B)
    np.testing.assert_allclose(specbasis.mac(A * scale, B), ref, rtol=1e-12)
    np.testing.assert_allclose(specbasis.mac(A * scale, B / scale), ref, rtol=1e-12)


@pytest.mark.parametrize("scale", [1e-200, 1e200])
def test_condensation_band_errors_and_auto_choice_do_not_depend_on_the_units(scale):
    beam = specbasis.examples.clamped_beam(12)
    kept = specbasis.examples.beam_translations(12)[[3, 7, 11]]
    w = np.linspace(0.5, 120.0, 150)
    ref = specbasis.condense(beam.M, beam.K, kept, w, method="auto", full_output=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        got = specbasis.condense(beam.M / scale, beam.K / scale, kept, w, method="auto",
                                 full_output=True)
    assert got.method == ref.method
    for name, err in ref.band_errors.items():
        assert got.band_errors[name] == pytest.approx(err, rel=1e-5), name


@pytest.mark.parametrize("scale", [1e-200, 1e200])
def test_bootstrap_spread_does_not_depend_on_the_units(scale):
    data = ResponseData.from_frf(H, W)
    ref = specbasis.bootstrap_identify("damping", data, SYS.M, SYS.K, n_resamples=20, rng=0)
    scaled = ResponseData(X * scale, data.forces, data.omega, data.load_case)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        got = specbasis.bootstrap_identify("damping", scaled, SYS.M / scale, SYS.K / scale,
                                           n_resamples=20, rng=0)
    np.testing.assert_allclose(np.asarray(got.std) * scale, np.asarray(ref.std), rtol=1e-6)
    np.testing.assert_allclose(np.asarray(got.mean) * scale, np.asarray(ref.mean), rtol=1e-6)


def test_the_misfit_per_degree_of_freedom_under_model_error_is_dimensionless():
    # K + iD fitted to viscously damped data: model error, so the fit is made in the plain
    # FRF misfit, whose chi2 was in the data's units squared (x4 for data x2).
    data = ResponseData.from_frf(H, W)
    fits = []
    for scale in (1.0, 2.0, 1e5):
        scaled = ResponseData(X * scale, data.forces, data.omega, data.load_case)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            fits.append(specbasis.identify_complex_stiffness(scaled, SYS.M / scale,
                                                             full_output=True))
    assert {f.verdict for f in fits} == {"model-error"}
    for f in fits[1:]:
        assert f.chi2 == pytest.approx(fits[0].chi2, rel=1e-6)
    # Of the order of the squared relative misfit (the plain fit's weights are uniform).
    assert 0.1 < fits[0].chi2 / fits[0].frf_error**2 < 10


@pytest.mark.parametrize(("scale", "refine", "fits"), [
    (1e80, True, "omega⁴ \\(the refinement\\)"), (1e-80, True, "omega⁴ \\(the refinement\\)"),
    (1e160, False, "omega² and its inverse"), (1e-160, False, "omega² and its inverse"),
])
def test_frequency_lines_the_fit_cannot_power_are_refused_naming_their_range(scale, refine,
                                                                              fits):
    # The mass fit raised LinAlgError beyond ~1e77 rad/s (for the same model in other units
    # of frequency), the linear fits a ValueError of asarray_chkfinite at 1e300, and both
    # overflowed or divided 0 by 0 on the way. Refused at the door, whatever the matrices.
    data = ResponseData.from_frf(H, W * scale)
    with pytest.raises(specbasis.SpecbasisError,
                       match=rf"omega: the lines span .* rad/s; identification forms {fits}"):
        specbasis.identify_mass(data, SYS.K, C=SYS.C, noise=0, refine=refine)


@pytest.mark.parametrize("scale", [1e50, 1e-50, 1e140])
def test_the_linear_fit_takes_any_frequency_unit_it_can_power(scale):
    sys_ = specbasis.System(SYS.M / scale**2, SYS.K, C=SYS.C / scale)
    data = ResponseData.from_frf(sys_.frf(W * scale), W * scale)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        M = specbasis.identify_mass(data, sys_.K, C=sys_.C, noise=0, refine=False)
    np.testing.assert_allclose(M * scale**2, SYS.M, rtol=1e-9, atol=1e-12)


@pytest.mark.filterwarnings("ignore::specbasis.SuspectInputWarning")
def test_an_identified_matrix_beyond_the_float_range_is_refused_not_written_as_inf():
    # Responses of 1e-310 to unit forces with K of order 1: C of order 1e310 (was returned as
    # inf, and the command line then said "A: holds 9 NaN or infinite value(s)"). The units
    # gap of data and matrices refuses it first; the range of the answer is checked too.
    with pytest.raises(specbasis.SpecbasisError,
                       match=r"are 1e-30\d times the forces .* in the same units\?"):
        specbasis.identify_damping(ResponseData.from_frf(H * 1e-310, W), SYS.M, SYS.K,
                                   noise=0.01)
