"""The impact path against sdypy-FRF: time and peak memory of H1 and coherence from hammer records.

Issue 23, item 6 (its last sentence): the impact path was 1.44x sdypy-FRF's time and held
4.8x the records at its peak, against 1.6x. The same recordings for both, built once and
saved to a temporary ``.npy``: ``--files`` triggered records (one hit each, 1 s at
25.6 kHz, the hit 0.78 ms after the start, as :mod:`specbasis.examples.hammer` writes
them) of a force and ``--responses`` accelerations (the 2-DOF chain's, each with its own
1 % noise).

Each measurement runs in a fresh child process with one BLAS thread: the records are
loaded, the child's resident high-water mark (``VmHWM``) is reset to its RSS through
``/proc/self/clear_refs``, then the job runs (best of ``--repeat``). **Peak** is the
child's VmHWM above its RSS with the records loaded: the job's own working memory, given
as a multiple of the records' size.

* **specbasis**: what ``specbasis frf FILES --window none`` does after reading: each
  file's records as a :class:`~specbasis.TimeData`, :func:`~specbasis.find_impacts`
  (each file one triggered record, a view of its samples), then
  :func:`~specbasis.estimate_frf` of the files' impacts (H1, coherence, variance; each
  file's records averaged where they lie, never concatenated). TimeData shares a
  C-contiguous float64 array as a read-only view, writeable or not (the two rows: the
  user's own arrays, and read-only ones as the readers hand theirs over).
* **sdypy-FRF**: ``FRF(fs, exc, resp, window="none")``, then ``get_FRF("H1")`` and
  ``get_coherence()``: the peer's whole job on the same arrays.
* From the files (one ``.npy`` per record, rows time, force, accelerations): ``specbasis
  frf FILES --excitation 1 --kind accelerance --window none --out frf.npz`` in the child
  (the time row gives fs), against sdypy-FRF on the same files read with ``np.load``.

Time and peak are given as ratios to sdypy-FRF's in the same run.

Writes ``benchmarks/results/impact_frf.md``.

Run: ``python benchmarks/bench_impact_frf.py [--files 40] [--responses 4] [--repeat 3]
[--rounds 3]``
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
FS = 25600


def recordings(n_files, n_responses, seed=0):
    """``(n_files, 1 + n_responses, 25600)``: force, then the accelerations of each hit."""
    from specbasis.examples import HAMMER_SAMPLES, hammer_accelerance, hammer_records

    rng = np.random.default_rng(seed)
    omega = 2 * np.pi * np.fft.rfftfreq(HAMMER_SAMPLES, 1 / FS)
    gains = 0.5 + rng.random(n_responses)         # responses of one shape, other sizes
    out = np.empty((n_files, 1 + n_responses, HAMMER_SAMPLES))
    for k, rows in enumerate(hammer_records(n_files, noise=0.0, seed=seed)):
        force = rows[1]
        acc = np.fft.irfft(hammer_accelerance(omega) * np.fft.rfft(force), n=HAMMER_SAMPLES)
        out[k, 0] = force + 0.01 * force.std() * rng.standard_normal(HAMMER_SAMPLES)
        for j in range(n_responses):
            out[k, 1 + j] = gains[j] * acc + 0.01 * gains[j] * acc.std() * rng.standard_normal(
                HAMMER_SAMPLES)
    return out


# ---------------------------------------------------------------- child side


def specbasis_job(records):
    from specbasis import TimeData, estimate_frf, find_impacts

    n_ch = records.shape[1]
    labels = [f"{k + 1}:+Z" for k in range(n_ch)]
    quantities = ["force"] + ["acceleration"] * (n_ch - 1)
    found = [find_impacts(TimeData(r, FS, labels, quantities=quantities)) for r in records]
    est = estimate_frf(found, window="none", full_output=True)
    return est.frf.omega / (2 * np.pi), est.frf.H[:, :, 0].T, est.coherence[:, :, 0].T


def sdypy_job(records):
    import sdypy.FRF as sdypy_frf

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        peer = sdypy_frf.FRF(FS, exc=records[:, 0], resp=records[:, 1:], resp_type="a",
                             window="none")
        return (peer.get_f_axis()[1:], peer.get_FRF("H1", frf_form="accelerance")[:, 0, 1:],
                peer.get_coherence()[:, 1:])


def cli_job(folder):
    """``specbasis frf`` on the files, in this process, as typed (its result read back)."""
    import contextlib
    import io

    from specbasis.cli import main as specbasis_main
    from specbasis.io import read_frf

    files = sorted(Path(folder).glob("measurements_*.npy"))
    out = Path(folder) / "frf.npz"
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        rc = specbasis_main(["frf", *map(str, files), "--excitation", "1", "--kind",
                             "accelerance", "--window", "none", "--out", str(out), "--quiet"])
    assert rc == 0, rc

    def answer():  # read back after the timing: the peer's job holds its answer in memory
        frf = read_frf(out)
        return frf.omega / (2 * np.pi), frf.H[:, :, 0].T, frf.coherence[:, :, 0].T

    return answer


def sdypy_files_job(folder):
    """sdypy-FRF on the same files, read with np.load (rows time, force, accelerations)."""
    rows = np.array([np.load(f) for f in sorted(Path(folder).glob("measurements_*.npy"))])
    return sdypy_job(rows[:, 1:])


def write_files(folder, records):
    """Each record as a file of rows time, force, accelerations, as the rig writes it."""
    t = np.arange(records.shape[2]) / FS
    for k, r in enumerate(records):
        np.save(Path(folder) / f"measurements_{k + 1:03d}.npy", np.vstack([t, r]))


JOBS = {"sdypy": sdypy_job, "specbasis": specbasis_job, "specbasis-shared": specbasis_job,
        "sdypy-files": sdypy_files_job, "specbasis-cli": cli_job}


def child(kind, path, repeat):
    sys.path.insert(0, str(HERE))
    from _timing import best_time, reset_peak, status_bytes

    records = np.load(path)
    if kind == "specbasis-shared":
        # Read-only records, as the readers hand theirs over (TimeData shares both kinds).
        records.setflags(write=False)
    job = JOBS[kind]
    # A warm-up on two short records: every module the job imports on first use is loaded
    # before the baseline, so the peak is the job's memory, not its imports'.
    warm = np.ascontiguousarray(records[:2, :, :2048])
    if kind in ("specbasis-cli", "sdypy-files"):
        with tempfile.TemporaryDirectory() as tmp:
            write_files(tmp, warm)
            job(tmp)
        folder = Path(path).parent / "files"
        size = records.nbytes
        del records, warm
        records = str(folder)
    else:
        job(warm)
        size = records.nbytes
    base = status_bytes("VmRSS")
    reset = reset_peak()
    seconds, result = best_time(lambda: job(records), repeat)
    peak = status_bytes("VmHWM") - base
    f, H, coherence = result() if callable(result) else result
    out = dict(kind=kind, seconds=seconds, peak=peak, reset=reset,
               records=size)
    np.save(f"{path}.{kind}.npy", np.vstack([f[None].astype(complex), H,
                                              coherence.astype(complex)]))
    print(json.dumps(out))


# ---------------------------------------------------------------- parent side


def run_child(kind, path, repeat):
    env = dict(os.environ)
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        env[var] = "1"
    p = subprocess.run([sys.executable, __file__, "--child", kind, str(path), str(repeat)],
                       capture_output=True, text=True, env=env, check=False)
    if p.returncode != 0:
        raise RuntimeError(f"child {kind} failed:\n{p.stderr}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--files", type=int, default=40, help="triggered records (hits)")
    p.add_argument("--responses", type=int, default=4, help="accelerations per record")
    p.add_argument("--repeat", type=int, default=3, help="runs per child (best taken)")
    p.add_argument("--rounds", type=int, default=3, help="children of every job, in turn")
    p.add_argument("--out", type=Path, default=RESULTS / "impact_frf.md")
    p.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.child:
        child(args.child[0], args.child[1], int(args.child[2]))
        return None
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "records.npy"
        records = recordings(args.files, args.responses)
        np.save(path, records)
        (path.parent / "files").mkdir()
        write_files(path.parent / "files", records)
        del records
        # Rounds of every child in turn: a machine's slow spell falls on every job alike,
        # and the spread of the per-round ratios says how far the ratio can be trusted.
        rounds = [{kind: run_child(kind, path, args.repeat) for kind in JOBS}
                  for _ in range(args.rounds)]
        rows = {kind: min((r[kind] for r in rounds), key=lambda row: row["seconds"])
                for kind in JOBS}
        ours, theirs = (np.load(f"{path}.{k}.npy") for k in ("specbasis", "sdypy"))
        cli = np.load(f"{path}.specbasis-cli.npy")
    # Compared on the lines both give (an estimator may leave out lines it cannot judge).
    n_out = args.responses
    common, a, b = np.intersect1d(np.round(ours[0].real, 6), np.round(theirs[0].real, 6),
                                  return_indices=True)
    h_err = float(np.max(np.abs(ours[1:1 + n_out, a] - theirs[1:1 + n_out, b])
                         / np.abs(theirs[1:1 + n_out, b])))
    c_err = float(np.max(np.abs(ours[1 + n_out:, a] - theirs[1 + n_out:, b])))
    same_cli = bool(np.array_equal(cli, ours))
    base = rows["sdypy"]
    size = base["records"]
    lines = [
        "# The impact path against sdypy-FRF (H1 and coherence from triggered hammer records)",
        "",
        f"`python benchmarks/bench_impact_frf.py --files {args.files} --responses "
        f"{args.responses} --repeat {args.repeat} --rounds {args.rounds}` (issue 23, item 6): "
        f"{args.files} records of 1 force + {args.responses} accelerations, 25,600 samples "
        "each (1 s at 25.6 kHz), "
        f"records {size / 2**20:.1f} MB. Each row one child process, one BLAS thread, best "
        "of the repeats; peak = the child's VmHWM above its RSS once the records are loaded "
        "(the job's working memory), as a multiple of the records' size. Ratios against "
        "sdypy-FRF in the same run.",
        "",
        f"Time: the best of {args.rounds} rounds (each round runs every child in turn); "
        "the ratio's range is that of the rounds' own ratios.",
        "",
        "| job | time (s) | time / sdypy-FRF | ratio's range | peak (MB) | peak / records | "
        "peak / sdypy-FRF's |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    names = {"sdypy": f"sdypy-FRF {_version('sdypy-FRF')}, arrays in memory",
             "specbasis": f"specbasis {_version('specbasis')}, arrays in memory (writeable)",
             "specbasis-shared": "specbasis, read-only arrays in memory",
             "sdypy-files": "sdypy-FRF, reading the files (np.load)",
             "specbasis-cli": "`specbasis frf FILES` (read, FRFs, written)"}
    for kind in JOBS:
        r = rows[kind]
        peer = "sdypy-files" if kind.endswith(("files", "cli")) else "sdypy"
        ref = rows[peer]
        each = [one[kind]["seconds"] / one[peer]["seconds"] for one in rounds]
        lines.append(
            f"| {names[kind]} | {r['seconds']:.3f} | {r['seconds'] / ref['seconds']:.2f} | "
            f"{min(each):.2f}-{max(each):.2f} | {r['peak'] / 2**20:.1f} | "
            f"{r['peak'] / size:.2f} | {r['peak'] / ref['peak']:.2f} |")
    lines += [
        "",
        f"Same answers: H1 to {h_err:.1e} (largest relative difference over the "
        f"{common.size:,} lines both give, every response), coherence to {c_err:.1e}; "
        f"the command line's FRF file {'equals' if same_cli else 'differs from'} the "
        "library's answer bit for bit.",
        "",
        "The file rows are compared with sdypy-FRF reading the same files; the command "
        "line also writes its FRF file (.npz, with coherence and variance).",
        "",
        f"Machine: {platform.machine()}, Python {platform.python_version()}, NumPy "
        f"{np.__version__}; peak reset {'worked' if base['reset'] else 'was refused: peaks '}"
        f"{'' if base['reset'] else 'include the loading'}.",
        "",
    ]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines))
    print("\n".join(lines))
    return rows


def _version(dist):
    from importlib.metadata import version

    return version(dist)


if __name__ == "__main__":
    main()
