"""``specbasis condense``: reduce a large FE model to retained coordinates over a band."""

from __future__ import annotations

import time
from pathlib import Path

from ..errors import SpecbasisError
from .common import (
    HELP_FORMATTER,
    Output,
    add_output_options,
    catching_warnings,
    check_lines,
    check_model_orders,
    check_outputs,
    matrix_names,
    matrix_path,
    naming,
    parse_band,
    read_matrix_argument,
    reading,
    resolve,
)

#: Where the reduced model goes without --out.
DEFAULT_OUT = "reduced.npz"


def _check_method_options(args) -> None:
    """Options of one method are refused with another (a silent no-op misleads)."""
    for option, value, method in (("--n-modes", args.n_modes, "serep"),
                                  ("--frequency", args.frequency, "kidder")):
        if value is not None and args.method not in (method, "auto"):
            raise SpecbasisError(
                f"{option}: only used by --method {method} (or auto), not {args.method!r}"
            )


def _label(labels, i) -> str:
    return f"{i} ({labels[i]})" if labels is not None else str(i)


def _print_band_errors(out, info, labels, auto: bool) -> None:
    """The band FRF error beside the frequency errors: overall, worst driving point, and
    with --method auto every method's, which was picked and why."""
    if "band_error" not in info:
        return
    dp = info["driving_point_errors"]
    out.say(f"  band FRF error at the retained coordinates (loss factor "
            f"{info['loss_factor']:g} added to both models): {info['band_error']:.3g} "
            f"overall; worst driving point {max(dp):.3g} at coordinate "
            f"{_label(labels, info['worst_driving_point'])}")
    if not auto:
        return
    ranked = sorted(info.get("band_errors", {}).items(), key=lambda kv: kv[1])
    out.say("  band FRF error by method: " + ", ".join(f"{k} {v:.3g}" for k, v in ranked))
    for name, why in info.get("skipped_methods", {}).items():
        out.say(f"  {name}: {why}")
    for name, why in info.get("failed_methods", {}).items():
        out.say(f"  {name}: not used ({why[:160]}{'...' if len(why) > 160 else ''})")
    out.say(f"  picked {info['method']!r}: {_why(ranked)}")


def _why(ranked) -> str:
    """Why --method auto picked the first of the methods ranked by band FRF error."""
    if len(ranked) == 1:
        return "the only method that condenses this model"
    (_, e0), (second, e1) = ranked[0], ranked[1]
    if e1 > 1.01 * e0:
        how = (f"the next, {second}, has {e1 / e0:.3g} times as much" if e0 > 0
               else f"the next, {second}, has {e1:.3g}")
    else:
        how = f"{second} is within 1 %, as good"
    return (f"the least band FRF error of the {len(ranked)} methods judged ({how}); "
            "choose another with --method")


def run(args) -> int:
    import numpy as np

    from ..condense import condense
    from ..io.model import write_model

    if args.out is None:
        # The default name may hold an earlier result: replacing it unasked would lose it.
        args.out = Path(DEFAULT_OUT)
        if args.out.exists() and not args.force:
            raise SpecbasisError(
                f"--out: not given, and the default {DEFAULT_OUT} exists in this folder; give "
                "--out FILE for the new model, or --force to overwrite it")
    # A FILE:NAME argument names its file, so outputs are still kept off it.
    check_outputs({"--out": (args.out, "model"), "--report": (args.report, "html")},
                  {"--mass": matrix_path(args.mass)[0],
                   "--stiffness": matrix_path(args.stiffness)[0]})
    _check_method_options(args)
    lo, hi = parse_band(args.band)
    check_lines(args.lines, 32, "frequencies")
    scale = 2 * np.pi if args.hz else 1.0
    out = Output(args)
    t0 = time.perf_counter()
    out.stage(f"reading {args.mass} and {args.stiffness}")
    with reading("--mass"):
        M = read_matrix_argument(args.mass)
    with reading("--stiffness"):
        K, labels = read_matrix_argument(args.stiffness, with_labels=True)
    check_model_orders({"--mass": (args.mass, M), "--stiffness": (args.stiffness, K)})
    retained = resolve(args.retain, labels, K.shape[0], "--retain")
    # The spectral method's X_R and the band FRFs of the full and the reduced model: a few
    # complex R x R blocks per line.
    check_lines(args.lines, 32 + 16 * 4 * len(retained) ** 2,
                f"{len(retained)} x {len(retained)} complex responses (R = {len(retained)})")
    omega = np.linspace(lo, hi, args.lines) * scale
    if args.n_modes is not None and args.n_modes != len(retained):
        # Fewer modes than coordinates make T of rank n_modes: M_R and K_R singular, no
        # model to predict FRFs with; more cannot be fitted by R coordinates.
        raise SpecbasisError(
            f"--n-modes: SEREP here keeps as many modes as retained coordinates, R = "
            f"{len(retained)} (fewer give singular reduced matrices), got {args.n_modes}"
        )
    kind = "sparse" if hasattr(K, "tocsr") else "dense"
    out.say(f"full model: L = {K.shape[0]} coordinates ({kind}), "
            f"read in {time.perf_counter() - t0:.1f} s")
    out.stage(f"condensing to {len(retained)} coordinates by {args.method!r}"
              + (" (each method judged by its band FRF error)" if args.method == "auto"
                 else ""))
    # The library names its arguments ("K: must be symmetric"): here, the options and files.
    names = {**matrix_names({"M": ("--mass", args.mass), "K": ("--stiffness", args.stiffness)}),
             "omega": "--band", "frequency": "--frequency", "shift": "--shift"}
    with catching_warnings() as caught, out.silenced(), naming(names):
        condensation = condense(
            M, K, retained, omega, method=args.method, load_cases=args.load_cases,
            weighting=args.weighting, n_modes=args.n_modes,
            frequency=None if args.frequency is None else args.frequency * scale,
            shift=args.shift, labels=labels, band_error=True, full_output=True,
        )
    reduced, info = condensation.model, condensation.as_dict()
    unit = "Hz" if args.hz else "rad/s"
    how = (f"{info['method']!r} (chosen by --method auto, the default)" if args.method == "auto"
           else repr(info["method"]))
    out.say(f"condensed to R = {info['R']} coordinates by {how} over "
            f"{lo:g}-{hi:g} {unit}, {args.lines} lines ({time.perf_counter() - t0:.1f} s)")
    if "constrained_dofs" in info:
        out.say("  constrained (decoupled motions without stiffness, AUTOSPC): DOFs "
                + ", ".join(_label(labels, i) for i in info["constrained_dofs"]))
    if info.get("serep_skipped"):
        out.say(f"  SEREP kept modes {info['serep_modes']}, skipped {info['serep_skipped']} "
                "(not seen at the retained coordinates)")
    if "dynamic_rank" in info:
        res = ", ".join(f"{v:.3g}" for v in info["basis_residuals"])
        out.say(f"  spectral basis of X_R: dynamical rank {info['dynamic_rank']}, "
                f"residuals {res}")
    out.say(f"  modes of the full model at or below the band top: "
            f"{info['modes_below_band_top']}")
    full = np.asarray(info["full_natural_frequencies"]) / scale
    red = np.asarray(info["reduced_natural_frequencies"]) / scale
    out.say(f"  {'mode':>4}  {'full (' + unit + ')':>14}  {'reduced':>14}  {'error':>9}")
    for k in range(max(full.size, min(red.size, full.size + 2))):
        f = f"{full[k]:14.6g}" if k < full.size else " " * 14
        r = f"{red[k]:14.6g}" if k < red.size else " " * 14
        both = k < min(full.size, red.size) and full[k]
        e = f"{(red[k] - full[k]) / full[k]:9.2e}" if both else ""
        out.say(f"  {k + 1:>4}  {f}  {r}  {e}")
    _print_band_errors(out, info, labels, auto=args.method == "auto")
    out.warn(caught)
    retained_labels = [labels[i] for i in retained] if labels is not None else None
    if labels is not None and "worst_driving_point" in info:
        info["worst_driving_point_label"] = labels[info["worst_driving_point"]]
    out.stage(f"writing {args.out}")
    files = {"out": str(write_model(args.out, reduced, info=info, labels=retained_labels))}
    result = {
        "mass": str(args.mass), "stiffness": str(args.stiffness), "L": int(K.shape[0]),
        "sparse": kind == "sparse", "requested_method": args.method, "retained": retained,
        "retained_labels": retained_labels, "band": [lo, hi], "band_unit": unit,
        "n_lines": args.lines, **info, "M_R": reduced.M, "K_R": reduced.K,
        "warnings": out.warnings,
    }
    if args.report is not None:
        from ..system import System
        from .reports import condense_report

        # The overlay needs the full model's FRFs; a few hundred lines show the band.
        w = omega[:: max(1, omega.size // 300)]
        out.stage(f"full and reduced FRFs at {w.size} lines for the report")
        with catching_warnings() as more, out.silenced():
            result["full_frf"] = System(M, K).frf(w, coordinates=retained)
            result["reduced_frf"] = reduced.frf(w)
        out.warn(more)
        out.report_stage(args.report)
        page = condense_report(result, reduced, w / scale, unit)
        del result["full_frf"], result["reduced_frf"]
        files["report"] = str(page.write(args.report))
    return out.finish(result, files)


def add_parser(sub):
    from .._choices import LOAD_CASES, METHOD_CHOICES
    from .._choices import SINGLE_MEASUREMENT_WEIGHTINGS as WEIGHTINGS

    cond = sub.add_parser(
        "condense",
        help="reduce a large FE model to retained coordinates over a band",
        description="Reduce the mass and stiffness matrices of a large model to the retained "
        "coordinates so that the reduced model matches the response there over a band: by "
        "default with the method (the paper's spectral condensation, Eqs. 25-32, or a "
        "baseline) whose band FRF error at the retained coordinates is least, or by the "
        "method named. Prints the reduced natural frequencies beside the full model's in the "
        "band, the band FRF error (overall and the worst driving point), every method's "
        "with --method auto and which it picked, and the spectral-basis diagnostics of the "
        "spectral method.",
        epilog="example:\n  specbasis condense --mass M.mtx --stiffness K.mtx --retain 0,6,12 "
        "--band 1:300 --lines 400 --out reduced.npz\n\nMatrices: .npz .npy .mtx .mat .csv; "
        "indices are zero-based.",
        formatter_class=HELP_FORMATTER,
    )
    cond.add_argument("--mass", required=True, metavar="M_FILE[:NAME]",
                      help="mass matrix file (M_L); FILE:NAME picks one of several in a file")
    cond.add_argument("--stiffness", required=True, metavar="K_FILE[:NAME]",
                      help="stiffness matrix file (K_L), whose DOF labels --retain may use")
    cond.add_argument("--retain", required=True,
                      help="retained coordinates: zero-based indices and ranges (3,5,10-14), "
                      "or labels the stiffness file carries (12:+Z)")
    cond.add_argument("--band", required=True, help="band W1:WF (rad/s, or Hz with --hz)")
    cond.add_argument("--hz", action="store_true", help="--band is in Hz")
    cond.add_argument("--lines", type=int, default=400, help="frequency lines (default 400)")
    cond.add_argument("--method", choices=METHOD_CHOICES, default="auto",
                      help="reduction method (default %(default)s: the one of least band FRF "
                      "error at the retained coordinates, for a few times the cost of "
                      "running that one; spectral: the paper's Eqs. 25-32)")
    cond.add_argument("--load-cases", choices=LOAD_CASES, default="per-coordinate",
                      help="spectral method (also as auto judges it): one unit force per "
                      "retained coordinate, or the paper's single all-ones load case")
    cond.add_argument("--weighting", choices=WEIGHTINGS, default="none",
                      help="spectral method: column weighting of the Eq. (32) fit")
    cond.add_argument("--n-modes", type=int, default=None,
                      help="SEREP (also with auto): number of modes kept; must be R, the "
                      "default (fewer give singular reduced matrices)")
    cond.add_argument("--frequency", type=float, default=None,
                      help="Kidder: frequency of exactness (rad/s, or Hz with --hz; "
                      "default: the median of the band)")
    cond.add_argument("--shift", type=float, default=0.0,
                      help="static reductions use K + shift*M: for a free-free model whose "
                      "retained coordinates leave a rigid-body motion that couples to them "
                      "(decoupled ones are constrained without it)")
    cond.add_argument("--out", type=Path, default=None,
                      help=f"reduced model file (.npz; default {DEFAULT_OUT}, which is not "
                      "overwritten unless --force)")
    cond.add_argument("--force", action="store_true",
                      help=f"overwrite an existing {DEFAULT_OUT} when --out is not given")
    add_output_options(cond)
    cond.set_defaults(func=run)
    return cond
