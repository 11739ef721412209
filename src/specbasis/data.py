"""Forced-response data: the paper's X, F and the angular frequency of each column."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ._validate import check_finite, finite_array, frequencies
from .errors import ShapeError, SpecbasisError, ZeroFrequencyError

__all__ = ["FRF_KINDS", "ResponseData", "to_receptance"]

#: FRF kinds accepted by :meth:`ResponseData.from_frf`.
FRF_KINDS = ("receptance", "mobility", "accelerance")


@dataclass(frozen=True, eq=False)
class ResponseData:
    """Forced responses ``X``, forces ``F`` and frequencies, as in Eqs. (5)–(6).

    Each column is one (frequency line, load case) pair, so several
    excitations simply add columns.

    Parameters
    ----------
    X : array_like, complex, shape (R, N)
        Receptance responses (displacement per unit force) at the ``R``
        coordinates, one column per frequency line and load case.
    forces : array_like, shape (R, N)
        Force vectors of the columns, in the same units as the force that
        ``X`` responds to (unity for FRFs).
    omega : array_like, shape (N,)
        Angular frequency of each column, rad/s.
    load_case : array_like of int, shape (N,), optional
        Load case of each column (0-based). Default: all columns one case.

    Attributes
    ----------
    R, N : int
        Number of coordinates and of columns.
    n_load_cases : int
        Number of distinct load cases.

    Raises
    ------
    ShapeError, NonFiniteError, EmptyDataError
        When shapes disagree or values are NaN/Inf or empty.
    """

    X: np.ndarray
    forces: np.ndarray
    omega: np.ndarray
    load_case: np.ndarray = field(default=None)

    def __post_init__(self):
        # C order: identification views each row block as interleaved (re, im) pairs.
        X = np.ascontiguousarray(finite_array("X", self.X, ndim=2), dtype=complex)
        F = finite_array("forces", self.forces, ndim=2)
        if F.shape != X.shape:
            raise ShapeError(
                f"forces: shape {F.shape} does not match X {X.shape}; "
                "expected one force vector per column of X"
            )
        w = frequencies("omega", self.omega, n=X.shape[1])
        if self.load_case is None:
            lc = np.zeros(X.shape[1], dtype=np.intp)
        else:
            lc = finite_array("load_case", self.load_case, ndim=1)
            if lc.shape[0] != X.shape[1] or not np.issubdtype(lc.dtype, np.integer):
                raise ShapeError(
                    f"load_case: expected {X.shape[1]} integers (one per column), "
                    f"got shape {lc.shape} of dtype {lc.dtype}"
                )
        object.__setattr__(self, "X", X)
        object.__setattr__(self, "forces", F)
        object.__setattr__(self, "omega", w)
        object.__setattr__(self, "load_case", np.asarray(lc, dtype=np.intp))

    @property
    def R(self) -> int:
        return self.X.shape[0]

    @property
    def N(self) -> int:
        return self.X.shape[1]

    @property
    def n_load_cases(self) -> int:
        return int(np.unique(self.load_case).size)

    @classmethod
    def from_frf(cls, H, omega, inputs=None, kind: str = "receptance") -> ResponseData:
        """Build ``X``, ``F`` and per-column ``omega`` from an FRF array.

        Parameters
        ----------
        H : array_like, complex, shape (n_freq, n_out, n_in)
            Frequency response functions, frequency first: ``H[f, i, j]`` is
            the response at output ``i`` to a unit force at input ``j``.
        omega : array_like, shape (n_freq,)
            Angular frequencies of the lines, rad/s, strictly increasing.
        inputs : sequence of int, length n_in, optional
            ``inputs[j]`` is the output index (coordinate) driven in load
            case ``j``. Default: ``H`` is square and input ``j`` drives
            output ``j``.
        kind : {"receptance", "mobility", "accelerance"}
            What ``H`` holds. Mobility (velocity/force) is ``i·omega`` times
            receptance, accelerance ``-omega**2`` times receptance; both are
            converted to receptance here.

        Returns
        -------
        ResponseData
            ``R = n_out``, ``N = n_freq · n_in``; columns ordered load case
            by load case, frequencies ascending as given within each. Column
            ``j·n_freq + f`` has a unit force in row ``inputs[j]``.

        Raises
        ------
        ShapeError
            Wrong dimensions, ``omega`` length not ``n_freq``, inputs out of
            range or of the wrong length.
        ZeroFrequencyError
            A 0 rad/s line with ``kind`` mobility or accelerance (the
            conversion divides by omega there).
        SpecbasisError
            Unknown ``kind``.
        """
        if kind not in FRF_KINDS:
            raise SpecbasisError(f"kind: {kind!r} is not one of {FRF_KINDS}")
        H = finite_array("H", H, ndim=3)
        n_freq, n_out, n_in = H.shape
        w = frequencies("omega", omega, n=n_freq)
        if n_freq > 1 and np.any(np.diff(w) <= 0):
            f = int(np.flatnonzero(np.diff(w) <= 0)[0])
            raise ShapeError(
                f"omega: frequency lines must be strictly increasing (unique), but "
                f"omega[{f + 1}] = {w[f + 1]:.6g} follows omega[{f}] = {w[f]:.6g} rad/s"
            )
        if inputs is None:
            if n_out != n_in:
                raise ShapeError(
                    f"inputs: H has {n_out} outputs and {n_in} inputs, so which output "
                    "each input drives must be given (inputs=[...], one per input)"
                )
            inputs = np.arange(n_in)
        inputs = np.asarray(inputs)
        if inputs.shape != (n_in,) or not np.issubdtype(inputs.dtype, np.integer):
            raise ShapeError(f"inputs: expected {n_in} integer output indices, got {inputs!r}")
        if inputs.min() < 0 or inputs.max() >= n_out:
            raise ShapeError(f"inputs: indices must lie in 0..{n_out - 1}, got {inputs.tolist()}")

        H = to_receptance(H, w, kind)

        # (n_freq, n_out, n_in) -> (n_out, n_in, n_freq) -> (n_out, n_in * n_freq):
        # columns load case by load case, the layout the noise estimator expects.
        X = np.ascontiguousarray(H.transpose(1, 2, 0).reshape(n_out, n_in * n_freq))
        check_finite("H converted to receptance", X)
        F = np.zeros((n_out, n_in * n_freq))
        cols = np.arange(n_in * n_freq)
        F[np.repeat(inputs, n_freq), cols] = 1.0
        return cls(X, F, np.tile(w, n_in), np.repeat(np.arange(n_in), n_freq))

    def __repr__(self) -> str:
        return (
            f"ResponseData(R={self.R}, N={self.N}, load_cases={self.n_load_cases}, "
            f"omega=[{self.omega.min():.4g}, {self.omega.max():.4g}] rad/s)"
        )


def to_receptance(H: np.ndarray, omega: np.ndarray, kind: str) -> np.ndarray:
    """Convert an FRF array of ``kind`` to receptance (displacement per force).

    Parameters
    ----------
    H : ndarray, complex, shape (n_freq, ...)
        FRFs, frequency first (already validated).
    omega : ndarray, shape (n_freq,)
        Angular frequencies, rad/s.
    kind : {"receptance", "mobility", "accelerance"}
        Mobility is ``i·omega`` times receptance, accelerance ``-omega**2`` times.

    Raises
    ------
    ZeroFrequencyError
        A 0 rad/s line with mobility or accelerance (division by omega).
    SpecbasisError
        Unknown ``kind``.
    """
    if kind not in FRF_KINDS:
        raise SpecbasisError(f"kind: {kind!r} is not one of {FRF_KINDS}")
    if kind == "receptance":
        return H
    if np.any(omega == 0):
        raise ZeroFrequencyError(
            f"omega: line {int(np.flatnonzero(omega == 0)[0])} is 0 rad/s, where {kind} "
            "cannot be converted to receptance (division by omega); drop the 0 Hz line "
            "(command line: start --band above 0)"
        )
    factor = 1j * omega if kind == "mobility" else -(omega**2)
    return H / factor.reshape((-1,) + (1,) * (H.ndim - 1))


def require_nonzero_omega(data: ResponseData, equation: str) -> None:
    """Refuse 0 rad/s columns for equations with 1/omega (Eqs. 20, 23, 24, 32)."""
    zero = data.omega == 0
    if zero.any():
        raise ZeroFrequencyError(
            f"data.omega: {int(zero.sum())} column(s) at 0 rad/s (first: "
            f"{int(np.flatnonzero(zero)[0])}), but {equation} divides by omega; "
            "drop the 0 Hz line (command line: start --band above 0)"
        )
