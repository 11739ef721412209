"""Write the Nastran fixtures of tests/test_io_fe.py with pyNastran (the tool's own writer).

pyNastran 1.4 needs numpy < 2, so this runs in a separate environment:

    python -m venv /tmp/pyn && /tmp/pyn/bin/pip install pyNastran==1.4.1
    /tmp/pyn/bin/python tests/data/fe/make_fe_files.py

It writes ``model.bdf`` (a bulk data file: grids, a scalar point and four DMIG
matrices), ``model_dense.op4`` and ``model_sparse.op4`` (ASCII OUTPUT4) and
``expected.npz``, the matrices and labels the files must read back to.
"""

from pathlib import Path

import numpy as np
import scipy.sparse as sp

HERE = Path(__file__).resolve().parent
DIRECTIONS = ("X", "Y", "Z", "RX", "RY", "RZ")
# Three grids with in-plane DOFs (X, Y, RZ) and one scalar point: ten coordinates,
# listed here in the order of the labels (grid, then component).
DOFS = [(10, 1), (10, 2), (10, 6), (20, 1), (20, 2), (20, 6), (30, 1), (30, 2), (30, 6),
        (100, 0)]


def label(g, c):
    return str(g) if c == 0 else f"{g}:+{DIRECTIONS[c - 1]}"


def matrices():
    rng = np.random.default_rng(14)
    n = len(DOFS)
    B = rng.standard_normal((n, n)) * (rng.random((n, n)) < 0.4)
    K = B @ B.T + n * np.eye(n)
    K *= 1e4
    M = np.diag(rng.uniform(0.5, 2.0, n))
    M[0, 3] = M[3, 0] = 0.125
    S = K + np.triu(rng.standard_normal((n, n)), 1) * 1e3  # square, unsymmetric
    C = K * (1 + 0.02j)  # complex symmetric (hysteretic: K + iD)
    return {"KAAX": K, "MAAX": M, "KSQ": S, "KCPX": C}


def add(model, name, A, ifo, triangle):
    n = A.shape[0]
    GCj, GCi, re, im = [], [], [], []
    for j in range(n):
        for i in range(n):
            if A[i, j] == 0 or (triangle == "lower" and i < j) or (triangle == "upper" and i > j):
                continue
            GCj.append(DOFS[j])
            GCi.append(DOFS[i])
            re.append(A[i, j].real)
            im.append(A[i, j].imag)
    complex_ = np.iscomplexobj(A)
    model.add_dmig(name, ifo=ifo, tin=4 if complex_ else 2, tout=0, polar=0, ncols=0,
                   GCj=GCj, GCi=GCi, Real=re, Complex=im if complex_ else None)


def main():
    # Imported here: the test run collects this file (doctests) where pyNastran is absent.
    from pyNastran.bdf.bdf import BDF
    from pyNastran.op4.op4 import write_op4

    mats = matrices()
    model = BDF(debug=None)
    for k, g in enumerate((10, 20, 30)):
        model.add_grid(g, [float(k), 0.0, 0.0])
    model.add_spoint([100])
    add(model, "KAAX", mats["KAAX"], 6, "lower")
    add(model, "MAAX", mats["MAAX"], 6, "upper")
    add(model, "KSQ", mats["KSQ"], 1, "both")
    add(model, "KCPX", mats["KCPX"], 6, "lower")
    model.write_bdf(HERE / "model.bdf", size=8)
    K = mats["KAAX"]
    write_op4(HERE / "model_dense.op4", {"KAAX": (6, K), "MAAX": (6, mats["MAAX"])},
              is_binary=False)
    write_op4(HERE / "model_sparse.op4", {"KAAX": (6, sp.coo_matrix(K))}, is_binary=False)
    np.savez(HERE / "expected.npz", labels=np.array([label(*d) for d in DOFS]), **mats)


if __name__ == "__main__":
    main()
