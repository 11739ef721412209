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
  specbasis predict --model reduced.npz --add-mass 30:0.4 --add-spring 10-20:3e4 \\
      --band 5:400 --lines 400 --report predicted.html
"""


def _cmd_demo(args) -> int:
    from .paper_example import run_paper_example
    from .report import write_paper_example

    if not args.noise >= 0:
        raise SpecbasisError(f"--noise: must be a fraction >= 0 (0.05 for 5 %), got {args.noise}")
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


def refuse_overwriting_inputs(outputs: dict, inputs: dict) -> None:
    """Raise if an output path is one of the input files (``--out`` never overwrites an input)."""
    for out_opt, out in outputs.items():
        if out is None or not Path(out).exists():
            continue
        for in_opt, src in inputs.items():
            if src is not None and Path(src).exists() and Path(out).samefile(src):
                raise SpecbasisError(
                    f"{out_opt}: {str(out)!r} is the {in_opt} input file; choose another output "
                    "path (inputs are never overwritten)"
                )


def parse_indices(text: str, option: str = "--retain") -> list[int]:
    """``"3,5,10-12"`` -> ``[3, 5, 10, 11, 12]`` (zero-based coordinate indices)."""
    out: list[int] = []
    for part in filter(None, (p.strip() for p in text.split(","))):
        lo, sep, hi = part.partition("-")
        try:
            out.extend(range(int(lo), int(hi) + 1) if sep else [int(lo)])
        except ValueError:
            raise SpecbasisError(
                f"{option}: {part!r} is not an index or a range like 10-14"
            ) from None
    if not out:
        raise SpecbasisError(f"{option}: give at least one coordinate index")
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

    refuse_overwriting_inputs({"--out": args.out},
                              {"--mass": args.mass, "--stiffness": args.stiffness})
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


# Largest model whose every coordinate is plotted by default; larger ones plot the
# coordinates the modification touches.
_PREDICT_ALL_UP_TO = 6


def _cmd_predict(args) -> int:
    import io
    import warnings

    import numpy as np

    from ._atomic import atomic_path, write_text
    from .io.model import read_model, write_model
    from .modify import Modification, plot_prediction, predict_modification, prediction_html
    from .plots import save_figure

    mod = Modification.from_cli(
        add_mass=args.add_mass, add_spring=args.add_spring, ground_spring=args.ground_spring,
        add_damper=args.add_damper, ground_damper=args.ground_damper,
    )
    if mod.is_empty:
        raise SpecbasisError(
            "predict: no modification given; use --add-mass, --add-spring, --ground-spring, "
            "--add-damper or --ground-damper"
        )
    for option, path in (("--out", args.out), ("--save-model", args.save_model)):
        if path is not None and path.suffix.lower() != ".npz":
            raise SpecbasisError(f"{option}: the file must end in .npz, got {str(path)!r}")
    refuse_overwriting_inputs(
        {"--out": args.out, "--save-model": args.save_model, "--report": args.report,
         "--plot": args.plot},
        {"--model": args.model},
    )
    lo, hi = parse_band(args.band)
    if args.lines < 2:
        raise SpecbasisError(f"--lines: expected at least 2 frequency lines, got {args.lines}")
    scale = 2 * np.pi if args.hz else 1.0
    unit = "Hz" if args.hz else "rad/s"
    omega = np.linspace(lo, hi, args.lines) * scale
    model = read_model(args.model)
    if args.coordinates is not None:
        coords = parse_indices(args.coordinates, "--coordinates")
    elif model.n <= _PREDICT_ALL_UP_TO:
        coords = list(model.retained) if model.retained is not None else list(range(model.n))
    else:
        coords = list(mod.coordinates)
    kind = "condensed" if model.retained is not None else "full"
    print(f"model {args.model}: {model!r}")
    for line in mod.describe():
        print(f"  + {line}")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        H1, new = predict_modification(model, mod, omega, coordinates=coords,
                                       return_model=True)
        H0 = predict_modification(model, Modification(), omega, coordinates=coords)
        before = model.natural_frequencies() / scale
        after = new.natural_frequencies() / scale
    print(f"  {'mode':>4}  {'before (' + unit + ')':>16}  {'after':>14}  {'change':>9}")
    rows = [["mode", f"before ({unit})", f"after ({unit})", "change"]]
    for k in range(model.n):
        change = f"{(after[k] - before[k]) / before[k]:+9.2%}" if before[k] else ""
        mark = " *" if lo <= before[k] <= hi or lo <= after[k] <= hi else ""
        print(f"  {k + 1:>4}  {before[k]:16.6g}  {after[k]:14.6g}  {change:>9}{mark}")
        rows.append([k + 1, f"{before[k]:.6g}", f"{after[k]:.6g}", change.strip()])
    print(f"  (* in the band {lo:g}-{hi:g} {unit})")
    for c in caught:
        print(f"  warning ({c.category.__name__}): {c.message}", file=sys.stderr)

    written = []
    if args.plot is not None or args.report is not None:
        shown = list(range(min(len(coords), _PREDICT_ALL_UP_TO)))
        labels = [f"H[{coords[k]},{coords[k]}]" for k in shown]
        fig = plot_prediction(
            omega / scale, H0[:, shown, shown].T, H1[:, shown, shown].T, labels,
            natural_frequencies=(before, after), unit=unit,
            title=f"Predicted effect of the modification ({kind} model, n = {model.n})",
        )
        if args.plot is not None:
            written.append(save_figure(fig, args.plot))
        if args.report is not None:
            buf = io.BytesIO()
            fig.savefig(buf, format="png", dpi=130)
            summary = [f"model: {args.model} ({kind}, n = {model.n})",
                       *(f"modification: {line}" for line in mod.describe()),
                       f"band {lo:g}-{hi:g} {unit}, {args.lines} lines; driving-point "
                       "receptances, original dashed, modified solid"]
            page = prediction_html("specbasis predict", summary, rows, buf.getvalue())
            written.append(write_text(args.report, page))
    if args.out is not None:
        with atomic_path(args.out, suffix=".npz") as tmp:
            np.savez(tmp, omega=omega, coordinates=np.asarray(coords, dtype=np.int64),
                     H_original=H0, H_predicted=H1, natural_frequencies_before=before * scale,
                     natural_frequencies_after=after * scale)
        written.append(args.out)
    if args.save_model is not None:
        info = {"modification": mod.describe(), "source_model": str(args.model)}
        written.append(write_model(args.save_model, new, info=info))
    for path in written:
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
    parser.add_argument("--debug", action="store_true",
                        help="show the full traceback of an error instead of one line")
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
    from .identify import SINGLE_MEASUREMENT_WEIGHTINGS as WEIGHTINGS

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

    pred = sub.add_parser(
        "predict",
        help="predict the FRFs of a model after adding masses, springs or dampers",
        description="Apply a structural modification (point masses, springs, viscous "
        "dampers) to a model file (identified, condensed or full) and predict the "
        "receptances of the modified structure over a band. Prints the undamped natural "
        "frequencies before and after; writes overlay plots of the original and predicted "
        "FRFs. For a condensed model (one with retained coordinates) the coordinates are "
        "those of the full model and must be retained.",
        epilog="example:\n  specbasis predict --model reduced.npz --add-mass 78:0.1 "
        "--ground-spring 38:300 --band 1:150 --lines 400 --report out.html\n\n"
        "Entries: --add-mass I:M, --add-spring I-J:K (or I:K to ground), --ground-spring "
        "I:K, --add-damper I-J:C (or I:C), --ground-damper I:C; repeat an option or give "
        "several entries separated by commas. Coordinates are zero-based; negative spring "
        "or damper values soften or remove (refused if the model would become indefinite).",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    pred.add_argument("--model", required=True, type=Path,
                      help="model file (.npz from condense or specbasis.io.model)")
    pred.add_argument("--add-mass", action="append", default=[], metavar="I:M",
                      help="point mass M at coordinate I")
    pred.add_argument("--add-spring", action="append", default=[], metavar="I-J:K",
                      help="spring K between coordinates I and J (I:K: to the ground)")
    pred.add_argument("--ground-spring", action="append", default=[], metavar="I:K",
                      help="spring K from coordinate I to the ground")
    pred.add_argument("--add-damper", action="append", default=[], metavar="I-J:C",
                      help="viscous damper C between I and J (I:C: to the ground)")
    pred.add_argument("--ground-damper", action="append", default=[], metavar="I:C",
                      help="viscous damper C from coordinate I to the ground")
    pred.add_argument("--band", required=True, help="band W1:WF (rad/s, or Hz with --hz)")
    pred.add_argument("--hz", action="store_true", help="--band is in Hz")
    pred.add_argument("--lines", type=int, default=400, help="frequency lines (default 400)")
    pred.add_argument("--coordinates", default=None,
                      help="FRF coordinates, e.g. 3,5,10-12 (default: all of a model of up "
                      f"to {_PREDICT_ALL_UP_TO}, else the modified ones)")
    pred.add_argument("--plot", type=Path, default=None, help="overlay plot (.png, .pdf, .svg)")
    pred.add_argument("--report", type=Path, default=None,
                      help="self-contained HTML page with the frequencies and the plot")
    pred.add_argument("--out", type=Path, default=None,
                      help="predicted FRFs (.npz: omega, coordinates, H_original, H_predicted)")
    pred.add_argument("--save-model", type=Path, default=None,
                      help="the modified model (.npz model file)")
    pred.set_defaults(func=_cmd_predict)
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
        if args.debug:
            raise
        print(f"specbasis {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        if args.debug:
            raise
        print(f"specbasis {args.command}: cannot write output: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        # Outputs are written atomically: an interrupted run leaves the previous files.
        print(f"specbasis {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
