"""Modification study: predicting the effect of design changes from identified models.

The paper's Introduction motivates identified models "for predicting the effects of
design changes". Each model of the original structure is modified (added masses,
springs, dampers: :mod:`specbasis.modify`) and its predicted FRFs are compared with
those of the truly modified structure over the band:
error = ‖H_pred − H_true‖_F / ‖H_true‖_F over all lines and coordinate pairs.

1. A 4-DOF grounded chain with non-proportional viscous damping (modal ζ 2.5–11 %),
   200 lines over 0.5–8 rad/s (all four resonances), 2 % noise (specbasis.add_noise),
   two driving points {0, 2}. Model sources: damping C identified by the spectral
   basis given the true M and K (each single-measurement estimator of
   specbasis.identify.WEIGHTINGS); the Appendix's simultaneous M, C, K least-squares
   fit of the same data; impedance inversion (Chen, Ju & Tsuei 1996) of the noisy
   square FRF (all four driving points — more data than the others get); the true M
   and K without damping. Median (max) over the noise seeds.
2. The same chain with non-proportional hysteretic damping: complex stiffness K + iD
   identified given M, hysteretic damping D given M and K, and the same baselines.
   The "added damper" is viscous: it makes the hysteretic models both viscous and
   hysteretic (the documented rule of specbasis.modify).
3. A 40-element cantilever (80 DOFs), condensed to the translations at x = 0.25, 0.5,
   0.75, 1 (R = 4) by the spectral method (400 lines over 1–150 rad/s, the first four
   modes) and by Guyan, IRS and SEREP (4 modes); each reduced model is modified at
   retained coordinates (numbered as in the full beam) and compared with the modified
   full beam: the in-band natural frequencies, and the band FRF at the retained
   coordinates with the same light hysteretic damping D = 0.02 K added to the full
   beam and D_R = 0.02 K_R to each reduced model (undamped FRFs are infinite at the
   resonances, so the FRF comparison needs some damping; 0.02 K is a loss factor of
   2 % in every mode, and for a static reduction (1 + 0.02i) K condenses exactly to
   (1 + 0.02i) K_R).
4. Where the theory's conditions do not hold (Eq. 19 needs N1 <= R < N2 and the
   dynamical rank of X equal to R): the paper's 3-mass example over 0.1–3.0 rad/s
   (two resonances, dynamical rank 2 < R = 3, NonUniqueWarning) against 0.1–8.0 rad/s
   (all three), and the cantilever condensed over a band with fewer modes than R.

Writes benchmarks/results/modification.md and modification.png.

Run: ``python benchmarks/bench_modification.py [--seeds 20]``
"""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path

import numpy as np

import specbasis as sb
from specbasis._atomic import write_text
from specbasis.baselines import impedance_inversion, mck_least_squares
from specbasis.examples import beam_translations, chain, clamped_beam, fabunmi_1988
from specbasis.identify import REPEAT_WEIGHTINGS, WEIGHTINGS
from specbasis.modify import Modification, predict_modification
from specbasis.plots import new_figure, save_figure

RESULTS = Path(__file__).parent / "results"

#: The linear estimators of identify.WEIGHTINGS that work with one measurement ("auto" is
#: "column-norm" then, so it is not repeated), and "refined": the default (refine=True).
ESTIMATORS = [w for w in WEIGHTINGS if w not in REPEAT_WEIGHTINGS and w != "auto"] + [
    "refined"]


def how(wt: str) -> dict:
    """The identify keywords of an estimator label."""
    return {"weighting": "auto", "refine": True} if wt == "refined" else {
        "weighting": wt, "refine": False}

CHAIN_W = np.linspace(0.5, 8.0, 200)
DRIVEN = [0, 2]
NOISE = 0.02

CHAIN_MODS = {
    "original": Modification(),
    "mass +0.3 @3": Modification(dM=[(3, 3, 0.3)]),
    "spring 0–3 +4": Modification(dK=[(0, 3, 4.0)]),
    "spring 0–1 ×1.5": Modification(dK=[(0, 1, 4.0)]),
    "damper @1 +0.5": Modification(dC=[(1, 1, 0.5)]),
    "combined": Modification(dM=[(3, 3, 0.3)], dK=[(0, 3, 4.0), (0, 1, 4.0)],
                             dC=[(1, 1, 0.5)]),
}


def rel(a, b) -> float:
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def pct(e: float) -> str:
    if not np.isfinite(e):
        return "refused"
    if e < 1e-6:
        return f"{e:.0e}"
    return f"{100 * e:.3g} %" if e < 100 else f"{e:.3g}×"


def quiet(fn, *args, **kwargs):
    """Call fn and return (result, whether a NonUniqueWarning was issued)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = fn(*args, **kwargs)
    return out, any(issubclass(c.category, sb.NonUniqueWarning) for c in caught)


# --------------------------------------------------------------------------- chains


def chain_viscous() -> sb.System:
    """4-DOF grounded chain, non-proportional viscous damping (as bench_uniqueness)."""
    return chain([1.0, 0.8, 1.2, 0.6], [10.0, 8.0, 12.0, 6.0], viscous=[0.6, 0.2, 0.5, 0.3])


def chain_hysteretic() -> sb.System:
    """The same chain with non-proportional hysteretic damping (loss factors 2.5–6 %)."""
    return chain([1.0, 0.8, 1.2, 0.6], [10.0, 8.0, 12.0, 6.0], hysteretic=[0.6, 0.2, 0.5, 0.3])


def chain_sources(truth: sb.System, model: str, H: np.ndarray):
    """``{label: (System, flagged)}`` of the models identified from one (noisy) square FRF."""
    w = CHAIN_W
    data = sb.ResponseData.from_frf(H[:, :, DRIVEN], w, inputs=DRIVEN)
    out = {}
    for wt in ESTIMATORS:
        if model == "viscous":
            C, flag = quiet(sb.identify_damping, data, truth.M, truth.K, model="viscous",
                            **how(wt))
            out[f"spectral C given M, K ({wt})"] = (sb.System(truth.M, truth.K, C=C), flag)
        else:
            Kc, flag = quiet(sb.identify_complex_stiffness, data, truth.M, **how(wt))
            out[f"spectral K + iD given M ({wt})"] = (
                sb.System(truth.M, Kc.real, D=Kc.imag), flag)
    if model == "hysteretic":
        for wt in ESTIMATORS:
            D, flag = quiet(sb.identify_damping, data, truth.M, truth.K, model="hysteretic",
                            **how(wt))
            out[f"spectral D given M, K ({wt})"] = (sb.System(truth.M, truth.K, D=D), flag)
    (M, Dm, K), flag = quiet(mck_least_squares, data, model=model)
    name = "C" if model == "viscous" else "D"
    out[f"M, {name}, K least squares (Appendix)"] = (_system(M, K, Dm, model), flag)
    (M, Dm, K), flag = quiet(impedance_inversion, H, w, model=model)
    out["impedance inversion (square FRF)"] = (_system(M, K, Dm, model), flag)
    out["no damping (true M, K)"] = (sb.System(truth.M, truth.K), False)
    return out


def _system(M, K, Dm, model):
    return sb.System(M, K, C=Dm) if model == "viscous" else sb.System(M, K, D=Dm)


def damping_error(s: sb.System, truth: sb.System) -> float:
    """‖damping − true damping‖_F / ‖true damping‖_F of the model's own kind (C or D)."""
    name = "C" if truth.C is not None else "D"
    est = getattr(s, name)
    return rel(np.zeros_like(getattr(truth, name)) if est is None else est,
               getattr(truth, name))


def chain_table(truth: sb.System, model: str, seeds, store: dict) -> list[str]:
    w = CHAIN_W
    H0 = truth.frf(w)
    true = {name: mod.apply(truth).frf(w) for name, mod in CHAIN_MODS.items()}
    errors: dict[str, list] = {}
    flags: dict[str, int] = {}
    rows_free = {}
    # Noise-free data: the spectral estimators are exact, the Appendix fit is not unique.
    for label, (s, _) in chain_sources(truth, model, H0).items():
        if label.startswith(("spectral", "M, ")) and ("(none)" in label or "least" in label):
            rows_free[label + ", noise-free"] = [
                damping_error(s, truth), rel(s.frf(w)[:, :, DRIVEN], H0[:, :, DRIVEN])] + [
                rel(predict_modification(s, mod, w), true[name])
                for name, mod in CHAIN_MODS.items()
            ]
    for seed in seeds:
        H = sb.add_noise(H0, NOISE, rng=seed)
        for label, (s, flag) in chain_sources(truth, model, H).items():
            errs = [damping_error(s, truth), rel(s.frf(w)[:, :, DRIVEN], H0[:, :, DRIVEN])]
            for name, mod in CHAIN_MODS.items():
                try:
                    errs.append(rel(predict_modification(s, mod, w), true[name]))
                except sb.SpecbasisError:  # e.g. an identified M that is not definite
                    errs.append(np.nan)
            errors.setdefault(label, []).append(errs)
            flags[label] = flags.get(label, 0) + int(flag)
            if seed == seeds[0]:
                store.setdefault(model, {})[label] = s
    head = ("| model source | damping matrix error | original, measured columns | "
            + " | ".join(CHAIN_MODS) + " | flagged |")
    out = [head, "|---" * (len(CHAIN_MODS) + 4) + "|"]
    for label, errs in errors.items():
        e = np.array(errs)
        med, mx = np.nanmedian(e, axis=0), np.nanmax(e, axis=0)
        store.setdefault("med", {})[(model, label)] = med
        store.setdefault("max", {})[(model, label)] = mx
        cells = [f"{pct(a)} ({pct(b)})" for a, b in zip(med, mx, strict=True)]
        out.append(f"| {label} | " + " | ".join(cells) + f" | {flags[label]}/{len(seeds)} |")
    for label, errs in rows_free.items():
        store.setdefault("free", {})[(model, label)] = np.array(errs)
        out.append(f"| {label} | " + " | ".join(pct(v) for v in errs) + " | - |")
    return out


# --------------------------------------------------------------------------- beam

BEAM_EL = 40
BEAM_RETAINED = [int(beam_translations(BEAM_EL)[k]) for k in (9, 19, 29, 39)]
TIP, MID = BEAM_RETAINED[-1], BEAM_RETAINED[1]
BEAM_MODS = {
    "original": Modification(),
    f"tip mass 0.1 @{TIP}": Modification(dM=[(TIP, TIP, 0.1)]),
    f"grounded spring 300 @{MID}": Modification(dK=[(MID, MID, 300.0)]),
    "both": Modification(dM=[(TIP, TIP, 0.1)], dK=[(MID, MID, 300.0)]),
}
BEAM_METHODS = ("spectral", "guyan", "irs", "serep")
LOSS = 0.02


def beam_tables(band, lines, store=None) -> tuple[list[str], dict]:
    full = clamped_beam(BEAM_EL)
    w = np.linspace(*band, lines)
    reduced, flags = {}, {}
    for method in BEAM_METHODS:
        r, flag = quiet(sb.condense, full.M, full.K, BEAM_RETAINED, w, method=method)
        reduced[method], flags[method] = r, flag
    damped_full = sb.System(full.M, full.K, D=LOSS * full.K)
    freq_rows, frf_rows = [], []
    summary = {}
    for name, mod in BEAM_MODS.items():
        true_mod = mod.apply(full)
        wn_true = true_mod.natural_frequencies()
        in_band = wn_true[wn_true <= band[1]]
        H_true = predict_modification(damped_full, mod, w, coordinates=BEAM_RETAINED)
        f_cells, h_cells = [], []
        for method, r in reduced.items():
            wn = mod.apply(r).natural_frequencies()
            k = min(in_band.size, wn.size)
            err = np.abs(wn[:k] - in_band[:k]) / in_band[:k]
            f_cells.append(f"{err.max():.2e}" + ("" if k == in_band.size else " (missing)"))
            damped = sb.System(r.M, r.K, D=LOSS * r.K, retained=r.retained)
            H = predict_modification(damped, mod, w, coordinates=BEAM_RETAINED)
            e = rel(H, H_true)
            h_cells.append(pct(e))
            summary[(name, method)] = e
            if store is not None and name == f"tip mass 0.1 @{TIP}":
                store[method] = H
        if store is not None and name == f"tip mass 0.1 @{TIP}":
            store["true"] = H_true
            store["original"] = damped_full.frf(w, coordinates=BEAM_RETAINED)
            store["omega"] = w
        wn_txt = ", ".join(f"{v:.4g}" for v in in_band)
        freq_rows.append(f"| {name} | {wn_txt} | " + " | ".join(f_cells) + " |")
        frf_rows.append(f"| {name} | " + " | ".join(h_cells) + " |")
    head = " | ".join(BEAM_METHODS)
    sep = "|---" * (len(BEAM_METHODS) + 2) + "|"
    out = [
        "Natural frequencies: max over the modified full beam's in-band modes of "
        "|ω_reduced − ω_full| / ω_full.",
        "",
        f"| modification | full beam, in band (rad/s) | {head} |",
        sep,
        *freq_rows,
        "",
        f"Band FRF error at the retained coordinates (D = {LOSS} K):",
        "",
        f"| modification | {head} |",
        "|---" * (len(BEAM_METHODS) + 1) + "|",
        *frf_rows,
        "",
        "NonUniqueWarning from condense: "
        + ", ".join(f"{m} {'yes' if f else 'no'}" for m, f in flags.items()) + ".",
    ]
    return out, summary


# --------------------------------------------------------------------------- paper example

PAPER_MODS = {
    "original": Modification(),
    "mass +0.2 @1": Modification(dM=[(1, 1, 0.2)]),
    "spring 0–2 +0.5": Modification(dK=[(0, 2, 0.5)]),
    "mass +2 @2": Modification(dM=[(2, 2, 2.0)]),
    "k3 10 → 1.5 (3rd mode into band)": Modification(dK=[(1, 2, -8.5)]),
}


PAPER_BANDS = (((0.1, 3.0), 100), ((0.1, 8.0), 273))  # the same line spacing, 0.029 rad/s
THIRD = "mass +2 @2"
SOFT = "k3 10 → 1.5 (3rd mode into band)"


def paper_table(seeds, store) -> list[str]:
    truth = fabunmi_1988()
    wide = np.linspace(0.1, 8.0, 1000)
    true_wide = PAPER_MODS[THIRD].apply(truth).frf(wide)
    out = [
        "| identified over (lines) | estimator | noise | " + " | ".join(PAPER_MODS)
        + f" | {THIRD}, over 0.1–8.0 | K error | D error | flagged | refused |",
        "|---" * (len(PAPER_MODS) + 8) + "|",
    ]
    wn_mass = PAPER_MODS[THIRD].apply(truth).natural_frequencies()
    wn_mod = PAPER_MODS[SOFT].apply(truth).natural_frequencies()
    for band, lines in PAPER_BANDS:
        w = np.linspace(*band, lines)
        dense = np.linspace(*band, 400 if band[1] < 5 else 1000)
        true = [mod.apply(truth).frf(dense) for mod in PAPER_MODS.values()]
        H0 = truth.frf(w)
        for weighting in ("none", "column-norm", "refined"):
            for noise in (0.0, 0.02, 0.05):
                if noise == 0.0 and weighting != "none":
                    continue
                errs, far, kerr, derr, flagged, refused = [], [], [], [], 0, 0
                for seed in seeds[:1] if noise == 0.0 else seeds:
                    H = sb.add_noise(H0, noise, rng=seed) if noise else H0
                    data = sb.ResponseData.from_frf(H, w)
                    Kc, flag = quiet(sb.identify_complex_stiffness, data, truth.M,
                                     noise=None if noise else 0.0, **how(weighting))
                    flagged += int(flag)
                    kerr.append(rel(Kc.real, truth.K))
                    derr.append(rel(Kc.imag, truth.D))
                    model = sb.System(truth.M, Kc.real, D=Kc.imag)
                    if seed == seeds[0] and noise == 0.05:
                        store[(band, weighting)] = model
                    row = []
                    for mod, t in zip(PAPER_MODS.values(), true, strict=True):
                        try:
                            row.append(rel(predict_modification(model, mod, dense), t))
                        except sb.SpecbasisError:  # the modified identified K is indefinite
                            row.append(np.nan)
                            refused += 1
                    errs.append(row)
                    if np.isfinite(row[list(PAPER_MODS).index(THIRD)]):
                        far.append(rel(predict_modification(model, PAPER_MODS[THIRD], wide),
                                       true_wide))
                n = len(errs)
                with warnings.catch_warnings():  # a column refused in every run
                    warnings.simplefilter("ignore", RuntimeWarning)
                    med = np.nanmedian(np.array(errs), axis=0)
                store.setdefault("med", {})[(band, weighting, noise)] = (
                    med, refused, float(np.median(kerr)))
                out.append(
                    f"| {band[0]}–{band[1]} rad/s ({lines}) | {weighting} | {noise:.0%} | "
                    + " | ".join(pct(v) for v in med)
                    + f" | {pct(float(np.median(far)))} | {pct(float(np.median(kerr)))} | "
                    f"{pct(float(np.median(derr)))} | {flagged}/{n} |"
                    + f" {refused}/{n} |"
                )
    out += ["", f"Natural frequencies of the example: "
            f"{', '.join(f'{v:.3f}' for v in truth.natural_frequencies())} rad/s; "
            f"{', '.join(f'{v:.3f}' for v in wn_mass)} rad/s with mass 2 added at "
            "coordinate 2 (the third mode moves from 6.41 towards the band), "
            f"{', '.join(f'{v:.3f}' for v in wn_mod)} rad/s with the stiff spring k3 (between "
            "coordinates 1 and 2) softened from 10 to 1.5 (dK entry (1, 2, −8.5); its "
            "hysteretic part 0.5 is kept). Refused = runs whose modified identified K was "
            "indefinite, which specbasis.modify refuses (the entry is the median of the rest; "
            "'refused' when none remained). Complex stiffness "
            "K + iD given M from the noisy square FRF (the paper's six mobilities); the wide "
            "band has the paper's line spacing. FRF errors are evaluated on dense grids (400 "
            "lines over 0.1–3.0, 1000 over 0.1–8.0) over the identification band, and for the "
            "heavy mass also over 0.1–8.0; K and D errors are ‖est − true‖_F / ‖true‖_F; "
            "medians over the seeds (noise-free: one run)."]
    return out


# --------------------------------------------------------------------------- plot


def plot(models: dict, beam: dict, paper: dict, path: Path) -> None:
    fig = new_figure(figsize=(13, 4.4), layout="constrained")
    axes = fig.subplots(1, 3)
    combined = CHAIN_MODS["combined"]
    w = CHAIN_W
    truth = chain_viscous()
    ax = axes[0]
    ax.semilogy(w, np.abs(truth.frf(w)[:, 3, 3]), color="0.6", ls="--", lw=1,
                label="original (true)")
    ax.semilogy(w, np.abs(combined.apply(truth).frf(w)[:, 3, 3]), "k", lw=2.2,
                label="modified (true)")
    picks = [("spectral C given M, K (column-norm)", "tab:blue", "spectral C (column-norm)"),
             ("M, C, K least squares (Appendix)", "tab:orange", "M, C, K least squares"),
             ("no damping (true M, K)", "tab:green", "no damping")]
    for label, color, short in picks:
        H = predict_modification(models["viscous"][label], combined, w)[:, 3, 3]
        ax.semilogy(w, np.abs(H), color=color, lw=1.1, label=short)
    ax.set_title("4-DOF viscous chain, 'combined', H₃₃\n(2 % noise, driving points 0 and 2)",
                 fontsize=9)
    ax.set_ylim(1e-3, 1e2)
    ax = axes[1]
    wb = beam["omega"]
    ax.semilogy(wb, np.abs(beam["original"][:, 3, 3]), color="0.6", ls="--", lw=1,
                label="original full beam")
    ax.semilogy(wb, np.abs(beam["true"][:, 3, 3]), "k", lw=2.2, label="modified full beam")
    for method, color in zip(BEAM_METHODS, ("tab:blue", "tab:red", "tab:purple", "tab:olive"),
                             strict=True):
        ax.semilogy(wb, np.abs(beam[method][:, 3, 3]), color=color, lw=1.1, label=method)
    ax.set_title(f"cantilever condensed to R = 4, tip mass 0.1, tip receptance\n"
                 f"(D = {LOSS} K)", fontsize=9)
    ax = axes[2]
    truth = fabunmi_1988()
    mod = PAPER_MODS[THIRD]
    wide = np.linspace(0.1, 8.0, 400)
    ax.semilogy(wide, np.abs(mod.apply(truth).frf(wide)[:, 2, 2]), "k", lw=2.2,
                label="modified (true)")
    for band, weighting, color in (((0.1, 3.0), "none", "tab:red"),
                                   ((0.1, 3.0), "column-norm", "tab:orange"),
                                   ((0.1, 8.0), "none", "tab:blue")):
        H = predict_modification(paper[(band, weighting)], mod, wide)[:, 2, 2]
        ax.semilogy(wide, np.abs(H), color=color, lw=1.1,
                    label=f"K + iD over {band[0]}–{band[1]} ({weighting})")
    ax.axvspan(0.1, 3.0, color="0.92", zorder=0)
    ax.set_title("paper's 3-mass example, mass +2 at coordinate 2, H₃₃\n"
                 "(5 % noise; shaded: the paper's band)", fontsize=9)
    for ax in axes:
        ax.set_xlabel("ω (rad/s)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    axes[0].set_ylabel("|receptance|")
    save_figure(fig, path)


# --------------------------------------------------------------------------- findings


def findings(models: dict, beam: dict, paper: dict) -> list[str]:
    """The tables' headline numbers, in words (medians over the seeds)."""
    med, free = models["med"], models["free"]
    # 0: damping matrix error, 1: measured columns, 2: original, 3...: the modifications
    col = {name: k + 2 for k, name in enumerate(CHAIN_MODS)}
    comb = col["combined"]
    spec = {wt: med[("viscous", f"spectral C given M, K ({wt})")] for wt in ESTIMATORS}
    best = min(spec, key=lambda wt: np.nanmax(spec[wt][3:]))
    worst_seed = max(float(np.nanmax(models["max"][("viscous", f"spectral C given M, K ({wt})")]
                                     [3:])) for wt in ESTIMATORS)
    mck = med[("viscous", "M, C, K least squares (Appendix)")]
    imp = med[("viscous", "impedance inversion (square FRF)")]
    und = med[("viscous", "no damping (true M, K)")]
    mck0 = free[("viscous", "M, C, K least squares (Appendix), noise-free")]
    h_none = med[("hysteretic", "spectral K + iD given M (none)")]
    h_cn = med[("hysteretic", "spectral K + iD given M (column-norm)")]
    nu, _, k_nu = paper[("med", (0.1, 3.0), "none", 0.02)]
    wide, _, k_wide = paper[("med", (0.1, 8.0), "none", 0.02)]
    nu_cn, _, _ = paper[("med", (0.1, 3.0), "column-norm", 0.02)]
    wide_cn, _, k_wide_cn = paper[("med", (0.1, 8.0), "column-norm", 0.02)]
    m3 = list(PAPER_MODS).index(THIRD)
    both = "both"
    return [
        "## Findings",
        "",
        f"- **Spectral damping predicts the modified chain.** With C identified from 2 % "
        f"noisy data at two driving points (given M, K), every modification is predicted "
        f"within {pct(float(np.nanmax(spec[best][3:])))} (median; estimator '{best}'; "
        "'none' and 'column-norm' are within "
        f"{pct(float(max(np.nanmax(spec[w][3:]) for w in ('none', 'column-norm'))))}); "
        f"the combined modification to {pct(float(spec[best][comb]))}; the worst seed of any "
        f"spectral estimator and modification is {pct(worst_seed)}. The paper's estimator "
        f"('none') has the larger damping-matrix error ({pct(float(spec['none'][0]))} against "
        f"{pct(float(spec['column-norm'][0]))} for 'column-norm') yet predicts as well. "
        "Noise-free, the prediction is exact (≤ 1e-14).",
        f"- **The Appendix's simultaneous M, C, K fit does not predict.** On the same data it "
        f"is off by {pct(float(np.nanmin(mck[3:])))} to {pct(float(np.nanmax(mck[3:])))} "
        f"(combined: {pct(float(mck[comb]))}), and by {pct(float(np.nanmin(mck0[3:])))} or more "
        "even noise-free: with 2 of 4 coordinates driven its regressor has rank 2R + L = 10 "
        "< 3R = 12, so a family of exact fits exists, and the minimum-norm one is not the "
        "structure; once symmetrised (as baselines.mck_least_squares returns it) it does not "
        f"even reproduce the measured columns noise-free ({pct(float(mck0[1]))}). Impedance "
        "inversion, given all four driving points, "
        f"reaches {pct(float(imp[comb]))} (combined) to {pct(float(np.nanmax(imp[3:])))}.",
        f"- **Leaving damping out** (true M, K) is off by {pct(float(und[comb]))} for the "
        f"combined modification and by {pct(float(np.nanmax(und[3:])))} for the worst: the "
        "undamped peaks are unbounded.",
        f"- **Hysteretic chain: the estimator matters for prediction.** K + iD given M "
        f"predicts the unmodified FRF to {pct(float(h_none[2]))} with the paper's estimator "
        f"('none') but {pct(float(h_cn[2]))} with 'column-norm', although column-norm "
        f"gives the smaller matrix error in the noise study — and not here (D error "
        f"{pct(float(h_none[0]))} with 'none', {pct(float(h_cn[0]))} with 'column-norm'): "
        "the matrix error does not rank estimators for prediction. Equal weight to every "
        "line leaves the few resonance lines — which alone fix the modal damping of the "
        "lightly damped modes — with little say, and the band FRF error is dominated by the "
        "peaks. The same holds for the paper's example over 0.1–8.0 rad/s: K error "
        f"{pct(k_wide_cn)} (column-norm) vs {pct(k_wide)} (none), FRF error "
        f"{pct(float(wide_cn[0]))} vs {pct(float(wide[0]))}.",
        f"- **Condensed beam.** Modified at retained coordinates, the spectral reduction "
        f"predicts 'both' to {pct(beam[(both, 'spectral')])} against Guyan "
        f"{pct(beam[(both, 'guyan')])}, IRS {pct(beam[(both, 'irs')])} and SEREP "
        f"{pct(beam[(both, 'serep')])}; unmodified, SEREP and IRS are the most accurate. "
        "No reduction is exact after the modification: the condensation transformation "
        "of the modified structure differs from the original's (a grounded spring at "
        "mid-span changes how the condensed-out coordinates follow the retained ones), so "
        "some error remains even with noise-free reduced models.",
        f"- **Where the conditions fail** (paper's example, 0.1–3.0 rad/s, R = 3 > dynamical "
        f"rank 2, 2 % noise): with the paper's estimator the unmodified FRF is reproduced to "
        f"{pct(float(nu[0]))} in band, but a mass of 2 at coordinate 2 is predicted to "
        f"{pct(float(nu[m3]))} against {pct(float(wide[m3]))} when identified over 0.1–8.0 "
        f"rad/s (K error {pct(k_nu)} against {pct(k_wide)}), and softening k3 is refused in "
        "every run (the identified K lacks the stiff spring it softens). Column-norm "
        f"weighting degrades less ({pct(float(nu_cn[m3]))}), but the model is still flagged "
        "as not unique — and noise-free every row is exact: the non-uniqueness is a "
        "property of noisy data. Condensing the beam over a band with fewer modes than R "
        "(4b) costs nothing measurable without noise.",
    ]


# --------------------------------------------------------------------------- main


def main(argv=None) -> str:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=20, help="noise realisations per study")
    p.add_argument("--out", type=Path, default=RESULTS)
    args = p.parse_args(argv)
    seeds = list(range(args.seeds))
    t0 = time.perf_counter()
    intro = __doc__.split("Writes benchmarks")[0].strip().splitlines()[2:]
    models: dict = {}
    lines = ["# Predicting the effect of modifications", "", *intro, ""]
    lines += [
        "Entries: relative FRF error of the modified model's prediction against the truly "
        "modified structure over the band, ‖H_pred − H_true‖_F / ‖H_true‖_F; median (max) over "
        f"{len(seeds)} noise seeds; an error of 100 or more is written as a multiple "
        "(139× = 13,900 %). 'original' = the unmodified model against the unmodified "
        "structure; 'measured columns' = the same on the driven columns only (what the data "
        "held); damping matrix error = ‖C − C_true‖_F / ‖C_true‖_F (D for the hysteretic "
        "chain). Flagged = runs that issued a NonUniqueWarning.",
        "",
        "## 1. 4-DOF viscous chain, 2 % noise, driving points {0, 2}",
        "",
        f"Natural frequencies {np.round(chain_viscous().natural_frequencies(), 3).tolist()} "
        "rad/s. Modifications (zero-based coordinates): a point mass 0.3 at 3; a new spring 4 "
        "between 0 and 3; the spring between 0 and 1 (k = 8) stiffened by half (+4); a grounded "
        "viscous damper 0.5 at 1; all of them together.",
        "",
    ]
    lines += chain_table(chain_viscous(), "viscous", seeds, models)
    lines += [
        "",
        "## 2. The chain with hysteretic damping, 2 % noise, driving points {0, 2}",
        "",
        "Same modifications; the damper is viscous, so the hysteretic models become both.",
        "",
    ]
    lines += chain_table(chain_hysteretic(), "hysteretic", seeds, models)
    beam_plot: dict = {}
    body, beam_summary = beam_tables((1.0, 150.0), 400, store=beam_plot)
    lines += [
        "",
        "## 3. Cantilever condensed to 4 retained translations, 1–150 rad/s",
        "",
        f"Retained DOFs {BEAM_RETAINED} (translations at x = 0.25, 0.5, 0.75, 1 of the "
        f"full beam's numbering; the tip is {TIP}); 400 lines; noise-free (condensation).",
        "",
        *body,
        "",
        "## 4. Where the theory's conditions do not hold",
        "",
        "### 4a. The paper's 3-mass example: R = 3 above the dynamical rank 2 over "
        "0.1–3.0 rad/s",
        "",
    ]
    paper_models: dict = {}
    lines += paper_table(seeds, paper_models)
    paper_models.update({("med", *k): v for k, v in paper_models.pop("med").items()})
    lines += [
        "",
        "### 4b. The cantilever with R = 4 over bands with too few or too many modes",
        "",
        "Over 1–30 rad/s two modes lie in the band: the third and fourth basis functions of "
        "X_R carry only residual terms of modes above it (R above the dynamical content, "
        "Eq. 19), and condense issues a NonUniqueWarning for the spectral method. Over "
        "1–250 rad/s five modes do (R < N1, over-truncation): no 4-coordinate model has the "
        "fifth ('missing' — the frequency error is over the first four).",
    ]
    for band in ((1.0, 30.0), (1.0, 250.0)):
        body, _ = beam_tables(band, 400)
        lines += ["", f"*{band[0]:g}–{band[1]:g} rad/s, 400 lines*", "", *body]
    lines += ["", "![predicted against true FRFs](modification.png)", "",
              f"Run time {time.perf_counter() - t0:.1f} s."]
    at = lines.index("## 1. 4-DOF viscous chain, 2 % noise, driving points {0, 2}")
    lines[at:at] = findings(models, beam_summary, paper_models) + [""]
    text = "\n".join(lines) + "\n"
    plot(models, beam_plot, paper_models, args.out / "modification.png")
    print(text)
    write_text(args.out / "modification.md", text)
    print(f"written to {args.out / 'modification.md'} and modification.png")
    return text


if __name__ == "__main__":
    main()
