"""Tests of specbasis.frfestimate and specbasis.spectra: FRFs estimated from time data.

Two kinds of truth. A peer implementation, sdypy-FRF (pyFRF), on a real hammer recording
(data/hammer-impacts, see its README): the same records and settings give the same H1, H2,
Hv and coherence. Closed forms on simulated systems: a periodic (block-circular) force
makes each block's response DFT exactly H(ω_k) F_k, so noise-free H1 is the true FRF to
round-off; with noise, the textbook bias, coherence and variance results of Bendat & Piersol.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
import scipy.signal

from specbasis import System
from specbasis.errors import (
    CoherentReferencesError,
    ExcitationBandWarning,
    SaturationWarning,
    SpecbasisError,
)
from specbasis.frfestimate import FRFEstimate, estimate_frf, frf_from_spectra
from specbasis.impacts import Impacts
from specbasis.spectra import cross_spectra
from specbasis.timedata import TimeData

HAMMER = (Path(__file__).resolve().parents[1] / "data" / "hammer-impacts"
          / "long_single_header_multi_ch.lvm.gz")
# The file's Delta_X, 0.000977, is 1/1024 s written with 6 decimals.
HAMMER_FS = 1024
HAMMER_RECORD = 8192
LABELS = ["F", "m_1", "m_2"]
QUANTITIES = ("force", "acceleration", "acceleration")


def rel_max(a, b) -> float:
    """Largest relative difference of ``a`` from ``b`` where ``b`` is above round-off."""
    a, b = np.asarray(a), np.asarray(b)
    m = np.abs(b) > 1e-12 * np.abs(b).max()
    return float(np.max(np.abs(a[m] - b[m]) / np.abs(b[m])))


@pytest.fixture(scope="module")
def recording():
    """The hammer recording: force and two accelerations, 2 x 8192 samples at 1024 Hz."""
    # LabVIEW text: 22 header lines, then an empty X_Value column and F, m_1, m_2.
    return np.loadtxt(HAMMER, skiprows=22, usecols=(1, 2, 3), delimiter="\t").T


@pytest.fixture(scope="module")
def hammer(recording):
    """Its two impacts (the file holds two triggered blocks of 8192 samples, back to back)."""
    records = recording.reshape(3, 2, HAMMER_RECORD).transpose(1, 0, 2)
    return Impacts(records, [0, HAMMER_RECORD], [85 / HAMMER_FS, (HAMMER_RECORD + 84) / HAMMER_FS],
                   (), HAMMER_FS, LABELS, (True, False, False), QUANTITIES)


def peer_frf(exc, resp, **options):
    """sdypy-FRF's object for force records ``exc`` (n_meas, n) and ``resp`` (n_meas, n_out, n)."""
    sdypy_frf = pytest.importorskip("sdypy.FRF")
    with warnings.catch_warnings():
        # It warns about its own deprecations and a force window on a response.
        warnings.simplefilter("ignore")
        return sdypy_frf.FRF(HAMMER_FS, exc=exc, resp=resp, resp_type="a", **options)


def peer_values(peer, estimator):
    """Its accelerance ``(n_freq, n_out, n_in)`` without the 0 Hz line (inf there, by /ω²)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return peer.get_FRF(estimator, frf_form="accelerance")[:, :, 1:].transpose(2, 0, 1)


# specbasis options -> sdypy-FRF's window argument, on the same two impact records. Its
# force window is a fraction of the record, its tuple windows apply to (force, response);
# it detrends after windowing, which only touches 0 Hz, so ours is off (detrend=None).
CUT = 245
MAPPINGS = {
    "rect": (dict(window="none"), "none"),
    "force": (dict(window="force", force_window=CUT / HAMMER_FS), (f"force:{CUT / HAMMER_RECORD!r}",
                                                                   "none")),
    "exponential": (dict(window="exponential", exponential_decay=0.01),
                    ("exponential:0.01", "exponential:0.01")),
}


@pytest.mark.parametrize("setting", MAPPINGS)
def test_h1_h2_hv_and_coherence_match_sdypy_frf_on_real_hammer_records(hammer, setting):
    ours, theirs = MAPPINGS[setting]
    peer = peer_frf(hammer.records[:, 0], hammer.records[:, 1:], window=theirs)
    coherence = peer.get_coherence()[:, 1:].T
    for estimator in ("H1", "H2", "Hv"):
        est = estimate_frf(hammer, estimator=estimator, detrend=None, full_output=True, **ours)
        assert est.n_averages == 2
        assert est.frf.kind == "accelerance"
        assert est.frf.responses == ("m_1", "m_2") and est.frf.references == ("F",)
        np.testing.assert_allclose(est.frf.omega, 2 * np.pi * peer.get_f_axis()[1:], rtol=1e-14)
        # Its Hv closed form loses digits to cancellation (1e-10 here; see the next test).
        assert rel_max(est.frf.H, peer_values(peer, estimator)) < 1e-8
        assert rel_max(est.coherence[:, :, 0], coherence) < 1e-8


def test_hv_for_one_reference_is_the_closed_form_total_least_squares_solution(hammer):
    # Shin & Hammond's Hv (noise ratio 1), written without the cancellation of Gyy - Gxx:
    # Hv = 2 G_yx / (G_xx - G_yy + √((G_xx - G_yy)² + 4 |G_yx|²)).
    for scale in (1e-3, 1.0, 1e3):                              # response units vs force units
        records = hammer.records * [[1.0], [scale], [scale]]
        sp = cross_spectra(records[:, :1], records[:, 1:], HAMMER_FS, window="rect")
        sp = sp.positive_lines()
        Gxx, Gyy, Gyx = sp.Gxx[:, 0, 0].real[:, None], sp.Gyy, sp.Gyx[:, :, 0]
        root = np.sqrt((Gxx - Gyy) ** 2 + 4 * np.abs(Gyx) ** 2)
        closed = np.where(Gxx >= Gyy, 2 * Gyx / (Gxx - Gyy + root),
                          (Gyy - Gxx + root) / (2 * Gyx.conj()))
        assert rel_max(frf_from_spectra(sp, "Hv")[0][:, :, 0], closed) < 1e-13


def test_windows_change_the_estimate_so_the_agreement_is_not_trivial(hammer):
    rect, force, expo = (estimate_frf(hammer, detrend=None, **MAPPINGS[s][0]) for s in MAPPINGS)
    assert rel_max(force.H, rect.H) > 1e-3 and rel_max(expo.H, rect.H) > 1e-2
    assert np.max(np.abs(force.coherence - rect.coherence)) > 1e-3


def test_welch_segments_match_sdypy_frf_on_the_continuous_recording(recording):
    td = TimeData(recording, HAMMER_FS, LABELS, quantities=QUANTITIES)
    peer = peer_frf(recording[0], recording[1:][None], window="none", nperseg=1024,
                    noverlap=512, fft_len=1024)
    for estimator in ("H1", "H2", "Hv"):
        est = estimate_frf(td, estimator=estimator, window="rect", segment=1024, overlap=0.5,
                           full_output=True)
        assert est.n_averages == 31
        assert rel_max(est.frf.H, peer_values(peer, estimator)) < 1e-8
    assert rel_max(est.coherence[:, :, 0], peer.get_coherence()[:, 1:].T) < 1e-8


def test_hann_welch_spectra_match_scipy_csd(recording):
    x, y = recording[0], recording[1]
    sp = cross_spectra(x, y, HAMMER_FS, window="hann", segment=1024, overlap=0.5)
    _, Pxx = scipy.signal.welch(x, HAMMER_FS, nperseg=1024)
    _, Pyx = scipy.signal.csd(x, y, HAMMER_FS, nperseg=1024)     # E[conj(X) Y] = our G_yx
    _, Cxy = scipy.signal.coherence(x, y, HAMMER_FS, nperseg=1024)
    assert rel_max(sp.Gxx[:, 0, 0], Pxx) < 1e-12
    assert rel_max(sp.Gyx[:, 0, 0], Pyx) < 1e-12
    H, coherence, _, _ = frf_from_spectra(sp.positive_lines())
    assert rel_max(H[:, 0, 0], (Pyx / Pxx)[1:]) < 1e-12
    assert rel_max(coherence[:, 0, 0], Cxy[1:]) < 1e-12


def test_mimo_h1_h2_and_multiple_coherence_match_sdypy_frf():
    rng = np.random.default_rng(3)
    x = rng.standard_normal((4, 2, 2048))
    mix = np.array([[1.0, 0.3], [-0.4, 0.8]])
    y = np.einsum("ij,mjn->min", mix, x) + 0.2 * rng.standard_normal((4, 2, 2048))
    y[:, 1] = np.roll(y[:, 1], 3, axis=-1)                     # a delay: complex FRFs
    # Its "hann" is numpy's symmetric np.hanning, ours the periodic one of scipy's csd, so
    # the MIMO algebra is compared without a window: four records, four averages.
    peer = peer_frf(x, y, window="none")
    sp = cross_spectra(x, y, HAMMER_FS, window="rect", response_matrix=True).positive_lines()
    for estimator in ("H1", "H2"):
        H, _, multiple, _ = frf_from_spectra(sp, estimator)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            theirs = peer.get_FRF(estimator, frf_form="receptance")[:, :, 1:]
        # It returns receptance: accelerance over (iω)², undone here.
        theirs = (theirs * (2j * np.pi * peer.get_f_axis()[1:]) ** 2).transpose(2, 0, 1)
        assert rel_max(H, theirs) < 1e-8
    assert rel_max(multiple, np.real(peer.get_coherence()[:, 1:].T)) < 1e-8


# --- closed-form truths on simulated systems ------------------------------------------------

FS = 200.0
BLOCK = 255            # odd: no Nyquist line, where a real signal's DFT cannot hold H F


def two_dof():
    M = np.diag([1.0, 0.5])
    K = 1e4 * np.array([[2.0, -1.0], [-1.0, 1.0]])
    return System(M, K, C=0.02 * K / 100 + 0.5 * M)


def block_responses(H, forces):
    """Responses (n_blocks, n_out, BLOCK) of each block taken as one period of a periodic force."""
    F = np.fft.rfft(forces, axis=-1)                            # (n_blocks, n_in, n_freq)
    return np.fft.irfft(np.einsum("fij,bjf->bif", H, F), n=forces.shape[-1], axis=-1)


def block_data(forces, responses, quantity="displacement"):
    """One TimeData of the blocks back to back, forces first."""
    data = np.concatenate([forces, responses], axis=1).transpose(1, 0, 2).reshape(
        forces.shape[1] + responses.shape[1], -1)
    n_in, n_out = forces.shape[1], responses.shape[1]
    labels = [f"f{j}" for j in range(n_in)] + [f"y{i}" for i in range(n_out)]
    return TimeData(data, FS, labels, quantities=["force"] * n_in + [quantity] * n_out)


def true_frf(system, n=BLOCK):
    omega = 2 * np.pi * np.fft.rfftfreq(n, 1 / FS)
    return omega, system.frf(omega)


def test_h1_recovers_the_true_frf_of_periodic_random_forcing_to_round_off():
    omega, H = true_frf(two_dof())
    forces = np.random.default_rng(1).standard_normal((6, 1, BLOCK))
    td = block_data(forces, block_responses(H[:, :, :1], forces))
    frf = estimate_frf(td, window="rect", segment=BLOCK, overlap=0.0)
    assert frf.kind == "receptance"
    np.testing.assert_allclose(frf.omega, omega[1:], rtol=1e-14)
    assert rel_max(frf.H, H[1:, :, :1]) < 1e-10
    assert np.all(frf.coherence > 1 - 1e-10)
    assert np.all(frf.variance <= 1e-12 * np.abs(frf.H) ** 2)


def test_mimo_h1_recovers_a_2x2_frf_from_two_uncorrelated_forces():
    _, H = true_frf(two_dof())
    forces = np.random.default_rng(2).standard_normal((8, 2, BLOCK))
    td = block_data(forces, block_responses(H, forces))
    est = estimate_frf(td, window="rect", segment=BLOCK, overlap=0.0, full_output=True)
    assert est.frf.H.shape == (BLOCK // 2, 2, 2) and est.frf.references == ("f0", "f1")
    assert rel_max(est.frf.H, H[1:]) < 1e-10
    assert np.all(est.multiple_coherence > 1 - 1e-10)
    # Square MIMO H2 on noise-free data is the truth as well.
    assert rel_max(estimate_frf(td, estimator="H2", window="rect", segment=BLOCK,
                                overlap=0.0).H, H[1:]) < 1e-8


def test_coherent_forces_raise_coherent_references_error_naming_them():
    _, H = true_frf(two_dof())
    f = np.random.default_rng(4).standard_normal((8, 1, BLOCK))
    forces = np.concatenate([f, -0.5 * f], axis=1)             # one source drives both
    td = block_data(forces, block_responses(H, forces))
    with pytest.raises(CoherentReferencesError, match=r"'f0', 'f1'.*coherent.* Hz"):
        estimate_frf(td, window="rect", segment=BLOCK, overlap=0.0)
    # One average cannot separate two references, however independent they are.
    forces = np.random.default_rng(4).standard_normal((1, 2, BLOCK))
    with pytest.raises(CoherentReferencesError, match="average more segments"):
        estimate_frf(block_data(forces, block_responses(H, forces)), window="rect")


def sdof_noise_case(rng, n_blocks, noise):
    """SDOF receptance driven by white force (σ = 1), white output noise of std ``noise``."""
    system = System(np.eye(1), np.eye(1) * (2 * np.pi * 20) ** 2, C=np.eye(1) * 2 * 0.05
                    * 2 * np.pi * 20)
    _, H = true_frf(system)
    forces = rng.standard_normal((n_blocks, 1, BLOCK))
    y = block_responses(H, forces)
    y += noise * np.abs(H).max() * rng.standard_normal(y.shape)
    return block_data(forces, y), H[1:], noise * np.abs(H).max()


def test_output_noise_leaves_h1_unbiased_biases_h2_up_and_drops_coherence_to_s_over_s_plus_n():
    rng = np.random.default_rng(5)
    td, H, sigma_n = sdof_noise_case(rng, 400, 0.1)
    options = dict(window="rect", segment=BLOCK, overlap=0.0)
    h1 = estimate_frf(td, **options)
    h2 = estimate_frf(td, estimator="H2", **options)
    # White signals have the densities G = 2 σ² / fs, so S / N = |H|² σ_f² / σ_n², σ_f = 1.
    S, N = np.abs(H[:, 0, 0]) ** 2, sigma_n ** 2
    gamma2 = S / (S + N)
    assert gamma2.min() < 0.01 and gamma2.max() > 0.98         # the case spans the range
    # Unbiased: the errors in units of their predicted std average to ~0 (std 1/√127).
    z1 = (h1.H - H) / np.sqrt(h1.variance)
    assert abs(np.mean(z1)) < 0.4 and np.mean(np.abs(z1) ** 2) == pytest.approx(1, abs=0.2)
    z2 = (h2.H - H) / np.sqrt(h1.variance)
    assert abs(np.mean(z2)) > 20
    # H2 = H / γ² on average: biased up by N / S (checked where γ² > 0.05, as it scatters).
    up = np.abs(h2.H[:, 0, 0] / H[:, 0, 0])
    assert np.median((up * gamma2)[gamma2 > 0.05]) == pytest.approx(1, abs=0.05)
    assert np.all(np.abs(h2.H) >= np.abs(h1.H))
    assert np.mean(np.abs(h1.coherence[:, 0, 0] - gamma2)) < 0.02
    assert np.max(np.abs(h1.coherence[:, 0, 0] - gamma2)) < 0.1


def test_variance_matches_the_monte_carlo_scatter_of_h1():
    rng = np.random.default_rng(6)
    n_rep, n_blocks = 200, 16
    errors, predicted = [], []
    for _ in range(n_rep):
        td, H, _ = sdof_noise_case(rng, n_blocks, 0.2)
        frf = estimate_frf(td, window="rect", segment=BLOCK, overlap=0.0)
        errors.append(np.abs(frf.H - H) ** 2)
        predicted.append(frf.variance)
    ratio = np.mean(errors, axis=0) / np.mean(predicted, axis=0)
    assert abs(np.mean(ratio) - 1) < 0.15
    assert np.mean(np.abs(ratio - 1) < 0.25) > 0.9


def test_hv_lies_between_h1_and_h2_with_noise_on_both_channels():
    rng = np.random.default_rng(7)
    td, H, _ = sdof_noise_case(rng, 50, 0.1)
    # Hv weighs force and response noise alike, so give the response units in which it is
    # of the force's size (as a µm would for a m).
    noisy = td.data * [[1.0], [1 / np.abs(H).max()]]
    noisy[0] += 0.3 * rng.standard_normal(noisy.shape[1])      # force noise too
    td = TimeData(noisy, FS, td.labels, quantities=td.quantities)
    h1, h2, hv = (estimate_frf(td, estimator=e, window="rect", segment=BLOCK, overlap=0.0).H
                  for e in ("H1", "H2", "Hv"))
    assert np.all(np.abs(h1) <= np.abs(hv) * (1 + 1e-12))
    assert np.all(np.abs(hv) <= np.abs(h2) * (1 + 1e-12))
    assert np.all(np.abs(hv) > np.abs(h1) * (1 + 1e-3))         # strictly, with noise
    # All three share G_yx's phase.
    np.testing.assert_allclose(np.angle(hv / h1), 0, atol=1e-9)
    np.testing.assert_allclose(np.angle(h2 / h1), 0, atol=1e-9)


def test_exponential_window_adds_its_decay_rate_to_the_poles_damping():
    # Discrete SDOF impulse response e^{-αk} sin(βk): the window r^k = e^{-σk/fs} on force
    # and response moves its poles to e^{-(α + σ/fs) ± iβ}, exactly, when the response
    # has died out within the record (here to e^{-0.03 * 4000} ~ 1e-52).
    n, alpha, beta = 4096, 0.03, 2 * np.pi * 0.1
    k = np.arange(n)
    h = np.exp(-alpha * k) * np.sin(beta * k)
    force = np.zeros(n)
    force[20:22] = [1.0, 0.5]                  # a short pulse, |F| >= 0.5 at every line
    resp = np.convolve(force, h)[:n]
    imp = Impacts(np.vstack([force, resp])[None], [0], [20 / FS], (), FS, ["F", "x"],
                  (True, False), ("force", "displacement"))
    est = estimate_frf(imp, window="exponential", exponential_decay=1e-3, detrend=None,
                       full_output=True)
    sigma = est.decay_rate
    assert sigma == pytest.approx(-np.log(1e-3) * FS / (n - 1), rel=1e-12)
    a = alpha + sigma / FS
    z1 = np.exp(-1j * est.frf.omega / FS)                       # z^-1 on the lines
    truth = z1 * np.exp(-a) * np.sin(beta) / (1 - 2 * np.exp(-a) * np.cos(beta) * z1
                                              + np.exp(-2 * a) * z1 ** 2)
    assert rel_max(est.frf.H[:, 0, 0], truth) < 1e-10
    assert "decay rate" in est.window


def test_force_window_removes_the_forces_baseline_not_its_mean():
    # A force sensor's offset c under the pulse: the force window's zeroed tail says the
    # force there is c, so c is removed; the record's mean (the pulse's area / n more)
    # would leave a step of -area/n over the window's open part (5 % errors measured).
    n, alpha, beta = 4096, 0.03, 2 * np.pi * 0.1
    k = np.arange(n)
    h = np.exp(-alpha * k) * np.sin(beta * k)
    pulse = np.zeros(n)
    pulse[20:22] = [1.0, 0.5]
    resp = np.convolve(pulse, h)[:n]
    imp = Impacts(np.vstack([pulse + 0.02, resp])[None], [0], [20 / FS], (), FS, ["F", "x"],
                  (True, False), ("force", "displacement"))
    est = estimate_frf(imp, window="force", force_window=0.5)   # detrend "constant"
    z1 = np.exp(-1j * est.omega / FS)
    truth = z1 * np.exp(-alpha) * np.sin(beta) / (1 - 2 * np.exp(-alpha) * np.cos(beta) * z1
                                                  + np.exp(-2 * alpha) * z1 ** 2)
    assert rel_max(est.H[:, 0, 0], truth) < 1e-9


# --- behaviour and inputs ------------------------------------------------------------------

def test_repeats_pool_their_segments_like_one_record_cut_at_the_same_places():
    rng = np.random.default_rng(8)
    data = rng.standard_normal((2, 3 * 512))
    quantities = ["force", "velocity"]
    whole = TimeData(data, FS, ["f", "v"], quantities=quantities)
    parts = [TimeData(data[:, i * 512:(i + 1) * 512], FS, ["f", "v"], quantities=quantities)
             for i in range(3)]
    a = estimate_frf(whole, segment=512, overlap=0.0, full_output=True)
    b = estimate_frf(parts, segment=512, overlap=0.0, full_output=True)
    c = estimate_frf(parts, window="hann", full_output=True)    # whole records, one each
    assert a.frf.kind == "mobility" and a.n_averages == b.n_averages == c.n_averages == 3
    for other in (b, c):
        np.testing.assert_allclose(other.frf.H, a.frf.H, rtol=1e-12)
        np.testing.assert_allclose(other.variance, a.variance, rtol=1e-10)


def test_auto_window_on_impacts_is_force_then_exponential_past_the_pulse(hammer):
    est = estimate_frf(hammer, full_output=True)
    assert isinstance(est, FRFEstimate) and est.estimator == "H1"
    assert est.window.startswith("force (cut-off ") and "+ exponential (to 0.01" in est.window
    cut = float(est.window.split("cut-off ")[1].split(" s")[0])
    assert 86 / HAMMER_FS < cut < 0.1                           # after both pulses, well before 8 s
    assert est.frf.coherence is not None and est.frf.variance is not None
    np.testing.assert_array_equal(est.coherence, est.frf.coherence)
    assert est.multiple_coherence.shape == est.frf.H.shape[:2]
    assert est.decay_rate == pytest.approx(np.log(100) * HAMMER_FS / (HAMMER_RECORD - 1))


def test_kind_argument_names_an_unknown_response_quantity(recording):
    td = TimeData(recording[:2, :2048], HAMMER_FS, ["F", "r"], quantities=["force", None])
    with pytest.raises(SpecbasisError, match=r"kind: .*'r'.*unknown"):
        estimate_frf(td)
    assert estimate_frf(td, kind="accelerance").kind == "accelerance"


def test_excitation_argument_picks_the_references(recording):
    td = TimeData(recording, HAMMER_FS, LABELS, quantities=[None, "acceleration", "acceleration"])
    frf = estimate_frf(td, excitation=["F"], segment=1024)
    assert frf.references == ("F",) and frf.responses == ("m_1", "m_2")


def _td(data, fs=FS, labels=("f", "y"), quantities=("force", "displacement")):
    return TimeData(data, fs, list(labels), quantities=list(quantities))


BAD_INPUTS = {
    "no excitation": (lambda d: _td(d, quantities=(None, "displacement")), {}, "excitation"),
    "no response": (lambda d: _td(d), {"excitation": ["f", "y"]}, "no response"),
    "segment too long": (lambda d: _td(d), {"segment": 5000}, "segment: 5000 samples"),
    "overlap 1": (lambda d: _td(d), {"segment": 256, "overlap": 1.0}, "overlap"),
    "fs of repeats": (lambda d: [_td(d), _td(d, fs=2 * FS)], {}, "fs"),
    "labels of repeats": (lambda d: [_td(d), _td(d, labels=("f", "z"))], {}, "labels"),
    "lengths of repeats": (lambda d: [_td(d), _td(d[:, :1000])], {}, "segment: .*lengths"),
    "mixed kinds": (lambda d: _td(np.vstack([d, d[1:]]), labels=("f", "a", "v"),
                                  quantities=("force", "acceleration", "velocity")), {},
                    "kind: the responses mix"),
    "segment on impacts": (lambda d: Impacts(d[None], [0], [0.0], (), FS, ["f", "y"],
                                             (True, False), ("force", "displacement")),
                           {"segment": 256}, "segment: Impacts"),
    "decay without exponential": (lambda d: _td(d), {"segment": 256, "exponential_decay": 0.1},
                                  "exponential_decay"),
    "decay above one": (lambda d: _td(d), {"window": "exponential", "exponential_decay": 2},
                        "exponential_decay"),
    "force window past the end": (lambda d: _td(d), {"window": "force", "force_window": 100.0},
                                  "force_window"),
    # Once a window of zeros: "carries no power", which named no cause.
    "force window under a sample": (lambda d: _td(d), {"window": "force", "force_window": 1e-320},
                                    r"force_window: 9\.99989e-321 s keeps no sample of the "
                                    r"force \(they are .* s apart\)"),
    "unknown estimator": (lambda d: _td(d), {"estimator": "H3"}, "estimator"),
    "unknown window": (lambda d: _td(d), {"window": "hamming"}, "window"),
    "zero force": (lambda d: _td(d * [[0.0], [1.0]]), {}, "excitation: 'f' carries no power"),
    "not a source": (lambda d: d, {}, "source"),
    "excitation not a force": (lambda d: _td(d, quantities=("force", "velocity")),
                               {"excitation": ["y"]}, r"excitation: .*y \(velocity\)"),
}


@pytest.mark.parametrize("case", BAD_INPUTS)
def test_bad_inputs_raise_errors_naming_the_argument(case):
    make, options, match = BAD_INPUTS[case]
    data = np.random.default_rng(9).standard_normal((2, 2048))
    with pytest.raises(SpecbasisError, match=match):
        estimate_frf(make(data), **options)


def test_h2_with_more_responses_than_references_is_refused_for_mimo():
    data = np.random.default_rng(10).standard_normal((5, 2048))
    td = TimeData(data, FS, ["f0", "f1", "y0", "y1", "y2"],
                  quantities=["force"] * 2 + ["displacement"] * 3)
    with pytest.raises(SpecbasisError, match="H2 .* needs as many"):
        estimate_frf(td, estimator="H2", segment=256)


def test_average_of_repeats_carries_the_variance_of_the_mean():
    from specbasis import FRFData, average_frfs

    rng = np.random.default_rng(2)
    w = np.linspace(1.0, 10.0, 50)
    H = 1 / (25 - w**2 + 1j * w)[:, None, None]
    sigma = 0.01
    reps = [FRFData(H + sigma * (rng.standard_normal(H.shape)
                                 + 1j * rng.standard_normal(H.shape)) / np.sqrt(2), w)
            for _ in range(8)]
    mean = average_frfs(reps)
    np.testing.assert_allclose(mean.H, np.mean([r.H for r in reps], axis=0))
    # E[scatter / (p (p-1))] = σ²/p: the variance of the mean, unbiased.
    assert np.mean(mean.variance) == pytest.approx(sigma**2 / 8, rel=0.15)
    with pytest.raises(SpecbasisError, match="holds the same values"):
        average_frfs([reps[0], reps[0]])
    with pytest.raises(SpecbasisError, match="is not a repeat"):
        average_frfs([reps[0], reps[1].select(band=(2.0, 9.0))])


def _mimo(rng, n=8192):
    """Two independent forces through two filters each into three responses, with noise."""
    f = rng.standard_normal((2, n))
    y = np.vstack([scipy.signal.lfilter([0.1], [1, -0.9], f[0])
                   + scipy.signal.lfilter([0.2], [1, -0.5], f[1]),
                   scipy.signal.lfilter([0.05], [1, -0.5], f[0]),
                   scipy.signal.lfilter([0.3, 0.1], [1, -0.2], f[1])])
    return np.vstack([f, y + 0.01 * rng.standard_normal(y.shape)])


_SCALES = [([1e300] * 5, FS), ([1e-300] * 5, FS), ([1.0] * 5, 1e300), ([1.0] * 5, 1e-300)]
_MIXED = ([1e200, 3e190, 1e250, 1e150, 1e180], FS)


# Hv weighs every channel's noise alike, so it depends on their units: not with _MIXED.
@pytest.mark.parametrize(("estimator", "scales", "fs"),
                         [(e, *c) for e in ("H1", "H2", "Hv") for c in _SCALES]
                         + [(e, *_MIXED) for e in ("H1", "H2")])
@pytest.mark.filterwarnings("error::RuntimeWarning")
def test_signals_and_rates_of_any_scale_give_the_frf_of_unit_ones(estimator, scales, fs):
    # Spectra square the samples: at 1e300 they overflowed to "H holds NaN"; the density's
    # 1/fs did the same far from 1 Hz. The channels are now taken at unit scale.
    data = _mimo(np.random.default_rng(5))
    labels = ["f0", "f1", "y0", "y1", "y2"]
    quantities = ["force"] * 2 + ["displacement"] * 3
    if estimator == "H2":  # square MIMO H2: as many responses as references
        data, labels, quantities = data[:4], labels[:4], quantities[:4]
        scales = scales[:4]
    base = estimate_frf(TimeData(data, FS, labels, quantities=quantities), segment=512,
                        estimator=estimator, full_output=True)
    s = np.asarray(scales)[:, None]
    got = estimate_frf(TimeData(data * s, fs, labels, quantities=quantities), segment=512,
                       estimator=estimator, full_output=True)
    k = len(labels) - 2
    ratio = s[2:] / s[None, :2, 0]                   # response over force, per FRF
    np.testing.assert_allclose(got.frf.H / ratio, base.frf.H, rtol=1e-9, atol=0)
    np.testing.assert_allclose(got.coherence, base.coherence, rtol=0, atol=1e-9)
    np.testing.assert_allclose(got.frf.variance / ratio**2, base.frf.variance, rtol=1e-6)
    np.testing.assert_allclose(got.frf.omega, base.frf.omega * fs / FS, rtol=1e-12)
    assert got.spectra.Gyx.shape == (base.frf.omega.size, k, 2)


def test_an_frf_beyond_the_float_range_is_refused_naming_its_channels():
    data = _mimo(np.random.default_rng(6))[[0, 2]]
    td = TimeData(data * [[1e-200], [1e200]], FS, ["f", "y"],
                  quantities=["force", "displacement"])
    with pytest.raises(SpecbasisError, match=r"source: the FRF of response y per force f is "
                                             r"beyond the float range"):
        estimate_frf(td, segment=512)


def test_signals_near_unit_size_are_estimated_bit_for_bit_as_before():
    # Channels within 2**±100 run as they are: the unit-scale path is not taken.
    data = _mimo(np.random.default_rng(7))
    td = TimeData(data, FS, ["f0", "f1", "y0", "y1", "y2"],
                  quantities=["force"] * 2 + ["displacement"] * 3)
    est = estimate_frf(td, segment=512, full_output=True)
    sp = cross_spectra(data[:2], data[2:], FS, segment=512).positive_lines()
    H, coh, _, var = frf_from_spectra(sp, "H1")
    np.testing.assert_array_equal(est.frf.H, H)
    np.testing.assert_array_equal(est.spectra.Gyx, sp.Gyx)


# --- Band-limited excitation, MIMO coherence, memory, saturation, float range (issues 23/24)

def band_forces(rng, n_blocks, n_in, lo=2.0, hi=80.0, n=BLOCK):
    """Periodic random forces (n_blocks, n_in, n): random spectra on the lines in [lo, hi] Hz."""
    f = np.fft.rfftfreq(n, 1 / FS)
    S = np.zeros((n_blocks, n_in, f.size), complex)
    band = (f >= lo) & (f <= hi)
    S[..., band] = (rng.standard_normal((n_blocks, n_in, band.sum()))
                    + 1j * rng.standard_normal((n_blocks, n_in, band.sum())))
    return np.fft.irfft(S, n=n, axis=-1), f, band


def estimate_warned(td, **options):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        est = estimate_frf(td, window="rect", segment=BLOCK, overlap=0.0, full_output=True,
                           **options)
    return est, [w for w in caught if w.category is ExcitationBandWarning]


def test_a_2_to_80_hz_periodic_random_test_keeps_its_band_and_leaves_out_the_rest():
    # Refused before: "'f0' carries no power at 50 line(s)". The lines outside the band carry
    # round-off alone (1e-32 of the band's power); they are left out with one warning.
    rng = np.random.default_rng(11)
    omega, H = true_frf(two_dof())
    forces, f, band = band_forces(rng, 16, 1)
    clean = block_responses(H[:, :, :1], forces)
    noise = 0.01 * clean.std() * rng.standard_normal(clean.shape)
    est, warned = estimate_warned(block_data(forces, clean + noise))
    assert len(warned) == 1
    kept = f"kept on {f[band][0]:.6g}-{f[band][-1]:.6g} Hz ({band.sum()} lines)"
    assert kept in str(warned[0].message) and "'f0' carries no power" in str(warned[0].message)
    np.testing.assert_allclose(est.frf.omega, 2 * np.pi * f[band], rtol=1e-14)
    # Within the noise of the closed form: H1's error against the truth, in units of its
    # standard deviation sqrt(variance), is the ratio of two noise terms with 16 averages
    # (about Student-like: median ~0.7, 4.5 sigma exceeded with probability ~1e-3 per value).
    z = np.abs(est.frf.H - H[band, :, :1]) / np.sqrt(est.frf.variance)
    assert 0.4 < np.median(z) < 1.2 and z.max() < 6
    # Noise-free, the same lines are the truth to round-off.
    exact, _ = estimate_warned(block_data(forces, clean))
    assert rel_max(exact.frf.H, H[band, :, :1]) < 1e-10


def test_band_applies_before_the_checks_so_a_band_inside_the_excitation_warns_nothing():
    rng = np.random.default_rng(12)
    _, H = true_frf(two_dof())
    forces, f, _ = band_forces(rng, 4, 1)
    td = block_data(forces, block_responses(H[:, :, :1], forces))
    est, warned = estimate_warned(td, band=(2 * np.pi * 10, 2 * np.pi * 50))
    assert warned == []
    inside = (f >= 10) & (f <= 50)
    np.testing.assert_allclose(est.frf.omega, 2 * np.pi * f[inside], rtol=1e-14)
    with pytest.raises(SpecbasisError, match=r"band: .* holds no line"):
        estimate_warned(td, band=(2 * np.pi * 150, 2 * np.pi * 160))
    # A band wholly outside the excitation leaves nothing to estimate: refused.
    with pytest.raises(SpecbasisError, match=r"'f0' carries no power at any line of 85"):
        estimate_warned(td, band=(2 * np.pi * 85, 2 * np.pi * 95))


def test_two_shakers_band_limited_and_coherent_at_some_lines_keep_the_determined_lines():
    # Shaker 0 drives 2-80 Hz, shaker 1 5-80 Hz; over 30-35 Hz shaker 1 follows shaker 0
    # (F1 = -0.5 F0 in every block: G_xx singular there). The MIMO FRF exists where both
    # drive independently: those lines, and no others, are kept.
    rng = np.random.default_rng(13)
    _, H = true_frf(two_dof())
    f0, f, band0 = band_forces(rng, 8, 1)
    f1, _, band1 = band_forces(rng, 8, 1, lo=5.0)
    S0, S1 = np.fft.rfft(f0, axis=-1), np.fft.rfft(f1, axis=-1)
    tied = (f >= 30) & (f <= 35)
    S1[..., tied] = -0.5 * S0[..., tied]
    forces = np.concatenate([f0, np.fft.irfft(S1, n=BLOCK, axis=-1)], axis=1)
    est, warned = estimate_warned(block_data(forces, block_responses(H, forces)))
    expected = band0 & band1 & ~tied
    np.testing.assert_allclose(est.frf.omega, 2 * np.pi * f[expected], rtol=1e-14)
    assert rel_max(est.frf.H, H[expected]) < 1e-9
    (w,) = warned
    text = str(w.message)
    assert "'f1' carries no power" in text and "coherent with each other" in text
    assert f"{f[tied][0]:.6g}" in text and f"{f[band1][0]:.6g}-" in text    # the bands kept


def test_chunked_spectra_equal_one_chunk_and_scipy_to_round_off(monkeypatch):
    # The segments are transformed a chunk at a time; the sums are the same sums.
    import specbasis.spectra as spectra

    rng = np.random.default_rng(14)
    x, y = rng.standard_normal((2, 6000)), rng.standard_normal((3, 6000))
    whole = cross_spectra(x, y, FS, segment=256, response_matrix=True)
    monkeypatch.setattr(spectra, "CHUNK_BYTES", 1)   # the fewest a chunk: 16 with Gyy_matrix
    one = cross_spectra(x, y, FS, segment=256, response_matrix=True)
    assert one.n_averages == whole.n_averages == 45
    for name in ("Gxx", "Gyx", "Gyy", "Gyy_matrix"):
        np.testing.assert_allclose(getattr(one, name), getattr(whole, name), rtol=1e-12,
                                   atol=1e-14 * np.abs(getattr(whole, name)).max())
    _, peer = scipy.signal.csd(x[1], y[2], FS, window="hann", nperseg=256)
    # csd(a, b) = E[conj(A) B] = G_ba.
    np.testing.assert_allclose(one.Gyx[:, 2, 1], peer, rtol=1e-10, atol=1e-14 * abs(peer).max())


def test_the_memory_advice_is_true_a_shorter_segment_needs_less(monkeypatch):
    # The need follows the spectral matrices (lines x channels^2), not the recording: the
    # segment named in the refusal is what lowers it.
    rng = np.random.default_rng(15)
    data = rng.standard_normal((40, 2 ** 15))
    td = TimeData(data, FS, [f"c{k}" for k in range(40)],
                  quantities=["force"] * 4 + ["displacement"] * 36)
    monkeypatch.setenv("SPECBASIS_MAX_BYTES", str(12 * 2 ** 20))
    with pytest.raises(SpecbasisError, match=r"segment: 8,192 samples .* give a shorter segment"):
        estimate_frf(td, segment=8192)
    assert estimate_frf(td, segment=1024).H.shape == (512, 36, 4)


def test_an_frf_below_the_float_range_is_refused_naming_its_channels():
    # Force x 1e200, response x 1e-200: H ~ 1e-400 was written as zeros, coherence ~1.
    data = _mimo(np.random.default_rng(6))[[0, 2]]
    td = TimeData(data * [[1e200], [1e-200]], FS, ["f", "y"],
                  quantities=["force", "displacement"])
    with pytest.raises(SpecbasisError, match=r"source: the FRF of response y per force f is "
                                             r"below the float range"):
        estimate_frf(td, segment=512)
    # Its variance (H squared) leaves the range first: refused too, not written as 0.
    td = TimeData(data * [[1e100], [1e-100]], FS, ["f", "y"],
                  quantities=["force", "displacement"])
    with pytest.raises(SpecbasisError, match=r"variance of response y per force f is below"):
        estimate_frf(td, segment=512)


def test_the_same_recording_twice_is_refused_as_identify_refuses_identical_repeats():
    data = _mimo(np.random.default_rng(8))[[0, 2]]
    td = TimeData(data, FS, ["f", "y"], quantities=["force", "displacement"])
    with pytest.raises(SpecbasisError, match=r"repeat 1: holds the same samples as source: "
                                             r"repeat 0"):
        estimate_frf([td, td], segment=512)
    other = TimeData(data + 1e-9, FS, ["f", "y"], quantities=["force", "displacement"])
    assert estimate_frf([td, other], segment=512, full_output=True).n_averages == 62


def saturation_warnings(source, **options):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        est = estimate_frf(source, full_output=True, **options)
    return est, [str(w.message) for w in caught if w.category is SaturationWarning]


def test_a_clipped_response_is_named_with_its_samples_and_the_segments_it_spoils():
    data = _mimo(np.random.default_rng(6))[[0, 2]]
    labels, quantities = ["f", "y"], ["force", "displacement"]
    clean, none = saturation_warnings(TimeData(data, FS, labels, quantities=quantities),
                                      segment=512)
    assert none == []
    clipped = data.copy()
    level = 0.5 * clipped[1].max()
    clipped[1] = np.minimum(clipped[1], level)       # an amplifier's positive rail
    est, (text,) = saturation_warnings(TimeData(clipped, FS, labels, quantities=quantities),
                                       segment=512)
    # The flat tops, counted here from the samples: runs of 3 or more at the level.
    at = np.concatenate([[0], (clipped[1] == level).astype(int), [0]])
    starts, ends = np.flatnonzero(np.diff(at) == 1), np.flatnonzero(np.diff(at) == -1)
    flat = ends - starts >= 3
    assert (f"channel 'y' is clipped: {(ends - starts)[flat].sum()} samples held at its "
            f"extreme {level:.6g} in {flat.sum()} flat top(s)") in text
    assert f"samples {starts[flat][0]}-{ends[flat][0] - 1}," in text
    assert "% of the 31 segments" in text
    assert "the FRFs of 'y' (its row)" in text
    # The warning is not idle: the clipped FRF is far from the clean one.
    assert np.median(np.abs(est.frf.H / clean.frf.H - 1)) > 0.03    # 7 % here, noise 1 %


def test_a_clipped_hammer_force_names_the_impact_records_and_a_real_one_warns_nothing(hammer):
    _, none = saturation_warnings(hammer)
    assert none == []                                       # the real recording is not clipped
    # Simulated: three hits (half-sines of 16 samples) on a damped oscillator; the second
    # overloads the force channel's amplifier at 60 % of its peak.
    n, pulse = 2048, np.sin(np.pi * np.arange(16) / 16)
    force = np.zeros((3, n))
    force[:, 20:36] = pulse * np.array([[0.5], [1.5], [0.8]])
    response = scipy.signal.lfilter([0.01], [1, -1.9, 0.95], force)
    records = np.stack([force, response], axis=1)
    clean, none = saturation_warnings(Impacts(records, [0, n, 2 * n], [0.02, 2.02, 4.02], (),
                                              FS, ["F", "a"], (True, False),
                                              ("force", "acceleration")))
    assert none == []
    top = 0.6 * records[1, 0].max()
    records[1, 0] = np.minimum(records[1, 0], top)
    est, (text,) = saturation_warnings(Impacts(records, [0, n, 2 * n], [0.02, 2.02, 4.02], (),
                                               FS, ["F", "a"], (True, False),
                                               ("force", "acceleration")))
    flat = np.flatnonzero(records[1, 0] == top)
    assert "channel 'F' is clipped" in text and "1 of 3 impact records (1) hold them" in text
    assert f"samples {flat[0]}-{flat[-1]} of impact record 1" in text
    assert "every FRF (it is a reference)" in text
    # And the FRF is off (on the lines both keep: the pulses' spectral nulls are left out).
    common, a, b = np.intersect1d(est.frf.omega, clean.frf.omega, return_indices=True)
    assert common.size > 800
    assert np.max(np.abs(est.frf.H[a] / clean.frf.H[b] - 1)) > 0.05


@pytest.mark.parametrize("n", [600, 2 ** 19 + 7])
def test_clipped_channels_are_found_whether_channels_are_counted_together_or_one_by_one(n):
    # Short records are compared several channels at a time, a long one channel by channel:
    # both find the rails of a clipped sine on channel 4 (and only there), where the
    # samples held at its extremes are counted here, one channel at a time.
    from specbasis.saturation import find_saturation

    rng = np.random.default_rng(19)
    records = rng.standard_normal((2, 6, n))
    records[0, 4] *= 0.3                                     # inside the rails (< 2.5)
    sine = 3.0 * np.sin(2 * np.pi * np.arange(n) / 50.0)
    records[1, 4] = np.clip(sine, -2.5, 2.5)
    (clip,) = find_saturation(records)
    assert clip.channel == 4 and clip.levels == (-2.5, 2.5)
    held = int(np.count_nonzero(np.abs(records[1, 4]) == 2.5))
    assert sum(b - a + 1 for _, a, b in clip.runs) == held
    assert {r for r, _, _ in clip.runs} == {1}


def _hammer_impacts(scale, clip_records=(), rail=0.6, n=2048):
    """Three hits (half-sines) on a damped oscillator, the force clipped in some records."""
    pulse = np.sin(np.pi * np.arange(16) / 16)
    force = np.zeros((3, n))
    force[:, 20:36] = pulse * np.asarray(scale)[:, None]
    response = scipy.signal.lfilter([0.01], [1, -1.9, 0.95], force)
    records = np.stack([force, response], axis=1)
    top = rail * records[:, 0].max()
    for r in clip_records:
        records[r, 0] = np.minimum(records[r, 0], top)
    return Impacts(records, [0, n, 2 * n], [0.02, 2.02, 4.02], (), FS, ["F", "a"],
                   (True, False), ("force", "acceleration"))


def test_pooled_recordings_number_their_clipped_records_through_all_of_them():
    # Recording B's records 1 and 2 clipped: pooled after A, they are records 4 and 5 of 6.
    a = _hammer_impacts([0.5, 1.0, 0.8])
    b = _hammer_impacts([0.3, 1.5, 1.2], clip_records=(1, 2), rail=0.3)   # rail 0.45
    _, (text,) = saturation_warnings([a, b])
    assert "2 of 6 impact records (4, 5) hold them" in text
    assert "of impact record 4" in text and "of impact record 5" in text
    _, (first,) = saturation_warnings([b, a])
    assert "2 of 6 impact records (1, 2) hold them" in first


def test_the_same_impacts_twice_are_refused_as_the_same_recording_twice_is():
    a = _hammer_impacts([0.5, 1.0, 0.8])
    with pytest.raises(SpecbasisError, match=r"source: impacts 1: holds the same records as "
                                             r"source: impacts 0"):
        estimate_frf([a, a])
    b = _hammer_impacts([0.5, 1.0, 0.8 + 1e-9])
    assert estimate_frf([a, b], full_output=True).n_averages == 6


def test_a_record_held_at_the_rail_throughout_is_named_not_a_crash():
    # The third record's force sits at its extreme for the whole record: no step into or
    # out of the flat top to judge by, so all of it is the flat top.
    imp = _hammer_impacts([0.5, 1.0, 0.8])
    records = np.array(imp.records)
    records[2, 0] = 2.0 * records[:, 0].max()
    held = Impacts(records, imp.starts, imp.times, (), FS, ["F", "a"], (True, False),
                   ("force", "acceleration"))
    _, (text,) = saturation_warnings(held)
    assert f"samples 0-{records.shape[2] - 1} of impact record 2" in text


@pytest.mark.parametrize(("band", "match"), [
    ("1,2", r"band: expected \(low, high\) in rad/s"),
    ((None, "x"), r"band: ends must be real numbers"),
    ((float("nan"), None), r"band: ends must be real numbers"),
    ((100.0, 10.0), r"band: low 100 exceeds high 10 rad/s"),
])
def test_a_bad_band_is_refused_as_frfdata_select_refuses_it(band, match):
    imp = _hammer_impacts([0.5, 1.0, 0.8])
    with pytest.raises(SpecbasisError, match=match):
        estimate_frf(imp, band=band)
    frf = estimate_frf(imp)
    with pytest.raises(SpecbasisError, match=match):
        frf.select(band=band)
