"""Linear structural dynamic models: mass, stiffness and damping matrices.

A :class:`System` holds the matrices of the equations of motion of the paper,
Eqs. (3)/(4),

.. math::

    (-\\omega^2 M + i\\omega C + K + iD)\\, x = f,

and computes what the identification routines need from a known model: the
receptance FRF (by solving, never inverting, the impedance), the undamped
natural frequencies and the mass-normalised mode shapes.

Conventions: angular frequency ``omega`` in rad/s; receptance is
displacement per unit force; FRF arrays are complex with the frequency axis
first, shape ``(n_freq, n_out, n_in)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ._validate import frequencies, impedance_frequencies, index_array, system_matrix
from .edits import apply_changes
from .eigen import MAX_DENSE_EIG, UndampedModes, massless_condensation, undamped_modes
from .errors import ShapeError, SpecbasisError
from .sweep import SweepResult, check_method, run_sweep

__all__ = ["DampedModes", "System"]

# Largest sparse model whose FRF at all coordinates is formed (the result is dense).
_MAX_FULL_SPARSE = 4096

_RIGID_TOL = 1e-6  # |λ| below this fraction of the highest ω_n: a rigid-body mode


@dataclass(frozen=True, eq=False)
class DampedModes:
    """Complex modes of a damped model (:meth:`System.damped_modes`).

    Attributes
    ----------
    eigenvalues : numpy.ndarray, complex, shape (n,)
        Poles ``λ_r`` of ``det(λ² M + λ C + K + iD) = 0``, one per mode (the one
        with a positive imaginary part), by increasing ``|λ|``. Free response:
        ``exp(λ t)``.
    natural_frequencies : numpy.ndarray, shape (n,)
        ``|λ_r|``, rad/s: the undamped natural frequency of each damped mode.
    damping_ratios : numpy.ndarray, shape (n,)
        ``ζ_r = -Re λ_r / |λ_r|``; for hysteretic damping ``η_r / 2`` to first
        order (``η`` the loss factor). Negative: the mode is unstable. NaN for a
        rigid-body mode (``λ = 0``).
    shapes : numpy.ndarray, complex, shape (n, m)
        Column ``r`` is the mode shape ``ψ_r`` at all ``n`` coordinates, scaled
        to unit norm with its largest entry real and positive; ``m = n``, or
        ``rank(M)`` for a singular ``M`` (massless coordinates).
    """

    eigenvalues: np.ndarray
    natural_frequencies: np.ndarray
    damping_ratios: np.ndarray
    shapes: np.ndarray


def _fastest_frequency(M, K) -> float:
    """``sqrt(max eig(K, M))`` in rad/s (0 when ``M`` is not positive definite)."""
    n = M.shape[0]
    try:
        top = sla.eigh((K + K.T) / 2, (M + M.T) / 2, eigvals_only=True,
                       subset_by_index=[n - 1, n - 1])[0]
    except (np.linalg.LinAlgError, ValueError):
        return 0.0
    return float(np.sqrt(max(top, 0.0)))


class System:
    """Linear structural dynamic model ``(M, C, K, D)``.

    Parameters
    ----------
    M : array_like or scipy.sparse matrix, shape (n, n)
        Mass matrix, real symmetric.
    K : array_like or scipy.sparse matrix, shape (n, n)
        Stiffness matrix, real symmetric.
    C : array_like or scipy.sparse matrix, shape (n, n), optional
        Viscous damping matrix (force per velocity), real symmetric.
    D : array_like or scipy.sparse matrix, shape (n, n), optional
        Hysteretic (structural) damping matrix (force per displacement, acting
        in quadrature), real symmetric. ``C`` and ``D`` may both be given.
    retained : sequence of int, length n, optional
        For a condensed model: the zero-based indices, in a larger model, of
        the coordinates this model keeps (one per coordinate, all distinct).
        Only stored.

    Attributes
    ----------
    M, K : numpy.ndarray or scipy.sparse.csr_array, shape (n, n)
        Mass and stiffness matrices (float).
    C, D : numpy.ndarray or scipy.sparse.csr_array, shape (n, n), or None
        Viscous and hysteretic damping; None when absent.
    retained : tuple of int or None
        Coordinates of the larger model kept by a condensed model.

    Raises
    ------
    MatrixPropertyError
        A matrix is not square, not real or not symmetric.
    ShapeError
        The matrices have different orders, or ``retained`` is malformed.
    NonFiniteError
        A matrix holds NaN or infinite values.

    Notes
    -----
    If any matrix is sparse the whole model is stored sparse (CSR), so that
    large finite-element models stay sparse; otherwise it is dense.
    """

    def __init__(self, M, K, C=None, D=None, retained: Sequence[int] | None = None):
        sparse = any(sp.issparse(a) for a in (M, K, C, D) if a is not None)
        M = system_matrix("M", M, allow_sparse=True)
        n = M.shape[0]
        mats = {"M": M}
        for name, value in (("K", K), ("C", C), ("D", D)):
            if value is None:
                mats[name] = None
                continue
            mat = system_matrix(name, value, allow_sparse=True)
            if mat.shape != M.shape:
                raise ShapeError(
                    f"{name}: has shape {mat.shape} but M has shape {M.shape}; every matrix "
                    f"of a System must have the same order n = {n}"
                )
            mats[name] = mat
        for name, mat in mats.items():
            if mat is not None:
                mats[name] = (
                    sp.csr_array(mat, dtype=float) if sparse else np.asarray(mat, dtype=float)
                )
        self.M = mats["M"]
        self.K = mats["K"]
        self.C = mats["C"]
        self.D = mats["D"]
        self.retained = None if retained is None else _retained(retained, n)

    @property
    def n(self) -> int:
        """Order of the model (number of coordinates)."""
        return int(self.M.shape[0])

    @property
    def is_sparse(self) -> bool:
        """True when the matrices are stored as scipy.sparse arrays."""
        return sp.issparse(self.M)

    def __repr__(self) -> str:
        damping = [name for name in ("C", "D") if getattr(self, name) is not None]
        parts = [f"n={self.n}", "sparse" if self.is_sparse else "dense"]
        parts.append("damping=" + ("+".join(damping) if damping else "none"))
        if self.retained is not None:
            parts.append(f"retained={len(self.retained)} coordinates")
        return f"System({', '.join(parts)})"

    # ------------------------------------------------------------------ response

    def impedance(self, omega) -> np.ndarray:
        """Dynamic stiffness ``Z(omega) = K + iD + i omega C - omega^2 M``.

        Parameters
        ----------
        omega : array_like, shape (n_freq,)
            Angular frequencies in rad/s.

        Returns
        -------
        Z : numpy.ndarray, complex, shape (n_freq, n, n)
            Impedance (force per displacement) at each frequency.

        Raises
        ------
        SpecbasisError
            The model is sparse (a dense stack would not fit in memory for
            large models; :meth:`frf` solves the sparse system directly).
        """
        if self.is_sparse:
            raise SpecbasisError(
                "impedance: is only built for dense models, but this System is sparse "
                f"(n = {self.n}); use System.frf, which factorises the sparse impedance "
                "frequency by frequency"
            )
        w = frequencies("omega", omega)
        return self._dense_impedance(w)

    def _dense_impedance(self, w: np.ndarray) -> np.ndarray:
        Z = self.K[None, :, :] - (w**2)[:, None, None] * self.M[None, :, :]
        Z = Z.astype(complex)
        if self.D is not None:
            Z += 1j * self.D[None, :, :]
        if self.C is not None:
            Z += 1j * w[:, None, None] * self.C[None, :, :]
        return Z

    def frf(
        self,
        omega,
        coordinates: Sequence[int] | np.ndarray | None = None,
        method: str = "auto",
        **options,
    ) -> np.ndarray:
        """Receptance FRF ``H(omega) = Z(omega)^{-1}``, by solving the full system.

        Parameters
        ----------
        omega : array_like, shape (n_freq,)
            Angular frequencies in rad/s. A 0 rad/s line is allowed when the
            static stiffness ``K + iD`` is nonsingular.
        coordinates : sequence of int, length R, optional
            Zero-based coordinates at which to return the FRF (responses and
            unit forces both at these coordinates). Default: all ``n`` (for
            sparse models only up to n = 4096, as the result is dense).
        method : {"auto", "exact", "modal"}
            ``"exact"`` solves the full impedance at every line (dense: one
            batched LU solve; sparse: a sparse LU per line, reusing the
            sparsity pattern and the fill-reducing ordering). ``"modal"``
            solves a Galerkin-reduced model (modes plus Krylov vectors) with
            an error estimate below ``rtol``, falling back to exact with a
            :class:`specbasis.sweep.SweepWarning` when it cannot.
            ``"auto"``: exact for dense models, small sparse ones or few
            lines, otherwise modal (rule: :data:`specbasis.sweep.AUTO_RULE`).
        **options
            Keyword options of :meth:`frf_sweep` (``rtol``, ``executor``,
            ``progress``, ``chunk_size``, ``cutoff``, ``max_basis``).

        Returns
        -------
        H : numpy.ndarray, complex, shape (n_freq, R, R)
            Receptance (displacement per unit force); ``H[f, i, j]`` is the
            response at ``coordinates[i]`` to a unit force at
            ``coordinates[j]`` at ``omega[f]``. ``R = n`` without coordinates.

        Raises
        ------
        ShapeError, NonFiniteError, EmptyDataError
            ``omega`` is not a finite real 1-D array, or ``coordinates`` are
            out of range, duplicated or not integers.
        SpecbasisError
            Unknown ``method`` or bad option, or the impedance is singular
            (to working precision) at some frequency, e.g. 0 rad/s for a
            model with rigid-body modes, or an undamped model exactly at a
            natural frequency; the message names the line. A top frequency
            whose ``omega² M`` (or square) is beyond the float range.

        Notes
        -----
        Only the ``R`` unit-force columns ``E`` are solved for, ``Z X = E``,
        and the rows of ``X`` at the coordinates are kept: this is the RR
        block of ``Z^{-1}``, the dynamically condensed receptance of the
        paper's Eqs. (25)-(32), obtained without forming ``Z_SS^{-1}``.

        Examples
        --------
        >>> from specbasis.examples import chain
        >>> s = chain([1.0, 1.0, 1.0], [100.0, 100.0, 100.0])   # three masses on springs, grounded
        >>> s.natural_frequencies().round(4)                       # rad/s
        array([ 4.4504, 12.4698, 18.0194])
        >>> s.frf([1.0, 2.0], coordinates=[0, 2]).shape            # (n_freq, R, R) receptance
        (2, 2, 2)
        """
        return self.frf_sweep(omega, coordinates=coordinates, method=method, **options).H

    def frf_sweep(
        self,
        omega,
        coordinates: Sequence[int] | np.ndarray | None = None,
        method: str = "auto",
        *,
        rtol: float = 1e-6,
        executor=None,
        progress: bool | None = None,
        chunk_size: int | None = None,
        cutoff: float = 2.0,
        max_basis: int | None = None,
    ) -> SweepResult:
        """Band FRF at chosen coordinates, with how it was computed.

        Parameters
        ----------
        omega, coordinates, method
            As :meth:`frf`.
        rtol : float
            ``"modal"``: largest acceptable estimated relative error of a
            line, ``||H_f - H_f^exact||_F / ||H_f^exact||_F``, 0 < rtol < 1.
        executor : None, concurrent.futures.Executor or dask.distributed.Client
            Runs chunks of frequency lines (SuperLU and LAPACK release the
            GIL, so a ``ThreadPoolExecutor`` runs them in parallel); None:
            serially in this thread.
        progress : bool or None
            Progress line on stderr; None: on the display that is on (the
            command line's), else only on a terminal and only for sweeps
            taking more than about 2 s.
        chunk_size : int, optional
            Frequency lines per chunk.
        cutoff : float
            ``"modal"``: modes up to ``cutoff * max|omega|`` enter the basis.
        max_basis : int, optional
            ``"modal"``: largest basis before falling back to exact.

        Returns
        -------
        SweepResult
            ``.H``: complex receptance, shape ``(n_freq, R, R)`` (as
            :meth:`frf`); ``.method``: the engine used (``"exact"`` or
            ``"modal"``); ``.error_estimate``: modal, estimated max relative
            error over the lines (None for exact); ``.line_errors``: the
            same per line, shape ``(n_freq,)``; ``.n_modes``,
            ``.basis_size``; ``.timings``: seconds per stage; ``.notes``.

        Raises
        ------
        SpecbasisError
            As :meth:`frf`.

        See Also
        --------
        specbasis.sweep.run_sweep : the engines, the basis and the error estimate.
        """
        method = check_method(method)
        w = frequencies("omega", omega)
        impedance_frequencies("omega", float(np.abs(w).max(initial=0.0)), self.M, self.C)
        if coordinates is None and self.is_sparse and self.n > _MAX_FULL_SPARSE:
            raise SpecbasisError(
                f"coordinates: is required for a sparse model of order n = {self.n} > "
                f"{_MAX_FULL_SPARSE}; the FRF at all coordinates would be a dense "
                f"{self.n} x {self.n} matrix per line"
            )
        coords = _coordinates(coordinates, self.n)
        return run_sweep(
            self, w, coords, method, rtol=rtol, executor=executor, progress=progress,
            chunk_size=chunk_size, cutoff=cutoff, max_basis=max_basis,
        )

    # ------------------------------------------------------------------ modes

    def undamped_modes(self, n: int | None = None, vectors: bool = True) -> UndampedModes:
        """Undamped natural frequencies and mode shapes, with how they were found.

        Parameters
        ----------
        n : int, optional
            How many of the lowest modes, >= 1. Default: every finite mode of
            a dense model or of a sparse one with at most 2000 coordinates;
            **required** for larger sparse models, whose modes come from a
            sparse eigensolver (all of them would be a dense ``n x n``
            eigenproblem).
        vectors : bool
            Also compute the mode shapes.

        Returns
        -------
        UndampedModes
            ``natural_frequencies`` (rad/s, ascending, shape ``(k,)``),
            ``eigenvalues`` (rad²/s²), ``shapes`` (``(n, k)``, mass-normalised),
            ``n_rigid`` (rigid-body modes, at exactly 0 rad/s),
            ``n_infinite`` (infinite eigenvalues of massless directions,
            dropped), ``method`` and ``shift``.

        Raises
        ------
        SpecbasisError
            ``n`` is not a positive integer or asks for more modes than the
            model has finite ones; ``n`` is missing for a sparse model of
            order > 2000; the sparse eigensolver did not converge.
        MatrixPropertyError
            ``M`` or ``K`` is not positive semi-definite, or the eigenproblem
            is singular (a direction with neither mass nor stiffness).

        Notes
        -----
        Damping is ignored. Three solvers, picked by the model:

        - dense (or sparse up to order 2000, densified) with ``M`` positive
          definite: ``scipy.linalg.eigh(K, M)`` (``method="cholesky"``);
        - the same with ``M`` singular (lumped masses, massless rotational
          DOFs): the massless directions are condensed out exactly and the
          ``rank(M)`` finite modes solved on the rest
          (``"massless-condensation"``); the model has ``n - rank(M)``
          infinite eigenvalues, which are dropped and counted in
          ``n_infinite``;
        - sparse of order > 2000: shift-invert Lanczos
          (``scipy.sparse.linalg.eigsh``) about ``σ = -1e-12 max_i K_ii /
          M_ii``, just below 0 so that rigid-body modes are found, with one
          sparse LU of ``K - σM`` and no factor of ``M`` (when rigid-body
          modes are found, a second pass about the lowest elastic eigenvalue
          gives the elastic modes full precision; ``"shift-invert-lanczos"``).

        A rigid-body mode (free–free model) is an eigenvalue at the rounding
        level of 0, ``|λ| <= 100 ε`` times the spectrum's scale (the largest
        of the eigenvalues found and of the ``K_ii / M_ii``); it is reported
        as exactly 0. See :func:`specbasis.eigen.undamped_modes`.

        Examples
        --------
        >>> from specbasis.examples import grid_frame
        >>> frame = grid_frame(40, 40)                   # 4,800 DOFs, sparse, free-free
        >>> m = frame.undamped_modes(n=5)
        >>> m.method, m.n_rigid, m.natural_frequencies[:3].tolist()
        ('shift-invert-lanczos', 3, [0.0, 0.0, 0.0])
        """
        return undamped_modes(self.M, self.K, n, vectors=vectors)

    def natural_frequencies(self, n: int | None = None) -> np.ndarray:
        """Undamped natural frequencies, from ``K psi = lambda M psi``.

        Parameters
        ----------
        n : int, optional
            How many of the lowest, >= 1. Default: all finite ones of a dense
            model or a sparse one of order <= 2000; required for larger
            sparse models (sparse eigensolver).

        Returns
        -------
        omega_n : numpy.ndarray, shape (k,)
            ``sqrt(lambda)`` in rad/s, ascending; rigid-body modes give
            exactly 0. ``k = n`` when given, else the number of finite modes,
            ``rank(M)``: a singular ``M`` (massless coordinates) has
            ``self.n - rank(M)`` infinite eigenvalues, which are left out
            (:meth:`undamped_modes` counts them).

        Raises
        ------
        SpecbasisError, MatrixPropertyError
            As :meth:`undamped_modes`.

        Notes
        -----
        Damping is ignored; the solvers are those of :meth:`undamped_modes`.
        """
        # A writable copy: UndampedModes is frozen, callers of this array may edit it.
        return np.array(self.undamped_modes(n, vectors=False).natural_frequencies)

    def modes(self, n: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Undamped natural frequencies and mass-normalised mode shapes.

        Parameters
        ----------
        n : int, optional
            How many of the lowest modes, as :meth:`natural_frequencies`.

        Returns
        -------
        omega_n : numpy.ndarray, shape (k,)
            Natural frequencies in rad/s, ascending (as
            :meth:`natural_frequencies`).
        shapes : numpy.ndarray, shape (n, k)
            Column ``r`` is the mode shape of ``omega_n[r]``, scaled so that
            ``shapes.T @ M @ shapes = I`` and
            ``shapes.T @ K @ shapes = diag(omega_n**2)``; the sign makes the
            largest-magnitude entry of each column positive.

        Raises
        ------
        SpecbasisError, MatrixPropertyError
            As :meth:`undamped_modes`.
        """
        m = self.undamped_modes(n)
        return np.array(m.natural_frequencies), np.array(m.shapes)

    def damped_modes(self) -> DampedModes:
        """Complex modes of the damped model: poles, natural frequencies, damping ratios.

        Returns
        -------
        DampedModes

        Raises
        ------
        MatrixPropertyError
            ``M`` is not positive semi-definite, a direction has neither mass
            nor stiffness, or viscous damping acts on a massless direction.
        SpecbasisError
            The model is sparse with ``n > 2000`` (densifying it is refused).

        Notes
        -----
        A singular ``M`` (lumped masses, massless rotational DOFs) is handled
        by condensing its massless directions out exactly
        (:func:`specbasis.eigen.massless_condensation`; hysteretic damping
        there is kept, in the condensed ``K + iD``): the model then has
        ``rank(M)`` modes, and the shapes are expanded back to all ``n``
        coordinates. No inverse or Cholesky factor of the singular ``M`` is
        used. The state-space matrix ``[[0, I], [-M⁻¹(K + iD), -M⁻¹C]]`` is decomposed
        (``2n`` eigenvalues). For a viscous model they come in conjugate pairs; a
        hysteretic one (``K + iD`` complex) gives ``±λ`` pairs whose
        ``-λ`` twin, growing in time, is an artefact of the frequency-domain
        model. Either way the mode is the eigenvalue with ``Im λ > 0``; an
        overdamped mode (real ``λ``) is reported by its slower root with
        ``ζ = 1``. A rigid-body mode (free–free model: ``|λ|`` below ``1e-6`` of the
        model's highest undamped natural frequency, where rounding alone puts it) is
        reported with ``λ = 0``, frequency 0 and ``ζ = NaN``.

        Examples
        --------
        >>> from specbasis.examples import chain
        >>> s = chain([1.0], [100.0], viscous=[2.0])        # ω_n = 10 rad/s, ζ = c / (2 m ω_n)
        >>> m = s.damped_modes()
        >>> float(m.natural_frequencies[0].round(6)), float(m.damping_ratios[0].round(6))
        (10.0, 0.1)
        """
        if self.is_sparse and self.n > MAX_DENSE_EIG:
            raise SpecbasisError(
                f"damped_modes: the sparse model has n = {self.n} > {MAX_DENSE_EIG} "
                "coordinates, too many to densify"
            )
        def dense(a):
            return a.toarray() if sp.issparse(a) else a

        M, K = dense(self.M), dense(self.K)
        C = None if self.C is None else dense(self.C)
        D = None if self.D is None else dense(self.D)
        Kc = K + 1j * D if D is not None else K.astype(complex)
        # Massless directions of a singular M follow the others statically (exactly, as
        # long as no dashpot acts on them): the state space is built on the r directions
        # with mass. For a positive definite M this is the model itself.
        M0 = M
        M, Kc, C, expand = massless_condensation(M0, Kc, C)
        K = massless_condensation(M0, K)[1] if D is not None else Kc.real
        n = M.shape[0]
        Minv_K = np.linalg.solve(M, Kc)
        Minv_C = np.linalg.solve(M, C) if C is not None else np.zeros((n, n))
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv_K, -Minv_C]])
        lam, vec = np.linalg.eig(A)
        scale = max(np.abs(lam).max(), np.finfo(float).tiny)
        upper = lam.imag > 1e-12 * scale
        chosen = list(np.flatnonzero(upper))
        if len(chosen) < n:
            # Overdamped modes: real pairs; keep the slower root of each.
            real = np.flatnonzero(~upper & (lam.imag > -1e-12 * scale))
            real = real[np.argsort(np.abs(lam[real]))]
            chosen += list(real[: n - len(chosen)])
        picked = np.asarray(chosen[:n])
        picked = picked[np.argsort(np.abs(lam[picked]))]
        poles = lam[picked]
        shapes = expand(vec[:n, picked])
        shapes = shapes / np.linalg.norm(shapes, axis=0)
        peak = shapes[np.argmax(np.abs(shapes), axis=0), np.arange(n)]
        shapes = shapes * (np.abs(peak) / peak)
        wn = np.abs(poles)
        # A rigid-body mode's double root at 0 comes out of eig as a pair of roots of size
        # ~sqrt(eps)·ω_max, ω_max² = max eig(K, M) (rounding of the damping moves it by
        # only ~eps·max eig(C, M)); its frequency is 0 and its damping ratio undefined.
        # ω_max is free of units (a matrix norm mixing translations and rotations is not)
        # and of the fast real roots of heavily damped FE models (which inflate max |λ|).
        rigid = wn < _RIGID_TOL * _fastest_frequency(M, K)
        poles[rigid] = 0.0
        wn[rigid] = 0.0
        zeta = np.where(np.abs(poles.imag) > 1e-12 * scale, -poles.real / np.maximum(wn, 1e-300),
                        1.0)
        zeta[rigid] = np.nan
        for arr in (poles, wn, zeta, shapes):
            arr.setflags(write=False)
        return DampedModes(poles, wn, zeta, shapes)

    # ----------------------------------------------------------- modifications

    def modified(self, dM=None, dK=None, dC=None, dD=None) -> System:
        """This model with masses, springs and dampers added (or removed).

        Modifications are (n, n) matrices or lists of ``(i, j, value)`` entries in this
        model's own numbering 0..n-1; a sparse model stays sparse. Parameters, checks and
        errors as :func:`specbasis.modified`.
        """
        mats = apply_changes(
            {"M": self.M, "K": self.K, "C": self.C, "D": self.D},
            {"dM": dM, "dK": dK, "dC": dC, "dD": dD},
            sparse=self.is_sparse, retained=self.retained,
        )
        return System(mats["M"], mats["K"], C=mats["C"], D=mats["D"], retained=self.retained)


def _coordinates(coordinates, n: int) -> np.ndarray:
    if coordinates is None:
        return np.arange(n)
    return index_array(
        "coordinates", coordinates, n, of=f"a model of order n = {n}",
        repeated="a repeated coordinate makes the FRF matrix singular",
    )


def _retained(retained, n: int) -> tuple[int, ...]:
    arr = index_array("retained", retained)
    if arr.size != n:
        raise ShapeError(
            f"retained: has {arr.size} indices but the model has n = {n} coordinates; "
            "expected one index of the larger model per retained coordinate"
        )
    return tuple(int(i) for i in arr)
