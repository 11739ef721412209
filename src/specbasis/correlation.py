"""Test–analysis correlation of mode shapes: MAC, one-to-one pairing, frequency errors.

A reduced or identified model is checked against a reference — the full
finite-element model it came from, or mode shapes measured in a modal test —
by comparing mode shapes at the coordinates both have:

- :func:`mac` — the Modal Assurance Criterion matrix (real or complex shapes);
- :func:`pair_modes` — a one-to-one pairing by the largest total MAC, with a
  threshold below which a mode stays unpaired, and the frequency error of
  each pair, as a :class:`ModeCorrelation`;
- :func:`correlate` — a model against a larger model at the retained
  coordinates; :func:`correlate_shapes` — a model against measured shapes.

Conventions: shapes are columns, ``(R, m)`` for ``m`` modes at ``R``
coordinates; frequencies in rad/s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._linalg import unit_columns
from ._typing import ArrayLike
from ._validate import finite_array, index_array, real_number
from .eigen import MAX_DENSE_EIG
from .errors import ShapeError, SpecbasisError
from .system import System

__all__ = [
    "DEFAULT_THRESHOLD",
    "ModeCorrelation",
    "correlate",
    "correlate_shapes",
    "mac",
    "pair_modes",
]

#: MAC below which two modes are not taken for the same mode (a common pairing minimum;
#: 0.9 and above is usually read as good correlation, Allemang 2003).
DEFAULT_THRESHOLD = 0.6


@dataclass(frozen=True, eq=False)
class ModeCorrelation:
    """Modes of a model paired with a reference's (:func:`pair_modes`).

    Attributes
    ----------
    mac : numpy.ndarray, shape (n_model, n_reference)
        MAC of every model mode (row) with every reference mode (column).
    pairs : numpy.ndarray of int, shape (n_pairs, 2)
        ``(model mode, reference mode)`` zero-based indices of each pair, by
        increasing reference mode.
    pair_mac : numpy.ndarray, shape (n_pairs,)
        MAC of each pair, >= ``threshold``.
    model_omega, reference_omega : numpy.ndarray or None
        Natural frequency of every model mode, ``(n_model,)``, and reference
        mode, ``(n_reference,)``, rad/s; None when not given.
    frequency_error : numpy.ndarray, shape (n_pairs,), or None
        ``(ω_model - ω_reference) / ω_reference`` of each pair (0 when both
        are 0, inf when only the reference is); None without both frequencies.
    unpaired_model, unpaired_reference : tuple of int
        Modes left without a partner: no assignment, or a MAC below
        ``threshold``.
    threshold : float
        The pairing threshold used.
    """

    mac: np.ndarray
    pairs: np.ndarray
    pair_mac: np.ndarray
    model_omega: np.ndarray | None
    reference_omega: np.ndarray | None
    frequency_error: np.ndarray | None
    unpaired_model: tuple
    unpaired_reference: tuple
    threshold: float

    def __post_init__(self):
        for name in ("mac", "pairs", "pair_mac", "model_omega", "reference_omega",
                     "frequency_error"):
            arr = getattr(self, name)
            if arr is not None:
                arr.setflags(write=False)

    @property
    def n_pairs(self) -> int:
        """Number of paired modes."""
        return int(self.pairs.shape[0])

    def rows(self, unit: str = "rad/s") -> list[tuple[str, ...]]:
        """A table for printing: a header, then one row per pair.

        Parameters
        ----------
        unit : {"rad/s", "Hz"}
            Unit of the frequency columns.

        Returns
        -------
        list of tuple of str
            ``("model", "reference", "f model", "f reference", "error", "MAC")``
            (``ω`` instead of ``f`` in rad/s), then per pair the one-based mode
            numbers, the frequencies (``%.6g``, empty when unknown), the
            relative frequency error (``%+.3e``) and the MAC (``%.4f``).
        """
        if unit not in ("rad/s", "Hz"):
            raise SpecbasisError(f"unit: expected 'rad/s' or 'Hz', got {unit!r}")
        scale = 2 * np.pi if unit == "Hz" else 1.0
        sym = "f" if unit == "Hz" else "ω"
        out: list[tuple[str, ...]] = [
            ("model", "reference", f"{sym} model ({unit})", f"{sym} reference ({unit})",
             "error", "MAC")
        ]
        for k, (i, j) in enumerate(self.pairs):
            fm = "" if self.model_omega is None else f"{self.model_omega[i] / scale:.6g}"
            fr = "" if self.reference_omega is None else f"{self.reference_omega[j] / scale:.6g}"
            err = "" if self.frequency_error is None else f"{self.frequency_error[k]:+.3e}"
            out.append((str(i + 1), str(j + 1), fm, fr, err, f"{self.pair_mac[k]:.4f}"))
        return out

    def to_dict(self) -> dict:
        """The results as plain lists, ready for :func:`json.dump`.

        Returns
        -------
        dict
            ``mac`` (list of rows), ``pairs`` (one dict per pair: ``model``,
            ``reference`` (zero-based), ``mac``, ``model_omega``,
            ``reference_omega`` (rad/s), ``frequency_error``), ``unpaired_model``,
            ``unpaired_reference``, ``threshold``, ``model_omega``,
            ``reference_omega``. Infinite values become None.
        """
        def num(x):
            return float(x) if np.isfinite(x) else None

        pairs = []
        for k, (i, j) in enumerate(self.pairs):
            pairs.append({
                "model": int(i), "reference": int(j), "mac": float(self.pair_mac[k]),
                "model_omega": None if self.model_omega is None else num(self.model_omega[i]),
                "reference_omega": None if self.reference_omega is None
                else num(self.reference_omega[j]),
                "frequency_error": None if self.frequency_error is None
                else num(self.frequency_error[k]),
            })
        return {
            "mac": self.mac.tolist(),
            "pairs": pairs,
            "unpaired_model": list(self.unpaired_model),
            "unpaired_reference": list(self.unpaired_reference),
            "threshold": self.threshold,
            "model_omega": None if self.model_omega is None else self.model_omega.tolist(),
            "reference_omega": None if self.reference_omega is None
            else self.reference_omega.tolist(),
        }

    def __repr__(self) -> str:
        n_model, n_ref = self.mac.shape
        low = f", lowest pair MAC {self.pair_mac.min():.3g}" if self.n_pairs else ""
        return (f"ModeCorrelation({self.n_pairs} pairs of {n_model} model x {n_ref} reference "
                f"modes{low})")


def mac(phi_a: ArrayLike, phi_b: ArrayLike | None = None) -> np.ndarray:
    """Modal Assurance Criterion between two sets of mode shapes.

    Parameters
    ----------
    phi_a : array_like, real or complex, shape (R, m_a) or (R,)
        Mode shapes as columns (a 1-D array is one mode) at ``R`` coordinates.
    phi_b : array_like, real or complex, shape (R, m_b) or (R,), optional
        Shapes at the same coordinates, in the same order. Default: ``phi_a``.

    Returns
    -------
    numpy.ndarray, shape (m_a, m_b)
        ``MAC[i, j] = |φ_aiᴴ φ_bj|² / ((φ_aiᴴ φ_ai)(φ_bjᴴ φ_bj))``, in [0, 1]:
        1 for shapes equal up to a (complex) factor, 0 for orthogonal ones.

    Raises
    ------
    ShapeError, NonFiniteError, EmptyDataError
        Not 1-D or 2-D, different numbers of coordinates, non-finite values,
        or an all-zero shape (whose MAC is undefined).

    Notes
    -----
    Allemang & Brown (1982), "A correlation coefficient for modal vector
    analysis", Proc. 1st IMAC. The MAC is not mass-weighted: modes orthogonal
    in ``M`` need not have a zero MAC with each other, and it is blind to the
    scaling and the (complex) phase of each shape.

    Examples
    --------
    >>> import numpy as np
    >>> mac(np.array([[1.0, 1.0], [1.0, -1.0]]), np.array([2.0, 2.0j])).round(3)
    array([[0.5],
           [0.5]])
    """
    A = _shapes("phi_a", phi_a)
    B = A if phi_b is None else _shapes("phi_b", phi_b)
    if B.shape[0] != A.shape[0]:
        raise ShapeError(
            f"phi_b: has {B.shape[0]} coordinates but phi_a has {A.shape[0]}; the shapes "
            "must be at the same coordinates, in the same order"
        )
    # Shapes of unit norm first: the MAC is scale-free, the squares of its norms are not
    # (shapes near 1e±160 gave NaN or a wrong MAC).
    cross = np.abs(unit_columns(A).conj().T @ unit_columns(B)) ** 2
    # Cauchy-Schwarz bounds the MAC by 1; rounding may exceed it by an ulp.
    return np.minimum(cross, 1.0)


def pair_modes(
    model_shapes,
    reference_shapes,
    model_omega=None,
    reference_omega=None,
    *,
    threshold: float = DEFAULT_THRESHOLD,
) -> ModeCorrelation:
    """Pair a model's modes one to one with a reference's by their MAC.

    Parameters
    ----------
    model_shapes : array_like, shape (R, n_model)
        The model's mode shapes at the compared coordinates.
    reference_shapes : array_like, shape (R, n_reference)
        The reference's (full model's or measured) shapes, same coordinates.
    model_omega : array_like, shape (n_model,), optional
        The model's natural frequencies, rad/s.
    reference_omega : array_like, shape (n_reference,), optional
        The reference's natural frequencies, rad/s.
    threshold : float
        Smallest MAC of a pair, in [0, 1]; a mode whose best one-to-one
        partner has a lower MAC stays unpaired.

    Returns
    -------
    ModeCorrelation

    Raises
    ------
    ShapeError, NonFiniteError
        Bad shapes (see :func:`mac`), or frequencies of the wrong length or
        not finite.
    SpecbasisError
        ``threshold`` outside [0, 1].

    Notes
    -----
    The pairing is the assignment of model to reference modes, each used at
    most once, that maximises the sum of the MACs of the pairs
    (``scipy.optimize.linear_sum_assignment`` on ``-MAC``, the Hungarian
    method); pairs below ``threshold`` are then dropped. Unlike pairing each
    mode with its largest-MAC partner, it never pairs two model modes with one
    reference mode. Repeated (or closely spaced) modes and rigid-body modes
    span a subspace in which the shapes are any basis: their individual MACs
    may be low although the subspaces agree.

    Examples
    --------
    >>> import numpy as np
    >>> phi = np.eye(3)
    >>> c = pair_modes(phi[:, [1, 0, 2]], phi, [2.0, 1.0, 3.0], [1.0, 2.0, 3.3])
    >>> c.pairs.tolist(), c.frequency_error.round(3).tolist()
    ([[1, 0], [0, 1], [2, 2]], [0.0, 0.0, -0.091])
    """
    from scipy.optimize import linear_sum_assignment

    threshold = real_number("threshold", threshold, minimum=0.0)
    if threshold > 1.0:
        raise SpecbasisError(f"threshold: expected a MAC in [0, 1], got {threshold!r}")
    table = mac(model_shapes, reference_shapes)
    n_model, n_ref = table.shape
    wm = _omega("model_omega", model_omega, n_model)
    wr = _omega("reference_omega", reference_omega, n_ref)
    rows, cols = linear_sum_assignment(-table)
    keep = table[rows, cols] >= threshold
    rows, cols = rows[keep], cols[keep]
    order = np.argsort(cols, kind="stable")
    pairs = np.column_stack([rows[order], cols[order]]).astype(np.intp).reshape(-1, 2)
    error = None
    if wm is not None and wr is not None:
        a, b = wm[pairs[:, 0]], wr[pairs[:, 1]]
        with np.errstate(divide="ignore", invalid="ignore"):
            error = np.where(b > 0, (a - b) / np.where(b > 0, b, 1.0),
                             np.where(a == b, 0.0, np.inf))
    return ModeCorrelation(
        mac=table, pairs=pairs, pair_mac=table[pairs[:, 0], pairs[:, 1]], model_omega=wm,
        reference_omega=wr, frequency_error=error,
        unpaired_model=tuple(int(i) for i in np.setdiff1d(np.arange(n_model), pairs[:, 0])),
        unpaired_reference=tuple(int(j) for j in np.setdiff1d(np.arange(n_ref), pairs[:, 1])),
        threshold=float(threshold),
    )


def correlate(
    model: System,
    full_model: System,
    retained=None,
    *,
    n_modes: int | None = None,
    threshold: float = DEFAULT_THRESHOLD,
) -> ModeCorrelation:
    """Correlate a reduced model's modes with a larger model's at the retained coordinates.

    Parameters
    ----------
    model : System
        The reduced (condensed or identified) model, order ``R``.
    full_model : System
        The larger model, order ``L``, dense or sparse.
    retained : sequence of int, length R, optional
        The coordinate of ``full_model`` that each coordinate of ``model``
        is, zero-based. Default: ``model.retained`` (set by
        :func:`~specbasis.condense`).
    n_modes : int, optional
        How many of the lowest modes of ``full_model`` enter the pairing.
        Default: as many as ``model`` has finite modes (one-to-one).
    threshold : float
        Smallest MAC of a pair (see :func:`pair_modes`).

    Returns
    -------
    ModeCorrelation
        Rows: ``model``'s undamped modes (all its finite ones); columns:
        ``full_model``'s lowest ``n_modes``, restricted to ``retained``.

    Raises
    ------
    SpecbasisError
        Arguments of the wrong type; no ``retained`` for a model that does
        not record one; ``retained`` of the wrong length, repeated or out of
        range (:class:`~specbasis.ShapeError`); or an eigenproblem error (see
        :meth:`System.undamped_modes`).

    Notes
    -----
    Damping is ignored: undamped modes of both. A SEREP model reduced with
    the lowest ``R`` modes reproduces those modes exactly at the retained
    coordinates (MAC 1, zero frequency error); Guyan's reduction is exact
    only at 0 rad/s and its higher modes correlate less.

    Examples
    --------
    >>> from specbasis import condense
    >>> from specbasis.examples import beam_translations, clamped_beam
    >>> full = clamped_beam(20)
    >>> reduced = condense(full.M, full.K, beam_translations(20)[[4, 9, 14, 19]],
    ...                    method="serep")
    >>> c = correlate(reduced, full)
    >>> c.n_pairs, bool(c.pair_mac.min() > 1 - 1e-9)
    (4, True)
    """
    _system("model", model)
    _system("full_model", full_model)
    if retained is None:
        if model.retained is None:
            raise SpecbasisError(
                "retained: is required, as the model does not record which coordinates of "
                "the full model it keeps (give the full model's coordinate of each of its "
                f"{model.n} coordinates)"
            )
        retained = model.retained
    idx = index_array("retained", retained, full_model.n,
                      of=f"the full model of order {full_model.n}")
    if idx.size != model.n:
        raise ShapeError(
            f"retained: has {idx.size} coordinates but the model has {model.n}; give the full "
            "model's coordinate of each model coordinate"
        )
    wm, psi_m = _modes(model, None, "model")
    k = wm.size if n_modes is None else n_modes
    if full_model.is_sparse and full_model.n > MAX_DENSE_EIG:
        k = min(k, full_model.n - 1)
    wf, psi_f = full_model.modes(n=k)
    return pair_modes(psi_m, psi_f[idx], wm, wf, threshold=threshold)


def correlate_shapes(
    model: System,
    shapes,
    coordinates=None,
    omega=None,
    *,
    n_modes: int | None = None,
    threshold: float = DEFAULT_THRESHOLD,
) -> ModeCorrelation:
    """Correlate a model's modes with measured (or any given) mode shapes.

    Parameters
    ----------
    model : System
        Dense or sparse model.
    shapes : array_like, real or complex, shape (R, m)
        Reference mode shapes as columns, e.g. identified from a modal test.
    coordinates : sequence of int, length R, optional
        The model coordinate (the model's own numbering) of each row of
        ``shapes``. Default: ``0 .. R-1``, so ``R`` must be ``model.n``.
    omega : array_like, shape (m,), optional
        The reference modes' natural frequencies, rad/s.
    n_modes : int, optional
        How many of the model's lowest modes enter the pairing. Default:
        all its finite modes; for a sparse model above 2000 coordinates,
        ``2 m`` (a test may miss modes, so the model offers more).
    threshold : float
        Smallest MAC of a pair (see :func:`pair_modes`).

    Returns
    -------
    ModeCorrelation
        Rows: the model's modes; columns: the given shapes.

    Raises
    ------
    SpecbasisError
        Bad ``shapes``, ``coordinates`` or ``omega`` (wrong length, out of
        range, repeated, not finite), or an eigenproblem error.
    """
    _system("model", model)
    ref = _shapes("shapes", shapes)
    if coordinates is None:
        if ref.shape[0] != model.n:
            raise ShapeError(
                f"shapes: has {ref.shape[0]} rows but the model has n = {model.n} "
                "coordinates; give coordinates=[...] (the model coordinate of each row)"
            )
        coordinates = np.arange(model.n)
    idx = index_array("coordinates", coordinates, model.n, of=f"a model of order {model.n}")
    if idx.size != ref.shape[0]:
        raise ShapeError(
            f"coordinates: has {idx.size} entries but shapes has {ref.shape[0]} rows; give "
            "one model coordinate per row"
        )
    if n_modes is None and model.is_sparse and model.n > MAX_DENSE_EIG:
        n_modes = min(2 * ref.shape[1], model.n - 1)
    wm, psi = _modes(model, n_modes, "model")
    return pair_modes(psi[idx], ref, wm, omega, threshold=threshold)


def _system(name: str, value) -> None:
    if not isinstance(value, System):
        raise SpecbasisError(f"{name}: expected a specbasis.System, got {type(value).__name__}")


def _modes(model: System, n, name: str):
    if n is None and model.is_sparse and model.n > MAX_DENSE_EIG:
        raise SpecbasisError(
            f"{name}: is a sparse model of order {model.n}; its modes need a count (n_modes)"
        )
    return model.modes(n=n)


def _shapes(name: str, value) -> np.ndarray:
    arr = finite_array(name, value)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2:
        raise ShapeError(
            f"{name}: expected mode shapes as columns, shape (R, m), got shape {arr.shape}"
        )
    zero = ~np.any(arr, axis=0)
    if zero.any():
        raise ShapeError(
            f"{name}: mode {int(np.flatnonzero(zero)[0])} (zero-based column) is all zero; "
            "its MAC is undefined"
        )
    return arr if np.iscomplexobj(arr) else arr.astype(float)


def _omega(name: str, value, m: int) -> np.ndarray | None:
    if value is None:
        return None
    arr = finite_array(name, value, ndim=1, dtype=float)
    if arr.size != m:
        raise ShapeError(f"{name}: has {arr.size} frequencies but there are {m} modes")
    return arr
