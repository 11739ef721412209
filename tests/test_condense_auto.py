"""The condensation reports and picks by band accuracy: band FRF errors, ``method="auto"``,
the spectral method's fast sweep, and what ``specbasis condense`` prints of them."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
import scipy.sparse as sp

from specbasis import SpecbasisError, condense
from specbasis.banderror import BAND_LOSS_FACTOR, band_frf_error
from specbasis.cli import main
from specbasis.condense import METHODS
from specbasis.errors import UnobservedMotionWarning
from specbasis.examples import chain, grid_frame, grid_frame_dof


def quiet(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fn(*args, **kwargs)


@pytest.fixture(scope="module")
def chain10():
    rng = np.random.default_rng(4)
    s = chain(rng.uniform(0.5, 2.0, 10), rng.uniform(50.0, 200.0, 10))
    return s.M, s.K, s.natural_frequencies()


def brute_force_receptance(M, K, r, w, eta=BAND_LOSS_FACTOR):
    """``((1 + i eta) K - w^2 M)^-1`` at the rows and columns ``r``, by dense inverses."""
    return np.stack([np.linalg.inv((1 + 1j * eta) * K - wf**2 * M)[np.ix_(r, r)] for wf in w])


@pytest.fixture(scope="module")
def serep_exact():
    """A model whose response at R = [0, 1, 2] holds exactly three modes (1, 2, 3 rad/s), the
    other five (sqrt 2, 4 .. 7 rad/s) vanishing there, though they couple through M and K."""
    rng = np.random.default_rng(7)
    A = np.eye(3) + 0.3 * rng.standard_normal((3, 3))
    B = 0.5 * rng.standard_normal((5, 3))
    C = np.eye(5) + 0.3 * rng.standard_normal((5, 5))
    Psi = np.block([[A, np.zeros((3, 5))], [B, C]])  # M-orthonormal modes, columns
    lam = np.array([1.0, 4.0, 9.0, 2.0, 16.0, 25.0, 36.0, 49.0])
    inv = np.linalg.inv(Psi)
    M = inv.T @ inv
    K = inv.T @ (lam[:, None] * inv)
    return 0.5 * (M + M.T), 0.5 * (K + K.T), A, lam[:3]


def test_band_error_is_the_relative_frf_error_at_the_retained_coordinates(chain10):
    M, K, wn = chain10
    r, w = [3, 9], np.linspace(0.3 * wn[0], 0.5 * (wn[1] + wn[2]), 150)
    res = quiet(condense, M, K, r, w, method="guyan", full_output=True)
    H_full = brute_force_receptance(M, K, r, w)
    H_red = brute_force_receptance(res.model.M, res.model.K, [0, 1], w)
    overall = np.linalg.norm(H_red - H_full) / np.linalg.norm(H_full)
    dp = [np.linalg.norm(H_red[:, i, i] - H_full[:, i, i]) / np.linalg.norm(H_full[:, i, i])
          for i in range(2)]
    assert res.band_error == pytest.approx(overall, rel=1e-9)
    np.testing.assert_allclose(res.driving_point_errors, dp, rtol=1e-9)
    assert res.worst_driving_point == r[int(np.argmax(dp))]
    assert dict(res.band_errors) == {"guyan": res.band_error}
    assert res.loss_factor == BAND_LOSS_FACTOR


def test_guyan_is_exact_at_zero_frequency_so_its_band_error_vanishes_as_omega_to_the_4(chain10):
    # Guyan keeps the static flexibility and its first mass moment (F M F at R), so the
    # reduced receptance departs from the full one at order omega^4. Both bands sit far
    # above the round-off of the dense inverses (~1e-15, which at 1e-3 wn[0] made the
    # ratio 0.92e4 on one LAPACK and 1e4 on another); the next term of the series,
    # (omega / wn[0])^2 = 1 % at the upper band, bounds the departure from 1e4.
    M, K, wn = chain10
    red = quiet(condense, M, K, [2, 5, 9], method="guyan")
    errs = []
    for top in (1e-2 * wn[0], 1e-1 * wn[0]):
        w = np.linspace(0.5 * top, top, 20)
        errs.append(band_frf_error(brute_force_receptance(M, K, [2, 5, 9], w), red.M, red.K,
                                   w).overall)
    assert errs[0] < 1e-9 and errs[1] / errs[0] == pytest.approx(1e4, rel=0.05)


def test_every_method_is_exact_where_the_response_at_R_holds_only_R_modes(serep_exact):
    # The forces at R excite only the three modes seen there (the others vanish at R), so
    # static and dynamic transformations alike lie in those modes' span.
    M, K, A, lam = serep_exact
    w = np.linspace(0.5, 3.5, 300)
    H_modes = np.einsum("rk,fk,sk->frs", A, 1 / ((1 + 1j * BAND_LOSS_FACTOR) * lam[None]
                                                 - (w**2)[:, None]), A)
    np.testing.assert_allclose(brute_force_receptance(M, K, [0, 1, 2], w), H_modes,
                               rtol=1e-9, atol=1e-12)
    with pytest.warns(UnobservedMotionWarning, match=r"SEREP skipped mode\(s\).* 1 \("):
        serep = quiet_except(UnobservedMotionWarning, condense, M, K, [0, 1, 2], w,
                             method="serep", full_output=True)
    assert serep.serep_modes == (0, 2, 3)  # the lowest but one, which vanishes at R
    res = quiet(condense, M, K, [0, 1, 2], w, method="auto", full_output=True)
    assert set(res.band_errors) == set(METHODS) and res.failed_methods is None
    assert max(res.band_errors.values()) < 1e-8
    np.testing.assert_allclose(res.reduced_natural_frequencies, np.sqrt(lam), rtol=1e-9)


def test_auto_returns_the_method_of_least_band_error_with_its_model(chain10):
    M, K, wn = chain10
    r, w = [3, 9], np.linspace(0.3 * wn[0], 0.5 * (wn[1] + wn[2]), 300)
    res = quiet(condense, M, K, r, w, method="auto", full_output=True)
    errors = res.band_errors
    # SEREP keeps the two lowest modes, iterated IRS's limit: it is not run.
    assert res.serep_modes == (0, 1) and set(res.skipped_methods) == {"iterated-irs"}
    assert set(errors) == set(METHODS) - {"iterated-irs"}
    assert res.method == min(errors, key=errors.get) and res.band_error == errors[res.method]
    assert errors["spectral"] < errors["guyan"] / 3 and errors["irs"] < errors["guyan"]
    same = quiet(condense, M, K, r, w, method=res.method, full_output=True)
    np.testing.assert_allclose(res.model.M, same.model.M, rtol=1e-12)
    assert same.band_error == pytest.approx(res.band_error, rel=1e-12)


def quiet_except(category, fn, *args, **kwargs):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = fn(*args, **kwargs)
    for c in caught:
        if issubclass(c.category, category):
            warnings.warn(c.message, c.category, stacklevel=2)
    return out


def test_auto_picks_the_least_band_error_and_names_the_methods_that_failed():
    from specbasis.examples import grid_frame

    g = grid_frame(8, 8, support="free")
    wn = g.natural_frequencies()
    # One edge translation: the rotation about its node couples to it through the mass, so
    # the static methods refuse; SEREP and Kidder do not factorise K_SS.
    r = [grid_frame_dof(8, 8, 0, 3, "v")]
    res = quiet(condense, g.M, g.K, r, np.linspace(0.2 * wn[3], 0.8 * wn[3], 80),
                method="auto", full_output=True)
    assert set(res.failed_methods) == {"spectral", "guyan", "irs", "iterated-irs"}
    assert all("Retain one of DOFs" in why for why in res.failed_methods.values())
    assert set(res.band_errors) == {"serep", "kidder"}
    assert res.method == min(res.band_errors, key=res.band_errors.get)


def test_auto_without_a_band_or_with_nothing_that_works_is_refused(chain10):
    M, K, _ = chain10
    with pytest.raises(SpecbasisError, match="omega: method='auto'"):
        condense(M, K, [1, 4], method="auto")
    with pytest.raises(SpecbasisError, match="method: 'magic' is not one of"):
        condense(M, K, [1, 4], np.linspace(1, 10, 50), method="magic")


def test_band_error_is_left_out_when_not_asked_for(chain10):
    M, K, wn = chain10
    w = np.linspace(1.0, 14.0, 60)
    res = quiet(condense, M, K, [1, 4, 7, 9], w, method="irs", full_output=True,
                band_error=False)
    assert res.band_error is None and "band_errors" not in res.as_dict()


def test_the_spectral_method_of_a_large_sparse_model_uses_the_fast_real_sweep():
    nx = ny = 20  # 1140 DOFs, clamped along one edge
    g = grid_frame(nx, ny, support="clamped-edge")
    r = [grid_frame_dof(nx, ny, i, j, c, support="clamped-edge")
         for i, j, c in ((nx - 1, 0, "u"), (nx - 1, ny - 1, "v"), (nx // 2, ny // 2, "v"))]
    w = np.linspace(0.3, 4.0, 60)
    fast = quiet(condense, g.M, g.K, r, w, full_output=True)
    exact = quiet(condense, g.M, g.K, r, w, frf_method="exact", full_output=True)
    assert (fast.frf_engine, exact.frf_engine) == ("modal", "exact")
    np.testing.assert_allclose(fast.model.M, exact.model.M, rtol=1e-6)
    np.testing.assert_allclose(fast.model.K, exact.model.K, rtol=1e-12)
    assert fast.band_error == pytest.approx(exact.band_error, rel=1e-4)


def test_a_sparse_and_a_dense_model_give_the_same_band_errors(chain10):
    M, K, wn = chain10
    w = np.linspace(0.2 * wn[0], 0.5 * (wn[3] + wn[4]), 120)
    dense = quiet(condense, M, K, [1, 4, 7, 9], w, method="auto", full_output=True)
    sparse = quiet(condense, sp.csr_array(M), sp.csr_array(K), [1, 4, 7, 9], w,
                   method="auto", full_output=True)
    assert dense.method == sparse.method
    for m, e in dense.band_errors.items():
        assert sparse.band_errors[m] == pytest.approx(e, rel=1e-6)


# --------------------------------------------------------------------------- the command line


@pytest.fixture()
def frame_files(tmp_path):
    from specbasis.io import write_matrix

    nx = ny = 8
    g = grid_frame(nx, ny, support="free")
    labels = [f"{k + 1}:+{c}" for k in range(nx * ny) for c in ("X", "Y", "RZ")]
    write_matrix(tmp_path / "M.npz", g.M)
    write_matrix(tmp_path / "K.npz", g.K.toarray(), labels=labels)
    return tmp_path, g, labels


def test_condense_command_prints_and_carries_the_band_frf_error(frame_files, capsys):
    folder, g, labels = frame_files
    base = ["condense", "--mass", str(folder / "M.npz"), "--stiffness", str(folder / "K.npz"),
            "--retain", "1:+X,1:+Y,64:+X,64:+Y,29:+Y,36:+X", "--band", "2:12", "--lines", "150",
            "--out", str(folder / "reduced.npz")]
    assert main(base + ["--method", "irs"]) == 0
    text = capsys.readouterr().out
    assert "band FRF error at the retained coordinates" in text
    assert "worst driving point" in text and ":+" in text.split("worst driving point")[1]
    assert main(base + ["--method", "auto", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["requested_method"] == "auto" and out["method"] in METHODS
    assert set(out["band_errors"]) | set(out.get("skipped_methods", {})) == set(METHODS)
    assert out["band_error"] == min(out["band_errors"].values())
    assert len(out["driving_point_errors"]) == 6
    assert out["worst_driving_point_label"] in labels
    expected = quiet(condense, g.M, g.K, [labels.index(x) for x in
                                          ("1:+X", "1:+Y", "64:+X", "64:+Y", "29:+Y", "36:+X")],
                     np.linspace(2.0, 12.0, 150), method="auto", full_output=True)
    assert out["method"] == expected.method
    assert out["band_error"] == pytest.approx(expected.band_error, rel=1e-9)
