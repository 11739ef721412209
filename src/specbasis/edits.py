"""Changes to a model's matrices: added masses, springs and dampers, and the checks of the result.

The arithmetic behind :meth:`specbasis.System.modified` and
:func:`specbasis.modified`, on the matrices alone (it knows nothing of
:class:`~specbasis.System`, so the model can use it without an import cycle).
A change is an ``(n, n)`` real symmetric matrix (NumPy array or
``scipy.sparse``) or a list of ``(i, j, value)`` entries in the model's own
numbering: ``(i, i, v)`` a point mass or grounded element, ``(i, j, v)`` an
element connecting ``i`` and ``j``. A change that is not positive semi-definite
is allowed only if the result is still physical. The rules in full are in
:mod:`specbasis.modify`.
"""

from __future__ import annotations

import numbers
from collections.abc import Iterable

import numpy as np
import scipy.sparse as sp

from ._linalg import definiteness, is_psd_modification
from ._validate import check_finite, is_integer, system_matrix
from .errors import MatrixPropertyError, NonFiniteError, ShapeError

__all__ = ["MATRICES", "apply_changes", "entries"]

#: Modification names and the System matrices they change.
MATRICES = {"dM": "M", "dK": "K", "dC": "C", "dD": "D"}


def _index(name: str, k: int, value) -> int:
    if not is_integer(value):
        raise ShapeError(
            f"{name}: entry {k} has coordinate {value!r}; coordinates must be integer "
            "indices (zero-based)"
        )
    value = int(value)
    if value < 0:
        raise ShapeError(
            f"{name}: entry {k} has coordinate {value}; coordinates are zero-based "
            "indices >= 0"
        )
    return value


def entries(name: str, value) -> tuple[tuple[int, int, float], ...]:
    """Validate a list of ``(i, j, value)`` entries of the change ``name`` (``"dM"``, ...).

    Coordinates must be integers >= 0 (their range is checked against a model
    by :func:`apply_changes`), values finite reals; ``dM`` entries must be
    point masses ``(i, i, m)`` with ``m >= 0``.

    Returns
    -------
    tuple of (int, int, float)

    Raises
    ------
    ShapeError, NonFiniteError, MatrixPropertyError
        Malformed entries, non-finite values, negative or connecting masses.
    """
    if isinstance(value, (str, bytes)) or not isinstance(value, Iterable):
        raise ShapeError(
            f"{name}: expected a list of (i, j, value) entries or an (n, n) matrix, got "
            f"{type(value).__name__} {value!r}"
        )
    out = []
    for k, item in enumerate(value):
        try:
            i, j, v = item
        except (TypeError, ValueError):
            raise ShapeError(
                f"{name}: entry {k} is {item!r}; expected an (i, j, value) triple such as "
                "(3, 3, 0.4) — pass a matrix as a NumPy array, not a list"
            ) from None
        i, j = _index(name, k, i), _index(name, k, j)
        if isinstance(v, bool) or not isinstance(v, numbers.Real):
            raise ShapeError(
                f"{name}: entry {k} ({i}, {j}) has value {v!r}; expected a real number"
            )
        v = float(v)
        if not np.isfinite(v):
            raise NonFiniteError(
                f"{name}: entry {k} ({i}, {j}) has value {v}; expected a finite number"
            )
        if name == "dM":
            if i != j:
                raise MatrixPropertyError(
                    f"dM: entry {k} ({i}, {j}, {v:g}) connects two coordinates; a point mass "
                    "sits at one coordinate, (i, i, m) — give a distributed mass as a matrix"
                )
            if v < 0:
                raise MatrixPropertyError(
                    f"dM: entry {k} adds a negative mass {v:g} at coordinate {i}; added masses "
                    "must be >= 0 (remove mass with a matrix dM, which is checked to keep M "
                    "positive definite)"
                )
        out.append((i, j, v))
    return tuple(out)


def _check_range(name: str, items, n: int, retained) -> None:
    for k, (i, j, v) in enumerate(items):
        for c in (i, j):
            if c >= n:
                hint = ""
                if retained is not None:
                    hint = (
                        f"; this model is condensed (it keeps coordinates "
                        f"{list(retained)} of a larger model) and modified() takes its "
                        "own numbering 0..n-1 — Modification and predict_modification take "
                        "the larger model's"
                    )
                raise ShapeError(
                    f"{name}: entry {k} ({i}, {j}, {v:g}) refers to coordinate {c}, outside "
                    f"the model's coordinates 0..{n - 1} (n = {n}){hint}"
                )


def _assemble(items, n: int, sparse: bool):
    rows, cols, vals = [], [], []
    for i, j, v in items:
        if i == j:
            rows.append(i)
            cols.append(i)
            vals.append(v)
        else:
            rows += [i, j, i, j]
            cols += [i, j, j, i]
            vals += [v, v, -v, -v]
    A = sp.coo_array((np.asarray(vals, float), (np.asarray(rows, np.intp),
                                                  np.asarray(cols, np.intp))), shape=(n, n))
    return sp.csr_array(A) if sparse else A.toarray()


def _matrix(name: str, value, n: int, sparse: bool):
    """Validate a matrix-form change; return it dense or CSR like the model."""
    if sp.issparse(value):
        shape = value.shape
    else:
        try:
            arr = np.asarray(value)
        except (TypeError, ValueError) as exc:
            raise ShapeError(f"{name}: cannot be read as a numeric matrix ({exc})") from None
        shape = arr.shape
    if len(shape) != 2 or shape != (n, n):
        raise ShapeError(
            f"{name}: a matrix modification must have the model's shape ({n}, {n}), got "
            f"shape {shape}"
        )
    if sp.issparse(value):
        check_finite(name, sp.csr_array(value).data)
    mat = system_matrix(name, value if sp.issparse(value) else arr, allow_sparse=True)
    if sparse:
        return sp.csr_array(mat, dtype=float)
    return mat.toarray().astype(float) if sp.issparse(mat) else np.asarray(mat, dtype=float)


def _as_change(name: str, value, n: int, sparse: bool, retained):
    """``(matrix, is_psd)`` of one change, stored like the model (dense or CSR)."""
    if not (sp.issparse(value) or isinstance(value, np.ndarray) or hasattr(value, "__array__")):
        items = entries(name, value)
        _check_range(name, items, n, retained)
        # Each entry with v >= 0 is positive semi-definite, so their sum is.
        return _assemble(items, n, sparse), all(v >= 0 for _, _, v in items)
    mat = _matrix(name, value, n, sparse)
    return mat, is_psd_modification(mat)


def _check_physical(name: str, target: str, original, result) -> None:
    strict = target == "M"
    ok, detail = definiteness(result, strict)
    if ok:
        return
    if original is not None and not definiteness(original, strict)[0]:
        return  # already not definite: not made so by the modification
    need = "positive definite" if strict else "positive semi-definite"
    what = {
        "M": "more mass is removed than the structure has there",
        "K": "a spring is softened or removed beyond the stiffness the structure has there",
        "C": "a damper is removed beyond the damping the model has there (negative damping "
        "would feed power into the structure)",
        "D": "hysteretic damping is removed beyond what the model has there (negative "
        "damping would feed power into the structure)",
    }[target]
    raise MatrixPropertyError(
        f"{name}: makes {target} indefinite — the modified {target} is not {need} "
        f"({detail}): {what}"
    )


def apply_changes(matrices: dict, changes: dict, *, sparse: bool, retained=None) -> dict:
    """The matrices with the changes added, checked to stay physical.

    Parameters
    ----------
    matrices : dict
        ``{"M": M, "K": K, "C": C or None, "D": D or None}`` of a model of
        order ``n`` (validated: real symmetric, dense or CSR).
    changes : dict
        ``{"dM": ..., "dK": ..., "dC": ..., "dD": ...}``, each None or a
        change (matrix or entries, see the module notes).
    sparse : bool
        Whether the model is stored sparse (the result stays so).
    retained : sequence of int, optional
        ``System.retained`` of a condensed model, for the hint of a range error.

    Returns
    -------
    dict
        The new ``{"M", "K", "C", "D"}``; a damping matrix the model lacks is
        created by its change.

    Raises
    ------
    ShapeError, NonFiniteError, MatrixPropertyError
        As :func:`specbasis.modified`.
    """
    n = matrices["M"].shape[0]
    mats = dict(matrices)
    for name, value in changes.items():
        if value is None:
            continue
        target = MATRICES[name]
        delta, psd = _as_change(name, value, n, sparse, retained)
        original = mats[target]
        result = delta if original is None else original + delta
        if sparse:
            result = sp.csr_array(result, dtype=float)
        if not psd:
            _check_physical(name, target, original, result)
        mats[target] = result
    return mats
