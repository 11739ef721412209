"""Dynamic condensation, Eqs. (25)–(32), and the baselines a user would pick instead."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp

from helpers import rel
from specbasis import (
    NonUniqueWarning,
    OvertruncationWarning,
    RedundantCoordinateError,
    SingularPartitionError,
    SpecbasisError,
    System,
    condense,
)
from specbasis.condense import METHODS
from specbasis.examples import chain, fabunmi_1988, random_system


@pytest.fixture(scope="module")
def chain10():
    # A 10-mass grounded chain with uneven masses and springs: modes well separated.
    rng = np.random.default_rng(4)
    s = chain(rng.uniform(0.5, 2.0, 10), rng.uniform(50.0, 200.0, 10))
    return s.M, s.K, s.natural_frequencies()


def quiet(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fn(*args, **kwargs)


def test_guyan_is_exact_at_zero_frequency(chain10):
    M, K, _ = chain10
    r = [2, 5, 9]
    red = quiet(condense, M, K, r, method="guyan")
    # The reduced static flexibility equals the full model's at the retained coordinates.
    np.testing.assert_allclose(np.linalg.inv(red.K), np.linalg.inv(K)[np.ix_(r, r)], rtol=1e-10)
    assert red.retained == tuple(r)


def test_kidder_is_exact_at_its_frequency_schur_complement(chain10):
    M, K, wn = chain10
    r = [1, 4, 7, 9]
    w0 = 0.5 * (wn[1] + wn[2])
    red = quiet(condense, M, K, r, method="kidder", frequency=w0)
    Z = K - w0**2 * M
    s = np.setdiff1d(np.arange(10), r)
    schur = Z[np.ix_(r, r)] - Z[np.ix_(r, s)] @ np.linalg.solve(Z[np.ix_(s, s)], Z[np.ix_(s, r)])
    np.testing.assert_allclose(
        red.K - w0**2 * red.M, schur, rtol=1e-9, atol=1e-9 * abs(schur).max()
    )
    # ...so the reduced receptance at w0 is the full one at the retained coordinates.
    full = System(M, K).frf([w0], coordinates=r)[0]
    np.testing.assert_allclose(red.frf([w0])[0], full, rtol=1e-8)


def test_serep_reproduces_its_retained_eigenpairs(chain10):
    M, K, wn = chain10
    r = [0, 3, 6, 9]
    red = quiet(condense, M, K, r, method="serep")
    np.testing.assert_allclose(red.natural_frequencies(), wn[:4], rtol=1e-8)
    lam, psi = sla.eigh(K, M)
    lam_r, psi_r = sla.eigh(red.K, red.M)
    for k in range(4):
        full = psi[r, k] / psi[r, k][np.argmax(abs(psi[r, k]))]
        reduced = psi_r[:, k] / psi_r[:, k][np.argmax(abs(psi_r[:, k]))]
        np.testing.assert_allclose(reduced, full, atol=1e-8)


def test_serep_with_fewer_modes_than_coordinates_keeps_those_modes(chain10):
    M, K, wn = chain10
    red = quiet(condense, M, K, [0, 3, 6, 9], method="serep", n_modes=2)
    # Ψ Ψ_R⁺ with two modes: the reduced model holds them (and two spurious zeros).
    lam = sla.eigh(red.K, red.M + 1e-12 * np.eye(4), eigvals_only=True)
    found = np.sqrt(np.clip(lam, 0, None))
    for target in wn[:2]:
        assert np.min(abs(found - target)) < 1e-6 * target


def test_serep_skips_the_modes_its_coordinates_cannot_tell_apart_and_names_them():
    # Two uncoupled oscillators, masses 0-1 and 2-3 (the second 1.3x stiffer): the lowest
    # modes are a1, b1, a2, b2 with a1, a2 moving only 0 and 1, b1, b2 only 2 and 3.
    from specbasis.errors import UnobservedMotionWarning

    one = chain([1.0, 1.0], [100.0, 60.0])
    M, K = sla.block_diag(one.M, one.M), sla.block_diag(one.K, 1.3 * one.K)
    wn = System(M, K).natural_frequencies()
    with pytest.warns(UnobservedMotionWarning, match=r"skipped mode\(s\).* 1 \(.*vanish at"):
        res = condense(M, K, [0, 1], method="serep", full_output=True)  # b1 is invisible
    assert res.serep_modes == (0, 2) and res.serep_skipped == (1,)
    np.testing.assert_allclose(res.model.natural_frequencies(), wn[[0, 2]], rtol=1e-10)
    # At 0, 2, 3 the two a-modes share one row: a2 looks like a1 there, b2 is taken instead.
    with pytest.warns(UnobservedMotionWarning, match="2 .* combinations of lower modes"):
        res = condense(M, K, [0, 2, 3], method="serep", full_output=True)
    assert res.serep_modes == (0, 1, 3) and res.serep_skipped == (2,)
    np.testing.assert_allclose(res.model.natural_frequencies(), wn[[0, 1, 3]], rtol=1e-10)
    # The modes named as they are (modes=) are still refused when they cannot be told apart.
    with pytest.raises(RedundantCoordinateError, match="rank 1"):
        condense(M, K, [0, 1], method="serep", modes=[0, 1])
    with pytest.raises(RedundantCoordinateError, match="rank 2") as err:
        condense(M, K, [0, 2, 3], method="serep", modes=[0, 1, 2])
    assert len(err.value.coordinates) == 1 and err.value.coordinates[0] in (2, 3)


def test_iterated_irs_converges_to_the_lowest_modes(chain10):
    M, K, wn = chain10
    r = [1, 4, 7, 9]
    red, info = quiet(condense, M, K, r, method="iterated-irs", return_info=True)
    changes = info["eigenvalue_changes"]
    assert changes[-1] < 1e-10 and len(changes) < 200
    # Friswell, Garvey & Penny (1995): the iteration converges to SEREP of the lowest R modes.
    np.testing.assert_allclose(red.natural_frequencies(), wn[:4], rtol=1e-6)


def test_irs_improves_on_guyan(chain10):
    M, K, wn = chain10
    r = [1, 4, 7, 9]
    err = {
        m: np.max(abs(quiet(condense, M, K, r, method=m).natural_frequencies() - wn[:4]) / wn[:4])
        for m in ("guyan", "irs")
    }
    assert err["irs"] < err["guyan"] / 5


def test_spectral_recovers_an_exactly_reducible_model_R_equals_L():
    s = random_system(5, rng=3, damping=None, band=(1.0, 4.0))
    w = np.linspace(0.5, 5.0, 200)
    red = condense(s.M, s.K, range(5), w)
    assert rel(red.K, s.K) < 1e-12
    assert rel(red.M, s.M) < 1e-9


def test_spectral_beats_guyan_on_the_papers_example_reduced_to_two_coordinates():
    s = fabunmi_1988()
    w = np.linspace(0.1, 3.0, 100)
    wn = s.natural_frequencies()[:2]
    errors = {}
    for method in ("spectral", "guyan"):
        red = condense(s.M, s.K, [0, 1], w, method=method)
        errors[method] = np.max(abs(red.natural_frequencies() - wn) / wn)
    assert errors["spectral"] < 1e-3
    assert errors["spectral"] < errors["guyan"] / 10


def test_spectral_reduced_frf_matches_the_full_model_in_band(chain10):
    M, K, wn = chain10
    r = [3, 9]
    w = np.linspace(0.3 * wn[0], 0.5 * (wn[1] + wn[2]), 300)
    full = System(M, K).frf(w, coordinates=r)
    spec = condense(M, K, r, w)
    guy = condense(M, K, r, w, method="guyan")
    err = {m: rel(red.frf(w), full) for m, red in (("spectral", spec), ("guyan", guy))}
    assert err["spectral"] < err["guyan"] / 3


def test_diagnostics_flag_R_above_the_in_band_mode_count(chain10):
    M, K, wn = chain10
    w = np.linspace(0.2 * wn[0], 0.5 * (wn[1] + wn[2]), 200)  # two modes in band
    with pytest.warns(NonUniqueWarning, match=r"R = 4 .* only 2 modes"):
        condense(M, K, [1, 4, 7, 9], w)


def test_diagnostics_flag_over_truncation_R_below_the_in_band_mode_count(chain10):
    M, K, wn = chain10
    w = np.linspace(0.2 * wn[0], 0.5 * (wn[4] + wn[5]), 200)  # five modes
    with pytest.warns(OvertruncationWarning, match=r"R = 2 .* 5 modes"):
        condense(M, K, [4, 9], w, method="guyan")


def symmetric_chain(n=6):
    """Chain clamped at both ends, symmetric about its middle."""
    k = np.full(n + 1, 100.0)
    K = np.diag(k[:-1] + k[1:]) - np.diag(k[1:-1], 1) - np.diag(k[1:-1], -1)
    return np.eye(n), K


def test_all_ones_load_case_on_symmetric_coordinates_is_redundant_and_named():
    M, K = symmetric_chain()
    w = np.linspace(1.0, 12.0, 200)
    with pytest.raises(RedundantCoordinateError, match=r"\[5\].*per-coordinate") as exc:
        condense(M, K, [0, 5], w, load_cases="all-ones")
    assert exc.value.coordinates == (5,)
    # One load case per coordinate breaks the symmetry: no error.
    red = quiet(condense, M, K, [0, 5], w, load_cases="per-coordinate")
    assert red.M.shape == (2, 2)


def test_singular_condensed_block_is_constrained_when_decoupled_else_refused_naming_it():
    # Free-free 4-mass chain plus a fifth mass on its own: with coordinates 0 and 2 retained,
    # the lone mass can still move rigidly, so K_SS is singular.
    from specbasis.errors import UnobservedMotionWarning

    s = chain([1.0, 1.0, 1.0, 1.0], [10.0, 10.0, 10.0], grounded=False)
    M = np.eye(5)
    K = np.zeros((5, 5))
    K[:4, :4] = s.K
    # Nothing couples it to the retained coordinates: constrained, named, and the result is
    # the condensation of the chain alone.
    with pytest.warns(UnobservedMotionWarning, match=r"AUTOSPC does, at DOFs 4\b"):
        red = condense(M, K, [0, 2], method="guyan")
    alone = condense(s.M, s.K, [0, 2], method="guyan")
    np.testing.assert_allclose(red.M, alone.M, rtol=1e-12)
    np.testing.assert_allclose(red.K, alone.K, rtol=1e-12, atol=1e-12)
    # Coupled to coordinate 0 through the mass: refused, naming the DOF to retain.
    M[0, 4] = M[4, 0] = 0.1
    with pytest.raises(SingularPartitionError, match=r"K: .*rigid-body.*Retain one of DOFs 4 "
                       r".*shift="):
        condense(M, K, [0, 2], method="guyan")
    red = quiet(condense, M, K, [0, 2], method="guyan", shift=1.0)
    assert np.all(np.isfinite(red.M)) and np.all(np.isfinite(red.K))


@pytest.mark.parametrize("method", METHODS)
def test_sparse_and_dense_inputs_agree(chain10, method):
    M, K, wn = chain10
    r = [1, 4, 7, 9]
    w = np.linspace(0.2 * wn[0], 0.5 * (wn[3] + wn[4]), 120)
    dense = quiet(condense, M, K, r, w, method=method)
    sparse = quiet(condense, sp.csr_array(M), sp.csr_array(K), r, w, method=method)
    np.testing.assert_allclose(sparse.M, dense.M, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(sparse.K, dense.K, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize(
    "kwargs, pattern",
    [
        (dict(method="magic"), "method"),
        (dict(load_cases="some"), "load_cases"),
        (dict(weighting="odd"), "weighting"),
        (dict(method="serep", n_modes=7), "n_modes"),
        (dict(shift=-1.0), "shift"),
    ],
)
def test_bad_options_raise_naming_them(chain10, kwargs, pattern):
    M, K, wn = chain10
    with pytest.raises(SpecbasisError, match=pattern):
        condense(M, K, [1, 4], np.linspace(1, 10, 50), **kwargs)


def test_bad_inputs_raise_naming_them(chain10):
    M, K, _ = chain10
    with pytest.raises(SpecbasisError, match="coordinates"):
        condense(M, K, [1, 40], np.linspace(1, 10, 50))
    with pytest.raises(SpecbasisError, match="omega"):
        condense(M, K, [1, 4], np.linspace(0, 10, 50))
    with pytest.raises(SpecbasisError, match="omega"):
        condense(M, K, [1, 4])
    with pytest.raises(SpecbasisError, match="frequency"):
        condense(M, K, [1, 4], method="kidder")
    with pytest.raises(SpecbasisError, match="K"):
        condense(M, K[:5, :5], [1, 4], method="guyan")


@pytest.fixture(scope="module")
def free_frame():
    from specbasis.examples import grid_frame, grid_frame_dof

    nx = ny = 8
    g = grid_frame(nx, ny, support="free")
    wn = g.natural_frequencies()

    def dof(i, j, c):
        return grid_frame_dof(nx, ny, i, j, c)

    return g, wn, dof


def test_free_free_frame_all_ones_load_case_is_caught_as_redundant(free_frame):
    # Corner sensors of a square free-free frame: with one all-ones load case the responses
    # are linear combinations of each other by symmetry (residual ~1e-14); one load case per
    # coordinate (the default) breaks the symmetry.
    g, wn, dof = free_frame
    r = [dof(0, 0, "v"), dof(7, 0, "v"), dof(0, 7, "v"), dof(7, 7, "v"), dof(0, 0, "u"),
         dof(7, 7, "u")]
    w = np.linspace(0.2 * wn[3], np.sqrt(wn[5] * wn[6]), 200)
    with pytest.raises(RedundantCoordinateError, match="all-ones") as exc:
        quiet(condense, g.M, g.K, r, w, load_cases="all-ones")
    assert set(exc.value.coordinates) <= set(r)
    red, info = quiet(condense, g.M, g.K, r, w, return_info=True)
    assert min(info["basis_residuals"]) > 1e-3
    # Rigid-body modes count among the modes at or below the band top (Eq. 19).
    assert info["modes_below_band_top"] == 6


def test_free_free_frame_with_unrestrained_rigid_motion_raises_or_is_shifted(free_frame):
    g, wn, dof = free_frame
    # One translation on the edge cannot hold the rotation about its node, whose inertia
    # pulls on it (inside the frame the pulls of the members either side cancel).
    r = [dof(0, 3, "v")]
    with pytest.raises(SingularPartitionError, match="rigid-body.*Retain one of DOFs"):
        condense(g.M, g.K, r, method="guyan")
    red = quiet(condense, g.M, g.K, r, method="guyan", shift=1.0)
    # The shifted transformation still projects the true K, so K_R = Tᵀ K T is finite and
    # positive semi-definite.
    assert np.isfinite(red.K).all() and red.K[0, 0] >= -1e-9


# --------------------------------------------------------------------------- the result


@pytest.mark.parametrize("method", ["spectral", "iterated-irs", "serep"])
def test_full_output_is_a_frozen_condensation_equal_to_the_return_info_form(chain10, method):
    from dataclasses import FrozenInstanceError

    from specbasis.condense import Condensation

    M, K, _ = chain10
    r, w = [1, 4, 7, 9], np.linspace(1.0, 14.0, 120)
    result = quiet(condense, M, K, r, w, method=method, full_output=True)
    model, info = quiet(condense, M, K, r, w, method=method, return_info=True)
    assert isinstance(result, Condensation) and result.method == method
    assert (result.R, result.L) == (4, 10)
    np.testing.assert_array_equal(result.model.M, model.M)
    assert result.as_dict() == info
    assert result.model.retained == tuple(r)
    # The reduced frequencies the result carries are those of the model it carries.
    np.testing.assert_allclose(result.reduced_natural_frequencies,
                               model.natural_frequencies(), rtol=1e-10)
    assert (result.dynamic_rank is not None) == (method == "spectral")
    assert (result.iterations is not None) == (method == "iterated-irs")
    with pytest.raises(FrozenInstanceError):
        result.method = "guyan"
    with pytest.raises(ValueError, match="read-only"):
        result.full_natural_frequencies[0] = 0.0


def test_condensation_without_a_band_has_no_band_diagnostics(chain10):
    M, K, _ = chain10
    result = condense(M, K, [1, 4, 7, 9], method="guyan", full_output=True)
    assert result.band_rad_s is None and result.modes_below_band_top is None
    assert result.as_dict() == {"method": "guyan", "R": 4, "L": 10}


@pytest.mark.parametrize("scale", [2.0**300, 2.0**-300, 1e100, 1e-100])
@pytest.mark.filterwarnings("ignore::specbasis.OvertruncationWarning")
@pytest.mark.filterwarnings("ignore::specbasis.NonUniqueWarning")
@pytest.mark.filterwarnings("error::RuntimeWarning")
def test_a_model_in_other_units_of_frequency_is_condensed_alike(scale):
    # omega -> s omega with M -> M / s² is the same model: every method's reduced model and
    # band error are too (the band error once divided 0 by 0: squares of 1e-200 receptances).
    s = random_system(4, rng=1)
    w = np.linspace(0.5, 8.0, 60)
    for method in ("spectral", "guyan", "kidder", "serep", "auto"):
        base = condense(s.M, s.K, [0, 2], w, method=method, full_output=True)
        got = condense(s.M / scale**2, s.K, [0, 2], w * scale, method=method,
                       full_output=True)
        assert got.method == base.method
        assert got.band_error == pytest.approx(base.band_error, rel=1e-9)
        np.testing.assert_allclose(got.model.M * scale**2, base.model.M, rtol=1e-9, atol=0)
        np.testing.assert_allclose(got.reduced_natural_frequencies / scale,
                                   base.reduced_natural_frequencies, rtol=1e-9)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"omega": np.linspace(1e154, 1e155, 20)},
     r"omega: the top line, 1e\+155 rad/s, has a square beyond the float range"),
    ({"omega": np.linspace(1e153, 1e154, 20)},
     r"omega: at the top line, 1e\+154 rad/s, omega² M reaches about 1e3\d\d \(max \|M\|"),
    ({"omega": np.linspace(1.0, 10.0, 20), "method": "kidder", "frequency": 1e155},
     r"frequency: 1e\+155 rad/s has a square beyond the float range"),
    ({"omega": np.linspace(1.0, 10.0, 20), "method": "guyan", "shift": 1e308},
     r"shift: 1e\+308 times M .* is beyond the float range"),
    ({"omega": np.linspace(1e-308, 1e-307, 20)},
     r"omega: the lowest line, 1e-308 rad/s, has a square below the smallest normal float"),
])
def test_frequencies_beyond_the_float_range_are_refused_naming_them(kwargs, match):
    # Once an OverflowError from frequency**2 (Kidder), a ValueError of asarray_chkfinite
    # (spectral at 1e-308) or a reduced model of NaN beside overflow warnings.
    s = random_system(3, rng=0)
    with pytest.raises(SpecbasisError, match=match):
        condense(s.M, s.K, [0, 1], **kwargs)


def test_auto_skips_the_spectral_method_on_a_band_whose_squares_underflow():
    s = random_system(3, rng=0)
    got = quiet(condense, s.M, s.K, [0, 1], np.linspace(1e-308, 1e-307, 20), method="auto",
                full_output=True)
    assert "spectral" in got.failed_methods and got.method != "spectral"
    assert np.isfinite(got.band_error)


@pytest.mark.filterwarnings("ignore::specbasis.OvertruncationWarning")
@pytest.mark.filterwarnings("error::RuntimeWarning")
def test_the_band_error_far_above_the_model_is_that_of_the_mass_line():
    # Receptances of 1e-200 have squares that underflow: the band error was 0 / 0 = nan
    # ("invalid value encountered in scalar divide"), now taken at unit scale.
    s = random_system(3, rng=0)
    for method in ("guyan", "kidder", "spectral"):
        errors = [condense(s.M, s.K, [0, 1], np.linspace(top / 10, top, 50), method=method,
                           full_output=True).band_error for top in (1e10, 1e100, 1e150)]
        assert np.allclose(errors, errors[0], rtol=1e-6, atol=1e-13), (method, errors)
