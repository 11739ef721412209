"""Uniqueness of identified matrices: spectral basis against fitting M, C, K from data alone.

Measures, in one run, how much an identified matrix changes with the excitation
(driving points) and the noise realisation (:func:`specbasis.uniqueness_study`):

1. Rank of the Appendix's simultaneous fit (Eqs. A1–A3) on noise-free data with
   L = 1 … R driven coordinates: numerical rank of the stacked regressor against
   3R and the bound 2R + L, and the error of the fitted M, C, K.
2. A 4-DOF non-proportionally damped viscous chain, 200 lines over 0.5–8 rad/s
   (all four resonances), 2 % noise, driving points {0}, {1}, {0, 2}, {1, 3} and
   all four: damping (and mass) by the spectral basis with M and K (K and C)
   known — the paper's estimator (weighting "none") and column-norm weighting —
   against the simultaneous M, C, K fit and impedance inversion (Chen, Ju &
   Tsuei 1996), on the same data.
3. The paper's 3-mass hysteretic example, complex stiffness K + iD given M, with
   R = 3 over 0.1–3.0 rad/s (two resonances: R above the dynamical rank) and over
   0.1–8.0 rad/s (all three resonances: N1 <= R < N2), 2 % and 5 % noise.

Measures (relative Frobenius norms over the runs): spread = max ‖est − mean‖ /
‖mean‖; rms = ‖per-entry std‖ / ‖mean‖; exc. spread = max over excitation sets
of ‖mean of the set − mean‖ / ‖mean‖; errors ‖est − truth‖ / ‖truth‖ (max and
median); flagged = runs that issued a NonUniqueWarning — for the spectral rows that of
specbasis.identify (its rank check judges the unweighted X, so it is the same for both
weightings), for the least-squares rows that of mck_least_squares (fewer than R driven
coordinates, or a rank-deficient regressor).

Writes the tables to benchmarks/results/uniqueness.md.

Run: ``python benchmarks/bench_uniqueness.py [--seeds 20]``
"""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path

import numpy as np

import specbasis as sb
from specbasis._atomic import write_text
from specbasis.baselines import mck_least_squares
from specbasis.examples import chain, fabunmi_1988
from specbasis.uniqueness import uniqueness_study

RESULTS = Path(__file__).parent / "results" / "uniqueness.md"

HEADER = (
    "| case | method | runs | spread | rms | exc. spread | max error | median error "
    "| flagged |\n|---|---|---|---|---|---|---|---|---|"
)


def chain4() -> sb.System:
    """4-DOF grounded chain, non-proportional viscous damping (modal ζ 2.5–11 %)."""
    return chain([1.0, 0.8, 1.2, 0.6], [10.0, 8.0, 12.0, 6.0], viscous=[0.6, 0.2, 0.5, 0.3])


def row(case: str, label: str, r) -> str:
    return (
        f"| {case} | {label} | {r.n_runs} | {r.spread:.3g} | {r.rms_spread:.3g} | "
        f"{r.excitation_spread:.3g} | {r.max_error:.3g} | {r.median_error:.3g} | "
        f"{int(r.non_unique.sum())}/{r.n_runs} |"
    )


def per_set(r) -> list[str]:
    lines = []
    for ex in r.excitation_sets:
        m = np.array([e == ex for e in r.excitations])
        lines.append(
            f"| {list(ex)} | {r.errors[m].max():.3g} | {np.median(r.errors[m]):.3g} | "
            f"{int(r.non_unique[m].sum())}/{int(m.sum())} |"
        )
    return lines


def rank_table() -> list[str]:
    out = [
        "## 1. Rank of the simultaneous M, C, K fit, noise-free data",
        "",
        "Stacked regressor [Re Ỹ, Im Ỹ] with unit-norm columns; L = number of driven "
        "coordinates; rank at working precision (max(2N, 3R)·eps relative). "
        "Errors: ‖est − truth‖ / ‖truth‖ of the symmetrised fit.",
        "",
        "| system | model | R | L | rank | 2R + L | 3R | σ_rank / σ_1 | σ_(rank+1) / σ_1 "
        "| residual | M error | damping error | K error |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    cases = [("chain4", chain4(), "viscous", np.linspace(0.5, 8.0, 200))]
    for model in ("viscous", "hysteretic"):
        s = sb.examples.random_system(6, rng=3, damping=model)
        cases.append(("random 6-DOF", s, model, np.linspace(0.3, 6.0, 300)))
    for name, s, model, w in cases:
        H = s.frf(w)
        true_d = s.C if model == "viscous" else s.D
        for L in range(1, s.n + 1):
            inputs = np.arange(L)
            data = sb.ResponseData.from_frf(H[:, :, inputs], w, inputs=inputs)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", sb.NonUniqueWarning)
                fit = mck_least_squares(data, model=model, full_output=True)
            M, Dm, K = fit.M, fit.damping, fit.K
            sv = fit.singular_values / fit.singular_values[0]
            r = fit.rank
            nxt = f"{sv[r]:.1e}" if r < sv.size else "-"

            def e(a, b):
                return np.linalg.norm(a - b) / np.linalg.norm(b)

            out.append(
                f"| {name} | {model} | {s.n} | {L} | {r} | {2 * s.n + L} | {3 * s.n} | "
                f"{sv[r - 1]:.1e} | {nxt} | {fit.residual:.1e} | {e(M, s.M):.2g} | "
                f"{e(Dm, true_d):.2g} | {e(K, s.K):.2g} |"
            )
    return out


def chain_tables(seeds) -> list[str]:
    s = chain4()
    w = np.linspace(0.5, 8.0, 200)
    partial = [(0,), (1,), (0, 2), (1, 3)]
    full = (0, 1, 2, 3)
    out = [
        "## 2. 4-DOF viscous chain, 200 lines 0.5–8 rad/s, 2 % noise",
        "",
        f"Natural frequencies {np.round(s.natural_frequencies(), 3).tolist()} rad/s. "
        f"{len(seeds)} noise seeds; per seed one noisy square FRF, each excitation set uses "
        "its columns. 'partial' = driving points {0}, {1}, {0, 2}, {1, 3}; 'all' = "
        "{0, 1, 2, 3} (square FRF).",
        "",
        HEADER,
    ]
    studies = {}
    for quantity in ("damping", "mass"):
        for label, method, weighting, sets in (
            ("spectral, none (paper)", "spectral", "none", partial),
            ("spectral, column-norm", "spectral", "column-norm", partial),
            ("M, C, K least squares", "mck", "none", partial),
            ("spectral, none (paper)", "spectral", "none", [full]),
            ("spectral, column-norm", "spectral", "column-norm", [full]),
            ("M, C, K least squares", "mck", "none", [full]),
            ("impedance inversion", "impedance", "none", [full]),
        ):
            r = uniqueness_study(
                s,
                w,
                quantity,
                method,
                excitations=sets,
                noise=0.02,
                seeds=seeds,
                weighting=weighting,
            )
            which = "partial" if len(sets) > 1 else "all"
            studies[(quantity, label, which)] = r
            out.append(row(f"{quantity}, {which}", label, r))
    out += ["", "Damping, per excitation set (partial sets):", ""]
    for label in ("spectral, none (paper)", "spectral, column-norm", "M, C, K least squares"):
        out += [
            f"*{label}*",
            "",
            "| driving points | max error | median error | flagged |",
            "|---|---|---|---|",
            *per_set(studies[("damping", label, "partial")]),
            "",
        ]
    return out


def fabunmi_tables(seeds) -> list[str]:
    s = fabunmi_1988()
    sets = [(0,), (1,), (2,), (0, 1, 2)]
    out = [
        "## 3. Paper's 3-mass hysteretic example, complex stiffness K + iD given M, R = 3",
        "",
        "100 lines; driving points {0}, {1}, {2} and {0, 1, 2} (the square FRF, which "
        "holds the paper's six distinct mobilities). Over 0.1–3.0 rad/s two resonances "
        "are in band (0.616, 1.603; the third is 6.407): R = 3 is above N1 = 2. Over "
        "0.1–8.0 all three are (N1 = 3 <= R).",
        "",
        HEADER,
    ]
    studies = {}
    for band in ((0.1, 3.0), (0.1, 8.0)):
        w = np.linspace(*band, 100)
        for noise in (0.02, 0.05):
            case = f"{band[0]}–{band[1]} rad/s, {noise:.0%}"
            for label, method, weighting, exc in (
                ("spectral, none (paper)", "spectral", "none", sets),
                ("spectral, column-norm", "spectral", "column-norm", sets),
                ("M, D, K least squares", "mck", "none", sets),
                ("impedance inversion", "impedance", "none", [(0, 1, 2)]),
            ):
                r = uniqueness_study(
                    s,
                    w,
                    "complex_stiffness",
                    method,
                    excitations=exc,
                    noise=noise,
                    seeds=seeds,
                    weighting=weighting,
                )
                studies[(band, noise, label)] = r
                out.append(row(case, label, r))
    out += ["", "Spectral, column-norm, 2 % noise, per excitation set:", ""]
    for band in ((0.1, 3.0), (0.1, 8.0)):
        out += [
            f"*{band[0]}–{band[1]} rad/s*",
            "",
            "| driving points | max error | median error | flagged |",
            "|---|---|---|---|",
            *per_set(studies[(band, 0.02, "spectral, column-norm")]),
            "",
        ]
    return out


def main(argv=None) -> str:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=20, help="noise realisations per study")
    p.add_argument("--out", type=Path, default=RESULTS)
    args = p.parse_args(argv)
    seeds = range(args.seeds)
    t0 = time.perf_counter()
    intro = __doc__.split("Writes the tables")[0].strip().splitlines()[2:]
    lines = ["# Uniqueness of identified matrices", "", *intro, ""]
    lines += rank_table() + [""]
    lines += chain_tables(seeds) + [""]
    lines += fabunmi_tables(seeds)
    lines += ["", f"Run time {time.perf_counter() - t0:.1f} s."]
    text = "\n".join(lines) + "\n"
    print(text)
    write_text(args.out, text)
    print(f"written to {args.out}")
    return text


if __name__ == "__main__":
    main()
