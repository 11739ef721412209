"""The ``specbasis`` command line: thin glue over the public API.

Exit codes: 0 success, 1 unexpected failure, 2 bad usage or input.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .errors import SpecbasisError

EXAMPLES = """\
examples:
  specbasis demo                      reproduce the paper's example into ./specbasis-demo
  specbasis demo --out results --seed 7
  specbasis condense --mass M.mtx --stiffness K.mtx --retain 10,20,30-33 \\
      --band 5:400 --lines 400 --method spectral --out reduced.npz
"""


def _cmd_demo(args) -> int:
    from .paper_example import run_paper_example
    from .report import write_paper_example

    t0 = time.perf_counter()
    example = run_paper_example(seed=args.seed, noise=args.noise)
    results = write_paper_example(example, args.out)
    r = results
    print("Fabunmi (1988) numerical example: 3 masses, hysteretic damping")
    print(
        f"  {r['n_frequency_lines']} lines in {r['band_rad_s'][0]}-{r['band_rad_s'][1]} rad/s, "
        f"noise up to {100 * r['noise_level']:.0f} % (seed {r['seed']})"
    )
    wn = ", ".join(f"{v:.3f}" for v in r["natural_frequencies_rad_s"])
    print(f"  natural frequencies      : {wn} rad/s ({r['resonances_in_band']} in band)")
    res = ", ".join(f"{v:.3g}" for v in r["basis_residuals"])
    print(f"  basis residuals          : {res}")
    print(
        f"  noise level (estimated)  : {r['noise_estimated']:.3g}  "
        f"-> threshold {r['rank_threshold']:.3g}"
    )
    print(
        f"  dynamical rank           : {r['dynamic_rank']} (paper: 2), "
        f"numerical rank {r['numerical_rank']}"
    )
    print(f"  Moore-Penrose max error  : {r['moore_penrose_max_error']:.2g}")
    pb = r["identification"]["paper_band"]
    print(
        f"  3-DOF K+iD in the band   : rank {pb['dynamic_rank']} < R {pb['model_order_R']}, "
        f"non-unique; D error {100 * pb['damping_relative_error']:.0f} %"
    )
    print(f"  wrote {args.out}/: " + ", ".join(Path(p).name for p in r["files"].values()))
    print(f"  ({time.perf_counter() - t0:.1f} s)")
    return 0


def parse_indices(text: str) -> list[int]:
    """``"3,5,10-12"`` -> ``[3, 5, 10, 11, 12]`` (zero-based coordinate indices)."""
    out: list[int] = []
    for part in filter(None, (p.strip() for p in text.split(","))):
        lo, sep, hi = part.partition("-")
        try:
            out.extend(range(int(lo), int(hi) + 1) if sep else [int(lo)])
        except ValueError:
            raise SpecbasisError(
                f"--retain: {part!r} is not an index or a range like 10-14"
            ) from None
    if not out:
        raise SpecbasisError("--retain: give at least one coordinate index")
    return out


def parse_band(text: str) -> tuple[float, float]:
    """``"W1:WF"`` -> ``(W1, WF)`` with 0 < W1 < WF."""
    try:
        lo, hi = (float(v) for v in text.split(":"))
    except ValueError:
        raise SpecbasisError(f"--band: expected W1:WF (two numbers), got {text!r}") from None
    if not 0 < lo < hi:
        raise SpecbasisError(f"--band: expected 0 < W1 < WF, got {lo:g}:{hi:g}")
    return lo, hi


def _cmd_condense(args) -> int:
    import warnings

    import numpy as np

    from .condense import condense
    from .io import read_matrix
    from .io.model import write_model

    retained = parse_indices(args.retain)
    lo, hi = parse_band(args.band)
    scale = 2 * np.pi if args.hz else 1.0
    omega = np.linspace(lo, hi, args.lines) * scale
    t0 = time.perf_counter()
    M = read_matrix(args.mass)
    K = read_matrix(args.stiffness)
    kind = "sparse" if hasattr(K, "tocsr") else "dense"
    print(f"full model: L = {K.shape[0]} coordinates ({kind}), "
          f"read in {time.perf_counter() - t0:.1f} s")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        reduced, info = condense(
            M, K, retained, omega, method=args.method, load_cases=args.load_cases,
            weighting=args.weighting, n_modes=args.n_modes, frequency=args.frequency,
            shift=args.shift, return_info=True,
        )
    unit = "Hz" if args.hz else "rad/s"
    print(f"condensed to R = {info['R']} coordinates by {args.method!r} over "
          f"{lo:g}-{hi:g} {unit}, {args.lines} lines ({time.perf_counter() - t0:.1f} s)")
    if "dynamic_rank" in info:
        res = ", ".join(f"{v:.3g}" for v in info["basis_residuals"])
        print(f"  spectral basis of X_R: dynamical rank {info['dynamic_rank']}, residuals {res}")
    print(f"  modes of the full model at or below the band top: {info['modes_below_band_top']}")
    full = np.asarray(info["full_natural_frequencies"]) / scale
    red = np.asarray(info["reduced_natural_frequencies"]) / scale
    print(f"  {'mode':>4}  {'full (' + unit + ')':>14}  {'reduced':>14}  {'error':>9}")
    for k in range(max(full.size, min(red.size, full.size + 2))):
        f = f"{full[k]:14.6g}" if k < full.size else " " * 14
        r = f"{red[k]:14.6g}" if k < red.size else " " * 14
        both = k < min(full.size, red.size) and full[k]
        e = f"{(red[k] - full[k]) / full[k]:9.2e}" if both else ""
        print(f"  {k + 1:>4}  {f}  {r}  {e}")
    for c in caught:
        print(f"  warning ({c.category.__name__}): {c.message}", file=sys.stderr)
    path = write_model(args.out, reduced, info=info)
    print(f"wrote {path}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="specbasis",
        description="Structural dynamic identification by spectral basis theory "
        "(Fabunmi, AIAA J. 1988).",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    from . import __version__

    parser.add_argument("--version", action="version", version=f"specbasis {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    demo = sub.add_parser(
        "demo",
        help="reproduce the paper's numerical example (Figs. 2 and 3)",
        description="Reproduce the paper's numerical example: the six mobilities of the "
        "3-mass system with 5 %% noise, their spectral basis and dynamical rank. Writes "
        "fig2_mobilities.png, fig3_basis.png, results.json and report.md.",
        epilog="example:\n  specbasis demo --out results --seed 7",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    demo.add_argument("--out", type=Path, default=Path("specbasis-demo"),
                      help="output folder (default: %(default)s)")
    demo.add_argument("--seed", type=int, default=0, help="noise seed (default: %(default)s)")
    demo.add_argument("--noise", type=float, default=0.05,
                      help="noise level, errors up to this fraction (default: %(default)s)")
    demo.set_defaults(func=_cmd_demo)

    from .condense import LOAD_CASES, METHODS
    from .identify import WEIGHTINGS

    cond = sub.add_parser(
        "condense",
        help="reduce a large FE model to retained coordinates over a band",
        description="Reduce the mass and stiffness matrices of a large model to the retained "
        "coordinates so that the reduced model matches the response there over a band "
        "(paper, Eqs. 25-32), or by a baseline method. Prints the spectral-basis diagnostics "
        "and the reduced natural frequencies beside the full model's in the band.",
        epilog="example:\n  specbasis condense --mass M.mtx --stiffness K.mtx --retain 0,6,12 "
        "--band 1:300 --lines 400 --out reduced.npz\n\nMatrices: .npz .npy .mtx .mat .csv; "
        "indices are zero-based.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    cond.add_argument("--mass", required=True, type=Path, help="mass matrix file (M_L)")
    cond.add_argument("--stiffness", required=True, type=Path, help="stiffness matrix file (K_L)")
    cond.add_argument("--retain", required=True,
                      help="retained coordinates, zero-based: e.g. 3,5,10-14")
    cond.add_argument("--band", required=True, help="band W1:WF (rad/s, or Hz with --hz)")
    cond.add_argument("--hz", action="store_true", help="--band is in Hz")
    cond.add_argument("--lines", type=int, default=400, help="frequency lines (default 400)")
    cond.add_argument("--method", choices=METHODS, default="spectral")
    cond.add_argument("--load-cases", choices=LOAD_CASES, default="per-coordinate")
    cond.add_argument("--weighting", choices=WEIGHTINGS, default="none")
    cond.add_argument("--n-modes", type=int, default=None, help="SEREP: number of modes")
    cond.add_argument("--frequency", type=float, default=None,
                      help="Kidder: frequency of exactness, rad/s")
    cond.add_argument("--shift", type=float, default=0.0,
                      help="static reductions use K + shift*M (free-free models)")
    cond.add_argument("--out", type=Path, default=Path("reduced.npz"),
                      help="reduced model file (.npz or .mat; default %(default)s)")
    cond.set_defaults(func=_cmd_condense)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        return args.func(args)
    except SpecbasisError as exc:
        print(f"specbasis {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"specbasis {args.command}: cannot write output: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
