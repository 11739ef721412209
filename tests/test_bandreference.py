"""The full model's band receptance at R, as every band FRF error uses it: exact modal sums
for small models, a Galerkin model on the methods' shared vectors for large ones."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from specbasis.banderror import BAND_LOSS_FACTOR
from specbasis.bandreference import band_reference
from specbasis.examples import chain, grid_frame, grid_frame_dof
from specbasis.reductions import Partition, full_frf, guyan, kidder, spectral, spectral_fit


def quiet(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fn(*args, **kwargs)


def exact(part, w):
    """Receptance at R with D = eta K by one sparse LU per line (no modes, no Krylov)."""
    return full_frf(part, w, frf_method="exact", loss_factor=BAND_LOSS_FACTOR)[0]


def line_errors(H, H0):
    return np.linalg.norm(H - H0, axis=(1, 2)) / np.linalg.norm(H0, axis=(1, 2))


def band(g, n, lines=60):
    wn = g.natural_frequencies(n + 6)
    el = wn[wn > 1e-6 * wn.max()]
    return np.linspace(0.05 * el[0], 0.5 * (el[n - 1] + el[n]), lines)


# 1083 and 1140 DOFs: above the 1000 up to which all modes are computed.
@pytest.fixture(scope="module")
def clamped():
    g = grid_frame(20, 19, support="clamped-edge")
    r = [grid_frame_dof(20, 19, i, j, c, support="clamped-edge")
         for i, j, c in ((10, 0, "v"), (10, 18, "u"), (19, 0, "v"), (19, 9, "u"), (19, 18, "v"))]
    return g, r, band(g, 5)


@pytest.fixture(scope="module")
def free():
    g = grid_frame(20, 19, support="free")
    # v only: the u translation of the rest is free, decoupled, constrained (AUTOSPC).
    r = [grid_frame_dof(20, 19, i, j, "v") for i, j in ((10, 0), (10, 18), (19, 0), (19, 18))]
    return g, r, band(g, 4)


@pytest.mark.parametrize("model", ["clamped", "free"])
def test_the_galerkin_reference_is_the_exact_receptance_to_its_estimate(model, request):
    g, r, w = request.getfixturevalue(model)
    part = Partition(g.M, g.K, r)
    ref = quiet(band_reference, part, w)
    assert ref.engine == "galerkin" and ref.error_estimate <= 1e-6
    if model == "free":
        assert part.free is not None  # the static solve constrained a motion
    err = line_errors(ref.H, exact(part, w))
    # An a-posteriori estimate, not a bound: 10x is the margin the sweep's estimate is held
    # to per line (tests/test_sweep.py). Measured: 2.0e-8 against an estimate of 2.7e-8
    # (clamped), 6.8e-9 against 3.2e-7 (free).
    assert err.max() <= 10 * ref.error_estimate


def test_the_reference_of_a_small_model_is_its_exact_modal_sum():
    rng = np.random.default_rng(4)
    s = chain(rng.uniform(0.5, 2.0, 10), rng.uniform(50.0, 200.0, 10))
    w = np.linspace(1.0, 20.0, 50)
    ref = band_reference(Partition(s.M, s.K, [3, 9]), w)
    brute = np.stack([np.linalg.inv((1 + 1j * BAND_LOSS_FACTOR) * s.K - wf**2 * s.M)
                      [np.ix_([3, 9], [3, 9])] for wf in w])
    assert ref.engine == "modes"
    np.testing.assert_allclose(ref.H, brute, rtol=1e-9, atol=1e-12 * abs(brute).max())


def test_a_partition_whose_static_block_is_singular_falls_back_to_the_modal_sweep():
    # One edge translation of a free plate: the rotation about its node couples to it
    # through the mass, so K_SS cannot be held (no static methods, no Galerkin basis).
    g = grid_frame(20, 19, support="free")
    r = [grid_frame_dof(20, 19, 0, 9, "v")]
    wn = g.natural_frequencies(8)
    w = np.linspace(0.2 * wn[3], 0.8 * wn[3], 40)
    part = Partition(g.M, g.K, r)
    ref = quiet(band_reference, part, w)
    assert ref.engine in ("modal", "exact") and not ref.modal
    assert line_errors(ref.H, exact(part, w)).max() < 1e-5


def test_kidders_stand_in_is_kidders_model_even_at_a_natural_frequency(clamped):
    g, r, w = clamped
    part = Partition(g.M, g.K, r)
    ref = quiet(band_reference, part, w)
    wn = g.natural_frequencies(3)
    # Mid-band, and a hair off the second natural frequency, where X_R(omega0)⁻¹ of the
    # response is ill-conditioned but Kidder's Z_SS is not.
    for w0 in (float(np.median(w)), float(wn[1]) * (1 + 1e-10)):
        Ms, Ks = ref.kidder_model(w0)
        Mk, Kk = kidder(part, frequency=w0)
        # The reference's ~2e-8 at a line carries over to the projections (measured: 7e-10
        # and 9e-11 of the largest entry).
        for stand_in, own in ((Ms, Mk), (Ks, Kk)):
            assert abs(stand_in - own).max() <= 1e-7 * abs(own).max()


def test_the_undamped_receptance_of_the_reference_is_what_the_spectral_method_fits(clamped):
    g, r, w = clamped
    part = Partition(g.M, g.K, r)
    ref = quiet(band_reference, part, w)
    H0 = full_frf(part, w, frf_method="exact")[0]
    # Undamped, as Eq. (27) needs: within the damped estimate too (measured 2.0e-8).
    assert line_errors(ref.receptance(w).astype(complex), H0).max() < 1e-6
    # Eq. (32) fitted to it is the spectral method's M_R (its own sweep: rtol 1e-8) to
    # what the two receptances differ by (measured: 2.6e-10 of the largest entry).
    Ms, _ = quiet(spectral_fit, part, w, ref.receptance(w), guyan(part)[1])
    Mr, _ = quiet(spectral, part, w)
    assert abs(Ms - Mr).max() <= 1e-7 * abs(Mr).max()
