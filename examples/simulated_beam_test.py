"""Worked example (a): a simulated beam test through ``basis`` → ``identify`` → ``validate``.
==========================================================================================

A simulated, noisy test of a clamped beam with non-proportional damping, written to UFF
and run through ``specbasis basis``, ``identify damping`` and ``validate``: the rank, the
damping matrix against the truth, and the FRFs it reproduces.

What it demonstrates
--------------------
The whole identification workflow of the paper on data whose answer is known:

1. **The structure.** A steel strip, 1 m × 40 mm × 8 mm, clamped at both ends, modelled by
   12 Euler–Bernoulli beam elements (22 DOFs) and condensed (Guyan) to the transverse
   translations of 5 equally spaced nodes, x = 1/6 … 5/6 m. That 5-DOF model (M, K) *is*
   the simulated structure, so every one of its coordinates is measured (R = 5) and the
   identification has an exact answer. Natural frequencies 42.5, 117.6, 233.0, 396.3 and
   589.3 Hz. Damping, viscous and *non-proportional*: Rayleigh damping (ζ = 1 % at modes 1
   and 3) plus a 5 N·s/m dashpot to ground at coordinate 2 (``2:+Z``), which couples the
   modes. This C is what the test has to find.
2. **The test.** Accelerance of all 25 (response, reference) pairs — every coordinate is
   hit in turn, so H is 5 × 5 — on 2,761 lines at 0.25 Hz from 10 to 700 Hz: 5 lines or more
   per half-power bandwidth (1.3 Hz at mode 1), which the noise estimate needs. Every value
   is multiplied by ``(1 + e_r) + i e_i``, e_r, e_i uniform in ±``--noise`` (default 1 %,
   rms 0.82 %; :func:`specbasis.add_noise`). Written as a UFF dataset-58 ASCII file with
   labels ``1:+Z`` … ``5:+Z``, beside ``M.mtx`` and ``K.mtx`` (the "FE model").
3. **The analysis**, with the ``specbasis`` command line exactly as a user would run it::

       specbasis basis OUT/beam_test.uff --hz --band 10:700 --plot OUT/basis.png \\
           --residual-plot OUT/residuals.png --report OUT/basis.html --json --quiet
       specbasis identify damping OUT/beam_test.uff --mass OUT/M.mtx --stiffness OUT/K.mtx \\
           --model viscous --out OUT/C_identified.mtx --hz --band 10:700 \\
           --report OUT/identify.html --json --quiet
       specbasis validate OUT/beam_test.uff --mass OUT/M.mtx --stiffness OUT/K.mtx \\
           --damping OUT/C_identified.mtx --hz --band 10:700 \\
           --plot OUT/overlay.png --report OUT/validate.html --json --quiet

   (``OUT`` is the ``--out`` folder; the script prints each command as it runs it.)
4. **The check** against the truth, with the Python API: relative error of the identified
   C, the dashpot it finds, the modal damping ratios.

What to look at
---------------
- ``basis``: the dynamical rank must be R = 5 — five coordinates and five modes in the band,
  Eq. (19) holds with N1 = R, so a unique C exists. The noise estimate should be close to
  the rms of the added noise, 0.82 % at ``--noise 0.01`` (``basis.png``: five basis
  functions, all showing resonances; ``residuals.png``: all five residuals far above the
  3ε threshold).
- ``identify damping``: the relative (Frobenius) error of C. At 1 % noise it is about
  1 % (0.3–3 % over noise seeds): damping forces are only 2–3 % of the elastic and
  inertial forces, except within a few half-power bandwidths of the resonances, so C is
  determined by the few lines near the five peaks and inherits their noise undiminished.
  With ``--noise 0`` it is ~1e-13: Eq. (20) is exact on consistent data.
  Its equation-of-motion residual ``||Z X − F|| / ||F||`` is large (≈ 0.4) and that is not
  a model error: near a resonance ``K x`` and ``ω² M x`` exceed the force by the dynamic
  magnification 1/(2ζ) ≈ 20–50, so 0.8 % noise on ``x`` is tens of per cent of ``F``.
- ``validate``: the FRFs of (M, C_identified, K) against the measured ones — the check
  that matters; per-FRF relative errors at the noise level (≈ 0.8 %: what is left is the
  noise) and FRAC ≈ 0.9999 (``overlay.png``).

Run::

    python examples/simulated_beam_test.py --out simulated-beam-output [--noise 0.01] [--seed 1]

(``--no-figures`` leaves out the plots and HTML reports: the numbers only, in a third of
the time.)

Writes into ``--out``: ``beam_test.uff``, ``M.mtx``, ``K.mtx``, ``C_true.mtx``,
``C_identified.mtx``, ``basis.png``, ``residuals.png``, ``overlay.png``, ``basis.html``,
``identify.html``, ``validate.html``, ``summary.json``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

import specbasis as sb
from specbasis import FRFData, write_frf
from specbasis.examples import beam_translations, clamped_beam
from specbasis.io import read_matrix, write_matrix
from specbasis.report import write_json

# The shared helper that runs the command line lives beside this script. (The docs'
# gallery runs the scripts from this folder, without __file__.)
HERE = Path(globals().get("__file__", "_")).resolve().parent
sys.path.insert(0, str(HERE))
from _cli import command_folder, relative, run  # noqa: E402

#: Steel strip 40 mm × 8 mm, 1 m long, clamped-clamped (SI units: m, kg, N).
LENGTH, WIDTH, THICKNESS = 1.0, 0.040, 0.008
E_MODULUS, DENSITY = 210e9, 7850.0
N_ELEMENTS = 12
#: Measured (retained) nodes: every second interior node, x = 1/6, 2/6, ..., 5/6 m.
MEASURED_NODES = (2, 4, 6, 8, 10)
#: Rayleigh damping ratio at modes 1 and 3, and the localised dashpot.
RAYLEIGH_ZETA = 0.01
DASHPOT = 5.0  # N s/m, to ground
DASHPOT_AT = 1  # zero-based coordinate: label "2:+Z"
#: Test band and line spacing, Hz.
BAND_HZ = (10.0, 700.0)
DF_HZ = 0.25


def beam_model():
    """The simulated structure: (M, K) of the 5 measured translations, the true C, labels."""
    EI = E_MODULUS * WIDTH * THICKNESS**3 / 12
    rho_A = DENSITY * WIDTH * THICKNESS
    fe = clamped_beam(N_ELEMENTS, LENGTH, EI, rho_A, ends="clamped-clamped")
    # Node k (1..n_el-1) is the k-th remaining node; its translation is beam_translations[k-1].
    retained = beam_translations(N_ELEMENTS, ends="clamped-clamped")[
        [k - 1 for k in MEASURED_NODES]
    ]
    model = sb.condense(fe.M, fe.K, retained, method="guyan")
    M, K = np.asarray(model.M), np.asarray(model.K)
    w = model.natural_frequencies()
    # ζ(ω) = α/(2ω) + βω/2 equal to RAYLEIGH_ZETA at modes 1 and 3.
    beta = 2 * RAYLEIGH_ZETA / (w[0] + w[2])
    alpha = beta * w[0] * w[2]
    C = alpha * M + beta * K
    C[DASHPOT_AT, DASHPOT_AT] += DASHPOT
    labels = [f"{i + 1}:+Z" for i in range(M.shape[0])]
    return M, K, C, (alpha, beta), labels


def modal_damping_ratios(M, K, C) -> np.ndarray:
    """ζ_r = φ_rᵀ C φ_r / (2 ω_r) with mass-normalised undamped modes φ_r."""
    lam, V = sla.eigh(K, M)
    return np.einsum("ir,ij,jr->r", V, C, V) / (2 * np.sqrt(lam))


def _dense(A) -> np.ndarray:
    return A.toarray() if sp.issparse(A) else np.asarray(A)


def main(argv=None) -> dict:
    """Run the example; return its key numbers (also written to ``summary.json``)."""
    parser = argparse.ArgumentParser(
        description="Simulated beam test through specbasis basis -> identify -> validate.",
    )
    parser.add_argument("--out", type=Path, default=Path("simulated-beam-output"),
                        help="folder for every file written (default: %(default)s)")
    parser.add_argument("--noise", type=float, default=0.01,
                        help="noise bound: each value times (1+e_r)+i e_i, e uniform in "
                             "[-NOISE, NOISE] (default: %(default)s)")
    parser.add_argument("--seed", type=int, default=1, help="noise seed (default: %(default)s)")
    parser.add_argument("--no-figures", action="store_true",
                        help="leave out the plots and HTML reports (the numbers only, faster)")
    args = parser.parse_args(argv)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    here = command_folder(out)  # where the commands run: they name OUT/... from there

    # ---- 1. the structure and the simulated test (Python API: data generation only)
    M, K, C_true, (alpha, beta), labels = beam_model()
    truth = sb.System(M, K, C=C_true)
    f = np.arange(BAND_HZ[0], BAND_HZ[1] + DF_HZ / 2, DF_HZ)
    omega = 2 * np.pi * f
    accelerance = -(omega**2)[:, None, None] * truth.frf(omega)
    measured = sb.add_noise(accelerance, args.noise, rng=args.seed)
    uff = write_frf(out / "beam_test.uff", FRFData(measured, omega, "accelerance", labels, labels))
    for name, A in (("M", M), ("K", K), ("C_true", C_true)):
        write_matrix(out / f"{name}.mtx", A)
    f_n = truth.natural_frequencies() / (2 * np.pi)
    print(f"Simulated test: {len(labels)} coordinates {', '.join(labels)}, every one driven; "
          f"{f.size} lines {BAND_HZ[0]:g}-{BAND_HZ[1]:g} Hz; noise bound {args.noise:g} "
          f"(rms {args.noise * np.sqrt(2 / 3):.3g}), seed {args.seed}")
    print("Natural frequencies (Hz): " + ", ".join(f"{x:.1f}" for x in f_n))
    print(f"Wrote {relative(uff, here)}, M.mtx, K.mtx, C_true.mtx\n")

    # ---- 2. the command line, as a user would run it
    u, o = relative(uff, here), relative(out, here)
    band = ["--hz", "--band", f"{BAND_HZ[0]:g}:{BAND_HZ[1]:g}"]
    def figures(*options):
        return [] if args.no_figures else list(options)

    basis = run(["basis", u, *band,
                 *figures("--plot", f"{o}/basis.png", "--residual-plot", f"{o}/residuals.png",
                          "--report", f"{o}/basis.html"),
                 "--json", "--quiet"], cwd=here)
    print(f"  dynamical rank {basis['dynamic_rank']} of {len(basis['responses'])}, "
          f"numerical rank {basis['numerical_rank']}; noise "
          f"{'estimated' if basis['noise_estimated'] else 'given'} {basis['noise_level']:.4g}, "
          f"threshold {basis['threshold']:.4g}; cond(A) {basis['cond_A']:.3g}")
    print("  residuals " + ", ".join(f"{r:.3f}" for r in basis["residuals"])
          + f"; redundant {basis['redundant'] or 'none'}\n")

    ident = run(["identify", "damping", u, "--mass", f"{o}/M.mtx", "--stiffness", f"{o}/K.mtx",
                 "--model", "viscous", "--out", f"{o}/C_identified.mtx", *band,
                 *figures("--report", f"{o}/identify.html"), "--json", "--quiet"], cwd=here)
    C_id = _dense(read_matrix(out / "C_identified.mtx"))
    print(f"  unique: {ident['unique']}; dynamic rank {ident['dynamic_rank']} of R = "
          f"{ident['R']}; warnings: {ident['warnings'] or 'none'}; equation-of-motion "
          f"residual ||Z X - F|| / ||F|| = {ident['fit_error']:.3g}\n")

    valid = run(["validate", u, "--mass", f"{o}/M.mtx", "--stiffness", f"{o}/K.mtx",
                 "--damping", f"{o}/C_identified.mtx", *band,
                 *figures("--plot", f"{o}/overlay.png", "--report", f"{o}/validate.html"),
                 "--json", "--quiet"], cwd=here)
    per_frf = valid["per_frf"]
    rel = np.array([p["relative_error"] for p in per_frf])
    frac = np.array([p["frac"] for p in per_frf])
    print(f"  overall error {valid['overall_error']:.4g}; per-FRF relative error "
          f"{rel.min():.4g} … {rel.max():.4g}; FRAC {frac.min():.5f} … {frac.max():.5f}\n")

    # ---- 3. check against the truth (Python API)
    c_error = float(np.linalg.norm(C_id - C_true) / np.linalg.norm(C_true))
    proportional = alpha * M + beta * K
    dashpot_found = float(C_id[DASHPOT_AT, DASHPOT_AT] - proportional[DASHPOT_AT, DASHPOT_AT])
    zeta_true = modal_damping_ratios(M, K, C_true)
    zeta_id = modal_damping_ratios(M, K, C_id)
    summary = {
        "uff": str(uff),
        "noise_bound": args.noise,
        "noise_rms": args.noise * np.sqrt(2 / 3),
        "seed": args.seed,
        "R": len(labels),
        "n_lines": int(f.size),
        "natural_frequencies_hz": f_n,
        "dynamic_rank": basis["dynamic_rank"],
        "numerical_rank": basis["numerical_rank"],
        "noise_estimate": basis["noise_level"],
        "basis_residuals": basis["residuals"],
        "redundant": basis["redundant"],
        "cond_A": basis["cond_A"],
        "identify_unique": ident["unique"],
        "identify_warnings": ident["warnings"],
        "identify_fit_error": ident["fit_error"],
        "C_true": C_true,
        "C_identified": C_id,
        "C_relative_error": c_error,
        "dashpot_true": DASHPOT,
        "dashpot_identified": dashpot_found,
        "modal_damping_true": zeta_true,
        "modal_damping_identified": zeta_id,
        "validate_overall_error": valid["overall_error"],
        "validate_relative_errors": rel,
        "validate_frac": frac,
        "commands": {"basis": basis, "identify": ident, "validate": valid},
    }
    write_json(out / "summary.json", summary)

    print("Check against the truth")
    print(f"  C relative error (Frobenius)  : {c_error:.3g}  (noise bound {args.noise:g}, "
          f"rms {args.noise * np.sqrt(2 / 3):.3g})")
    print(f"  dashpot at {labels[DASHPOT_AT]}              : {dashpot_found:.3f} N s/m "
          f"(true {DASHPOT:g})")
    print("  modal damping ratios, true    : " + ", ".join(f"{z:.4f}" for z in zeta_true))
    print("  modal damping ratios, ident.  : " + ", ".join(f"{z:.4f}" for z in zeta_id))
    print(f"Wrote every file into {o}/ (summary.json holds these numbers)")
    return summary


if __name__ == "__main__":
    main()
