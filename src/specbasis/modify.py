"""Structural modification: predict the response of a modified structure from a model.

The paper's Introduction motivates identified models "for predicting the
effects of design changes". This module makes such changes — added masses,
springs and dampers — to a :class:`~specbasis.System` (identified, condensed or
finite-element) and predicts the receptance of the modified structure:

.. math::

    (-\\omega^2 (M + \\Delta M) + i\\omega (C + \\Delta C) + (K + \\Delta K)
    + i (D + \\Delta D))\\, x = f .

:func:`modified`
    the modified :class:`~specbasis.System` (``System.modified`` delegates here);
    modifications as ``(n, n)`` matrices or as lists of ``(i, j, value)`` entries,
    in the model's own numbering ``0 .. n-1``.
:class:`Modification`
    a bundle of entries (``dM``, ``dK``, ``dC``, ``dD``) with a parser of the
    command-line syntax (``"3:0.4"``, ``"2-4:3.0"``); for a condensed model its
    coordinates are those of the larger (full) model, mapped through
    ``System.retained``.
:func:`predict_modification`
    the FRFs ``(n_freq, R, R)`` of the modified model.

Entries
-------
``(i, i, v)``
    a point mass ``v`` (``dM``), a grounded spring (``dK``), a grounded viscous
    damper (``dC``) or a grounded hysteretic element (``dD``) at coordinate ``i``:
    ``v`` is added to entry ``(i, i)``.
``(i, j, v)``, ``i != j``
    a spring / damper connecting coordinates ``i`` and ``j``: ``v`` is added to
    ``(i, i)`` and ``(j, j)`` and ``-v`` to ``(i, j)`` and ``(j, i)``. Masses
    cannot connect two coordinates (a lumped mass sits at one); give a
    consistent mass of a rigid link as a matrix.

Repeated entries add up. A Python ``list`` or ``tuple`` is always read as a
list of entries; pass a matrix as a NumPy array or a ``scipy.sparse`` matrix.

Physical checks
---------------
- Masses of entries must be ``>= 0`` (a negative point mass is refused).
- Spring and damper values may be negative — a softened or removed spring, a
  removed damper — but a modification that makes ``M`` not positive definite,
  or ``K``, ``C`` or ``D`` indefinite where they were not, is refused: such a
  model has no physical counterpart (negative damping is a power source).
  A matrix that was indefinite already (an identified damping matrix from noisy
  data may be) is left to the caller. The checks run only when the
  modification itself is not positive semi-definite; sparse models are checked
  by the inertia of a symmetric LDLᵀ factorisation, never densified.

Damping kinds
-------------
The damping of a modification adds to the model's own, whatever its kind: a
viscous damper (``dC``) added to a hysteretic-only model (``D``, e.g. identified
by :func:`~specbasis.identify_complex_stiffness`) gives a model with both ``C``
and ``D``, and ``dD`` added to a viscous or undamped model likewise. Nothing is
refused: a System holds Eqs. (3) and (4) together, and the modified structure
really has both mechanisms. Each keeps its own frequency dependence (``iωC``
grows with frequency, ``iD`` does not), so a damper is not converted into an
equivalent hysteretic term.
"""

from __future__ import annotations

import numbers
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ._validate import check_finite, system_matrix
from .errors import (
    CoordinateNotRetainedError,
    MatrixPropertyError,
    NonFiniteError,
    ShapeError,
    SpecbasisError,
)
from .system import System

__all__ = [
    "CoordinateNotRetainedError",
    "Modification",
    "modified",
    "parse_entry",
    "plot_prediction",
    "predict_modification",
    "prediction_html",
]

#: Modification names and the System matrices they change.
MATRICES = {"dM": "M", "dK": "K", "dC": "C", "dD": "D"}

_KIND_NAMES = {
    "dM": ("point mass", None),
    "dK": ("grounded spring", "spring"),
    "dC": ("grounded damper", "damper"),
    "dD": ("grounded hysteretic element", "hysteretic element"),
}

# Relative eigenvalue tolerances of the definiteness checks (of max |eigenvalue|).
_PSD_RTOL = 1e-10
_PD_RTOL = 1e-12

# Largest sparse order densified when the LDL^T inertia cannot be read (SuperLU pivoted off
# the diagonal): a dense eigvalsh of that size takes a few seconds.
_MAX_DENSE_CHECK = 3000


# --------------------------------------------------------------------------- entries


def _index(name: str, k: int, value) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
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


def _entries(name: str, value) -> tuple[tuple[int, int, float], ...]:
    """Validate a list of ``(i, j, value)`` entries (ranges are checked against a model later)."""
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


def _check_range(name: str, entries, n: int, system: System) -> None:
    for k, (i, j, v) in enumerate(entries):
        for c in (i, j):
            if c >= n:
                hint = ""
                if system.retained is not None:
                    hint = (
                        f"; this model is condensed (it keeps coordinates "
                        f"{list(system.retained)} of a larger model) and modified() takes its "
                        "own numbering 0..n-1 — Modification and predict_modification take "
                        "the larger model's"
                    )
                raise ShapeError(
                    f"{name}: entry {k} ({i}, {j}, {v:g}) refers to coordinate {c}, outside "
                    f"the model's coordinates 0..{n - 1} (n = {n}){hint}"
                )


def _assemble(entries, n: int, sparse: bool):
    rows, cols, vals = [], [], []
    for i, j, v in entries:
        if i == j:
            rows.append(i), cols.append(i), vals.append(v)
        else:
            rows += [i, j, i, j]
            cols += [i, j, j, i]
            vals += [v, v, -v, -v]
    A = sp.coo_array((np.asarray(vals, float), (np.asarray(rows, np.intp),
                                                  np.asarray(cols, np.intp))), shape=(n, n))
    return sp.csr_array(A) if sparse else A.toarray()


def _matrix(name: str, value, n: int, sparse: bool):
    """Validate a matrix-form modification; return it dense or CSR like the model."""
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


def _as_modification(name: str, value, n: int, system: System):
    """``(matrix, is_psd)`` of one modification in the storage of ``system``."""
    sparse = system.is_sparse
    if not (sp.issparse(value) or isinstance(value, np.ndarray) or hasattr(value, "__array__")):
        entries = _entries(name, value)
        _check_range(name, entries, n, system)
        # Each entry with v >= 0 is positive semi-definite, so their sum is.
        return _assemble(entries, n, sparse), all(v >= 0 for _, _, v in entries)
    mat = _matrix(name, value, n, sparse)
    return mat, _block_psd(mat)


# --------------------------------------------------------------------------- definiteness


def _block_psd(A) -> bool:
    """Whether a (usually low-rank, local) modification matrix is positive semi-definite."""
    if sp.issparse(A):
        touched = np.unique(sp.coo_array(A).coords[0]) if A.nnz else np.array([], np.intp)
        if touched.size == 0:
            return True
        if touched.size > _MAX_DENSE_CHECK:
            return False  # conservatively: the result is then checked
        block = A[touched][:, touched].toarray()
    else:
        touched = np.flatnonzero(np.any(A != 0, axis=1))
        if touched.size == 0:
            return True
        block = A[np.ix_(touched, touched)]
    w = np.linalg.eigvalsh(block)
    return bool(w.min() >= -_PSD_RTOL * max(np.abs(w).max(), np.finfo(float).tiny))


def _definiteness(A, strict: bool) -> tuple[bool, str]:
    """``(ok, detail)``: A positive definite (strict) or semi-definite, and what was seen."""
    if not sp.issparse(A):
        w = np.linalg.eigvalsh(A)
        scale = max(np.abs(w).max(), np.finfo(float).tiny)
        ok = w.min() > _PD_RTOL * scale if strict else w.min() >= -_PSD_RTOL * scale
        return bool(ok), f"smallest eigenvalue {w.min():.3g}, largest {w.max():.3g}"
    A = sp.csc_array(A, dtype=float)
    scale = float(abs(A).max()) if A.nnz else 0.0
    if scale == 0.0:
        return (not strict), "all entries zero"
    if not strict:
        # Shift a semi-definite matrix to a definite one, so that a zero pivot cannot stop
        # the factorisation; an eigenvalue below -shift still gives a negative pivot.
        A = sp.csc_array(A + _PSD_RTOL * scale * sp.eye_array(A.shape[0], format="csc"))
    try:
        lu = spla.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options={"SymmetricMode": True})
    except RuntimeError:
        return False, "singular"
    if not np.array_equal(lu.perm_r, lu.perm_c):
        # SuperLU pivoted off the diagonal: the pivots no longer give the inertia.
        if A.shape[0] > _MAX_DENSE_CHECK:
            return True, "not checked"
        return _definiteness(A.toarray(), strict)
    # Symmetric permutation, no pivoting: A = P L D L^T P^T with D = diag(U), and by
    # Sylvester's law of inertia the signs of the pivots are those of the eigenvalues.
    d = lu.U.diagonal()
    tol = (_PD_RTOL if strict else 0.0) * np.abs(d).max()
    bad = int(np.count_nonzero(d <= tol)) if strict else int(np.count_nonzero(d < 0))
    return bad == 0, f"{bad} non-positive pivot(s) of its LDLᵀ factorisation"


def _check_physical(name: str, target: str, original, result) -> None:
    strict = target == "M"
    ok, detail = _definiteness(result, strict)
    if ok:
        return
    if original is not None and not _definiteness(original, strict)[0]:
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


# --------------------------------------------------------------------------- modified


def modified(system: System, dM=None, dK=None, dC=None, dD=None) -> System:
    """The model with masses, springs and dampers added (or removed).

    Parameters
    ----------
    system : System
        The model to modify (dense or sparse; identified, condensed or FE).
    dM, dK, dC, dD : array_like, scipy.sparse matrix or list of (i, j, value), optional
        Changes of the mass, stiffness, viscous and hysteretic damping
        matrices: an ``(n, n)`` real symmetric matrix (NumPy array or sparse),
        or a list of entries ``(i, j, value)`` in the model's own numbering
        ``0 .. n-1`` — ``(i, i, v)`` a point mass / grounded spring / grounded
        damper at ``i``, ``(i, j, v)`` with ``i != j`` a spring or damper
        connecting ``i`` and ``j`` (see the module notes). A list or tuple is
        always read as entries.

    Returns
    -------
    System
        A new model ``(M + dM, K + dK, C + dC, D + dD)``, stored like
        ``system`` (sparse stays sparse, dense stays dense), with the same
        ``retained``. A damping matrix the model lacks is created: ``dC``
        added to a hysteretic-only model gives it both ``C`` and ``D``.

    Raises
    ------
    ShapeError
        An entry refers to a coordinate outside ``0 .. n-1``, is not an
        ``(i, j, value)`` triple of integers and a real number, or a matrix
        does not have shape ``(n, n)``.
    NonFiniteError
        A value is NaN or infinite.
    MatrixPropertyError
        A negative or connecting point mass; a matrix that is not real or
        symmetric; a modification that makes ``M`` not positive definite, or
        ``K``, ``C`` or ``D`` indefinite where they were semi-definite.
    SpecbasisError
        ``system`` is not a System.

    Examples
    --------
    >>> from specbasis.examples import chain
    >>> s = chain([1.0, 1.0], [10.0, 10.0])
    >>> modified(s, dM=[(1, 1, 0.5)], dK=[(0, 1, 2.0)]).K
    array([[ 22., -12.],
           [-12.,  12.]])
    """
    if not isinstance(system, System):
        raise SpecbasisError(
            f"system: expected a specbasis.System, got {type(system).__name__}"
        )
    n = system.n
    mats = {"M": system.M, "K": system.K, "C": system.C, "D": system.D}
    for name, value in (("dM", dM), ("dK", dK), ("dC", dC), ("dD", dD)):
        if value is None:
            continue
        target = MATRICES[name]
        delta, psd = _as_modification(name, value, n, system)
        original = mats[target]
        result = delta if original is None else original + delta
        if system.is_sparse:
            result = sp.csr_array(result, dtype=float)
        if not psd:
            _check_physical(name, target, original, result)
        mats[target] = result
    return System(mats["M"], mats["K"], C=mats["C"], D=mats["D"], retained=system.retained)


# --------------------------------------------------------------------------- Modification


# "I-J": the dash that joins two coordinates is followed by a node number (or "=" of a
# "=label"); the one in a direction ("12:-Z") is not.
_JOIN = re.compile(r"^(.+?)-(?=[0-9=])(.+)$")


def _index_token(token: str) -> int:
    return int(token)


def _pairs(text: str, option: str, kind: str, coordinate=None) -> tuple[int, int, float]:
    # The value follows the last colon, so labels such as "12:+Z" may stand for I and J.
    coords, sep, value = text.rpartition(":")
    forms = {
        "mass": "I:MASS with MASS >= 0 (e.g. 3:0.4)",
        "ground": "I:VALUE (e.g. 3:2.5)",
        "either": "I-J:VALUE between two coordinates (e.g. 2-4:3.0) or I:VALUE to ground",
        "connect": "I-J:VALUE (e.g. 2-4:3.0)",
    }[kind]
    if not sep:
        raise SpecbasisError(f"{option}: {text!r} lacks ':VALUE'; expected {forms}")
    joined = _JOIN.match(coords.strip())
    lo, dash, hi = (joined.group(1), "-", joined.group(2)) if joined else (coords, "", "")
    resolve = _index_token if coordinate is None else coordinate
    try:
        i = resolve(lo.strip())
        j = resolve(hi.strip()) if dash else i
    except ValueError:
        raise SpecbasisError(
            f"{option}: {text!r} does not start with zero-based coordinate(s); expected {forms}"
        ) from None
    if i < 0 or j < 0:
        raise SpecbasisError(f"{option}: {text!r} has a negative coordinate; expected {forms}")
    if dash and kind in ("mass", "ground"):
        raise SpecbasisError(f"{option}: {text!r} names two coordinates; expected {forms}")
    if kind == "connect" and (not dash or i == j):
        raise SpecbasisError(f"{option}: {text!r} must connect two coordinates; expected {forms}")
    if dash and i == j:
        raise SpecbasisError(
            f"{option}: {text!r} connects coordinate {i} to itself; write {i}:VALUE for a "
            "grounded element"
        )
    try:
        v = float(value)
    except ValueError:
        raise SpecbasisError(f"{option}: {text!r} has value {value!r}, not a number") from None
    if not np.isfinite(v):
        raise SpecbasisError(f"{option}: {text!r} has a non-finite value; expected a number")
    if kind == "mass" and v < 0:
        raise SpecbasisError(f"{option}: {text!r} is a negative mass; expected {forms}")
    return i, j, v


def parse_entry(text: str, option: str = "modification", kind: str = "either",
                coordinate=None):
    """Parse the command-line syntax of one or more entries.

    Parameters
    ----------
    text : str
        ``"I:VALUE"`` (a point mass, or an element from ``I`` to the ground) or
        ``"I-J:VALUE"`` (an element connecting ``I`` and ``J``); several
        separated by commas, ``"3:0.4,5:0.1"``. Coordinates zero-based.
    option : str
        Name of the option, for the error messages (e.g. ``"--add-mass"``).
    kind : {"either", "mass", "ground", "connect"}
        Which forms are accepted: both, ``I:VALUE`` only (``"mass"`` for
        point masses, which must be >= 0; ``"ground"`` for grounded elements)
        or ``I-J:VALUE`` only.
    coordinate : callable, optional
        ``coordinate(token) -> int`` for each of ``I`` and ``J``, e.g. to
        accept labels (``"12:+Z:0.4"``, ``"12:+Z-13:+Z:3e4"``: the value
        follows the last colon); it raises ``ValueError`` or
        :class:`SpecbasisError` for a token it does not know. Default:
        ``int``.

    Returns
    -------
    list of (int, int, float)

    Raises
    ------
    SpecbasisError
        Malformed text (the message names ``option``).
    """
    if kind not in ("either", "mass", "ground", "connect"):
        raise SpecbasisError(f"kind: {kind!r} is not one of 'either', 'mass', 'ground', "
                             "'connect'")
    parts = [p.strip() for p in str(text).split(",") if p.strip()]
    if not parts:
        raise SpecbasisError(f"{option}: is empty; expected entries such as 3:0.4 or 2-4:3.0")
    return [_pairs(p, option, kind, coordinate) for p in parts]


@dataclass(frozen=True)
class Modification:
    """Added masses, springs and dampers, as lists of ``(i, j, value)`` entries.

    Parameters
    ----------
    dM, dK, dC, dD : sequence of (int, int, float)
        Entries of the mass, stiffness, viscous and hysteretic damping changes
        (see :func:`modified`). For a condensed model (``System.retained``
        set) the coordinates are those of the **larger model**, mapped through
        ``retained`` by :meth:`localize`; otherwise the model's own.

    Raises
    ------
    ShapeError, NonFiniteError, MatrixPropertyError
        Malformed entries, non-finite values, negative or connecting masses
        (ranges are checked against a model by :meth:`apply`).

    Examples
    --------
    >>> mod = Modification.from_cli(add_mass=["3:0.4"], add_spring=["2-4:3.0"])
    >>> mod.dM, mod.dK
    (((3, 3, 0.4),), ((2, 4, 3.0),))
    """

    dM: tuple = ()
    dK: tuple = ()
    dC: tuple = ()
    dD: tuple = ()

    def __post_init__(self):
        for name in MATRICES:
            object.__setattr__(self, name, _entries(name, getattr(self, name)))

    @classmethod
    def from_cli(
        cls,
        add_mass: Iterable[str] = (),
        add_spring: Iterable[str] = (),
        ground_spring: Iterable[str] = (),
        add_damper: Iterable[str] = (),
        ground_damper: Iterable[str] = (),
        coordinate=None,
    ) -> Modification:
        """Build a modification from the command-line options' strings.

        ``add_mass`` ``"I:M"``; ``add_spring`` / ``add_damper`` ``"I-J:V"``
        (connecting) or ``"I:V"`` (grounded); ``ground_spring`` /
        ``ground_damper`` ``"I:V"``. Each string may hold several entries
        separated by commas. Dampers are viscous (``dC``). ``coordinate``:
        as in :func:`parse_entry` (labels for ``I`` and ``J``).
        """
        dM, dK, dC = [], [], []
        for texts, option, kind, out in (
            (add_mass, "--add-mass", "mass", dM),
            (add_spring, "--add-spring", "either", dK),
            (ground_spring, "--ground-spring", "ground", dK),
            (add_damper, "--add-damper", "either", dC),
            (ground_damper, "--ground-damper", "ground", dC),
        ):
            for text in texts or ():
                out.extend(parse_entry(text, option, kind, coordinate))
        return cls(dM=tuple(dM), dK=tuple(dK), dC=tuple(dC))

    @property
    def is_empty(self) -> bool:
        """True when no entry is given."""
        return not any(getattr(self, name) for name in MATRICES)

    @property
    def coordinates(self) -> tuple[int, ...]:
        """The coordinates the modification touches, ascending."""
        return tuple(sorted({c for name in MATRICES for i, j, _ in getattr(self, name)
                             for c in (i, j)}))

    def localize(self, retained: Sequence[int] | None) -> Modification:
        """The same modification in the numbering of a condensed model.

        Parameters
        ----------
        retained : sequence of int or None
            ``System.retained`` of the model: ``retained[r]`` is the larger
            model's coordinate kept as coordinate ``r``. None: returned as is.

        Raises
        ------
        CoordinateNotRetainedError
            A coordinate is not retained (the message names it).
        """
        if retained is None:
            return self
        where = {int(c): r for r, c in enumerate(retained)}
        missing = [c for c in self.coordinates if c not in where]
        if missing:
            raise CoordinateNotRetainedError(
                f"modification: coordinate(s) {missing} of the full model are not retained by "
                f"the condensed model, which keeps {list(retained)}; a condensed model can "
                "only be modified at its retained coordinates",
                missing,
            )
        return Modification(**{
            name: tuple((where[i], where[j], v) for i, j, v in getattr(self, name))
            for name in MATRICES
        })

    def as_kwargs(self) -> dict[str, list]:
        """``{"dM": [...], ...}`` of the non-empty entry lists, for :func:`modified`."""
        return {name: list(getattr(self, name)) for name in MATRICES if getattr(self, name)}

    def apply(self, system: System) -> System:
        """The modified model: entries mapped through ``system.retained``, then :func:`modified`."""
        if not isinstance(system, System):
            raise SpecbasisError(
                f"model: expected a specbasis.System, got {type(system).__name__}"
            )
        return modified(system, **self.localize(system.retained).as_kwargs())

    def describe(self) -> list[str]:
        """One line of plain text per entry, e.g. ``"point mass 0.4 at coordinate 3"``."""
        out = []
        for name in MATRICES:
            grounded, connecting = _KIND_NAMES[name]
            for i, j, v in getattr(self, name):
                if i == j:
                    out.append(f"{grounded} {v:g} at coordinate {i}")
                else:
                    out.append(f"{connecting} {v:g} between coordinates {i} and {j}")
        return out


def _modification(value) -> Modification:
    if isinstance(value, Modification):
        return value
    if isinstance(value, Mapping):
        unknown = sorted(set(value) - set(MATRICES))
        if unknown:
            raise SpecbasisError(
                f"modification: unknown key(s) {unknown}; expected some of {list(MATRICES)}"
            )
        return Modification(**{k: v for k, v in value.items() if v is not None})
    raise SpecbasisError(
        "modification: expected a Modification or a mapping {'dM': [(i, j, value), ...], ...}, "
        f"got {type(value).__name__}"
    )


def _local_coordinates(coordinates, retained):
    if coordinates is None or retained is None:
        return coordinates
    arr = np.asarray(coordinates)
    if arr.ndim != 1 or arr.dtype == bool or not np.issubdtype(arr.dtype, np.integer):
        raise ShapeError(
            f"coordinates: expected a 1-D sequence of integer coordinate indices, got shape "
            f"{arr.shape} and dtype {arr.dtype}"
        )
    where = {int(c): r for r, c in enumerate(retained)}
    missing = [int(c) for c in arr if int(c) not in where]
    if missing:
        raise CoordinateNotRetainedError(
            f"coordinates: {missing} of the full model are not retained by the condensed model, "
            f"which keeps {list(retained)}",
            missing,
        )
    return [where[int(c)] for c in arr]


def predict_modification(model: System, modification, omega, coordinates=None,
                         return_model: bool = False):
    """Receptance of the modified structure predicted by a model.

    Parameters
    ----------
    model : System
        Identified (e.g. ``System(M, K, C=identify_damping(...))``), condensed
        or full model of the original structure.
    modification : Modification or mapping
        The added masses, springs and dampers (``{"dM": [(3, 3, 0.4)], ...}``
        is accepted too). When ``model.retained`` is set (a condensed model),
        its coordinates are in the **full model's** numbering and are mapped
        through ``model.retained``.
    omega : array_like, shape (n_freq,)
        Angular frequencies, rad/s.
    coordinates : sequence of int, length R, optional
        Coordinates of the returned FRF — in the full model's numbering for a
        condensed model, like the modification. Default: all of the model's.
    return_model : bool
        Also return the modified System.

    Returns
    -------
    H : numpy.ndarray, complex, shape (n_freq, R, R)
        Receptance of the modified model at ``coordinates``.
    System, optional
        The modified model (``return_model=True``).

    Raises
    ------
    CoordinateNotRetainedError
        A coordinate of the modification or of ``coordinates`` is not kept by
        the condensed model (the message names it).
    ShapeError, NonFiniteError, MatrixPropertyError, SpecbasisError
        As :func:`modified` and :meth:`System.frf`.
    """
    mod = _modification(modification)
    new = mod.apply(model)
    H = new.frf(omega, coordinates=_local_coordinates(coordinates, model.retained))
    return (H, new) if return_model else H


# --------------------------------------------------------------------------- output


def plot_prediction(omega, original, predicted, labels, natural_frequencies=None, title=None,
                    reference=None, unit="rad/s"):
    """Overlay of original and predicted FRFs (magnitude and phase).

    Parameters
    ----------
    omega : ndarray, shape (n_freq,)
        Frequencies, in ``unit`` (only drawn).
    original, predicted : ndarray, complex, shape (n_frf, n_freq)
        FRFs of the original and of the modified model, one per row.
    labels : sequence of str, length n_frf
    natural_frequencies : (ndarray, ndarray), optional
        Before and after, drawn as vertical lines (grey dashed, black dotted).
    reference : ndarray, complex, shape (n_frf, n_freq), optional
        A measured or true FRF of the modified structure, drawn as dots.
    unit : str
        Unit of ``omega`` and ``natural_frequencies``, for the axis label.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from .plots import _COLORS, _figure

    omega = np.asarray(omega)
    fig = _figure(figsize=(8, 6.5), layout="constrained")
    ax_mag, ax_ph = fig.subplots(2, 1, sharex=True, height_ratios=(2, 1))
    for k, label in enumerate(labels):
        color = _COLORS[k % len(_COLORS)]
        ax_mag.semilogy(omega, np.abs(original[k]), color=color, lw=0.9, ls="--", alpha=0.7)
        ax_mag.semilogy(omega, np.abs(predicted[k]), color=color, lw=1.4, label=label)
        ax_ph.plot(omega, np.degrees(np.angle(original[k])), "--", color=color, lw=0.7,
                   alpha=0.7)
        ax_ph.plot(omega, np.degrees(np.angle(predicted[k])), color=color, lw=1.0)
        if reference is not None:
            ax_mag.semilogy(omega, np.abs(reference[k]), ".", color=color, ms=2.5)
    if natural_frequencies is not None:
        for wn, style in zip(natural_frequencies, (("0.6", "--"), ("k", ":")), strict=False):
            for v in np.asarray(wn):
                if omega[0] <= v <= omega[-1]:
                    for ax in (ax_mag, ax_ph):
                        ax.axvline(v, color=style[0], ls=style[1], lw=0.8, zorder=0)
    for ax in (ax_mag, ax_ph):
        ax.grid(True, which="both", alpha=0.3)
    ax_mag.plot([], [], "k--", lw=0.9, label="original (dashed)")
    ax_mag.plot([], [], "k-", lw=1.4, label="modified (solid)")
    ax_mag.set_ylabel("|receptance|")
    ax_mag.legend(ncol=3, fontsize=8)
    ax_ph.set_ylabel("phase (deg)")
    ax_ph.set_yticks([-180, -90, 0, 90, 180])
    ax_ph.set_xlabel("f (Hz)" if unit == "Hz" else f"ω ({unit})")
    ax_mag.set_title(title or "Predicted effect of the modification")
    return fig


def prediction_html(title: str, summary: Sequence[str], frequencies_table: Sequence[Sequence],
                    png: bytes) -> str:
    """A self-contained HTML page: summary lines, a table and a PNG embedded as base64.

    Parameters
    ----------
    title : str
    summary : sequence of str
        Bullet lines (plain text, escaped).
    frequencies_table : sequence of rows
        First row the header; cells are converted with ``str`` and escaped.
    png : bytes
        The figure as PNG.

    Returns
    -------
    str
        The page, built with :class:`specbasis.html_report.HtmlReport`.
    """
    from .html_report import HtmlReport

    head, *rows = frequencies_table
    return (
        HtmlReport(title)
        .items(summary)
        .heading("Undamped natural frequencies")
        .table(rows, header=head)
        .heading("FRFs")
        .figure(png, alt="original and predicted FRFs")
        .to_html()
    )
