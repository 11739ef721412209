"""Accuracy of dynamic condensation over a band: spectral method vs the baselines.

For a cantilever (Euler–Bernoulli, 40 Hermite elements, EI = rho_A = L = 1)
with R translational coordinates evenly spaced to the tip and a band
0.2 ω_1 … sqrt(ω_R ω_R+1) holding R resonances (R = 2, 3, 4, 6), prints per
method the maximum in-band natural-frequency error and the band FRF error at
the retained coordinates against the full model; then R above the number of
in-band resonances (the spectral method must be flagged); then the paper's
3-mass example reduced to 2 coordinates over 0.1–3.0 rad/s.

FRF errors: ‖H_red − H_full‖_F / ‖H_full‖_F over all lines, with the same
light hysteretic damping D = 0.02 K added to both models so that the FRFs
are finite at resonance (damping is not condensed).

Writes the tables to benchmarks/results/condense_accuracy.md.

Run: ``python benchmarks/bench_condense_accuracy.py [--lines 400]``
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

import numpy as np

from specbasis import (
    MatrixPropertyError,
    NonUniqueWarning,
    NotPositiveDefiniteWarning,
    OvertruncationWarning,
    System,
    condense,
)
from specbasis._atomic import write_text
from specbasis.examples import beam_translations, clamped_beam, fabunmi_1988

ETA = 0.02
VARIANTS = [
    ("spectral", dict(load_cases="per-coordinate", weighting="none")),
    ("spectral", dict(load_cases="per-coordinate", weighting="column-norm")),
    ("spectral", dict(load_cases="all-ones", weighting="none")),
    ("spectral", dict(load_cases="all-ones", weighting="column-norm")),
    ("guyan", {}),
    ("irs", {}),
    ("iterated-irs", {}),
    ("serep", {}),
    ("kidder", {}),
]


def label(method, opts):
    if method != "spectral":
        return method
    lc = "per-coord" if opts["load_cases"] == "per-coordinate" else "all-ones"
    return f"spectral ({lc}, {opts['weighting']})"


def damped_frf(M, K, omega, coordinates=None):
    return System(M, K, D=ETA * K).frf(omega, coordinates=coordinates)


def study(M, K, retained, omega, wn_band):
    H_full = damped_frf(M, K, omega, coordinates=retained)
    rows = []
    for method, opts in VARIANTS:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                red = condense(M, K, retained, omega, method=method, **opts)
            except Exception as exc:  # a baseline may fail; the table says so
                rows.append((label(method, opts), np.nan, np.nan, type(exc).__name__))
                continue
        flags = sorted(
            {c.category.__name__ for c in caught
             if issubclass(c.category, NonUniqueWarning | OvertruncationWarning
                           | NotPositiveDefiniteWarning)}
        )
        try:
            wr = red.natural_frequencies()
            n = min(wr.size, wn_band.size)
            f_err = np.max(np.abs(wr[:n] - wn_band[:n]) / wn_band[:n])
        except MatrixPropertyError:  # M_R not positive definite: no real frequencies
            f_err = np.nan
        H_red = damped_frf(red.M, red.K, omega)
        h_err = np.linalg.norm(H_red - H_full) / np.linalg.norm(H_full)
        rows.append((label(method, opts), f_err, h_err, ", ".join(flags) or "-"))
    return rows


def table(title, rows):
    out = [f"### {title}", "", "| method | max in-band freq. error | band FRF error | flagged |",
           "|---|---|---|---|"]
    out += [f"| {m} | {f:.2e} | {h:.2e} | {flag} |" for m, f, h, flag in rows]
    return "\n".join(out) + "\n"


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--lines", type=int, default=400)
    p.add_argument("--elements", type=int, default=40)
    args = p.parse_args(argv)
    beam = clamped_beam(args.elements)
    M, K = beam.M, beam.K
    wn = beam.natural_frequencies()
    w_dofs = beam_translations(args.elements)
    sections = []
    cases = [(R, R) for R in (2, 3, 4, 6)] + [(3, 2), (4, 2), (6, 4)]
    for R, n_band in cases:
        retained = w_dofs[np.linspace(0, w_dofs.size - 1, R + 1).round().astype(int)[1:]]
        top = np.sqrt(wn[n_band - 1] * wn[n_band])
        omega = np.linspace(0.2 * wn[0], top, args.lines)
        nodes = [int(i) for i in retained // 2 + 1]
        title = (f"Cantilever, R = {R} translations (nodes {nodes}), "
                 f"band 0.2ω1–{top:.4g} rad/s with {n_band} resonances")
        sections.append(table(title, study(M, K, retained, omega, wn[:n_band])))
        print(sections[-1])
    paper = fabunmi_1988()
    omega = np.linspace(0.1, 3.0, 100)
    title = "Paper's 3-mass example reduced to coordinates 1, 2 over 0.1–3.0 rad/s"
    sections.append(table(title, study(paper.M, paper.K, [0, 1], omega,
                                       paper.natural_frequencies()[:2])))
    print(sections[-1])
    out = Path(__file__).parent / "results" / "condense_accuracy.md"
    write_text(out, "# Condensation accuracy\n\n" + __doc__.split("\n\n", 1)[1] + "\n"
               + "\n".join(sections))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
