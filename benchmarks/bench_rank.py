"""Dynamical rank study: probability of the right rank, the joint test against the sequential.

Monte Carlo over noise realisations of ``specbasis.spectral_basis(X, load_case=...)`` (the
default: noise level estimated from the data, ``method="joint"``), which reports both tests:
``rank`` (joint: bi-whitened singular values above ``EDGE_MARGIN`` times the
Marchenko-Pastur edge) and ``sequential_rank`` (the paper's: each coordinate's Gram-Schmidt
residual against 3 times its noise). Receptance FRFs of three families of structures with
modal damping ``C = M Phi diag(2 zeta omega) Phi^T M`` (exact modal sums), ``zeta`` drawn
log-uniform in the light (0.02-0.2 %) or moderate (1-5 %) range, 500 lines per reference:

* ``chain``: lumped chains (``examples.chain``, masses and springs drawn as in the issue's
  held-out cases), R = 10, 30, 60 coordinates, every one a sensor;
* ``beam``: a 60-element cantilever (``examples.clamped_beam``, 120 DOFs), data from the
  full model observed at R = 10, 30, 60 of its translations (``beam_translations``);
* ``plate``: a 13 x 7 node grid frame clamped along one edge (``examples.grid_frame``,
  252 DOFs), data from the full model observed at R = 10, 30, 60 in-plane translations;
* ``plate-serep``: the same frame condensed by SEREP to the R sensors
  (``specbasis.condense(M, K, sensors, omega, method="serep")``, R modes), data from the
  condensed model (R = 10, 30, 2 references);

for 1, 2 and 4 references (driven sensors; for the FE models at R = 30, 2 references at the
other sizes, to keep the run short), 3, 5, 8 resonances in the band (and all R of
them for the chains), noise 0.1, 1, 2 and 5 % (``add_noise``: each value times
(1 + e_r) + i e_i, e_r, e_i uniform in +-level, rms level sqrt(2/3)).

The **right rank** is defined without the tests: the number of singular values of the
noise-free X, whitened with the true noise variances (``dynrank.noise_variances`` of the
true rms level, ``dynrank.biwhiten``), above the BBP detection transition (R N)^(1/4), below
which no test can tell a term from the noise. Reported beside it: the terms within 0.67-1.5
of the transition (ambiguous: a good test may count them or not), the noise-free numerical
rank (``spectral_basis(X0, noise=0).rank``) and the resonances in the band.

Writes ``benchmarks/results/rank_study.md``, ``rank_study.png`` and the section "Dynamical
rank: joint vs sequential" of ``noise_study.md`` (between its markers, which
``bench_noise.py`` keeps when it rewrites the rest).

Run: ``python benchmarks/bench_rank.py [--seeds 40] [--jobs 2] [--quick]``
"""

from __future__ import annotations

import os

# Many small decompositions: BLAS threads only add overhead; parallelism is by process.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import multiprocessing as mp  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import scipy.linalg as sla  # noqa: E402

from specbasis import add_noise, condense, spectral_basis  # noqa: E402
from specbasis._atomic import atomic_path, write_text  # noqa: E402
from specbasis.dynrank import (  # noqa: E402
    EDGE_MARGIN,
    NOISE_FLOOR,
    biwhiten,
    noise_variances,
)
from specbasis.examples import beam_translations, chain, clamped_beam, grid_frame  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"

NOISE_LEVELS = (0.001, 0.01, 0.02, 0.05)
DAMPING = {"light": (2e-4, 2e-3), "moderate": (1e-2, 5e-2)}
SIZES = (10, 30, 60)
REFERENCES = (1, 2, 4)
MODES = (3, 5, 8, "all")
LINES = 500
FAMILIES = ("chain", "beam", "plate", "plate-serep")
SEREP_SIZES = (10, 30)
#: Margins over the edge at which the joint count is also evaluated (EDGE_MARGIN among them).
MARGINS = (1.0, 1.02, 1.05, 1.1, 1.2)
#: Counts re-done on the first draws of each case (key, label): one ingredient changed.
VARIANTS = (("joint_m", "default (ε̂, floor)"), ("known_m", "true ε, floor"),
            ("nofloor_m", "ε̂, no floor"), ("true_m", "true ε, no floor"))
#: Draws per case on which the variants are counted (they cost 3 more whitenings a draw).
DIAGNOSED = 10

BEAM_ELEMENTS = 60
PLATE_NODES = (13, 7)

# The true noise has no floor; a floor 1e-12 of each FRF's peak only keeps every variance
# positive for Sinkhorn (exact zeros), far below any level studied.
TRUE_FLOOR = 1e-12


def _modal(M, K):
    lam, Phi = sla.eigh(K, M)  # mass-normalised: Phi^T M Phi = I
    return np.sqrt(np.maximum(lam, 0.0)), Phi


def structure(family, R, seed):
    """``(omega_n, Phi (R, n_modes))``: natural frequencies (rad/s) and mass-normalised modes
    of the model the data come from, at the R sensors."""
    if family == "chain":
        rng = np.random.default_rng([seed, R])
        s = chain(rng.uniform(0.5, 1.5, R), rng.uniform(0.5, 1.5, R) * 1e4)
        wn, Phi = _modal(s.M, s.K)
        return wn, Phi
    if family == "beam":
        s = clamped_beam(BEAM_ELEMENTS)
        tr = beam_translations(BEAM_ELEMENTS)
        sensors = tr[np.round(np.linspace(len(tr) - 1, 0, R, endpoint=False)[::-1]).astype(int)]
        wn, Phi = _modal(s.M, s.K)
        return wn, Phi[sensors]
    nx, ny = PLATE_NODES
    s = grid_frame(nx, ny, support="clamped-edge", sparse=False)
    n = s.M.shape[0]
    translations = np.flatnonzero(np.arange(n) % 3 != 2)
    pick = np.round(np.linspace(0, len(translations) - 1, R)).astype(int)
    sensors = translations[pick]
    if family == "plate":
        wn, Phi = _modal(s.M, s.K)
        return wn, Phi[sensors]
    # SEREP from the lowest R modes: the condensed model's FRFs hold exactly those R modes.
    reduced = condense(s.M, s.K, sensors, method="serep", n_modes=R)
    return _modal(np.asarray(reduced.M), np.asarray(reduced.K))


def frfs(wn, Phi, refs, modes, zeta, seed):
    """``(X0 (R, LINES * refs), load_case, omega, in_band)``: receptances by modal sums."""
    R = Phi.shape[0]
    rng = np.random.default_rng([seed, R, refs, 7])
    z = np.exp(rng.uniform(np.log(zeta[0]), np.log(zeta[1]), wn.size))
    if modes == "all":
        lo, hi = 0.7 * wn[0], 1.1 * wn[R - 1]
    else:
        lo, hi = 0.5 * wn[0], 0.5 * (wn[modes - 1] + wn[modes])
    omega = np.linspace(lo, hi, LINES)
    inputs = ([R - 1] if refs == 1 else list(np.linspace(0, R - 1, refs).astype(int)))
    # g[r, f] = 1 / (omega_r^2 - omega_f^2 + 2 i zeta_r omega_r omega_f)
    g = 1.0 / (wn[:, None] ** 2 - omega[None, :] ** 2 + 2j * (z * wn)[:, None] * omega[None, :])
    X0 = np.hstack([Phi @ (Phi[j][:, None] * g) for j in inputs])
    load_case = np.repeat(np.arange(refs), LINES)
    in_band = int(np.count_nonzero((wn >= lo) & (wn <= hi)))
    return X0, load_case, omega, in_band


def right_terms(X0, load_case, rms):
    """Strength of each term of the noise-free X0 at rms noise: its whitened singular value
    over the BBP transition (R N)^(1/4) (> 1: detectable in principle)."""
    power = X0.real**2 + X0.imag**2
    V = noise_variances(power, rms, load_case, floor=TRUE_FLOOR)
    r, c = biwhiten(V)
    s = sla.svdvals(np.sqrt(r)[:, None] * X0 * np.sqrt(c)[None, :])
    R, N = X0.shape
    return s / (R * N) ** 0.25


def detection_strength(R, N):
    """Signal strength (units of the BBP transition) whose expected top singular value sits
    at the joint test's threshold EDGE_MARGIN (sqrt N + sqrt R): the BBP map
    s = sqrt((t^2 + N)(t^2 + R)) / t solved for t."""
    target = EDGE_MARGIN * (np.sqrt(N) + np.sqrt(R))
    # t^4 + (N + R - target^2) t^2 + N R = 0
    b = N + R - target**2
    t2 = (-b + np.sqrt(b * b - 4 * N * R)) / 2
    return float(np.sqrt(t2) / (R * N) ** 0.25)


def _svals(Y):
    """Singular values of a wide Y from its Gram matrix (R x R: cheaper than an SVD)."""
    return np.sqrt(np.maximum(sla.eigvalsh(Y @ Y.conj().T, check_finite=False)[::-1], 0.0))


def _whitened(X, V):
    """Singular values of ``X`` bi-whitened by ``V`` and the scalings (for the noise part)."""
    r, c = biwhiten(V)
    sr, sc = np.sqrt(r)[:, None], np.sqrt(c)[None, :]
    return _svals(sr * X * sc), sr, sc


def run_case(case):
    """All noise levels and seeds of one (family, R, refs, modes, damping) structure.

    Per draw, beside the default call (both tests): the joint count at other margins (from
    its margins); and, to tell where its misses come from, the same count re-done here
    with the TRUE rms level (``known``: with the test's floor of 1e-5 of each FRF's peak;
    ``true``: no floor, as the noise really is), and the largest singular value of the
    whitened noise itself (X - X0) over the edge: what the margin must clear.
    """
    family, R, refs, modes, damping, seeds, case_id = case
    t0 = time.perf_counter()
    wn, Phi = structure(family, R, seed=case_id % 997)
    X0, load_case, _, in_band = frfs(wn, Phi, refs, modes, DAMPING[damping], case_id)
    numerical = spectral_basis(X0, noise=0, load_case=load_case).rank
    N = X0.shape[1]
    edge = np.sqrt(N) + np.sqrt(R)
    margins = np.array(MARGINS)[:, None]
    out = []
    for level in NOISE_LEVELS:
        rms = level * np.sqrt(2.0 / 3.0)
        strength = right_terms(X0, load_case, rms)
        right = int(np.count_nonzero(strength > 1.0))
        ambiguous = int(np.count_nonzero((strength > 0.67) & (strength < 1.5)))
        n_diag = min(seeds, DIAGNOSED)
        rec = {k: np.zeros((len(MARGINS), n_diag), dtype=int) for k, _ in VARIANTS}
        rec.update(joint=np.zeros(seeds, dtype=int), seq=np.zeros(seeds, dtype=int),
                   noise=np.zeros(seeds), top_known=np.zeros(n_diag), top_true=np.zeros(n_diag))
        for seed in range(seeds):
            rng = np.random.default_rng([case_id, int(level * 1e4), seed])
            X = add_noise(X0, level, rng)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # spike or noise-only notices: not the point
                b = spectral_basis(X, load_case=load_case)
            rec["joint"][seed], rec["seq"][seed], rec["noise"][seed] = (
                b.rank, b.sequential_rank, b.noise)
            if seed >= n_diag:
                continue
            rec["joint_m"][:, seed] = np.sum(b.joint.margins * EDGE_MARGIN > margins, axis=1)
            power = X.real**2 + X.imag**2
            for key, eps, floor in (("known", rms, NOISE_FLOOR), ("true", rms, TRUE_FLOOR),
                                    ("nofloor", b.noise, TRUE_FLOOR)):
                s, sr, sc = _whitened(X, noise_variances(power, eps, load_case, floor=floor))
                rec[key + "_m"][:, seed] = np.sum(s / edge > margins, axis=1)
                if key != "nofloor":
                    rec["top_" + key][seed] = _svals(sr * (X - X0) * sc)[0] / edge
        out.append(dict(family=family, R=R, refs=refs, modes=modes, damping=damping,
                        level=level, in_band=in_band, numerical=numerical, right=right,
                        ambiguous=ambiguous, strength=strength[:min(R, 24)],
                        detect=detection_strength(R, N), joint=rec["joint"], seq=rec["seq"],
                        **{k: rec[k] for k, _ in VARIANTS},
                        top_known=rec["top_known"], top_true=rec["top_true"],
                        noise_ratio=float(np.median(rec["noise"]) / rms)))
    return out, time.perf_counter() - t0


def all_cases(seeds, quick):
    sizes = (30,) if quick else SIZES
    refs_all = (2,) if quick else REFERENCES
    cases = []
    for family in FAMILIES:
        for R in (SEREP_SIZES if family == "plate-serep" and not quick else sizes):
            for refs in (refs_all if family == "chain" or (R == 30 and family != "plate-serep")
                         else (2,)):
                for modes in MODES:
                    if modes == "all" and family != "chain":
                        continue  # the FE models' highest modes are mesh artefacts
                    for damping in DAMPING:
                        cases.append((family, R, refs, modes, damping, seeds, len(cases)))
    return cases


# ---------------------------------------------------------------- report


def probs(r, key):
    k = r[key]
    return (float(k.mean()), float(np.mean(k == r["right"])),
            float(np.mean(np.abs(k - r["right"]) <= 1)))


def summary(rows):
    """Mean over rows of (P exact, P within 1) for joint and sequential."""
    j = np.array([probs(r, "joint")[1:] for r in rows])
    s = np.array([probs(r, "seq")[1:] for r in rows])
    return j.mean(axis=0), s.mean(axis=0)


def pc(x):
    return f"{100 * x:.0f}"


def table_by(results, family, key, values, label):
    out = [f"| {label} | cases | joint P(=) | joint P(±1) | sequential P(=) | "
           "sequential P(±1) | mean right | mean joint | mean sequential |",
           "|---|---|---|---|---|---|---|---|---|"]
    for v in values:
        rows = [r for r in results if r["family"] == family and r[key] == v]
        if not rows:
            continue
        (j0, j1), (s0, s1) = summary(rows)
        right = np.mean([r["right"] for r in rows])
        mj = np.mean([r["joint"].mean() for r in rows])
        ms = np.mean([r["seq"].mean() for r in rows])
        name = f"{100 * v:g} %" if key == "level" else str(v)
        out.append(f"| {name} | {len(rows)} | {pc(j0)} | {pc(j1)} | {pc(s0)} | {pc(s1)} | "
                   f"{right:.1f} | {mj:.1f} | {ms:.1f} |")
    return out + [""]


def headline(results):
    out = ["| family | cases | joint P(=) | joint P(±1) | sequential P(=) | sequential P(±1) "
           "| joint under / over right (mean) | sequential under right (mean) |",
           "|---|---|---|---|---|---|---|---|"]
    for family in FAMILIES:
        rows = [r for r in results if r["family"] == family]
        if not rows:
            continue
        (j0, j1), (s0, s1) = summary(rows)
        dj = np.array([r["joint"].mean() - r["right"] for r in rows])
        ds = np.array([r["seq"].mean() - r["right"] for r in rows])
        out.append(f"| {family} | {len(rows)} | {pc(j0)} | {pc(j1)} | {pc(s0)} | {pc(s1)} | "
                   f"{-np.mean(np.minimum(dj, 0)):.2f} / {np.mean(np.maximum(dj, 0)):.2f} | "
                   f"{-np.mean(np.minimum(ds, 0)):.2f} |")
    return out + [""]


def detail(results, family):
    out = [f"### {family}", "",
           "| R | refs | modes | damping | noise | in band | numerical | right | ambiguous "
           "| joint mean | joint P(=) | joint P(±1) | seq. mean | seq. P(=) | seq. P(±1) "
           "| ε̂/ε |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        if r["family"] != family:
            continue
        jm, j0, j1 = probs(r, "joint")
        sm, s0, s1 = probs(r, "seq")
        out.append(f"| {r['R']} | {r['refs']} | {r['modes']} | {r['damping']} | "
                   f"{100 * r['level']:g} % | {r['in_band']} | {r['numerical']} | "
                   f"{r['right']} | {r['ambiguous']} | {jm:.2f} | {pc(j0)} | {pc(j1)} | "
                   f"{sm:.2f} | {pc(s0)} | {pc(s1)} | {r['noise_ratio']:.2f} |")
    return out + [""]




def _p(rows, key, i, what):
    if what == "=":
        return np.mean([np.mean(r[key][i] == r["right"]) for r in rows])
    if what == ">":
        return np.mean([np.mean(r[key][i] > r["right"]) for r in rows])
    return np.mean([np.mean(np.abs(r[key][i] - r["right"]) <= 1) for r in rows])


def attribution(results):
    """Where the joint test's misses come from: the noise estimate, the floor, the margin."""
    i0 = MARGINS.index(EDGE_MARGIN)
    out = ["## Where the joint test's misses come from", "",
           "The same draws counted again here with the joint test's construction "
           "(`dynrank.noise_variances` + `biwhiten`, singular values over the edge), "
           f"changing one ingredient at a time, on the first {DIAGNOSED} draws of every case: "
           "**default** = the call itself (level estimated, floor 1e-5 of each FRF's peak, "
           "`NOISE_FLOOR`); **true ε, floor** = the true rms level given, the same floor; "
           "**ε̂, no floor** = the estimated level, no floor; **true ε, no floor** = the true "
           "rms level and no floor, as the noise of `add_noise` is (the right rank's own "
           "whitening, but of the noisy X). "
           f"P(=) in per cent at the margin {EDGE_MARGIN} and at 1.0 (the edge itself); "
           "over = P(rank > right), the price of a lower margin. **noise top** = the largest "
           "singular value of the whitened noise X − X0 over the edge (max over every draw of "
           "the family): what a margin must clear.", "",
           "| family | " + " | ".join(n for _, n in VARIANTS) + " | "
           + " | ".join(f"{n} @1.0 (over)" for _, n in VARIANTS)
           + " | noise top, floor | noise top, true |",
           "|---|" + "---|" * (2 * len(VARIANTS) + 2)]
    for family in FAMILIES:
        rows = [r for r in results if r["family"] == family]
        if not rows:
            continue
        cells = [pc(_p(rows, k, i0, "=")) for k, _ in VARIANTS]
        cells += [f"{pc(_p(rows, k, 0, '='))} ({pc(_p(rows, k, 0, '>'))})" for k, _ in VARIANTS]
        cells += [f"{max(float(r['top_known'].max()) for r in rows):.3f}",
                  f"{max(float(r['top_true'].max()) for r in rows):.3f}"]
        out.append(f"| {family} | " + " | ".join(cells) + " |")
    out += ["", "### The margin: P(=) / P(over) in per cent, all families, by noise level", "",
            "| count | noise | " + " | ".join(f"margin {m:g}" for m in MARGINS) + " |",
            "|---|---|" + "---|" * len(MARGINS)]
    for key, name in VARIANTS:
        for level in NOISE_LEVELS:
            rows = [r for r in results if r["level"] == level]
            if rows:
                out.append(f"| {name} | {100 * level:g} % | " + " | ".join(
                    f"{pc(_p(rows, key, i, '='))} / {pc(_p(rows, key, i, '>'))}"
                    for i in range(len(MARGINS))) + " |")
    return out + [""]


def misses(results):
    """Where the joint test is off by more than one: the strengths near its threshold."""
    bad = [r for r in results if probs(r, "joint")[2] < 0.9]
    out = ["## Where the joint test is off by more than one term", ""]
    if not bad:
        return out + ["Nowhere: in every case at least 90 % of the draws are within one term "
                      "of the right rank.", ""]
    out += [f"{len(bad)} of {len(results)} cases have P(±1) < 90 %. Strengths of the terms "
            "(units of the BBP transition, descending; > 1 counts as right) and the strength "
            "at which the joint threshold sits (detect):", "",
            "| family | R | refs | modes | damping | noise | right | joint mean | ε̂/ε | detect "
            "| strengths |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in bad[:40]:
        s = " ".join(f"{x:.2f}" for x in r["strength"][:max(r["right"] + 3, 6)])
        out.append(f"| {r['family']} | {r['R']} | {r['refs']} | {r['modes']} | {r['damping']} "
                   f"| {100 * r['level']:g} % | {r['right']} | {r['joint'].mean():.2f} | "
                   f"{r['noise_ratio']:.2f} | {r['detect']:.2f} | {s} |")
    return out + [""]


def markdown(results, seeds, seconds, jobs):
    out = [
        "# Dynamical rank: the joint test against the sequential test",
        "",
        f"Written by `benchmarks/bench_rank.py` ({seeds} noise realisations per case, "
        f"{len(results)} cases (structure × noise level), {jobs} processes, "
        f"{seconds:.0f} s wall time).",
        "",
        "Both tests from the same call, the default `spectral_basis(X, load_case=...)` (noise "
        "level estimated from the data): **joint** = `rank` (singular values of X bi-whitened "
        f"by its noise above {EDGE_MARGIN} × the Marchenko–Pastur edge √N + √R), "
        "**sequential** = `sequential_rank` (the paper's: each coordinate's Gram–Schmidt "
        "residual against 3 × its noise). Receptances of modally damped structures (exact "
        f"modal sums), {LINES} lines per reference, noise by `add_noise` (uniform ±level in "
        "each part, rms level·√(2/3)).",
        "",
        "**Right rank** (defined without either test): the number of singular values of the "
        "noise-free X, whitened by the true noise variances, above the BBP detection "
        "transition (R N)^¼ — a term below it cannot be told from the noise by any test on "
        "these data. **Ambiguous**: terms within 0.67–1.5 of the transition (a sound test may "
        "count them or not; the right rank is a sharp line through a soft boundary). "
        "**Numerical**: the noise-free numerical rank (`spectral_basis(X0, noise=0).rank`); "
        "**in band**: resonances in the band. P(=) = P(rank = right), P(±1) = "
        "P(|rank − right| ≤ 1), in per cent over the draws; ε̂/ε = median estimated over true "
        "rms noise level.",
        "",
        "## Headline: probability of the right rank, per family (mean over its cases)",
        "",
    ]
    out += headline(results)
    detect = [r["detect"] for r in results]
    ratio = max(results, key=lambda r: r["noise_ratio"])
    out += [
        "The joint test's threshold sits above the transition: a term whose strength is "
        f"between 1 and the `detect` strength ({min(detect):.2f}–{max(detect):.2f} here, the "
        f"strength whose expected top singular value reaches {EDGE_MARGIN} × the edge) is "
        "right but usually missed. The other causes of its misses, measured below: the "
        "noise floor of its model (most), the estimated level (ε̂/ε up to "
        f"{ratio['noise_ratio']:.1f}, {ratio['family']} R = {ratio['R']}, "
        f"{ratio['refs']} reference(s), {ratio['modes']} modes, {ratio['damping']} damping, "
        f"{100 * ratio['level']:g} % noise: peaks narrower than the line spacing are not "
        "smooth along frequency, and the difference estimate takes them for noise), and the "
        "margin.",
        "",
    ]
    for family in FAMILIES:
        if not any(r["family"] == family for r in results):
            continue
        out += [f"## {family}: by factor (mean over the other factors)", ""]
        for key, values, label in (("level", NOISE_LEVELS, "noise"),
                                   ("damping", tuple(DAMPING), "damping"),
                                   ("R", SIZES, "R"), ("refs", REFERENCES, "references"),
                                   ("modes", MODES, "modes in band")):
            out += table_by(results, family, key, values, label)
    out += attribution(results)
    out += misses(results)
    out += ["## Every case", ""]
    for family in FAMILIES:
        if any(r["family"] == family for r in results):
            out += detail(results, family)
    return "\n".join(out)


# The rank study's section of noise_study.md lies between these lines (bench_noise.py, which
# writes the rest of that file, keeps it).
SECTION_BEGIN = "<!-- bench_rank.py: begin -->"
SECTION_END = "<!-- bench_rank.py: end -->"


def noise_study_section(results, seeds):
    """The guide's summary: the key table and what it means for a user."""
    i0 = MARGINS.index(EDGE_MARGIN)
    (j0, j1), (s0, s1) = summary(results)
    light = [r for r in results if r["damping"] == "light" and r["R"] >= 30]
    (lj0, lj1), (ls0, ls1) = summary(light)
    under_seq = np.mean([r["right"] - r["seq"].mean() for r in light])
    under_joint = np.mean([r["right"] - r["joint"].mean() for r in results])
    over_joint = np.mean([np.mean(r["joint"] > r["right"]) for r in results])
    true_p = _p(results, "true_m", i0, "=")
    default_p = _p(results, "joint_m", i0, "=")
    true_p1 = _p(results, "true_m", i0, "±")
    gains = (_p(results, "nofloor_m", i0, "=") - default_p,
             _p(results, "known_m", i0, "=") - default_p)
    first, second = ("the noise floor", "the estimated level")[::1 if gains[0] >= gains[1]
                                                               else -1]
    floor_text = f"{NOISE_FLOOR:.0e}".replace("e-0", "e-")
    out = [SECTION_BEGIN, "## Dynamical rank: joint vs sequential", "",
           f"From `benchmarks/bench_rank.py` ({seeds} noise realisations per case; every case "
           "and the method in `rank_study.md`). How many independent functions of frequency "
           "do the data hold above their noise? `spectral_basis` judges all coordinates "
           "together by default (**joint**: singular values of X whitened by its noise, "
           f"counted above {EDGE_MARGIN} × the random-matrix noise edge √N + √R) and reports "
           "the paper's test beside it (**sequential**: each coordinate's Gram–Schmidt "
           "residual against 3 × its noise, `method=\"sequential\"`). The right rank is "
           "fixed without either test: the terms of the noise-free X that stand above the "
           "detection limit of random-matrix theory at that noise, (R N)^¼ after whitening. "
           "Modally damped chains, a cantilever and a grid frame (the FE models observed at "
           f"R of their DOFs, and SEREP-condensed), R = 10–60 sensors, 1–4 references, "
           f"{LINES} lines per reference, 3–8 resonances in the band (all R for the chains), "
           "damping 0.02–0.2 % and 1–5 %, noise 0.1–5 % (`add_noise`).", "",
           "P(=) = probability of the right rank, P(±1) = within one term, in per cent "
           "(mean over the family's cases):", ""]
    out += headline(results)
    out += ["| noise | joint P(=) | joint P(±1) | sequential P(=) | sequential P(±1) "
            "| mean right | mean joint | mean sequential |", "|---|---|---|---|---|---|---|---|"]
    for level in NOISE_LEVELS:
        rows = [r for r in results if r["level"] == level]
        (a0, a1), (b0, b1) = summary(rows)
        out.append(f"| {100 * level:g} % | {pc(a0)} | {pc(a1)} | {pc(b0)} | {pc(b1)} | "
                   f"{np.mean([r['right'] for r in rows]):.1f} | "
                   f"{np.mean([r['joint'].mean() for r in rows]):.1f} | "
                   f"{np.mean([r['seq'].mean() for r in rows]):.1f} |")
    out += [
        "",
        "What it means for a user:",
        "",
        f"- **The sequential test under-counts where real tests live.** With 30 or 60 "
        f"sensors and light damping it finds {under_seq:.1f} terms fewer than the data hold "
        f"on average (P(=) {pc(ls0)} %, joint {pc(lj0)} %): a direction shared by many "
        "sensors stands far above the noise when they are judged together, while each "
        "sensor's own new part is near it. Read `rank` (joint), not `sequential_rank`, "
        "for how many coordinates the data determine.",
        f"- **The joint test is within one term of the right rank in {pc(j1)} % of the "
        f"draws, and errs low** (on average {under_joint:.2f} terms under; over the right "
        f"rank in {pc(over_joint)} % of the draws). The boundary is soft: a term just above "
        "the detection limit is as likely missed as counted. `joint.margins` lists the "
        "singular values over the threshold; those between about 1 and 1.5 are marginal "
        "and worth a look before the count is trusted to one term.",
        f"- **{first.capitalize()} costs it more than {second}** (+{pc(max(gains))} and "
        f"+{pc(min(gains))} points of P(=) when the one or the other is put right alone). "
        f"The noise model puts a floor of {floor_text} of each FRF's peak under the "
        "multiplicative noise (an analyser's dynamic range); on these simulated data, whose "
        "noise has no floor, it hides weak terms of lightly damped FRFs whose values are "
        "mostly far below their peaks. Given the true variances (no floor) the same count "
        f"gets P(=) {pc(true_p)} % (P(±1) {pc(true_p1)} %) against {pc(default_p)} % for the "
        "default on the same draws. With measured noise (coherence, repeats) pass "
        "`variance=`: the count then uses it and only the floor is added.",
        f"- **The estimated level can be far too high when the peaks are not resolved.** "
        f"With every mode of a lightly damped chain in {LINES} lines the level is estimated "
        f"up to {max(r['noise_ratio'] for r in results):.0f} × too high (the difference "
        "estimate takes the narrow peaks for noise) and the joint count falls up to "
        f"{max(r['right'] - r['joint'].mean() for r in results):.0f} terms short. Give "
        "`noise=` (or `variance=`) when it is known, or more lines across each half-power "
        "bandwidth.",
        "",
        SECTION_END,
    ]
    return out


def update_noise_study(results, seeds, path):
    """Put the section into noise_study.md, in place of an earlier one or at the end."""
    text = path.read_text() if path.exists() else ""
    section = "\n".join(noise_study_section(results, seeds))
    if SECTION_BEGIN in text and SECTION_END in text:
        head, rest = text.split(SECTION_BEGIN, 1)
        text = head + section + rest.split(SECTION_END, 1)[1]
    else:
        text = text.rstrip("\n") + "\n\n" + section + "\n"
    write_text(path, text)


def plot(results, path):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 7), layout="constrained")
    FigureCanvasAgg(fig)
    factors = (("level", NOISE_LEVELS, "noise level"), ("damping", tuple(DAMPING), "damping"),
               ("R", SIZES, "R (sensors)"), ("refs", REFERENCES, "references"),
               ("modes", MODES, "modes in band"))
    axes = fig.subplots(2, len(factors), squeeze=False)
    colors = dict(zip(FAMILIES, ("tab:blue", "tab:orange", "tab:green", "tab:purple"),
                      strict=True))
    for col, (key, values, label) in enumerate(factors):
        for row, which in enumerate((1, 2)):
            ax = axes[row, col]
            x = np.arange(len(values))
            for family in FAMILIES:
                pts = []
                for v in values:
                    rows = [r for r in results if r["family"] == family and r[key] == v]
                    pts.append((np.mean([probs(r, "joint")[which] for r in rows]),
                                np.mean([probs(r, "seq")[which] for r in rows]))
                               if rows else (np.nan, np.nan))
                pj, ps = (100 * np.array(p) for p in zip(*pts, strict=True))
                ax.plot(x, pj, "o-", color=colors[family], label=f"{family} joint")
                ax.plot(x, ps, "s:", color=colors[family], label=f"{family} sequential")
            ax.set_xticks(x, [f"{100 * v:g} %" if key == "level" else str(v) for v in values])
            ax.set_ylim(-3, 103)
            ax.set_xlabel(label)
            ax.set_ylabel("P(rank = right) %" if which == 1 else "P(|rank - right| <= 1) %")
            ax.grid(True, alpha=0.3)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=len(FAMILIES) * 2, fontsize=7)
    fig.suptitle("Right-rank probability, mean over the other factors: joint (solid) and "
                 "sequential (dotted)", fontsize=10)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=40)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--quick", action="store_true",
                   help="only R = 30, 2 references, 10 seeds (a smoke test)")
    p.add_argument("--out", type=Path, default=RESULTS)
    p.add_argument("--raw", type=Path, help="also save every draw's counts to this JSON file")
    p.add_argument("--report", type=Path, metavar="RAW",
                   help="only rewrite the results from a --raw file of an earlier run")
    args = p.parse_args(argv)
    if args.report:
        raw = json.loads(args.report.read_text())
        results = [{k: np.array(v) if isinstance(v, list) else v for k, v in r.items()}
                   for r in raw["results"]]
        return write(results, raw["seeds"], raw["seconds"], raw["jobs"], args.out)
    seeds = 10 if args.quick else args.seeds
    cases = all_cases(seeds, args.quick)
    # Largest first, for the load balance of the pool.
    order = sorted(cases, key=lambda c: -c[1] * c[2])
    t0 = time.perf_counter()
    results = []
    with mp.get_context("spawn").Pool(args.jobs) as pool:
        for k, (rows, sec) in enumerate(pool.imap_unordered(run_case, order), 1):
            results += rows
            r = rows[2]
            print(f"[{k:3d}/{len(cases)}] {time.perf_counter() - t0:6.1f} s ({sec:4.1f} s) "
                  f"{r['family']:11s} R={r['R']:2d} refs={r['refs']} modes={r['modes']!s:3s} "
                  f"{r['damping']:8s} 2 %: right {r['right']}, joint {r['joint'].mean():.1f}, "
                  f"sequential {r['seq'].mean():.1f}", flush=True)
    seconds = time.perf_counter() - t0
    key = {c[:5]: c[6] for c in cases}
    results.sort(key=lambda r: (key[r["family"], r["R"], r["refs"], r["modes"], r["damping"]],
                                r["level"]))
    if args.raw:
        rows = [{k: v.tolist() if isinstance(v, np.ndarray) else v for k, v in r.items()}
                for r in results]
        write_text(args.raw, json.dumps(dict(seeds=seeds, seconds=seconds, jobs=args.jobs,
                                             results=rows)))
    write(results, seeds, seconds, args.jobs, args.out)


def write(results, seeds, seconds, jobs, out):
    write_text(out / "rank_study.md", markdown(results, seeds, seconds, jobs) + "\n")
    plot(results, out / "rank_study.png")
    update_noise_study(results, seeds, out / "noise_study.md")
    print(f"{seconds:.0f} s; wrote {out / 'rank_study.md'}, rank_study.png and the rank "
          "section of noise_study.md")


if __name__ == "__main__":
    main()
