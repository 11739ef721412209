"""The output-error model of forced responses: predicted FRFs, their Jacobian and normal matrix.

The identifications of Eqs. (20)–(24) fit one unknown real symmetric matrix (or two,
``K`` and ``D``) in the dynamic stiffness

.. math::

    Z(\\omega) = Z_0(\\omega) + \\sum_k c_k(\\omega)\\, \\Theta_k ,

``Z_0`` the known part (``K - ω²M`` for the damping, ``-ω²M`` for the complex
stiffness, ``K + iωC + iD`` for the mass) and ``c_k`` the frequency factor of each
unknown (``iω`` for viscous damping, ``i`` for hysteretic, ``1`` for stiffness,
``-ω²`` for mass). Here the model predicts the responses themselves,
``x̂_f = Z(ω_f)⁻¹ f_f``, so that a fit minimises the misfit of the FRFs
(output error) rather than of the equations of motion. Its Jacobian is
analytic,

.. math::

    \\partial \\hat x_f / \\partial \\theta_p = -c_k(\\omega_f)\\, H_f B_p \\hat x_f ,
    \\qquad H_f = Z(\\omega_f)^{-1},

``B_p`` the element matrix of parameter ``p`` (a unit symmetric pair ``e_i e_jᵀ +
e_j e_iᵀ`` for a full symmetric unknown, or a user's element such as a damper
between two coordinates).

:class:`Lines` regroups the columns of :class:`~specbasis.ResponseData` by frequency
line (``(L, R, n)`` arrays, ``n`` the load cases of a line), so that ``Z`` is built
and inverted once per line; :class:`OutputErrorModel` predicts, and forms the
gradient and the Gauss–Newton normal matrix for element-wise weights ``w = 1/σ²``:

- exactly, as ``Σ_f Σ_c (Hᴴ diag(w_c) H) ⊗ (x̄_c x_cᵀ)`` by blocks of lines with
  one GEMM each, ``O(L n R⁴)`` operations (``L`` lines, ``n`` load cases);
- or with each line's weights replaced by their best separable (row × column)
  approximation in the logarithm, which makes every line's term one Kronecker
  product, ``O(L R⁴)`` in all, for large ``R`` (a preconditioner: the gradient is
  always exact, so a fit still converges to the exact optimum).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ._linalg import array_sum
from .budget import check_memory
from .data import ResponseData
from .errors import SpecbasisError

__all__ = ["Lines", "OutputErrorModel", "Unknown", "full_symmetric_elements"]

# Bytes of complex temporaries per block of lines in the normal matrix (U and WV blocks).
_BLOCK_BYTES = 2**26
# Bytes of H per block of lines in the fused normal products (a few MB: in cache).
_APPLY_BLOCK_BYTES = 2**22


@dataclass(frozen=True)
class Unknown:
    """One unknown real symmetric matrix of ``Z(ω)``.

    Attributes
    ----------
    name : str
        ``"C"``, ``"D"``, ``"K"`` or ``"M"``.
    coef : numpy.ndarray, complex, shape (L,)
        Its factor ``c(ω)`` at each line: ``iω`` (viscous damping), ``i``
        (hysteretic damping), ``1`` (stiffness) or ``-ω²`` (mass).
    elements : numpy.ndarray, shape (P, R, R), or None
        Real symmetric element matrices: the unknown is ``Σ_p θ_p B_p``. None:
        a full symmetric matrix, ``R(R+1)/2`` parameters.
    """

    name: str
    coef: np.ndarray
    elements: np.ndarray | None = None


def full_symmetric_elements(R: int) -> tuple[np.ndarray, np.ndarray]:
    """Row and column of each parameter of a full symmetric ``R × R`` matrix (upper triangle)."""
    return np.triu_indices(R)


@dataclass(frozen=True, eq=False)
class Lines:
    """The columns of forced-response data regrouped by frequency line.

    Attributes
    ----------
    omega : numpy.ndarray, shape (L,)
        The distinct angular frequencies, rad/s, ascending.
    X, F : numpy.ndarray, complex, shape (L, R, n)
        Measured responses and forces; slot ``j`` of a line holds its ``j``-th
        column in load-case order, zero where a line has fewer columns.
    present : numpy.ndarray of bool, shape (L, n)
        Which slots hold a column.
    load_case : numpy.ndarray of int, shape (L, n)
        Load case of each slot (-1 where empty).
    column : numpy.ndarray of int, shape (L, n)
        Column of the original data of each slot (-1 where empty).
    """

    omega: np.ndarray
    X: np.ndarray
    F: np.ndarray
    present: np.ndarray
    load_case: np.ndarray
    column: np.ndarray

    @classmethod
    def from_data(cls, data: ResponseData, X: np.ndarray | None = None) -> Lines:
        """Group the columns of ``data`` (responses ``X`` instead of ``data.X`` if given)."""
        X = data.X if X is None else X
        w, lc = data.omega, data.load_case
        lines, line = np.unique(w, return_inverse=True)
        order = np.lexsort((lc, line))
        sorted_line = line[order]
        start = np.flatnonzero(np.r_[True, sorted_line[1:] != sorted_line[:-1]])
        counts = np.diff(np.r_[start, sorted_line.size])
        slot = np.empty(order.size, dtype=np.intp)
        slot[order] = np.arange(order.size) - np.repeat(start, counts)
        L, n, R = lines.size, int(counts.max()), data.R
        Xl = np.zeros((L, R, n), dtype=complex)
        Fl = np.zeros((L, R, n), dtype=complex)
        Xl[line, :, slot] = X.T
        Fl[line, :, slot] = data.forces.T
        present = np.zeros((L, n), dtype=bool)
        present[line, slot] = True
        lcl = np.full((L, n), -1, dtype=np.intp)
        lcl[line, slot] = lc
        col = np.full((L, n), -1, dtype=np.intp)
        col[line, slot] = np.arange(w.size)
        return cls(lines, Xl, Fl, present, lcl, col)

    @property
    def L(self) -> int:
        return self.omega.size

    @property
    def R(self) -> int:
        return self.X.shape[1]

    @property
    def n(self) -> int:
        return self.X.shape[2]

    @property
    def n_observations(self) -> int:
        """Complex values measured: ``R`` per present column."""
        return int(self.present.sum()) * self.R

    def to_columns(self, A: np.ndarray) -> np.ndarray:
        """An ``(L, R, n)`` array back in the column layout ``(R, N)`` of the data."""
        N = int(self.present.sum())
        out = np.empty((self.R, N), dtype=A.dtype)
        u, j = np.nonzero(self.present)
        out[:, self.column[u, j]] = A[u, :, j].T
        return out

    def from_columns(self, A) -> np.ndarray:
        """An ``(R, N)`` array (or broadcastable) in the line layout ``(L, R, n)``."""
        N = int(self.present.sum())
        A = np.broadcast_to(np.asarray(A), (self.R, N))
        out = np.zeros((self.L, self.R, self.n), dtype=A.dtype)
        u, j = np.nonzero(self.present)
        out[u, :, j] = A[:, self.column[u, j]].T
        return out

    def peaks(self) -> np.ndarray:
        """Largest ``|x|`` of each FRF (row and load case) over the lines, in the line layout."""
        lc = np.where(self.present, self.load_case, 0)
        n_cases = int(lc.max()) + 1
        peak = np.zeros((self.R, n_cases))
        mag = np.abs(self.X) * self.present[:, None, :]
        for j in range(self.n):
            np.maximum.at(peak.T, lc[:, j], mag[:, :, j])
        return np.transpose(peak[:, lc], (1, 0, 2)) * self.present[:, None, :]


class OutputErrorModel:
    """Predicted responses of ``Z(ω) = Z0(ω) + Σ_k c_k(ω) Θ_k`` and their derivatives.

    Parameters
    ----------
    lines : Lines
        The data, by frequency line.
    Z0 : numpy.ndarray, complex, shape (L, R, R), or callable
        The known part of the dynamic stiffness at each line; or ``omega (b,) ->
        (b, R, R)`` that forms it for a block of lines, so that predictions by
        blocks (:meth:`responses`) never hold an ``(L, R, R)`` array (3.2 GB at
        R = 200 over 5,000 lines).
    unknowns : sequence of Unknown
        The unknown matrices; the parameter vector ``θ`` is theirs concatenated.
    """

    def __init__(self, lines: Lines, Z0, unknowns):
        self.lines = lines
        self.known_part = Z0
        self.unknowns = tuple(unknowns)
        R = lines.R
        self._iu, self._ju = full_symmetric_elements(R)
        self._maps = []  # (R², P_k) sparse map θ_k -> vec(Θ_k)
        sizes = []
        for u in self.unknowns:
            if u.elements is None:
                P = self._iu.size
                rows = np.r_[self._iu * R + self._ju, self._ju * R + self._iu]
                cols = np.r_[np.arange(P), np.arange(P)]
                keep = np.r_[np.ones(P, bool), self._iu != self._ju]
                Lm = sp.csr_array((np.ones(keep.sum()), (rows[keep], cols[keep])),
                                  shape=(R * R, P))
            else:
                P = u.elements.shape[0]
                Lm = sp.csr_array(u.elements.reshape(P, R * R).T)
            self._maps.append(Lm)
            sizes.append(P)
        self.sizes = tuple(sizes)
        self.offsets = np.r_[0, np.cumsum(sizes)]

    @property
    def n_params(self) -> int:
        return int(self.offsets[-1])

    def by_columns(self) -> bool:
        """Whether :meth:`normal` forms the matrix from the Jacobian's columns (a few
        element coefficients, e.g. the modal start's) rather than from the kernel."""
        P, R = self.n_params, self.lines.R
        return all(u.elements is not None for u in self.unknowns) and P * (P + R) < R**3

    def normal_cost(self) -> float:
        """Complex multiply-adds of the exact normal matrix per line: ``n R³ (R + 1)`` from
        the kernel, ``n R P (R + P)`` from the Jacobian's ``P`` columns (:meth:`by_columns`:
        ``H B_p X̂`` for each, then their Gram matrix)."""
        R, n = self.lines.R, self.lines.n
        if self.by_columns():
            return float(R) * self.n_params * (R + self.n_params) * n
        return float(R) ** 3 * (R + 1) * n

    def line_information(self, H: np.ndarray, Xh: np.ndarray, W: np.ndarray) -> np.ndarray:
        """Trace of each line's share of the normal matrix (full symmetric basis), ``(L,)``.

        ``Σ_{r,c} w_rc ‖h_r‖² ‖x_c‖² |c(ω)|²``: where the data say most about the
        unknowns (the resonances, for damping).
        """
        Hn = np.sum(np.abs(H) ** 2, axis=2)
        Xn = np.sum(np.abs(Xh) ** 2, axis=1)
        coef = array_sum(np.abs(u.coef) ** 2 for u in self.unknowns)
        return np.einsum("frc,fr,fc->f", W, Hn, Xn) * coef

    # ------------------------------------------------------------------ parameters

    def matrices(self, theta: np.ndarray) -> list[np.ndarray]:
        """The unknown matrices ``Θ_k`` of the parameters ``θ``."""
        R = self.lines.R
        return [(Lm @ theta[a:b]).reshape(R, R)
                for Lm, a, b in zip(self._maps, self.offsets[:-1], self.offsets[1:], strict=True)]

    def parameters(self, matrices) -> np.ndarray:
        """Parameters whose matrices are closest (Frobenius) to ``matrices`` (exact if in span)."""
        return np.concatenate([self.unknown_parameters(k, A) for k, A in enumerate(matrices)])

    def unknown_parameters(self, k: int, A) -> np.ndarray:
        """Parameters of unknown ``k`` closest (Frobenius) to the matrix ``A``."""
        A = np.asarray(A, dtype=float)
        if self.unknowns[k].elements is None:
            S = (A + A.T) / 2
            return S[self._iu, self._ju]
        return np.linalg.lstsq(self._maps[k].toarray(), A.ravel(), rcond=None)[0]

    def parameter_map(self, k: int) -> sp.csr_array:
        """The sparse map ``θ_k -> vec(Θ_k)`` of unknown ``k``, shape ``(R², P_k)``."""
        return self._maps[k]

    def element_matrices(self, k: int) -> np.ndarray:
        """``(P_k, R, R)``: the element matrix of each parameter of unknown ``k``."""
        R = self.lines.R
        return self._maps[k].toarray().T.reshape(-1, R, R)

    # ------------------------------------------------------------------ model

    @property
    def Z0(self) -> np.ndarray:
        """The known part of ``Z`` at every line, ``(L, R, R)`` complex."""
        return self._known(0, self.lines.L)

    def _known(self, a: int, b: int) -> np.ndarray:
        Z0 = self.known_part
        if callable(Z0):
            return np.asarray(Z0(self.lines.omega[a:b]), dtype=complex)
        return np.array(Z0[a:b], dtype=complex)

    def impedance(self, theta: np.ndarray, a: int = 0, b: int | None = None) -> np.ndarray:
        """``Z(ω)`` at lines ``a:b`` (all by default), ``(b - a, R, R)``."""
        b = self.lines.L if b is None else b
        Z0 = self.known_part
        known = np.asarray(Z0(self.lines.omega[a:b]) if callable(Z0) else Z0[a:b])
        # Real and imaginary parts written in place: a real known part (K - ω²M) and a
        # real or imaginary factor (iω, i, 1, -ω²) cost one real pass each, not the
        # complex conversion and complex products (as much as the inverse at R = 60).
        Z = np.empty(known.shape, dtype=complex)
        if np.iscomplexobj(known):
            Z[...] = known
        else:
            Z.real[...] = known
            Z.imag[...] = 0.0
        for u, Th in zip(self.unknowns, self.matrices(theta), strict=True):
            c = u.coef[a:b]
            if not np.any(c.real):
                Z.imag += c.imag[:, None, None] * Th[None, :, :]
            elif not np.any(c.imag):
                Z.real += c.real[:, None, None] * Th[None, :, :]
            else:
                Z += c[:, None, None] * Th[None, :, :]
        return Z

    def predict(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(H, X̂)``: receptance ``Z⁻¹`` (L, R, R) and predicted responses ``H F`` (L, R, n).

        Raises
        ------
        numpy.linalg.LinAlgError
            ``Z`` is singular at some line (an undamped model at a natural
            frequency); callers treat it as a step to reject.
        """
        H = np.linalg.inv(self.impedance(theta))
        if not np.isfinite(H).all():
            raise np.linalg.LinAlgError("singular impedance")
        return H, H @ self.lines.F

    def responses(self, theta: np.ndarray) -> np.ndarray:
        """``X̂ = Z⁻¹ F`` (L, R, n) alone, by LU solves over blocks of lines: a third of
        :meth:`predict`'s work, and no ``(L, R, R)`` array.

        Raises
        ------
        numpy.linalg.LinAlgError
            ``Z`` is singular at some line.
        """
        L, R, n = self.lines.X.shape
        Xh = np.empty((L, R, n), dtype=complex)
        step = max(1, _BLOCK_BYTES // (16 * R * (2 * R + n)))
        for a in range(0, L, step):
            b = min(L, a + step)
            Xh[a:b] = np.linalg.solve(self.impedance(theta, a, b), self.lines.F[a:b])
        if not np.isfinite(Xh).all():
            raise np.linalg.LinAlgError("singular impedance")
        return Xh

    def jvp(self, H: np.ndarray, Xh: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """``J δ``: the change of ``X̂`` (L, R, n) along the parameter direction ``δ``."""
        return self.linearize(H, Xh, None).jvp(direction)

    def rhs(self, H: np.ndarray, Xh: np.ndarray, W: np.ndarray, E: np.ndarray) -> np.ndarray:
        """``2 Re Jᴴ W e`` (minus half the gradient of ``Σ w |e|²``) for ``e = X - X̂``."""
        return self.linearize(H, Xh, W).rhs(E)

    def linearize(self, H: np.ndarray, Xh: np.ndarray, W: np.ndarray | None) -> Linearization:
        """The Jacobian at ``(H, X̂)`` with weights ``W``, for repeated products."""
        return Linearization(self, H, Xh, W)

    def normal(self, H: np.ndarray, Xh: np.ndarray, W: np.ndarray,
               method: str = "exact", lines=None) -> np.ndarray:
        """Gauss–Newton normal matrix ``2 Re Jᴴ W J`` (P, P).

        ``method="exact"`` uses the weights ``W`` (L, R, n) as they are;
        ``"separable"`` replaces each line's by ``u_r v_c`` fitted to
        ``log W`` (an approximation for large ``R``). ``lines``: only these
        lines (indices), e.g. a sample whose ``W`` carries the sampling weights.

        The ``R² × R²`` kernel is never held whole (``16 R⁴`` bytes: 1.6 GB at
        R = 100): it is formed by chunks of its rows and mapped to the parameters
        chunk by chunk, so that the memory is the ``P × P`` result and one chunk
        (:data:`_BLOCK_BYTES`), checked against ``SPECBASIS_MAX_BYTES``.

        Raises
        ------
        MemoryBudgetError
            The ``P × P`` matrices do not fit the memory budget.
        """
        if lines is not None:
            H, Xh, W = H[lines], Xh[lines], W[lines]
        if self.by_columns():
            # A few element coefficients (the modal start's): from the Jacobian's columns,
            # O(L n R² P), not the kernel's O(L n R⁴).
            return self._normal_by_columns(H, Xh, W, lines)
        # Coefficient products conj(c_a) c_b; unknowns whose products are proportional over
        # the lines share one pass (the complex stiffness: 1, i, -i, 1).
        coefs = [u.coef if lines is None else u.coef[lines] for u in self.unknowns]
        base = coefs[0]
        ratios = []
        for coef in coefs:
            ratio = coef / np.where(base == 0, 1, base)
            if not np.allclose(ratio, ratio[0], rtol=1e-12, atol=0):
                raise SpecbasisError("unknowns: coefficients must be proportional to each other")
            ratios.append(complex(ratio[0]))
        weight = np.abs(base) ** 2
        if method == "exact":
            chunks = self._chunks_exact(H, Xh, W, weight)
        elif method == "separable":
            present = self.lines.present if lines is None else self.lines.present[lines]
            chunks = self._chunks_separable(H, Xh, W, weight, present)
        else:
            raise SpecbasisError(f"method: {method!r} is not 'exact' or 'separable'")
        # The distinct parameter maps (the complex stiffness's K and D share one).
        maps: list[sp.csr_array] = []
        which = []
        for Lm in self._maps:
            k = next((j for j, Lj in enumerate(maps)
                      if Lj.shape == Lm.shape and (Lj != Lm).nnz == 0), None)
            if k is None:
                maps.append(Lm)
                k = len(maps) - 1
            which.append(k)
        Lcat = sp.hstack(maps, format="csr")
        cuts = np.r_[0, np.cumsum([Lj.shape[1] for Lj in maps])]
        products = [np.conj(ra) * rb for ra in ratios for rb in ratios]
        imaginary = any(abs(c.imag) > 0 for c in products)
        P_all, P = int(cuts[-1]), self.n_params
        check_memory(8 * (P * P + P_all * P_all * (2 if imaginary else 1)) + _BLOCK_BYTES,
                     f"refine: the normal matrix of {P} parameters (R = {self.lines.R})",
                     "fewer parameters (elements=) or fewer coordinates")
        AR = np.zeros((P_all, P_all))
        AI = np.zeros((P_all, P_all)) if imaginary else None
        for rows, Tc in chunks:
            # Tc holds the kernel rows ``rows`` of vec(Θ) (pairs (i, j)) against all
            # columns (k, l): A += L[rows]ᵀ Tc L.
            Lr = Lcat[rows]
            AR += np.asarray(Lr.T @ np.asarray(Lcat.T @ Tc.real.T).T)
            if AI is not None:
                AI += np.asarray(Lr.T @ np.asarray(Lcat.T @ Tc.imag.T).T)
        N = np.empty((P, P))
        for a, (ka, ra) in enumerate(zip(which, ratios, strict=True)):
            for b, (kb, rb) in enumerate(zip(which, ratios, strict=True)):
                c = np.conj(ra) * rb
                block = 2.0 * c.real * AR[cuts[ka]:cuts[ka + 1], cuts[kb]:cuts[kb + 1]]
                if AI is not None and c.imag:
                    block = block - 2.0 * c.imag * AI[cuts[ka]:cuts[ka + 1],
                                                      cuts[kb]:cuts[kb + 1]]
                N[self.offsets[a]:self.offsets[a + 1],
                  self.offsets[b]:self.offsets[b + 1]] = block
        return N

    def _normal_by_columns(self, H, Xh, W, lines) -> np.ndarray:
        """``2 Re Jᴴ W J`` with ``J``'s columns ``-c H B_p X̂`` formed by blocks of lines."""
        L, R, n = Xh.shape
        P = self.n_params
        check_memory(8 * P * P + _BLOCK_BYTES, f"refine: the normal matrix of {P} parameters",
                     "fewer element matrices")
        step = max(1, _BLOCK_BYTES // (16 * R * n * 2 * P))
        N = np.zeros((P, P))
        for a in range(0, L, step):
            b = min(L, a + step)
            cols = []
            for u in self.unknowns:
                coef = u.coef[a:b] if lines is None else u.coef[lines][a:b]
                BX = np.einsum("pij,fjc->fpic", u.elements, Xh[a:b], optimize=True)
                J = H[a:b, None] @ BX  # (f, p, R, n)
                cols.append(J * coef[:, None, None, None])
            J = np.concatenate(cols, axis=1).reshape(b - a, P, R * n)
            WJ = J * np.sqrt(W[a:b]).reshape(b - a, 1, R * n)
            WJ = WJ.transpose(1, 0, 2).reshape(P, -1)
            N += 2.0 * (WJ.real @ WJ.real.T + WJ.imag @ WJ.imag.T)
        return N

    def normal_diagonal(self, H: np.ndarray, Xh: np.ndarray, W: np.ndarray) -> np.ndarray:
        """The diagonal of :meth:`normal` (exact weights), ``(P,)``, in ``O(L n R³)``.

        For the matrix-free refinement's Jacobi preconditioner: no ``P × P`` matrix.
        Parameter ``p`` of element ``B_p`` has ``2 Σ_f |c_f|² Σ_rc w_rc |(H B_p x̂)_rc|²``;
        for a unit pair ``e_i e_jᵀ + e_j e_iᵀ`` that is the two one-sided terms
        ``Σ |H_ri|² w_rc |x̂_jc|²`` and their cross term, formed for all ``(i, j)`` at once.
        """
        L, R, n = Xh.shape
        H2, X2 = np.abs(H) ** 2, np.abs(Xh) ** 2
        out = []
        for u in self.unknowns:
            c2 = np.abs(u.coef) ** 2
            if u.elements is not None:
                d = np.empty(u.elements.shape[0])
                for p, B in enumerate(u.elements):
                    J = H @ (B @ Xh)
                    d[p] = 2.0 * float(np.sum(c2[:, None, None] * W * np.abs(J) ** 2))
                out.append(d)
                continue
            # A[i, j] = Σ_f |c|² Σ_rc |H_ri|² w_rc |x_jc|²
            A = np.einsum("fri,frc,fjc->ij", H2 * c2[:, None, None], W, X2, optimize=True)
            cross = np.zeros((R, R), dtype=complex)
            for c in range(n):
                # Σ_r w_rc conj(H_ri) H_rj, then times conj(x_jc) x_ic
                G = np.conj(np.swapaxes(H, 1, 2)) @ (W[:, :, c, None] * c2[:, None, None] * H)
                cross += np.einsum("fij,fj,fi->ij", G, np.conj(Xh[:, :, c]), Xh[:, :, c])
            full = A + A.T + 2.0 * cross.real
            d = 2.0 * full[self._iu, self._ju]
            diag = self._iu == self._ju
            d[diag] = 2.0 * np.diag(A)[self._iu[diag]]
            out.append(d)
        return np.concatenate(out)

    def _row_chunk(self) -> int:
        """Values ``i`` of the kernel's rows ``(i, j)`` formed at once (one chunk's bytes)."""
        R = self.lines.R
        return max(1, min(R, _BLOCK_BYTES // (2 * 16 * R**3)))

    @staticmethod
    def _pairs(Gc: np.ndarray, i0: int, R: int):
        """``G[(i, k), (j, l)]`` of rows ``i0 ..`` as kernel rows ``(i, j)``, columns ``(k, l)``."""
        ci = Gc.shape[0] // R
        T = Gc.reshape(ci, R, R, R).transpose(0, 2, 1, 3).reshape(ci * R, R * R)
        return np.arange(i0 * R, (i0 + ci) * R), T

    def _chunks_exact(self, H, Xh, W, weight):
        """The kernel ``Σ_f weight_f Σ_c vec(Hᴴ diag(w_c) H) vec(x̄_c x_cᵀ)ᵀ`` by chunks of rows.

        Summing over the rows ``r`` first (``Hᴴ diag(w_c) H``, ``O(n R³)`` a line) leaves
        one GEMM of ``O(n R⁴)`` a line, not ``O(R⁵)``.
        """
        L, R, n = Xh.shape
        ci = self._row_chunk()
        step = max(1, _BLOCK_BYTES // (16 * n * R * R * (ci + 2)))
        Xt = Xh.transpose(0, 2, 1)
        for i0 in range(0, R, ci):
            i1 = min(R, i0 + ci)
            G = np.zeros(((i1 - i0) * R, R * R), dtype=complex)
            for a in range(0, L, step):
                b = min(L, a + step)
                Hb = H[a:b]
                Wb = W[a:b] * weight[a:b, None, None]
                Hc = np.conj(np.swapaxes(Hb[:, :, i0:i1], 1, 2))[:, None]  # (f, 1, ci, R)
                # U[f, c, (i,k)] = Σ_r w_rc conj(H_ri) H_rk; V[f, c, (j,l)] = conj(X_jc) X_lc
                U = (Hc @ (np.swapaxes(Wb, 1, 2)[:, :, :, None] * Hb[:, None])).reshape(
                    (b - a) * n, (i1 - i0) * R)
                V = (np.conj(Xt[a:b])[:, :, :, None] * Xt[a:b, :, None, :]).reshape(
                    (b - a) * n, R * R)
                G += U.T @ V
            yield self._pairs(G, i0, R)

    def _chunks_separable(self, H, Xh, W, weight, present):
        """The same with each line's ``w_rc`` replaced by ``u_r v_c`` (least squares in log)."""
        L, R, n = Xh.shape
        logW = np.log(np.maximum(W, np.finfo(float).tiny))
        slots = present
        present = present[:, None, :] & np.ones((1, R, 1), dtype=bool)
        # Two-way fit log w_rc ≈ α_r + β_c over the present slots (one sweep of row then
        # column means is exact for full slots and close otherwise).
        cnt_c = np.maximum(present.sum(axis=1), 1)
        beta = (logW * present).sum(axis=1) / cnt_c  # (L, n)
        resid = np.where(present, logW - beta[:, None, :], 0.0)
        cnt_r = np.maximum(present.sum(axis=2), 1)
        alpha = resid.sum(axis=2) / cnt_r  # (L, R)
        del logW, resid
        u = np.exp(alpha) * weight[:, None]
        v = np.exp(beta) * slots
        uH = u[:, :, None] * H
        ci = self._row_chunk()
        step = max(1, _BLOCK_BYTES // (16 * R * R * (ci + 1)))
        for i0 in range(0, R, ci):
            i1 = min(R, i0 + ci)
            G = np.zeros(((i1 - i0) * R, R * R), dtype=complex)
            for a in range(0, L, step):
                b = min(L, a + step)
                # Σ_r u_r conj(H_ri) H_rk for i in the chunk, Σ_c v_c conj(X_jc) X_lc
                Pc = (np.conj(np.swapaxes(H[a:b, :, i0:i1], 1, 2)) @ uH[a:b]).reshape(
                    b - a, (i1 - i0) * R)
                Qb = ((np.conj(Xh[a:b]) * v[a:b, None, :]) @ np.swapaxes(Xh[a:b], 1, 2)
                      ).reshape(b - a, R * R)
                G.real += Pc.real.T @ Qb.real - Pc.imag.T @ Qb.imag
                G.imag += Pc.real.T @ Qb.imag + Pc.imag.T @ Qb.real
            yield self._pairs(G, i0, R)


class Linearization:
    """Products with the Jacobian ``J`` of :class:`OutputErrorModel` at one point.

    What every product needs (the stacked ``X̂`` and its conjugate) is formed once, so
    that conjugate gradients on ``2 Re Jᴴ W J`` cost two batched and two plain matrix
    products per step, ``O(L n R²)``.
    """

    def __init__(self, model: OutputErrorModel, H: np.ndarray, Xh: np.ndarray, W):
        self.model = model
        self.H, self.Xh, self.W = H, Xh, W
        L, R, n = Xh.shape
        self._flat = np.ascontiguousarray(Xh.transpose(1, 0, 2)).reshape(R, L * n)
        self._XhH = np.ascontiguousarray(np.conj(np.swapaxes(Xh, 1, 2)))

    def jvp(self, direction: np.ndarray) -> np.ndarray:
        """``J δ``, shape (L, R, n)."""
        out = self.H @ self._vx(direction)
        out *= -1.0
        return out

    def _vx(self, direction: np.ndarray) -> np.ndarray:
        """``Σ_k c_k(ω) Δ_k X̂`` (L, R, n): one GEMM per unknown over all lines at once."""
        L, R, n = self.Xh.shape
        VX = np.zeros((L, R, n), dtype=complex)
        for u, Dk in zip(self.model.unknowns, self.model.matrices(direction), strict=True):
            VX += u.coef[:, None, None] * (Dk @ self._flat).reshape(R, L, n).transpose(1, 0, 2)
        return VX

    def rhs(self, E: np.ndarray) -> np.ndarray:
        """``2 Re Jᴴ W e`` for a residual ``e`` (L, R, n)."""
        # Σ_f conj(c_f) H_fᴴ (W e)_f X̂_fᴴ: H_fᴴ (W e)_f first (R² n a line), then one GEMM
        # of the stacked products against the stacked X̂ᴴ (L n R²), never an (L, R, R) array.
        return self._project(np.conj(np.swapaxes(self.H, 1, 2) @ np.conj(self.W * E)))

    def _project(self, Y: np.ndarray) -> np.ndarray:
        """``-2 Re Σ_f conj(c_f) Y_f X̂_fᴴ`` mapped to the parameters, for ``Y = Hᴴ W e``."""
        L, R, n = self.Xh.shape
        out = []
        for k, u in enumerate(self.model.unknowns):
            Lm = self.model.parameter_map(k)
            Ys = (np.conj(u.coef)[:, None, None] * Y).transpose(1, 0, 2).reshape(R, L * n)
            G = -2.0 * np.real(Ys @ self._XhH.reshape(L * n, R))
            out.append(Lm.T @ G.ravel())
        return np.concatenate(out)

    def normal_apply(self, direction: np.ndarray) -> np.ndarray:
        """``2 Re Jᴴ W J δ``: :meth:`rhs` of :meth:`jvp`, the two products with ``H``
        fused by blocks of lines, so that each block of ``H`` is read once while it is
        in cache (``H`` is read twice per product otherwise: 230 MB at R = 60 over
        4,000 lines)."""
        L, R, n = self.Xh.shape
        VX = self._vx(direction)
        Y = np.empty_like(VX)
        step = max(1, _APPLY_BLOCK_BYTES // (16 * R * R))
        for a in range(0, L, step):
            b = min(L, a + step)
            Hb = self.H[a:b]
            # H_fᴴ W_f (J δ)_f with J δ = -H_f V X̂_f
            Y[a:b] = np.conj(np.swapaxes(Hb, 1, 2) @ np.conj(self.W[a:b] * (Hb @ VX[a:b])))
        Y *= -1.0
        return self._project(Y)
