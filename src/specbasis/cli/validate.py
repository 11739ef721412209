"""``specbasis validate``: a model's FRFs against measured ones."""

from __future__ import annotations

from pathlib import Path

from ..errors import SpecbasisError
from .common import (
    HELP_FORMATTER,
    MATRIX_OPTIONS,
    Output,
    add_frf_options,
    add_matrix_options,
    add_output_options,
    catching_warnings,
    check_outputs,
    hz,
    load_frf,
    matrix_inputs,
    reading,
)

HELP = "compare a model's FRFs with measured ones: per-FRF error, FRAC, overlay plots"

DESCRIPTION = """\
Compute the model's FRFs at the measured lines and coordinates, in the file's
quantity (receptance, mobility or accelerance), and compare them FRF by FRF: the
relative error ||H_model - H_measured|| / ||H_measured|| over the band, the frequency
response assurance criterion (FRAC: 1 for identical shapes, scale-blind) and the rms
error of the magnitude in dB. The model is a model file (from condense, predict
--save-model or the Python API) or matrix files: at the measured coordinates, or a
full FE model (sparse files stay sparse) whose coordinates the FRF responses are
matched to by label or by --model-coordinates."""

EPILOG = """\
examples:
  specbasis validate test.uff --mass M.mtx --stiffness K.mtx --damping C.mtx \\
      --plot overlay.png
  specbasis validate test.uff --model reduced.npz --band 10:300 --hz --json
  specbasis validate test.uff --mass M_fe.mtx --stiffness K_fe.mtx \\
      --model-coordinates 120,244,368,492 --plot overlay.png
  specbasis validate test.uff --mass M.mtx --stiffness K.mtx --hysteretic D.mtx \\
      --report validation.html"""


def add_parser(sub):
    p = sub.add_parser("validate", help=HELP, description=DESCRIPTION, epilog=EPILOG,
                       formatter_class=HELP_FORMATTER)
    p.add_argument("frf", type=Path, metavar="FRF_FILE", help="measured FRFs (.uff, .unv, .npz)")
    p.add_argument("--model", type=Path, default=None, metavar="MODEL.npz",
                   help="model file (.npz, as written by condense or predict --save-model)")
    add_matrix_options(p)
    p.add_argument("--model-coordinates", default=None, metavar="SPEC",
                   help="model coordinate of each FRF response, in order (indices, ranges "
                   "or the model's labels); default: by label when the matrix files carry "
                   "labels, else the responses are the model's coordinates in order")
    p.add_argument("--reference-coordinates", default=None, metavar="SPEC",
                   help="model coordinate of each FRF reference (force), in order; "
                   "default: by label, or the response of the same label")
    p.add_argument("--plot", type=Path, default=None, metavar="OVERLAY.png",
                   help="measured-vs-model FRF overlays (.png, .pdf, .svg)")
    p.add_argument("--max-plots", type=int, default=12,
                   help="FRFs drawn in the overlay, worst first (default: %(default)s)")
    add_frf_options(p)
    add_output_options(p)
    p.set_defaults(func=run)
    return p


def _model(args, frf, out):
    """The model, and the labels of its coordinates when its files carry them."""
    from ..io import read_matrix
    from ..system import System

    if args.model is not None:
        given = [o for o in MATRIX_OPTIONS if getattr(args, o) is not None]
        if given:
            raise SpecbasisError(
                f"validate: --model and --{given[0]} exclude each other; give a model file or "
                "matrix files"
            )
        from ..io.model import read_model

        out.stage(f"reading model {args.model}")
        with reading("--model"):
            return read_model(args.model), None
    if args.mass is None or args.stiffness is None:
        raise SpecbasisError("validate: give --model, or --mass and --stiffness")
    # The model may be a large sparse FE model with the measured coordinates among
    # many: matrices are used as read (sparse stays sparse), coordinates mapped below.
    mats, labels = {}, None
    for attr in MATRIX_OPTIONS:
        path = getattr(args, attr)
        if path is not None:
            out.stage(f"reading --{attr} {path}")
            with reading(f"--{attr}"):
                mats[attr], file_labels = read_matrix(path, with_labels=True)
            if attr == "stiffness" or labels is None:
                labels = file_labels or labels
    model = System(mats["mass"], mats["stiffness"], C=mats.get("damping"),
                   D=mats.get("hysteretic"))
    return model, labels


def _given(spec, option, model, labels, names):
    """Model coordinates typed for ``names`` (the FRF responses or references), one each."""
    from .common import resolve

    # A condensed model is addressed in the numbering of the model it was reduced from.
    n = model.n if model.retained is None else max(model.retained) + 1
    coords = resolve(spec, labels, n, option)
    if len(coords) != len(names):
        raise SpecbasisError(
            f"{option}: gives {len(coords)} coordinates for the {len(names)} FRF "
            f"{'responses' if option == '--model-coordinates' else 'references'} "
            f"({', '.join(names[:8])}{' ...' if len(names) > 8 else ''}); give one each, "
            "in order"
        )
    return coords


def _coordinates(args, model, frf, labels):
    """Model coordinates of the FRF responses (given, by label, or in order) and references.

    The references' are None (each is the response of the same label) unless the
    model's labels name them.
    """
    from ..coordinates import label_index

    n_out = len(frf.responses)
    if args.model_coordinates is not None:
        return _given(args.model_coordinates, "--model-coordinates", model, labels,
                      frf.responses), None
    if labels is not None:
        index = label_index(labels)

        def lookup(names):
            found, missing = [], []
            for name in names:
                hit = index.find(name)
                if hit is None or hit[1] < 0:
                    missing.append(name)
                else:
                    found.append(hit[0])
            if missing:
                raise SpecbasisError(
                    f"--stiffness: the model's labels have no coordinate {missing[:8]} of the "
                    "FRF file (in the same direction); map them with --model-coordinates"
                )
            return found

        # References by label too: a force where no response was measured still has its
        # coordinate in a labelled FE model.
        return lookup(frf.responses), lookup(frf.references)
    if model.n != n_out:
        raise SpecbasisError(
            f"validate: the model has {model.n} coordinates, the FRFs {n_out} responses, and "
            "no labels say which is which; give --model-coordinates (one model coordinate "
            "per response, e.g. 10,20,30-33)"
        )
    return None, None


def run(args) -> int:
    from ..validate import validate
    from .reports import overlay_figure, validate_report

    if args.max_plots < 1:
        raise SpecbasisError(f"--max-plots: expected at least 1, got {args.max_plots}")
    inputs = {"--model": args.model, **matrix_inputs(args), "FRF_FILE": args.frf}
    check_outputs({"--plot": (args.plot, "figure"), "--report": (args.report, "html")}, inputs)
    out = Output(args)
    frf = load_frf(args, out)
    model, labels = _model(args, frf, out)
    coords, ref_coords = _coordinates(args, model, frf, labels)
    if args.reference_coordinates is not None:
        ref_coords = _given(args.reference_coordinates, "--reference-coordinates", model,
                            labels, frf.references)
    out.stage(f"model FRFs at {frf.omega.size} lines, {len(frf.responses)} coordinates")
    with catching_warnings() as caught, out.silenced():
        v = validate(model, frf, coordinates=coords, reference_coordinates=ref_coords)
    result = {"file": str(args.frf), **v.to_dict()}
    n_in = len(v.references)
    result["per_frf"] = [
        {"response": v.responses[k // n_in], "reference": v.references[k % n_in],
         "relative_error": result["relative_error"][k], "frac": result["frac"][k],
         "db_rms": result["db_rms"][k]}
        for k in range(v.n_frf)
    ]
    result["model_source"] = str(args.model) if args.model is not None else {
        k: str(getattr(args, k)) for k in MATRIX_OPTIONS if getattr(args, k) is not None}
    _print(out, v, args)
    out.warn(caught)
    result["warnings"] = out.warnings
    files = {}
    fig = None
    if args.plot is not None or args.report is not None:
        fig = overlay_figure(v, args.max_plots, Path(args.frf).name)
        if args.plot is not None:
            from ..plots import save_figure

            files["plot"] = str(save_figure(fig, args.plot))
    if args.report is not None:
        files["report"] = str(validate_report(result, v, fig, args).write(args.report))
    return out.finish(result, files)


def _print(out: Output, v, args) -> None:
    lo, hi = hz(v.omega[0]), hz(v.omega[-1])
    out.say(
        f"{args.frf}: {len(v.labels)} FRFs ({v.kind}), {len(v.omega)} lines in "
        f"{lo:.6g}-{hi:.6g} Hz",
        f"  overall relative error: {v.overall_error:.3g}",
    )
    rows = v.rows()
    widths = [max(len(str(row[c])) for row in rows) for c in range(len(rows[0]))]
    for row in rows[: 1 + 40]:
        out.say("  " + "  ".join(f"{str(c):>{w}}" for c, w in zip(row, widths, strict=True)))
    if len(rows) > 41:
        out.say(f"  ... {len(rows) - 41} more (see --json or --report)")
