"""Free–free models in condensation: decoupled stiffness-free motions constrained (AUTOSPC),
coupled ones refused naming their DOFs, rigid-body modes kept, SEREP's choice of modes.

The plate is SDynPy's free–free beam-plate demo (``sdynpy.demo.beam_plate``: a 9 x 5 grid
of aluminium beams, 270 DOFs), rebuilt here from the textbook 3-D beam element with the
same properties; its matrices agree with SDynPy 0.23.0's to 2e-17 (relative, largest entry).
SDynPy is GPL-3, so its files are not copied; the reference numbers below were printed by
``system.reduce_guyan`` of that version on its own model.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp

from specbasis import RedundantCoordinateError, SingularPartitionError, System, condense
from specbasis.errors import UnobservedMotionWarning
from specbasis.examples import chain, clamped_beam, grid_frame

# SDynPy 0.23.0, beam_plate demo, Guyan to the 45 Z DOFs: elastic natural frequencies (Hz)
# and traces of the reduced matrices.
SDYNPY_GUYAN_HZ = [67.48085329, 102.0876213, 185.22228929, 214.87256894, 232.3515846,
                   312.17230945]
SDYNPY_GUYAN_TRACES = (8.771780803757467, 504182431.4587127)  # M_R (kg), K_R (N/m)


def beam_plate(nx=9, ny=5, spacing=0.125, b=0.02, E=69e9, nu=0.33, rho=2830.0):
    """The beam plate: nodes ``k = i ny + j`` at ``(i, j) * spacing`` in the plane z = 0,
    six DOFs each ``[X, Y, Z, RX, RY, RZ]``, square b x b members; labels ``"k+1:+Z"``."""
    A, Ib = b * b, b**4 / 12  # area, second moment about either axis
    G = E / (2 * (1 - nu))  # as SDynPy's demo has it
    rho_J = rho * A * (2 * b * b) / 12
    h = spacing
    pair = np.array([[1.0, -1.0], [-1.0, 1.0]])
    lumped = np.array([[2.0, 1.0], [1.0, 2.0]]) / 6
    kb = E * Ib / h**3 * np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                                  [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]])
    mb = rho * A * h / 420 * np.array([[156, 22 * h, 54, -13 * h],
                                       [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                                       [54, 13 * h, 156, -22 * h],
                                       [-13 * h, -3 * h * h, -22 * h, 4 * h * h]])
    ke, me = np.zeros((12, 12)), np.zeros((12, 12))
    for dofs, k, m in (([0, 6], E * A / h * pair, rho * A * h * lumped),
                       ([3, 9], G * 2 * Ib / h * pair, rho_J * h * lumped)):
        ke[np.ix_(dofs, dofs)] += k
        me[np.ix_(dofs, dofs)] += m
    # Bending: v with theta_z = dv/dx, w with theta_y = -dw/dx.
    for dofs, sign in (([1, 5, 7, 11], 1.0), ([2, 4, 8, 10], -1.0)):
        S = np.diag([1.0, sign, 1.0, sign])
        ke[np.ix_(dofs, dofs)] += S @ kb @ S
        me[np.ix_(dofs, dofs)] += S @ mb @ S
    n = nx * ny
    K, M = np.zeros((6 * n, 6 * n)), np.zeros((6 * n, 6 * n))
    for i in range(nx):
        for j in range(ny):
            for i2, j2 in ((i, j + 1), (i + 1, j)):
                if i2 >= nx or j2 >= ny:
                    continue
                ex = np.array([i2 - i, j2 - j, 0.0])
                C = np.array([ex, np.cross([0.0, 0.0, 1.0], ex), [0.0, 0.0, 1.0]])
                T = np.kron(np.eye(4), C)
                d = np.r_[6 * (i * ny + j) + np.arange(6), 6 * (i2 * ny + j2) + np.arange(6)]
                K[np.ix_(d, d)] += T.T @ ke @ T
                M[np.ix_(d, d)] += T.T @ me @ T
    labels = [f"{k + 1}:+{c}" for k in range(n) for c in ("X", "Y", "Z", "RX", "RY", "RZ")]
    return M, K, labels


@pytest.fixture(scope="module")
def plate():
    M, K, labels = beam_plate()
    z = np.arange(2, M.shape[0], 6)  # the 45 out-of-plane DOFs
    out_of_plane = np.sort(np.r_[z, z + 1, z + 2])  # Z, RX, RY: decoupled from X, Y, RZ
    return M, K, labels, z, out_of_plane


def quiet(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fn(*args, **kwargs)


def test_sdynpy_plate_to_its_out_of_plane_dofs_needs_no_shift_and_matches_sdynpy(plate):
    M, K, labels, z, _ = plate
    with pytest.warns(UnobservedMotionWarning,
                      match=r"3 motion\(s\) .* AUTOSPC does, at DOFs \d+ \(\d+:\+(X|Y|RZ)\)"):
        red = condense(M, K, z, method="guyan", labels=labels)
    wn = red.natural_frequencies() / (2 * np.pi)
    np.testing.assert_allclose(wn[:3], 0.0, atol=1e-3)  # the out-of-plane rigid-body modes
    np.testing.assert_allclose(wn[3:9], SDYNPY_GUYAN_HZ, rtol=1e-9)
    np.testing.assert_allclose((np.trace(red.M), np.trace(red.K)), SDYNPY_GUYAN_TRACES,
                               rtol=1e-9)


@pytest.mark.parametrize("method", ["guyan", "irs", "spectral"])
def test_a_decoupled_in_plane_part_condenses_as_if_it_were_removed(plate, method):
    M, K, _, z, oop = plate
    w = 2 * np.pi * np.linspace(5.0, 250.0, 120)
    with pytest.warns(UnobservedMotionWarning, match="in-plane"):
        full = quiet_except(UnobservedMotionWarning, condense, M, K, z, w, method=method)
    # The model without the in-plane DOFs: Z is at the same positions of the kept DOFs.
    Mo, Ko = M[np.ix_(oop, oop)], K[np.ix_(oop, oop)]
    alone = quiet(condense, Mo, Ko, np.searchsorted(oop, z), w, method=method)
    np.testing.assert_allclose(full.K, alone.K, rtol=1e-9, atol=1e-9 * abs(alone.K).max())
    np.testing.assert_allclose(full.M, alone.M, rtol=1e-7, atol=1e-7 * abs(alone.M).max())


def quiet_except(category, fn, *args, **kwargs):
    """Call ``fn``, letting warnings of ``category`` through and silencing the rest."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = fn(*args, **kwargs)
    for c in caught:
        if issubclass(c.category, category):
            warnings.warn(c.message, c.category, stacklevel=2)
    return out


def test_every_method_keeps_the_rigid_body_modes_its_coordinates_see(plate):
    M, K, _, z, _ = plate
    w = 2 * np.pi * np.linspace(5.0, 250.0, 100)
    for method in ("guyan", "irs", "iterated-irs", "serep", "spectral"):
        res = quiet(condense, M, K, z, w, method=method, full_output=True)
        # Six rigid-body modes, three of them out of plane (seen at Z), three in plane.
        assert (res.rigid_body_modes, res.reduced_rigid_body_modes) == (6, 3), method
        np.testing.assert_allclose(res.reduced_natural_frequencies[:3], 0.0, atol=1e-2)
        assert res.reduced_natural_frequencies[3] > 0.99 * 2 * np.pi * 67.48


@pytest.mark.parametrize("method", ["guyan", "irs", "iterated-irs", "serep", "spectral"])
def test_a_free_free_beam_keeps_both_rigid_body_modes_at_zero(method):
    beam = clamped_beam(30, ends="free-free")
    r = [0, 20, 40, 60]  # translations at both ends and two inside
    wn = beam.natural_frequencies()
    w = np.linspace(0.2 * wn[2], 0.5 * (wn[3] + wn[4]), 150)
    res = quiet(condense, beam.M, beam.K, r, w, method=method, full_output=True)
    assert res.rigid_body_modes == 2 and res.reduced_rigid_body_modes == 2
    assert res.constrained_dofs is None
    np.testing.assert_allclose(res.reduced_natural_frequencies[:2], 0.0, atol=1e-5 * wn[2])
    np.testing.assert_allclose(res.reduced_natural_frequencies[2], wn[2], rtol=2e-2)


def test_a_mechanism_coupled_to_the_retained_coordinates_is_refused_naming_its_dofs(plate):
    M, K, labels, z, _ = plate
    # One corner's Z alone: the plate can still rock about that corner, and the rocking
    # pulls on it through the consistent mass; the in-plane motions are decoupled.
    with pytest.raises(SingularPartitionError,
                       match=r"rigid-body motion\(s\) or mechanism\(s\) whose inertia couples"
                       r".*further motion\(s\), decoupled .*moves DOFs \d+ \(\d+:\+(Z|RX|RY)\)"
                       r".*Retain one of DOFs \d+ \(\d+:\+Z\).*shift=") as exc:
        condense(M, K, z[:1], method="guyan", labels=labels)
    # The DOFs named first move most: Z at the corners far from the retained one.
    named = [int(t) for t in str(exc.value).split("Retain one of DOFs ")[1].split(" (")[:1]]
    far = [labels.index(f"{k}:+Z") for k in (44, 45, 41, 5)]
    assert named[0] in far


def test_a_large_sparse_decoupled_part_is_found_by_the_sparse_eigensolver():
    # A free-free 25 x 25 frame (1875 DOFs) beside a grounded 6-mass chain, the chain's
    # masses retained: the frame's three rigid-body motions make K_SS singular.
    frame = grid_frame(25, 25, support="free")
    ch = chain([1.0, 2.0, 1.5, 1.0, 2.0, 1.0], [100.0, 80.0, 120.0, 90.0, 70.0, 60.0])
    M = sp.block_diag([ch.M, frame.M], format="csr")
    K = sp.block_diag([ch.K, frame.K], format="csr")
    with pytest.warns(UnobservedMotionWarning, match=r"3 motion\(s\)"):
        res = condense(M, K, [1, 3, 5], method="guyan", full_output=True)
    alone = condense(ch.M, ch.K, [1, 3, 5], method="guyan")
    np.testing.assert_allclose(res.model.K, alone.K, rtol=1e-10)
    np.testing.assert_allclose(res.model.M, alone.M, rtol=1e-10)
    assert len(res.constrained_dofs) == 3 and min(res.constrained_dofs) >= 6


def test_serep_keeps_the_lowest_modes_the_out_of_plane_dofs_see_and_says_which_it_skipped(plate):
    M, K, _, z, _ = plate
    lam, psi = sla.eigh(K, M)
    with pytest.warns(UnobservedMotionWarning,
                      match=r"SEREP skipped mode\(s\) .*3 \(0 rad/s\).*vanish at the retained"):
        res = quiet_except(UnobservedMotionWarning, condense, M, K, z,
                           2 * np.pi * np.linspace(5.0, 400.0, 60), method="serep",
                           full_output=True)
    # The in-plane rigid-body modes (3, 4, 5 after rotating the six) and the in-plane elastic
    # modes of the band (14, 15: zero at every Z) are left out; 45 observed modes kept.
    assert res.serep_skipped[:5] == (3, 4, 5, 14, 15) and len(res.serep_modes) == 45
    assert np.linalg.eigvalsh(res.model.M).min() > 0  # was singular before
    # SEREP is exact at the modes it keeps.
    kept = np.sqrt(np.clip(lam[[j for j in res.serep_modes if j > 5]], 0, None))
    np.testing.assert_allclose(res.reduced_natural_frequencies[3:], kept, rtol=1e-8)


def test_serep_refuses_when_the_lowest_modes_hold_too_few_it_can_see():
    # A soft 12-mass chain beside a stiff 2-mass oscillator, the oscillator retained: the
    # lowest 10 modes (the candidates for R = 2) are all the chain's.
    soft = chain(np.ones(12), np.full(12, 10.0))
    stiff = chain([1.0, 1.0], [1e6, 1e6])
    M, K = sla.block_diag(soft.M, stiff.M), sla.block_diag(soft.K, stiff.K)
    with pytest.raises(RedundantCoordinateError,
                       match=r"lowest 10 modes .* observe only 0 independent"):
        condense(M, K, [12, 13], method="serep")
    # Naming the oscillator's modes works.
    red = condense(M, K, [12, 13], method="serep", modes=[12, 13])
    np.testing.assert_allclose(red.natural_frequencies(),
                               System(M, K).natural_frequencies()[12:], rtol=1e-10)


def test_lumped_mass_model_with_massless_rotations_condenses_without_a_cholesky_factor():
    from specbasis.examples import beam_translations

    beam = clamped_beam(20)
    M, K = np.asarray(beam.M, dtype=float), np.asarray(beam.K, dtype=float)
    t = beam_translations(20)
    lumped = np.zeros_like(M)
    lumped[t, t] = M[t].sum(axis=1)  # rotations massless: M is only semi-definite
    # Independent truth: with the rotations massless, the static condensation onto every
    # translation is exact; its (positive definite) eigenproblem by LAPACK.
    r = np.setdiff1d(np.arange(K.shape[0]), t)
    Kt = K[np.ix_(t, t)] - K[np.ix_(t, r)] @ np.linalg.solve(K[np.ix_(r, r)], K[np.ix_(r, t)])
    exact = np.sqrt(sla.eigh(Kt, lumped[np.ix_(t, t)], eigvals_only=True)[:4])
    omega = np.linspace(1.0, 0.8 * exact[3], 200)
    result = condense(lumped, K, t[[4, 9, 14, 19]], omega, method="serep", full_output=True)
    np.testing.assert_allclose(result.model.natural_frequencies(), exact, rtol=1e-9)
