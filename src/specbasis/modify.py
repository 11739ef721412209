"""Structural modification: predict the response of a modified structure from a model.

The paper's Introduction motivates identified models "for predicting the
effects of design changes". This module makes such changes — added masses,
springs and dampers — to a :class:`~specbasis.System` (identified, condensed or
finite-element) and predicts the receptance of the modified structure:

.. math::

    (-\\omega^2 (M + \\Delta M) + i\\omega (C + \\Delta C) + (K + \\Delta K)
    + i (D + \\Delta D))\\, x = f .

:func:`modified`
    the modified :class:`~specbasis.System` (the same as ``System.modified``; the
    matrix arithmetic and its checks are :mod:`specbasis.edits`); modifications as
    ``(n, n)`` matrices or as lists of ``(i, j, value)`` entries, in the model's own
    numbering ``0 .. n-1``.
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

import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._typing import ArrayLike
from ._validate import index_array
from .edits import MATRICES, entries
from .errors import CoordinateNotRetainedError, SpecbasisError
from .system import System

__all__ = [
    "CoordinateNotRetainedError",
    "Modification",
    "modified",
    "parse_entry",
    "predict_modification",
]

_KIND_NAMES = {
    "dM": ("point mass", None),
    "dK": ("grounded spring", "spring"),
    "dC": ("grounded damper", "damper"),
    "dD": ("grounded hysteretic element", "hysteretic element"),
}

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
    return system.modified(dM=dM, dK=dK, dC=dC, dD=dD)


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
            object.__setattr__(self, name, entries(name, getattr(self, name)))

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
        dM: list[tuple[int, int, float]] = []
        dK: list[tuple[int, int, float]] = []
        dC: list[tuple[int, int, float]] = []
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

    def describe(self, name=None) -> list[str]:
        """One line of plain text per entry, e.g. ``"point mass 0.4 at coordinate 3"``.

        ``name``: optional ``name(i) -> str | None``, a coordinate's label, written
        after its index (``"coordinate 3 (12:+Z)"``).
        """
        def at(i) -> str:
            label = name(i) if name is not None else None
            return f"{i} ({label})" if label else f"{i}"

        out = []
        for kind in MATRICES:
            grounded, connecting = _KIND_NAMES[kind]
            for i, j, v in getattr(self, kind):
                if i == j:
                    out.append(f"{grounded} {v:g} at coordinate {at(i)}")
                else:
                    out.append(f"{connecting} {v:g} between coordinates {at(i)} and {at(j)}")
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
    arr = index_array("coordinates", coordinates, unique=False)
    where = {int(c): r for r, c in enumerate(retained)}
    missing = [int(c) for c in arr if int(c) not in where]
    if missing:
        raise CoordinateNotRetainedError(
            f"coordinates: {missing} of the full model are not retained by the condensed model, "
            f"which keeps {list(retained)}",
            missing,
        )
    return [where[int(c)] for c in arr]


def predict_modification(
    model: System, modification: Any, omega: ArrayLike,
    coordinates: Sequence[int] | ArrayLike | None = None, return_model: bool = False
) -> Any:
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


# Moved in 0.2: figures to specbasis.plots, HTML pages to the command line's reports.
_MOVED = {
    "plot_prediction": "specbasis.plots",
    "prediction_html": "specbasis.cli.reports",
}


def __getattr__(name):
    if name in _MOVED:
        import importlib
        import warnings

        warnings.warn(
            f"specbasis.modify.{name} moved to {_MOVED[name]}.{name}; this alias goes in "
            "the next release",
            DeprecationWarning, stacklevel=2,
        )
        return getattr(importlib.import_module(_MOVED[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
