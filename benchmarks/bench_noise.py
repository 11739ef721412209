"""Noise study: bias and scatter of the identification estimators under measurement noise.

Monte Carlo over seeds of the relative Frobenius error of the damping (D or C, Eqs. 20-21),
the complex stiffness (Eq. 22) and the mass (Eqs. 23-24) identified by every estimator of
``specbasis.identify`` (``weighting=``), for

* the paper's 3-mass hysteretic chain (``examples.fabunmi_1988()``), band 0.1-8.0 rad/s
  (all three resonances) and the paper's band 0.1-3.0 rad/s (two of three);
* a 6-DOF grounded chain with non-proportional viscous damping (modal damping 1.2-8 %),
  band 0.5-13.5 rad/s (all six resonances) and 0.5-7.0 rad/s (three of six);

at noise levels 1, 2 and 5 % (``add_noise``: each value times (1 + e_r) + i e_i, e_r, e_i
uniform in [-level, level]) and 30, 100, 1,000 and 10,000 frequency lines (30 to see the
estimators when the lines are coarser than the half-power bandwidths), square receptance FRFs
(every coordinate driven in turn).

For the viscous chain, Eq. (22) models no viscous damping; its "K + iD" column identifies the
complex stiffness of data whose known viscous force i omega C X (with the measured X) is moved
to the force side, so that the truth is K + 0i.

Estimators that need repeats get two independent noisy measurements of the same FRFs; the
single-measurement ones use the first of them, so "mean of 2" rows show what averaging alone
buys. The rank check gets the true rms noise (level * sqrt(2/3)); a NonUniqueWarning is
recorded (percentage of draws), never fatal.

Writes ``benchmarks/results/noise_study.md`` and ``noise_study.png``.

Run: ``python benchmarks/bench_noise.py [--seeds 50] [--jobs 2] [--quick]``
"""

from __future__ import annotations

import os

# Many small identifications: BLAS threads only add overhead; parallelism is by process.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import multiprocessing as mp  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from specbasis import (  # noqa: E402
    NonUniqueWarning,
    ResponseData,
    SpecbasisError,
    add_noise,
    identify_complex_stiffness,
    identify_damping,
    identify_mass,
)
from specbasis._atomic import atomic_path, write_text  # noqa: E402
from specbasis.examples import chain, fabunmi_1988  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"

NOISE_LEVELS = (0.01, 0.02, 0.05)
LINES = (30, 100, 1_000, 10_000)

#: (label, number of repeats used, weighting, refine)
ESTIMATORS = (
    ("none", 1, "none", False),
    ("column-norm", 1, "column-norm", False),
    ("lag-iv", 1, "lag-iv", False),
    ("refined", 1, "auto", True),
    ("none, mean of 2", 2, "none", False),
    ("column-norm, mean of 2", 2, "column-norm", False),
    ("iv (2 repeats)", 2, "iv", False),
    ("refined (2 repeats)", 2, "auto", True),
)

# The refined estimator is run up to this many lines (at 10,000 lines its 50 seeds x 2 bands
# x 3 noise levels would take hours on 2 cores; refine.md measures it at scale).
REFINED_MAX_LINES = 1000

CHAIN_MASSES = (1.0, 1.2, 0.8, 1.0, 1.5, 0.7)
CHAIN_SPRINGS = (40.0, 30.0, 35.0, 25.0, 30.0, 20.0)
CHAIN_DASHPOTS = (1.2, 0.6, 0.3, 0.3, 0.2, 0.15)

SYSTEMS = {
    "paper": dict(
        title="Paper's 3-mass chain, hysteretic (fabunmi_1988)",
        damping="D",
        bands={"all 3 resonances (0.1-8.0 rad/s)": (0.1, 8.0),
               "2 of 3 resonances (0.1-3.0 rad/s)": (0.1, 3.0)},
    ),
    "chain6": dict(
        title="6-DOF chain, non-proportional viscous damping",
        damping="C",
        bands={"all 6 resonances (0.5-13.5 rad/s)": (0.5, 13.5),
               "3 of 6 resonances (0.5-7.0 rad/s)": (0.5, 7.0)},
    ),
}
QUANTITIES = ("damping", "complex stiffness", "mass")


def build_system(key):
    if key == "paper":
        return fabunmi_1988()
    return chain(CHAIN_MASSES, CHAIN_SPRINGS, viscous=CHAIN_DASHPOTS)


def rel(a, b):
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def identify_all(system, key, reps, weighting, noise, refine):
    """The three estimates of one (repeats, estimator) and their relative errors."""
    M, K = system.M, system.K
    data = _unwrap(reps)
    kw = dict(weighting=weighting, noise=noise, refine=refine)
    if key == "paper":
        D = system.D
        yield "damping", lambda: rel(identify_damping(data, M, K, "hysteretic", **kw), D)
        yield "complex stiffness", lambda: rel(identify_complex_stiffness(data, M, **kw),
                                               K + 1j * D)
        yield "mass", lambda: rel(identify_mass(data, K, D=D, **kw), M)
    else:
        C = system.C
        yield "damping", lambda: rel(identify_damping(data, M, K, "viscous", **kw), C)
        # The known viscous force i ω C X moved to the force side: Eq. (22) then fits K + 0i.
        # (The refinement's output error sees that force as a known load, not as damping.)
        folded = _unwrap([ResponseData(d.X, d.forces - 1j * (C @ d.X) * d.omega, d.omega,
                                       d.load_case) for d in reps])
        yield "complex stiffness", lambda: rel(identify_complex_stiffness(folded, M, **kw), K)
        yield "mass", lambda: rel(identify_mass(data, K, C=C, **kw), M)


def run_case(case):
    """All seeds of one (system, band, noise, lines) case."""
    key, band_name, level, n_lines, seeds, case_id = case
    t0 = time.perf_counter()
    system = build_system(key)
    lo, hi = SYSTEMS[key]["bands"][band_name]
    omega = np.linspace(lo, hi, n_lines)
    H = system.frf(omega)
    rms = level * np.sqrt(2.0 / 3.0)  # rms of the add_noise factor's error
    errors = {(e, q): np.full(seeds, np.nan) for e, *_ in ESTIMATORS for q in QUANTITIES}
    warned = {e: np.zeros(seeds, dtype=bool) for e, *_ in ESTIMATORS}
    failures = {}
    for seed in range(seeds):
        rng = np.random.default_rng([case_id, seed])
        reps = [ResponseData.from_frf(add_noise(H, level, rng), omega) for _ in range(2)]
        for label, n_rep, weighting, refine in ESTIMATORS:
            if refine and n_lines > REFINED_MAX_LINES:
                continue  # left NaN: "not run"
            for quantity, compute in identify_all(system, key, reps[:n_rep], weighting, rms,
                                                  refine):
                if refine and key == "chain6" and quantity == "complex stiffness":
                    continue  # misspecified for the output error (see the note): "not run"
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always", NonUniqueWarning)
                    try:
                        errors[label, quantity][seed] = compute()
                    except SpecbasisError as exc:  # recorded, not fatal
                        failures[label] = type(exc).__name__
                if any(issubclass(c.category, NonUniqueWarning) for c in caught):
                    warned[label][seed] = True
    return dict(key=key, band=band_name, level=level, lines=n_lines, errors=errors,
                warned={e: float(w.mean()) for e, w in warned.items()}, failures=failures,
                seconds=time.perf_counter() - t0)


def _unwrap(data_list):
    return data_list[0] if len(data_list) == 1 else data_list


def stats(values):
    v = values[np.isfinite(values)]
    if v.size == 0:
        return np.nan, np.nan
    return float(np.median(v)), float(np.percentile(v, 90))


def pct(x):
    if not np.isfinite(x):
        return "fail"
    return f"{100 * x:.3g}" if x < 10 else f"{100 * x:.0f}"


def cell(values):
    if np.all(np.isnan(values)):
        return "not run"
    med, p90 = stats(values)
    return f"{pct(med)} / {pct(p90)}"


def markdown(results, seeds, seconds, jobs):
    out = [
        "# Noise study: estimators of `specbasis.identify`",
        "",
        f"Written by `benchmarks/bench_noise.py` ({seeds} seeds per case, {jobs} processes, "
        f"{seconds:.0f} s wall time).",
        "",
        "Relative Frobenius error ‖estimate − truth‖ / ‖truth‖ in per cent, **median / 90th "
        "percentile** over the seeds. Square receptance FRFs, noise by `add_noise` (each value "
        "times (1 + e_r) + i e_i, e_r, e_i uniform in ±level). Damping is D (Eq. 21) for the "
        "paper's system and C (Eq. 20) for the chain; complex stiffness is Eq. (22) (for the "
        "viscous chain with the known viscous force moved to the force side, truth K); mass is "
        "Eq. (24) given K, D, or Eq. (23) given K, C.",
        "",
        "Estimators: the linear ones (`weighting=`, `refine=False`): `none` = the paper's "
        "estimator; `column-norm` = columns divided by the norm of the column of X; `lag-iv` = "
        "instrumental variables with the neighbouring lines as instruments (one measurement); "
        "`iv` = instrumental variables with an independent repeat as instrument (two "
        "measurements); `mean of 2` = the estimator applied to the mean of two repeats; and "
        "`refined` = the default, `refine=True`: the maximum-likelihood (output-error) fit "
        "from the best linear start (see `refine.md`; run up to 1,000 lines, \"not run\" "
        "beyond: its cost over 50 seeds). For the chain's complex stiffness the known viscous "
        "force is moved to the force side with the measured X, so the forces carry the noise: "
        "the refinement's output-error model, which takes the forces as exact, is then "
        "misspecified (the refinement then sees model error and refits from every start, "
        "10 s a draw), so it is not run there. `non-unique` = percentage of draws "
        "that "
        "raised NonUniqueWarning (the check is on the unweighted data, so it is the same for "
        "every estimator given the same data: one measurement / mean of two).",
        "",
        "Default of the identify functions: `refine=True` (the refined rows). With "
        "`refine=False`, `weighting=\"auto\"` = `iv` given two or more repeats, "
        "`column-norm` given one measurement (see the last section: `column-norm` is the "
        "robust single-measurement linear choice when lines are coarse; `lag-iv` wins when "
        "they are dense).",
        "",
    ]
    by = {(r["key"], r["band"], r["level"], r["lines"]): r for r in results}
    labels = [e for e, *_ in ESTIMATORS]
    # Headline: 5 % noise, 1,000 lines, all resonances in band.
    out += ["## Headline: 5 % noise, 1,000 lines, all resonances in the band", ""]
    for key, spec in SYSTEMS.items():
        band = next(iter(spec["bands"]))
        r = by.get((key, band, 0.05, 1000))
        if r is None:
            continue
        out += [f"### {spec['title']}, {band}", "",
                "| estimator | " + " | ".join(
                    f"{spec['damping'] if q == 'damping' else q}" for q in QUANTITIES) + " |",
                "|---|" + "---|" * len(QUANTITIES)]
        for e in labels:
            out.append(f"| {e} | " + " | ".join(cell(r["errors"][e, q]) for q in QUANTITIES)
                       + " |")
        out.append("")
    for key, spec in SYSTEMS.items():
        for q in QUANTITIES:
            name = spec["damping"] if q == "damping" else q
            out += [f"## {spec['title']}: {name}", "",
                    "| band | noise | lines | " + " | ".join(labels) + " | non-unique |",
                    "|---|---|---|" + "---|" * len(labels) + "---|"]
            for band in spec["bands"]:
                for level in NOISE_LEVELS:
                    for n in LINES:
                        r = by.get((key, band, level, n))
                        if r is None:
                            continue
                        w1, w2 = r["warned"]["none"], r["warned"]["none, mean of 2"]
                        out.append(
                            f"| {band} | {100 * level:g} % | {n:,} | "
                            + " | ".join(cell(r["errors"][e, q]) for e in labels)
                            + f" | {100 * w1:.0f} % / {100 * w2:.0f} % |"
                        )
            out.append("")
    out += regret_summary(results)
    fails = sorted({(r["key"], e, f) for r in results for e, f in r["failures"].items()})
    if fails:
        out += ["## Failures", ""] + [f"- {k}, {e}: {f}" for k, e, f in fails] + [""]
    return "\n".join(out)


def regret_summary(results):
    """How far each estimator is from the best one available with the same data, per cell."""
    groups = (("one measurement", [e for e, n, *_ in ESTIMATORS if n == 1]),
              ("two repeats", [e for e, n, *_ in ESTIMATORS if n == 2]))
    out = ["## Choice of the default: ratio to the best estimator with the same data", "",
           "For every cell (system, band, noise, lines, quantity): median error of the "
           "estimator divided by the smallest median error among the estimators that use the "
           "same measurements. Shown: the median and the largest ratio over the cells "
           "(1 = always the best).", "",
           "| data | estimator | bands | lines | median ratio | largest ratio (cell) |",
           "|---|---|---|---|---|---|"]
    for data, labels in groups:
        for full in (True, False):
            for dense in (False, True):
                rows = {e: [] for e in labels}
                for r in results:
                    is_full = r["band"] == next(iter(SYSTEMS[r["key"]]["bands"]))
                    if is_full != full or (r["lines"] >= 1000) != dense:
                        continue
                    for q in QUANTITIES:
                        med = {e: stats(r["errors"][e, q])[0] for e in labels}
                        if any(np.isnan(v) for v in med.values()):
                            continue  # an estimator not run here: no fair comparison
                        best = min(med.values())
                        for e in labels:
                            rows[e].append((med[e] / best, f"{r['key']}, {q}, "
                                            f"{100 * r['level']:g} %, {r['lines']:,} lines"))
                for e in labels:
                    if not rows[e]:
                        continue
                    ratios = np.array([x for x, _ in rows[e]])
                    worst = rows[e][int(np.argmax(ratios))]
                    out.append(f"| {data} | {e} | {'all resonances' if full else 'partial'} | "
                               f"{'>= 1,000' if dense else '<= 100'} | "
                               f"{np.median(ratios):.2f} | {worst[0]:.3g} ({worst[1]}) |")
    out.append("")
    return out


def plot(results, path):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 7), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 3, squeeze=False)
    colors = ("tab:red", "tab:blue", "tab:purple", "k", "tab:orange", "tab:cyan", "tab:green",
              "0.5")
    by = {(r["key"], r["band"], r["level"], r["lines"]): r for r in results}
    for i, (key, spec) in enumerate(SYSTEMS.items()):
        band = next(iter(spec["bands"]))
        for j, q in enumerate(QUANTITIES):
            ax = axes[i, j]
            for (label, *_), color in zip(ESTIMATORS, colors, strict=True):
                rows = [(n, *stats(by[key, band, 0.05, n]["errors"][label, q]))
                        for n in LINES if (key, band, 0.05, n) in by]
                if not rows:
                    continue
                n, med, p90 = (np.array(c) for c in zip(*rows, strict=True))
                ax.loglog(n, 100 * med, "o-", color=color, label=label)
                ax.loglog(n, 100 * p90, ":", color=color, lw=0.8)
            ax.axhline(3.0, color="0.5", lw=0.8, ls="--")
            ax.set_title(f"{key}: {spec['damping'] if q == 'damping' else q}", fontsize=10)
            ax.set_xlabel("frequency lines")
            ax.set_ylabel("relative error (%)")
            ax.grid(True, which="both", alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("5 % noise, all resonances in band: median (solid) and 90th percentile "
                 "(dotted); dashed line: 3 %", fontsize=10)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)


def _rank_section(path):
    """The section bench_rank.py writes into noise_study.md, kept as it is."""
    text = path.read_text() if path.exists() else ""
    begin, end = "<!-- bench_rank.py: begin -->", "<!-- bench_rank.py: end -->"
    if begin not in text or end not in text:
        return ""
    return "\n" + begin + text.split(begin, 1)[1].split(end, 1)[0] + end + "\n"


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=50)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--quick", action="store_true",
                   help="only 5 %% noise and 100 / 1,000 lines (a smoke test)")
    p.add_argument("--out", type=Path, default=RESULTS)
    args = p.parse_args(argv)
    levels = (0.05,) if args.quick else NOISE_LEVELS
    lines = (100, 1_000) if args.quick else LINES
    cases = []
    for key, spec in SYSTEMS.items():
        for band in spec["bands"]:
            for level in levels:
                for n in lines:
                    cases.append((key, band, level, n, args.seeds, len(cases)))
    # Longest first, for the load balance of the pool.
    cases.sort(key=lambda c: -c[3] * (6 if c[0] == "chain6" else 3) ** 2)
    t0 = time.perf_counter()
    results = []
    with mp.get_context("spawn").Pool(args.jobs) as pool:
        for k, r in enumerate(pool.imap_unordered(run_case, cases), 1):
            results.append(r)
            med = np.median(r["errors"]["none", "damping"])
            best = np.median(r["errors"]["iv (2 repeats)", "damping"])
            print(f"[{k:2d}/{len(cases)}] {time.perf_counter() - t0:6.1f} s  {r['key']:6s} "
                  f"{r['band'][:18]:18s} {100 * r['level']:g} % {r['lines']:6d} lines "
                  f"({r['seconds']:5.1f} s): damping median none {100 * med:.3g} %, "
                  f"iv {100 * best:.3g} %", flush=True)
    seconds = time.perf_counter() - t0
    order = {c[:4]: i for i, c in enumerate(sorted(cases, key=lambda c: c[5]))}
    results.sort(key=lambda r: order[r["key"], r["band"], r["level"], r["lines"]])
    md = markdown(results, args.seeds, seconds, args.jobs)
    write_text(args.out / "noise_study.md", md + "\n" + _rank_section(args.out / "noise_study.md"))
    plot(results, args.out / "noise_study.png")
    print(f"done in {seconds:.0f} s; wrote {args.out / 'noise_study.md'} and noise_study.png")


if __name__ == "__main__":
    main()
