"""A mistaken input stops the command (exit code 3, nothing written); correct data pass.

Held-out systems are built here — a 6-mass chain and a cantilever beam — and their
FRFs written with each of the common mistakes: frequencies in Hz passed as rad/s,
accelerance (or mobility) labelled receptance, M and K given the other way round, two
sensors' labels exchanged against a labelled model. Each must stop ``identify`` and
``validate`` with exit code 3, leave no output file and name the fix; ``--force``
writes anyway. Correct data with noise and a few per cent of model error must pass
without a suspicion.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
import scipy.linalg as sla

from specbasis import FRFData, ResponseData, add_noise, identify_damping
from specbasis.cli import main
from specbasis.examples import beam_translations, chain, clamped_beam
from specbasis.io import write_frf, write_matrix

LABELS = [f"{i}:+Z" for i in range(1, 7)]
MASSES = [1.0, 0.9, 0.8, 0.7, 0.6, 0.5]
SPRINGS = np.array([900.0, 800.0, 700.0, 600.0, 500.0, 400.0])
REFS = [0, 3]  # shaker at 1:+Z and 4:+Z


def _chain(springs=SPRINGS):
    return chain(MASSES, springs, viscous=[0.3, 0.2, 0.4, 0.3, 0.2, 0.3])


TRUTH = _chain()
WN = TRUTH.natural_frequencies()
# Every mode in the band, ~5 lines per half-power bandwidth of the most lightly damped.
OMEGA = np.linspace(0.5 * WN[0], 1.2 * WN[-1], 900)


def _accelerance(system, omega=OMEGA):
    return -(omega**2)[:, None, None] * system.frf(omega)[:, :, REFS]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("suspects")
    refs = [LABELS[j] for j in REFS]
    H = add_noise(_accelerance(TRUTH), 0.02, np.random.default_rng(2))
    out = {"dir": d}
    out["ok"] = write_frf(d / "ok.uff", FRFData(H, OMEGA, "accelerance", LABELS, refs),
                          binary=True)
    # An .npz written with the frequencies in Hz where rad/s belong.
    out["hz"] = write_frf(d / "hz.npz", FRFData(H, OMEGA / (2 * np.pi), "accelerance",
                                                LABELS, refs))
    # A UFF file whose axis holds rad/s where the format says Hz: read 2π too high.
    out["radps"] = write_frf(d / "radps.uff", FRFData(H, 2 * np.pi * OMEGA, "accelerance",
                                                      LABELS, refs), binary=True)
    # Accelerance, and mobility, written as receptance.
    out["accelerance"] = write_frf(d / "acc.npz", FRFData(H, OMEGA, "receptance", LABELS,
                                                          refs))
    mobility = H / (1j * OMEGA)[:, None, None]
    out["mobility"] = write_frf(d / "mob.npz", FRFData(mobility, OMEGA, "receptance",
                                                       LABELS, refs))
    # The accelerometers at 3 and 6 labelled the other way round (references unchanged).
    swapped = list(LABELS)
    swapped[2], swapped[5] = swapped[5], swapped[2]
    out["swapped"] = write_frf(d / "swapped.uff", FRFData(H, OMEGA, "accelerance", swapped,
                                                          refs), binary=True)
    # Labelled model files, rows in another order: matched to the responses by label.
    perm = [4, 1, 5, 0, 3, 2]
    lab = [LABELS[i] for i in perm]
    out["M"] = write_matrix(d / "M.npz", TRUTH.M[np.ix_(perm, perm)], labels=lab)
    out["K"] = write_matrix(d / "K.npz", TRUTH.K[np.ix_(perm, perm)], labels=lab)
    # A model a few per cent off: springs 3 % stiff, 2 % soft, alternately.
    off = _chain(SPRINGS * np.array([1.03, 0.98, 1.03, 0.98, 1.03, 0.98]))
    out["K_off"] = write_matrix(d / "K_off.npz", off.K, labels=LABELS)
    # validate takes the model's labels from --stiffness: its C is in the same order.
    out["C"] = write_matrix(d / "C.npz", TRUTH.C[np.ix_(perm, perm)], labels=lab)
    return out


def run(capsys, *argv):
    rc = main([str(a) for a in argv])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def _identify(files, frf, *extra, mass="M", stiffness="K"):
    d = files["dir"]
    return ["identify", "damping", files[frf], "--mass", files[mass], "--stiffness",
            files[stiffness], "--out", d / "C_out.npy", "--report", d / "C_out.html", *extra]


# What each mistake's message must say to do, in command-line terms (the swapped file's
# rows hold '6:+Z' third and '3:+Z' sixth: the pair is named in the file's order).
FIXES = {
    "hz": ("hz", "K", "M", "--file-frequency hz"),
    "radps": ("radps", "K", "M", "--file-frequency rad/s"),
    "accelerance": ("accelerance", "K", "M", "--file-kind accelerance"),
    "mobility": ("mobility", "K", "M", "--file-kind mobility"),
    "swap-mk": ("ok", "M", "K", "exchange the files of --mass and --stiffness"),
    "swapped-labels": ("swapped", "K", "M", "'6:+Z' and '3:+Z' look swapped"),
}


@pytest.mark.parametrize("mistake", sorted(FIXES))
def test_each_mistake_stops_identify_with_exit_3_and_writes_nothing(files, capsys, mistake):
    frf, k, m, fix = FIXES[mistake]
    rc, out, err = run(capsys, *_identify(files, frf, "--json", mass=m, stiffness=k))
    assert rc == 3, err
    assert fix in err and "nothing was written" in err and "--force" in err
    d = files["dir"]
    assert not (d / "C_out.npy").exists() and not (d / "C_out.html").exists()
    assert not list(d.glob("*.tmp*"))  # no partial file either
    r = json.loads(out)
    assert r["stopped"] is True and r["exit_code"] == 3
    assert any(s["decisive"] and s["misfit_corrected"] < s["misfit_given"] / 5
               for s in r["suspects"])


@pytest.mark.parametrize("mistake", ["hz", "swapped-labels"])
def test_force_writes_anyway_and_still_warns(files, capsys, mistake):
    frf, k, m, fix = FIXES[mistake]
    d = files["dir"]
    rc, out, err = run(capsys, *_identify(files, frf, "--force", mass=m, stiffness=k))
    try:
        assert rc == 0, err
        assert (d / "C_out.npy").exists() and (d / "C_out.html").exists()
        assert "SuspectInputWarning" in err and "--force: written although" in err
        assert fix in err
    finally:
        for name in ("C_out.npy", "C_out.html"):
            (d / name).unlink(missing_ok=True)


@pytest.mark.parametrize("stiffness", ["K", "K_off"])
def test_correct_data_with_noise_and_model_error_pass_without_a_suspect(files, capsys,
                                                                         stiffness):
    d = files["dir"]
    rc, out, err = run(capsys, "identify", "damping", files["ok"], "--mass", files["M"],
                       "--stiffness", files[stiffness], "--out", d / "C_ok.npy", "--json")
    assert rc == 0, err
    r = json.loads(out)
    assert r["suspects"] == [] and "SuspectInputWarning" not in err
    assert (d / "C_ok.npy").exists()


@pytest.mark.parametrize(("frf", "fix"), [("hz", ["--file-frequency", "hz"]),
                                          ("radps", ["--file-frequency", "rad/s"]),
                                          ("accelerance", ["--file-kind", "accelerance"]),
                                          ("mobility", ["--file-kind", "mobility"])])
def test_the_fix_a_stop_names_makes_the_command_pass_with_the_right_answer(files, capsys,
                                                                          frf, fix):
    # The options the messages name read the mistaken file as the correct one is read:
    # the same C as from the correct file, no suspect.
    d = files["dir"]
    common = ["--mass", files["M"], "--stiffness", files["K"], "--json", "--no-refine"]
    rc, out, err = run(capsys, "identify", "damping", files["ok"], *common, "--out",
                       d / "C_ref.npy")
    assert rc == 0, err
    rc, fixed, err = run(capsys, "identify", "damping", files[frf], *fix, *common, "--out",
                         d / f"C_{frf}.npy")
    assert rc == 0, err
    assert json.loads(fixed)["suspects"] == []
    # The same data, the same linear estimator: equal to round-off (the mobility file's
    # H / (i omega) and back, the Hz file's omega / 2 pi and back: a few ulps).
    np.testing.assert_allclose(np.load(d / f"C_{frf}.npy"), np.load(d / "C_ref.npy"),
                               rtol=1e-9, atol=1e-12 * np.abs(np.load(d / "C_ref.npy")).max())


def test_a_check_that_only_suspects_warns_and_goes_on(files, capsys):
    # K - 1.5 ω1² M is indefinite (its lowest mode negative): suspicious, and no other
    # reading fits better.
    d = files["dir"]
    bad = write_matrix(d / "K_bad.npz", TRUTH.K - 1.5 * WN[0] ** 2 * TRUTH.M, labels=LABELS)
    rc, out, err = run(capsys, "identify", "damping", files["ok"], "--mass", files["M"],
                       "--stiffness", bad, "--out", d / "C_bad.npy", "--json")
    assert rc == 0, err
    r = json.loads(out)
    assert r["suspects"] and not any(s["decisive"] for s in r["suspects"])
    assert (d / "C_bad.npy").exists()


VALIDATE_FIXES = {
    "hz": ("hz", "--file-frequency hz"),
    "accelerance": ("accelerance", "--file-kind accelerance"),
    "swapped-labels": ("swapped", "'6:+Z' and '3:+Z' look swapped"),
}


@pytest.mark.parametrize("mistake", sorted(VALIDATE_FIXES))
def test_validate_stops_on_the_same_mistakes(files, capsys, mistake):
    frf, fix = VALIDATE_FIXES[mistake]
    d = files["dir"]
    argv = ["validate", files[frf], "--mass", files["M"], "--stiffness", files["K"],
            "--damping", files["C"], "--plot", d / "v.png"]
    rc, _, err = run(capsys, *argv)
    assert rc == 3, err
    assert fix in err and not (d / "v.png").exists()
    rc, _, err = run(capsys, *argv, "--force")
    assert rc == 0 and (d / "v.png").exists()
    (d / "v.png").unlink()


def test_validate_of_correct_data_has_no_suspect(files, capsys):
    rc, out, err = run(capsys, "validate", files["ok"], "--mass", files["M"], "--stiffness",
                       files["K"], "--damping", files["C"], "--json")
    assert rc == 0, err
    assert json.loads(out)["suspects"] == []


# -- the sensor check at the API --------------------------------------------------------


def _modal_frf(wn, shapes, zeta, omega, out, inp):
    """Receptance by modal superposition (mass-normalised shapes), (L, len(out), len(inp))."""
    d = 1.0 / (wn**2 - omega[:, None] ** 2 + 2j * zeta * wn * omega[:, None])
    return np.einsum("rk,lk,jk->lrj", shapes[out], d, shapes[inp])


def _beam_test(seed, swap=None, flip=None, stiffness_error=0.0, band_modes=8):
    """A cantilever's FRFs at 20 sensors (5 % noise, damping 0.1-2 %) and its model."""
    beam = clamped_beam(60)
    lam, shapes = sla.eigh(beam.K, beam.M)
    wn = np.sqrt(lam)
    rng = np.random.default_rng(seed)
    sensors = beam_translations(60)[2::3]
    band = (0.5 * wn[0], 1.1 * wn[band_modes - 1] if band_modes > 1 else
            0.5 * (wn[0] + wn[1]))
    omega = np.linspace(*band, 2000)
    H = _modal_frf(wn, shapes, rng.uniform(0.001, 0.02, wn.size), omega, sensors,
                   sensors[[-1, 5]])
    H = add_noise(H, 0.05, rng)
    if swap is not None:
        H[:, list(swap)] = H[:, list(swap[::-1])]
    if flip is not None:
        H[:, flip] *= -1
    # Model error: every coordinate's stiffness scaled by up to +-stiffness_error.
    scale = 1 + stiffness_error * rng.uniform(-1, 1, beam.K.shape[0])
    lam_m, shapes_m = sla.eigh(beam.K * scale[:, None] * scale[None, :], beam.M)
    labels = [f"{k + 1}:+Z" for k in range(sensors.size)]
    return H, omega, np.sqrt(lam_m), shapes_m[sensors], labels


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_sensor_check_names_the_swapped_pair_exactly(seed):
    from specbasis.sensorcheck import sensor_suspicion

    H, omega, wn, shapes, labels = _beam_test(seed, swap=(4, 11), stiffness_error=0.03)
    found = sensor_suspicion(H, omega, wn, shapes, labels=labels)
    assert [(s.reading, s.coordinates) for s in found] == [("swap-responses", (4, 11))]
    assert "responses '5:+Z' and '12:+Z' look swapped" in found[0].message


def test_the_sensor_check_names_a_sensor_mounted_upside_down():
    from specbasis.sensorcheck import sensor_suspicion

    H, omega, wn, shapes, labels = _beam_test(3, flip=7, stiffness_error=0.03)
    found = sensor_suspicion(H, omega, wn, shapes, labels=labels)
    assert [(s.reading, s.coordinates) for s in found] == [("flip-response", (7,))]
    assert "'8:+Z' looks to have the wrong sign" in found[0].message


@pytest.mark.parametrize("seed", range(6))
def test_the_sensor_check_is_silent_on_correct_data_with_noise_and_model_error(seed):
    from specbasis.sensorcheck import sensor_suspicion

    H, omega, wn, shapes, labels = _beam_test(seed, stiffness_error=0.03)
    assert sensor_suspicion(H, omega, wn, shapes, labels=labels) == []


def test_the_sensor_check_does_not_judge_with_one_mode_in_the_band():
    from specbasis.sensorcheck import sensor_suspicion

    H, omega, wn, shapes, labels = _beam_test(0, swap=(4, 11), band_modes=1)
    assert ((wn > omega[0]) & (wn < omega[-1])).sum() == 1
    assert sensor_suspicion(H, omega, wn, shapes, labels=labels) == []


def test_identify_damping_reports_a_swap_as_a_decisive_suspect():
    from specbasis import SuspectInputWarning

    H = add_noise(TRUTH.frf(OMEGA)[:, :, REFS], 0.02, np.random.default_rng(4))
    H[:, [2, 5]] = H[:, [5, 2]]
    refs = [LABELS[j] for j in REFS]
    frf = FRFData(H, OMEGA, "receptance", LABELS, refs)
    with pytest.warns(SuspectInputWarning, match=r"'3:\+Z' and '6:\+Z' look swapped"):
        r = identify_damping(frf, TRUTH.M, TRUTH.K, full_output=True)
    (s,) = [s for s in r.suspects if s.check == "sensors"]
    assert s.reading == "swap-responses" and s.coordinates == (2, 5) and s.decisive
    assert s.misfit_corrected < s.misfit_given / 5
    assert r.to_dict()["suspects"][0]["coordinates"] == [2, 5]
    # The same data with the rows put right: no suspicion at all.
    H[:, [2, 5]] = H[:, [5, 2]]
    data = ResponseData.from_frf(H, OMEGA, inputs=REFS)

    with warnings.catch_warnings():
        warnings.simplefilter("error", SuspectInputWarning)
        warnings.simplefilter("ignore", RuntimeWarning)
        clean = identify_damping(data, TRUTH.M, TRUTH.K, full_output=True)
    assert clean.suspects == ()


@pytest.mark.parametrize("pair", [(1, 3), (0, 4)])
def test_a_swap_on_a_symmetric_structure_is_told_from_its_mirror_image(pair):
    # A clamped-clamped beam seen at 5 symmetric sensors: exchanging sensors 2 and 4
    # changes the mode shapes exactly as exchanging 1 and 5 does (up to each mode's sign),
    # so the shapes alone cannot tell the two; the FRF fit, with the references labelled
    # right, can. The check named the mirror pair, the fit did not confirm it, and the
    # command went on (exit 0, damping ratio 1 for a mode that is not there).
    from specbasis import SuspectInputWarning, System, condense

    fe = clamped_beam(12, ends="clamped-clamped")
    retained = beam_translations(12, ends="clamped-clamped")[[1, 3, 5, 7, 9]]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        red = condense(fe.M, fe.K, retained, method="guyan")
    M, K = np.asarray(red.M), np.asarray(red.K)
    wn = red.natural_frequencies()
    beta = 0.02 / (wn[0] + wn[2])
    truth = System(M, K, C=beta * wn[0] * wn[2] * M + beta * K)
    omega = np.linspace(0.3 * wn[0], 1.2 * wn[-1], 2000)
    labels = [f"{i}:+Z" for i in range(1, 6)]
    H = add_noise(-(omega**2)[:, None, None] * truth.frf(omega), 0.01,
                  np.random.default_rng(5))
    # The two sensors' records in each other's rows (what their labels exchanged against
    # a labelled model comes to); every coordinate was hit, its reference labelled right.
    i, j = pair
    H[:, [i, j]] = H[:, [j, i]]
    frf = FRFData(H, omega, "accelerance", labels, labels)
    with pytest.warns(SuspectInputWarning, match="look swapped"):
        r = identify_damping(frf, M, K, full_output=True)
    (s,) = [s for s in r.suspects if s.check == "sensors"]
    assert s.reading == "swap-responses" and s.coordinates == pair and s.decisive
    assert s.alternatives == ()  # the fit chose
