"""Bootstrap confidence intervals at size: R = 20 coordinates, 2,000 frequency lines.

Prints, from one run, the time of one plain identification (``identify_damping``,
hysteretic, Eq. 21) and of 200 bootstrap resamples of it by
``bootstrap_identify`` (the column-weighted fit, X never copied), as a ratio, and
— for comparison — of the same 200 resamples done the obvious way, by building a
ResponseData of the drawn columns and identifying it (``bootstrap`` with the
library function: one QR per resample). It checks that both give the same
replicates from the same seed.

Target (issue 6): 200 resamples in seconds.

Timings on a shared machine swing with its load; multithreaded BLAS on a loaded
machine slows the small products of one identification far more than the one
large GEMM of the bootstrap, which inflates the plain time and flatters the
ratio. ``OPENBLAS_NUM_THREADS=1`` gives the steadier ratio.

The data: FRFs of a random 20-DOF model (natural frequencies 1–10 rad/s, 2 %
non-proportional hysteretic damping) at all coordinates for one shaker, 2,000
lines in 0.5–11 rad/s, 1 % noise.

Run: ``python benchmarks/bench_bootstrap.py [--R 20] [--lines 2000] [--resamples 200]``
"""

from __future__ import annotations

import argparse
import os

import numpy as np

import specbasis as sb
from _timing import best_time
from specbasis.examples import random_system
from specbasis.uncertainty import bootstrap, bootstrap_identify


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--R", type=int, default=20)
    p.add_argument("--lines", type=int, default=2000)
    p.add_argument("--resamples", type=int, default=200)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--noise", type=float, default=0.01)
    args = p.parse_args(argv)
    R, n_lines, n_b = args.R, args.lines, args.resamples

    system = random_system(R, rng=1, damping="hysteretic", band=(1.0, 10.0))
    omega = np.linspace(0.5, 11.0, n_lines)
    shaker = [R // 3]
    H = system.frf(omega, coordinates=np.arange(R))[:, :, shaker]
    data = sb.ResponseData.from_frf(sb.add_noise(H, args.noise, rng=0), omega, inputs=shaker)
    M, K = system.M, system.K
    opts = dict(model="hysteretic", weighting="column-norm")

    t_plain, D = best_time(lambda: sb.identify_damping(data, M, K, **opts), args.repeat * 3)
    t_fast, fast = best_time(
        lambda: bootstrap_identify("damping", data, M, K, n_resamples=n_b, rng=7, **opts),
        args.repeat,
    )
    t_copy, slow = best_time(
        lambda: bootstrap(sb.identify_damping, data, M, K, n_resamples=n_b, rng=7, **opts), 1
    )
    agree = np.abs(fast.samples - slow.samples).max() / np.abs(slow.samples).max()
    err = np.linalg.norm(D - system.D) / np.linalg.norm(system.D)
    half = float(np.median((fast.upper - fast.lower) / 2))

    print(f"R = {R}, N = {data.N} columns ({n_lines} lines, 1 load case), "
          f"{n_b} resamples, noise {args.noise:g}; OPENBLAS_NUM_THREADS="
          f"{os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}, load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    print(f"plain identification            {t_plain * 1e3:9.2f} ms")
    print(f"bootstrap_identify ({n_b})       {t_fast * 1e3:9.1f} ms   "
          f"ratio {t_fast / t_plain:6.1f} x plain   ({t_fast / t_plain / n_b:.3f} per resample)")
    print(f"copy-and-identify  ({n_b})       {t_copy * 1e3:9.1f} ms   "
          f"ratio {t_copy / t_plain:6.1f} x plain   ({t_copy / t_fast:.1f} x slower than fast)")
    print(f"replicates agree to {agree:.1e} (relative, max)")
    print(f"relative error of D {err:.2e}; median 95 % half-width {half:.2e} "
          f"(max |D| {np.abs(system.D).max():.2e})")


if __name__ == "__main__":
    main()
