"""The model's matrices as the engines use them, and the checks every engine applies to a line.

Singular lines are reported through :func:`singular_error`; the condition of a
line is estimated from below by :func:`check_conditioning` (and, near the limit,
one step of Hager's estimator, :func:`hager_step`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from ..errors import SpecbasisError

__all__ = [
    "COND_LIMIT", "DIAG_PIVOT", "EPS", "SUSPECT", "Operators", "check_conditioning",
    "hager_step", "probe_vector", "singular_error", "unit_forces",
]

EPS = np.finfo(float).eps
# A line whose estimated condition number ||Z||_inf ||Z^-1||_inf exceeds this has fewer
# than about one correct digit: the impedance is singular to working precision there.
COND_LIMIT = 0.1 / EPS
# Lines whose first (cheap) condition estimate is within this factor of the limit get one
# more solve to sharpen it (Hager's step).
SUSPECT = 1e-3
# Threshold partial pivoting of SuperLU: prefer the diagonal (Z is complex symmetric, so the
# symmetric ordering stays good) unless it is 10x smaller than the column's largest entry.
DIAG_PIVOT = 0.1


@dataclass
class Operators:
    """The model's matrices, as the engines use them.

    Sparse ones are CSC, what SuperLU takes; products with blocks of 100 vectors were also
    2-6x faster than with CSR (1e5-DOF frame, C- or Fortran-ordered blocks).
    """

    # Dense arrays, or CSC sparse arrays when ``sparse``; C and D may be None.
    M: Any
    K: Any
    C: Any
    D: Any
    n: int
    sparse: bool
    # Row sums of |K|, |M|, |C|, |D|: ||Z(omega)||_inf <= max(rK + rD + w rC + w^2 rM).
    rows: tuple

    @classmethod
    def from_system(cls, system) -> Operators:
        """The matrices of a System, CSC when sparse, with the row sums of their magnitudes."""
        sparse = system.is_sparse

        def conv(a):
            if a is None:
                return None
            return sp.csc_array(a, dtype=float) if sparse else np.asarray(a, dtype=float)

        mats = [conv(a) for a in (system.M, system.K, system.C, system.D)]
        rows = tuple(
            None if a is None else np.asarray(abs(a).sum(axis=1)).ravel() for a in mats
        )
        M, K, C, D = mats
        return cls(M, K, C, D, n=system.n, sparse=sparse, rows=rows)

    def znorm(self, w: np.ndarray) -> np.ndarray:
        """Upper bound of ``||Z(omega)||_inf`` per line, shape (n_freq,)."""
        rM, rK, rC, rD = self.rows
        base = rK if rD is None else rK + rD
        out = np.empty(w.size)
        for f, wf in enumerate(w):
            row = base + (wf * wf) * rM
            if rC is not None:
                row = row + abs(wf) * rC
            out[f] = row.max()
        return out


def singular_error(w: np.ndarray, f: int, detail: str = "") -> SpecbasisError:
    """The error for a line ``f`` where the impedance is singular (``detail`` says how)."""
    return SpecbasisError(
        f"omega: the impedance K + iD + i omega C - omega^2 M is singular at omega[{f}] = "
        f"{w[f]:.6g} rad/s, so the receptance does not exist there{detail}; drop that "
        "frequency line (at 0 rad/s: the model has rigid-body modes or no static stiffness; "
        "elsewhere: an undamped model exactly at a natural frequency)"
    )


def check_conditioning(H, znorm, w, lines, inv_norm=None):
    """Raise for the first line whose estimated condition number says 'singular'.

    ``cond = ||Z||_inf * max(||X_RR||_inf, inv_norm)`` is a lower estimate of
    ``||Z||_inf ||Z^-1||_inf``; ``inv_norm`` (per line) is a further lower bound of
    ``||Z^-1||_inf`` when the engine has one (exact: ``||Z^-1 b||_inf`` for a random
    ``b`` with ``||b||_inf = 1``, which sees a near-null mode even if the coordinates
    do not; modal: from the Ritz values). Above 0.1/eps the line has less than one
    correct digit.
    """
    bad = ~np.isfinite(H).all(axis=(1, 2))
    if bad.any():
        raise singular_error(w, int(lines[np.flatnonzero(bad)[0]]))
    inv = np.abs(H).sum(axis=2).max(axis=1)
    if inv_norm is not None:
        inv = np.maximum(inv, inv_norm)
    cond = znorm * inv
    over = ~(cond <= COND_LIMIT)
    if over.any():
        k = int(np.flatnonzero(over)[0])
        raise singular_error(
            w, int(lines[k]),
            f" to working precision (estimated condition number {cond[k]:.2g} > 0.1/eps)",
        )


def hager_step(solve, x: np.ndarray) -> float:
    """One step of Hager's estimator: ``||Z^-1 sign(x)||_inf`` for ``x = Z^-1 b``.

    Near a singular line ``x`` is dominated by the near-null mode phi, so
    ``sign(x) ~ sign(phi)`` and the result is close to ``max|phi| sum|phi| / gap =
    ||Z^-1||_inf`` (Z is symmetric), where ``||Z^-1 b||_inf`` alone can be ~sqrt(n) low.
    """
    xi = np.sign(x.real) + 0.0j
    xi[xi == 0] = 1.0
    return float(np.abs(solve(xi)).max())


def probe_vector(n: int) -> np.ndarray:
    """Fixed random right-hand side b, ||b||_inf = 1 (for the condition estimate)."""
    b = np.random.default_rng(20240601).uniform(-1.0, 1.0, n)
    return b / np.abs(b).max()


def unit_forces(n: int, coords: np.ndarray, rows: np.ndarray | None = None, dtype=complex):
    """Unit-force columns ``E`` (n, R) at ``coords`` (or at ``rows`` of a permuted system)."""
    E = np.zeros((n, coords.size), dtype=dtype)
    E[coords if rows is None else rows, np.arange(coords.size)] = 1.0
    return E


