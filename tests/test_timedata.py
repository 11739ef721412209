"""TimeData: validation at the door, channel lookup and selection, excitation marks."""

import numpy as np
import pytest

from specbasis.errors import EmptyDataError, NonFiniteError, ShapeError, SpecbasisError
from specbasis.timedata import QUANTITIES, TimeData, channel_index

FS = 2048.0


@pytest.fixture()
def rig():
    """Hammer force, two accelerometers and a strain gauge of unknown quantity."""
    rng = np.random.default_rng(3)
    return TimeData(rng.normal(size=(4, 256)), FS, ["1:+Z", "2:+Z", "3:-Y", "gauge"],
                    quantities=["force", "acceleration", "acceleration", None], t0=0.5)


def test_shape_properties_and_time_axis(rig):
    assert (rig.n_channels, rig.n_samples) == (4, 256)
    assert rig.duration == 256 / FS
    np.testing.assert_array_equal(rig.time, 0.5 + np.arange(256) / FS)
    assert rig.time[1] - rig.time[0] == pytest.approx(1 / FS)


def test_force_quantity_is_the_excitation_by_default(rig):
    assert rig.excitation == (True, False, False, False)
    assert rig.forces.tolist() == [0] and rig.responses.tolist() == [1, 2, 3]
    # Used as an index it picks rows, not a single element.
    assert rig.data[rig.forces].shape == (1, 256)


def test_defaults_label_channels_like_frfdata_and_mark_nothing():
    td = TimeData(np.zeros((3, 10)), 100.0)
    assert td.labels == ("1:+X", "2:+X", "3:+X")
    assert td.quantities == (None, None, None)
    assert td.excitation == (False, False, False)
    assert td.t0 == 0.0


def test_data_is_a_read_only_float64_copy():
    raw = np.arange(12, dtype=np.int32).reshape(2, 6)
    td = TimeData(raw, 10.0)
    raw[0, 0] = 99
    assert td.data.dtype == np.float64 and td.data[0, 0] == 0.0
    with pytest.raises(ValueError, match="read-only"):
        td.data[0, 0] = 1.0


def test_channel_finds_labels_by_node_and_direction(rig):
    assert rig.channel("2:+Z") == 1
    assert rig.channel(" 2 : z") == 1
    assert rig.channel("gauge") == 3


def test_channel_refuses_an_unknown_label_listing_the_channels(rig):
    with pytest.raises(SpecbasisError, match=r"no channel '9:\+Z'.*1:\+Z, 2:\+Z, 3:-Y, gauge"):
        rig.channel("9:+Z")


def test_channel_refuses_the_opposite_direction(rig):
    with pytest.raises(SpecbasisError, match=r"'3:\+Y' names the opposite direction of .*'3:-Y'"):
        rig.channel("3:+Y")


def test_select_keeps_order_and_channel_descriptions(rig):
    sub = rig.select(["gauge", 0])
    assert sub.labels == ("gauge", "1:+Z")
    assert sub.quantities == (None, "force")
    assert sub.excitation == (False, True)
    np.testing.assert_array_equal(sub.data, rig.data[[3, 0]])
    assert (sub.fs, sub.t0) == (rig.fs, rig.t0)
    assert rig.select("1-2").labels == ("2:+Z", "3:-Y")


def test_select_refuses_a_channel_twice(rig):
    with pytest.raises(SpecbasisError, match="channels"):
        rig.select([1, "2:+Z"])


def test_with_excitation_marks_exactly_the_named_channels(rig):
    moved = rig.with_excitation(["2:+Z", "gauge"])
    assert moved.excitation == (False, True, False, True)
    assert rig.excitation == (True, False, False, False)  # the original is unchanged
    assert moved.with_excitation([]).excitation == (False,) * 4
    np.testing.assert_array_equal(moved.data, rig.data)


def test_repr_is_short(rig):
    assert repr(rig) == "TimeData(4 channels x 256 samples, fs=2048 Hz (0.125 s), excitation: 1:+Z)"


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"data": np.zeros(5)}, ShapeError,
         r"data: expected a 2-D array \(n_channels, n_samples\)"),
        ({"data": np.zeros((2, 0))}, EmptyDataError, "data: is empty"),
        ({"data": np.ones((2, 3)) * 1j}, ShapeError, "data: holds complex values"),
        ({"data": [["a", "b"]]}, ShapeError, "data: expected a numeric array"),
        ({"fs": 0.0}, SpecbasisError, "fs: must be > 0"),
        ({"fs": float("nan")}, SpecbasisError, "fs: expected a finite real number"),
        # The spectrum's top line, pi fs rad/s, and the record's length, n / fs, are floats.
        ({"fs": 1e308}, SpecbasisError,
         r"fs: 1e\+308 Hz puts the spectrum's top line \(pi fs rad/s\) or the record's length "
         r"\(4 samples / fs\) beyond the float range"),
        ({"fs": 1e-308}, SpecbasisError, r"fs: 1e-308 Hz puts .* beyond the float range"),
        ({"t0": float("inf")}, SpecbasisError, "t0: expected a finite real number"),
        ({"labels": ["a"]}, ShapeError, "labels: got 1 labels for 2 channels"),
        ({"labels": "ab"}, SpecbasisError, "labels: expected a sequence of str"),
        ({"labels": ["12:Z", "12:+Z"]}, SpecbasisError,
         r"labels: '12:\+Z' \(as '12:Z'\) names more than one channel"),
        ({"quantities": ["force", "pressure"]}, SpecbasisError,
         "quantities: 'pressure' is not a quantity; expected one of 'force'"),
        ({"excitation": [1, 0]}, SpecbasisError, "excitation: expected one bool per channel"),
        ({"excitation": [True]}, ShapeError, "excitation: got 1 entries for 2 channels"),
    ],
)
def test_bad_arguments_are_refused_naming_them(kwargs, error, match):
    args = {"data": np.zeros((2, 4)), "fs": 100.0} | kwargs
    with pytest.raises(error, match=match):
        TimeData(**args)


def test_nan_sample_is_named_by_channel_label_and_index():
    data = np.zeros((2, 50))
    data[1, 17] = np.nan
    with pytest.raises(NonFiniteError, match=r"channel '2:\+X' at index \(1, 17\)"):
        TimeData(data, 10.0)


def test_quantities_are_the_four_of_uff():
    assert QUANTITIES == ("force", "displacement", "velocity", "acceleration")


def test_a_driving_point_has_a_force_and_a_response_at_one_label():
    rng = np.random.default_rng(0)
    td = TimeData(rng.standard_normal((3, 64)), 100.0, ["1:+Z", "1:+Z", "2:+Z"],
                  quantities=["force", "acceleration", "acceleration"])
    assert td.excitation == (True, False, False)
    # The shared label means the force where a role is wanted.
    assert td.with_excitation(["1:+Z"]).excitation == (True, False, False)
    assert channel_index("1:+Z", td.labels, "channel", among=td.forces) == 0
    # Within one role labels stay unique.
    with pytest.raises(SpecbasisError, match="names more than one channel"):
        TimeData(rng.standard_normal((2, 64)), 100.0, ["1:+Z", "1:z"],
                 quantities=["acceleration", "acceleration"])


def test_a_float64_array_is_shared_read_only_and_others_are_copied():
    # A C-contiguous float64 array is shared (a recording is not held twice): TimeData's
    # view is read-only, the caller's array keeps its flags and is the recording.
    x = np.random.default_rng(0).standard_normal((2, 64))
    td = TimeData(x, 100.0)
    assert np.shares_memory(td.data, x) and not td.data.flags.writeable
    assert x.flags.writeable                                  # the caller's flags untouched
    with pytest.raises(ValueError, match="read-only"):
        td.data[0, 0] = 99.0
    x[0, 0] = 99.0                                            # as for any NumPy view
    assert td.data[0, 0] == 99.0
    assert np.shares_memory(TimeData(td.data, 100.0).data, x)
    # Not float64, or not contiguous: copied (converted), and read-only too.
    strided = TimeData(x[:, ::2], 100.0).data
    assert not np.shares_memory(strided, x) and not strided.flags.writeable
    single = TimeData(x.astype(np.float32), 100.0).data
    assert single.dtype == np.float64 and not np.shares_memory(single, x)
    np.testing.assert_array_equal(single, x.astype(np.float32).astype(np.float64))


def test_the_readers_hand_their_arrays_over_without_a_second_copy(tmp_path):
    from specbasis.io import read_time

    rows = np.vstack([np.arange(256) / 256.0, np.random.default_rng(1).standard_normal((2, 256))])
    np.save(tmp_path / "r.npy", rows)
    td = read_time(tmp_path / "r.npy")
    assert td.fs == 256.0 and td.data.shape == (2, 256) and td.data.base is not None
    np.testing.assert_array_equal(td.data, rows[1:])


def test_excitation_ranges_read_as_resolve_coordinates_reads_them():
    # One grammar: "0 - 1" is the range 0-1 (blanks allowed), counting every channel, not
    # a label to look for among the forces; a range that runs backwards is refused.
    td = TimeData(np.random.default_rng(0).standard_normal((4, 64)), 100.0,
                  ["a1", "f1", "a2", "f2"],
                  quantities=["acceleration", "force", "acceleration", "force"])
    for spec in ("0-1", "0 - 1", [0, 1], ["0 - 1"]):
        assert td.with_excitation(spec).excitation == (True, True, False, False)
    assert td.with_excitation("f2").excitation == (False, False, False, True)
    with pytest.raises(SpecbasisError, match=r"range '1-0' runs backwards"):
        td.with_excitation("1-0")


def test_file_indices_shift_past_the_time_channel_with_the_same_grammar():
    from specbasis.io.time import file_indices

    # The file's channel 0 is its time: file indices 1..5 are channels 0..4 read.
    assert file_indices("1-2", 0, 6) == [0, 1]
    assert file_indices("1 - 2, 4", 0, 6) == [0, 1, 3]
    assert file_indices(["F", 5], 0, 6) == ["F", 4]
    with pytest.raises(SpecbasisError, match=r"range '4-3' runs backwards"):
        file_indices("1,4-3", 0, 6)
    with pytest.raises(SpecbasisError, match=r"index 0 is the file's time channel"):
        file_indices("0-1", 0, 6)
