"""Time of the large-model building blocks the tests check only for correctness.

The tests (``tests/test_fe_models.py``, ``tests/test_system_eigen.py``) assert the numbers
of a 10^5-DOF frame and chains against closed forms and dense solves; how long they take is
measured here, never asserted there (a shared machine under load made such limits fail).
Each time is given as a ratio to a baseline measured in the same run on the same matrices:

- building ``grid_frame(185, 185)`` (102,675 DOFs) against converting its own K and M from
  COO to CSR (the least any assembly of that many entries costs);
- the lowest modes by ``System.undamped_modes(n)`` (shift-invert Lanczos) against one sparse
  LU factorisation of ``K + M`` (SuperLU with a minimum-degree ordering of ``A^T + A`` in
  symmetric mode, as ``bench_factorisations.py``: what each shift-invert needs at least once).

Run: ``python benchmarks/bench_scale.py [--repeat 3] [--out benchmarks/results/scale.md]``
"""

from __future__ import annotations

import argparse
import os
import platform
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from _timing import best_time
from specbasis import System
from specbasis.examples import grid_frame


def spring_chain(n: int, k: float = 4.0, m: float = 2.0) -> System:
    """n equal masses on springs, the first to ground (the tests' fixed-free chain)."""
    main = np.full(n, 2 * k)
    main[-1] = k
    K = sp.diags([main, np.full(n - 1, -k), np.full(n - 1, -k)], [0, 1, -1], format="csr")
    return System(sp.identity(n, format="csr") * m, K)


def one_lu(system: System) -> float:
    A = sp.csc_matrix(system.K + system.M)
    return best_time(lambda: spla.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.1,
                                       options={"SymmetricMode": True}), ARGS.repeat)[0]


def rows():
    out = []
    frame_time, frame = best_time(lambda: grid_frame(185, 185), ARGS.repeat)
    coo = (frame.K.tocoo(), frame.M.tocoo())
    convert = best_time(lambda: [A.tocsr() for A in coo], ARGS.repeat)[0]
    out.append((f"grid_frame(185, 185): build, {frame.n} DOFs", frame_time, "COO to CSR of K, M",
                convert))
    for label, system, n in (("chain of 1e5 DOFs: 6 modes", spring_chain(100_000), 6),
                             ("free frame 58 x 58: 8 modes", grid_frame(58, 58), 8),
                             ("free frame 185 x 185: 10 modes", frame, 10)):
        t = best_time(lambda s=system, k=n: s.undamped_modes(n=k), ARGS.repeat)[0]
        out.append((label, t, "one sparse LU of K + M", one_lu(system)))
    return out


def main() -> None:
    lines = [
        "# Large-model building blocks",
        "",
        "Written by `benchmarks/bench_scale.py` (best of "
        f"{ARGS.repeat}; {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        "shared machine). Ratios against a baseline timed in the same run.",
        "",
        "| step | time (s) | baseline | baseline (s) | ratio |",
        "|---|---|---|---|---|",
    ]
    for label, t, base, tb in rows():
        lines.append(f"| {label} | {t:.3g} | {base} | {tb:.3g} | {t / tb:.3g}x |")
    text = "\n".join(lines) + "\n"
    print(text)
    ARGS.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = ARGS.out.with_suffix(".tmp")
    tmp.write_text(text)
    tmp.replace(ARGS.out)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).parent / "results" / "scale.md")
    ARGS = parser.parse_args()
    main()
