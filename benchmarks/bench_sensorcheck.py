"""What the sensor check costs: at R = 200 sensors, and against one identification.

Prints, from one run:

1. the time and the memory the check allocates itself (``tracemalloc`` peak) at
   R = 200 sensors of a clamped 13 x 13 grid frame (468 DOFs, 32 modes in the band),
   4,000 lines, 3 references, 5 % noise, two sensors swapped — run in a child process,
   so that its peak resident memory is its own;
2. the time of ``identify_damping`` (full output, refined) on correct noisy data of a
   10-mass chain (2,000 lines, 2 references) and of the checks it adds there (the
   modes of M and K and the sensor check), as a ratio.

Timings on a shared machine swing with its load; ``OPENBLAS_NUM_THREADS=1`` gives the
steadier ratio.

Run: ``python benchmarks/bench_sensorcheck.py``
"""

from __future__ import annotations

import resource
import subprocess
import sys
import time
import tracemalloc
import warnings

import numpy as np
import scipy.linalg as sla


def large() -> None:
    from specbasis.examples import grid_frame, grid_frame_dof
    from specbasis.sensorcheck import sensor_suspicion

    nx = ny = 13
    g = grid_frame(nx, ny, support="clamped-edge", sparse=False)
    M, K = np.asarray(g.M), np.asarray(g.K)
    dofs = [grid_frame_dof(nx, ny, i, j, c, "clamped-edge")
            for i in range(1, nx) for j in range(ny) for c in ("u", "v")]
    rng = np.random.default_rng(0)
    sensors = np.sort(rng.choice(dofs, 200, replace=False))
    lam, V = sla.eigh(K, M)
    wn = np.sqrt(lam)
    w = np.linspace(0.5 * wn[0], 1.02 * wn[29], 4000)
    zeta = rng.uniform(0.001, 0.02, wn.size)
    d = 1.0 / (wn**2 - w[:, None] ** 2 + 2j * zeta * wn * w[:, None])
    H = np.einsum("rk,lk,jk->lrj", V[sensors], d, V[sensors[[10, 150, 77]]], optimize=True)
    H *= (1 + 0.05 * rng.uniform(-1, 1, H.shape)) + 0.05j * rng.uniform(-1, 1, H.shape)
    H[:, [20, 130]] = H[:, [130, 20]]
    times = []
    for _ in range(3):
        t = time.perf_counter()
        found = sensor_suspicion(H, w, wn, V[sensors])
        times.append(time.perf_counter() - t)
    tracemalloc.start()
    sensor_suspicion(H, w, wn, V[sensors])
    peak = tracemalloc.get_traced_memory()[1]
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"R = 200, 4,000 lines, 3 references: sensor check {min(times):.3f} s (best of 3), "
          f"{peak / 2**20:.1f} MB allocated by it (the data: {H.nbytes / 2**20:.0f} MB; "
          f"process peak RSS {rss:.0f} MB)")
    print("  found:", [(s.reading, s.coordinates) for s in found])


def ratio() -> None:
    from specbasis import ResponseData, add_noise, identify_damping
    from specbasis.examples import chain
    from specbasis.readings import undamped_modes
    from specbasis.sensorcheck import sensor_suspicion

    n = 10
    s = chain(np.linspace(1, 0.5, n), np.linspace(900, 300, n),
              viscous=np.linspace(0.2, 0.5, n))
    wn = s.natural_frequencies()
    w = np.linspace(0.5 * wn[0], 1.2 * wn[-1], 2000)
    refs = [0, 4]
    H = add_noise(s.frf(w)[:, :, refs], 0.02, np.random.default_rng(1))
    data = ResponseData.from_frf(H, w, inputs=refs)
    warnings.simplefilter("ignore")
    for _ in range(3):
        t = time.perf_counter()
        r = identify_damping(data, s.M, s.K, full_output=True)
        t_id = time.perf_counter() - t
        t = time.perf_counter()
        for _ in range(5):
            sensor_suspicion(H, w, *undamped_modes(s.M, s.K))
        t_check = (time.perf_counter() - t) / 5
        print(f"R = 10, 2,000 lines: identify damping {t_id:.2f} s ({r.verdict}, "
              f"{len(r.suspects)} suspects), its checks {t_check * 1e3:.1f} ms: ratio "
              f"{t_check / t_id:.4f}")


if __name__ == "__main__":
    if sys.argv[1:] == ["--large"]:
        large()
    else:
        subprocess.run([sys.executable, __file__, "--large"], check=True)
        ratio()
