"""``specbasis frf``: FRFs from simulated hammer and shaker recordings, run as a user would.

The truth is a 3-mass chain whose FRF is known exactly. A hammer test is simulated
as the whole recording being one period: half-sine force pulses, their spectrum
multiplied by the chain's accelerance at the DFT lines, back to time. Each impact's
record then holds its own response but for the tail beyond the record, and the
previous impacts' tails: e^(-sigma T) ~ 7e-6 with sigma = 5.94 1/s the decay rate of
the least damped mode and T = 2 s between hits. The one-period simulation also folds
the response's spectrum at the Nyquist line (512 Hz), so FRFs are compared below
400 Hz, where the error is below 1e-5 of each FRF's peak (hence the 1e-4 tolerance).
A periodic random force whose period is the Welch segment makes every segment's
DFT exactly H(w_k) F_k: there the FRF is exact to round-off.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from specbasis.cli import main
from specbasis.examples import chain
from specbasis.io import read_frf, write_time
from specbasis.timedata import TimeData

FS = 1024.0
SPACING = 2048                     # samples between hits: 2 s
PRE = 51                           # the default pretrigger, 0.05 s, in samples
WIDTH = 6
# An asymmetric half-sine (a sampled symmetric one has no power at the Nyquist line,
# where an FRF then cannot be estimated); its first sample is above the 10 % trigger.
PULSE = 100.0 * np.sin(np.pi * (np.arange(WIDTH) + 0.3) / (WIDTH + 0.1))
LABELS = ["100:+Z", "1:+Z", "2:+Z", "3:+Z"]
RESPONSES = LABELS[1:]
QUANTITIES = ["force", "acceleration", "acceleration", "acceleration"]
BAND = ["--band", "1:400", "--hz"]
# Natural frequencies 31.7, 88.8 and 128 Hz, damping ratios 0.12, 0.084 and 0.030.
SYSTEM = chain([1.0, 1.0, 1.0], [2e5, 2e5, 2e5], viscous=[60.0, 60.0, 60.0])


def accelerance(omega):
    """The chain's accelerance to a force on mass 1, (n_freq, 3, 1)."""
    return -(omega**2)[:, None, None] * SYSTEM.frf(omega)[:, :, :1]


def respond(force, noise=0.0, seed=0):
    """TimeData of ``force`` and the accelerations, the recording taken as one period."""
    n = force.size
    omega = 2 * np.pi * np.fft.rfftfreq(n, 1 / FS)
    acc = np.fft.irfft(accelerance(omega)[:, :, 0] * np.fft.rfft(force)[:, None], n=n,
                       axis=0).T
    rng = np.random.default_rng(seed)
    acc = acc + noise * acc.std(axis=1, keepdims=True) * rng.standard_normal(acc.shape)
    return TimeData(np.vstack([force, acc]), FS, LABELS, quantities=QUANTITIES)


def hammer(amplitudes, bounce=None, **options):
    """A hammer test: one hit per 2 s, ``bounce``: the hit with a second one 30 ms later."""
    force = np.zeros(SPACING * len(amplitudes))
    for k, a in enumerate(amplitudes):
        force[k * SPACING + PRE:k * SPACING + PRE + WIDTH] += a * PULSE
    if bounce is not None:
        at = bounce * SPACING + PRE + 30
        force[at:at + WIDTH] += 0.5 * PULSE
    return respond(force, **options)


def run(args, capsys):
    code = main(["frf", *map(str, args)])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def run_json(args, capsys):
    code, out, err = run([*args, "--json"], capsys)
    assert code == 0, err
    return json.loads(out), err


def peak_error(frf, truth) -> float:
    """Largest error of ``frf.H`` relative to each FRF's peak."""
    return float(np.max(np.abs(frf.H - truth).max(axis=0) / np.abs(truth).max(axis=0)))


@pytest.fixture(scope="module")
def hammer_uff(tmp_path_factory):
    path = tmp_path_factory.mktemp("frf") / "hammer.uff"
    return write_time(path, hammer([1.0, 0.9, 1.1, 1.05]))     # ASCII dataset 58


def test_hammer_file_gives_the_true_accelerance_with_coherence_one(hammer_uff, tmp_path,
                                                                   capsys):
    out = tmp_path / "frf.uff"
    r, err = run_json([hammer_uff, "--window", "none", *BAND, "--out", out, "--binary"], capsys)
    assert r["mode"] == "impacts" and "crest factor" in r["mode_reason"]
    assert "AutoAveraging" in err
    assert r["n_averages"] == 4 and r["rejected"] == []
    # Each trigger is the pulse's first sample, 51 samples after each 2 s block's start.
    np.testing.assert_allclose(r["impacts"], PRE / FS + 2.0 * np.arange(4), atol=1e-9)
    assert r["references"] == ["100:+Z"] and r["responses"] == RESPONSES
    assert r["kind"] == "accelerance" and r["window"] == "rect" and r["estimator"] == "H1"
    assert 1.0 <= r["band_hz"][0] and r["band_hz"][1] <= 400.0
    # The tails differ from record to record (the hits differ): a coherence deficit of
    # (1e-5 of the peak / |H|)^2, 1e-6 at an antiresonance 100 times below the peak.
    assert min(r["min_coherence"].values()) > 1 - 1e-4
    assert set(r["mean_coherence"]) == {f"{s} / 100:+Z" for s in RESPONSES}
    assert r["out"] == str(out) and r["poor_coherence"] == []
    frf = read_frf(out)
    assert frf.kind == "accelerance" and frf.references == ("100:+Z",)
    assert frf.omega.size == r["n_lines"]
    assert peak_error(frf, accelerance(frf.omega)) < 1e-4
    assert frf.coherence.min() > 1 - 1e-4
    assert np.all(frf.variance <= 1e-4 * np.abs(frf.H) ** 2 / r["n_averages"])


def test_kind_converts_to_receptance_and_the_summary_names_what_was_done(hammer_uff,
                                                                         tmp_path, capsys):
    out = tmp_path / "frf.npz"
    code, text, _ = run([hammer_uff, "--window", "none", "--kind", "receptance", *BAND,
                         "--out", out], capsys)
    assert code == 0
    frf = read_frf(out)
    assert frf.kind == "receptance"
    assert peak_error(frf, SYSTEM.frf(frf.omega)[:, :, :1]) < 1e-4
    for words in ("4 channels at 1024 Hz", "4 averaged", "averages: 4", "estimator H1",
                  "1:+Z / 100:+Z", f"wrote {out}"):
        assert words in text


def test_kind_names_the_frf_of_a_file_without_quantities(tmp_path, capsys):
    path = tmp_path / "bare.npy"
    np.save(path, hammer([1.0, 0.9, 1.1, 1.05]).data)
    r, _ = run_json([path, "--fs", "1024", "--excitation", "0", "--kind", "accelerance",
                     "--window", "none", *BAND, "--out", tmp_path / "frf.npz"], capsys)
    assert r["kind"] == "accelerance" and r["references"] == ["1:+X"]
    frf = read_frf(tmp_path / "frf.npz")
    assert peak_error(frf, accelerance(frf.omega)) < 1e-4


def test_the_auto_window_reports_the_damping_its_exponential_adds(hammer_uff, tmp_path,
                                                                  capsys):
    r, _ = run_json([hammer_uff, "--out", tmp_path / "frf.npz"], capsys)
    assert r["window"].startswith("force") and "exponential" in r["window"]
    # The window e^(-sigma t) reaches 0.01 at the record's last sample (2047 / 1024 s).
    sigma = np.log(100) * FS / (SPACING - 1)
    assert r["decay_rate"] == pytest.approx(sigma, rel=1e-9)
    assert r["added_damping_ratio"] == pytest.approx(
        [sigma / w for w in r["band_rad_s"]], rel=1e-9)


def test_noise_lowers_the_coherence_and_the_variance_is_the_scatter_about_the_truth(
        tmp_path, capsys):
    amplitudes = 1 + 0.1 * np.random.default_rng(3).standard_normal(16)
    path = write_time(tmp_path / "noisy.npz", hammer(amplitudes, noise=0.02, seed=4))
    r, _ = run_json([path, "--window", "none", *BAND, "--out", tmp_path / "frf.npz"], capsys)
    assert r["n_averages"] == 16
    assert all(c < 0.999 for c in r["mean_coherence"].values())
    frf = read_frf(tmp_path / "frf.npz")
    assert frf.coherence.min() < 0.9
    # |H - H_true|^2 / variance is chi-square with 2 degrees of freedom over 2: mean 1.
    ratio = np.abs(frf.H - accelerance(frf.omega)) ** 2 / frf.variance
    assert 0.8 < ratio.mean() < 1.25
    # UFF carries coherence and the number of averages: the variance comes back the same.
    run_json([path, "--window", "none", *BAND, "--out", tmp_path / "frf.uff", "--binary"],
             capsys)
    back = read_frf(tmp_path / "frf.uff")
    np.testing.assert_allclose(back.coherence, frf.coherence, rtol=1e-12)
    np.testing.assert_allclose(back.variance, frf.variance, rtol=1e-6)


def test_poor_coherence_is_named_in_a_warning(tmp_path, capsys):
    td = hammer([1.0, 0.9, 1.1, 1.05], seed=1)
    data = np.array(td.data)
    data[3] += 5 * data[3].std() * np.random.default_rng(2).standard_normal(data.shape[1])
    path = write_time(tmp_path / "bad.npz", TimeData(data, FS, LABELS, quantities=QUANTITIES))
    r, err = run_json([path, "--window", "none", *BAND, "--out", tmp_path / "frf.npz"], capsys)
    assert r["poor_coherence"] == ["3:+Z / 100:+Z"]
    assert "PoorCoherence" in err and "3:+Z / 100:+Z" in err and "2:+Z / 100:+Z" not in err


def test_a_double_hit_is_rejected_with_a_note_and_kept_when_asked(tmp_path, capsys):
    path = write_time(tmp_path / "bounce.npz", hammer([1.0, 0.9, 1.1, 1.05], bounce=1))
    code, text, err = run([path, "--window", "none", *BAND, "--out", tmp_path / "frf.npz"],
                          capsys)
    assert code == 0
    assert "3 averaged" in text and "1 rejected" in text and "double hit" in text
    assert "DoubleHitWarning" in err and "2.0498" in err
    r, _ = run_json([path, "--window", "none", *BAND, "--out", tmp_path / "frf.npz"], capsys)
    assert r["n_averages"] == 3
    assert [x["time"] for x in r["rejected"]] == pytest.approx([PRE / FS + 2.0])
    assert "double hit" in r["rejected"][0]["reason"]
    # The other three records are clean: the FRF is still the truth.
    assert peak_error(read_frf(tmp_path / "frf.npz"), accelerance(
        read_frf(tmp_path / "frf.npz").omega)) < 1e-4
    r, err = run_json([path, "--double-hit", "keep", "--window", "none", *BAND,
                       "--out", tmp_path / "frf.npz"], capsys)
    assert r["n_averages"] == 4 and r["rejected"] == [] and "DoubleHitWarning" in err


def test_repeated_files_pool_their_impacts(hammer_uff, tmp_path, capsys):
    second = write_time(tmp_path / "second.npz", hammer([0.8, 1.2, 1.0]))
    r, _ = run_json([hammer_uff, second, "--impacts", "--window", "none", *BAND,
                     "--out", tmp_path / "frf.npz"], capsys)
    assert r["n_averages"] == 4 + 3
    assert [i["file"] for i in r["impacts_found"]] == [str(hammer_uff)] * 4 + [str(second)] * 3
    frf = read_frf(tmp_path / "frf.npz")
    assert peak_error(frf, accelerance(frf.omega)) < 1e-4


def periodic_random(seed, period=1024, periods=8):
    force = np.tile(np.random.default_rng(seed).standard_normal(period), periods)
    return respond(force)


def test_segments_of_repeats_pool_and_a_periodic_force_gives_the_exact_frf(tmp_path, capsys):
    paths = [write_time(tmp_path / f"shaker{k}.npz", periodic_random(k)) for k in (1, 2)]
    r, _ = run_json([*paths, "--segment", "1024", "--overlap", "0", "--window", "none",
                     "--out", tmp_path / "frf.npz"], capsys)
    assert r["mode"] == "segments" and r["n_averages"] == 8 + 8
    frf = read_frf(tmp_path / "frf.npz")
    assert frf.omega.size == 512                                 # 1 Hz lines, 0 Hz dropped
    # A real signal's DFT is real at the Nyquist line, where H F is not: that line of the
    # simulation is not the system's, and is left out.
    below = frf.select(band=(None, frf.omega[-2]))
    assert peak_error(below, accelerance(below.omega)) < 1e-9


def test_random_force_is_averaged_in_welch_segments_by_default(tmp_path, capsys):
    path = write_time(tmp_path / "shaker.npz", periodic_random(3))
    r, err = run_json([path, "--out", tmp_path / "frf.npz"], capsys)
    # Crest factor of a Gaussian signal: 3-4. 8192 samples / 8 -> 1024, 50 % overlap.
    assert r["mode"] == "segments" and r["crest_factor"] < 5
    assert r["segment"] == 1024 and r["n_averages"] == 15 and r["window"] == "hann"
    assert "AutoAveraging" in err and "random excitation" in err


def test_excitation_names_the_force_of_a_file_that_marks_none(tmp_path, capsys):
    td = hammer([1.0, 0.9, 1.1, 1.05])
    unmarked = TimeData(td.data, FS, LABELS, excitation=[False] * 4, quantities=QUANTITIES)
    path = write_time(tmp_path / "unmarked.npz", unmarked)
    code, _, err = run([path, "--out", tmp_path / "frf.npz"], capsys)
    assert code == 2
    assert "marks no excitation channel" in err and "--excitation" in err and str(path) in err
    r, _ = run_json([path, "--excitation", "100:+Z", "--window", "none", *BAND,
                     "--out", tmp_path / "frf.npz"], capsys)
    assert r["references"] == ["100:+Z"] and r["n_averages"] == 4
    frf = read_frf(tmp_path / "frf.npz")
    assert peak_error(frf, accelerance(frf.omega)) < 1e-4
    code, _, err = run([path, "--excitation", "9:+Z", "--out", tmp_path / "frf.npz"], capsys)
    assert code == 2 and "--excitation" in err and "9:+Z" in err


def test_report_and_plot_hold_the_figures(tmp_path, capsys):
    path = write_time(tmp_path / "bounce.npz", hammer([1.0, 0.9, 1.1, 1.05], bounce=2))
    report, plot = tmp_path / "frf.html", tmp_path / "frf.png"
    code, text, _ = run([path, "--out", tmp_path / "frf.uff", "--report", report,
                         "--plot", plot], capsys)
    assert code == 0 and f"wrote {report}" in text
    assert plot.read_bytes().startswith(b"\x89PNG")
    page = report.read_text(encoding="utf-8")
    # The FRF / coherence figure and the force with the impacts marked.
    assert page.count("<img") == 2
    for words in ("Coherence", "Impacts", "averaged", "rejected: double hit", "H1",
                  "3:+Z / 100:+Z", "added damping", "DoubleHitWarning"):
        assert words in page


@pytest.mark.parametrize("case, words", [
    ("fs", "sampled at 2048 Hz"),
    ("channels", "is not a repeat"),
    ("suffix", "'.txt' is not a suffix of an FRF file"),
    ("binary", "--binary: only UFF"),
    ("segment_and_trigger", "--trigger: apply to --impacts"),
    ("long_segment", "--segment: 99999 samples is longer than the shortest record"),
    ("unknown_kind", "--kind: the quantity of response channel(s)"),
    ("overwrite", "is the TIME_FILE"),
])
def test_bad_inputs_exit_2_with_one_clear_line(case, words, hammer_uff, tmp_path, capsys):
    td = hammer([1.0, 0.9])
    args = [hammer_uff, "--out", tmp_path / "frf.npz"]
    if case == "fs":
        other = TimeData(td.data, 2 * FS, LABELS, quantities=QUANTITIES)
        args = [hammer_uff, write_time(tmp_path / "fast.npz", other), *args[1:]]
    elif case == "channels":
        other = TimeData(td.data[:3], FS, LABELS[:3], quantities=QUANTITIES[:3])
        args = [hammer_uff, write_time(tmp_path / "three.npz", other), *args[1:]]
    elif case == "suffix":
        args[-1] = tmp_path / "frf.txt"
    elif case == "binary":
        args.append("--binary")
    elif case == "segment_and_trigger":
        args += ["--segment", "512", "--trigger", "0.2"]
    elif case == "long_segment":
        args += ["--segment", "99999"]
    elif case == "unknown_kind":
        np.save(tmp_path / "bare.npy", td.data)
        args = [tmp_path / "bare.npy", "--fs", "1024", "--excitation", "0", *args[1:]]
    elif case == "overwrite":
        args[-1] = hammer_uff
    code, out, err = run(args, capsys)
    assert code == 2 and out == ""
    assert words in err and err.count("\n") == 1 and "Traceback" not in err
    if case in ("fs", "channels"):
        assert str(args[1]) in err                             # the file that differs


@pytest.mark.parametrize("scale", [1e300, 1e-300])
def test_samples_of_any_scale_give_the_frf_of_unit_ones_and_no_warning(scale, tmp_path, capsys):
    # At 1e300 the crest factor's x * x and the spectra overflowed: a raw RuntimeWarning
    # line from cli/frf.py, then "H: holds 1024 NaN" for a file holding none.
    td = periodic_random(4)
    paths = [write_time(tmp_path / "unit.npz", td),
             write_time(tmp_path / "scaled.npz", TimeData(td.data * scale, FS, LABELS,
                                                          quantities=QUANTITIES))]
    frfs = []
    for k, path in enumerate(paths):
        r, err = run_json([path, "--out", tmp_path / f"frf{k}.npz"], capsys)
        assert "RuntimeWarning" not in err and ".py:" not in err
        frfs.append(read_frf(tmp_path / f"frf{k}.npz"))
    np.testing.assert_allclose(frfs[1].H, frfs[0].H, rtol=1e-9)
    np.testing.assert_allclose(frfs[1].coherence, frfs[0].coherence, atol=1e-12)


def test_a_driving_point_label_shared_by_force_and_response_labels_the_frf_right(tmp_path,
                                                                                 capsys):
    # A force and a response at one coordinate share its label (UFF writes them so): the FRF
    # of that response is the response channel's, as when its label were another one.
    td = periodic_random(5)
    frfs = []
    for k, labels in enumerate((["1:+Z", "1:+Z", "2:+Z", "3:+Z"], LABELS)):
        path = write_time(tmp_path / f"dp{k}.npz", TimeData(td.data, FS, labels,
                                                            quantities=QUANTITIES))
        run_json([path, "--out", tmp_path / f"frf{k}.npz"], capsys)
        frfs.append(read_frf(tmp_path / f"frf{k}.npz"))
    assert frfs[0].responses == ("1:+Z", "2:+Z", "3:+Z") and frfs[0].references == ("1:+Z",)
    np.testing.assert_array_equal(frfs[0].H, frfs[1].H)


# --- triggered records as a rig writes them: rows time, force, acceleration per file --------
# specbasis.examples.hammer: 1 s at 25.6 kHz, the hit 0.78 ms after the start, a 2-DOF chain
# simulated with the record as one period, so a noise-free record's DFT ratio is the closed
# form at every line but Nyquist (there the real record keeps only the real part of A F).


def rig_files(folder, noise, n_files=5, seed=1):
    from specbasis.examples import hammer_records

    paths = []
    for k, rows in enumerate(hammer_records(n_files, noise=noise, seed=seed)):
        paths.append(folder / f"measurements_{k + 1}.npy")
        np.save(paths[-1], rows)
    return paths


def sdypy_h1(paths, window="none"):
    """sdypy-FRF's H1 and coherence (n_freq, without 0 Hz) of the files' rows 1 and 2."""
    import warnings

    sdypy_frf = pytest.importorskip("sdypy.FRF")
    rows = np.array([np.load(p) for p in paths])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # its own deprecations
        peer = sdypy_frf.FRF(25600, exc=rows[:, 1], resp=rows[:, 2:], resp_type="a",
                             window=window)
        return (peer.get_FRF("H1", frf_form="accelerance")[0, 0, 1:],
                peer.get_coherence()[0, 1:], peer.get_f_axis()[1:])


@pytest.mark.parametrize(("ours", "theirs"), [("none", "none"),
                                             ("exponential", "exponential:0.01")])
def test_one_record_per_file_is_the_whole_record_and_matches_sdypy_frf(tmp_path, capsys, ours,
                                                                       theirs):
    paths = rig_files(tmp_path, noise=0.01)
    r, _ = run_json([*paths, "--excitation", "1", "--kind", "accelerance", "--window", ours,
                     "--out", tmp_path / "frf.npz"], capsys)
    assert r["n_averages"] == 5 and r["fs"] == 25600.0 and r["channels"] == ["2:+X", "3:+X"]
    assert r["record_length"] == 1.0 and all(r["whole_records"])
    # The pretrigger is clamped to the 21 samples before the trigger crossing.
    assert r["pretriggers"] == [21 / 25600] * 5 and r["pretrigger_asked"] == 0.05
    frf = read_frf(tmp_path / "frf.npz")
    H, coherence, f = sdypy_h1(paths, theirs)
    # The lines of the whole record: 1 Hz apart, as the peer's (to the last bit of 2 pi f),
    # but for those near the 13-sample pulse's spectral zeros, where the force carries no
    # power (below 1e-5 of its largest line: ExcitationBandWarning) and the FRF is noise.
    kept = np.rint(frf.omega / (2 * np.pi)).astype(int) - 1     # index into the peer's lines
    np.testing.assert_allclose(frf.omega, 2 * np.pi * f[kept], rtol=1e-15, atol=0)
    power = force_power(paths, ours)
    out = np.setdiff1d(np.arange(f.size), kept)
    assert 12000 < kept.size < 12800 and power[out].max() < 2e-5 * power.max()
    assert power[kept].min() > 0.5e-5 * power.max()
    # Same records, same definitions (each record's mean out, then the window, both): equal
    # to round-off (7e-14 and 5e-12 measured), inside 1e-8 at every line kept.
    assert np.max(np.abs(frf.H[:, 0, 0] - H[kept]) / np.abs(H[kept])) < 1e-8
    assert np.max(np.abs(frf.coherence[:, 0, 0] - coherence[kept])) < 1e-8


def force_power(paths, window):
    """The force's mean power at lines 1..12800 Hz (numpy's DFT of each file's row 1, its
    mean out, times exp(-sigma t) decaying to 0.01 at the end for 'exponential')."""
    x = np.array([np.load(p)[1] for p in paths])
    x = x - x.mean(axis=1, keepdims=True)
    if window == "exponential":
        x = x * 0.01 ** (np.arange(x.shape[1]) / (x.shape[1] - 1))
    return np.mean(np.abs(np.fft.rfft(x, axis=1)) ** 2, axis=0)[1:]


def test_a_noise_free_triggered_record_gives_the_closed_form_accelerance(tmp_path, capsys):
    from specbasis.examples import hammer_accelerance

    paths = rig_files(tmp_path, noise=0.0, n_files=1)
    code, text, _ = run([*paths, "--excitation", "1", "--kind", "accelerance", "--window",
                         "none", "--out", tmp_path / "frf.npz"], capsys)
    assert code == 0
    assert re.search(r"band 1-\d+ Hz, \d+ lines \(1 Hz apart\)", text)
    assert "pretrigger clamped to what the file holds before the hit (0.05 s asked): " \
           "0.000820312 s in" in text and "taken from its start to its end" in text
    frf = read_frf(tmp_path / "frf.npz")
    truth = hammer_accelerance(frf.omega)
    # Every line kept below Nyquist (those at the pulse's zeros are left out): round-off of
    # a 25,600-point DFT of a 13-sample pulse.
    below = frf.omega < 2 * np.pi * 12800
    assert np.max(np.abs(frf.H[below, 0, 0] - truth[below])) < 1e-10 * np.abs(truth).max()


def test_time_channel_channels_and_layout_options(tmp_path, capsys):
    from specbasis.examples import hammer_records

    rows = hammer_records(2, noise=0.01, seed=2)
    for k, r in enumerate(rows):
        np.save(tmp_path / f"c{k}.npy", r[[1, 0, 2]].T)      # columns force, time, acceleration
    paths = [tmp_path / "c0.npy", tmp_path / "c1.npy"]
    r, _ = run_json([*paths, "--time-channel", "1", "--channels", "1:+Z,2:+Z", "--excitation",
                     "1:+Z", "--kind", "accelerance", "--layout", "columns", "--window",
                     "none", "--out", tmp_path / "frf.npz"], capsys)
    assert r["channels"] == ["1:+Z", "2:+Z"] and r["references"] == ["1:+Z"]
    # 1 Hz lines up to 12.8 kHz, but for the pulse's spectral zeros (see above).
    assert r["fs"] == 25600.0 and 12000 < r["n_lines"] <= 12800
    code, _, err = run([*paths, "--time-channel", "0", "--excitation", "0", "--kind",
                        "accelerance", "--out", tmp_path / "x.npz"], capsys)
    assert code == 2 and "--time-channel: " in err and "is no time axis: it does not " \
        "increase" in err
    code, _, err = run([*paths, "--fs", "1000", "--excitation", "0", "--kind", "accelerance",
                        "--out", tmp_path / "x.npz"], capsys)
    assert code == 2 and "fs: 1000 Hz differs from the 25600 Hz" in err


def test_an_excitation_that_is_no_force_is_blamed_not_the_pretrigger(tmp_path, capsys):
    paths = rig_files(tmp_path, noise=0.01, n_files=1)
    code, _, err = run([*paths, "--excitation", "2", "--kind", "accelerance", "--out",
                        tmp_path / "frf.npz"], capsys)
    assert code == 2 and err.splitlines()[-1].startswith("specbasis frf: error: --excitation: ")
    assert "--excitation: " in err and "3:+X does not look like a hammer's force" in err
    assert "--pretrigger" not in err
    rows = np.load(paths[0])
    uff = write_time(tmp_path / "m.uff", TimeData(rows[1:], 25600.0, ["1:+Z", "2:+Z"],
                                                  quantities=["force", "acceleration"]),
                     binary=True)
    code, _, err = run([uff, "--excitation", "2:+Z", "--out", tmp_path / "frf.npz"], capsys)
    assert code == 2 and "--excitation: " in err and "2:+Z is 'acceleration'" in err
    assert "name the force channel (1:+Z)" in err


def test_an_output_inside_a_file_is_refused_before_any_reading(tmp_path, capsys):
    (tmp_path / "afile").write_text("")
    # The input does not exist: refused for --out first, so nothing was read.
    code, _, err = run([tmp_path / "missing.npy", "--out", tmp_path / "afile" / "o.npz"],
                       capsys)
    assert code == 2 and "--out: " in err and "is a file, so" in err


# --- Band-limited excitation, saturation, repeats (issues 23 and 24)

def band_limited(seed, lo=2.0, hi=80.0, period=1024, periods=8):
    """Periodic random force with power on the lines in [lo, hi] Hz only: a shaker test."""
    rng = np.random.default_rng(seed)
    f = np.fft.rfftfreq(period, 1 / FS)
    spec = np.where((f >= lo) & (f <= hi), rng.standard_normal(f.size)
                    + 1j * rng.standard_normal(f.size), 0)
    return respond(np.tile(np.fft.irfft(spec, n=period), periods))


def test_a_band_limited_shaker_test_gives_its_band_with_one_note_naming_it(tmp_path, capsys):
    # Refused before: "'100:+Z' carries no power at 50 line(s)", with or without --band.
    path = write_time(tmp_path / "shaker.npz", band_limited(7))
    options = ["--segment", "1024", "--overlap", "0", "--window", "none"]
    r, err = run_json([path, *options, "--out", tmp_path / "frf.npz"], capsys)
    notes = [line for line in err.splitlines() if "ExcitationBandWarning" in line]
    assert len(notes) == 1 and "kept on 2-80 Hz (79 lines)" in notes[0]
    assert r["band_hz"] == [2.0, 80.0] and r["n_lines"] == 79
    frf = read_frf(tmp_path / "frf.npz")
    assert peak_error(frf, accelerance(frf.omega)) < 1e-9     # periodic: exact to round-off
    # --band applies first: inside the excited band nothing is left out, nothing said.
    r, err = run_json([path, *options, "--band", "10:50", "--hz", "--out",
                       tmp_path / "frf2.npz"], capsys)
    assert "ExcitationBandWarning" not in err and r["band_hz"] == [10.0, 50.0]


def test_a_clipped_response_is_named_in_a_note(tmp_path, capsys):
    td = band_limited(8)
    data = td.data.copy()
    rail = 0.5 * data[2].max()
    data[2] = np.minimum(data[2], rail)
    path = write_time(tmp_path / "clipped.npz", TimeData(data, FS, LABELS, quantities=QUANTITIES))
    _, err = run_json([path, "--segment", "1024", "--out", tmp_path / "frf.npz"], capsys)
    (note,) = [line for line in err.splitlines() if "SaturationWarning" in line]
    assert "channel '2:+Z' is clipped" in note and f"extreme {rail:.6g}" in note
    assert "segments" in note and "the FRFs of '2:+Z' (its row)" in note


def test_the_same_file_given_twice_is_refused_not_averaged(tmp_path, capsys):
    path = write_time(tmp_path / "shaker.npz", periodic_random(3))
    copy = tmp_path / "copy.npz"
    copy.write_bytes(path.read_bytes())
    for second in (path, copy):
        code, out, err = run([path, second, "--out", tmp_path / "frf.npz"], capsys)
        assert code == 2 and out == ""
        assert f"TIME_FILE {second}: holds the same samples as TIME_FILE {path}" in err


@pytest.mark.parametrize("scale", [1.0, 1e160])
def test_crest_factor_is_the_force_peak_over_rms_about_each_files_mean(tmp_path, capsys,
                                                                       scale):
    # Three files of different hits, offsets and lengths; at 1e160 the squares of the
    # force would overflow unscaled. Truth: the definition on the files' forces joined,
    # each about its own mean, at unit scale; to 1e-12, as the squares are summed in
    # another order (relative rounding of a sum of ~1e4 terms <= 1e4 x 1.1e-16).
    tds = [hammer(amplitudes, noise=0.01, seed=k) for k, amplitudes in
           enumerate([[1.0, 0.9], [1.1, 1.05, 0.95], [0.8]])]
    paths, forces = [], []
    for k, td in enumerate(tds):
        data = td.data * scale
        data[0] += 0.3 * k * scale                                   # an offset per file
        forces.append(data[0] - data[0].mean())
        paths.append(write_time(tmp_path / f"hit{k}.npz", TimeData(
            data, FS, LABELS, quantities=QUANTITIES)))
    x = np.concatenate(forces) / scale
    truth = np.max(np.abs(x)) / np.sqrt(np.mean(x * x))
    r, _ = run_json([*paths, "--impacts", "--length", "1.5", "--out", tmp_path / "f.npz"],
                    capsys)
    assert r["crest_factor"] is None   # --impacts given: not needed, not computed
    r, _ = run_json([*paths, "--out", tmp_path / "f.npz"], capsys)
    assert r["mode"] == "impacts"
    assert r["crest_factor"] == pytest.approx(truth, rel=1e-12)
