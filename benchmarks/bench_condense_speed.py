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

``--suite condense`` times whole condensations instead (``condense(..., method=...)``, 400
lines, R = 6 translations v at the middle and the far edge, band 0.05 w_top .. w_top with
w_top half way between the 6th and 7th elastic natural frequencies) on plane frames of
4.1e3 (clamped-edge and free-free), 1.3e4 and 1.0e5 DOFs: the spectral method against SEREP
measured in the same run, before (X_R by the sweep's own automatic choice: exact solves, a
complex LU per line, below 5000 DOFs; ``frf_method="exact"`` here; not run on the larger
models, where the sweep took the modal path already) and after (the fast modal sweep in
real arithmetic), with Guyan and IRS beside them, and every method's band FRF error at the
retained coordinates (both models with ``D = 0.02 K``; the full model's FRFs by one modal
sweep). Target (issue 14): spectral within 5x the time of SEREP on plates of 4000 DOFs and
more. Writes ``benchmarks/results/condense_spectral_speed.md``.

Run: ``python benchmarks/bench_condense_speed.py --suite condense [--sizes 38,66,185]``
"""

from __future__ import annotations

import argparse
import os
import resource
import time
import warnings
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from _timing import best_time
from specbasis.banderror import BAND_LOSS_FACTOR, band_frf_error
from specbasis.condense import condense
from specbasis.examples import grid_frame, grid_frame_dof
from specbasis.reductions import Partition, full_frf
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


def condense_case(nx: int, support: str, n_lines: int, R: int = 6) -> dict:
    """Time condense() per method on one plane frame; band FRF errors of each result."""
    ny = nx - 1  # a square free frame has repeated modes (a band top could hit one)
    g = grid_frame(nx, ny, support=support)
    n_rigid = 3 if support == "free" else 0
    lam = spla.eigsh(sp.csc_array(g.K), k=n_rigid + R + 1, M=sp.csc_array(g.M), sigma=-1e-2,
                     which="LM", return_eigenvectors=False)
    wn = np.sqrt(np.clip(np.sort(lam), 0.0, None))[n_rigid:]
    top = 0.5 * (wn[R - 1] + wn[R])
    w = np.linspace(0.05 * top, top, n_lines)
    # v at three nodes across the middle and three across the far edge: of the layouts
    # tried (mixed u/v, the far edge alone), the one every method condenses best.
    spots = [(i, j) for i in (nx // 2, nx - 1) for j in (0, ny // 2, ny - 1)]
    r = [grid_frame_dof(nx, ny, i, j, "v", support=support) for i, j in spots[:R]]
    print(f"\n== {support} frame {nx} x {ny}: {g.n} DOFs, R = {R}, {n_lines} lines "
          f"{w[0]:.4f}-{w[-1]:.4f} rad/s ({R} elastic modes in the band)", flush=True)
    runs = {"serep": dict(method="serep"), "spectral": dict(method="spectral"),
            "guyan": dict(method="guyan"), "irs": dict(method="irs")}
    if g.n < 5000:  # before: the sweep's automatic choice was the exact path here
        runs["spectral, before"] = dict(method="spectral", frf_method="exact")
    repeat = 2 if g.n < 20000 else 1
    row = {"support": support, "n": g.n, "times": {}, "errors": {}}
    part = Partition(g.M, g.K, r)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        H_ref = full_frf(part, w, loss_factor=BAND_LOSS_FACTOR, rtol=1e-6)[0]
    print(f"reference FRFs (D = {BAND_LOSS_FACTOR} K, modal sweep): "
          f"{time.perf_counter() - t0:.1f} s", flush=True)
    for name, opts in runs.items():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            t, red = best_time(lambda opts=opts: condense(g.M, g.K, r, w, band_error=False,
                                                          **opts), repeat)
        err = band_frf_error(H_ref, red.M, red.K, w)
        row["times"][name], row["errors"][name] = t, err
        print(f"{name:>17}: {t:7.2f} s  ({t / row['times']['serep']:6.1f} x SEREP); band FRF "
              f"error {err.overall:.2e}, worst driving point {err.driving_points.max():.2e}",
              flush=True)
    return row


def condense_suite(args) -> None:
    sizes = [int(v) for v in args.sizes.split(",")]
    cases = [(sizes[0], "clamped-edge"), (sizes[0], "free")] + [(nx, "clamped-edge")
                                                               for nx in sizes[1:]]
    rows = [condense_case(nx, support, args.lines) for nx, support in cases]
    head = ("| frame | DOFs | SEREP (s) | spectral (s) | spectral / SEREP | before: spectral "
            "/ SEREP | Guyan / SEREP | IRS / SEREP | band FRF error: SEREP, spectral, Guyan, "
            "IRS | worst driving point: SEREP, spectral, Guyan, IRS |")
    lines = [head, "|" + "---|" * 10]
    for r in rows:
        t, e = r["times"], r["errors"]
        before = (f"{t['spectral, before'] / t['serep']:.0f}x" if "spectral, before" in t
                  else "(modal already)")
        order = ("serep", "spectral", "guyan", "irs")
        lines.append(
            f"| {r['support']} | {r['n']} | {t['serep']:.2f} | {t['spectral']:.2f} | "
            f"{t['spectral'] / t['serep']:.1f}x | {before} | {t['guyan'] / t['serep']:.1f}x | "
            f"{t['irs'] / t['serep']:.1f}x | "
            + ", ".join(f"{e[m].overall:.1e}" for m in order) + " | "
            + ", ".join(f"{e[m].driving_points.max():.1e}" for m in order) + " |"
        )
    table = "\n".join(lines)
    print("\n" + table)
    out = args.out or Path(__file__).parent / "results" / "condense_spectral_speed.md"
    out.write_text(
        f"# Spectral condensation against SEREP ({args.lines} lines, R = 6)\n\n"
        "Written by `benchmarks/bench_condense_speed.py --suite condense`: whole `condense` "
        "calls (band errors not included in the times), best of 2 below 2e4 DOFs; ratios "
        "against SEREP measured in the same run. Before: X_R by exact solves (a complex LU "
        "per line), the sweep's automatic choice below 5000 DOFs. Band FRF errors at the "
        "retained coordinates with D = 0.02 K added to both models. "
        f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}.\n\n"
        + table + "\n"
    )


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite", choices=("sweep", "condense"), default="sweep")
    parser.add_argument("--nx", type=int, default=185)
    parser.add_argument("--sizes", default="38,66,185",
                        help="--suite condense: frame sizes nx (first also free-free)")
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
    if args.suite == "condense":
        condense_suite(args)
        return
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
