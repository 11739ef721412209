"""Coordinates by index, range and label: the rules of resolve_coordinates, fold_directions."""

import numpy as np
import pytest

from specbasis import SpecbasisError
from specbasis.coordinates import fold_directions, label_index, resolve_coordinates

LABELS = ["1:+X", "2:+Z", "3:+Z", "12", "tip", "7:-RX"]


# --- indices and ranges -------------------------------------------------------------------

def test_digits_are_zero_based_indices_and_ranges_are_inclusive():
    assert resolve_coordinates("0,2,5-7", n=9) == [0, 2, 5, 6, 7]
    assert resolve_coordinates(" 4 , 1 - 2 ", n=5) == [4, 1, 2]
    assert resolve_coordinates("3-3", n=4) == [3]


def test_sequences_take_ints_and_tokens_in_order():
    assert resolve_coordinates([3, np.int64(0), "1"], n=4) == [3, 0, 1]
    assert resolve_coordinates(np.array([2, 1]), n=3) == [2, 1]
    assert resolve_coordinates(["2:z", 0], LABELS) == [1, 0]


def test_index_out_of_range_is_refused_naming_option_and_token():
    with pytest.raises(SpecbasisError, match=r"--outputs: index 9 is out of range.*0\.\.5"):
        resolve_coordinates("0,9", LABELS, "--outputs")
    with pytest.raises(SpecbasisError, match=r"index 6 \(in '4-6'\) is out of range"):
        resolve_coordinates("4-6", n=5)
    with pytest.raises(SpecbasisError, match=r"index -1 is out of range"):
        resolve_coordinates([-1], n=5)


def test_backwards_range_is_refused():
    with pytest.raises(SpecbasisError, match=r"--coordinates: range '5-2' runs backwards.*'2-5'"):
        resolve_coordinates("5-2", n=9)


def test_labels_need_labels_and_indices_need_n():
    with pytest.raises(SpecbasisError, match=r"-c: '2:\+Z' is not an index, and this data "
                                             r"has no labels to match it against; expected "
                                             r"indices 0\.\.3$"):
        resolve_coordinates("2:+Z", None, "-c", n=4)
    with pytest.raises(SpecbasisError, match="number of coordinates n is needed"):
        resolve_coordinates("0", None)
    with pytest.raises(SpecbasisError, match="n = 3 but 6 labels"):
        resolve_coordinates("0", LABELS, n=3)


# --- labels ------------------------------------------------------------------------------

@pytest.mark.parametrize("token", ["2:+Z", "2:Z", "2:z", " 2 : + z ", "02:+Z"])
def test_uff_labels_match_on_node_and_direction_ignoring_case_space_and_plus(token):
    assert resolve_coordinates(token, LABELS) == [1]


def test_other_labels_match_exactly_and_mixed_specs_work():
    assert resolve_coordinates("tip, 0, 3:+Z", LABELS) == [4, 0, 2]
    with pytest.raises(SpecbasisError, match="label 'TIP' is not found"):
        resolve_coordinates("TIP", LABELS)


def test_digits_only_label_is_addressed_with_equals():
    assert resolve_coordinates("=12", LABELS) == [3]
    assert resolve_coordinates("= 12,=7:-RX", LABELS) == [3, 5]
    # "3" is the index 3, which here happens to be the label "12".
    assert resolve_coordinates("3", LABELS) == [3]
    with pytest.raises(SpecbasisError, match=r"to select the label '12', write '=12'"):
        resolve_coordinates("12", LABELS)
    with pytest.raises(SpecbasisError, match=r"'=' names no label after '='"):
        resolve_coordinates("=", LABELS)


def test_unknown_label_lists_the_available_ones_truncated():
    with pytest.raises(SpecbasisError, match=r"--refs: label '9:\+Y' is not found; available: "
                                             r"indices 0\.\.5 or labels 1:\+X, 2:\+Z, 3:\+Z, "
                                             r"12, tip, 7:-RX$"):
        resolve_coordinates("0,9:+Y", LABELS, "--refs")
    many = [f"{i}:+Z" for i in range(1, 41)]
    with pytest.raises(SpecbasisError, match=r"labels 1:\+Z, .*, 12:\+Z, \.\.\. \(28 more\)$"):
        resolve_coordinates("99:+Z", many)


def test_ambiguous_labels_are_refused_only_when_asked_for():
    labels = ["5:+Z", "5:z", "6:+X"]
    assert resolve_coordinates("2,0-1", labels) == [2, 0, 1]
    assert resolve_coordinates("6:x", labels) == [2]
    with pytest.raises(SpecbasisError, match=r"-o: '5:z' matches several labels \('5:\+Z', "
                                             r"'5:z'\)"):
        resolve_coordinates("5:z", labels, "-o")


# --- sign folding ----------------------------------------------------------------------

def test_opposite_direction_resolves_with_sign_minus_one_when_signs_are_asked_for():
    idx, signs = resolve_coordinates("3:-Z,1:+X,7:+RX", LABELS, signs=True)
    assert idx == [2, 0, 5]
    np.testing.assert_array_equal(signs, [-1.0, 1.0, -1.0])
    idx, signs = resolve_coordinates("0-1", LABELS, signs=True)
    assert idx == [0, 1] and signs.tolist() == [1.0, 1.0]


def test_opposite_direction_is_refused_without_signs_naming_both_labels():
    with pytest.raises(SpecbasisError, match=r"--coordinates: label '3:-Z' is the opposite "
                                             r"direction of '3:\+Z' \(index 2\)"):
        resolve_coordinates("3:-Z", LABELS)


def test_same_axis_exact_match_wins_over_folding():
    labels = ["3:+Z", "3:-Z"]
    assert resolve_coordinates("3:-Z", labels, signs=True)[0] == [1]
    assert resolve_coordinates("3:Z", labels) == [0]


def test_scalar_labels_do_not_fold():
    with pytest.raises(SpecbasisError, match="not found"):
        resolve_coordinates("12:+X", LABELS)


# --- refusals ----------------------------------------------------------------------------

def test_duplicates_are_refused_naming_both_tokens():
    with pytest.raises(SpecbasisError, match=r"--coordinates: coordinate 1 \(2:\+Z\) is "
                                             r"selected twice, by '1' and '2:z'"):
        resolve_coordinates("1,2:z", LABELS)
    with pytest.raises(SpecbasisError, match=r"coordinate 3 is selected twice, by '2-4' and 3"):
        resolve_coordinates(["2-4", 3], n=5)


@pytest.mark.parametrize("spec, match", [
    ("", "give at least one coordinate index or label"),
    ("  ", "give at least one"),
    (" , ", "give at least one"),
    ([], "give at least one"),
    ("0,,1", "empty entry"),
    ("0,", "empty entry"),
    ([True], "bool"),
    ([1.5], "neither an index"),
    (3, "expected a string"),
    ([" "], "empty label"),
])
def test_malformed_specs_are_refused(spec, match):
    with pytest.raises(SpecbasisError, match=f"--coordinates: .*{match}"):
        resolve_coordinates(spec, LABELS)


def test_labels_must_be_strings():
    with pytest.raises(SpecbasisError, match="sequence of str"):
        resolve_coordinates("0", "1:+X")
    with pytest.raises(SpecbasisError, match="must be str"):
        resolve_coordinates("0", [1, 2])


# --- fold_directions and label_index ----------------------------------------------------

def test_fold_directions_turns_negative_axes_positive_with_sign():
    folded, signs = fold_directions(["3:-Z", "4:+X", "12", "tip", "5:y", "7:-RX"])
    assert folded == ["3:+Z", "4:+X", "12", "tip", "5:+Y", "7:+RX"]
    np.testing.assert_array_equal(signs, [-1, 1, 1, 1, 1, -1])


def test_fold_directions_refuses_a_collision_naming_both():
    with pytest.raises(SpecbasisError, match=r"responses: '3:\+Z' and '3:-Z' both fold onto "
                                             r"'3:\+Z'"):
        fold_directions(["3:+Z", "1:+X", "3:-Z"], "responses")


def test_label_index_finds_index_and_sign():
    index = label_index(LABELS)
    assert index.find("2:Z") == (1, 1)
    assert index.find("2:-Z") == (1, -1)
    assert index.find("12") == (3, 1)
    assert index.find("13") is None
