"""Band FRF of a 10^5-DOF sparse FE model at R = 20 coordinates: modal against exact sweep.

The receptance at the retained coordinates is what dynamic condensation needs
(``System.frf(omega, coordinates=retained)``, paper Eqs. 25-32). This measures, in
one run and per model variant:

- the modal sweep (``method="modal"``: modes up to 2x the top line plus Krylov
  blocks, Galerkin-reduced, error estimate below ``rtol = 1e-6``) over all lines;
- the exact sweep (``method="exact"``: one sparse LU of the complex impedance per
  line, pattern and fill-reducing ordering reused) on a subset of the lines —
  evenly spread ones plus those where the modal estimate is largest — its time
  scaled to all lines (said so in the output: the full exact sweep takes ~15 min);
- the largest relative error ``||H_f - H_f^exact||_F / ||H_f^exact||_F`` of the
  modal sweep over that subset, against its own estimate there;
- the peak resident memory of the process (``ru_maxrss``: SuperLU's buffers too).

Model: ``specbasis.examples.grid_frame(185, 185)`` (planar frame, 3 DOFs per
node: 102 120 DOFs clamped-edge, 102 675 free-free). Coordinates: ``u`` or ``v``
at a 5 x 4 array of nodes. Band: 400 lines from 0.05 w_top to w_top, w_top half
way between the 14th and 15th elastic natural frequencies (14 resonances in the
band; found with eigsh first, not part of the timings).

Variants: clamped-edge undamped; free-free undamped (three rigid-body modes,
singular K); clamped-edge viscous ``C = a M + b K`` (1 % at mid-band) plus four
dashpots to ground (non-proportional); free-free hysteretic ``D = 0.02 K`` plus
``0.2 K`` on a 10 x 10-node patch (non-proportional).

Targets (issue): modal >= 20x faster than exact, max relative error <= 1e-6,
peak memory < 4 GiB. Ratios are printed, never asserted.

Run: ``python benchmarks/bench_condense_speed.py [--nx 185] [--lines 400] [--exact-lines 12]
[--variants clamped,free,viscous,hysteretic] [--out benchmarks/results/condense_speed.md]``
"""

from __future__ import annotations

import argparse
import resource
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from specbasis.examples import grid_frame, grid_frame_dof
from specbasis.system import System

VARIANTS = {
    "clamped": ("clamped-edge", None),
    "free": ("free", None),
    "viscous": ("clamped-edge", "viscous"),
    "hysteretic": ("free", "hysteretic"),
}


def peak_rss_gib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20  # KiB on Linux


def band_top(system: System, n_rigid: int, k: int = 14) -> tuple[float, np.ndarray]:
    """Half way between the k-th and (k+1)-th elastic natural frequencies (rad/s)."""
    lam = spla.eigsh(sp.csc_array(system.K), k=n_rigid + k + 1, M=sp.csc_array(system.M),
                     sigma=-1e-2, which="LM", return_eigenvectors=False)
    wn = np.sqrt(np.clip(np.sort(lam), 0.0, None))[n_rigid:]
    return 0.5 * (wn[k - 1] + wn[k]), wn


def model(nx: int, variant: str):
    support, damping = VARIANTS[variant]
    base = grid_frame(nx, nx, support=support)
    i0 = 1 if support == "clamped-edge" else 0
    nodes = [(int(i), int(j)) for i in np.linspace(i0, nx - 1, 5).round()
             for j in np.linspace(0, nx - 1, 4).round()]
    coords = [grid_frame_dof(nx, nx, i, j, "uv"[k % 2], support=support)
              for k, (i, j) in enumerate(nodes)]
    top, wn = band_top(base, 3 if support == "free" else 0)
    M, K = base.M, base.K
    C = D = None
    n = base.n
    if damping == "viscous":
        mid = 0.5 * top
        zeta = 0.01
        C = zeta * mid * M + (zeta / mid) * K  # 1 % of critical at mid-band
        dash = [grid_frame_dof(nx, nx, i, j, "u", support=support)
                for i, j in ((nx // 3, nx // 3), (2 * nx // 3, nx // 4), (nx // 2, 3 * nx // 4),
                             (nx - 1, nx - 1))]
        C = C + sp.csr_array((np.full(4, 0.5), (dash, dash)), shape=(n, n))
    elif damping == "hysteretic":
        mask = np.zeros(n)
        for i in range(nx // 2, nx // 2 + 10):
            for j in range(nx // 2, nx // 2 + 10):
                for c in "uv":
                    mask[grid_frame_dof(nx, nx, i, j, c, support=support)] = 1.0
                mask[grid_frame_dof(nx, nx, i, j, "theta", support=support)] = 1.0
        P = sp.diags_array(mask)
        D = 0.02 * K + 0.2 * (P @ K @ P)
    return System(M, K, C=C, D=D), coords, top, wn


def run(nx: int, variant: str, n_lines: int, exact_lines: int):
    t0 = time.perf_counter()
    system, coords, top, wn = model(nx, variant)
    setup = time.perf_counter() - t0
    w = np.linspace(0.05 * top, top, n_lines)
    in_band = int(((wn >= w[0]) & (wn <= w[-1])).sum())
    print(f"\n== {variant}: n = {system.n} DOFs, R = {len(coords)}, {n_lines} lines "
          f"{w[0]:.4f}-{w[-1]:.4f} rad/s, {in_band} elastic modes in the band "
          f"(model + band set-up {setup:.1f} s)", flush=True)

    t = time.perf_counter()
    fast = system.frf_sweep(w, coordinates=coords, method="modal")
    t_fast = time.perf_counter() - t
    stages = ", ".join(f"{k} {v:.1f}" for k, v in fast.timings.items() if k != "total")
    print(f"modal sweep : {t_fast:7.1f} s ({stages} s); {fast.n_modes} modes, basis "
          f"{fast.basis_size}, estimated max error {fast.error_estimate:.2e}", flush=True)

    spread = np.linspace(0, n_lines - 1, exact_lines).round().astype(int)
    worst = np.argsort(fast.line_errors)[-4:]
    sub = np.unique(np.concatenate([spread, worst]))
    t = time.perf_counter()
    exact = system.frf_sweep(w[sub], coordinates=coords, method="exact")
    t_sub = time.perf_counter() - t
    t_exact = t_sub / sub.size * n_lines
    err = np.linalg.norm(fast.H[sub] - exact.H, axis=(1, 2)) / np.linalg.norm(exact.H,
                                                                             axis=(1, 2))
    est = fast.line_errors[sub]
    print(f"exact sweep : {t_sub:7.1f} s on {sub.size} of the {n_lines} lines "
          f"({t_sub / sub.size:.2f} s/line) -> {t_exact:.0f} s scaled to all {n_lines} lines "
          "(subset timed, not the full sweep)", flush=True)
    ratio = t_exact / t_fast
    print(f"speed-up    : {ratio:7.1f} x  (target >= 20 x: {'met' if ratio >= 20 else 'NOT met'})")
    print(f"max rel err : {err.max():.2e} on the subset (target <= 1e-6: "
          f"{'met' if err.max() <= 1e-6 else 'NOT met'}); estimate there {est.max():.2e}, "
          f"estimate / error at the worst line {est[err.argmax()] / err.max():.2g}")
    print(f"peak memory : {peak_rss_gib():.2f} GiB so far (target < 4 GiB)", flush=True)
    return {
        "variant": variant, "n": system.n, "modes_in_band": in_band, "t_fast": t_fast,
        "t_exact": t_exact, "lines_exact": sub.size, "ratio": ratio, "err": err.max(),
        "est": fast.error_estimate, "n_modes": fast.n_modes, "basis": fast.basis_size,
        "rss": peak_rss_gib(),
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nx", type=int, default=185)
    parser.add_argument("--lines", type=int, default=400)
    parser.add_argument("--exact-lines", type=int, default=12)
    parser.add_argument("--variants", default=",".join(VARIANTS))
    parser.add_argument("--out", type=Path, default=None,
                        help="also write the table as markdown to this file")
    args = parser.parse_args(argv)
    try:
        import threadpoolctl  # noqa: F401

        blas = "SuperLU runs with one BLAS thread (threadpoolctl installed)"
    except ImportError:
        blas = "threadpoolctl not installed: SuperLU runs with OpenBLAS' default threads"
    print(blas)
    rows = [run(args.nx, v, args.lines, args.exact_lines) for v in args.variants.split(",")]
    head = ("| variant | DOFs | modes in band | modal (s) | exact, scaled (s) | speed-up | "
            "max rel. error | estimate | modes / basis | peak RSS (GiB) |")
    lines = [head, "|" + "---|" * 10]
    for r in rows:
        lines.append(
            f"| {r['variant']} | {r['n']} | {r['modes_in_band']} | {r['t_fast']:.1f} | "
            f"{r['t_exact']:.0f} ({r['lines_exact']} lines timed) | {r['ratio']:.0f}x | "
            f"{r['err']:.1e} | {r['est']:.1e} | {r['n_modes']} / {r['basis']} | "
            f"{r['rss']:.2f} |"
        )
    table = "\n".join(lines)
    print("\n" + table)
    if args.out is not None:
        args.out.write_text(
            f"# Modal vs exact band FRF sweep ({args.lines} lines, R = 20)\n\n"
            "Written by `benchmarks/bench_condense_speed.py`; exact times are measured on "
            "the stated number of lines and scaled.\n\n" + table + "\n"
        )


if __name__ == "__main__":
    main()
