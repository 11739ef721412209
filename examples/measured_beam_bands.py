"""Worked example (b): what dynamical rank does a real measured beam support, band by band?
========================================================================================

Real impact-test data of a beam, analysed by ``specbasis basis`` over fourteen bands:
how many degrees of freedom the measured responses support, band by band.

What it demonstrates
--------------------
``specbasis basis`` on real test data: three accelerance FRFs of a beam measured with an
impact hammer (``data/beam-accelerance/``, from the pyuff repository, MIT licence; see its
README). The accelerometer is at node 1 and the hammer hits nodes 1, 2 and 3 (direction 1),
so by reciprocity (H_1j = H_j1) the three records are the responses at nodes 1, 2 and 3 to a
force at node 1: one column, R = 3 coordinates, one load case. 1001 lines at 0, 1, …, 1000 Hz;
resonance peaks near 52, 142, 279, 460, 687 and 959 Hz; the accelerance tends to a constant
at 0 Hz (a freely supported beam: rigid-body mass line).

1. The script reads the three text files, builds an :class:`~specbasis.FRFData` (kind
   ``"accelerance"``, ω = 2π f, responses ``1:+X``, ``2:+X``, ``3:+X``, reference ``1:+X``)
   and writes it as a UFF dataset-58 ASCII file, 0 Hz line included, as measured (the
   reader drops it with a warning: accelerance cannot be turned into receptance there).
2. It runs ``specbasis basis`` on that file over a set of bands — each single resonance,
   neighbouring pairs, the first three, the whole 5–1000 Hz range, and the rigid-body region
   below the first resonance — exactly as a user would::

       specbasis basis OUT/beam_accelerance.uff --hz --band 40:65 --json --quiet
       specbasis basis OUT/beam_accelerance.uff --hz --band 40:65 --noise EPS_ALL --json --quiet
       specbasis basis OUT/beam_accelerance.uff --hz --band 5:1000 \\
           --plot OUT/basis_all.png --residual-plot OUT/residuals_all.png \\
           --report OUT/basis_all.html --json --quiet

       specbasis basis OUT/beam_accelerance.uff --hz --band 40:65 --kind file --json --quiet

   first with the noise level estimated inside each band (the default), then with the level
   ``EPS_ALL`` estimated over the whole range, so that narrow bands of few lines do not
   judge with a noisier estimate, then on the accelerance as measured instead of the
   receptance (the paper's X): the same functions, weighted by ω⁴ more towards the top of
   the band. Basis and residual plots are written for the whole range and the first two
   resonances, one HTML report for the whole range.
3. As an order-independent cross-check it counts the singular values of the row-normalised
   receptance above 3 ε with the Python API (:func:`specbasis.estimate_rank`): the
   Gram–Schmidt residuals of ``basis`` depend on the coordinate order, the singular values
   do not.

What to look at
---------------
``bands.md`` (also printed, and ``bands.json``): for each band the number of resonance
peaks in it (N1), the dynamical rank, and the residuals of coordinates 2 and 3 against the
threshold 3ε (above 1 counts; near 1 either way). ``bands_overview.png`` shades the bands
over the measured FRFs. The rank is the number of independent functions of frequency the
three sensors see above the noise: how many DOFs a model of this beam *over that band*, at
these three coordinates, can have uniquely (Eq. 19: N1 ≤ rank is needed). See
``examples/README.md`` for the interpretation.

Run::

    python examples/measured_beam_bands.py --out measured-beam-output [--data data/beam-accelerance]
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np

import specbasis as sb
from specbasis import FRFData, write_frf
from specbasis.report import write_json

# The shared helper that runs the command line lives beside this script. (The docs'
# gallery runs the scripts from this folder, without __file__.)
HERE = Path(globals().get("__file__", "_")).resolve().parent
sys.path.insert(0, str(HERE))
from _cli import command_folder, relative, run  # noqa: E402

DATA = HERE.parent / "data" / "beam-accelerance"
#: Resonance peaks of the measured FRFs, Hz (the data's README; the same in all three).
PEAKS_HZ = (52, 142, 279, 460, 687, 959)
#: Bands analysed, Hz: (name, low, high).
BANDS = (
    ("below mode 1", 5, 40),
    ("mode 1", 40, 65),
    ("mode 2", 125, 160),
    ("mode 3", 255, 305),
    ("mode 4", 430, 490),
    ("mode 5", 650, 720),
    ("mode 6", 920, 1000),
    ("modes 1-2", 30, 180),
    ("modes 2-3", 110, 320),
    ("modes 3-4", 240, 500),
    ("modes 4-5", 420, 740),
    ("modes 5-6", 640, 1000),
    ("modes 1-3", 30, 320),
    ("whole range", 5, 1000),
)
#: Bands that get basis and residual plots; the first also gets the HTML report.
PLOTTED = ("whole range", "mode 1", "mode 2")


def read_measured(folder: Path) -> FRFData:
    """The three text files as one FRF column: responses at nodes 1-3 to a force at node 1."""
    columns = [
        np.genfromtxt(folder / f"meas_point_{j}.txt", dtype=complex) for j in (1, 2, 3)
    ]
    H = np.stack(columns, axis=1)[:, :, None]  # (n_freq, 3 responses, 1 reference)
    f = np.arange(H.shape[0], dtype=float)  # 0, 1, ..., 1000 Hz
    # Record j is response 1 / hammer at j; by reciprocity it is response j / force at 1.
    return FRFData(H, 2 * np.pi * f, "accelerance",
                   responses=["1:+X", "2:+X", "3:+X"], references=["1:+X"])


def _slug(name: str) -> str:
    return {"whole range": "all"}.get(name, name.replace(" ", "").replace("-", "_"))


def svd_rank(frf: FRFData, lo: float, hi: float) -> sb.RankEstimate:
    """Order-independent rank of the receptance in [lo, hi] Hz (Python API cross-check)."""
    keep = (frf.omega >= 2 * np.pi * lo) & (frf.omega <= 2 * np.pi * hi)
    X = -frf.H[keep, :, 0].T / frf.omega[keep] ** 2
    return sb.estimate_rank(X)


def overview_plot(path: Path, frf: FRFData, rows: list[dict]) -> Path:
    """Measured accelerance magnitudes with the analysed bands and their ranks beneath."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 7.5), layout="constrained")
    FigureCanvasAgg(fig)
    ax_frf, ax_band = fig.subplots(2, 1, sharex=True, height_ratios=(1.3, 1))
    f = frf.omega / (2 * np.pi)
    for i, label in enumerate(frf.responses):
        ax_frf.semilogy(f[1:], np.abs(frf.H[1:, i, 0]), lw=1,
                        label=f"{label} / {frf.references[0]}")
    for p in PEAKS_HZ:
        for ax in (ax_frf, ax_band):
            ax.axvline(p, color="0.7", lw=0.7, ls="--", zorder=0)
    ax_frf.set_ylabel("|accelerance| (m/s²/N)")
    ax_frf.legend(fontsize=8)
    ax_frf.grid(True, which="both", alpha=0.3)
    colors = {1: "tab:green", 2: "tab:orange", 3: "tab:red"}
    for k, row in enumerate(rows):
        lo, hi = row["band_hz"]
        ax_band.barh(k, hi - lo, left=lo, height=0.6, color=colors.get(row["rank"], "0.5"),
                     alpha=0.75)
        ax_band.text(hi + 8, k, f"{row['band']}: rank {row['rank']} (N1 = {row['N1']})",
                     va="center", fontsize=7.5)
    ax_band.set_yticks([])
    ax_band.invert_yaxis()
    ax_band.set_xlim(0, 1250)
    ax_band.set_xlabel("frequency (Hz)")
    ax_band.set_title("dynamical rank of the 3 responses per band (specbasis basis, noise "
                      "estimated in the band)", fontsize=9)
    fig.suptitle("Measured beam: accelerance at nodes 1-3, force at node 1", fontsize=10)
    from specbasis.plots import save_figure

    return save_figure(fig, path)


def _verdict(row: dict) -> str:
    lo, hi = row["rank_range"]
    return f"{lo} (all agree)" if row["robust"] else f"{lo}-{hi} (marginal)"


def markdown_table(rows: list[dict], eps_all: float) -> str:
    lines = [
        "| band | Hz | peaks (N1) | lines | noise ε (band) | r2/3ε, r3/3ε | rank "
        f"| rank at ε = {eps_all:.3g} | rank of accelerance | SVD rank (margins) | redundant "
        "| verdict |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        m = ", ".join(f"{x:.2f}" for x in r["svd_margins"][1:])
        lines.append(
            f"| {r['band']} | {r['band_hz'][0]:g}-{r['band_hz'][1]:g} | {r['N1']} | "
            f"{r['n_lines']} | {r['noise']:.3g} | "
            + ", ".join(f"{x:.2f}" for x in r["margins"][1:])
            + f" | **{r['rank']}** | {r['rank_common_noise']} | {r['rank_accelerance']} | "
            f"{r['svd_rank']} ({m}) | "
            f"{', '.join(r['redundant']) or '-'} | {_verdict(r)} |"
        )
    return "\n".join(lines) + "\n"


def main(argv=None) -> dict:
    """Run the example; return the table of ranks per band (also ``bands.json``)."""
    parser = argparse.ArgumentParser(
        description="Dynamical rank of a measured beam's accelerance, band by band.",
    )
    parser.add_argument("--out", type=Path, default=Path("measured-beam-output"),
                        help="folder for every file written (default: %(default)s)")
    parser.add_argument("--data", type=Path, default=DATA,
                        help="folder holding meas_point_{1,2,3}.txt (default: the project's "
                             "data/beam-accelerance)")
    args = parser.parse_args(argv)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    here = command_folder(out)  # where the commands run: they name OUT/... from there

    # ---- 1. the measured data as a UFF file (Python API: data preparation only)
    frf = read_measured(args.data)
    uff = write_frf(out / "beam_accelerance.uff", frf)
    u, o = relative(uff, here), relative(out, here)
    print(f"Measured beam: {frf!r}\nWrote {u} (0 Hz line included, as measured)\n")

    # Noise over the whole range, for the second pass with one common level. Not --quiet,
    # so that the reader's warning about the 0 Hz line shows once.
    whole = run(["basis", u, "--hz", "--band", "5:1000", "--json"], cwd=here)
    eps_all = whole["noise_level"]

    # ---- 2. the command line over each band
    rows = []
    for name, lo, hi in BANDS:
        band = ["--hz", "--band", f"{lo}:{hi}"]
        # The table is of the paper's test (residuals and their margins); the joint test,
        # the default, is run beside it.
        cmd = ["basis", u, *band, "--rank-test", "sequential"]
        if name in PLOTTED:
            s = _slug(name)
            cmd += ["--plot", f"{o}/basis_{s}.png", "--residual-plot", f"{o}/residuals_{s}.png"]
            if name == PLOTTED[0]:
                cmd += ["--report", f"{o}/basis_{s}.html"]
        res = run(cmd + ["--json", "--quiet"], cwd=here)
        seq = ["--rank-test", "sequential"]
        fixed = run(["basis", u, *band, *seq, "--noise", f"{eps_all:.6g}", "--json", "--quiet"],
                    cwd=here)
        accel = run(["basis", u, *band, *seq, "--kind", "file", "--json", "--quiet"], cwd=here)
        joint = run(["basis", u, *band, "--json", "--quiet"], cwd=here)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the warnings were shown by the command above
            svd = svd_rank(frf, lo, hi)
        rows.append({
            "band": name,
            "band_hz": [lo, hi],
            "N1": sum(lo <= p <= hi for p in PEAKS_HZ),
            "n_lines": res["n_lines"],
            "rank": res["dynamic_rank"],
            "rank_joint": joint["dynamic_rank"],
            "numerical_rank": res["numerical_rank"],
            "residuals": res["residuals"],
            "noise": res["noise_level"],
            "threshold": res["threshold"],
            "margins": [r / res["threshold"] for r in res["residuals"]],
            "redundant": res["redundant"],  # labels of the redundant sensors
            "cond_A": res["cond_A"],
            "rank_common_noise": fixed["dynamic_rank"],
            "rank_accelerance": accel["dynamic_rank"],
            "margins_accelerance": [r / accel["threshold"] for r in accel["residuals"]],
            "svd_rank": svd.rank,
            "svd_margins": svd.margins,
        })
        ranks = {res["dynamic_rank"], fixed["dynamic_rank"], accel["dynamic_rank"], svd.rank}
        rows[-1]["robust"] = len(ranks) == 1
        rows[-1]["rank_range"] = [min(ranks), max(ranks)]
        print(f"  -> rank {res['dynamic_rank']} (N1 = {rows[-1]['N1']}), noise "
              f"{res['noise_level']:.3g}; at ε = {eps_all:.3g}: rank {fixed['dynamic_rank']}; "
              f"of the accelerance: {accel['dynamic_rank']}; SVD: {svd.rank}; joint test: "
              f"{joint['dynamic_rank']}\n")

    # ---- 3. the table
    table = markdown_table(rows, eps_all)
    (out / "bands.md").write_text(
        "# Dynamical rank of the measured beam, band by band\n\n"
        f"File `{uff.name}`: responses {', '.join(frf.responses)}, reference "
        f"{frf.references[0]}; noise over 5-1000 Hz ε = {eps_all:.4g}.\n"
        "Margins are residual / threshold (3ε): above 1 is dynamical.\n\n" + table,
        encoding="utf-8",
    )
    overview_plot(out / "bands_overview.png", frf, rows)
    summary = {"uff": str(uff), "responses": frf.responses, "references": frf.references,
               "noise_whole_range": eps_all, "peaks_hz": PEAKS_HZ, "bands": rows}
    write_json(out / "bands.json", summary)
    print("\n" + table)
    print(f"Wrote every file into {o}/ (bands.md, bands.json, bands_overview.png, "
          "basis_*.png, residuals_*.png, basis_all.html)")
    return summary


if __name__ == "__main__":
    main()
