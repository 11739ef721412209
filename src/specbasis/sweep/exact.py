"""The exact engine: one LU factorisation of the impedance per frequency line.

Dense models use a batched LAPACK solve; sparse models a SuperLU factorisation on
a union sparsity pattern built once, with the fill-reducing ordering of the first
line reused by every later line (see :mod:`specbasis.sweep`).
"""

from __future__ import annotations

import math
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .operators import (
    COND_LIMIT,
    DIAG_PIVOT,
    EPS,
    SUSPECT,
    Operators,
    check_conditioning,
    hager_step,
    probe_vector,
    singular_error,
    unit_forces,
)
from .runner import Runner, one_blas_thread, split_lines

__all__ = ["exact_sweep"]


def exact_sweep(ops: Operators, w, coords, run: Runner, chunk_size):
    """Receptance ``(n_freq, R, R)`` by one LU per line, and the seconds per stage."""
    t0 = time.perf_counter()
    n_freq = w.size
    lines = np.arange(n_freq)
    if chunk_size is None:
        chunk_size = max(1, math.ceil(n_freq / 64))
    if not ops.sparse:
        # Bound the (chunk, n, n) complex impedance stack to about 256 MB.
        cap = max(1, int(2**28 // (16 * ops.n * ops.n)))
        plan = _DensePlan(ops, w, coords)
        chunks = split_lines(lines, min(chunk_size, cap))
        parts = run.map(_dense_chunk, plan, chunks, "exact sweep", n_freq)
        timings = {"lines": time.perf_counter() - t0}
        return np.concatenate(parts, axis=0), timings
    sparse_plan = _SparsePlan(ops, w, coords)
    H = np.empty((n_freq, coords.size, coords.size), dtype=complex)
    with one_blas_thread():
        # The first line fixes the fill-reducing ordering (and is solved on the way).
        H[0] = sparse_plan.first_line()
        t1 = time.perf_counter()
        rest = lines[1:]
        if rest.size:
            parts = run.map(_sparse_chunk, sparse_plan, split_lines(rest, chunk_size),
                            "exact sweep", n_freq, done=1)
            H[1:] = np.concatenate(parts, axis=0)
        else:
            run.bar.update("exact sweep", 1, n_freq)
    timings = {"ordering": t1 - t0, "lines": time.perf_counter() - t1}
    return H, timings


class _DensePlan:
    def __init__(self, ops, w, coords):
        self.ops = ops
        self.w = w
        self.coords = coords


def _dense_chunk(plan: _DensePlan, lines: np.ndarray) -> np.ndarray:
    ops, w, coords = plan.ops, plan.w, plan.coords
    wl = w[lines]
    Z = ops.K[None, :, :] - (wl**2)[:, None, None] * ops.M[None, :, :]
    Z = Z.astype(complex)
    if ops.D is not None:
        Z += 1j * ops.D[None, :, :]
    if ops.C is not None:
        Z += 1j * wl[:, None, None] * ops.C[None, :, :]
    R = coords.size
    E = unit_forces(ops.n, coords)
    B = np.concatenate([E, probe_vector(ops.n)[:, None]], axis=1)
    # LU without pivot-size checks silently returns garbage for a singular static
    # stiffness (rounding makes the zero pivot tiny, not 0), so test the 0 rad/s lines.
    for k in np.flatnonzero(wl == 0):
        if np.linalg.cond(Z[k]) > 1.0 / (ops.n * EPS):
            raise singular_error(w, int(lines[k]))
    try:
        X = np.linalg.solve(Z, np.broadcast_to(B, (wl.size, *B.shape)))
    except np.linalg.LinAlgError:
        raise singular_error(w, int(lines[_first_singular(Z)])) from None
    H = np.ascontiguousarray(X[:, coords, :R])
    znorm = ops.znorm(wl)
    inv = np.maximum(np.abs(X[:, :, R]).max(axis=1), np.abs(H).sum(axis=2).max(axis=1))
    for k in np.flatnonzero(znorm * inv > SUSPECT * COND_LIMIT):
        inv[k] = max(inv[k], hager_step(lambda v, k=k: np.linalg.solve(Z[k], v), X[k, :, R]))
    check_conditioning(H, znorm, w, lines, inv)
    return H


def _first_singular(Z: np.ndarray) -> int:
    # Error path only: find which line numpy's batched solve stopped at.
    for f in range(Z.shape[0]):
        try:
            np.linalg.solve(Z[f], np.eye(Z.shape[1]))
        except np.linalg.LinAlgError:
            return f
    return 0


class _SparsePlan:
    """Everything an exact sparse line needs that does not depend on the line.

    The union pattern of K, M, C, D (plus the diagonal) is assembled once in
    CSC; each matrix is stored as a data array on that pattern, so the
    impedance of a line is one linear combination of data arrays. After the
    first line the pattern is symmetrically permuted by the fill-reducing
    ordering SuperLU chose for it, and later lines factorise the permuted
    matrix with ``permc_spec="NATURAL"``.
    """

    def __init__(self, ops: Operators, w, coords):
        self.w = w
        self.coords = coords
        self.n = n = ops.n
        mats = {"K": ops.K, "M": ops.M, "C": ops.C, "D": ops.D}
        present = {k: v for k, v in mats.items() if v is not None}
        union = sp.csc_array(sp.eye_array(n, format="csc"))
        for a in present.values():
            union = union + abs(a)
        union = sp.csc_array(union)
        union.sum_duplicates()
        union.sort_indices()
        self.indptr = union.indptr
        self.indices = union.indices
        keys = _keys(union)
        self.data = {}
        for name, a in present.items():
            a = sp.csc_array(a, copy=True)
            a.sum_duplicates()
            a.eliminate_zeros()  # stored zeros are not in the union pattern
            a.sort_indices()
            d = np.zeros(keys.size)
            d[np.searchsorted(keys, _keys(a))] = a.data
            self.data[name] = d
        self.znorm = ops.znorm(w)
        self.rows = coords  # rows of the coordinates in the (permuted) system
        self.b = probe_vector(n)

    def values(self, wf: float) -> np.ndarray:
        d = self.data
        z = (d["K"] - wf * wf * d["M"]).astype(complex)
        if "D" in d:
            z += 1j * d["D"]
        if "C" in d:
            z += (1j * wf) * d["C"]
        return z

    def matrix(self, wf: float) -> sp.csc_array:
        return sp.csc_array((self.values(wf), self.indices, self.indptr), shape=(self.n, self.n))

    def factor(self, f: int, permc_spec: str):
        Z = self.matrix(self.w[f])
        try:
            lu = spla.splu(Z, permc_spec=permc_spec, diag_pivot_thresh=DIAG_PIVOT,
                           options={"SymmetricMode": True})
        except RuntimeError:
            raise singular_error(self.w, f) from None
        # At 0 rad/s a rigid-body mode makes the static stiffness singular, but rounding
        # leaves a pivot of noise level that splu accepts; elsewhere an exactly singular
        # line is reported by splu and a nearly singular one by the condition check.
        if self.w[f] == 0:
            piv = np.abs(lu.U.diagonal())
            if piv.min() <= 1e3 * EPS * piv.max():
                raise singular_error(self.w, f)
        return lu

    def solve(self, lu, znorm: float) -> tuple[np.ndarray, float]:
        """H (R, R) at the coordinates and a lower estimate of ||Z^-1||_inf."""
        R = self.coords.size
        B = np.empty((self.n, R + 1), dtype=complex)
        B[:, :R] = unit_forces(self.n, self.coords, self.rows)
        B[:, R] = self.b
        X = lu.solve(B)
        H = X[self.rows, :R]
        inv = max(float(np.abs(X[:, R]).max()), float(np.abs(H).sum(axis=1).max()))
        if znorm * inv > SUSPECT * COND_LIMIT:
            inv = max(inv, hager_step(lambda v: lu.solve(v), X[:, R]))
        return H, inv

    def first_line(self) -> np.ndarray:
        lu = self.factor(0, "MMD_AT_PLUS_A")
        H, inv = self.solve(lu, self.znorm[0])
        check_conditioning(H[None], self.znorm[:1], self.w, np.array([0]), np.array([inv]))
        # Z Pc = Z[:, q] with q = argsort(perm_c): factorising Z[q][:, q] with the natural
        # order reproduces this fill-in without recomputing the ordering at every line.
        q = np.argsort(lu.perm_c)
        nnz = self.indices.size
        marker = sp.csc_array((np.arange(1, nnz + 1, dtype=float), self.indices, self.indptr),
                              shape=(self.n, self.n))
        permuted = sp.csc_array(marker[q][:, q])
        permuted.sort_indices()
        take = permuted.data.astype(np.int64) - 1
        self.indptr = permuted.indptr
        self.indices = permuted.indices
        self.data = {k: v[take] for k, v in self.data.items()}
        qinv = np.empty_like(q)
        qinv[q] = np.arange(q.size)
        self.rows = qinv[self.coords]
        self.b = self.b[q]
        return H


def _keys(a: sp.csc_array) -> np.ndarray:
    cols = np.repeat(np.arange(a.shape[1], dtype=np.int64), np.diff(a.indptr))
    return cols * a.shape[0] + a.indices.astype(np.int64)


def _sparse_chunk(plan: _SparsePlan, lines: np.ndarray) -> np.ndarray:
    R = plan.coords.size
    H = np.empty((lines.size, R, R), dtype=complex)
    inv = np.empty(lines.size)
    for k, f in enumerate(lines):
        H[k], inv[k] = plan.solve(plan.factor(int(f), "NATURAL"), plan.znorm[f])
    check_conditioning(H, plan.znorm[lines], plan.w, lines, inv)
    return H


