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
