"""The window an FRF was estimated under: recorded, carried by its file, undone in the model.

Truths: the closed form of a viscous (hysteretic) system's transfer function at
``s = σ + iω``, the FRF of ``(M, C + 2σM, K + σC + σ²M)``, and an impact test simulated
in the time domain (``scipy.signal.lsim``, exact for its piecewise-linear force) whose
noise-free, unwindowed estimate sets the error the simulation itself leaves.
"""

import json
import warnings

import numpy as np
import pytest
import scipy.signal as sg

from specbasis import (
    FRFData,
    SpecbasisError,
    System,
    TimeData,
    bootstrap_identify,
    estimate_frf,
    identify_complex_stiffness,
    identify_damping,
    identify_mass,
    read_frf,
    write_frf,
)
from specbasis.cli import main
from specbasis.examples import random_system
from specbasis.windows import PREFIX, Window, decode, encode

SIGMA = 0.3  # 1/s: a tenth of the lowest mode's 2.5 rad/s, so that K' = K + σC + σ²M ≠ K shows
W = np.linspace(0.5, 12.0, 150)


@pytest.fixture(scope="module")
def viscous():
    return random_system(3, rng=1, damping="viscous", band=(1.0, 10.0))


def at_s(M, K, s, C=None, D=None):
    """``(M s² + C s + K + iD)⁻¹`` at each ``s``, by numpy's dense inverse."""
    Z = M[None] * s[:, None, None] ** 2 + K[None] + 0j
    if C is not None:
        Z = Z + C[None] * s[:, None, None]
    if D is not None:
        Z = Z + 1j * D[None]
    return np.linalg.inv(Z)


def rel(A, B):
    return np.linalg.norm(A - B) / np.linalg.norm(B)


# --- the record ------------------------------------------------------------------------------

@pytest.mark.parametrize("window", [Window("force+exponential", 4.605170185988091),
                                    Window("exponential", 1e-300), Window("hann"),
                                    Window("exponential", 0.1 + 0.2)])
def test_a_window_round_trips_bit_for_bit_through_one_id_line(window):
    line = encode(window)
    assert line.startswith(PREFIX) and len(line) <= 80  # a UFF 58 ID line is 80 characters
    back = decode(line.ljust(80))  # fixed-width readers pad with blanks
    assert back == window and back.decay == window.decay


def test_other_lines_are_no_window_and_damaged_records_are_refused():
    assert decode("NONE") is None and decode("averages 8") is None
    with pytest.raises(SpecbasisError, match=r"ID line 5: .* is not a window record"):
        decode(f"{PREFIX} exponential 4.6", where="ID line 5")
    with pytest.raises(SpecbasisError, match=r"gives the decay 'x', not a number"):
        decode(f"{PREFIX} exponential decay x 1/s")
    with pytest.raises(SpecbasisError, match=r"kind 'cosine' is not one of"):
        decode(f"{PREFIX} cosine decay 0.0 1/s")


@pytest.mark.parametrize(("kind", "decay", "match"), [
    ("hann", 1.0, r"does not fit kind 'hann': expected decay 0"),
    ("exponential", -1.0, r"expected a decay rate >= 0"),
    ("exponential", float("inf"), r"expected a decay rate >= 0"),
    ("triangle", 0.0, r"kind 'triangle' is not one of"),
])
def test_a_window_that_cannot_be_is_refused(kind, decay, match):
    with pytest.raises(SpecbasisError, match=match):
        Window(kind, decay)


def test_frfdata_carries_the_window_through_its_files_and_derived_data(viscous, tmp_path):
    win = Window("force+exponential", 2.5)
    frf = FRFData(viscous.frf(W), W, window=win)
    back = read_frf(write_frf(tmp_path / "f.npz", frf))
    assert back.window == win
    for derived in (back.select(band=(1.0, 3.0)), back.as_kind("accelerance"),
                    back.transposed(), back.fold_directions()):
        assert derived.window == win
    assert read_frf(write_frf(tmp_path / "none.npz", FRFData(frf.H, W))).window is None
    # UFF 58 keeps it in the free-text ID line 5 of each record, 58 and 58b alike.
    for binary in (False, True):
        uff = read_frf(write_frf(tmp_path / f"f{binary}.uff", frf, binary=binary))
        assert uff.window == win
        assert read_frf(write_frf(tmp_path / f"n{binary}.uff", FRFData(frf.H, W),
                                  binary=binary)).window is None
    with pytest.raises(SpecbasisError, match=r"window: expected a specbasis.windows.Window"):
        FRFData(frf.H, W, window="exponential")


def test_an_archive_whose_window_is_not_a_record_is_refused(viscous, tmp_path):
    labels = np.array(["1:+X", "2:+X", "3:+X"])
    np.savez(tmp_path / "bad.npz", H=viscous.frf(W), omega=W, kind=np.array("receptance"),
             responses=labels, references=labels, window=np.array("exponential 4.6"))
    with pytest.raises(SpecbasisError, match=r"bad\.npz.* has a 'window' that is not a window "
                                             r"record"):
        read_frf(tmp_path / "bad.npz")


# --- the physics: the windowed FRF is H at s = σ + iω ------------------------------------------

def test_the_windowed_frf_is_that_of_the_shifted_viscous_system(viscous):
    M, C, K = viscous.M, viscous.C, viscous.K
    shifted = System(M, K + SIGMA * C + SIGMA**2 * M, C=C + 2 * SIGMA * M)
    # Same matrices, same lines: rounding only (the FRFs are of order 1 / |Z|).
    assert rel(shifted.frf(W), at_s(M, K, SIGMA + 1j * W, C=C)) < 1e-12
    # Every pole moves left by σ: the shifted system's poles are the structure's minus σ.
    poles = np.sort_complex(viscous.damped_modes().eigenvalues)
    moved = np.sort_complex(shifted.damped_modes().eigenvalues)
    np.testing.assert_allclose(moved, poles - SIGMA, rtol=1e-10)


# --- an impact test simulated in time ---------------------------------------------------------

FS = 4096.0  # Hz: 100 samples per period of the top mode at 33 Hz
BAND = (2 * np.pi * 4.0, 2 * np.pi * 60.0)


@pytest.fixture(scope="module")
def impact():
    """A 3-DOF viscous model (modes 13-33 Hz, ζ = 2 %), driven at DOF 1 by a 0.2 ms pulse."""
    system = random_system(3, rng=1, damping="viscous", band=(2 * np.pi * 8, 2 * np.pi * 40))
    M, C, K = system.M, system.C, system.K
    A = np.block([[np.zeros((3, 3)), np.eye(3)],
                  [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    B = np.vstack([np.zeros((3, 1)), np.linalg.solve(M, np.eye(3)[:, :1])])
    state = sg.StateSpace(A, B, np.hstack([np.eye(3), np.zeros((3, 3))]), np.zeros((3, 1)))

    def test(seconds, **options):
        t = np.arange(int(seconds * FS)) / FS
        f = np.exp(-(((t - 0.01) / 2e-4) ** 2))
        _, y, _ = sg.lsim(state, f, t)  # exact for the force linear between samples
        td = TimeData(np.vstack([f, y.T]), fs=FS, labels=["hammer", "1:+Z", "2:+Z", "3:+Z"],
                      quantities=["force"] + ["displacement"] * 3,
                      excitation=[True, False, False, False])
        # detrend=None: the mean of a displacement record is no offset to take away.
        est = estimate_frf(td, detrend=None, **options)
        return FRFData(est.H, est.omega, est.kind, est.responses, ["1:+Z"],
                       window=est.window).select(band=BAND)

    return system, test


def damping_error(frf, system, **options):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the simulation's own misfit says "model error"
        r = identify_damping(frf, system.M, system.K, full_output=True, **options)
    return rel(r.matrix, system.C), r


def test_the_estimate_under_an_exponential_window_is_h_at_sigma_plus_i_omega(impact):
    system, test = impact
    frf = test(2.0, window="exponential", exponential_decay=1e-4)
    sigma = frf.window.decay
    assert frf.window.kind == "exponential"
    assert sigma == pytest.approx(np.log(1e4) * FS / (2.0 * FS - 1), rel=1e-12)
    H = frf.H[:, :, 0]

    def H_at(s):
        return at_s(system.M, system.K, s, C=system.C)[:, :, 0]

    # +σ: within the simulation's error (the linear force between samples, about 1e-4);
    # -σ, the other sign, and no shift are off by the window's whole effect.
    assert rel(H, H_at(sigma + 1j * frf.omega)) < 3e-4
    assert rel(H, H_at(-sigma + 1j * frf.omega)) > 0.3
    assert rel(H, H_at(1j * frf.omega)) > 0.3


def test_damping_of_a_windowed_impact_test_is_within_the_noise_free_truths_error(impact):
    system, test = impact
    # The truth: the same test, unwindowed, 10 s (the response decays to e^-17): what the
    # simulation itself leaves in C.
    truth, _ = damping_error(test(10.0, window="rect"), system)
    frf = test(2.0, window="exponential", exponential_decay=1e-4)
    two_sigma_M = 2 * frf.window.decay * system.M
    corrected, r = damping_error(frf, system)
    assert r.window_corrected and r.window == frf.window
    assert "is undone" in r.window_note
    # The windowed lines see the simulation's error at s = σ + iω, where the force's
    # interpolation kernel gains an imaginary part that reads as damping (about σ Δt² K / 6):
    # twice the truth's error here, measured 2.0x.
    assert truth < 2e-4 and corrected < 3 * truth
    # Without the correction the identified C is the windowed FRFs': C + 2σM, up to what
    # the fixed K cannot take of K' = K + σC + σ²M (σ/ω ≈ 0.05 at the lowest mode).
    plain, r0 = damping_error(frf, system, window_correction=False)
    assert not r0.window_corrected and "not undone" in r0.window_note
    size = np.linalg.norm(two_sigma_M)  # 1.3 x that of C: decay to 1e-4 over 2 s
    assert np.linalg.norm(r0.matrix - system.C - two_sigma_M) < 0.2 * size
    assert plain > 0.8 * size / np.linalg.norm(system.C) > 1.0


# --- every identification undoes it exactly ----------------------------------------------------

@pytest.mark.parametrize("refine", [True, False])
def test_every_identification_undoes_the_window_exactly(viscous, refine):
    M, C, K = viscous.M, viscous.C, viscous.K
    s = SIGMA + 1j * W
    win = Window("exponential", SIGMA)
    frf = FRFData(at_s(M, K, s, C=C), W, window=win)
    D = 0.05 * K
    hysteretic = FRFData(at_s(M, K, s, D=D), W, window=win)
    options = dict(noise=0, refine=refine)
    # Noise-free closed forms: the estimators are exact, to rounding (1e-9 of each matrix).
    assert rel(identify_damping(frf, M, K, **options), C) < 1e-9
    assert rel(identify_damping(frf, M, K, weighting="none", **options), C) < 1e-9
    assert rel(identify_mass(frf, K, C=C, **options), M) < 1e-9
    assert rel(identify_damping(hysteretic, M, K, model="hysteretic", **options), D) < 1e-9
    assert rel(identify_complex_stiffness(hysteretic, M, **options), K + 1j * D) < 1e-9
    assert rel(identify_mass(hysteretic, K, D=D, **options), M) < 1e-9
    # Uncorrected, the hysteretic D takes the window's 2σωM (here ~ 2 x D itself).
    uncorrected = identify_damping(hysteretic, M, K, model="hysteretic", window_correction=False,
                                   **options)
    assert rel(uncorrected, D) > 0.5


def test_the_result_says_what_was_done_and_data_without_a_window_are_untouched(viscous):
    M, C, K = viscous.M, viscous.C, viscous.K
    plain = FRFData(viscous.frf(W), W, window=Window("force"))
    r = identify_damping(plain, M, K, noise=0, full_output=True)
    assert r.window == Window("force") and not r.window_corrected and r.window_note is None
    d = r.to_dict()
    assert d["window"] == {"kind": "force", "decay": 0.0} and d["window_corrected"] is False
    assert rel(r.matrix, C) < 1e-9
    with pytest.raises(SpecbasisError, match=r"window_correction: expected True or False"):
        identify_damping(plain, M, K, noise=0, window_correction="no")


def test_repeats_estimated_under_different_windows_are_refused(viscous):
    H = viscous.frf(W)
    a = FRFData(H, W, window=Window("exponential", 1.0))
    b = FRFData(H * (1 + 1e-3), W, window=Window("exponential", 2.0))
    with pytest.raises(SpecbasisError, match=r"repeats were estimated under different windows"):
        identify_damping([a, b], viscous.M, viscous.K, noise=0)


def test_the_command_line_undoes_the_window_its_file_records(viscous, tmp_path, capsys):
    from specbasis.io import write_matrix

    M, C, K = viscous.M, viscous.C, viscous.K
    win = Window("force+exponential", SIGMA)
    write_frf(tmp_path / "frf.npz", FRFData(at_s(M, K, SIGMA + 1j * W, C=C), W, window=win))
    write_matrix(tmp_path / "M.npy", M)
    write_matrix(tmp_path / "K.npy", K)
    base = ["identify", "damping", str(tmp_path / "frf.npz"), "--mass", str(tmp_path / "M.npy"),
            "--stiffness", str(tmp_path / "K.npy"), "--noise", "0", "--json"]
    for extra, corrected in (([], True), (["--no-window-correction"], False)):
        capsys.readouterr()
        assert main(base + ["--out", str(tmp_path / f"C{corrected}.npy")] + extra) == 0
        result = json.loads(capsys.readouterr().out)
        assert result["window_corrected"] is corrected
        assert result["window"] == {"kind": "force+exponential", "decay": SIGMA}
        C_found = np.load(tmp_path / f"C{corrected}.npy")
        if corrected:
            assert rel(C_found, C) < 1e-9
            assert result["fit_error"] < 1e-9  # the equation of motion at s = σ + iω
        else:
            off = np.linalg.norm(C_found - C - 2 * SIGMA * M)
            assert off < 0.3 * np.linalg.norm(2 * SIGMA * M)  # σ/ω up to 0.12 here
    assert main(base[:-1] + ["--out", str(tmp_path / "C.npy")]) == 0
    assert "  window: the data's force+exponential window, decay 0.3 1/s is undone" in \
        capsys.readouterr().out


@pytest.mark.parametrize("damping", ["viscous", "hysteretic"])
def test_validate_compares_the_model_where_the_windowed_frfs_were_measured(viscous, damping):
    # The structure's own model against its windowed FRFs (closed form at s = σ + iω):
    # exact to rounding with the window applied to the model, off by the window's damping
    # (2σM against a C of the same size here) without it, and it says which it did.
    from specbasis import System, validate

    M, C, K = viscous.M, viscous.C, viscous.K
    extra = {"C": C} if damping == "viscous" else {"D": 0.05 * K}
    truth = System(M, K, **extra)
    frf = FRFData(at_s(M, K, SIGMA + 1j * W, **extra), W, "receptance",
                  window=Window("force+exponential", SIGMA)).as_kind("accelerance")
    v = validate(truth, frf)
    assert v.overall_error < 1e-9
    assert "compared at s = 0.3 + i omega" in v.window_note
    assert v.to_dict()["window_note"] == v.window_note
    off = validate(truth, frf, window_correction=False)
    assert off.overall_error > 0.05 and "not applied" in off.window_note
    # Sparse models are seen through the window as dense ones are.
    import scipy.sparse as sp

    sparse = System(sp.csr_array(M), sp.csr_array(K),
                    **{k: sp.csr_array(a) for k, a in extra.items()})
    assert validate(sparse, frf, method="exact").overall_error < 1e-9
    # Without an exponential window nothing changes.
    plain = FRFData(truth.frf(W), W, window=Window("hann"))
    assert validate(truth, plain).window_note is None


def test_the_result_says_the_window_was_undone_when_variances_weight_the_fit(viscous):
    # Variances (here 1e-4 of |H|^2, informative) take another path through the pipeline:
    # the window's record must survive it (it was once overwritten by the variance warnings).
    M, C, K = viscous.M, viscous.C, viscous.K
    H = at_s(M, K, SIGMA + 1j * W, C=C)
    frf = FRFData(H, W, variance=1e-4 * np.abs(H) ** 2, window=Window("exponential", SIGMA))
    r = identify_damping(frf, M, K, refine=False, full_output=True)
    assert r.window_corrected and "undone" in r.window_note
    assert rel(r.matrix, C) < 1e-9  # noise-free data: exact whatever the weights


# --- the bootstrap resamples what the identification fits ------------------------------------

def test_bootstrap_intervals_of_windowed_frfs_are_of_the_structure(viscous):
    # Windowed FRFs with 1 % noise: every replicate is the identify function's own fit on
    # the drawn lines, at s = σ + iω, so the replicates scatter about the structure's C
    # (the estimate's error, 2 %), not about C + 2σM (the windowed FRFs' C, 60 % away).
    M, C, K = viscous.M, viscous.C, viscous.K
    rng = np.random.default_rng(3)
    H = at_s(M, K, SIGMA + 1j * W, C=C)
    H = H * (1 + 0.01 * (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape)))
    frf = FRFData(H, W, window=Window("exponential", SIGMA))
    shift = np.linalg.norm(2 * SIGMA * M)
    assert shift > 0.5 * np.linalg.norm(C)
    for weighting in ("column-norm", "none"):            # the fast path, both weightings
        with warnings.catch_warnings():
            warnings.simplefilter("error", RuntimeWarning)  # its self-check must hold
            res = bootstrap_identify("damping", frf, M, K, weighting=weighting, rng=4,
                                     n_resamples=100)
        np.testing.assert_array_equal(res.estimate,
                                      identify_damping(frf, M, K, weighting=weighting,
                                                       refine=False))
        assert np.linalg.norm(res.mean - C) < 0.05 * np.linalg.norm(C) < 0.1 * shift
        assert np.linalg.norm(res.std) < 0.05 * np.linalg.norm(C)
    # Repeats resampled whole (the generic path: each resample identified again).
    other = FRFData(at_s(M, K, SIGMA + 1j * W, C=C) * (1 + 0.01 * rng.standard_normal(H.shape)),
                    W, window=frf.window)
    res = bootstrap_identify("damping", [frf, other], M, K, method="repeats", rng=5,
                             n_resamples=20, weighting="column-norm")
    assert np.linalg.norm(res.mean - C) < 0.05 * np.linalg.norm(C)
    # window_correction=False: the windowed FRFs' own matrix, C + 2σM give or take K's part.
    plain = bootstrap_identify("damping", frf, M, K, rng=4, n_resamples=50,
                               window_correction=False)
    assert np.linalg.norm(plain.mean - C - 2 * SIGMA * M) < 0.3 * shift
    assert np.linalg.norm(plain.mean - C) > 0.5 * shift


def test_a_refined_bootstrap_of_windowed_or_weighted_frfs_is_refused_not_misfitted(viscous):
    M, C, K = viscous.M, viscous.C, viscous.K
    H = at_s(M, K, SIGMA + 1j * W, C=C)
    windowed = FRFData(H, W, window=Window("exponential", SIGMA))
    weighted = FRFData(at_s(M, K, 1j * W, C=C), W, variance=1e-6 * np.abs(H) ** 2)
    for frf, cause in ((windowed, "an exponential window"), (weighted, "variances")):
        with pytest.raises(SpecbasisError, match=f"refine: .*carry {cause} cannot be redone"):
            bootstrap_identify("damping", frf, M, K, refine=True, n_resamples=5, rng=0)
