"""Free–free models and mechanisms in condensation: what the retained coordinates hold and see.

Two questions come up when a model with rigid-body modes (a free–free test
article) is condensed to retained coordinates R, Eqs. (25)–(32):

*Does ``K_SS`` hold the condensed-out part?* With the retained coordinates
fixed, the other coordinates S may still move without stiffness: ``K_SS n = 0``.
For a positive semi-definite ``K`` such a motion also has ``K_RS n = 0``, so
``[0; n]`` is a rigid-body mode (or mechanism) of the whole model that vanishes
at the retained coordinates. When it is decoupled from them in the mass as well
(``M_RS n = 0`` — e.g. the in-plane rigid motion of a plate condensed to its
out-of-plane DOFs) it contributes nothing to the response at R, and the static
transformation is made unique by constraining it, as Nastran's AUTOSPC does:
:class:`ConstrainedSolve` fixes one DOF per motion and removes the motion's
component from every solution (the transformation is M-orthogonal to it).
A motion whose inertia couples to the retained coordinates is refused
(:func:`mechanism_error` names the DOFs it moves most).

*Which modes do the retained coordinates see?* :func:`rotate_clusters` turns
the basis of every group of (nearly) equal eigenvalues — the rigid-body modes,
modes repeated by symmetry — so that its unobserved part vanishes at R;
:func:`select_observed` then takes the lowest modes whose shapes at R are
non-zero and independent of those taken before (SEREP's choice).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.sparse.csgraph import reverse_cuthill_mckee

from .errors import SingularPartitionError, UnobservedMotionWarning
from .sweep.runner import one_blas_thread

__all__ = [
    "COUPLING_RTOL", "NULL_RTOL", "OBSERVED_RTOL", "PIVOT_RTOL", "ConstrainedSolve",
    "FreeMotions", "UnobservedMotionWarning", "describe_dofs", "eigenvalue_scale",
    "factorise", "free_motions", "mechanism_error", "rotate_clusters", "select_observed",
]

#: Smallest |pivot| of an LU factorisation, relative to the largest, below which the
#: factored block is treated as singular (rigid-body motion left).
PIVOT_RTOL = 1e3 * np.finfo(float).eps
#: An eigenvalue of (K_SS, M_SS) below this fraction of the model's eigenvalue scale
#: (:func:`eigenvalue_scale`) is a motion without stiffness. Rounded rigid-body eigenvalues
#: sit near 1e-15 of it; the lowest elastic ones of the models met so far at 1e-4 (SDynPy's
#: beam plate) to 1e-6 (the 1e5-DOF grid frame).
NULL_RTOL = 1e-10
#: A stiffness-free motion couples to the retained coordinates when ``|M_RS n|`` (or
#: ``|K_RS n|``) exceeds this fraction of the largest |entry| of M (K) times ``|n|``.
#: Structural zeros give exactly 0; the mixing of a computed null space about 1e-12.
COUPLING_RTOL = 1e-8
#: A mode is unobserved when its largest |entry| at the retained coordinates is below this
#: fraction of its largest |entry| anywhere, and dependent when its shape there, less its
#: projection on the shapes of the modes taken before, is below this fraction of itself.
OBSERVED_RTOL = 1e-6
# Eigenvalues closer than this (relative) form one cluster whose basis may be rotated.
_CLUSTER_RTOL = 1e-8
# Null spaces of blocks up to this order are found with a dense eigensolver.
_DENSE_NULL_MAX = 2000


def describe_dofs(dofs, labels=None, limit: int = 8) -> str:
    """``"12 (4:+Z), 13 (4:+RX), ..."``: DOF indices with their labels, at most ``limit``."""
    dofs = [int(d) for d in dofs]
    shown = [f"{d} ({labels[d]})" if labels is not None else str(d) for d in dofs[:limit]]
    more = f", ... ({len(dofs)} in all)" if len(dofs) > limit else ""
    return ", ".join(shown) + more


def eigenvalue_scale(K, M) -> float:
    """Median of ``K_ii / M_ii`` over DOFs with both positive (rad²/s²): the spectrum's scale.

    The Rayleigh quotients of the unit vectors bound the highest eigenvalues from below and
    are far above the lowest ones; tolerances on eigenvalues are taken relative to this.
    """
    kd = np.asarray(K.diagonal(), dtype=float)
    md = np.asarray(M.diagonal(), dtype=float)
    ok = (kd > 0) & (md > 0)
    if not ok.any():
        return 1.0
    return float(np.median(kd[ok] / md[ok]))


def factorise(A):
    """``(solve, pivot_ratio)`` for a square block: ``solve`` is None when it is singular.

    Dense blocks by LAPACK's LU, sparse ones by SuperLU; singular when the smallest
    |pivot| is below :data:`PIVOT_RTOL` times the largest.
    """
    perm = None
    if sp.issparse(A):
        # The blocks are symmetric: the symmetric ordering and diagonal pivots, as the sweep
        # and the eigensolver factorise. Its minimum degree is sensitive to the order it
        # starts from (a grid frame's K_SS, 2e4 DOFs, with one DOF removed: 1.65x the fill
        # of K); from reverse Cuthill-McKee's it is steady at K's (K_SS of a 5.8e4-DOF
        # frame: 0.64x the fill and 0.6x the time of the natural start, half COLAMD's fill).
        A = sp.csr_array(A)
        perm = reverse_cuthill_mckee(A, symmetric_mode=True)
        try:
            with one_blas_thread():
                lu = spla.splu(sp.csc_array(A[perm][:, perm]), permc_spec="MMD_AT_PLUS_A",
                               diag_pivot_thresh=0.1, options={"SymmetricMode": True})
        except RuntimeError:
            return None, 0.0
        piv = np.abs(lu.U.diagonal())
    else:
        try:
            with warnings.catch_warnings():
                # Singularity is judged from the pivots, with a message naming the block.
                warnings.simplefilter("ignore", sla.LinAlgWarning)
                lu = sla.lu_factor(A, check_finite=False)
        except (np.linalg.LinAlgError, ValueError):
            return None, 0.0
        piv = np.abs(np.diag(lu[0]))
    ratio = float(piv.min() / max(piv.max(), np.finfo(float).tiny)) if piv.size else 1.0
    if ratio <= PIVOT_RTOL:
        return None, ratio
    if perm is not None:
        def solve(b):
            b = np.asarray(b, dtype=float)
            x = np.empty_like(b)
            with one_blas_thread():  # SuperLU's BLAS calls are small (see one_blas_thread)
                x[perm] = lu.solve(b[perm])
            return x

        return solve, ratio
    return (lambda b: sla.lu_solve(lu, b, check_finite=False)), ratio


def _null_space(Kss, Mss, lam_ref: float) -> np.ndarray:
    """Basis (S, d) of the motions with ``K_SS n = 0`` (eigenvalues of (K_SS, M_SS) ~ 0)."""
    S = Kss.shape[0]
    sparse = sp.issparse(Kss)
    Kc = sp.csr_array(Kss) if sparse else np.asarray(Kss)
    rowmax = (np.asarray(abs(Kc).max(axis=1).toarray()).ravel() if sparse
              else np.abs(Kc).max(axis=1))
    # DOFs without any stiffness (unconnected grid DOFs, drilling rotations): null vectors
    # e_i exactly, found without an eigensolver — Nastran's AUTOSPC case.
    zero = np.flatnonzero(rowmax == 0)
    rest = np.flatnonzero(rowmax != 0)
    unit = np.zeros((S, zero.size))
    unit[zero, np.arange(zero.size)] = 1.0
    blocks = [unit]
    if rest.size:
        Kff = Kc[rest][:, rest] if sparse else Kc[np.ix_(rest, rest)]
        Mff = sp.csr_array(Mss)[rest][:, rest] if sp.issparse(Mss) else \
            np.asarray(Mss)[np.ix_(rest, rest)]
        V = _small_eigenvectors(Kff, Mff, lam_ref)
        full = np.zeros((S, V.shape[1]))
        full[rest] = V
        blocks.append(full)
    return np.hstack(blocks)


def _small_eigenvectors(K, M, lam_ref: float) -> np.ndarray:
    """Eigenvectors of ``K v = lam M v`` with ``|lam| < NULL_RTOL lam_ref`` (M-orthonormal)."""
    n = K.shape[0]
    thr = NULL_RTOL * lam_ref
    if not (sp.issparse(K) or sp.issparse(M)) or n <= _DENSE_NULL_MAX:
        Kd = K.toarray() if sp.issparse(K) else K
        Md = M.toarray() if sp.issparse(M) else M
        try:
            _, V = sla.eigh(Kd, Md, subset_by_value=(-thr, thr))
        except np.linalg.LinAlgError:  # M_SS singular there: Jacobi-scaled K alone
            d = 1.0 / np.sqrt(np.abs(np.diag(Kd)))
            lam, V = np.linalg.eigh(d[:, None] * Kd * d[None, :])
            V = d[:, None] * V[:, np.abs(lam) < NULL_RTOL * max(np.abs(lam).max(), 1e-300)]
        return V
    Kc, Mc = sp.csc_array(K), sp.csc_array(M)
    k = min(8, n - 2)
    while True:
        # Shift-invert about a small negative shift: K + sigma M is definite when K is
        # semi-definite and M definite, and its smallest eigenvalues converge first.
        lam, V = spla.eigsh(Kc, k=k, M=Mc, sigma=-1e-6 * lam_ref, which="LM",
                            v0=np.random.default_rng(0).standard_normal(n))  # reproducible
        small = np.abs(lam) < thr
        if not small.all() or k >= n - 2:
            return V[:, small]
        k = min(2 * k, n - 2)


@dataclass(frozen=True, eq=False)
class FreeMotions:
    """The stiffness-free motions of the condensed-out coordinates, split by coupling.

    Attributes
    ----------
    decoupled : numpy.ndarray, shape (S, d)
        Motions with no coupling to the retained coordinates through K or M,
        M_SS-orthonormal where they have mass.
    coupled : numpy.ndarray, shape (S, c)
        Motions whose inertia (or stiffness) couples to the retained
        coordinates, most strongly coupled first, unit Euclidean norm.
    coupling : numpy.ndarray, shape (c,)
        Relative coupling of each coupled motion (see :data:`COUPLING_RTOL`).
    """

    decoupled: np.ndarray
    coupled: np.ndarray
    coupling: np.ndarray


def free_motions(part, Kss, lam_ref: float) -> FreeMotions:
    """Null motions of ``K_SS`` of a :class:`~specbasis.reductions.Partition`, split by coupling.

    ``part`` gives the blocks (``part.block``) and the full ``M`` and ``K``; ``Kss`` is the
    singular S–S block of the static stiffness.
    """
    Mss = part.block(part.M, "s", "s")
    N = _null_space(Kss, Mss, lam_ref)
    S = N.shape[0]
    if N.shape[1] == 0:
        return FreeMotions(np.zeros((S, 0)), np.zeros((S, 0)), np.zeros(0))
    Q, _ = np.linalg.qr(N)  # Euclidean-orthonormal basis of the null space
    rows = []
    for A in (part.K, part.M):
        Ars = part.block(A, "r", "s")
        scale = float(abs(A).max()) if sp.issparse(A) else float(np.abs(A).max())
        rows.append(np.asarray(Ars @ Q) / max(scale, np.finfo(float).tiny))
    _, s, Vt = np.linalg.svd(np.vstack(rows), full_matrices=True)
    s = np.concatenate([s, np.zeros(Vt.shape[0] - s.size)])
    cpl = s > COUPLING_RTOL
    dec = Q @ Vt[~cpl].T
    # M_SS-orthonormal: the projection that removes them from solutions uses this metric.
    G = dec.T @ (Mss @ dec)
    w, U = np.linalg.eigh(0.5 * (G + G.T))
    if w.size and w.min() > 1e-12 * max(w.max(), 1e-300):
        dec = dec @ (U / np.sqrt(w))
    return FreeMotions(dec, Q @ Vt[cpl].T, s[cpl])


class ConstrainedSolve:
    """``b -> x`` with ``K_SS x = b`` for a ``K_SS`` singular only in decoupled motions N.

    One DOF per motion is constrained to zero (the DOFs where N is best conditioned,
    by a pivoted QR of ``N^T``), the rest of the block is factorised once, and the
    motions' component is removed from every solution, ``x <- x - N (N^T M_SS N)^+
    N^T M_SS x``. The right-hand sides of condensation (``K_SR``, and ``(M T)_S`` for
    IRS) are orthogonal to N, so the constrained solution solves the whole block; the
    projection makes it independent of which DOFs were constrained and gives the
    transformation least kinetic energy.

    Attributes
    ----------
    constrained : numpy.ndarray of int
        Positions, within S, of the constrained DOFs.
    """

    def __init__(self, Kss, Mss, N: np.ndarray):
        d = N.shape[1]
        S = N.shape[0]
        piv = sla.qr(N.T, mode="r", pivoting=True)[1]
        self.constrained = np.sort(piv[:d])
        self.free = np.setdiff1d(np.arange(S), self.constrained)
        f = self.free
        Kff = sp.csr_array(Kss)[f][:, f] if sp.issparse(Kss) else Kss[np.ix_(f, f)]
        self.solve_ff, self.pivot_ratio = factorise(Kff)
        self.N = N
        self.MN = np.asarray(Mss @ N)
        self.Ginv = np.linalg.pinv(N.T @ self.MN)
        self.S = S

    @property
    def ok(self) -> bool:
        """The block left after the constraints is non-singular."""
        return self.solve_ff is not None

    def __call__(self, b):
        b = np.asarray(b, dtype=float)
        x = np.zeros((self.S,) + b.shape[1:])
        x[self.free] = self.solve_ff(b[self.free])
        return x - self.N @ (self.Ginv @ (self.MN.T @ x))


def mechanism_error(what: str, motions: FreeMotions, part, labels=None) -> SingularPartitionError:
    """The refusal of a K_SS whose stiffness-free motions couple to the retained coordinates."""
    s_idx = part.s
    lines, suggest = [], []
    for k in range(min(3, motions.coupled.shape[1])):
        v = np.abs(motions.coupled[:, k])
        order = np.argsort(v)[::-1][:4]
        top = s_idx[order[v[order] >= 0.1 * v.max()]]  # entries of the motion's own order
        lines.append(f"motion {k + 1} moves DOFs {describe_dofs(top, labels)} most")
        suggest += [int(d) for d in top[:2] if int(d) not in suggest]
    n_c = motions.coupled.shape[1]
    n_d = motions.decoupled.shape[1]
    extra = (f" ({n_d} further motion(s), decoupled from the retained coordinates, would be "
             "constrained automatically)") if n_d else ""
    return SingularPartitionError(
        f"{what}: its block at the {s_idx.size} condensed-out coordinates is singular: with "
        f"the retained coordinates fixed, the rest of the model keeps {n_c} rigid-body "
        f"motion(s) or mechanism(s) whose inertia couples to the retained coordinates, so the "
        f"static transformation is not unique{extra}; {'; '.join(lines)}. Retain one of DOFs "
        f"{describe_dofs(suggest, labels)} (one per motion), or give shift=sigma > 0 to "
        "condense K + sigma M (sigma below the band's lowest omega^2)"
    )


def rotate_clusters(lam: np.ndarray, psi: np.ndarray, r: np.ndarray, lam_ref: float,
                    complete: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Modes with each cluster of equal eigenvalues rotated to separate what R sees.

    Within a cluster (eigenvalues within 1e-8 relative, or all below
    ``NULL_RTOL * lam_ref``: the rigid-body modes) any orthonormal basis is a basis of
    modes; the one returned is given by the SVD of the cluster's rows at R, so its
    leading vectors carry all of the cluster's response at R and the rest vanish there.

    Parameters
    ----------
    lam : numpy.ndarray, shape (m,)
        Eigenvalues (rad²/s²), ascending.
    psi : numpy.ndarray, shape (L, m)
        M-orthonormal mode shapes.
    r : numpy.ndarray of int, shape (R,)
        Retained coordinates.
    lam_ref : float
        Eigenvalue scale of the model (:func:`eigenvalue_scale`).
    complete : bool
        False when ``lam`` holds only the lowest modes of a larger model: a cluster
        touching the last eigenvalue may continue beyond it, so it is dropped.

    Returns
    -------
    lam, psi : numpy.ndarray
        Possibly fewer modes (see ``complete``), same eigenvalues, rotated shapes.
    """
    psi = np.array(psi, dtype=float)
    m = lam.size
    floor = NULL_RTOL * lam_ref
    start = 0
    keep = m
    while start < m:
        end = start + 1
        while end < m and (lam[end] <= floor
                           or lam[end] - lam[end - 1] <= _CLUSTER_RTOL * abs(lam[end])):
            end += 1
        if end - start > 1:
            _, _, Vt = np.linalg.svd(psi[r, start:end], full_matrices=True)
            psi[:, start:end] = psi[:, start:end] @ Vt.T
        if end == m and not complete and start > 0:
            keep = start
        start = end
    return lam[:keep], psi[:, :keep]


def select_observed(psi: np.ndarray, r: np.ndarray, n: int) -> tuple[list[int], list[tuple]]:
    """The lowest ``n`` modes the retained coordinates observe, and those skipped on the way.

    A mode is skipped when its shape at R vanishes (largest |entry| there below
    :data:`OBSERVED_RTOL` of its largest anywhere) or is a linear combination of the
    shapes there of the modes already taken (residual below :data:`OBSERVED_RTOL`).

    Returns
    -------
    chosen : list of int
        Column indices of ``psi``, ascending; fewer than ``n`` when the modes given
        do not hold ``n`` observed independent ones.
    skipped : list of (int, str)
        Columns skipped on the way, with ``"unobserved"`` or ``"dependent"``.
    """
    chosen: list[int] = []
    skipped: list[tuple[int, str]] = []
    Q = np.zeros((r.size, 0))
    for j in range(psi.shape[1]):
        if len(chosen) == n:
            break
        v = psi[r, j]
        if np.abs(v).max() <= OBSERVED_RTOL * np.abs(psi[:, j]).max():
            skipped.append((j, "unobserved"))
            continue
        res = v - Q @ (Q.T @ v)
        res = res - Q @ (Q.T @ res)  # twice: once is not enough in floating point
        if np.linalg.norm(res) <= OBSERVED_RTOL * np.linalg.norm(v):
            skipped.append((j, "dependent"))
            continue
        Q = np.column_stack([Q, res / np.linalg.norm(res)])
        chosen.append(j)
    return chosen, skipped
