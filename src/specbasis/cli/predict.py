"""``specbasis predict``: FRFs of a model after adding masses, springs or dampers."""

from __future__ import annotations

from pathlib import Path

from ..errors import SpecbasisError
from .common import (
    HELP_FORMATTER,
    Output,
    add_output_options,
    catching_warnings,
    check_lines,
    check_outputs,
    naming,
    parse_band,
    parse_indices,
    reading,
)

#: The options that add to the model (``args`` attributes).
_MODIFICATION_OPTIONS = ("add_mass", "add_spring", "ground_spring", "add_damper",
                         "ground_damper")

# Largest model whose every coordinate is plotted by default; larger ones plot the
# coordinates the modification touches.
_PREDICT_ALL_UP_TO = 6


def _is_range(token: str) -> bool:
    lo, dash, hi = token.strip().partition("-")
    return lo.isdigit() and (not dash or hi.isdigit())


def _coordinate_of(model, labels):
    """``coordinate(token)``: an index of the (full) model as typed, or a label's index.

    Indices are in the numbering of the model a condensed one was reduced from (its
    ``retained`` coordinates), as before; a label (``12:+Z``, ``=12``) names one of the
    model's own coordinates and is mapped through ``retained``.
    """
    from ..coordinates import resolve_coordinates

    def coordinate(token: str, option: str = "modification") -> int:
        token = token.strip()
        if token.isdigit():
            return int(token)
        if labels is None:
            raise SpecbasisError(
                f"{option}: {token!r} is not a coordinate index, and the model file carries "
                "no labels (models written by 'specbasis condense' from labelled matrix "
                "files do)"
            )
        (k,) = resolve_coordinates(token, labels, option, n=model.n)
        return int(model.retained[k]) if model.retained is not None else int(k)

    return coordinate


def _label_of(model, labels):
    """``label(c)``: the model file's label of coordinate ``c`` (as typed), else None."""
    if labels is None:
        return lambda c: None
    retained = list(model.retained) if model.retained is not None else None

    def label(c: int) -> str | None:
        if retained is not None:
            return labels[retained.index(c)] if c in retained else None
        return labels[c] if 0 <= c < len(labels) else None

    return label


def run(args) -> int:
    import io

    import numpy as np

    from .._atomic import atomic_path, write_text
    from ..io.model import read_model, read_model_labels, write_model
    from ..modify import Modification, predict_modification
    from ..plots import literal_text, plot_prediction, save_figure
    from .reports import prediction_html

    check_outputs(
        {"--out": (args.out, "frf"), "--save-model": (args.save_model, "model"),
         "--report": (args.report, "html"), "--plot": (args.plot, "figure")},
        {"--model": args.model},
    )
    with reading("--model"):
        model = read_model(args.model)
        labels = read_model_labels(args.model)
    coordinate = _coordinate_of(model, labels)
    label = _label_of(model, labels)
    mod = Modification.from_cli(
        add_mass=args.add_mass, add_spring=args.add_spring, ground_spring=args.ground_spring,
        add_damper=args.add_damper, ground_damper=args.ground_damper, coordinate=coordinate,
    )
    if mod.is_empty:
        raise SpecbasisError(
            "predict: no modification given; use --add-mass, --add-spring, --ground-spring, "
            "--add-damper or --ground-damper"
        )
    lo, hi = parse_band(args.band)
    check_lines(args.lines, 32, "frequencies")
    scale = 2 * np.pi if args.hz else 1.0
    unit = "Hz" if args.hz else "rad/s"
    out = Output(args)
    if args.coordinates is not None:
        coords: list[int | str] = []
        for token in filter(None, (t.strip() for t in args.coordinates.split(","))):
            coords += (parse_indices(token, "--coordinates") if _is_range(token)
                       else [coordinate(token, "--coordinates")])
        if not coords:
            raise SpecbasisError("--coordinates: give at least one coordinate")
    elif model.n <= _PREDICT_ALL_UP_TO:
        coords = list(model.retained) if model.retained is not None else list(range(model.n))
    else:
        coords = list(mod.coordinates)
    # The FRFs before and after the modification, and the solve's right-hand sides.
    check_lines(args.lines, 32 + 16 * (3 * len(coords) ** 2 + model.n * len(coords)),
                f"FRFs at {len(coords)} coordinate(s) of a model of {model.n}")
    omega = np.linspace(lo, hi, args.lines) * scale
    kind = "condensed" if model.retained is not None else "full"
    out.say(f"model {args.model}: {model!r}")
    described = mod.describe(label)
    for line in described:
        out.say(f"  + {line}")
    with catching_warnings() as caught, out.silenced():
        out.stage(f"FRFs of the model at {omega.size} lines")
        with naming({"omega": "--band"}):
            H0 = predict_modification(model, Modification(), omega, coordinates=coords)
        out.stage(f"FRFs of the modified model at {omega.size} lines")
        try:
            H1, new = predict_modification(model, mod, omega, coordinates=coords,
                                           return_model=True)
        except SpecbasisError as exc:
            if not str(exc).startswith("omega: "):
                raise
            # The model alone was solved on these lines: the modification is the cause.
            given = [f"--{a.replace('_', '-')}" for a in _MODIFICATION_OPTIONS
                     if getattr(args, a)]
            reason = str(exc).removeprefix("omega: ").split(";")[0]
            raise SpecbasisError(
                f"{', '.join(given)}: the modified model cannot be solved on the band where "
                f"the model alone can ({reason}); check the values of the modification and "
                "their units") from exc
        out.stage("natural frequencies before and after")
        before = model.natural_frequencies() / scale
        after = new.natural_frequencies() / scale
    out.say(f"  {'mode':>4}  {'before (' + unit + ')':>16}  {'after':>14}  {'change':>9}")
    rows = [["mode", f"before ({unit})", f"after ({unit})", "change"]]
    for k in range(model.n):
        change = f"{(after[k] - before[k]) / before[k]:+9.2%}" if before[k] else ""
        mark = " *" if lo <= before[k] <= hi or lo <= after[k] <= hi else ""
        out.say(f"  {k + 1:>4}  {before[k]:16.6g}  {after[k]:14.6g}  {change:>9}{mark}")
        rows.append([str(k + 1), f"{before[k]:.6g}", f"{after[k]:.6g}", change.strip()])
    out.say(f"  (* in the band {lo:g}-{hi:g} {unit})")
    out.warn(caught)

    written = []
    if args.plot is not None or args.report is not None:
        out.stage("drawing the figure", total=(args.plot is not None) + (args.report is not None),
                  unit="figures")
        shown = list(range(min(len(coords), _PREDICT_ALL_UP_TO)))
        # Driving points, named by the model file's labels where it has them.
        names = [label(coords[k]) or f"coordinate {coords[k]}" for k in shown]
        fig = plot_prediction(
            omega / scale, H0[:, shown, shown].T, H1[:, shown, shown].T, names,
            natural_frequencies=(before, after), unit=unit,
            title=f"Predicted effect ({kind} model, n = {model.n}): {'; '.join(described)}",
        )
        if args.plot is not None:
            written.append(save_figure(fig, args.plot))
        if args.report is not None:
            buf = io.BytesIO()
            literal_text(fig).savefig(buf, format="png", dpi=130)
            out.advance("figures")
            summary = [f"model: {args.model} ({kind}, n = {model.n})",
                       *(f"modification: {line}" for line in described),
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
        info = {"modification": described, "source_model": str(args.model)}
        written.append(write_model(args.save_model, new, info=info, labels=labels))
    for path in written:
        out.say(f"wrote {path}")
    out.result({
        "model": str(args.model), "n": model.n, "condensed": model.retained is not None,
        "modification": described, "band": [lo, hi], "band_unit": unit,
        "coordinates": coords, "coordinate_labels": [label(c) for c in coords],
        "natural_frequencies_before": before,
        "natural_frequencies_after": after, "warnings": out.warnings,
        "files": [str(p) for p in written],
    })
    return 0



def add_parser(sub):
    pred = sub.add_parser(
        "predict",
        help="predict the FRFs of a model after adding masses, springs or dampers",
        description="Apply a structural modification (point masses, springs, viscous "
        "dampers) to a model file (identified, condensed or full) and predict the "
        "receptances of the modified structure over a band. Prints the undamped natural "
        "frequencies before and after; writes overlay plots of the original and predicted "
        "FRFs. For a condensed model (one with retained coordinates) the coordinates are "
        "those of the full model and must be retained.",
        epilog="examples:\n  specbasis predict --model reduced.npz --add-mass 78:0.1 "
        "--ground-spring 38:300 --band 1:150 --lines 400 --report out.html\n"
        "  specbasis predict --model reduced.npz --add-mass 40:+Z:0.1 --band 1:150\n\n"
        "Entries: --add-mass I:M, --add-spring I-J:K (or I:K to ground), --ground-spring "
        "I:K, --add-damper I-J:C (or I:C), --ground-damper I:C; repeat an option or give "
        "several entries separated by commas. Coordinates are zero-based indices (of the "
        "full model), or labels the model file carries (condense writes those of labelled "
        "matrices): --add-mass 40:+Z:0.1, --add-spring 40:+Z-20:+Z:3e4 (the value follows "
        "the last colon). Negative spring or damper values soften or remove (refused if the "
        "model would become indefinite).",
        formatter_class=HELP_FORMATTER,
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
    pred.add_argument("--out", type=Path, default=None,
                      help="predicted FRFs (.npz: omega, coordinates, H_original, H_predicted)")
    pred.add_argument("--save-model", type=Path, default=None,
                      help="the modified model (.npz model file)")
    add_output_options(pred)
    pred.set_defaults(func=run)
    return pred
