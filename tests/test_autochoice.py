"""``condense(method="auto")`` chooses as judging every method in full would, for less.

The full evaluation here is the definition: every method run on its own, its model's
band FRF error computed against the full model's receptance by exact solves (or the
exact modal sum of a small model) — none of what ``auto`` shares or stands in for.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from specbasis import condense
from specbasis.banderror import BAND_LOSS_FACTOR, band_frf_error
from specbasis.condense import METHODS
from specbasis.examples import beam_translations, chain, clamped_beam, grid_frame, grid_frame_dof
from specbasis.reductions import Partition, full_frf


def quiet(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fn(*args, **kwargs)


def elastic(wn):
    return wn[wn > 1e-6 * wn.max()]


def band(wn, n, lo=0.2, lines=200):
    """``lines`` lines from ``lo`` times the first elastic mode to half way between the
    n-th and (n+1)-th: a band holding n modes."""
    el = elastic(wn)
    return np.linspace(lo * el[0], 0.5 * (el[n - 1] + el[n]), lines)


def grid_coords(nx, ny, support, R, components="uv"):
    spots = [(i, j) for i in (nx // 3, 2 * nx // 3, nx - 1) for j in (0, ny // 2, ny - 1)]
    return [grid_frame_dof(nx, ny, i, j, components[k % len(components)], support=support)
            for k, (i, j) in enumerate(spots[:R])]


def held_out():
    """(name, model, retained, omega): chains, beams and plates, bands of 2-10 modes, and
    bands where the static or Kidder's method is best."""
    rng = np.random.default_rng(11)
    s = chain(rng.uniform(0.5, 2.0, 26), rng.uniform(50.0, 200.0, 26))
    yield "chain 26, R 6, 4 modes", s, [2, 7, 11, 16, 20, 25], band(s.natural_frequencies(), 4)
    s = chain(rng.uniform(0.5, 2.0, 39), rng.uniform(50.0, 200.0, 39))
    yield "chain 39, R 5, 10 modes", s, [3, 9, 19, 29, 38], band(s.natural_frequencies(), 10)
    b = clamped_beam(40, ends="clamped-free", sparse=True)
    wn, tr = b.natural_frequencies(), beam_translations(40)
    yield "cantilever, R 4, 4 modes", b, tr[[9, 19, 29, 39]].tolist(), band(wn, 4)
    yield "cantilever, R 4, 2 modes", b, tr[[9, 19, 29, 39]].tolist(), band(wn, 2)
    yield "cantilever, static band", b, tr[[19, 39]].tolist(), \
        np.linspace(0.01 * wn[0], 0.1 * wn[0], 100)
    mid = 0.5 * (wn[2] + wn[3])
    yield "cantilever, narrow band", b, tr[[13, 26, 39]].tolist(), \
        np.linspace(0.97 * mid, 1.03 * mid, 100)
    f = clamped_beam(40, ends="free-free", sparse=True)
    ftr = beam_translations(40, ends="free-free")
    yield "free beam, R 6, 8 modes", f, ftr[[0, 8, 16, 24, 32, 40]].tolist(), \
        band(f.natural_frequencies(), 8)
    g = grid_frame(12, 11, support="clamped-edge")
    yield "plate 363, R 6, 6 modes", g, grid_coords(12, 11, "clamped-edge", 6), \
        band(g.natural_frequencies(12), 6, lo=0.05)
    g = grid_frame(12, 11, support="free")
    # v only: the u translation couples to nothing there and is constrained (AUTOSPC).
    yield "free plate 396, v only", g, [4, 103, 247, 289], band(g.natural_frequencies(10), 2,
                                                                lo=0.05)
    g = grid_frame(20, 19, support="clamped-edge")
    yield "plate 1083, R 8, 10 modes", g, grid_coords(20, 19, "clamped-edge", 8), \
        band(g.natural_frequencies(14), 10, lo=0.05, lines=150)
    g = grid_frame(22, 21, support="free")
    yield "free plate 1386, R 6, 6 modes", g, grid_coords(22, 21, "free", 6), \
        band(g.natural_frequencies(14), 6, lo=0.05, lines=150)
    g = grid_frame(24, 23, support="clamped-edge")
    wn = g.natural_frequencies(8)
    mid = 0.5 * (wn[4] + wn[5])
    yield "plate 1656, narrow band", g, grid_coords(24, 23, "clamped-edge", 4, "v"), \
        np.linspace(0.98 * mid, 1.02 * mid, 100)


def full_evaluation(system, r, w):
    """Every method's own model and its band FRF error against exact receptances."""
    part = Partition(system.M, system.K, r)
    H, _ = full_frf(part, w, frf_method="exact" if part.L > 1000 else "auto",
                    loss_factor=BAND_LOSS_FACTOR)
    errors = {}
    for m in METHODS:
        try:
            red = quiet(condense, system.M, system.K, r, w, method=m)
        except ValueError:
            continue
        errors[m] = band_frf_error(H, red.M, red.K, w).overall
    return errors, H


CASES = list(held_out())
# Above 1000 DOFs the band reference is the Galerkin one (tested against exact solves in
# test_bandreference.py): the 1083-DOF plate runs by default (~3 s); the larger two, 5-25 s
# each on a loaded machine, are scale tests.
PARAMS = [pytest.param(*c, id=c[0], marks=[pytest.mark.slow] if c[1].n > 1100 else [])
          for c in CASES]


@pytest.mark.parametrize("name, system, r, w", PARAMS)
def test_auto_chooses_what_judging_every_method_in_full_chooses(name, system, r, w):
    auto = quiet(condense, system.M, system.K, r, w, method="auto", full_output=True)
    errors, H = full_evaluation(system, r, w)
    best = min(errors, key=errors.get)
    picked = band_frf_error(H, auto.model.M, auto.model.K, w).overall
    # The same method; or, where the two differ by construction only in what iterated
    # IRS has not converged yet (its limit is SEREP's model, which auto then keeps), as
    # good to 1e-4 (measured: 6e-6 at most).
    assert auto.method == best or (
        {auto.method, best} == {"serep", "iterated-irs"} and picked <= errors[best] * (1 + 1e-4))
    # The error reported is the pick's over every line, within the band reference's
    # accuracy (an estimated 1e-6 per line; measured: 2e-7 at most).
    assert auto.band_error == pytest.approx(picked, rel=1e-5)
    # Every method judged is judged right, stand-ins (spectral, Kidder) included.
    for m, e in auto.band_errors.items():
        assert e == pytest.approx(errors[m], rel=1e-4), m
    assert set(auto.band_errors) | set(auto.skipped_methods or {}) \
        | set(auto.failed_methods or {}) == set(METHODS)


def test_a_stand_in_that_wins_gives_way_to_the_methods_own_model():
    # A narrow band about a line between two modes: Kidder's method, exact there, is best;
    # auto judged it by its stand-in and returns Kidder's own model and diagnostics.
    name, system, r, w = next(c for c in CASES if c[0] == "cantilever, narrow band")
    auto = quiet(condense, system.M, system.K, r, w, method="auto", full_output=True)
    own = quiet(condense, system.M, system.K, r, w, method="kidder", full_output=True)
    assert auto.method == "kidder"
    np.testing.assert_allclose(auto.model.M, own.model.M, rtol=1e-12)
    np.testing.assert_allclose(auto.model.K, own.model.K, rtol=1e-12)
    assert auto.band_error == pytest.approx(own.band_error, rel=1e-12)


def test_iterated_irs_is_run_only_where_serep_cannot_keep_its_limit():
    # Clamped cantilever: SEREP keeps the lowest R modes, iterated IRS's limit.
    _, b, r, w = CASES[2]
    auto = quiet(condense, b.M, b.K, r, w, method="auto", full_output=True)
    assert auto.serep_modes == (0, 1, 2, 3)
    assert "lowest 4 modes" in auto.skipped_methods["iterated-irs"]
    # Free plate seen in v only: SEREP skips the u translation, which the static solve
    # constrains too (AUTOSPC), so the limit is still SEREP's model.
    _, g, r, w = next(c for c in CASES if c[0] == "free plate 396, v only")
    auto = quiet(condense, g.M, g.K, r, w, method="auto", full_output=True)
    assert auto.method == "serep" and auto.serep_skipped == (2,)
    assert "constrained rigid-body motions" in auto.skipped_methods["iterated-irs"]
    # Mixed u and v on a plate: SEREP skips an elastic mode the coordinates cannot tell
    # from lower ones; iterated IRS converges elsewhere and is run (here it wins).
    _, g, r, w = next(c for c in CASES if c[0] == "plate 363, R 6, 6 modes")
    auto = quiet(condense, g.M, g.K, r, w, method="auto", full_output=True)
    assert quiet(condense, g.M, g.K, r, w, method="serep", full_output=True).serep_skipped
    assert auto.skipped_methods is None and auto.method == "iterated-irs"


def test_the_constrained_dofs_are_reported_only_for_a_method_that_constrained_them():
    _, g, r, w = next(c for c in CASES if c[0] == "free plate 396, v only")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        auto = condense(g.M, g.K, r, w, method="auto", full_output=True)
    # SEREP needs no static solve: the AUTOSPC of the others is not its business.
    assert auto.method == "serep" and auto.constrained_dofs is None
    assert not any("K_SS is singular" in str(c.message) for c in caught)
    guyan = quiet(condense, g.M, g.K, r, w, method="guyan", full_output=True)
    assert guyan.constrained_dofs is not None and len(guyan.constrained_dofs) == 1


@pytest.mark.slow
def test_auto_on_a_20k_dof_plate_chooses_and_reports_as_the_full_evaluation():
    # benchmarks/bench_condense_auto.py's 2e4-DOF plate (six modes in the band, R = 6);
    # the reference of the full evaluation is the modal sweep at rtol 1e-8 (its own
    # factorisation, shift and basis: independent of auto's Galerkin reference).
    nx, ny = 82, 81
    g = grid_frame(nx, ny, support="clamped-edge")
    wn = g.natural_frequencies(7)
    top = 0.5 * (wn[5] + wn[6])
    w = np.linspace(0.05 * top, top, 100)
    r = [grid_frame_dof(nx, ny, i, j, "v", support="clamped-edge")
         for i in (nx // 2, nx - 1) for j in (0, ny // 2, ny - 1)]
    auto = quiet(condense, g.M, g.K, r, w, method="auto", full_output=True)
    H = full_frf(Partition(g.M, g.K, r), w, frf_method="modal", loss_factor=BAND_LOSS_FACTOR,
                 rtol=1e-8)[0]
    errors = {m: band_frf_error(H, red.M, red.K, w).overall
              for m in METHODS for red in [quiet(condense, g.M, g.K, r, w, method=m)]}
    best = min(errors, key=errors.get)
    assert auto.method == best or (
        {auto.method, best} == {"serep", "iterated-irs"}
        and errors[auto.method] <= errors[best] * (1 + 1e-4))
    assert auto.band_error == pytest.approx(errors[auto.method], rel=1e-5)
    for m, e in auto.band_errors.items():
        assert e == pytest.approx(errors[m], rel=1e-4), m
