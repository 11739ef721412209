"""Worked example (e): a simulated plate test, an FE model condensed to its sensors.
=================================================================================

A plate-like FE model condensed to four sensors (``specbasis condense``), and the damping of
the reduced model identified from the test under model error (``specbasis identify``).

What it demonstrates
--------------------
The job the paper's uniqueness argument is about, with model error in it: a plate-like
FE model (a clamped grid frame, 588 DOFs), a test at four sensors, and the damping of
the *reduced* model identified from the measured FRFs — which come from the full,
damped structure, so no 4 × 4 model reproduces them exactly.

1. **The structure.** ``specbasis.examples.grid_frame(15, 14, support="clamped-edge")``
   (588 DOFs), Rayleigh damping of 1 % at modes 1 and 4 plus one discrete damper
   (0.5 N·s/m) inside the plate. Its mass and stiffness matrices are written as the "FE
   model" (``M.npz``, ``K.npz``); the damping is what the test has to find.
2. **The test.** Receptance FRFs of the full damped model at four sensors (where no
   mode of the band vanishes) over the band of the first four modes, 400 lines, 1 %
   noise; every sensor driven in turn (a 4 × 4 FRF matrix), written as UFF 58b.
3. **The analysis**, with the ``specbasis`` command line::

       specbasis condense --mass OUT/M.npz --stiffness OUT/K.npz --retain R1,R2,R3,R4 \\
           --band LO:HI --lines 400 --out OUT/reduced.npz --json --quiet
       specbasis basis OUT/plate_test.uff --json --quiet
       specbasis identify damping OUT/plate_test.uff --mass OUT/M_R.npy \\
           --stiffness OUT/K_R.npy --out OUT/C_identified.npy --json --quiet
       specbasis validate OUT/plate_test.uff --mass OUT/M_R.npy --stiffness OUT/K_R.npy \\
           --damping OUT/C_identified.npy --plot OUT/overlay.png --json --quiet

   (``M_R``, ``K_R`` are the reduced model's matrices, written from ``reduced.npz``.)

What to look at
---------------
- ``condense``: by default (``--method auto``) it judges every method by its band FRF error
  at the sensors and picks SEREP, which keeps the four modes of the band exactly (frequency
  errors ~1e-12), with a band FRF error of 5 % against 37 % for the paper's spectral method
  (``--method spectral``), whose reduced mass is not even positive definite on this plate:
  no damping can be identified on that model.
- ``basis``: rank 4, every sensor dynamical.
- ``identify damping``: the verdict ``model-error`` — the misfit is far above the noise
  and smooth: a 4-DOF model with the SEREP mass and stiffness cannot hold the full
  plate's damping exactly — and yet the identified C reproduces the test's FRFs as well
  as the true damping projected on the sensors does (the misfit of ``T^T C T``, printed
  beside it), which is the best a reduced model can do.
- ``validate``: the same misfit, FRF by FRF (``overlay.png``: the FRFs the misfit is
  largest on, measured against the identified model's).

Run::

    python examples/plate_test.py --out plate-output [--noise 0.01] [--seed 1]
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
from specbasis.examples import grid_frame, grid_frame_dof
from specbasis.io import read_matrix, write_matrix
from specbasis.io.model import read_model
from specbasis.report import write_json

# The shared helper that runs the command line lives beside this script. (The docs'
# gallery runs the scripts from this folder, without __file__.)
HERE = Path(globals().get("__file__", "_")).resolve().parent
sys.path.insert(0, str(HERE))
from _cli import command_folder, relative, run  # noqa: E402

NX, NY = 14, 14
SUPPORT = "clamped-edge"
#: The sensors: (column, row, component) of grid nodes where no mode of the band vanishes.
SENSORS = [(NX - 1, 3, "v"), (NX - 1, NY - 5, "u"), (NX // 2, NY // 3, "v"),
           (2 * NX // 3, 2 * NY // 3, "u")]
DAMPER = (NX // 2 + 1, NY - 1, "v")
LINES = 400


def plate():
    """(M, K, C, retained DOFs, band) of the simulated plate."""
    g = grid_frame(NX + 1, NY, support=SUPPORT, sparse=False)
    M, K = g.M, g.K
    wn = g.natural_frequencies()
    # Rayleigh damping ζ = 1 % at modes 1 and 4, and one discrete damper.
    a, b = np.linalg.solve([[1 / (2 * wn[0]), wn[0] / 2], [1 / (2 * wn[3]), wn[3] / 2]],
                           [0.01, 0.01])
    C = a * M + b * K
    d = grid_frame_dof(NX + 1, NY, DAMPER[0], DAMPER[1], DAMPER[2], SUPPORT)
    C[d, d] += 0.5
    r = [grid_frame_dof(NX + 1, NY, i + 1, j, c, SUPPORT) for i, j, c in SENSORS]
    band = (0.5 * wn[0], 0.5 * (wn[3] + wn[4]))
    return M, K, C, r, band


def main(argv=None) -> dict:
    """Run the example; return its key numbers (also written to ``summary.json``)."""
    parser = argparse.ArgumentParser(description="Simulated plate test: condense the FE "
                                     "model to the sensors, identify its damping.")
    parser.add_argument("--out", type=Path, default=Path("plate-output"),
                        help="folder for every file written (default: %(default)s)")
    parser.add_argument("--noise", type=float, default=0.01,
                        help="noise bound of add_noise (default: %(default)s)")
    parser.add_argument("--seed", type=int, default=1, help="noise seed (default: %(default)s)")
    args = parser.parse_args(argv)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    here = command_folder(out)  # where the commands run: they name OUT/... from there

    # ---- 1. the structure and the simulated test (Python API: data generation only)
    M, K, C, r, (lo, hi) = plate()
    w = np.linspace(lo, hi, LINES)
    H = sb.System(sp.csr_array(M), sp.csr_array(K), C=sp.csr_array(C)).frf(w, coordinates=r)
    labels = [f"{k + 1}:+Z" for k in range(len(r))]
    measured = sb.add_noise(H, args.noise, rng=args.seed)
    uff = write_frf(out / "plate_test.uff", FRFData(measured, w, "receptance", labels, labels),
                    binary=True)
    write_matrix(out / "M.npz", sp.csr_array(M))
    write_matrix(out / "K.npz", sp.csr_array(K))
    u, o = relative(uff, here), relative(out, here)
    print(f"Simulated plate: {M.shape[0]} DOFs, sensors at DOFs {r}; {LINES} lines over "
          f"{lo:.4g}-{hi:.4g} rad/s, noise {args.noise:g}; wrote {u}, M.npz, K.npz\n")

    # ---- 2. the command line
    cond = run(["condense", "--mass", f"{o}/M.npz", "--stiffness", f"{o}/K.npz",
                "--retain", ",".join(map(str, r)), "--band", f"{lo}:{hi}", "--lines", str(LINES),
                "--out", f"{o}/reduced.npz", "--json", "--quiet"], cwd=here)
    reduced = read_model(out / "reduced.npz")
    write_matrix(out / "M_R.npy", np.asarray(reduced.M))
    write_matrix(out / "K_R.npy", np.asarray(reduced.K))
    basis = run(["basis", u, "--json", "--quiet"], cwd=here)
    ident = run(["identify", "damping", u, "--mass", f"{o}/M_R.npy",
                 "--stiffness", f"{o}/K_R.npy", "--out", f"{o}/C_identified.npy",
                 "--json", "--quiet"], cwd=here)
    valid = run(["validate", u, "--mass", f"{o}/M_R.npy", "--stiffness", f"{o}/K_R.npy",
                 "--damping", f"{o}/C_identified.npy", "--plot", f"{o}/overlay.png",
                 "--json", "--quiet"], cwd=here)

    # ---- 3. against the truth: the full damping projected on the sensors (SEREP's T)
    _, psi = sla.eigh(K, M, subset_by_index=[0, len(r) - 1])
    T = psi @ np.linalg.inv(psi[r])
    projected = T.T @ C @ T
    Mr, Kr = np.asarray(reduced.M), np.asarray(reduced.K)
    C_id = np.asarray(read_matrix(out / "C_identified.npy"))

    def misfit(Cm):
        return float(np.linalg.norm(sb.System(Mr, Kr, C=Cm).frf(w) - measured)
                     / np.linalg.norm(measured))

    summary = {
        "dofs": int(M.shape[0]), "retained": r, "condense_method": cond["method"],
        "band_errors": cond["band_errors"], "dynamic_rank": basis["dynamic_rank"],
        "verdict": ident["verdict"], "estimator": ident["estimator"],
        "frf_error": ident["frf_error"], "validate_overall_error": valid["overall_error"],
        "identified_misfit": misfit(C_id), "projected_truth_misfit": misfit(projected),
        "C_projected": projected, "C_identified": C_id,
        "C_relative_error": float(np.linalg.norm(C_id - projected) / np.linalg.norm(projected)),
        "damping_ratios_identified": ident["damping_ratios"],
        "damping_ratios_projected": sb.System(Mr, Kr, C=projected).damped_modes()
        .damping_ratios,
        "commands": {"condense": cond, "basis": basis, "identify": ident, "validate": valid},
    }
    write_json(out / "summary.json", summary)
    ranked = sorted(cond["band_errors"].items(), key=lambda kv: kv[1])
    print(f"  condense: {cond['method']} (band FRF errors "
          f"{', '.join(f'{k} {v:.2g}' for k, v in ranked)}) to {len(r)} coordinates; "
          f"basis rank {basis['dynamic_rank']}")
    print(f"  identify: verdict {ident['verdict']} ({ident['estimator']})")
    print(f"  FRF misfit of the identified C {summary['identified_misfit']:.4g}, of the true "
          f"damping projected on the sensors {summary['projected_truth_misfit']:.4g}")
    print(f"  C against the projected truth: {summary['C_relative_error']:.3g}")
    print(f"Wrote every file into {o}/ (summary.json holds these numbers)")
    return summary


if __name__ == "__main__":
    main()
