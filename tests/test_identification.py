"""Identification with its evidence: refined answers, verdicts, uncertainties, caught mistakes."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp

import specbasis as sb
from helpers import rel
from specbasis import (
    MatrixPropertyError,
    NonUniqueWarning,
    NotPositiveDefiniteWarning,
    ResponseData,
    SuspectInputWarning,
    add_noise,
    identify_complex_stiffness,
    identify_damping,
    identify_mass,
)
from specbasis.examples import (
    beam_translations,
    chain,
    clamped_beam,
    fabunmi_1988,
    grid_frame,
    grid_frame_dof,
)
from specbasis.identification import Identification
from specbasis.outputerror import Lines
from specbasis.starts import band_modes

RMS = np.sqrt(2 / 3)  # rms of add_noise's uniform complex error per unit level

CHAIN = dict(masses=[1.0, 1.2, 0.8, 1.0], springs=[40.0, 30.0, 35.0, 25.0],
             viscous=[1.2, 0.6, 0.3, 0.3])


def quiet(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fn(*args, **kwargs)


def strict(fn, *args, **kwargs):
    """Call with every SpecbasisError warning but NonUnique an error: no false alarm."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", SuspectInputWarning)
        warnings.simplefilter("error", NotPositiveDefiniteWarning)
        warnings.simplefilter("ignore", NonUniqueWarning)
        return fn(*args, **kwargs)


@pytest.fixture(scope="module")
def viscous_chain():
    s = chain(CHAIN["masses"], CHAIN["springs"], viscous=CHAIN["viscous"])
    w = np.linspace(0.5, 12.0, 600)
    return s, w


# --------------------------------------------------------------------------- the result


def test_full_output_carries_the_evidence(viscous_chain):
    s, w = viscous_chain
    data = ResponseData.from_frf(add_noise(s.frf(w), 0.02, rng=1), w)
    r = strict(identify_damping, data, s.M, s.K, full_output=True)
    assert isinstance(r, Identification)
    assert r.verdict == "consistent" and r.estimator.startswith("refined")
    assert r.start in r.start_frf_errors and r.iterations >= 1 and r.converged
    # The misfit is the noise: uniform errors of 2 % have an rms of 1.63 %.
    assert r.noise_level == pytest.approx(0.02 * RMS, rel=0.05)
    assert r.frf_error == pytest.approx(0.02 * RMS, rel=0.1)
    assert r.noise_estimated and abs(r.whiteness) < 0.1
    assert r.std.shape == (4, 4) and np.all(r.std > 0)
    assert rel(r.matrix, s.C) < 5 * np.linalg.norm(r.std) / np.linalg.norm(s.C)
    np.testing.assert_allclose(r.damping_ratios, s.damped_modes().damping_ratios, rtol=0.05)
    assert np.all(r.modal.damping_ratio_std > 0)
    json.dumps(r.to_dict())  # plain types only


def test_refine_false_is_the_linear_estimator_as_it_is(viscous_chain):
    s, w = viscous_chain
    data = ResponseData.from_frf(add_noise(s.frf(w), 0.02, rng=2), w)
    for weighting in ("none", "column-norm", "lag-iv"):
        plain = quiet(identify_damping, data, s.M, s.K, weighting=weighting, refine=False)
        full = quiet(identify_damping, data, s.M, s.K, weighting=weighting, refine=False,
                     full_output=True)
        np.testing.assert_array_equal(full.matrix, plain)
        assert full.estimator == weighting and full.iterations == 0


def test_refinement_beats_every_linear_estimator(viscous_chain):
    s, w = viscous_chain
    errors = {"refined": [], "none": [], "column-norm": [], "lag-iv": []}
    for seed in range(5):
        data = ResponseData.from_frf(add_noise(s.frf(w), 0.05, rng=20 + seed), w)
        errors["refined"].append(rel(quiet(identify_damping, data, s.M, s.K), s.C))
        for k in ("none", "column-norm", "lag-iv"):
            errors[k].append(rel(quiet(identify_damping, data, s.M, s.K, weighting=k,
                                       refine=False), s.C))
    best_linear = min(np.median(v) for k, v in errors.items() if k != "refined")
    assert np.median(errors["refined"]) < best_linear / 3, errors


@pytest.mark.parametrize("quantity", ["damping", "stiffness", "mass"])
def test_every_quantity_is_refined_and_exact_on_noise_free_data(quantity):
    s = fabunmi_1988()
    w = np.linspace(0.1, 8.0, 400)
    data = ResponseData.from_frf(s.frf(w), w)
    if quantity == "damping":
        r = strict(identify_damping, data, s.M, s.K, "hysteretic", full_output=True)
        truth = s.D
    elif quantity == "stiffness":
        r = strict(identify_complex_stiffness, data, s.M, full_output=True)
        truth = s.K + 1j * s.D
    else:
        r = strict(identify_mass, data, s.K, D=s.D, full_output=True)
        truth = s.M
    assert r.verdict == "consistent" and r.frf_error < 1e-10
    assert rel(r.matrix, truth) < 1e-9
    np.testing.assert_allclose(r.modal.natural_frequencies, s.damped_modes().natural_frequencies,
                               rtol=1e-9)


def test_element_matrices_cut_the_error_as_the_bound_says():
    """Three dashpots instead of six entries: the Fisher bound predicts the error ratio."""
    s = chain([1.0, 1.2, 0.8], [50.0, 40.0, 30.0], viscous=[0.3, 0.2, 0.5])
    w = np.linspace(1.0, 14.0, 300)
    B = np.zeros((3, 3, 3))
    B[0, 0, 0] = 1.0
    for k, (i, j) in enumerate(((0, 1), (1, 2)), start=1):
        B[k, i, i] = B[k, j, j] = 1.0
        B[k, i, j] = B[k, j, i] = -1.0
    err, std = {"full": [], "elements": []}, {"full": [], "elements": []}
    for seed in range(12):
        data = ResponseData.from_frf(add_noise(s.frf(w), 0.05, rng=seed), w)
        for key, kw in (("full", {}), ("elements", {"elements": B})):
            r = quiet(identify_damping, data, s.M, s.K, full_output=True, **kw)
            err[key].append(np.linalg.norm(r.matrix - s.C) ** 2)
            std[key].append(np.linalg.norm(r.std) ** 2)
    observed = np.sqrt(np.mean(err["full"]) / np.mean(err["elements"]))
    bound = np.sqrt(np.mean(std["full"]) / np.mean(std["elements"]))
    assert bound > 1.5  # 1.77 here: the errors nearly halve
    # 12 seeds: the observed ratio of rms errors scatters by ~25 % around the bound's.
    assert 0.65 * bound <= observed <= 1.5 * bound


# --------------------------------------------------------------------------- the verdict


def test_a_band_without_every_resonance_gives_a_non_unique_damping():
    s = fabunmi_1988()
    w = np.linspace(0.1, 3.0, 100)  # the paper's band: 2 of 3 resonances
    data = ResponseData.from_frf(add_noise(s.frf(w), 0.05, rng=1300), w)
    with pytest.warns(NonUniqueWarning, match="weakest stands only"):
        r = identify_damping(data, s.M, s.K, "hysteretic", full_output=True)
    # The paper's sequential test says rank 2 < R; judged jointly the data hold a third
    # term, the quasi-static one of the 6.4 rad/s mode, weakly (under 10 x its threshold):
    # the damping of that mode is barely in the data, and the fit says so.
    assert r.basis.sequential_rank == 2 and r.basis.rank == 3
    assert r.basis.joint.margins[2] < 3
    assert r.verdict == "non-unique"
    assert "weakest stands only" in " ".join(r.reasons)
    assert np.linalg.norm(r.std) > 0.1 * np.linalg.norm(r.matrix)  # the data say so


def test_a_weak_mode_below_the_sequential_threshold_is_counted_jointly_and_unique():
    s = fabunmi_1988()
    w = np.linspace(0.1, 8.0, 1000)
    data = ResponseData.from_frf(add_noise(s.frf(w), 0.05, rng=3), w)
    with warnings.catch_warnings():
        warnings.simplefilter("error", NonUniqueWarning)
        r = identify_damping(data, s.M, s.K, "hysteretic", full_output=True)
    # Each coordinate alone (the paper's test): rank 2 of 3; all three together: 3.
    assert r.basis.sequential_rank == 2 and r.basis.rank == 3
    assert r.verdict == "consistent"
    assert rel(r.matrix, s.D) < 0.01


@pytest.fixture(scope="module")
def condensed_beam():
    """A damped cantilever SEREP-condensed to four translations: test data of the full
    model, M and K of the reduced one (model error, noise-free)."""
    beam = clamped_beam(40)
    M, K = beam.M, beam.K
    tr = beam_translations(40)
    C = 2e-3 * K + 0.5 * M
    C[tr[20], tr[20]] += 0.2
    full = sb.System(M, K, C=C)
    r = tr[[9, 19, 29, 39]]
    wn = full.natural_frequencies()
    w = np.linspace(0.5 * wn[0], 1.1 * wn[3], 400)
    H = full.frf(w, coordinates=r)
    reduced = quiet(sb.condense, M, K, r, w, method="serep")
    _, psi = sla.eigh(K, M, subset_by_index=[0, 3])
    T = psi @ np.linalg.inv(psi[r])
    projected = (T.T @ C @ T + (T.T @ C @ T).T) / 2
    return full, reduced, w, H, projected


def test_model_error_is_detected_and_the_fit_is_made_in_the_users_measure(condensed_beam):
    full, reduced, w, H, projected = condensed_beam
    data = ResponseData.from_frf(H, w)
    r = quiet(identify_damping, data, reduced.M, reduced.K, full_output=True)
    assert r.verdict == "model-error" and "do not describe the structure" in r.reasons[0]
    assert r.estimator == "refined (least squares in receptance, model error)"
    truth_misfit = np.linalg.norm(sb.System(reduced.M, reduced.K, C=projected).frf(w) - H) \
        / np.linalg.norm(H)
    # The refined damping reproduces the measured FRFs at least as well as the truth does.
    assert r.frf_error <= truth_misfit * (1 + 1e-6)
    assert r.frf_error < 0.5 * min(r.start_frf_errors.values()) or \
        r.frf_error <= min(r.start_frf_errors.values())
    np.testing.assert_allclose(r.damping_ratios, full.damped_modes().damping_ratios[:4],
                               rtol=0.05)


@pytest.fixture(scope="module")
def condensed_plate():
    """A clamped plate-like frame (588 DOFs, Rayleigh damping of 1 % at modes 1 and 4
    and one discrete damper) SEREP-condensed to four coordinates where no mode
    vanishes: test data of the full model, noise-free, the issue's case in small."""
    nx = ny = 14
    g = grid_frame(nx + 1, ny, support="clamped-edge", sparse=False)
    M, K = g.M, g.K
    wn = g.natural_frequencies()
    a, b = np.linalg.solve([[1 / (2 * wn[0]), wn[0] / 2], [1 / (2 * wn[3]), wn[3] / 2]],
                           [0.01, 0.01])
    C = a * M + b * K
    d = grid_frame_dof(nx + 1, ny, nx // 2 + 1, ny - 1, "v", "clamped-edge")
    C[d, d] += 0.5
    r = [grid_frame_dof(nx + 1, ny, i + 1, j, c, "clamped-edge")
         for i, j, c in [(nx - 1, 3, "v"), (nx - 1, ny - 5, "u"), (nx // 2, ny // 3, "v"),
                         (2 * nx // 3, 2 * ny // 3, "u")]]
    full = sb.System(M, K, C=C)
    w = np.linspace(0.5 * wn[0], 0.5 * (wn[3] + wn[4]), 400)
    Ms, Ks = sp.csr_array(M), sp.csr_array(K)
    H = sb.System(Ms, Ks, C=sp.csr_array(C)).frf(w, coordinates=r)
    # The same plate with hysteretic damping: loss factor 0.02 and the damper's d = 0.5.
    D = 0.02 * K
    D[d, d] += 0.5
    H_hys = sb.System(Ms, Ks, D=sp.csr_array(D)).frf(w, coordinates=r)
    reduced = quiet(sb.condense, M, K, r, w, method="serep")
    _, psi = sla.eigh(K, M, subset_by_index=[0, 3])
    T = psi @ np.linalg.inv(psi[r])
    return dict(full=full, reduced=reduced, w=w, H=H, C=T.T @ C @ T, H_hys=H_hys,
                D=T.T @ D @ T)


def _misfit(system, w, H):
    return np.linalg.norm(system.frf(w) - H) / np.linalg.norm(H)


def test_model_error_with_poor_linear_starts_is_fitted_from_the_modal_start(condensed_plate):
    p = condensed_plate
    full, reduced, w, H, projected = p["full"], p["reduced"], p["w"], p["H"], p["C"]
    data = ResponseData.from_frf(H, w)
    r = strict(identify_damping, data, reduced.M, reduced.K, full_output=True)
    assert r.verdict == "model-error"
    truth_misfit = _misfit(sb.System(reduced.M, reduced.K, C=projected), w, H)
    # Every linear estimate misses the FRFs by 5x the truth's misfit or more, and the
    # minimum near each of them is a local one (15 % and worse, measured); the modal
    # start leads to the best fit, which the projected truth's misfit bounds.
    assert min(v for k, v in r.start_frf_errors.items() if k != "modal") > 4 * truth_misfit
    assert r.start == "modal"
    assert r.frf_error <= truth_misfit * (1 + 1e-6)
    assert rel(r.matrix, projected) < 0.1
    # The full model's damping ratios, to first order φᵀCφ / 2ω (mass-normalised φ;
    # off by O(ζ²) ~ 1e-4 relative here); the model error's share measured 1e-3.
    lam, phi = sla.eigh(full.K, full.M, subset_by_index=[0, 3])
    zeta = np.einsum("ir,ij,jr->r", phi, full.C, phi) / (2 * np.sqrt(lam))
    np.testing.assert_allclose(r.damping_ratios, zeta, rtol=5e-3)
    assert np.linalg.eigvalsh(r.matrix).min() > 0  # strict(): no NotPositiveDefinite either


def test_complex_stiffness_and_mass_under_model_error_fit_as_well_as_the_truth(
        condensed_plate):
    """The modes the FRFs show start the fits of K + iD (given M) and of M (given K, C):
    every linear start leads to a local minimum (measured 8 % and 15 % misfit against
    the truth's 5.2 %)."""
    p = condensed_plate
    reduced, w = p["reduced"], p["w"]
    data = ResponseData.from_frf(p["H_hys"], w)
    r = strict(identify_complex_stiffness, data, reduced.M, full_output=True)
    truth = sb.System(reduced.M, reduced.K, D=p["D"])
    assert r.verdict == "model-error" and r.start == "modal"
    assert r.frf_error <= _misfit(truth, w, p["H_hys"]) * (1 + 1e-6)
    assert rel(r.matrix, reduced.K + 1j * p["D"]) < 0.05
    # Under model error the best fit is not the truth, only as good: its damping ratios
    # sit near the truth's (measured within 7.5 %, the weakest mode at the band's top).
    np.testing.assert_allclose(r.damping_ratios, truth.damped_modes().damping_ratios,
                               rtol=0.10)

    data = ResponseData.from_frf(p["H"], w)
    r = strict(identify_mass, data, reduced.K, C=p["C"], full_output=True)
    truth = sb.System(reduced.M, reduced.K, C=p["C"])
    assert r.verdict == "model-error" and r.start == "modal"
    assert r.frf_error <= _misfit(truth, w, p["H"]) * (1 + 1e-6)
    assert rel(r.matrix, reduced.M) < 0.05
    np.testing.assert_allclose(r.modal.natural_frequencies, truth.damped_modes().
                               natural_frequencies, rtol=1e-3)


def test_band_modes_are_the_modes_of_noise_free_frfs(viscous_chain):
    s, w = viscous_chain
    lines = Lines.from_data(ResponseData.from_frf(s.frf(w), w))
    wn, zeta, phi = band_modes(lines)
    modes = s.damped_modes()
    # CMIF peaks sit near the damped frequencies, shifted by O(ζ²) and the line spacing.
    np.testing.assert_allclose(wn, np.abs(modes.eigenvalues.imag), rtol=0.01)
    # Half-power widths are exact for separated modes (1, 2 and 4); mode 3 (ζ = 0.09)
    # overlaps mode 4, whose flank widens its half-power band: a start only, within 2.5×.
    sep = [0, 1, 3]
    np.testing.assert_allclose(zeta[sep], modes.damping_ratios[sep], rtol=0.05)
    assert 1 / 2.5 < zeta[2] / modes.damping_ratios[2] < 2.5
    # Residues φ_r φ_rᵀ of mass-normalised shapes: ΦᵀMΦ = I where ζ is right.
    G = phi.T @ s.M @ phi
    np.testing.assert_allclose(G[np.ix_(sep, sep)], np.eye(3), atol=0.02)
    # Too few resonances in the band (two of four): no modes.
    low = w < 0.5 * (modes.natural_frequencies[1] + modes.natural_frequencies[2])
    assert band_modes(Lines.from_data(ResponseData.from_frf(s.frf(w[low]), w[low]))) is None


def test_repeats_give_a_measured_noise_level(viscous_chain):
    s, w = viscous_chain
    H = s.frf(w)
    reps = [ResponseData.from_frf(add_noise(H, 0.02, rng=40 + k), w) for k in range(3)]
    r = quiet(identify_damping, reps, s.M, s.K, full_output=True)
    assert not r.noise_estimated and r.verdict == "consistent"
    # The mean of 3 repeats: 0.02 * rms / sqrt(3), from their scatter (2 dof per value).
    assert r.noise_level == pytest.approx(0.02 * RMS / np.sqrt(3), rel=0.1)


def test_given_variances_weight_the_fit(viscous_chain):
    s, w = viscous_chain
    data = ResponseData.from_frf(add_noise(s.frf(w), 0.02, rng=7), w)
    variance = (0.02 * RMS * np.abs(data.X)) ** 2
    r = quiet(identify_damping, data, s.M, s.K, variance=variance, full_output=True)
    assert r.estimator == "refined (variance noise)" and not r.noise_estimated
    assert r.verdict == "consistent" and r.chi2 == pytest.approx(1.0, abs=0.15)


def test_additive_noise_of_known_variance_is_judged_by_chi2(viscous_chain):
    """Additive noise makes the relative noise vary by decades (huge at anti-resonances):
    the verdict tests the residual against the variances, not against one level."""
    s, w = viscous_chain
    H = s.frf(w)
    sigma = 2e-3 * np.abs(H).max()
    rng = np.random.default_rng(12)
    noisy = H + sigma * (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape)) \
        / np.sqrt(2)
    frf = sb.FRFData(noisy, w, variance=np.full(H.shape, sigma**2))
    r = quiet(identify_damping, frf, s.M, s.K, full_output=True)
    assert r.verdict == "consistent" and r.estimator == "refined (variance noise)"
    assert r.chi2 == pytest.approx(1.0, abs=0.1)
    assert rel(r.matrix, s.C) < 0.05


def test_frf_data_carry_their_variance_into_the_fit(viscous_chain):
    s, w = viscous_chain
    H = add_noise(s.frf(w), 0.02, rng=7)
    variance = (0.02 * RMS * np.abs(H)) ** 2
    frf = sb.FRFData(H, w, variance=variance)  # receptance: the variance of X itself
    r = quiet(identify_damping, frf, s.M, s.K, full_output=True)
    data = frf.to_response_data()
    given = quiet(identify_damping, data, s.M, s.K, variance=frf.response_variance(),
                  full_output=True)
    assert r.estimator == "refined (variance noise)" and not r.noise_estimated
    np.testing.assert_allclose(r.matrix, given.matrix, rtol=1e-12)
    # In accelerance the variance scales by ω⁴; converted back, the same fit.
    acc = quiet(identify_damping, frf.as_kind("accelerance"), s.M, s.K, full_output=True)
    np.testing.assert_allclose(acc.matrix, r.matrix, rtol=1e-8)
    # An explicit variance wins over the data's own.
    plain = quiet(identify_damping, frf, s.M, s.K, variance=variance.mean(), full_output=True)
    assert not np.allclose(plain.matrix, r.matrix, rtol=1e-9)


# --------------------------------------------------------------------------- uncertainty


@pytest.fixture(scope="module")
def coverage_runs():
    s = chain([1.0, 1.2, 0.8], [40.0, 30.0, 35.0], viscous=[1.2, 0.6, 0.3])
    w = np.linspace(0.5, 10.0, 250)
    H = s.frf(w)
    iu = np.triu_indices(3)
    runs = []
    for seed in range(60):
        data = ResponseData.from_frf(add_noise(H, 0.03, rng=500 + seed), w)
        r = quiet(identify_damping, data, s.M, s.K, full_output=True)
        runs.append(r)
    zeta = s.damped_modes().damping_ratios
    entry_hits = np.array([np.abs(r.matrix[iu] - s.C[iu]) <= 1.96 * r.std[iu] for r in runs])
    zeta_hits = np.array([np.abs(r.damping_ratios - zeta) <= 1.96 * r.modal.damping_ratio_std
                          for r in runs])
    return entry_hits, zeta_hits


def test_fisher_intervals_cover_the_true_entries_at_their_nominal_rate(coverage_runs):
    entry_hits, _ = coverage_runs
    # 60 data sets x 6 entries: the coverage of a 95 % interval is estimated to +-2.8 %.
    assert 0.88 <= entry_hits.mean() <= 0.99, entry_hits.mean(axis=0)


def test_fisher_intervals_cover_the_true_damping_ratios(coverage_runs):
    _, zeta_hits = coverage_runs
    assert 0.86 <= zeta_hits.mean() <= 0.99, zeta_hits.mean(axis=0)


# --------------------------------------------------------------------------- mistakes


def test_frequencies_in_hz_are_named():
    s = fabunmi_1988()
    w = np.linspace(0.1, 8.0, 400)
    data = ResponseData.from_frf(s.frf(w), w / (2 * np.pi))
    with pytest.warns(SuspectInputWarning, match="look in Hz|in Hz, passed as rad/s"):
        r = quiet_except_suspect(identify_damping, data, s.M, s.K, "hysteretic",
                                 full_output=True)
    assert r.verdict == "model-error"


def quiet_except_suspect(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        warnings.simplefilter("always", SuspectInputWarning)
        return fn(*args, **kwargs)


@pytest.mark.parametrize("kind, factor", [("mobility", lambda w: 1j * w),
                                          ("accelerance", lambda w: -(w**2))])
def test_accelerance_or_mobility_read_as_receptance_is_named(viscous_chain, kind, factor):
    s, w = viscous_chain
    data = ResponseData.from_frf(factor(w)[:, None, None] * s.frf(w), w)
    with pytest.warns(SuspectInputWarning, match=f"the data are {kind}"):
        quiet_except_suspect(identify_damping, data, s.M, s.K)


def test_swapped_mass_and_stiffness_are_named():
    s = fabunmi_1988()
    w = np.linspace(0.1, 8.0, 400)
    data = ResponseData.from_frf(add_noise(s.frf(w), 0.02, rng=1), w)
    with pytest.warns(SuspectInputWarning, match="M and K are swapped"):
        quiet_except_suspect(identify_damping, data, s.K, s.M, "hysteretic")


def test_a_negative_definite_mass_is_refused_and_an_indefinite_stiffness_named(viscous_chain):
    s, w = viscous_chain
    data = ResponseData.from_frf(s.frf(w), w)
    with pytest.raises(MatrixPropertyError, match="M: is negative definite"):
        identify_damping(data, -s.M, s.K)
    K_bad = s.K - 30.0 * np.eye(4)
    with pytest.warns(SuspectInputWarning, match="K: is not positive semi-definite"):
        quiet_except_suspect(identify_damping, data, s.M, K_bad)


def test_an_indefinite_identified_damping_warns_and_psd_fixes_it():
    s = chain([1.0, 1.0, 1.0], [50.0, 40.0, 30.0], viscous=[0.0, 0.0, 0.4])
    w = np.linspace(1.0, 14.0, 200)
    data = ResponseData.from_frf(add_noise(s.frf(w), 0.02, rng=1), w)
    with pytest.warns(NotPositiveDefiniteWarning, match="identified C is not positive"):
        quiet_except(identify_damping, NotPositiveDefiniteWarning, data, s.M, s.K)
    C = strict(identify_damping, data, s.M, s.K, psd=True)
    assert np.linalg.eigvalsh(C).min() >= -1e-12


def quiet_except(fn, category, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        warnings.simplefilter("always", category)
        return fn(*args, **kwargs)


@pytest.mark.parametrize("seed", range(4))
def test_no_false_alarm_on_correct_noisy_data(viscous_chain, seed):
    s, w = viscous_chain
    data = ResponseData.from_frf(add_noise(s.frf(w), 0.03, rng=700 + seed), w)
    r = strict(identify_damping, data, s.M, s.K, full_output=True)
    assert r.verdict == "consistent" and not r.warnings
    strict(identify_complex_stiffness, data, s.M)
    strict(identify_mass, data, s.K, C=s.C)


def test_bad_options_are_refused(viscous_chain):
    s, w = viscous_chain
    data = ResponseData.from_frf(s.frf(w), w)
    for kwargs, match in (({"refine": "yes"}, "refine"), ({"measure": "velocity"}, "measure"),
                          ({"noise_floor": -1.0}, "noise_floor"),
                          ({"elements": []}, "elements"),
                          ({"variance": np.ones(3)}, "variance")):
        with pytest.raises(sb.SpecbasisError, match=match):
            identify_damping(data, s.M, s.K, **kwargs)


def test_damped_modes_of_one_mass_are_the_closed_form():
    m, k, c = 2.0, 800.0, 4.0
    modes = chain([m], [k], viscous=[c]).damped_modes()
    assert modes.natural_frequencies[0] == pytest.approx(np.sqrt(k / m), rel=1e-12)
    assert modes.damping_ratios[0] == pytest.approx(c / (2 * np.sqrt(k * m)), rel=1e-12)
    # Hysteretic: λ² = -(k / m)(1 + iη), so ζ = sin(arctan(η) / 2) (η / 2 to first order).
    eta = 0.1
    hys = sb.System(np.array([[m]]), np.array([[k]]), D=np.array([[eta * k]])).damped_modes()
    assert hys.damping_ratios[0] == pytest.approx(np.sin(np.arctan(eta) / 2), rel=1e-12)


def test_free_free_model_reports_its_rigid_body_mode_without_a_damping_ratio():
    # Dampers only between masses: the rigid-body mode (λ = 0) has no damping ratio.
    free = chain([1.0, 1.5, 1.0], [30.0, 20.0], viscous=[0.6, 0.4], grounded=False)
    modes = free.damped_modes()
    assert modes.eigenvalues[0] == 0 and modes.natural_frequencies[0] == 0
    assert np.isnan(modes.damping_ratios[0])
    # C = 0.02 K is proportional: |λ| of each elastic mode is its undamped frequency.
    wn = np.sqrt(sla.eigh(free.K, free.M, eigvals_only=True)[1:])
    np.testing.assert_allclose(modes.natural_frequencies[1:], wn, rtol=1e-10)
    np.testing.assert_allclose(modes.damping_ratios[1:], 0.01 * wn, rtol=1e-10)

    w = np.linspace(0.5, 10.0, 400)
    data = ResponseData.from_frf(free.frf(w), w)
    r = strict(identify_damping, data, free.M, free.K, full_output=True)
    assert rel(r.matrix, free.C) < 1e-6
    assert r.verdict == "consistent"
    assert np.isnan(r.damping_ratios[0]) and np.isnan(r.modal.damping_ratio_std[0])
    assert np.all(np.isfinite(r.modal.damping_ratio_std[1:]))
    # JSON has no NaN: undefined is null.
    d = json.loads(json.dumps(r.to_dict(), allow_nan=False))
    assert d["damping_ratios"][0] is None and d["damping_ratio_std"][0] is None


# --------------------------------------------------------------------------- silent variances


def test_zero_variances_neither_weight_the_fit_nor_judge_it(viscous_chain):
    """One average: coherence 1, variance 0 by construction. They are set aside with a
    warning: the fit and verdict are those of the same FRFs without variances."""
    from specbasis import VarianceWarning

    s, w = viscous_chain
    H = add_noise(s.frf(w), 0.02, rng=7)
    plain = quiet(identify_damping, sb.FRFData(H, w), s.M, s.K, full_output=True)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = identify_damping(sb.FRFData(H, w, variance=np.zeros(H.shape)), s.M, s.K,
                             full_output=True)
    said = [x for x in caught if issubclass(x.category, VarianceWarning)]
    assert len(said) == 1 and "estimated from the data" in str(said[0].message)
    assert said[0].filename == __file__  # the warning points at the call
    assert any("every variance is zero" in m for m in r.warnings)
    assert r.verdict == plain.verdict == "consistent"
    assert r.estimator == plain.estimator and r.noise_estimated
    np.testing.assert_allclose(r.matrix, plain.matrix, rtol=1e-12)
    # 2 % noise over 600 lines: C to a few per cent of the noise-free truth.
    assert rel(r.matrix, s.C) < 0.05


def test_some_zero_variances_are_taken_as_typical(viscous_chain):
    """Zeros at every other line among variances of 2 % multiplicative noise: taken as the
    others' median relative variance (here the truth, (0.02 RMS)^2), the fit is weighted by
    the variances and judged by chi2 (1 at the noise), not by an infinite weight."""
    from specbasis import VarianceWarning

    s, w = viscous_chain
    H = add_noise(s.frf(w), 0.02, rng=7)
    variance = (0.02 * RMS * np.abs(H)) ** 2
    variance[::2] = 0.0
    with pytest.warns(VarianceWarning, match=r"variances are zero .* median relative"):
        r = identify_damping(sb.FRFData(H, w, variance=variance), s.M, s.K,
                             full_output=True)
    assert r.estimator == "refined (variance noise)" and r.verdict == "consistent"
    assert r.chi2 == pytest.approx(1.0, abs=0.15)  # as with all variances given
    assert rel(r.matrix, s.C) < 0.05


def test_one_average_frf_file_end_to_end(tmp_path, capsys):
    """Issue 24: `frf` with one average writes coherence 1 and variance 0 (to round-off);
    `identify damping` then gave model-error on consistent data. Simulated: a 3-mass
    chain (modes 31.7, 88.8, 128 Hz) hit once at mass 1, driven also by an unmeasured
    white force at 1 % of the hammer's rms (noise the same fraction of every response:
    the FRF's noise is multiplicative), recorded as one period at 1,024 Hz."""
    from specbasis.cli import main
    from specbasis.io import read_frf, write_frf, write_time
    from specbasis.noiselevel import SILENT_VARIANCE
    from specbasis.timedata import TimeData

    fs, n = 1024.0, 2048
    system = chain([1.0, 1.0, 1.0], [2e5, 2e5, 2e5], viscous=[60.0, 60.0, 60.0])
    force = np.zeros(n)
    force[51:57] = 100.0 * np.sin(np.pi * (np.arange(6) + 0.3) / 6.1)
    driving = force + 0.01 * force.std() * np.random.default_rng(3).standard_normal(n)
    omega = 2 * np.pi * np.fft.rfftfreq(n, 1 / fs)
    acc = -(omega**2)[:, None] * system.frf(omega)[:, :, 0]
    acc = np.fft.irfft(acc * np.fft.rfft(driving)[:, None], n=n, axis=0).T
    labels = ["100:+Z", "1:+Z", "2:+Z", "3:+Z"]
    write_time(tmp_path / "hit.npz", TimeData(np.vstack([force, acc]), fs, labels,
                                              quantities=["force"] + 3 * ["acceleration"]))
    assert main(["frf", str(tmp_path / "hit.npz"), "--window", "none", "--out",
                 str(tmp_path / "frf.npz"), "--quiet"]) == 0
    capsys.readouterr()
    frf = read_frf(tmp_path / "frf.npz")
    assert np.all(frf.variance <= SILENT_VARIANCE * np.abs(frf.H) ** 2)  # says nothing
    # The hammer hit mass 1: its force is the coordinate 1:+Z's (a label the force
    # channel cannot carry beside the response's).
    kept = dict(coherence=frf.coherence, variance=frf.variance)
    write_frf(tmp_path / "frf.npz", sb.FRFData(frf.H, frf.omega, frf.kind, frf.responses,
                                               ["1:+Z"], **kept))
    write_frf(tmp_path / "plain.npz", sb.FRFData(frf.H, frf.omega, frf.kind, frf.responses,
                                                 ["1:+Z"]))
    np.save(tmp_path / "M.npy", system.M)
    np.save(tmp_path / "K.npy", system.K)
    results, C = {}, {}
    for name in ("frf", "plain"):
        # 5-150 Hz: the three modes, where the pulse's spectrum is flat.
        assert main(["identify", "damping", str(tmp_path / f"{name}.npz"), "--mass",
                     str(tmp_path / "M.npy"), "--stiffness", str(tmp_path / "K.npy"),
                     "--band", "5:150", "--hz", "--out", str(tmp_path / f"C_{name}.npy"),
                     "--json"]) == 0
        results[name] = json.loads(capsys.readouterr().out)
        C[name] = np.load(tmp_path / f"C_{name}.npy")
    r = results["frf"]
    assert any(w.startswith("VarianceWarning") and "every variance is zero" in w
               for w in r["warnings"])
    assert r["verdict"] == results["plain"]["verdict"] == "consistent"
    # C as without variances (the same fit), and near the noise-free truth: 0.6 % noise
    # per value over 146 lines x 3 responses leaves C within 0.1 % (it was model-error,
    # the fit weighted by round-off).
    np.testing.assert_allclose(C["frf"], C["plain"], rtol=1e-12, atol=0)
    assert rel(C["frf"], system.C) < 1e-3


def test_a_white_residual_judged_by_its_rms_alone_names_additive_noise_and_the_remedy():
    # Additive noise of 1e-4 of the peak (80 dB), no variances: the relative residual's
    # rms is dominated by the FRFs' minima, 40 x the noise of the typical line, and the
    # verdict reads model error although C is within 0.2 %. The reasons say that such
    # noise gives the same figures, and that variances tell them apart; given, they do.
    s = sb.examples.random_system(4, rng=0, damping="viscous", band=(1.0, 10.0))
    w = np.linspace(0.5, 12.0, 300)
    H = s.frf(w)
    b = 1e-4 * np.abs(H).max()
    rng = np.random.default_rng(100)
    noisy = H + b * (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape)) / 2**0.5
    r = quiet(identify_damping, sb.FRFData(noisy, w), s.M, s.K, full_output=True)
    assert rel(r.matrix, s.C) < 0.005
    assert r.verdict == "model-error" and "do not describe the structure" in r.reasons[0]
    assert "x the data's own noise estimate from their typical line" in r.reasons[0]
    assert "additive noise near its minima" in r.reasons[1]
    assert "give the FRFs' variances" in r.reasons[1]
    known = quiet(identify_damping, sb.FRFData(noisy, w, variance=np.full(H.shape, b * b)), s.M,
                  s.K, full_output=True)
    assert known.verdict == "consistent" and rel(known.matrix, s.C) < 0.005
    # A smooth misfit (a 2 % stiffness error) is model error without that caveat.
    K = s.K * (1 + 0.02 * rng.standard_normal(s.K.shape))
    wrong = quiet(identify_damping, sb.FRFData(H * (1 + 0.01 * rng.standard_normal(H.shape)), w),
                  s.M, (K + K.T) / 2, full_output=True)
    assert wrong.verdict == "model-error"
    assert not any("additive noise" in reason for reason in wrong.reasons)
