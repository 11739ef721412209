"""Coordinate labels of measured data: ``"node:direction"``, as test data name coordinates.

Measured FRFs name each coordinate by a node number and a direction, as UFF
dataset 58 stores them (directions 1..6 = X, Y, Z, RX, RY, RZ, negative for the
negative axis, 0 = a scalar coordinate): the label of node 12, direction +3 is
``"12:+Z"``, of a scalar at node 12 ``"12"``. This module holds that grammar —
writing (:func:`label`), parsing (:func:`node_direction`), the key labels are
compared by (:func:`label_key`) and sign folding (:func:`fold_directions`) —
for the file formats (:mod:`specbasis.io`), the coordinate choices of
:mod:`specbasis.coordinates` and the command line alike.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np

from ._validate import str_sequence
from .errors import SpecbasisError

__all__ = ["DIRECTIONS", "fold_directions", "label", "label_key", "node_direction"]

#: Direction names of directions 1..6.
DIRECTIONS = ("X", "Y", "Z", "RX", "RY", "RZ")
_LABEL = re.compile(r"^\s*(\d+)\s*(?::\s*([+-]?)\s*(X|Y|Z|RX|RY|RZ)\s*)?$", re.IGNORECASE)


def label(node, direction) -> str:
    """The label of a node and a signed direction.

    Parameters
    ----------
    node : int
        Node number.
    direction : int
        0 (a scalar coordinate) or +-1 .. +-6 (X, Y, Z, RX, RY, RZ; negative
        for the negative axis).

    Returns
    -------
    str
        ``"12:+Z"`` for node 12, direction 3; ``"12"`` for direction 0.

    Raises
    ------
    SpecbasisError
        A direction outside 0, +-1 .. +-6.

    Examples
    --------
    >>> label(12, 3), label(7, -4), label(5, 0)
    ('12:+Z', '7:-RX', '5')
    """
    node, direction = int(node), int(direction)
    if direction == 0:
        return str(node)
    if not 1 <= abs(direction) <= 6:
        raise SpecbasisError(
            f"direction: {direction} at node {node} is not a UFF direction (0, +-1..+-6)"
        )
    return f"{node}:{'+' if direction > 0 else '-'}{DIRECTIONS[abs(direction) - 1]}"


def node_direction(text: str) -> tuple[int, int]:
    """Inverse of :func:`label`: ``"12:+Z"`` -> ``(12, 3)``, ``"12:-RX"`` -> ``(12, -4)``.

    Case and white space do not matter and an omitted sign means ``+``
    (``"12: z"`` -> ``(12, 3)``); a node number alone is a scalar, ``(12, 0)``.

    Raises
    ------
    SpecbasisError
        ``text`` is not of that form.

    Examples
    --------
    >>> node_direction("12:+Z"), node_direction("3: -rx"), node_direction("12")
    ((12, 3), (3, -4), (12, 0))
    """
    m = _LABEL.match(text)
    if m is None:
        raise SpecbasisError(
            f"labels: {text!r} cannot be written to UFF, which needs 'node:direction' "
            "(a node number and one of +X, -Y, Z, RX, ..., e.g. '12:+Z') or a node number alone"
        )
    node, sign, name = m.groups()
    if name is None:
        return int(node), 0
    d = DIRECTIONS.index(name.upper()) + 1
    return int(node), -d if sign == "-" else d


def label_key(text: str):
    """Normalised comparison key of a label: ``(node, signed direction)`` or the stripped text.

    Labels ``"node:direction"`` compare by node number and direction, so
    ``"12:Z"``, ``"12: +z"`` and ``"012:+Z"`` are one coordinate; any other
    label is compared exactly (white space at the ends ignored).

    Examples
    --------
    >>> label_key("012: z") == label_key("12:+Z"), label_key(" ref A ")
    (True, 'ref A')
    """
    try:
        return node_direction(text)
    except SpecbasisError:
        return text.strip()


def fold_directions(labels: Sequence[str], name: str = "labels") -> tuple[list[str], np.ndarray]:
    """Labels on negative axes folded onto the positive ones, with the sign of each.

    Parameters
    ----------
    labels : sequence of str
        Labels, ``"node:direction"`` (UFF) or anything else.
    name : str
        Name of the argument, used in error messages.

    Returns
    -------
    folded : list of str
        UFF labels written canonically with a ``+`` direction (``"3:-Z"`` and
        ``"3:z"`` -> ``"3:+Z"``, ``"12"`` stays ``"12"``); other labels
        unchanged.
    signs : numpy.ndarray of float, shape (len(labels),)
        -1 where the direction was negative, else +1: data measured along
        the label multiplied by the sign is the data along ``folded``.

    Raises
    ------
    SpecbasisError
        Two labels fold onto one (both ``"3:+Z"`` and ``"3:-Z"`` are there),
        naming them.

    Examples
    --------
    >>> fold_directions(["3:-Z", "4:+X", "12"])
    (['3:+Z', '4:+X', '12'], array([-1.,  1.,  1.]))
    """
    labels = str_sequence(name, labels)
    folded, signs = [], np.ones(len(labels))
    for i, text in enumerate(labels):
        key = label_key(text)
        if isinstance(key, tuple):
            node, direction = key
            folded.append(label(node, abs(direction)))
            if direction < 0:
                signs[i] = -1.0
        else:
            folded.append(text)
    seen: dict[str, str] = {}
    for text, new in zip(labels, folded, strict=True):
        if new in seen:
            raise SpecbasisError(
                f"{name}: {seen[new]!r} and {text!r} both fold onto {new!r}; a coordinate "
                "may be measured along one direction of an axis only, so drop one of them"
            )
        seen[new] = text
    return folded, signs
