"""Small numerical helpers shared across modules: sums, norms, symmetric parts, definiteness.

Each is written once here so that every module computes them the same way:
row and column norms of complex data without an ``(R, N)`` temporary, the
symmetric (and real symmetric) part the paper keeps of identified matrices,
and the definiteness checks of model matrices (dense by eigenvalues, sparse
by the inertia of a symmetric LDLᵀ factorisation, never densified).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = [
    "array_sum",
    "column_norms",
    "definiteness",
    "is_psd_modification",
    "real_symmetric_part",
    "row_norms",
    "symmetric_part",
    "times_pow2",
    "unit_columns",
    "unit_exponent",
]

# Relative eigenvalue tolerances of the definiteness checks (of max |eigenvalue|).
PSD_RTOL = 1e-10
PD_RTOL = 1e-12

# Largest sparse order densified when the LDL^T inertia cannot be read (SuperLU pivoted off
# the diagonal): a dense eigvalsh of that size takes a few seconds.
MAX_DENSE_CHECK = 3000


def array_sum(terms: Iterable[np.ndarray]) -> np.ndarray:
    """The sum of one or more arrays (broadcast as ``+`` does), as an ndarray.

    What ``sum(generator)`` computes, one temporary at a time, without its start value
    ``0``: that made the result ``int | ndarray`` to type checkers, and an empty
    generator a silent ``0`` instead of an error.

    Raises
    ------
    ValueError
        No terms.
    """
    it = iter(terms)
    try:
        total = np.asarray(next(it))
    except StopIteration:
        raise ValueError("array_sum: no terms to add") from None
    for term in it:
        total = total + term
    return total


def unit_exponent(X) -> int:
    """``e`` such that ``X * 2**-e`` has its largest magnitude in [0.5, 1) (0 for zeros).

    Scaling by a power of two is exact, so results computed from the scaled array
    and scaled back are those of the original one, without the overflow of squares
    above ~1e154 or the underflow below ~1e-154 (and of subnormal values).
    """
    X = np.asarray(X)
    if X.size == 0:
        return 0
    peak = float(np.max(np.abs(X.real) + np.abs(X.imag))) if np.iscomplexobj(X) else \
        float(np.max(np.abs(X)))
    if peak == 0 or not np.isfinite(peak):
        # |re| + |im| overflows only within a factor 2 of the largest float.
        return 0 if peak == 0 else 1024
    return int(np.frexp(peak)[1])


def times_pow2(X, e: int):
    """``X * 2**e`` exactly, in steps of at most 2**±1000 (2**e itself need not be a float)."""
    e = int(e)
    while e:
        step = max(-1000, min(1000, e))
        X = X * 2.0**step
        e -= step
    return X


#: Binary exponent of the largest magnitude beyond which norms are taken of a scaled copy:
#: squares of values of 2**±500 stay far from overflow and underflow.
_SAFE_EXPONENT = 500


def unit_columns(X) -> np.ndarray:
    """Each column of ``X`` (m, n) over its 2-norm, at any scale (zero columns stay zero).

    Each column is first scaled by its own power of two (exact), so that the squares of
    the norm neither overflow (values above ~1e154) nor underflow (below ~1e-154).
    """
    X = np.asarray(X)
    parts = (X.real, X.imag) if np.iscomplexobj(X) else (X,)
    peak = np.max(np.maximum.reduce([np.abs(p) for p in parts]), axis=0)
    e = np.where(peak > 0, np.frexp(peak)[1], 0)
    scaled = [np.ldexp(p, -e) for p in parts]
    Xs = scaled[0] + 1j * scaled[1] if len(scaled) == 2 else scaled[0]
    n = np.linalg.norm(Xs, axis=0)
    return Xs / np.where(n > 0, n, 1.0)


def _sum_of_squares(X: np.ndarray, subscripts: str) -> np.ndarray:
    # einsum over the real and imaginary views avoids an (R, N) temporary.
    if not np.iscomplexobj(X):
        return np.einsum(subscripts, X, X)
    return np.einsum(subscripts, X.real, X.real) + np.einsum(subscripts, X.imag, X.imag)


def _norms(X: np.ndarray, subscripts: str) -> np.ndarray:
    e = unit_exponent(X)
    if abs(e) <= _SAFE_EXPONENT:
        return np.sqrt(_sum_of_squares(X, subscripts))
    # Squares of values above ~1e154 overflow, below ~1e-154 underflow: scale exactly.
    return times_pow2(np.sqrt(_sum_of_squares(times_pow2(X, -e), subscripts)), e)


def row_norms(X: np.ndarray) -> np.ndarray:
    """Euclidean norm of each row of a 2-D (complex) array, shape ``(R,)``, at any scale."""
    return _norms(X, "ij,ij->i")


def column_norms(X: np.ndarray) -> np.ndarray:
    """Euclidean norm of each column of a 2-D (complex) array, shape ``(N,)``, at any scale."""
    return _norms(X, "ij,ij->j")


def symmetric_part(A) -> np.ndarray:
    """``(A + Aᵀ) / 2`` as a C-contiguous array (real stays real, complex complex)."""
    A = np.asarray(A)
    return np.ascontiguousarray((A + A.T) / 2)


def real_symmetric_part(A) -> np.ndarray:
    """The paper's ``¼(A + Ā + Aᵀ + A^H)``: the real part of the symmetric part."""
    A = np.asarray(A)
    return np.ascontiguousarray(((A + A.T) / 2).real)


def is_psd_modification(A) -> bool:
    """Whether a (usually low-rank, local) symmetric matrix is positive semi-definite.

    Only the rows and columns it touches are examined (a dense eigvalsh of that
    block); a sparse matrix touching more than :data:`MAX_DENSE_CHECK`
    coordinates is conservatively called not semi-definite.
    """
    if sp.issparse(A):
        touched = np.unique(sp.coo_array(A).coords[0]) if A.nnz else np.array([], np.intp)
        if touched.size == 0:
            return True
        if touched.size > MAX_DENSE_CHECK:
            return False  # conservatively: the result is then checked
        block = A[touched][:, touched].toarray()
    else:
        touched = np.flatnonzero(np.any(A != 0, axis=1))
        if touched.size == 0:
            return True
        block = A[np.ix_(touched, touched)]
    w = np.linalg.eigvalsh(block)
    return bool(w.min() >= -PSD_RTOL * max(np.abs(w).max(), np.finfo(float).tiny))


def definiteness(A, strict: bool) -> tuple[bool, str]:
    """``(ok, detail)``: ``A`` positive definite (strict) or semi-definite, and what was seen.

    Dense matrices are judged by their eigenvalues, sparse ones by the signs of
    the pivots of a symmetric LDLᵀ factorisation (Sylvester's law of inertia),
    densified only when SuperLU pivots off the diagonal and the order is at
    most :data:`MAX_DENSE_CHECK` (otherwise ``(True, "not checked")``).
    """
    if not sp.issparse(A):
        w = np.linalg.eigvalsh(A)
        scale = max(np.abs(w).max(), np.finfo(float).tiny)
        ok = w.min() > PD_RTOL * scale if strict else w.min() >= -PSD_RTOL * scale
        return bool(ok), f"smallest eigenvalue {w.min():.3g}, largest {w.max():.3g}"
    A = sp.csc_array(A, dtype=float)
    scale = float(abs(A).max()) if A.nnz else 0.0
    if scale == 0.0:
        return (not strict), "all entries zero"
    if not strict:
        # Shift a semi-definite matrix to a definite one, so that a zero pivot cannot stop
        # the factorisation; an eigenvalue below -shift still gives a negative pivot.
        A = sp.csc_array(A + PSD_RTOL * scale * sp.eye_array(A.shape[0], format="csc"))
    try:
        lu = spla.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options={"SymmetricMode": True})
    except RuntimeError:
        return False, "singular"
    if not np.array_equal(lu.perm_r, lu.perm_c):
        # SuperLU pivoted off the diagonal: the pivots no longer give the inertia.
        if A.shape[0] > MAX_DENSE_CHECK:
            return True, "not checked"
        return definiteness(A.toarray(), strict)
    # Symmetric permutation, no pivoting: A = P L D L^T P^T with D = diag(U), and by
    # Sylvester's law of inertia the signs of the pivots are those of the eigenvalues.
    d = lu.U.diagonal()
    tol = (PD_RTOL if strict else 0.0) * np.abs(d).max()
    bad = int(np.count_nonzero(d <= tol)) if strict else int(np.count_nonzero(d < 0))
    return bad == 0, f"{bad} non-positive pivot(s) of its LDLᵀ factorisation"
