"""``specbasis frf``: FRFs with coherence and variance estimated from time recordings."""

from __future__ import annotations

from pathlib import Path

from .._choices import ESTIMATORS
from ..errors import EmptyDataError, SpecbasisError
from .common import (
    HELP_FORMATTER,
    Output,
    add_output_options,
    band_rad_s,
    catching_warnings,
    check_output_place,
    check_outputs,
    hz,
    naming,
    reading,
    refuse_overwriting_inputs,
)
from .frftime import (
    add_time_options,
    find_file_impacts,
    impact_result,
    read_recording,
)
from .frftime import as_options as _as_options
from .frftime import note as _note

HELP = "estimate FRFs, coherence and variance from time recordings (hammer or shaker)"

DESCRIPTION = """\
Estimate the FRFs of a test from its time recordings: the excitation channels
(the force records, UFF ordinate type 13, unless --excitation names others) are
the references, every other channel a response. The FRFs are written with their
ordinary coherence and variance, so that the other commands weight them by it.

Averaging: --impacts cuts one record around each hammer hit (found by a trigger
on the force; double hits rejected) and averages one per impact; --segment N
averages Welch segments of N samples (random excitation). Without either, the
options given decide (--trigger, --pretrigger, --length, --double-hit mean
impacts; --overlap means segments), else the force: a crest factor (peak/rms)
above 5 is a hammer's, below it random excitation, averaged in segments of the
largest power of two that gives 15 averages at 50 % overlap (at least 256
samples; shorter recordings are one average each). A note says which was chosen.

Several TIME_FILEs are repeats of one measurement (same channels, same sampling
rate): their impacts, or segments, are pooled into one average.

The windows (--window auto): force + exponential for impacts, Hann for segments,
none for whole records. The exponential window adds its decay rate sigma to every
mode's decay, sigma / omega_r to its damping ratio; the summary gives it. The
FRF kind follows the responses (displacement: receptance, velocity: mobility,
acceleration: accelerance); --kind converts to another, or names it for files
that carry no quantities (.npy, .csv).

Raw arrays (.npy, .npz, .csv): the channels lie along the shorter axis (--layout
forces rows or columns); a channel that is the time axis (increasing, evenly
spaced) gives fs and is no sensor (--time-channel names it, or none);
--excitation indices count the file's channels from 0, the time included. A file
holding one hit within the pretrigger of its start is one triggered record, the
whole file (its pretrigger clamped, as the summary says)."""

EPILOG = """\
examples:
  specbasis frf hammer.uff --out frf.uff
  specbasis frf hit1.uff hit2.uff hit3.uff --impacts --report frf.html --out frf.uff
  specbasis frf hammer.uff --trigger 0.05 --pretrigger 0.01 --length 2 --window force \\
      --double-hit keep --out frf.npz --json
  specbasis frf shaker.tdms --excitation 1:+Z --segment 4096 --overlap 0.5 \\
      --estimator Hv --band 5:500 --hz --out frf.uff --binary --plot frf.png
  specbasis frf rec.csv --fs 2048 --excitation 1:+Z --kind accelerance --out frf.npz
  specbasis frf measurements_*.npy --excitation 1 --kind accelerance --out frf.uff

Time files: UFF 58/58b time records (.uff, .unv), .npz, .npy, .csv, .tdms. FRF
files: UFF 58/58b (.uff, .unv; coherence records and the number of averages go
with them, so the variance is read back) or .npz (coherence and variance)."""

#: Windows of ``--window`` ("none": rectangular).
WINDOWS = ("auto", "hann", "none", "force", "exponential", "force+exponential")

#: Coherence below this counts as poor ...
POOR_COHERENCE = 0.8
#: ... and an FRF is named when it is poor over more than this fraction of the band.
POOR_FRACTION = 0.2

# Above this peak/rms the force is a hammer's: a random signal's crest factor is 3-4,
# a sine's 1.4, a train of short pulses' the square root of its period over their width.
_IMPULSIVE_CREST = 5.0
# The default Welch segment gives this many segments of a record at no overlap.
_SEGMENTS = 8
_MIN_SEGMENT = 256

_IMPACT_OPTIONS = ("trigger", "pretrigger", "length", "double_hit")
def add_parser(sub):
    p = sub.add_parser("frf", help=HELP, description=DESCRIPTION, epilog=EPILOG,
                       formatter_class=HELP_FORMATTER)
    p.add_argument("time", type=Path, nargs="+", metavar="TIME_FILE",
                   help="time recordings (.uff .unv .npz .npy .csv .tdms); several files are "
                   "repeats of one measurement, averaged together")
    p.add_argument("--excitation", nargs="+", default=None, metavar="LABEL",
                   help="the excitation (force) channels, by label or index (default: the "
                   "files' force records)")
    p.add_argument("--estimator", choices=ESTIMATORS, default="H1",
                   help="H1 (noise on the responses), H2 (noise on the force), Hv (on both); "
                   "default: %(default)s")
    p.add_argument("--window", choices=WINDOWS, default="auto",
                   help="window (default auto: force+exponential for impacts, hann for "
                   "segments, none for whole records)")
    p.add_argument("--force-window", type=float, default=None, metavar="SECONDS",
                   help="cut-off of the force window, s from the record's start (default: "
                   "one pulse width after the latest force pulse ends)")
    p.add_argument("--decay", type=float, default=None, metavar="FRACTION",
                   help="the exponential window's value at the record's end (default 0.01)")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--impacts", action="store_true",
                      help="average one record per hammer impact")
    mode.add_argument("--segment", type=int, default=None, metavar="N",
                      help="average Welch segments of N samples (random excitation)")
    p.add_argument("--overlap", type=float, default=None, metavar="F",
                   help="overlap of the segments, a fraction in [0, 1) (default 0.5)")
    p.add_argument("--trigger", type=float, default=None, metavar="FRACTION",
                   help="impacts: trigger level, a fraction of the largest force (default 0.1)")
    p.add_argument("--pretrigger", type=float, default=None, metavar="SECONDS",
                   help="impacts: time kept before each trigger, s (default 0.05)")
    p.add_argument("--length", type=float, default=None, metavar="SECONDS",
                   help="impacts: record length, s (default: the shortest spacing of the "
                   "impacts)")
    p.add_argument("--double-hit", choices=("reject", "keep"), default=None,
                   help="impacts: leave out an impact whose record holds a second hit, or "
                   "keep it (default: reject; both warn)")
    p.add_argument("--kind", choices=("receptance", "mobility", "accelerance"), default=None,
                   help="FRF kind written: converted from the responses' quantities, or "
                   "naming them where the files carry none")
    add_time_options(p)
    p.add_argument("--band", default=None, metavar="LO:HI",
                   help="frequency lines kept (rad/s, or Hz with --hz); default: all")
    p.add_argument("--hz", action="store_true", help="--band is in Hz")
    p.add_argument("--out", type=Path, required=True, metavar="FRF_FILE",
                   help="the FRFs with coherence and variance (.uff .unv .npz)")
    p.add_argument("--binary", action="store_true",
                   help="write UFF dataset 58b (doubles) instead of ASCII 58")
    p.add_argument("--plot", type=Path, default=None, metavar="FRF.png",
                   help="figure of the magnitude, phase and coherence")
    add_output_options(p)
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from ..io import write_frf

    _check_options(args)
    out = Output(args)
    names = [str(p) for p in args.time]
    from ..io.npy_block import one_block

    with one_block(args.time):   # many .npy files' samples in one allocation: huge pages
        recs = _consistent([read_recording(args, out, path) for path in args.time], names)
    from ..repeats import refuse_identical

    # The same file twice is one run, not two repeats (as identify refuses for FRF files).
    refuse_identical([td.data for td in recs], [f"TIME_FILE {n}" for n in names], "samples")
    if args.kind is None and _unknown_quantities(recs[0]):
        raise SpecbasisError(
            f"--kind: the quantity of response channel(s) "
            f"{', '.join(_unknown_quantities(recs[0]))} is unknown (the file stores none), so "
            "the FRF kind is too; give --kind receptance, mobility or accelerance")
    if args.out.suffix.lower() != ".npz":
        from ..io.uff import nodes_of

        with reading("--out"):   # every channel is a response or a reference: before the work
            nodes_of(recs[0].labels, "channels")
    mode, reason, crest = _mode(args, recs)
    if reason.startswith("auto"):
        out.note(f"AutoAveraging: {reason}")
    impacts = per_file = segment = None
    if mode == "impacts":
        per_file = find_file_impacts(args, out, recs, names)
        source = impacts = per_file if len(per_file) > 1 else per_file[0]
    else:
        source = recs
        if mode == "segments":
            segment = args.segment if args.segment is not None else _default_segment(recs)
    overlap = 0.5 if args.overlap is None else args.overlap
    est, frf = _estimate(args, out, source, segment, overlap, recs[0])
    frf = _band(args, out, frf, est, recs[0].fs)
    result = _result(args, recs, names, mode, reason, crest, segment, overlap, est, frf)
    if impacts is not None:
        impact_result(result, per_file, names)
        result["pretrigger_asked"] = 0.05 if args.pretrigger is None else args.pretrigger
    out.stage(f"writing {args.out}")
    uff = args.out.suffix.lower() != ".npz"
    with reading("--out"):
        written = {"out": str(write_frf(args.out, frf, binary=args.binary,
                                        averages=est.n_averages if uff else None))}
    result["out"] = written["out"]
    _print(out, result)
    _coherence_notes(out, result)
    result["warnings"] = out.warnings
    written.update(_figures(args, out, result, frf, recs, per_file))
    return out.finish(result, written)


def _check_options(args) -> None:
    """Refuse options that do not fit together, and outputs that cannot be written."""
    from ..io import FRF_FORMATS

    impact_given = [f"--{a.replace('_', '-')}" for a in _IMPACT_OPTIONS
                    if getattr(args, a) is not None]
    if args.segment is not None and impact_given:
        raise SpecbasisError(f"{', '.join(impact_given)}: apply to --impacts, not --segment")
    if args.overlap is not None and (args.impacts or impact_given):
        raise SpecbasisError("--overlap: applies to --segment (Welch averaging), not impacts, "
                             "whose records do not overlap")
    suffix = args.out.suffix.lower()
    if suffix not in FRF_FORMATS:
        what = f"{suffix!r} is not a suffix of" if suffix else "no suffix names"
        raise SpecbasisError(f"--out: {str(args.out)!r}: {what} an FRF file; use "
                             + ", ".join(FRF_FORMATS))
    if args.binary and suffix == ".npz":
        raise SpecbasisError("--binary: only UFF FRF files (.uff, .unv) have a binary variant")
    check_output_place("--out", args.out)
    inputs = {f"TIME_FILE {p}": p for p in args.time}
    others = {"--plot": (args.plot, "figure"), "--report": (args.report, "html")}
    check_outputs(others, inputs)
    refuse_overwriting_inputs({"--out": args.out}, inputs)
    for option, (path, _) in others.items():
        if path is not None and Path(path).resolve() == args.out.resolve():
            raise SpecbasisError(f"{option}: {str(path)!r} is also the --out output; give each "
                                 "output its own file")


def _consistent(recs, names):
    """The recordings as repeats of one test: same channels, one sampling rate."""
    first = recs[0]
    same = []
    for td, name in zip(recs, names, strict=True):
        for what in ("labels", "quantities", "excitation"):
            if tuple(getattr(td, what)) != tuple(getattr(first, what)):
                raise SpecbasisError(
                    f"TIME_FILE: {name} is not a repeat of {names[0]}: its channel {what} "
                    f"{list(getattr(td, what))} differ from {list(getattr(first, what))}; "
                    "repeated measurements need the same channels")
        # ASCII UFF keeps the sampling interval to 6 digits: a rate equal to that is one rate.
        if not abs(td.fs - first.fs) <= 1e-5 * abs(first.fs):   # np.isclose's test, scalar
            raise SpecbasisError(
                f"TIME_FILE: {name} is sampled at {td.fs:.9g} Hz, {names[0]} at "
                f"{first.fs:.9g} Hz; repeated measurements need one sampling rate")
        same.append(td if td.fs == first.fs else type(td)(
            td.data, first.fs, td.labels, td.excitation, td.quantities, td.t0))
    return same


def _crest_factor(recs) -> float:
    """Peak over rms of the first force channel, all files together (each about its mean)."""
    import numpy as np

    from .._linalg import unit_exponent

    c = int(recs[0].forces[0])
    rows = [td.data[c] for td in recs]
    means = [row.mean() for row in rows]
    # Rounding is monotone, so max_k |x_k - m| is the larger of max x - m and m - min x:
    # the peak without an array of deviations.
    peak = max(max(row.max() - m, m - row.min()) for row, m in zip(rows, means, strict=True))
    # A ratio, taken at unit scale: x * x of samples near 1e±154 overflows or underflows.
    e = unit_exponent(np.array([peak]))
    # A product by a normal power of two is ldexp's correctly rounded x * 2**-e, 10x faster.
    scale = 2.0 ** -e if -1022 <= -e <= 1023 else None
    buf = np.empty(max(row.size for row in rows))
    squares = 0.0
    for row, m in zip(rows, means, strict=True):
        x = np.subtract(row, m, out=buf[:row.size])     # one buffer for every file
        if scale is None:
            np.ldexp(x, -e, out=x)
        else:
            x *= scale
        squares += float(np.dot(x, x))
    rms = float(np.sqrt(squares / sum(row.size for row in rows)))
    return float(np.ldexp(peak, -e) / rms) if rms > 0 else float("inf")


def _default_segment(recs):
    """Welch segment of the automatic choice (samples), or None for whole records."""
    import numpy as np

    n = min(td.n_samples for td in recs)
    seg = 2 ** int(np.log2(n / _SEGMENTS)) if n >= _SEGMENTS else 0
    return seg if seg >= _MIN_SEGMENT else None


def _mode(args, recs):
    """``("impacts" | "segments" | "records", why, crest factor or None)``."""
    if args.impacts:
        return "impacts", "--impacts", None
    if args.segment is not None:
        return "segments", "--segment", None
    given = [f"--{a.replace('_', '-')}" for a in _IMPACT_OPTIONS if getattr(args, a) is not None]
    if given:
        return "impacts", f"{', '.join(given)} given", None
    crest = _crest_factor(recs)
    first = recs[0]
    force = first.labels[first.forces[0]]
    segment = _default_segment(recs)
    welch = (f"Welch segments of {segment} samples ({segment / first.fs:.6g} s)"
             if segment else "each record one average (too short for Welch segments)")
    if args.overlap is not None:
        return "segments" if segment else "records", f"--overlap given: {welch}", crest
    if first.forces.size > 1:
        return ("segments" if segment else "records",
                f"auto: {first.forces.size} excitation channels (a hammer has one): {welch}; "
                "give --impacts or --segment N to choose", crest)
    if crest > _IMPULSIVE_CREST:
        return ("impacts", f"auto: the force {force} has crest factor (peak/rms) {crest:.3g} > "
                f"{_IMPULSIVE_CREST:g}, so it is a hammer's: one average per impact; give "
                "--segment N for random excitation", crest)
    return ("segments" if segment else "records",
            f"auto: the force {force} has crest factor (peak/rms) {crest:.3g} <= "
            f"{_IMPULSIVE_CREST:g}, so it is random excitation: {welch}; give --impacts for a "
            "hammer test", crest)


def _unknown_quantities(td) -> list[str]:
    """The response channels of unknown quantity, refused unless ``--kind`` names it."""
    return [td.labels[i] for i in td.responses if td.quantities[i] is None]


def _estimate(args, out: Output, source, segment, overlap, first):
    """The FRFEstimate and its FRFs in the kind asked for."""
    from ..frfestimate import estimate_frf

    unknown = _unknown_quantities(first)
    out.stage(f"estimating FRFs ({args.estimator})")
    # Errors of the data themselves (an FRF beyond the float range) name the file(s).
    files = {"source": "TIME_FILE " + ", ".join(repr(str(p)) for p in args.time)}
    band = band_rad_s(args)   # before every check: lines outside it are not looked at
    with catching_warnings() as caught, _as_options(), naming(files):
        try:
            est = estimate_frf(source, estimator=args.estimator, window=args.window,
                               segment=segment, overlap=overlap, exponential_decay=args.decay,
                               force_window=args.force_window, band=band,
                               kind=args.kind if unknown else None, full_output=True)
        except EmptyDataError as exc:
            unit = " Hz" if args.hz else " rad/s"
            raise SpecbasisError(f"--band {args.band}{unit}: holds no line of the FRFs "
                                 f"({str(exc).partition('of the spectra (')[2]}") from None
    _note(out, caught)
    frf = est.frf
    if args.kind is not None and frf.kind != args.kind:
        frf = frf.as_kind(args.kind)
    return est, frf


def _band(args, out: Output, frf, est, fs):
    """``--band`` (the lines were estimated in it): a note if it reaches beyond the lines."""
    band = band_rad_s(args)
    if band is None:
        return frf
    import numpy as np

    unit = " Hz" if args.hz else " rad/s"
    f = est.spectra.frequencies
    df = float(np.min(np.diff(f))) if f.size > 1 else float(f[0])
    lo, hi = df, df * np.floor(fs / 2 / df + 1e-9)   # the first positive line, the last
    if band[0] < 2 * np.pi * lo * (1 - 1e-9) or band[1] > 2 * np.pi * hi * (1 + 1e-9):
        out.note(f"BandClipped: --band {args.band}{unit} reaches beyond the spectra's lines "
                 f"({lo:.6g}-{hi:.6g} Hz); the lines inside it are estimated")
    return frf


def _result(args, recs, names, mode, reason, crest, segment, overlap, est, frf) -> dict:
    import numpy as np

    first = recs[0]
    pairs = [(i, j) for j in range(len(frf.references)) for i in range(len(frf.responses))]
    keys = [f"{frf.responses[i]} / {frf.references[j]}" for i, j in pairs]
    each = list(zip(keys, pairs, strict=True))
    coh = frf.coherence
    w = frf.omega
    return {
        "time_files": names,
        "channels": list(first.labels),
        "quantities": list(first.quantities),
        "fs": float(first.fs),
        "durations": [float(td.duration) for td in recs],
        "durations_samples": [int(td.n_samples) for td in recs],
        "references": list(frf.references),
        "responses": list(frf.responses),
        "mode": mode,
        "mode_reason": reason,
        "crest_factor": crest,
        "segment": segment,
        "overlap": overlap if mode == "segments" else None,
        "n_averages": int(est.n_averages),
        "estimator": est.estimator,
        "window": est.window,
        "decay_rate": float(est.decay_rate),
        # sigma / omega_r at the band's ends: what the window adds to a mode's damping ratio.
        "added_damping_ratio": [float(est.decay_rate / w[0]), float(est.decay_rate / w[-1])]
        if est.decay_rate else None,
        "kind": frf.kind,
        "n_lines": int(w.size),
        "band_rad_s": [float(w[0]), float(w[-1])],
        "band_hz": [hz(w[0]), hz(w[-1])],
        # The lines' spacing (the band may have gaps: lines without an FRF left out).
        "line_spacing_hz": hz(float(np.min(np.diff(w)))) if w.size > 1 else 0.0,
        "mean_coherence": {k: float(coh[:, i, j].mean()) for k, (i, j) in each},
        "min_coherence": {k: float(coh[:, i, j].min()) for k, (i, j) in each},
        "poor_fraction": {k: float(np.mean(coh[:, i, j] < POOR_COHERENCE)) for k, (i, j) in each},
        "poor_coherence": [k for k, (i, j) in each
                           if np.mean(coh[:, i, j] < POOR_COHERENCE) > POOR_FRACTION],
    }


def _times(times) -> str:
    shown = ", ".join(f"{t:.6g}" for t in times[:12])
    return shown + (f", ... ({len(times) - 12} more)" if len(times) > 12 else "")


def _print(out: Output, r: dict) -> None:
    n = len(r["channels"])
    out.say(
        f"{', '.join(r['time_files'])}: {n} channel{'s' if n != 1 else ''} at {r['fs']:.6g} Hz, "
        + ", ".join(f"{d:.6g} s" for d in r["durations"]),
        f"  excitation {', '.join(r['references'])}; responses {', '.join(r['responses'])} "
        f"({r['kind']})",
    )
    if r["mode"] == "impacts":
        for name in r["time_files"]:
            times = [i["time"] for i in r["impacts_found"] if i["file"] == name]
            bad = [i for i in r["rejected"] if i["file"] == name]
            out.say(f"  impacts in {name}: {len(times)} averaged (at {_times(times)} s)"
                    + (f", {len(bad)} rejected:" if bad else ""))
            out.say(*(f"    at {i['time']:.6g} s: {i['reason']}" for i in bad))
        how = (f"one per impact, records of {r['record_length']:.6g} s from "
               f"{r['pretrigger']:.6g} s before each trigger")
        clamped = [(name, pre) for name, pre in zip(r["time_files"], r["pretriggers"],
                                                    strict=True)
                   if pre < r["pretrigger_asked"] - 0.5 / r["fs"]]
        if clamped:
            whole = all(r["whole_records"])
            shown = ", ".join(f"{pre:.6g} s in {name}" for name, pre in clamped[:6]) + (
                f", ... ({len(clamped) - 6} more)" if len(clamped) > 6 else "")
            if len(clamped) == len(r["time_files"]) > 1 and len({p for _, p in clamped}) == 1:
                shown = f"{clamped[0][1]:.6g} s in every file"
            out.say(f"  pretrigger clamped to what the file holds before the hit "
                    f"({r['pretrigger_asked']:g} s asked): {shown}"
                    + ("; each file is one triggered record, taken from its start to its "
                       "end" if whole else ""))
    elif r["mode"] == "segments":
        how = (f"Welch segments of {r['segment']} samples ({r['segment'] / r['fs']:.6g} s), "
               f"{100 * r['overlap']:.0f} % overlap")
    else:
        how = "one per record"
    chosen = "chosen by the force's crest factor" if r["mode_reason"].startswith("auto") \
        else r["mode_reason"]
    out.say(f"  averages: {r['n_averages']} ({how}; {chosen})",
            f"  estimator {r['estimator']}, window {r['window']}")
    lo, hi = r["band_hz"]
    if r["decay_rate"]:
        a, b = r["added_damping_ratio"]
        out.say(f"  the exponential window's decay rate sigma = {r['decay_rate']:.4g} 1/s adds "
                f"sigma / omega_r to every damping ratio: {a:.3g} at {lo:.6g} Hz, {b:.3g} at "
                f"{hi:.6g} Hz")
    step = r["line_spacing_hz"]
    out.say(f"  band {lo:.6g}-{hi:.6g} Hz, {r['n_lines']} lines ({step:.4g} Hz apart)",
            f"  {'coherence over the band':<30}  {'mean':>7}  {'lowest':>7}  below "
            f"{POOR_COHERENCE:g}")
    width = max(30, *(len(k) for k in r["mean_coherence"]))
    for k, (key, mean) in enumerate(r["mean_coherence"].items()):
        if k >= 24:
            out.say(f"  ... {len(r['mean_coherence']) - 24} more (see --json or --report)")
            break
        out.say(f"  {key:<{width}}  {mean:7.4f}  {r['min_coherence'][key]:7.4f}  "
                f"{100 * r['poor_fraction'][key]:5.0f} %")


def _coherence_notes(out: Output, r: dict) -> None:
    poor = r["poor_coherence"]
    if r["n_averages"] == 1:
        out.note("OneAverage: a single average has coherence 1 and variance 0 by construction; "
                 "they say nothing about the noise (average more impacts, segments or files)")
    elif poor:
        shown = ", ".join(f"{k} ({100 * r['poor_fraction'][k]:.0f} %)" for k in poor[:12])
        out.note(f"PoorCoherence: coherence below {POOR_COHERENCE:g} over more than "
                 f"{100 * POOR_FRACTION:.0f} % of the band for {shown}"
                 + (f" and {len(poor) - 12} more" if len(poor) > 12 else "")
                 + ": noise, leakage, double hits or a nonlinear structure there")


def _figures(args, out: Output, r: dict, frf, recs, per_file) -> dict:
    from ..plots import plot_frf_coherence, plot_impacts, save_figure

    files: dict[str, str] = {}
    if args.plot is None and args.report is None:
        return files
    out.stage("drawing the figures", total=(args.plot is not None) + (
        1 + min(len(recs), 6) if args.report is not None else 0), unit="figures")
    pairs = [(i, j) for j in range(len(frf.references)) for i in range(len(frf.responses))]
    fig = plot_frf_coherence(
        hz(frf.omega), [frf.H[:, i, j] for i, j in pairs],
        [frf.coherence[:, i, j] for i, j in pairs],
        [f"{frf.responses[i]} / {frf.references[j]}" for i, j in pairs], quantity=frf.kind,
        unit="Hz", threshold=POOR_COHERENCE,
        title=f"{r['estimator']} FRFs, {r['n_averages']} average"
        f"{'' if r['n_averages'] == 1 else 's'}")
    if args.plot is not None:
        files["plot"] = str(save_figure(fig, args.plot))
    if args.report is not None:
        from .reports import frf_report

        forces = []
        for k, (td, name) in enumerate(zip(recs, r["time_files"], strict=True)):
            if k >= 6:  # a page of figures, not a figure per file of a long campaign
                break
            imp = per_file[k] if per_file else None
            c = imp.channel if imp is not None else int(td.forces[0])
            forces.append((name, plot_impacts(
                td.time, td.data[c], [] if imp is None else imp.times,
                0.0 if imp is None else imp.pretrigger / imp.fs,
                0.0 if imp is None else imp.duration,
                [] if imp is None else [t for t, _ in imp.rejected],
                label=f"{td.labels[c]} ({td.quantities[c] or 'force'})", title=name)))
        files["report"] = str(frf_report(r, fig, forces).write(args.report))
    return files
