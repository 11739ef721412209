"""The label grammar of coordinates: ``"node:direction"`` written, read, compared, folded."""

from __future__ import annotations

import numpy as np
import pytest

from specbasis import SpecbasisError
from specbasis.labels import DIRECTIONS, fold_directions, label, label_key, node_direction


@pytest.mark.parametrize("direction", [0, *range(1, 7), *range(-6, 0)])
@pytest.mark.parametrize("node", [0, 7, 12345])
def test_label_and_node_direction_are_inverse(node, direction):
    text = label(node, direction)
    assert node_direction(text) == (node, direction)
    if direction:
        name = DIRECTIONS[abs(direction) - 1]
        assert text == f"{node}:{'+' if direction > 0 else '-'}{name}"
    else:
        assert text == str(node)


@pytest.mark.parametrize("spelling", ["12:+Z", "12:z", " 12 : +z ", "012:Z", "12:+z"])
def test_spellings_of_one_coordinate_share_one_key(spelling):
    assert label_key(spelling) == (12, 3) == label_key("12:+Z")


def test_labels_that_are_not_node_direction_compare_as_text():
    assert label_key("  ref A ") == "ref A"
    assert label_key("12:-Z") != label_key("12:+Z")


@pytest.mark.parametrize("bad", ["", "Z", "12:Q", "12:+", "a:+Z", "12:+Z:1"])
def test_malformed_labels_are_refused_naming_the_form(bad):
    with pytest.raises(SpecbasisError, match="node:direction"):
        node_direction(bad)


@pytest.mark.parametrize("direction", [7, -7, 10])
def test_directions_beyond_six_are_refused(direction):
    with pytest.raises(SpecbasisError, match="direction: .* is not a UFF direction"):
        label(3, direction)


def test_folding_negates_negative_axes_and_writes_them_canonically():
    folded, signs = fold_directions(["3:-Z", "3:x", "4:-RY", "12", "ref"])
    assert folded == ["3:+Z", "3:+X", "4:+RY", "12", "ref"]
    np.testing.assert_array_equal(signs, [-1, 1, -1, 1, 1])


def test_folding_refuses_both_directions_of_one_axis():
    with pytest.raises(SpecbasisError, match=r"'3:\+Z' and '3:-Z' both fold onto '3:\+Z'"):
        fold_directions(["3:+Z", "3:-Z"])
