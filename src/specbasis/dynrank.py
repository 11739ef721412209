"""The dynamical rank judged on all coordinates together: bi-whitened singular values.

The paper judges each basis function alone (the Gram–Schmidt residual of one
coordinate against the noise, :func:`specbasis.spectral_basis` with
``method="sequential"``). A direction of ``X`` shared by many coordinates can stand
far above the noise when they are judged together while each coordinate's new part
is near it: with 30 sensors, 2 references and 5 lightly damped modes in the band,
the sequential test says rank 1 at 2 % noise where the data hold 9 terms. This
module judges them together:

1. **Whiten.** Each value ``x_ij`` has a noise variance ``v_ij``: measured
   (coherence, repeats), or the multiplicative model ``ε² |x_ij|²`` of the paper
   (the whole ``|x_ij|²`` for an FRF that is noise only) down to a floor of
   ``(floor · peak)²``, the peak being that FRF's largest magnitude over the band
   (an analyser's dynamic range). Positive scalings ``r_i`` of the rows and ``c_j``
   of the columns are found (Sinkhorn's iteration on ``v``) such that
   ``r_i c_j v_ij`` has every row sum ``N`` and every column sum ``R``: the noise of
   ``Y = diag(√r) X diag(√c)`` then has unit variance on average in every row and
   every column ("bi-whitening").
2. **Count.** The singular values of a noise matrix with such a doubly regular
   variance profile fill the Marchenko–Pastur law, whose upper edge is
   ``√N + √R``; a structural term of ``Y`` stands out beyond it. The dynamical
   rank is the number of singular values of ``Y`` above :data:`EDGE_MARGIN` times
   the edge. Singular values do not depend on the order of the coordinates.
3. **Name the coordinates.** The column-pivoted QR factorisation of ``Y^H``
   (computed as the pivoted Cholesky factorisation of the Gram matrix ``Y Y^H``,
   the same pivots) orders the coordinates by how much new whitened response each
   adds; the first ``rank`` are the coordinates to keep, the others are redundant.

The cost is one pass over ``X`` for the Gram matrix (about a quarter of the QR
factorisation's flops, :func:`scipy.linalg.blas.zherk` in column blocks), a few
passes per Sinkhorn iteration over the real ``|x|²`` and ``O(R³)`` for the rest.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

__all__ = ["EDGE_MARGIN", "NOISE_FLOOR", "RANK_METHODS", "WEAK_MARGIN", "JointRank", "biwhiten",
           "joint_rank", "noise_variances"]

#: Rank tests of :func:`specbasis.spectral_basis`.
RANK_METHODS = ("joint", "sequential")

#: A singular value of the bi-whitened ``X`` counts when it exceeds this many times
#: the Marchenko–Pastur edge ``√N + √R``. For complex Gaussian noise of known
#: variance the largest noise singular value sits at 0.97 of the edge (R = 30,
#: N = 1,000) with a spread (Tracy–Widom) under 1 %; the margin covers that and the
#: few per cent by which the difference estimate of the level can err low.
#: ``benchmarks/bench_rank.py`` measures the right-rank probability.
EDGE_MARGIN = 1.05

#: A term counted by the joint test under this many times its threshold is weak: the
#: component of an identified matrix along it is known to about the inverse of its
#: margin — worse than 10 %, the verdict's limit of a determined matrix, below 10 — so
#: a model that needs it is not unique to the structure unless a fit's information
#: says otherwise (:func:`specbasis.verdict.verdict`). The paper's 3-DOF model over its
#: band: margins 2.4–5 over excitations, spread of K + iD between them 0.89.
WEAK_MARGIN = 10.0

#: The noise model's floor, as a fraction of each FRF's largest magnitude over the
#: band (1e-5, 100 dB: an analyser's dynamic range), as in the refinement.
NOISE_FLOOR = 1e-5

# Sinkhorn stops when the scalings change by less than this (relative); the edge
# moves by about as much, far below the margin.
_SINKHORN_TOL = 1e-4
_SINKHORN_MAX_ITER = 2000

# Pivots whose remaining whitened norm² is within this fraction of the largest are
# ties, broken in coordinate order.
_TIE = 0.1

# Columns per block when forming the Gram matrix of the whitened X (as basis.py).
_BLOCK_ELEMENTS = 2**18


@dataclass(frozen=True, eq=False)
class JointRank:
    """The joint rank test's findings (:attr:`SpectralBasis.joint`).

    Attributes
    ----------
    rank : int
        Number of singular values of the bi-whitened ``X`` above the threshold.
    margins : ndarray, shape (R,)
        Those singular values, descending, in units of the threshold: above 1
        counts, near 1 is marginal.
    edge : float
        The Marchenko–Pastur edge ``√N + √R`` of unit-variance noise.
    threshold : float
        ``EDGE_MARGIN × edge`` (with no noise: the round-off level of the values).
    keep : tuple of int
        The coordinates the data support: the first ``rank`` of the rank-revealing
        (pivoted) order of the whitened ``X``, in that order.
    whitening : str
        ``"variance"`` (measured variances), ``"multiplicative"`` (the level, the
        multiplicative model with its floor) or ``"none"`` (noise-free data: the
        numerical rank of the row-normalised ``X``).
    """

    rank: int
    margins: np.ndarray
    edge: float
    threshold: float
    keep: tuple[int, ...]
    whitening: str


def noise_variances(power: np.ndarray, level: float | np.ndarray, group: np.ndarray,
                    floor: float = NOISE_FLOOR, variance: np.ndarray | None = None) -> np.ndarray:
    """Noise variance of every value: measured, or multiplicative, above the floor.

    Parameters
    ----------
    power : ndarray, float, shape (R, N)
        ``|x_ij|²`` (of ``X`` scaled to magnitudes near 1).
    level : float or ndarray, shape (R, n_groups)
        Relative rms noise ``ε`` of one value: one level, or one per FRF (row and
        load case; 1 for an FRF that is noise only).
    group : ndarray of int, shape (N,)
        Load case of each column, numbered 0, 1, ...
    floor : float
        The floor as a fraction of each FRF's peak magnitude.
    variance : ndarray, shape (R, N), optional
        Measured variances (scaled as ``power``); they replace ``ε² |x|²``.

    Returns
    -------
    ndarray, float, shape (R, N)
    """
    V = (floor**2) * _group_peaks(power, group)[:, group]
    if variance is not None:
        V += variance
    else:
        with np.errstate(over="ignore", invalid="ignore"):  # noise=1e308: inf, read as such
            eps2 = np.square(np.asarray(level, dtype=float))
            V += (eps2[:, group] if eps2.ndim == 2 else eps2) * power
    return V


def _group_peaks(power: np.ndarray, group: np.ndarray) -> np.ndarray:
    """Largest value of each row within each group of columns, shape (R, n_groups).

    A segmented maximum (``np.maximum.reduceat``) over the columns in group order: one
    pass, where ``np.maximum.at`` took 5x longer than the pass (R = 200 x 8,000). Columns
    already in group order (the layout of :meth:`ResponseData.from_frf`) are not copied.
    """
    n_groups = int(group.max()) + 1 if group.size else 1
    peak = np.zeros((power.shape[0], n_groups))
    if group.size == 0:
        return peak
    if np.all(group[1:] >= group[:-1]):
        ordered, sorted_group = power, group
    else:
        order = np.argsort(group, kind="stable")
        ordered, sorted_group = power[:, order], group[order]
    present = np.flatnonzero(np.bincount(sorted_group, minlength=n_groups))
    starts = np.searchsorted(sorted_group, present)
    peak[:, present] = np.maximum.reduceat(ordered, starts, axis=1)
    return peak


def biwhiten(V: np.ndarray, tol: float = _SINKHORN_TOL,
             max_iter: int = _SINKHORN_MAX_ITER) -> tuple[np.ndarray, np.ndarray]:
    """Row and column scalings that make the variance profile doubly regular.

    Parameters
    ----------
    V : ndarray, float, shape (R, N)
        Noise variances, every row and column with a positive entry.

    Returns
    -------
    r : ndarray, shape (R,)
    c : ndarray, shape (N,)
        ``r_i c_j V_ij`` has row sums ``N`` and column sums ``R`` (to ``tol``).

    Notes
    -----
    Sinkhorn's alternating normalisation, which converges for a matrix with
    positive entries (the floor makes them so); each iteration is two
    matrix–vector products with ``V``.
    """
    R, N = V.shape
    # A row or column of zero variance (a dead channel: all its values zero) carries
    # nothing; it is scaled by 0 and the others are balanced among themselves.
    rows, cols = V.sum(axis=1) > 0, V.sum(axis=0) > 0
    if not (rows.all() and cols.all()):
        r, c = np.zeros(R), np.zeros(N)
        if rows.any() and cols.any():
            r[rows], c[cols] = biwhiten(V[np.ix_(rows, cols)], tol, max_iter)
        return r, c
    r = np.ones(R)
    for _ in range(max_iter):
        c = R / (V.T @ r)
        r_new = N / (V @ c)
        change = float(np.max(np.abs(r_new / r - 1.0)))
        r = r_new
        if change < tol:
            break
    return r, R / (V.T @ r)


def _gram(X: np.ndarray, r: np.ndarray, c: np.ndarray) -> np.ndarray:
    """``Y Y^H`` of ``Y = diag(√r) X diag(√c)``, in column blocks (no copy of X)."""
    R, N = X.shape
    step = max(256, _BLOCK_ELEMENTS // max(R, 1))
    sc = np.sqrt(c)
    G = np.zeros((R, R), dtype=complex, order="F")
    for c0 in range(0, N, step):
        Yb = X[:, c0:c0 + step] * sc[c0:c0 + step]
        # herk fills the lower triangle; beta=1 accumulates in place.
        G = sla.blas.zherk(1.0, Yb, beta=1.0, c=G, lower=1, overwrite_c=1)
    G = np.tril(G) + np.tril(G, -1).conj().T
    sr = np.sqrt(r)
    return G * sr[:, None] * sr[None, :]


def _pivots(G: np.ndarray, count: int) -> tuple[int, ...]:
    """The first ``count`` coordinates of the rank-revealing order behind ``G = Y Y^H``.

    Pivoted Cholesky (the pivots of the column-pivoted QR of ``Y^H``), left-looking so
    that ``count`` steps cost ``O(R count²)``. A pivot within :data:`_TIE` of the
    largest remaining diagonal goes to the earliest coordinate: of two sensors side by
    side the first in the file is kept.
    """
    R = G.shape[0]
    d = np.real(np.diag(G)).copy()
    L = np.zeros((R, count), dtype=complex)
    chosen: list[int] = []
    for k in range(count):
        top = float(d.max())
        if not top > 0:
            break
        p = int(np.flatnonzero(d >= (1.0 - _TIE) * top)[0])
        col = G[:, p] - L[:, :k] @ L[p, :k].conj()
        col /= np.sqrt(d[p])
        L[:, k] = col
        d -= np.abs(col) ** 2
        d[p] = -np.inf  # never again
        chosen.append(p)
    return tuple(chosen)


def joint_rank(X: np.ndarray, V: np.ndarray | None, whitening: str,
               tol: float) -> JointRank:
    """Dynamical rank of ``X`` from all coordinates together (module notes).

    Parameters
    ----------
    X : ndarray, complex, shape (R, N)
        Responses scaled to magnitudes near 1.
    V : ndarray, float, shape (R, N), or None
        Noise variances of the values (:func:`noise_variances`); ``None`` for
        noise-free data, when the numerical rank of the row-normalised ``X`` is
        taken, values above ``tol`` times the largest counting.
    whitening : str
        What ``V`` is, for the record (:attr:`JointRank.whitening`).
    tol : float
        Relative round-off level of a singular value.

    Returns
    -------
    JointRank
    """
    R, N = X.shape
    edge = float(np.sqrt(N) + np.sqrt(R))
    if V is None:
        norms = np.sqrt(np.sum(X.real**2 + X.imag**2, axis=1))
        safe = np.where(norms > 0, norms, 1.0)
        s = sla.svdvals(X / safe[:, None], check_finite=False)
        threshold = tol * float(s[0]) if s.size and s[0] > 0 else tol
        G = _gram(X, 1.0 / safe**2, np.ones(N))
        whitening = "none"
    elif not np.isfinite(V).all():
        # Noise beyond the float range (noise=1e308): nothing stands above it.
        return JointRank(rank=0, margins=np.zeros(R), edge=edge, threshold=np.inf, keep=(),
                         whitening=whitening)
    else:
        r, c = biwhiten(V)
        G = _gram(X, r, c)
        lam = sla.eigvalsh(G, check_finite=False)[::-1]
        s = np.sqrt(np.maximum(lam, 0.0))
        threshold = EDGE_MARGIN * edge
    rank = int(np.count_nonzero(s > threshold))
    keep = _pivots(G, rank)
    return JointRank(rank=len(keep), margins=s / threshold, edge=edge,
                     threshold=float(threshold), keep=keep, whitening=whitening)
