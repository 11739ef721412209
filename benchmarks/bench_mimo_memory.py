"""MIMO random test: time and peak memory of the spectral matrices, against scipy in blocks.

A random test of ``n_in`` forces and ``n_out`` responses (white random forces, responses a
fixed mix of them plus 1 % noise), Welch segments of 4,096 samples at 50 % overlap, Hann.
Each method runs in its own child process, which generates the same records (seed 0),
then times the estimation and reports its peak resident memory (``VmHWM``):

* ``specbasis``: ``estimate_frf`` (H1, coherence and variance) of a ``TimeData``;
* ``scipy``: ``scipy.signal.csd`` of the forces with each other and of the responses with
  the forces in blocks of 32 responses (``welch`` for the responses' auto-spectra), the
  peer's way of keeping memory down; then ``H1 = G_yx G_xx^-1``.

The peaks are given as multiples of the records' size and of scipy's peak, the times as
the ratio to scipy's, both methods in the same run. Issue 23's size is 3 x 128 x 2**20
(1.1 GB of records); the default is a size that runs in about a minute on a loaded machine.

Writes ``benchmarks/results/mimo_memory.md`` (``--out``).

Run: ``nice python benchmarks/bench_mimo_memory.py [--inputs 3] [--outputs 32]
[--samples 524288] [--issue-size]``
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

SEGMENT = 4096
BLOCK = 32


def _records(n_in: int, n_out: int, n: int):
    import numpy as np

    rng = np.random.default_rng(0)
    data = np.empty((n_in + n_out, n))
    data[:n_in] = rng.standard_normal((n_in, n))
    mix = rng.standard_normal((n_out, n_in))
    for a in range(0, n_out, 4):   # in blocks: the generation itself stays near the records
        b = min(a + 4, n_out)
        data[n_in + a:n_in + b] = mix[a:b] @ data[:n_in]
        data[n_in + a:n_in + b] += 0.01 * rng.standard_normal((b - a, n))
    return data


def _child(method: str, n_in: int, n_out: int, n: int) -> None:
    import numpy as np
    import scipy.signal  # noqa: F401  (both children import the same before the baseline)

    import specbasis.frfestimate  # noqa: F401
    from _timing import reset_peak, status_bytes

    base = status_bytes("VmRSS")        # the interpreter and libraries, before any record
    data = _records(n_in, n_out, n)
    records = data.nbytes
    fs = 1024.0
    if method == "specbasis":
        from specbasis.frfestimate import estimate_frf
        from specbasis.timedata import TimeData

        labels = [f"{k + 1}:+Z" for k in range(n_in + n_out)]
        td = TimeData(data, fs, labels, [k < n_in for k in range(n_in + n_out)],
                      ["force"] * n_in + ["acceleration"] * n_out)
        del data                   # TimeData shares it (a read-only view): one copy held
    reset_peak()                   # the peak from here on: the estimation's
    t0 = time.perf_counter()
    if method == "specbasis":
        H = estimate_frf(td, segment=SEGMENT, overlap=0.5, window="hann").H
    else:
        from scipy.signal import csd, welch

        x = data[:n_in]
        kw = dict(fs=fs, window="hann", nperseg=SEGMENT, noverlap=SEGMENT // 2)
        Gxx = csd(x[None, :, :], x[:, None, :], **kw)[1]          # (n_in, n_in, n_freq)
        # csd(u, v) = E[conj(U) V]: G_yx[i, j] = E[Y_i conj(X_j)] is csd(x_j, y_i).
        Gxx = np.moveaxis(Gxx, -1, 0)                             # [i, j] = E[X_i conj(X_j)]
        H = np.empty((Gxx.shape[0], n_out, n_in), complex)
        inv = np.linalg.inv(Gxx)
        for a in range(0, n_out, BLOCK):
            y = data[n_in + a:n_in + min(a + BLOCK, n_out)]
            Gyx = np.stack([csd(x[j], y, **kw)[1] for j in range(n_in)], axis=-1)
            Gyx = np.moveaxis(Gyx, 1, 0)                          # (n_freq, block, n_in)
            welch(y, **kw)
            H[:, a:a + y.shape[0]] = Gyx @ inv
        H = H[1:]
    seconds = time.perf_counter() - t0
    print(json.dumps({"seconds": seconds, "peak": status_bytes("VmHWM") - base,
                      "records": records, "h_checksum": float(np.abs(H).sum())}))


def _run(method: str, n_in: int, n_out: int, n: int) -> dict:
    env = dict(os.environ, SPECBASIS_MAX_BYTES=str(16 * 2**30))
    out = subprocess.run([sys.executable, __file__, "--child", method, "--inputs", str(n_in),
                          "--outputs", str(n_out), "--samples", str(n)],
                         capture_output=True, text=True, env=env, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--inputs", type=int, default=3)
    ap.add_argument("--outputs", type=int, default=64)
    ap.add_argument("--samples", type=int, default=2**19)
    ap.add_argument("--issue-size", action="store_true",
                    help="also run issue 23's 3 x 128 x 2**20 once")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--out", type=Path,
                    default=Path(__file__).parent / "results" / "mimo_memory.md")
    args = ap.parse_args()
    if args.child:
        _child(args.child, args.inputs, args.outputs, args.samples)
        return
    sizes = [(args.inputs, args.outputs, args.samples)]
    if args.issue_size:
        sizes.append((3, 128, 2**20))
    rows = []
    for n_in, n_out, n in sizes:
        r = {m: _run(m, n_in, n_out, n) for m in ("scipy", "specbasis")}
        s, p = r["specbasis"], r["scipy"]
        agree = abs(s["h_checksum"] - p["h_checksum"]) / p["h_checksum"]
        rows.append(f"| {n_in} x {n_out} x {n:,} | {s['records'] / 2**20:,.0f} MiB | "
                    f"{s['seconds']:.2f} s | {p['seconds']:.2f} s | "
                    f"{s['seconds'] / p['seconds']:.2f} | {s['peak'] / 2**20:,.0f} MiB "
                    f"({s['peak'] / s['records']:.2f}x) | {p['peak'] / 2**20:,.0f} MiB "
                    f"({p['peak'] / p['records']:.2f}x) | {s['peak'] / p['peak']:.2f} | "
                    f"{agree:.1e} |")
        print(rows[-1], flush=True)
    text = "\n".join([
        "# MIMO random test: time and peak memory of the spectral matrices",
        "",
        f"Welch {SEGMENT:,} samples, 50 % overlap, Hann; H1 of every response. Each method in a "
        "child process that first generates the records (float64, one copy held); peak: the "
        "highest resident size during the estimation (VmHWM, reset just before it) less the "
        "size before any record (interpreter, numpy, scipy): records included. scipy: `csd` "
        "in blocks of 32 responses. Time: the estimation only. Generated by "
        "`benchmarks/bench_mimo_memory.py`.",
        "",
        "| forces x responses x samples | records | specbasis | scipy | time ratio | "
        "specbasis peak | scipy peak | peak ratio | H1 sums agree |",
        "|---|---|---|---|---|---|---|---|---|",
        *rows,
        "",
    ])
    args.out.write_text(text, encoding="utf-8")


if __name__ == "__main__":
    main()
