"""What ``condense(..., method="auto")`` costs against the method it picks, on FE plates.

``auto`` (the default of ``specbasis condense``) judges every method by its band FRF
error at the retained coordinates and returns the least; the target (issue 21) is that
it costs at most ~3x the time of the method it picks, run alone. Measured here, per
plate, each in its own child process (fresh memory; peak resident memory from
``ru_maxrss``, also above what the process held once the model was built):

- ``auto``: ``condense(M, K, r, w, method="auto", full_output=True)``;
- the method it picked, alone: ``condense(M, K, r, w, method=picked)`` (no band error);
- SEREP alone, the same way;
- *before*: what ``auto`` did until this change — every method run and judged on its own
  against the full model's FRFs by a modal sweep (``full_frf``, rtol 1e-6), with today's
  factorisations.

Models: ``specbasis.examples.grid_frame(nx, nx - 1)`` (a plate-like planar frame, 3 DOFs
per node), clamped along one edge: nx = 42, 82, 185 give 5 043, 19 683 and 101 568 DOFs;
and the 5 166-DOF free-free one (nx = 42), where SEREP must skip modes and iterated IRS is
run. Coordinates: ``v`` at three nodes across the middle and three across the far edge
(R = 6); 400 lines from 0.05 w_top to w_top, w_top half way between the 6th and 7th
elastic natural frequencies (six modes in the band; found with eigsh first, not timed).

Times are the best of ``--repeat`` calls in the child; each case is measured in
``--rounds`` rounds, and the ratios of every round are printed (their spread is the
noise of the machine); *before* is measured once per plate (in the first round). Writes
``benchmarks/results/condense_auto.md``.

Run: ``python benchmarks/bench_condense_auto.py [--sizes 42,82,185] [--free 42]
[--rounds 2] [--no-before] [--out benchmarks/results/condense_auto.md]``
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import resource  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
R = 6
LINES = 400


def rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux


def band_top(nx: int, support: str) -> float:
    """Half way between the R-th and (R+1)-th elastic natural frequencies (rad/s)."""
    import numpy as np
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    from specbasis.examples import grid_frame

    g = grid_frame(nx, nx - 1, support=support)
    n_rigid = 3 if support == "free" else 0
    lam = spla.eigsh(sp.csc_array(g.K), k=n_rigid + R + 1, M=sp.csc_array(g.M), sigma=-1e-2,
                     which="LM", return_eigenvectors=False)
    wn = np.sqrt(np.clip(np.sort(lam), 0.0, None))[n_rigid:]
    return float(0.5 * (wn[R - 1] + wn[R]))


def plate(nx: int, support: str, top: float):
    """``(system, retained, omega)`` of one case (as bench_condense_speed.py's suite)."""
    import numpy as np

    from specbasis.examples import grid_frame, grid_frame_dof

    ny = nx - 1  # a square free frame has repeated modes (a band top could hit one)
    g = grid_frame(nx, ny, support=support)
    spots = [(i, j) for i in (nx // 2, nx - 1) for j in (0, ny // 2, ny - 1)]
    r = [grid_frame_dof(nx, ny, i, j, "v", support=support) for i, j in spots]
    return g, r, np.linspace(0.05 * top, top, LINES)


def before(g, r, w):
    """The former ``auto``: every method, each judged against a modal-sweep reference."""
    from specbasis.banderror import BAND_LOSS_FACTOR, band_frf_error
    from specbasis.condense import METHODS, condense
    from specbasis.reductions import Partition, full_frf

    H = full_frf(Partition(g.M, g.K, r), w, loss_factor=BAND_LOSS_FACTOR, rtol=1e-6)[0]
    errors = {}
    for m in METHODS:
        try:
            red = condense(g.M, g.K, r, w, method=m)
        except ValueError:
            continue
        errors[m] = band_frf_error(H, red.M, red.K, w).overall
    return min(errors, key=errors.get), errors


def child(nx: int, support: str, top: float, method: str, repeat: int) -> dict:
    """One measurement in this (fresh) process."""
    from _timing import best_time
    from specbasis.condense import condense

    g, r, w = plate(nx, support, top)
    base = rss_mib()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if method == "before":
            t, (picked, errors) = best_time(lambda: before(g, r, w), repeat)
            out = {"picked": picked, "band_errors": errors}
        elif method == "auto":
            t, res = best_time(lambda: condense(g.M, g.K, r, w, method="auto",
                                                full_output=True), repeat)
            out = {"picked": res.method, "band_errors": res.band_errors,
                   "skipped": sorted(res.skipped_methods or {})}
        else:
            t, _ = best_time(lambda: condense(g.M, g.K, r, w, method=method), repeat)
            out = {}
    return {"n": g.n, "time": t, "rss": rss_mib(), "rss_model": base, **out}


def measure(nx: int, support: str, top: float, method: str, repeat: int) -> dict:
    """:func:`child` in a child process: its peak memory is its own (this process imports
    no numpy: ``ru_maxrss`` carries the parent's over exec)."""
    run = subprocess.run(
        [sys.executable, __file__, "--child", f"{nx},{support},{top!r},{method},{repeat}"],
        capture_output=True, text=True, check=False)
    if run.returncode:
        raise RuntimeError(f"child {nx} {support} {method} failed:\n{run.stderr}")
    return json.loads(run.stdout.strip().splitlines()[-1])


def run_case(nx: int, support: str, rounds: int, with_before: bool) -> dict:
    repeat = 2 if nx < 100 else 1
    top = measure(nx, support, 0.0, "top", 1)["top"]  # in a child of its own, untimed
    rows = []
    for k in range(rounds):
        auto = measure(nx, support, top, "auto", repeat)
        picked = auto["picked"]
        alone = measure(nx, support, top, picked, repeat)
        serep = alone if picked == "serep" else measure(nx, support, top, "serep", repeat)
        row = {"auto": auto, "picked": alone, "serep": serep}
        if with_before and k == 0:
            row["before"] = measure(nx, support, top, "before", 1)
        rows.append(row)
        print(f"{support} {auto['n']:>6} DOFs, round {k + 1}: auto {auto['time']:7.2f} s picks "
              f"{picked}; alone {alone['time']:7.2f} s, SEREP {serep['time']:7.2f} s -> auto / "
              f"picked {auto['time'] / alone['time']:.2f}, auto / SEREP "
              f"{auto['time'] / serep['time']:.2f}; peak RSS {auto['rss']:.0f} / "
              f"{alone['rss']:.0f} / {serep['rss']:.0f} MiB"
              + (f"; before {row['before']['time']:.1f} s "
                 f"({row['before']['time'] / serep['time']:.1f}x SEREP, picked "
                 f"{row['before']['picked']})" if "before" in row else ""), flush=True)
    return {"support": support, "n": rows[0]["auto"]["n"], "rounds": rows}


def _best(rows, key):
    return min(rows, key=lambda row: row[key]["time"])[key]


def markdown(cases, args) -> str:
    head = ("| plate | DOFs | auto picks | auto (s) | picked alone (s) | SEREP alone (s) | "
            "auto / picked, worst round | auto / SEREP, worst round | auto / picked, each "
            "round | peak RSS: auto, "
            "picked, SEREP (MiB) | above the model: auto, picked (MiB) | before (s) | before / "
            "SEREP |")
    lines = [head, "|" + "---|" * 13]
    for c in cases:
        rows = c["rounds"]
        a, p, s = (_best(rows, k) for k in ("auto", "picked", "serep"))
        per = [r["auto"]["time"] / r["picked"]["time"] for r in rows]
        each = ", ".join(f"{x:.2f}" for x in per)
        vs_serep = max(r["auto"]["time"] / r["serep"]["time"] for r in rows)
        above = f"{a['rss'] - a['rss_model']:.0f}, {p['rss'] - p['rss_model']:.0f}"
        b = rows[0].get("before")
        s0 = rows[0]["serep"]  # before / SEREP: within the round before was measured in
        lines.append(
            f"| {c['support']} | {c['n']} | {a['picked']} | {a['time']:.2f} | {p['time']:.2f} "
            f"| {s['time']:.2f} | {max(per):.2f} | {vs_serep:.2f} | "
            f"{each} | {a['rss']:.0f}, {p['rss']:.0f}, {s['rss']:.0f} | {above} | "
            + (f"{b['time']:.1f} | {b['time'] / s0['time']:.1f} |" if b else "- | - |"))
    errs = ["", "Band FRF errors of every method auto judged (D = 0.02 K on both models), "
            "and what it did not run:", ""]
    for c in cases:
        a = _best(c["rounds"], "auto")
        shown = ", ".join(f"{k} {v:.3g}" for k, v in sorted(a["band_errors"].items(),
                                                           key=lambda kv: kv[1]))
        skip = f"; not run: {', '.join(a['skipped'])}" if a["skipped"] else ""
        b = c["rounds"][0].get("before")
        agree = (f"; before picked {b['picked']}" + (" (the same)" if b["picked"] == a["picked"]
                                                     else "")) if b else ""
        errs.append(f"- {c['support']}, {c['n']} DOFs: {shown}{skip}{agree}.")
    load = os.getloadavg()
    return (
        "# condense(method=\"auto\") against the method it picks\n\n"
        "Written by `benchmarks/bench_condense_auto.py`: plates (`grid_frame(nx, nx - 1)`), "
        f"R = {R} translations, {LINES} lines over a band of six modes; every measurement in "
        "its own child process, best of 2 calls below 1e5 DOFs (1 above), "
        f"{args.rounds} round(s) per plate; times are the best over the rounds, ratios are "
        "taken within a round (the worst round's shown, and every round's). The machine "
        f"(2 cores) was shared with other jobs (load average {load[0]:.1f} at the end), so "
        "absolute times are noisy and the ratios are what count. Picked / SEREP alone: "
        "`condense(..., method=m)` without the band error. Before: every method run and "
        "judged on its own against a modal sweep of the full model, as `auto` did until "
        "issue 21 (with today's factorisations, so a little faster than it was). Peak "
        "RSS: `ru_maxrss` of the child; above the model: less what it held once the model "
        "was built. "
        f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}.\n\n"
        + "\n".join(lines) + "\n" + "\n".join(errs) + "\n"
    )


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="42,82,185",
                        help="clamped-edge plates grid_frame(nx, nx - 1): their nx")
    parser.add_argument("--free", default="42", help="free-free plates: their nx ('' none)")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--no-before", action="store_true",
                        help="leave out the former auto (every method judged in full)")
    parser.add_argument("--out", type=Path, default=RESULTS / "condense_auto.md")
    parser.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child is not None:
        nx, support, top, method, repeat = args.child.split(",")
        if method == "top":
            print(json.dumps({"top": band_top(int(nx), support)}))
        else:
            print(json.dumps(child(int(nx), support, float(top), method, int(repeat))))
        return
    t0 = time.perf_counter()
    cases = [(int(nx), "clamped-edge") for nx in args.sizes.split(",") if nx]
    cases += [(int(nx), "free") for nx in args.free.split(",") if nx]
    results = [run_case(nx, support, args.rounds, not args.no_before) for nx, support in cases]
    text = markdown(results, args)
    print("\n" + text)
    args.out.write_text(text)
    print(f"wrote {args.out} ({time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
