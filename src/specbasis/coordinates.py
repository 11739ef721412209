"""Coordinates chosen by index or by label, as typed on a command line or passed from code.

Measured FRFs carry labels ``"node:direction"`` (``"12:+Z"``, from UFF
dataset 58; the grammar is :mod:`specbasis.labels`) or a bare node number for a
scalar (``"12"``); models number their coordinates ``0..n-1``. The functions here
turn a user's choice of coordinates into zero-based indices, one set of
rules for every option that takes coordinates:

- :func:`resolve_coordinates` — ``"12:+Z,13:+Z"``, ``"0,2,5-7"`` or a mix,
  to indices (and, on request, the sign of each);
- :func:`fold_directions` — labels on a negative axis (``"3:-Z"``) to the
  positive one, with the sign that flips the data (from :mod:`specbasis.labels`);
- :func:`label_index` — the lookup table behind both.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import Any

import numpy as np

from ._validate import integer, is_integer, str_sequence
from .errors import SpecbasisError
from .labels import fold_directions, label_key

__all__ = ["LabelIndex", "fold_directions", "label_index", "resolve_coordinates",
           "spec_tokens", "token_indices"]

_INDEX = re.compile(r"^\d+$")
_RANGE = re.compile(r"^(\d+)\s*-\s*(\d+)$")

# Error messages list the available labels up to this many, then say how many more.
_MAX_LISTED = 12

_GIVE = "give at least one coordinate index or label, e.g. '0,2,5-7' or '12:+Z,13:+Z'"


def _listing(labels: Sequence[str]) -> str:
    shown = ", ".join(labels[:_MAX_LISTED])
    more = len(labels) - _MAX_LISTED
    return shown + (f", ... ({more} more)" if more > 0 else "") if labels else "(none)"


class LabelIndex:
    """Lookup of labels by their normalised key, with sign folding.

    Built by :func:`label_index`; :meth:`find` returns ``(index, sign)``.

    Parameters
    ----------
    labels : sequence of str
        The available labels, in coordinate order.
    """

    def __init__(self, labels: Sequence[str]):
        self.labels = tuple(labels)
        # Lists, not single entries: "12:z" and "12:+Z" are distinct strings but one key;
        # refusing them here would also refuse addressing any other coordinate by index.
        self._exact: dict = {}
        self._axis: dict = {}
        for i, text in enumerate(self.labels):
            key = label_key(text)
            self._exact.setdefault(key, []).append(i)
            if isinstance(key, tuple) and key[1] != 0:
                self._axis.setdefault((key[0], abs(key[1])), []).append((i, np.sign(key[1])))

    def find(self, text: str) -> tuple[int, int] | None:
        """``(index, sign)`` of the coordinate ``text`` names, or None.

        ``sign`` is +1 for a match in the same direction, -1 when ``text``
        names the opposite direction of an available label (``"3:-Z"``
        against ``"3:+Z"``).

        Raises
        ------
        SpecbasisError
            ``text`` matches several labels (ones differing only in case or
            spelling of the same node and direction).
        """
        key = label_key(text)
        hits = [(i, 1) for i in self._exact.get(key, [])]
        if not hits and isinstance(key, tuple) and key[1] != 0:
            want = np.sign(key[1])
            hits = [(i, int(s * want)) for i, s in self._axis.get((key[0], abs(key[1])), [])]
        if len(hits) > 1:
            names = ", ".join(repr(self.labels[i]) for i, _ in hits)
            raise SpecbasisError(f"{text!r} matches several labels ({names}); rename them")
        return hits[0] if hits else None


def label_index(labels: Sequence[str]) -> LabelIndex:
    """Lookup table of ``labels`` by node and direction (see :func:`resolve_coordinates`).

    Parameters
    ----------
    labels : sequence of str
        Labels in coordinate order.

    Returns
    -------
    LabelIndex
        ``.find(text)`` gives ``(index, sign)`` or None.
    """
    return LabelIndex(str_sequence("labels", labels))


def _tokens(option: str, spec) -> list[str | int]:
    """Split ``spec`` into tokens: str pieces (stripped) and ints."""
    if isinstance(spec, str):
        tokens: list[str | int] = [t.strip() for t in spec.split(",")]
        if not any(tokens):
            raise SpecbasisError(f"{option}: {_GIVE} (got {spec!r})")
        if "" in tokens:
            raise SpecbasisError(
                f"{option}: {spec!r} holds an empty entry (two commas in a row, or a comma at "
                "an end); separate coordinates by single commas"
            )
        return tokens
    if isinstance(spec, bytes) or not isinstance(spec, Sequence | np.ndarray):
        raise SpecbasisError(
            f"{option}: expected a string such as '0,2,5-7' or a sequence of labels and "
            f"indices, got {type(spec).__name__}"
        )
    tokens = []
    for item in spec:
        if isinstance(item, bool | np.bool_):
            raise SpecbasisError(f"{option}: entry {item!r} is a bool; expected an index or label")
        if is_integer(item):
            tokens.append(int(item))
        elif isinstance(item, str):
            tokens.append(item.strip())
        else:
            raise SpecbasisError(
                f"{option}: entry {item!r} is neither an index (int) nor a label (str)"
            )
    if not tokens:
        raise SpecbasisError(f"{option}: {_GIVE} (got an empty sequence)")
    if "" in tokens:
        raise SpecbasisError(f"{option}: holds an empty label ''")
    return tokens


def spec_tokens(option: str, spec) -> list[str | int]:
    """The entries of a coordinate specification: ints and stripped strings.

    ``"0,2, 5-7"`` or a sequence of indices and labels, as :func:`resolve_coordinates`
    reads it (refused alike: empty entries, bools, other types).
    """
    return _tokens(option, spec)


def token_indices(token: str | int, option: str = "coordinates") -> list[int] | None:
    """The indices one entry of a specification names (an int, ``"3"``, ``"5 - 7"``), or
    None when it is a label.

    Raises
    ------
    SpecbasisError
        A range that runs backwards (``"7-5"``).
    """
    if isinstance(token, int):
        return [token]
    if _INDEX.match(token):
        return [int(token)]
    rng = _RANGE.match(token)
    if rng is None:
        return None
    lo, hi = int(rng.group(1)), int(rng.group(2))
    if lo > hi:
        raise SpecbasisError(
            f"{option}: range {token!r} runs backwards; write the lower index first "
            f"('{hi}-{lo}')"
        )
    return list(range(lo, hi + 1))


def resolve_coordinates(
    spec: str | Sequence[str | int],
    labels: Sequence[str] | None = None,
    option: str = "--coordinates",
    *,
    n: int | None = None,
    signs: bool = False,
) -> Any:
    """Zero-based coordinate indices from a specification by index, range or label.

    Parameters
    ----------
    spec : str or sequence of (str or int)
        Comma-separated tokens as typed on a command line
        (``"12:+Z,13:+Z"``, ``"0,2,5-7"``, ``"0,12:+Z"``), or a sequence whose
        items are single tokens (str) or indices (int). Order is kept.
    labels : sequence of str, optional
        Labels of the available coordinates, in index order. None: only
        indices can be given, and ``n`` says how many coordinates exist.
    option : str
        Name of the option or argument, used in error messages.
    n : int, optional
        Number of coordinates when ``labels`` is None (must equal
        ``len(labels)`` when both are given).
    signs : bool
        Also return the sign of each coordinate (see sign folding below).

    Returns
    -------
    indices : list of int
        One zero-based index per coordinate, in the order given.
    signs : numpy.ndarray of float, shape (len(indices),)
        Only with ``signs=True``: +1, or -1 where a label names the opposite
        direction of the available coordinate.

    Raises
    ------
    SpecbasisError
        An empty specification or entry; an index out of range (a hint
        names ``"=12"`` when ``12`` is also a label); a
        decreasing range; a label not among ``labels`` (the message lists
        the available ones, truncated when many); a label in the opposite
        direction without ``signs=True``; a coordinate selected twice.
        Every message names ``option`` and the offending token.

    Notes
    -----
    Rules, token by token:

    - Digits only (``"5"``) or an int: a zero-based index, ``0 <= i < n``.
    - Digits, dash, digits (``"5-7"``): the inclusive range 5, 6, 7.
    - Anything else: a label, matched against ``labels``. UFF labels
      ``"node:direction"`` match on node number and direction, case and
      white space aside, an omitted sign meaning ``+``: ``"12:z"``,
      ``" 12 : +Z "`` and ``"12:+Z"`` are one label. Other labels match
      exactly (white space at the ends aside).
    - A leading ``=`` forces a label, for labels that are digits only (UFF
      scalar coordinates such as ``"12"``): ``"=12"`` is the label ``12``,
      ``"12"`` the index 12.
    - Sign folding: a label on the opposite axis of an available one
      (``"3:-Z"`` when only ``"3:+Z"`` exists) names that coordinate with
      sign -1 (a response measured along -Z is minus the one along +Z).
      It is accepted only with ``signs=True``, where the caller applies
      the sign; otherwise it is refused, since taking the coordinate
      without the sign would silently flip the data.
    - A coordinate may be selected once.

    Examples
    --------
    >>> resolve_coordinates("0,2-3", n=5)
    [0, 2, 3]
    >>> resolve_coordinates("2:z,=7", ["1:+Z", "2:+Z", "7"])
    [1, 2]
    >>> resolve_coordinates("2:-Z", ["1:+Z", "2:+Z"], signs=True)
    ([1], array([-1.]))
    """
    if labels is not None:
        labels = str_sequence(option, labels)
        if n is not None and n != len(labels):
            raise SpecbasisError(
                f"{option}: n = {n} but {len(labels)} labels were given; expected one label "
                "per coordinate"
            )
        n = len(labels)
    elif n is None:
        raise SpecbasisError(f"{option}: without labels, the number of coordinates n is needed")
    n = integer(option, n, 0, expected="n to be a non-negative integer")
    index = LabelIndex(labels) if labels is not None else None

    def available() -> str:
        if labels is None:
            return f"expected indices 0..{n - 1} (this data has no labels)"
        return f"available: indices 0..{n - 1} or labels {_listing(labels)}"

    def checked(i: int, token) -> int:
        if not 0 <= i < n:
            where = "" if str(i) == str(token) else f" (in {token!r})"
            hint = ""
            try:
                if index is not None and index.find(str(i)) is not None:
                    hint = f"; to select the label '{i}', write '={i}'"
            except SpecbasisError:
                pass  # an ambiguous label is reported when it is asked for by name
            raise SpecbasisError(
                f"{option}: index {i}{where} is out of range; {available()}{hint}"
            )
        return i

    picked: list[tuple[int, float, str | int]] = []
    for token in _tokens(option, spec):
        named = token_indices(token, option)
        if named is not None:
            checked(named[-1], token)
            picked.extend((checked(i, token), 1.0, token) for i in named)
            continue
        assert isinstance(token, str)  # token_indices took the ints
        text = token[1:].strip() if token.startswith("=") else token
        if not text:
            raise SpecbasisError(f"{option}: {token!r} names no label after '='")
        if index is None:
            raise SpecbasisError(
                f"{option}: {token!r} is not an index, and this data has no labels to match "
                f"it against; expected indices 0..{n - 1}"
            )
        try:
            hit = index.find(text)
        except SpecbasisError as exc:
            raise SpecbasisError(f"{option}: {exc}") from None
        if hit is None:
            raise SpecbasisError(f"{option}: label {token!r} is not found; {available()}")
        i, sign = hit
        if sign < 0 and not signs:
            raise SpecbasisError(
                f"{option}: label {token!r} is the opposite direction of {index.labels[i]!r} "
                f"(index {i}); its data would have to be negated, which is not done here. "
                f"Select {index.labels[i]!r} (and negate the data yourself), or fold the "
                "directions of the file first (FRFData.fold_directions)"
            )
        picked.append((i, float(sign), token))

    first: dict[int, str | int] = {}
    for i, _, token in picked:
        if i in first:
            name = f" ({labels[i]})" if labels is not None else ""
            raise SpecbasisError(
                f"{option}: coordinate {i}{name} is selected twice, by {first[i]!r} and "
                f"{token!r}; select each coordinate once"
            )
        first[i] = token
    indices = [i for i, _, _ in picked]
    if signs:
        return indices, np.array([s for _, s, _ in picked], dtype=float)
    return indices
