"""Automatic model order and coordinates: how many, and which, sensors the data support.

:func:`estimate_rank` estimates the dynamical rank of forced responses — the
number of independent functions of frequency in ``X`` that stand above the
measurement noise (the paper's Fig. 3 criterion, made order-independent) —
without being told the noise level. :func:`select_coordinates` picks the
``R`` most independent sensors, so that the spectral basis of the chosen rows
has full dynamical rank.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as sla

from ._linalg import row_norms, times_pow2, unit_exponent
from ._typing import ArrayLike
from ._validate import finite_array, index_array, integer
from .basis import RANK_THRESHOLD, estimate_noise_level
from .data import ResponseData
from .errors import EmptyDataError, ShapeError, SpecbasisError

__all__ = [
    "RANK_METHODS",
    "SELECTION_METHODS",
    "RankEstimate",
    "estimate_rank",
    "select_coordinates",
]

#: Noise references of :func:`estimate_rank`.
RANK_METHODS = ("auto", "differences", "repeats", "floor")

#: Coordinate selection rules of :func:`select_coordinates`.
SELECTION_METHODS = ("subspace", "pivoted")


@dataclass(frozen=True, eq=False)
class RankEstimate:
    """Result of :func:`estimate_rank`.

    Attributes
    ----------
    rank : int
        Estimated dynamical rank.
    singular_values : ndarray, shape (R,)
        Descending singular values of the rows of ``X`` scaled to unit norm
        (``"repeats"``: scaled to unit noise, see :func:`estimate_rank`).
    noise : float
        Relative rms noise level of the analysed ``X`` (for ``"repeats"``
        the rms over the rows of the noise of the mean).
    threshold : float
        Singular values above it count: ``3 × noise`` (``"repeats"``: 3,
        as the values are in units of the noise).
    method : str
        The noise reference used: ``"differences"``, ``"repeats"`` or ``"floor"``.
    row_noise : ndarray or None
        With ``"repeats"``: the relative rms noise of each row of the mean.
    """

    rank: int
    singular_values: np.ndarray
    noise: float
    threshold: float
    method: str
    row_noise: np.ndarray | None = None

    @property
    def margins(self) -> np.ndarray:
        """``singular_values / threshold``: above 1 counts; near 1 is marginal."""
        return self.singular_values / self.threshold

    def __repr__(self) -> str:
        return (
            f"RankEstimate(rank={self.rank}, method={self.method!r}, noise={self.noise:.3g}, "
            f"margins={np.array2string(self.margins, precision=2)})"
        )


def estimate_rank(
    X: ArrayLike, load_case: ArrayLike | None = None, repeats: Any = None, method: str = "auto"
) -> RankEstimate:
    """Estimate the dynamical rank of forced responses without being told the noise.

    Parameters
    ----------
    X : array_like, complex, shape (R, N); or (p, R, N); or ResponseData
        Responses, one row per coordinate, columns frequency lines (ascending
        within each load case). A 3-D array or a sequence of ResponseData
        holds ``p`` repeated measurements of the same responses.
    load_case : array_like of int, shape (N,), optional
        Load case of each column (taken from ``X`` when it is a
        ResponseData); difference windows never straddle two load cases.
    repeats : sequence of array_like (R, N) or ResponseData, optional
        Further measurements of the same responses under the same
        conditions; pooled with ``X`` (``p = 1 + len(repeats)``).
    method : {"auto", "differences", "repeats", "floor"}
        Where the noise level comes from. ``"auto"``: ``"repeats"`` when
        there are at least 2 measurements, else ``"differences"``.

    Returns
    -------
    RankEstimate
        ``rank``, the singular values, the noise level and the threshold.

    Raises
    ------
    ShapeError, NonFiniteError, EmptyDataError
        Bad or inconsistent arrays; too few lines for the difference
        estimate.
    SpecbasisError
        Unknown ``method``; ``"repeats"`` with a single measurement; repeats
        that are identical (no noise to measure).

    Notes
    -----
    **What is counted.** Scale every row of ``X`` to unit norm and take the
    singular values ``σ_1 ≥ … ≥ σ_R``: each is the root-sum-square, over the
    sensors, of the relative amplitude of one independent function of
    frequency in the data (their squares add up to R). Independent noise of
    relative rms level ``ε`` adds about ``ε`` to each (a noise-only row has
    norm ``ε``, and the noise matrix has R singular values near ``ε``, in a
    Marchenko–Pastur spread); a structural term stands out when its
    ``σ`` exceeds ``3 ε`` — the factor of :func:`spectral_basis`, which
    applies it to the Gram–Schmidt residuals in coordinate order. The
    singular values do not depend on the order of the coordinates and are
    stable under perturbation (Weyl), where pivoted Gram–Schmidt residuals
    are not: two structural terms of similar size can be split unevenly by
    noise, pushing one toward the threshold.

    **What the right answer is.** By Eq. (17), over a band holding ``k``
    resonances, ``X`` is spanned by the ``k`` in-band modal terms plus the
    contribution of the modes outside the band. Above the band that
    contribution is nearly frequency independent (a static residual
    flexibility ``Σ φ_r φ_rᵀ / ω_r²`` per load case, then its ``ω², ω⁴, …``
    corrections, each smaller by about ``(ω_band / ω_{k+1})²``); below the
    band it is a residual mass term ``∝ 1/ω²``. The dynamical rank is the
    number of these terms whose part not explained by the others rises
    above the noise — for one load case and the next mode well above the
    band, ``k`` (residual below noise) or ``k + 1`` (the quasi-static term
    above noise, e.g. with the shaker near a support, where the in-band
    modes respond weakly and the static part is relatively large); at low
    noise and a band ending close to the next resonance, ``k + 2`` or more.
    It can also be *below* ``k``: a mode barely excited or observed, or two
    close modes whose functions nearly coincide, may not stand above the
    noise. Terms whose ``σ`` is within a factor ~1.5 of the threshold go
    either way from one noise realisation to the next; nothing can decide
    them (the :attr:`RankEstimate.margins` near 1 show them).

    **Noise references.**

    ``"differences"`` (default without repeats): ``ε`` from the 6th
    differences along frequency (:func:`estimate_noise_level`). Needs no
    more than one measurement; fails when the lines are too coarse for the
    resonances (the differences see the FRF's own curvature: ``ε`` too
    high, rank too low — it still works at about one line per half-power
    bandwidth, as in the paper's example) and when the noise is correlated
    from line to line (smoothed or leakage-affected FRFs: ``ε`` too low,
    rank too high).

    ``"repeats"``: ``p >= 2`` measurements. The relative noise of each row
    is measured from the repeat-to-repeat scatter,
    ``ε_i² = Σ_r Σ_f |x_rif − x̄_if|² / ((p − 1) Σ_f |x̄_if|²)`` (for two
    repeats: the rms of the difference over √2), and the rank is that of
    the mean ``x̄``, whose noise is ``ε_i / √p``. Each row is scaled to unit
    noise (whitened) before the singular values are taken, so sensors of
    unequal noise are judged each by its own; threshold 3. Assumes the
    repeats are independent (not re-processed copies of one record) and
    see the same structure (no drift between them).

    ``"floor"``: a Marchenko–Pastur-type noise floor from the data's own
    trailing singular values: noise-only singular values of the
    row-normalised ``X`` cluster around ``ε``, so ``ε`` is taken as the
    median of the values below the threshold, iterated from the smallest
    value (``ε₀ = σ_R``) until the count is stable. Independent of how the
    noise is correlated along frequency, but it needs at least two or
    three noise-only coordinates (``R`` above the rank) and weak
    structural terms just below the threshold inflate the floor. It can
    never return ``R``.

    **Validation** (fixed seeds; a reduced version is ``tests/test_selection.py``).
    The paper's example (the six mobilities of
    :func:`~specbasis.examples.fabunmi_1988`, 100 lines in 0.1–3.0 rad/s,
    5 % noise): rank 2 in 1000 of 1000 noise realisations with
    ``"differences"``, 1000 of 1000 with ``"repeats"`` (two measurements),
    938 of 1000 with ``"floor"`` (the others 3). A uniform 10-mass chain
    (loss factor 0.05, one shaker, R = 10 sensors, 300 lines from half the
    first natural frequency to between resonances k and k + 1, k = 2..8,
    noise 1, 2, 3, 5 %, 200 realisations each): the expected rank is
    computed from the noise-free data by the modal split above (in-band
    terms, and the out-of-band terms' part outside their row space, each
    counted when its ``σ > sqrt(8) ε`` so that ``sqrt(σ² + ε²) > 3 ε``).
    In the 28 (shaker, band, noise) cases where no term lies within a
    factor 1.5 of the threshold, all three references found it in every
    one of the 5,600 realisations (``"repeats"``, on the mean of two
    measurements: 29 cases, 5,800); in the 28 ambiguous cases they found
    it in 77 % (``"differences"``), 76 % (``"floor"``) and 84 %
    (``"repeats"``) of realisations, and were never more than one off
    (``"floor"``: 4 times in 5,600). With the shaker at the mass next to the support the
    rank is ``k + 1`` (``k + 2`` at 1 % for k <= 5: the ω² correction
    shows too); at the free end it is ``k`` (``k + 1`` at 1 % for small k;
    below ``k`` at 3–5 % for k >= 5, where the dense top modes of the chain
    no longer stand apart from the noise).

    Examples
    --------
    >>> import numpy as np
    >>> from specbasis import add_noise
    >>> w = np.linspace(0.5, 2.0, 200)
    >>> X = np.vstack([1 / (1 - w**2 + 0.05j), 1 / (2 - w**2 + 0.05j)])
    >>> X = np.vstack([X, X[0] + 2 * X[1], X[0] - X[1]])  # four sensors, two modes
    >>> estimate_rank(add_noise(X, 0.02, rng=0)).rank
    2
    """
    if method not in RANK_METHODS:
        raise SpecbasisError(f"method: {method!r} is not one of {RANK_METHODS}")
    stack, load_case = _measurements(X, load_case, repeats)
    p = stack.shape[0]
    if method == "auto":
        method = "repeats" if p >= 2 else "differences"
    mean = stack[0] if p == 1 else stack.mean(axis=0)
    R, N = mean.shape
    if N < R:
        raise ShapeError(
            f"X: has {R} coordinates (rows) but only {N} columns; the rank of the responses "
            "needs at least as many frequency lines × load cases as coordinates"
        )
    norms = row_norms(mean)
    if np.any(norms == 0):
        raise SpecbasisError(
            f"X: row(s) {np.flatnonzero(norms == 0).tolist()} are all zero; remove those "
            "coordinates"
        )

    if method == "repeats":
        if p < 2:
            raise SpecbasisError(
                "repeats: method='repeats' needs at least 2 measurements (pass repeats=[...] "
                "or X of shape (p, R, N))"
            )
        scatter = np.sum(np.abs(stack - mean) ** 2, axis=(0, 2)) / (p - 1)
        eps_row = np.sqrt(scatter / p) / norms  # relative noise of each row of the mean
        if np.any(eps_row == 0):
            raise SpecbasisError(
                f"repeats: row(s) {np.flatnonzero(eps_row == 0).tolist()} are identical in "
                "every repeat, so their noise cannot be measured; are the repeats copies?"
            )
        sv = _singular_values(mean / (norms * eps_row)[:, None])
        threshold = RANK_THRESHOLD
        return RankEstimate(
            rank=int(np.count_nonzero(sv > threshold)),
            singular_values=sv,
            noise=float(np.sqrt(np.mean(eps_row**2))),
            threshold=threshold,
            method="repeats",
            row_noise=eps_row,
        )

    sv = _singular_values(mean / norms[:, None])
    if method == "differences":
        try:
            eps = estimate_noise_level(mean, load_case, check_finite=False)
        except EmptyDataError:
            raise EmptyDataError(
                f"X: {N} columns are too few consecutive frequency lines for the difference "
                "noise estimate; use method='floor', or repeated measurements (repeats=...)"
            ) from None
    else:  # floor
        eps = float(sv[-1])
        for _ in range(4 * R):
            k = int(np.count_nonzero(sv > RANK_THRESHOLD * eps))
            new = float(np.median(sv[k:])) if k < R else eps
            if new == eps:
                break
            eps = new
    threshold = RANK_THRESHOLD * eps
    return RankEstimate(
        rank=int(np.count_nonzero(sv > threshold)),
        singular_values=sv,
        noise=float(eps),
        threshold=float(threshold),
        method=method,
    )


def select_coordinates(
    X: ArrayLike, R: int | None = None, keep: Sequence[int] = (), method: str = "subspace"
) -> np.ndarray:
    """The ``R`` most independent coordinates (sensors) of forced responses.

    Parameters
    ----------
    X : array_like, complex, shape (n, N), or ResponseData
        Responses at ``n`` candidate coordinates.
    R : int, optional
        How many to choose, ``1 <= R <= min(n, N)``. Default: the dynamical
        rank from :func:`estimate_rank` (with its default noise reference).
    keep : sequence of int
        Coordinates that must be chosen (e.g. the drive points); they come
        first, in the given order, and the others are chosen to be the most
        independent of them.
    method : {"subspace", "pivoted"}
        ``"pivoted"``: column-pivoted QR of the row-normalised ``Xᴴ``.
        ``"subspace"`` (default): column-pivoted QR of the ``R`` dominant
        left singular vectors of the row-normalised ``X`` (see Notes).

    Returns
    -------
    ndarray of int, shape (R,)
        Indices into the rows of ``X`` in **pivot order**: ``keep`` first,
        then each the coordinate whose response is least explained by those
        before it (the chosen set ordered by pivoted QR), so the Gram–Schmidt
        residuals of ``spectral_basis(X[sel])`` come out non-increasing
        after ``keep``. Sort them (``np.sort``) for the coordinates' order.

    Raises
    ------
    SpecbasisError
        ``R`` not an integer in ``1..min(n, N)``, or ``len(keep) > R``;
        ``keep`` with repeated or out-of-range indices; an all-zero row;
        unknown ``method``.
    ShapeError, NonFiniteError, EmptyDataError
        Bad ``X``.

    Notes
    -----
    Rows are first scaled to unit norm, ``X̃``, so that sensors are compared
    by the shape of their response over frequency, not its size.

    ``"pivoted"``: column-pivoted QR (``scipy.linalg.qr(..., pivoting=True)``,
    LAPACK ``zgeqp3``) of ``X̃ᴴ``. It picks first a row of largest norm (all
    equal: in practice the first), then repeatedly the row with the largest
    residual after removing its projection on the rows already picked — the
    greedy choice that maximises each Gram–Schmidt residual
    ``|A_ii| / ||x_i||`` of the spectral basis in turn. A sensor whose
    response is a copy or a linear combination of picked ones has a
    residual at the noise level and is picked only after every sensor that
    still adds a direction.

    ``"subspace"``: the subset selection of Golub, Klema and Stewart
    (1976): the same pivoted QR applied to ``U_Rᴴ``, the ``R`` dominant left
    singular vectors of ``X̃`` (one column per sensor), which picks the
    ``R`` sensors whose rows best span the ``R``-dimensional dominant
    subspace of the data, with the noise directions filtered out. Greedy
    pivoting on the raw rows judges each pick by a residual that includes
    noise, and a first choice that is good alone can leave the last
    residuals weak: on a 10-mass chain (shaker at the free end, bands of
    R = 3..5 modes at 3–5 % noise, ``tests/test_selection.py``) the
    raw-row pivoting left the R chosen sensors short of full dynamical rank
    in 8 of 80 noise realisations (6 of 20 for R = 5 at 3 %), the subspace
    selection in none; the first R sensors in coordinate order failed in
    76. Neither is optimal (the best R-subset is a combinatorial problem).
    """
    if method not in SELECTION_METHODS:
        raise SpecbasisError(f"method: {method!r} is not one of {SELECTION_METHODS}")
    Xa, _ = _single(X)
    Xa = times_pow2(Xa, -unit_exponent(Xa))  # exact; the choice is scale-free, squares are not
    n, N = Xa.shape
    limit = min(n, N)
    keep = _indices("keep", keep, n)
    if R is None:
        R = max(estimate_rank(Xa).rank, len(keep), 1)
    R = integer("R", R, 1, limit, expected=f"an integer number of coordinates in 1..{limit} "
                f"(the data have {n} coordinates and {N} columns)")
    if len(keep) > R:
        raise SpecbasisError(f"keep: {len(keep)} coordinates to keep but only R = {R} to choose")
    norms = row_norms(Xa)
    if np.any(norms == 0):
        raise SpecbasisError(
            f"X: row(s) {np.flatnonzero(norms == 0).tolist()} are all zero; remove those "
            "coordinates"
        )
    Xn = Xa / norms[:, None]
    if method == "pivoted":
        return np.asarray(_pivot(Xn.conj().T, keep, R), dtype=np.intp)
    # Left singular vectors of X̃ = Rrᴴ Qᴴ through the QR of X̃ᴴ (n ≤ N).
    r = sla.qr(Xn.conj().T, mode="r", check_finite=False)[0][:n]
    U = sla.svd(r.conj().T, full_matrices=False, check_finite=False)[0]
    chosen = _pivot(U[:, :R].conj().T, keep, R)
    # Order the chosen set as pivoted QR of their own rows would (keep first).
    sub = Xn[chosen].conj().T
    order = _pivot(sub, list(range(len(keep))), R)
    return np.asarray([chosen[i] for i in order], dtype=np.intp)


def _pivot(Y, keep, R):
    """Column-pivoted QR choice of R columns of Y, the ``keep`` columns first."""
    chosen = list(keep)
    if keep:
        # Remove the kept columns' span from the others, then pivot on what is left.
        Qk, _ = np.linalg.qr(Y[:, keep])
        Y = Y - Qk @ (Qk.conj().T @ Y)
        Y[:, keep] = 0.0
    if len(chosen) < R:
        _, piv = sla.qr(Y, mode="r", pivoting=True, check_finite=False)
        kept = set(keep)
        rest = [int(i) for i in piv if int(i) not in kept]
        chosen += rest[: R - len(chosen)]
    return chosen


# ------------------------------------------------------------------------------ internals


def _singular_values(Y):
    """Singular values of a short, wide (R, N) matrix through the QR of Yᴴ."""
    r = sla.qr(Y.conj().T, mode="r", check_finite=False)[0]
    return sla.svdvals(r[: Y.shape[0]])


def _single(X):
    if isinstance(X, ResponseData):
        return X.X, X.load_case
    return np.asarray(finite_array("X", X, ndim=2), dtype=complex), None


def _measurements(X, load_case, repeats):
    """Stack of measurements (p, R, N) and the load cases."""
    lc = None
    if isinstance(X, ResponseData):
        items, lc = [X.X], X.load_case
    elif (
        isinstance(X, Sequence)
        and not isinstance(X, (str, bytes))
        and len(X) > 0
        and all(isinstance(d, ResponseData) for d in X)
    ):
        items, lc = [d.X for d in X], X[0].load_case
    else:
        arr = finite_array("X", X)
        if arr.ndim == 3:
            items = list(arr)
        elif arr.ndim == 2:
            items = [arr]
        else:
            raise ShapeError(f"X: expected shape (R, N) or (p, R, N), got {arr.shape}")
    if repeats is not None:
        if isinstance(repeats, (str, bytes)) or not isinstance(repeats, Sequence | np.ndarray):
            raise SpecbasisError(
                f"repeats: expected a sequence of (R, N) arrays or ResponseData, got "
                f"{type(repeats).__name__}"
            )
        if len(repeats) == 0:
            raise EmptyDataError("repeats: is empty; pass at least one further measurement")
        for k, d in enumerate(repeats):
            items.append(d.X if isinstance(d, ResponseData) else finite_array(
                f"repeats[{k}]", d, ndim=2))
    shape = np.shape(items[0])
    for k, a in enumerate(items[1:], start=1):
        if np.shape(a) != shape:
            raise ShapeError(
                f"repeats: measurement {k} has shape {np.shape(a)} but the first has {shape}; "
                "repeats must hold the same coordinates and lines"
            )
    stack = np.asarray(items, dtype=complex)
    if load_case is not None:
        lc = np.asarray(load_case)
        if lc.shape != (shape[1],):
            raise ShapeError(f"load_case: expected shape ({shape[1]},), got {lc.shape}")
    return stack, lc


def _indices(name, values, n):
    return index_array(name, values, n, allow_empty=True, of=f"the {n} rows of X").tolist()
