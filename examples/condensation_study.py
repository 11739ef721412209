"""
A condensation study: which reduction keeps a cantilever's band response?
=========================================================================

An 80-DOF cantilever condensed to four translations by every method of
``specbasis condense``, judged by the band FRF error at the retained coordinates.

What it demonstrates
--------------------
``specbasis condense`` on a finite-element model, method by method, judged by what a
reduced model is for: reproducing the full model's receptance at the retained
coordinates over a band.

1. **The model.** A uniform cantilever (EI = ρA = 1, length 1) of 40 Hermite beam
   elements: 80 DOFs (translations and rotations), written as Matrix Market files.
   Natural frequencies 3.52, 22.0, 61.7, 120.9, 199.9 rad/s.
2. **The reduction.** Four translations are retained (x = 0.25, 0.5, 0.75, 1); the band is
   0.5–130 rad/s, so four modes lie in it and R = 4 = N1 (Eq. 19: the fewest coordinates
   an accurate model of the band can have).
3. **The methods.** Guyan (static), IRS, iterated IRS, SEREP (the four lowest modes) and the paper's
   spectral condensation (Eqs. 25–32), and ``--method auto`` — the default of
   ``specbasis condense`` — which judges every method by its band FRF error and keeps the
   least, for a few times the cost of the method it keeps.

What to look at: the band FRF error of each method (relative, over the band, at the
retained coordinates) and the reduced natural frequencies against the full model's.
When this was written: Guyan 3.2 % (mode 3 at 62.97 rad/s for 61.70, mode 4 2 % high:
static condensation ignores the inertia of what it removes); IRS 0.067 %, the spectral
method 0.15 %, SEREP and iterated IRS 0.048 %, all four modes to 4 digits. On a smooth,
well-observed beam like this one the modal methods edge out the spectral one, and
``auto`` says so by picking SEREP (it does not run iterated IRS, whose limit is SEREP's
model of these four modes: the two agree to 4 digits); the spectral method's case is a
band the retained coordinates observe poorly or a model whose modes are costly
(``benchmarks/results/condense_accuracy.md``).

Equivalent shell commands::

    specbasis condense --mass OUT/M.mtx --stiffness OUT/K.mtx --retain 18,38,58,78 \\
        --band 0.5:130 --method guyan --out OUT/guyan.npz --json --quiet
    specbasis condense ... --method spectral --out OUT/spectral.npz --json --quiet
    specbasis condense ... --out OUT/auto.npz --json --quiet        # --method auto, the default

Writes into ``--out``: ``M.mtx``, ``K.mtx``, one ``METHOD.npz`` per method, and
``band_errors.png``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from specbasis.examples import beam_translations, clamped_beam  # noqa: E402
from specbasis.io import write_matrix  # noqa: E402

# The shared helper that runs the command line lives beside this script. (The docs'
# gallery runs the scripts from this folder without __file__.)
HERE = Path(globals().get("__file__", "_")).resolve().parent
sys.path.insert(0, str(HERE))
from _cli import command_folder, relative, run  # noqa: E402

N_ELEMENTS = 40
#: Retained nodes (of 1..40): x = 0.25, 0.5, 0.75 and 1.
RETAINED_NODES = (10, 20, 30, 40)
BAND = (0.5, 130.0)  # rad/s
METHODS = ("guyan", "irs", "iterated-irs", "serep", "spectral", "auto")

DESCRIPTION = "A condensation study: which reduction keeps a cantilever's band response?"


def main(argv=None) -> dict:
    """Run the study; return the band FRF error and reduced frequencies of every method."""
    parser = argparse.ArgumentParser(description=DESCRIPTION)
    parser.add_argument("--out", type=Path, default=Path("condensation-output"),
                        help="output folder (default: %(default)s)")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    here = command_folder(args.out)  # where the commands run: they name OUT/... from there
    o = relative(args.out, here)

    fe = clamped_beam(N_ELEMENTS, ends="clamped-free")
    write_matrix(args.out / "M.mtx", fe.M)
    write_matrix(args.out / "K.mtx", fe.K)
    translations = beam_translations(N_ELEMENTS, ends="clamped-free")
    retain = ",".join(str(int(translations[k - 1])) for k in RETAINED_NODES)

    results = {}
    for method in METHODS:
        r = run(["condense", "--mass", f"{o}/M.mtx", "--stiffness", f"{o}/K.mtx",
                 "--retain", retain, "--band", f"{BAND[0]}:{BAND[1]}",
                 # auto is the default: the command as a user types it leaves it out.
                 *(["--method", method] if method != "auto" else []),
                 "--out", f"{o}/{method}.npz", "--json", "--quiet"], cwd=here)
        results[method] = {
            "method": r["method"],
            "band_error": r["band_error"],
            "reduced_natural_frequencies": r["reduced_natural_frequencies"],
        }
        full = r["full_natural_frequencies"]

    print(f"{'method':>22}  {'band FRF error':>14}  reduced natural frequencies (rad/s)")
    print(f"{'full model':>22}  {'':>14}  " + ", ".join(f"{w:.4g}" for w in full))
    for method, r in results.items():
        name = method if method != "auto" else f"auto ({r['method']})"
        print(f"{name:>22}  {r['band_error']:14.3e}  "
              + ", ".join(f"{w:.4g}" for w in r["reduced_natural_frequencies"]))

    fig, ax = plt.subplots(figsize=(6, 3.2), layout="constrained")
    names = [m for m in METHODS if m != "auto"]
    ax.bar(names, [results[m]["band_error"] for m in names], color="tab:blue")
    ax.set_yscale("log")
    ax.set_ylabel("band FRF error at the retained DOFs")
    ax.set_title(f"Cantilever, {fe.n} DOFs -> {len(RETAINED_NODES)}, "
                 f"{BAND[0]:g}-{BAND[1]:g} rad/s")
    fig.savefig(args.out / "band_errors.png", dpi=110)
    plt.close(fig)
    return {"full_natural_frequencies": full, "methods": results}


if __name__ == "__main__":
    main()
