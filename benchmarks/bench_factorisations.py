"""Sparse direct solvers for one frequency line of the exact sweep, on a 10^5-DOF model.

One line of ``System.frf_sweep(method="exact")`` is a factorisation of the complex
symmetric impedance ``Z = K + iD - omega^2 M`` and a solve for R = 20 unit forces.
Measured in one run, on ``grid_frame(185, 185, support="clamped-edge")`` (102 120
DOFs) with ``D = 0.02 K`` at a mid-band line (and on the real ``K + M``, the matrix the
modal engine factorises once):

1. SuperLU, ``permc_spec="COLAMD"`` (scipy's default; what ``System.frf`` did before),
   with OpenBLAS' default threads and with one BLAS thread (threadpoolctl; SuperLU's
   BLAS calls are on small supernodes, where extra threads only spin);
2. SuperLU, minimum degree on ``A^T + A`` with symmetric mode (ordering every line);
3. SuperLU on the pattern pre-permuted by the first line's ordering,
   ``permc_spec="NATURAL"``, one BLAS thread — what the exact engine does now (the
   reference);
4. UMFPACK (``scikits.umfpack``, if installed): symbolic analysis once, numeric
   factorisation per line, one solve per right-hand side (its API);
5. MKL PARDISO (through the library ``pypardiso`` loads, if installed): complex
   symmetric ``mtype = 6``, analysis once (METIS), numerical factorisation per line;
   and pypardiso's own real API on ``K + M``.

Times are the best of ``--repeat`` lines (factor + solve), with ratios to (3). PARDISO
runs on all cores (MKL threads); SuperLU and UMFPACK on one. A residual check
``||Z X - E|| / (||Z|| ||X||)`` guards each result.

Installing the optional solvers (Debian 12, Python 3.11): ``pip install pypardiso``
(wheels; MKL adds ~1.3 GB to the venv). ``scikit-umfpack`` 0.4.2 builds from source:
``apt-get install libsuitesparse-dev swig`` (and ``libopenblas0-pthread``, else UMFPACK
runs on the reference BLAS); SuiteSparse 5.12 ships no pkg-config file, so write a
``UMFPACK.pc`` (``Cflags: -I/usr/include/suitesparse``, ``Libs: -lumfpack``) into
``PKG_CONFIG_PATH``; the wheel then builds but its SWIG wrapper comes out empty (only the
``free`` functions), so re-run ``swig -python -I/usr/include/suitesparse`` on
``scikits/umfpack/umfpack.i`` and compile the wrapper against ``-lumfpack`` by hand.

Run: ``python benchmarks/bench_factorisations.py [--nx 185] [--repeat 2]``
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import os

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from _timing import best_time
from specbasis.examples import grid_frame

SYM = {"diag_pivot_thresh": 0.1, "options": {"SymmetricMode": True}}



def residual(A, X, B):
    return np.linalg.norm(A @ X - B) / (abs(A).sum(axis=0).max() * np.linalg.norm(X))


def one_blas_thread():
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return contextlib.nullcontext()
    return threadpool_limits(limits=1, user_api="blas")


def superlu_variants(Z, E, repeat):
    rows = {}
    rows["SuperLU COLAMD, default BLAS threads (previous)"] = best_time(
        lambda: spla.splu(Z).solve(E), repeat)
    with one_blas_thread():
        rows.update(superlu_one_thread(Z, E, repeat))
    return rows


def superlu_one_thread(Z, E, repeat):
    rows = {}
    rows["SuperLU COLAMD"] = best_time(lambda: spla.splu(Z).solve(E), repeat)
    rows["SuperLU MMD(A^T+A), symmetric mode"] = best_time(
        lambda: spla.splu(Z, permc_spec="MMD_AT_PLUS_A", **SYM).solve(E), repeat)
    lu = spla.splu(Z, permc_spec="MMD_AT_PLUS_A", **SYM)
    q = np.argsort(lu.perm_c)
    Zp = sp.csc_array(Z[q][:, q])
    Zp.sort_indices()
    Ep = E[q]
    qinv = np.empty_like(q)
    qinv[q] = np.arange(q.size)
    t, Xp = best_time(lambda: spla.splu(Zp, permc_spec="NATURAL", **SYM).solve(Ep), repeat)
    rows["SuperLU pre-permuted, NATURAL (exact engine)"] = (t, Xp[qinv])
    return rows


def umfpack_variant(Z, E, repeat):
    try:
        import scikits.umfpack as um
    except ImportError as exc:
        return {"UMFPACK (scikits.umfpack)": f"not installed ({exc})"}
    family = "zi" if np.iscomplexobj(Z.data) else "di"
    ctx = um.UmfpackContext(family)
    ctx.symbolic(Z)

    def line():
        ctx.numeric(Z)
        return np.column_stack([ctx.solve(um.UMFPACK_A, Z, E[:, j]) for j in range(E.shape[1])])

    return {"UMFPACK, symbolic once (scikits.umfpack)": best_time(line, repeat)}


class Pardiso:
    """Minimal ctypes driver of MKL PARDISO (the mkl_rt that pypardiso loads)."""

    def __init__(self, mtype: int):
        import pypardiso

        self.lib = pypardiso.ps._mkl_pardiso  # the function pointer pypardiso set up
        self.mtype = mtype
        self.pt = np.zeros(64, dtype=np.int64)
        self.iparm = np.zeros(64, dtype=np.int32)
        self.iparm[0] = 1  # iparm set by us
        self.iparm[1] = 2  # METIS nested dissection
        self.iparm[9] = 8 if mtype == 6 else 13  # pivot perturbation 1e-8 / 1e-13
        self.iparm[10] = 0  # no scaling (symmetric types)
        self.iparm[34] = 1  # zero-based indices
        self.perm = np.zeros(0, dtype=np.int32)

    def call(self, phase, A, B=None):
        n = A.shape[0]
        dtype = A.data.dtype
        B = np.zeros((n, 1), dtype=dtype) if B is None else np.asfortranarray(B, dtype=dtype)
        X = np.zeros_like(B, order="F")
        err = ctypes.c_int32(0)
        i32 = ctypes.POINTER(ctypes.c_int32)
        self.lib(self.pt.ctypes.data_as(ctypes.POINTER(ctypes.c_int64)),
                 ctypes.byref(ctypes.c_int32(1)), ctypes.byref(ctypes.c_int32(1)),
                 ctypes.byref(ctypes.c_int32(self.mtype)), ctypes.byref(ctypes.c_int32(phase)),
                 ctypes.byref(ctypes.c_int32(n)), A.data.ctypes.data_as(ctypes.c_void_p),
                 self.ia.ctypes.data_as(i32), self.ja.ctypes.data_as(i32),
                 self.perm.ctypes.data_as(i32), ctypes.byref(ctypes.c_int32(B.shape[1])),
                 self.iparm.ctypes.data_as(i32), ctypes.byref(ctypes.c_int32(0)),
                 B.ctypes.data_as(ctypes.c_void_p), X.ctypes.data_as(ctypes.c_void_p),
                 ctypes.byref(err))
        if err.value != 0:
            raise RuntimeError(f"PARDISO phase {phase} failed with error {err.value}")
        return X

    def setup(self, A):
        self.ia = A.indptr.astype(np.int32)
        self.ja = A.indices.astype(np.int32)
        self.call(11, A)

    def release(self, A):
        self.call(-1, A)


def pardiso_variants(Z, E, S, repeat):
    try:
        import pypardiso
    except ImportError as exc:
        return {"PARDISO (pypardiso)": f"not installed ({exc})"}, {}
    rows = {}
    upper = sp.csr_array(sp.triu(Z, format="csr"))  # mtype 6 takes the upper triangle
    upper.sort_indices()
    solver = Pardiso(mtype=6)
    solver.setup(upper)

    def line():
        solver.call(22, upper)
        return solver.call(33, upper, E)

    rows["PARDISO complex symmetric, analysis once"] = best_time(line, repeat)
    solver.release(upper)
    real = {}
    real["pypardiso.spsolve (real, analysis + factor + solve)"] = best_time(
        lambda: pypardiso.spsolve(sp.csr_array(S), np.ascontiguousarray(E.real)), repeat)
    return rows, real


def report(title, rows, ref_name, A, B):
    print(f"\n{title}")
    ref = rows[ref_name][0]
    for name, value in rows.items():
        if isinstance(value, str):
            print(f"  {name:52s} {value}")
            continue
        t, X = value
        print(f"  {name:52s} {t:7.2f} s   x{ref / t:5.2f} vs reference   "
              f"residual {residual(A, X, B):.1e}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nx", type=int, default=185)
    parser.add_argument("--repeat", type=int, default=2)
    args = parser.parse_args(argv)
    system = grid_frame(args.nx, args.nx, support="clamped-edge")
    n = system.n
    K = sp.csc_array(system.K)
    M = sp.csc_array(system.M)
    w = 0.8  # rad/s, mid-band of bench_condense_speed's clamped-edge band
    Z = sp.csc_array(K * (1 + 0.02j) - w**2 * M)
    Z.sort_indices()
    coords = np.linspace(0, n - 1, 20).round().astype(int)
    E = np.zeros((n, coords.size), dtype=complex)
    E[coords, np.arange(coords.size)] = 1.0
    S = sp.csc_array(K + M)
    print(f"grid_frame({args.nx}, {args.nx}, clamped-edge): n = {n}, nnz(Z) = {Z.nnz}, "
          f"R = {coords.size}; {os.cpu_count()} cores; best of {args.repeat}")

    rows = superlu_variants(Z, E, args.repeat)
    rows.update(umfpack_variant(Z, E, args.repeat))
    pard, real_pard = pardiso_variants(Z, E, S, args.repeat)
    rows.update(pard)
    report("complex impedance, one line (factor + 20 solves):", rows,
           "SuperLU pre-permuted, NATURAL (exact engine)", Z, E)

    Er = np.ascontiguousarray(E.real)
    with one_blas_thread():
        real = {"SuperLU MMD(A^T+A), symmetric mode (modal engine)": best_time(
            lambda: spla.splu(S, permc_spec="MMD_AT_PLUS_A", **SYM).solve(Er), args.repeat)}
    real.update(real_pard)
    real.update({f"{k} (real)": v for k, v in umfpack_variant(S, Er, args.repeat).items()})
    report("real K + M (factor + 20 solves):", real,
           "SuperLU MMD(A^T+A), symmetric mode (modal engine)", S, Er)


if __name__ == "__main__":
    main()
