"""Identification at scale: R = 200 coordinates, N = 50,000 columns.

Prints, from one run, the time of ``identify_damping`` (hysteretic, Eq. 21,
and viscous, Eq. 20), of a bare ``numpy.linalg.qr`` of the same ``X^H``, and
of a ``numpy.linalg.pinv``-based implementation of the same equations, as
ratios, plus the peak memory each allocates (tracemalloc, which sees NumPy's
buffers) relative to the size of ``X``.

Targets (issue 2): identification <= 1.5x the bare QR, >= 4x faster than the
pinv version, peak memory < 3x the size of X.

The data are noise-free FRFs of a random 200-DOF model (natural frequencies
1–100 rad/s, 2 % non-proportional damping) at all coordinates for 10 shakers,
5,000 lines in 0.5–110 rad/s, so the estimate can be checked against the truth.

Run: ``python benchmarks/bench_identify.py [--R 200] [--N 50000] [--load-cases 10]``
"""

from __future__ import annotations

import argparse
import tracemalloc

import numpy as np

import specbasis as sb
from _timing import best_time
from specbasis.examples import random_system


def peak_bytes(fn):
    tracemalloc.start()
    tracemalloc.reset_peak()
    base = tracemalloc.get_traced_memory()[0]
    fn()
    peak = tracemalloc.get_traced_memory()[1] - base
    tracemalloc.stop()
    return peak


def pinv_damping(data, M, K, model):
    """The same equations with an SVD pseudoinverse, as one would write them."""
    Xp = np.linalg.pinv(data.X)
    w, F, X = data.omega, data.forces, data.X
    if model == "hysteretic":
        Dc = -1j * ((F + M @ X * w**2) @ Xp - K)
    else:
        Dc = -1j * ((F - K @ X + M @ X * w**2) / w) @ Xp
    return ((Dc + Dc.T) / 2).real


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--R", type=int, default=200)
    p.add_argument("--N", type=int, default=50_000)
    p.add_argument("--load-cases", type=int, default=10)
    p.add_argument("--repeat", type=int, default=3)
    args = p.parse_args(argv)
    R, N, n_in = args.R, args.N, args.load_cases
    n_freq = N // n_in  # N = n_freq * n_in columns
    rng = np.random.default_rng(0)
    results = {}
    for model in ("hysteretic", "viscous"):
        system = random_system(R, rng=rng, damping=model, band=(1.0, 100.0))
        omega = np.linspace(0.5, 110.0, n_freq)
        inputs = np.linspace(0, R - 1, n_in).astype(int)  # shakers spread over the structure
        H = system.frf(omega, coordinates=np.arange(R))[:, :, inputs]
        data = sb.ResponseData.from_frf(H, omega, inputs=inputs)
        del H
        true = system.D if model == "hysteretic" else system.C
        X = data.X
        basis = sb.spectral_basis(X, load_case=data.load_case)
        print(f"\n{model} damping, X: {X.shape} ({n_freq} lines x {n_in} load cases), "
              f"{X.nbytes / 2**20:.0f} MiB; dynamical rank {basis.rank}, "
              f"estimated noise {basis.noise:.1e}")

        def ours(model=model, data=data, system=system):
            return sb.identify_damping(data, system.M, system.K, model=model, weighting="none")

        t_qr, _ = best_time(lambda X=X: np.linalg.qr(X.conj().T), args.repeat)
        t_ours, est = best_time(ours, args.repeat)
        t_pinv, est_p = best_time(
            lambda d=data, s=system, m=model: pinv_damping(d, s.M, s.K, m), 1
        )
        err = np.linalg.norm(est - true) / np.linalg.norm(true)
        err_p = np.linalg.norm(est_p - true) / np.linalg.norm(true)
        mem_ours = peak_bytes(ours) / X.nbytes
        mem_qr = peak_bytes(lambda X=X: np.linalg.qr(X.conj().T)) / X.nbytes
        print(f"  bare numpy.linalg.qr(X^H) : {t_qr:7.2f} s   peak {mem_qr:4.2f} x X")
        print(f"  specbasis.identify_damping: {t_ours:7.2f} s   peak {mem_ours:4.2f} x X"
              f"   rel. error {err:.1e}")
        print(f"  pinv-based same equation  : {t_pinv:7.2f} s   rel. error {err_p:.1e}")
        print(f"  ratio ours / bare QR      : {t_ours / t_qr:5.2f}   (target <= 1.5)")
        print(f"  speed-up over pinv        : {t_pinv / t_ours:5.2f}   (target >= 4)")
        print(f"  peak memory / size of X   : {mem_ours:5.2f}   (target < 3)")
        results[model] = (t_ours / t_qr, t_pinv / t_ours, mem_ours)
    return results


if __name__ == "__main__":
    main()
