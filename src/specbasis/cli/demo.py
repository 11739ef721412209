"""``specbasis demo``: the paper's numerical example end to end."""

from __future__ import annotations

import time
from pathlib import Path

from ..errors import SpecbasisError
from .common import HELP_FORMATTER, Output, add_output_options, check_fraction, check_outputs


def run(args) -> int:
    from ..paper_example import run_paper_example
    from ..report import write_paper_example

    if not args.noise >= 0:
        raise SpecbasisError(f"--noise: must be a fraction >= 0 (0.05 for 5 %), got {args.noise}")
    check_fraction("--noise", args.noise, "0.05 for 5 %")
    if args.seed < 0:
        # numpy seeds are non-negative integers (SeedSequence refuses others).
        raise SpecbasisError(f"--seed: expected an integer >= 0, got {args.seed}")
    if args.out.exists() and not args.out.is_dir():
        raise SpecbasisError(f"--out: {str(args.out)!r} is a file; --out names a folder")
    check_outputs({"--report": (args.report, "html")}, {})
    out = Output(args)
    t0 = time.perf_counter()
    out.stage("the paper's example: its mobilities, spectral bases and Eq. (22)")
    example = run_paper_example(seed=args.seed, noise=args.noise)
    out.stage(f"writing Figs. 2 and 3 and the results into {args.out}/", total=2,
              unit="figures")
    results = write_paper_example(example, args.out)
    r = results
    out.say("Fabunmi (1988) numerical example: 3 masses, hysteretic damping")
    out.say(
        f"  {r['n_frequency_lines']} lines in {r['band_rad_s'][0]}-{r['band_rad_s'][1]} rad/s, "
        f"noise up to {100 * r['noise_level']:.0f} % (seed {r['seed']})"
    )
    wn = ", ".join(f"{v:.3f}" for v in r["natural_frequencies_rad_s"])
    out.say(f"  natural frequencies      : {wn} rad/s ({r['resonances_in_band']} in band)")
    res = ", ".join(f"{v:.3g}" for v in r["basis_residuals"])
    out.say(f"  basis residuals          : {res}")
    out.say(
        f"  noise level (estimated)  : {r['noise_estimated']:.3g}  "
        f"-> threshold {r['rank_threshold']:.3g}"
    )
    out.say(
        f"  dynamical rank           : {r['dynamic_rank']} (paper: 2), "
        f"numerical rank {r['numerical_rank']}"
    )
    margins = ", ".join(f"{m:.2g}" for m in r["joint_margins"][:4])
    out.say(
        f"  joint rank test          : {r['dynamic_rank_joint']} (whitened singular values / "
        f"noise edge: {margins}, ...)"
        + (f"; beyond the {r['resonances_in_band']} resonances: the quasi-static term of "
           "the mode(s) above the band" if r["dynamic_rank_joint"] > r["resonances_in_band"]
           else "")
    )
    out.say(f"  Moore-Penrose max error  : {r['moore_penrose_max_error']:.2g}")
    pb = r["identification"]["paper_band"]
    unique = "non-unique" if pb["dynamic_rank"] < pb["model_order_R"] else "unique"
    out.say(
        f"  3-DOF K+iD in the band   : rank {pb['dynamic_rank']} of R {pb['model_order_R']} "
        f"by the paper's test, {unique}; joint test {pb['dynamic_rank_joint']} (weakest "
        f"{pb['joint_weakest_margin']:.2g} x the noise edge); paper's estimator: D error "
        f"{100 * pb['damping_relative_error']:.0f} %"
    )
    out.say(f"  wrote {args.out}/: " + ", ".join(Path(p).name for p in r["files"].values()))
    if args.report is not None:
        from .reports import demo_report

        out.report_stage(args.report)
        r["files"]["html"] = str(demo_report(example, r).write(args.report))
        out.say(f"  wrote {args.report}")
    out.say(f"  ({time.perf_counter() - t0:.1f} s)")
    out.result(r)
    return 0


def add_parser(sub):
    demo = sub.add_parser(
        "demo",
        help="reproduce the paper's numerical example (Figs. 2 and 3)",
        description="Reproduce the paper's numerical example: the six mobilities of the "
        "3-mass system with 5 % noise, their spectral basis and dynamical rank. Writes "
        "fig2_mobilities.png, fig3_basis.png, results.json and report.md.",
        epilog="example:\n  specbasis demo --out results --seed 7",
        formatter_class=HELP_FORMATTER,
    )
    demo.add_argument("--out", type=Path, default=Path("specbasis-demo"),
                      help="output folder (default: %(default)s)")
    demo.add_argument("--seed", type=int, default=0, help="noise seed (default: %(default)s)")
    demo.add_argument("--noise", type=float, default=0.05,
                      help="noise level, errors up to this fraction (default: %(default)s)")
    add_output_options(demo)
    demo.set_defaults(func=run)
    return demo
