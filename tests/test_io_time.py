"""Reading and writing time data: UFF 58/58b, .npz/.npy/.csv, TDMS; round trips and refusals."""

import re
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

pyuff = pytest.importorskip("pyuff")

from specbasis.errors import SpecbasisError, TimeFileNotFoundError, TimeReadWarning  # noqa: E402
from specbasis.io.time import TIME_FORMATS, read_time, write_time  # noqa: E402
from specbasis.timedata import TimeData  # noqa: E402

PYUFF_DATA = Path(__file__).resolve().parent / "data" / "pyuff"


@pytest.fixture()
def rig():
    """Hammer force, two responses, a reaction force; 51.2 kHz, starting at 0.25 s."""
    rng = np.random.default_rng(7)
    return TimeData(
        rng.normal(size=(4, 300)) * [[100.0], [1.0], [1e-3], [5.0]], 51200.0,
        ["1:+Z", "2:-Y", "3:+RX", "4"],
        quantities=["force", "acceleration", "displacement", "force"],
        excitation=[True, False, False, False], t0=0.25,
    )


def record(node=1, direction=3, data=None, func_type=1, ordinate=12, dt=1e-3, t0=0.0,
           binary=0, n=8):
    """A dataset-58 record built by pyuff itself (an independent writer)."""
    data = np.arange(1.0, n + 1) if data is None else np.asarray(data)
    x = t0 + dt * np.arange(data.size)
    return pyuff.prepare_58(
        binary=binary, func_type=func_type, rsp_node=node, rsp_dir=direction, ref_node=0,
        ref_dir=0, data=data, x=x, abscissa_spacing=1, abscissa_spec_data_type=17,
        ordinate_spec_data_type=ordinate, orddenom_spec_data_type=0,
    )


def write_uff(path, sets):
    pyuff.UFF(str(path)).write_sets(sets, mode="add")
    return path


# --- UFF round trips -------------------------------------------------------------------------


def test_uff_binary_round_trip_is_exact(tmp_path, rig):
    back = read_time(write_time(tmp_path / "rig.uff", rig, binary=True))
    np.testing.assert_array_equal(back.data, rig.data)
    assert back.fs == pytest.approx(rig.fs, rel=1e-12)
    assert back.t0 == pytest.approx(rig.t0, rel=1e-12)
    assert back.labels == ("1:+Z", "2:-Y", "3:+RX", "4")
    assert back.quantities == rig.quantities
    # Type 13 (excitation force) for the hammer, 9 (reaction force) for the other force.
    assert back.excitation == (True, False, False, False)


def test_uff_ascii_round_trip_to_its_printed_precision(tmp_path, rig):
    back = read_time(write_time(tmp_path / "rig.unv", rig))
    printed = np.vectorize(lambda v: float(f"{v:.11e}"))(rig.data)  # %20.11e, 12 digits
    np.testing.assert_array_equal(back.data, printed)
    # 1/51200 s is stored as 1.95312e-05 (51200.1 Hz); the whole rate is recovered.
    assert back.fs == 51200.0
    assert back.t0 == 0.25
    assert back.labels == rig.labels and back.excitation == rig.excitation


def test_uff_ascii_warns_when_the_sampling_rate_does_not_survive_6_digits(tmp_path, rig):
    odd = TimeData(rig.data, 51200.0 / 3, rig.labels, rig.excitation, rig.quantities)
    with pytest.warns(UserWarning, match="6 significant digits.*binary=True"):
        path = write_time(tmp_path / "odd.uff", odd)
    assert read_time(path).fs == pytest.approx(1 / float(f"{3 / 51200:.5e}"), rel=1e-12)
    assert read_time(path).fs == pytest.approx(51200 / 3, rel=5e-6)


def test_uff_excitation_that_is_no_force_cannot_be_kept(tmp_path, rig):
    base = rig.with_excitation(["2:-Y"])
    with pytest.warns(UserWarning, match=r"excitation channel\(s\) \['2:-Y'\].*read back as "
                                         "responses"):
        path = write_time(tmp_path / "base.uff", base, binary=True)
    assert read_time(path).excitation == (False,) * 4
    assert read_time(path, excitation="2:-Y").excitation == (False, True, False, False)


def test_uff_refuses_labels_that_are_not_node_direction(tmp_path):
    td = TimeData(np.zeros((1, 4)), 10.0, ["hammer"])
    with pytest.raises(SpecbasisError, match="'hammer' cannot be written to UFF"):
        write_time(tmp_path / "x.uff", td)
    assert not list(tmp_path.iterdir())  # no half-written file left


def test_uff_records_from_pyuff_give_labels_quantities_and_excitation(tmp_path):
    path = write_uff(tmp_path / "rig.uff", [
        record(node=5, direction=3, ordinate=13, data=[0.0, 9.0, 1.0, 0.0]),
        record(node=6, direction=-2, ordinate=11, data=[1.0, 2.0, 3.0, 4.0]),
        record(node=7, direction=0, ordinate=2, data=[4.0, 3.0, 2.0, 1.0]),
    ])
    td = read_time(path)
    assert td.labels == ("5:+Z", "6:-Y", "7")
    assert td.quantities == ("force", "velocity", None)  # 2 (stress) is none of the four
    assert td.excitation == (True, False, False)
    assert td.fs == 1000.0
    np.testing.assert_array_equal(td.data[0], [0.0, 9.0, 1.0, 0.0])


def test_uff_other_records_are_skipped_and_named(tmp_path):
    frf = pyuff.prepare_58(
        binary=0, func_type=4, rsp_node=9, rsp_dir=1, ref_node=5, ref_dir=3,
        data=np.ones(4, dtype=complex), x=np.arange(1.0, 5.0), abscissa_spacing=1,
        abscissa_spec_data_type=18, ordinate_spec_data_type=12, orddenom_spec_data_type=13)
    path = write_uff(tmp_path / "mixed.uff", [record(node=1), frf, record(node=2)])
    with pytest.warns(TimeReadWarning, match=r"skipped 1 record of dataset 58 with function "
                                             r"type 4 \(frequency response function\).*"
                                             r"2 time record\(s\).*record\(s\) 1 \(9:\+X\)"):
        td = read_time(path)
    assert td.labels == ("1:+Z", "2:+Z")


def test_uff_without_time_records_is_refused_saying_what_it_holds(tmp_path):
    frf = pyuff.prepare_58(
        binary=0, func_type=4, rsp_node=1, rsp_dir=1, ref_node=1, ref_dir=1,
        data=np.ones(4, dtype=complex), x=np.arange(1.0, 5.0), abscissa_spacing=1,
        abscissa_spec_data_type=18, ordinate_spec_data_type=12, orddenom_spec_data_type=13)
    path = write_uff(tmp_path / "frf.uff", [frf])
    with pytest.raises(SpecbasisError, match="holds 1 record of dataset 58 with function type 4"
                                             ".*expected time records"):
        read_time(path)


@pytest.mark.parametrize(
    ("second", "match"),
    [
        (record(node=2, dt=2e-3), r"at 500 Hz, but 1:\+Z has 8 at 1000 Hz"),
        (record(node=2, n=9), r"has 9 samples at 1000 Hz, but 1:\+Z has 8"),
        (record(node=2, t0=0.01), r"starts at 0.01 s, but 1:\+Z at 0 s"),
        (record(node=1), r"repeats channel 1:\+Z of time record 0"),
    ],
)
def test_uff_records_must_be_one_recording(tmp_path, second, match):
    path = write_uff(tmp_path / "two.uff", [record(node=1), second])
    with pytest.raises(SpecbasisError, match=match):
        read_time(path)


def test_uff_truncated_file_is_refused_naming_the_path(tmp_path, rig):
    path = write_time(tmp_path / "rig.uff", rig)
    path.write_bytes(path.read_bytes()[:-500])
    with pytest.raises(SpecbasisError, match=re.escape(str(path))):
        read_time(path)


def test_uff_binary_truncated_file_is_refused(tmp_path, rig):
    path = write_time(tmp_path / "rig.uff", rig, binary=True)
    path.write_bytes(path.read_bytes()[:-3000])
    with pytest.raises(SpecbasisError, match=re.escape(str(path))):
        read_time(path)


# --- UFF written by specbasis itself (issue 24) ------------------------------------------


def test_uff_58b_time_records_state_their_true_byte_count_and_hold_any_sample(tmp_path):
    # 64 samples at 1 kHz, one of them the double whose 8 bytes read "    -1\n@".
    sample = np.frombuffer(b"    -1\n@", "<f8")[0]
    data = np.random.default_rng(3).standard_normal((2, 64))
    data[1, 10] = sample
    td = TimeData(data, 1000.0, ["1:+Z", "9999999999:-X"], quantities=["force", "velocity"])
    path = write_time(tmp_path / "t.uff", td, binary=True)
    raw = path.read_bytes()
    # 64 (time, value) pairs of doubles: 1,024 bytes, as the ID line says (pyuff said 512).
    idlines = [line for line in raw.split(b"\n") if line.startswith(b"    58b")]
    assert [int(line[31:43]) for line in idlines] == [1024, 1024]
    back = read_time(path)
    np.testing.assert_array_equal(back.data, data)
    assert back.labels == ("1:+Z", "9999999999:-X")


@pytest.mark.parametrize("binary", [False, True])
def test_pyuff_reads_the_time_files_specbasis_writes(tmp_path, rig, binary):
    path = write_time(tmp_path / "rig.uff", rig, binary=binary)
    sets = pyuff.UFF(str(path)).read_sets()
    ours = read_time(path)
    assert [(s["rsp_node"], s["rsp_dir"]) for s in sets] == [(1, 3), (2, -2), (3, 4), (4, 0)]
    for k, s in enumerate(sets):
        np.testing.assert_array_equal(s["data"], ours.data[k])  # the same fields, read alike
    np.testing.assert_allclose(sets[0]["x"], ours.time, rtol=1e-5)


def test_uff_time_label_beyond_10_digits_is_refused_before_writing(tmp_path, rig):
    td = TimeData(rig.data[:2], rig.fs, ["1:+Z", "12345678901:+Z"])
    with pytest.raises(SpecbasisError, match=r"labels: label '12345678901:\+Z': node number "
                                             r"12345678901 has 11 digits"):
        write_time(tmp_path / "t.uff", td)
    assert list(tmp_path.iterdir()) == []


# --- real UFF files (pyuff's test data, MIT licence; see tests/data/pyuff/README.md) --------


def test_real_catman_ascii_time_record():
    path = PYUFF_DATA / "time-history-not-all-columns-filled.uff"
    td = read_time(path)
    lines = path.read_text(encoding="utf-8").splitlines()
    # Independent truth: the numbers printed on the data lines (after 13 header lines).
    printed = [float(v) for line in lines[13:-1] for v in line.split()]
    np.testing.assert_array_equal(td.data[0], printed)
    assert len(printed) == 13
    assert td.fs == 20000.0 and td.t0 == 0.0  # increment 5.00000E-005 s
    assert td.labels == ("0",) and td.quantities == (None,)  # ordinate type 1, general


def test_real_binary_58b_sine():
    td = read_time(PYUFF_DATA / "binary8byte.uff")
    assert (td.n_channels, td.n_samples, td.fs) == (1, 250, 100.0)
    assert td.labels == ("1",) and td.quantities == ("acceleration",)
    # The record is named "sine 5 Hz".
    np.testing.assert_allclose(td.data[0], np.sin(2 * np.pi * 5.0 * td.time), atol=1e-5)


# --- .npz / .npy / .csv --------------------------------------------------------------------


def test_npz_round_trip_is_exact(tmp_path, rig):
    td = rig.with_excitation(["1:+Z", "=4"])  # "4" alone is an index
    back = read_time(write_time(tmp_path / "rig.npz", td))
    np.testing.assert_array_equal(back.data, td.data)
    assert (back.fs, back.t0, back.labels) == (td.fs, td.t0, td.labels)
    assert back.excitation == (True, False, False, True)
    assert back.quantities == td.quantities
    with np.load(tmp_path / "rig.npz", allow_pickle=False) as z:
        assert z["labels"].dtype.kind == "U" and z["quantities"].dtype.kind == "U"


def test_npz_with_data_and_fs_only_takes_defaults(tmp_path):
    np.savez(tmp_path / "min.npz", data=np.ones((2, 5)), fs=np.float64(200.0))
    td = read_time(tmp_path / "min.npz")
    assert td.labels == ("1:+X", "2:+X") and td.excitation == (False, False) and td.t0 == 0.0


def test_npz_without_fs_or_time_channel_is_refused(tmp_path):
    np.savez(tmp_path / "nofs.npz", data=np.ones((2, 5)))
    with pytest.raises(SpecbasisError, match=r"stores no sampling rate and no channel is a "
                       r"time axis .*does not increase.*pass fs="):
        read_time(tmp_path / "nofs.npz")
    np.savez(tmp_path / "nodata.npz", fs=np.float64(1.0))
    with pytest.raises(SpecbasisError, match=r"lacks the array 'data'"):
        read_time(tmp_path / "nodata.npz")


def test_npz_with_pickled_objects_is_refused(tmp_path):
    np.savez(tmp_path / "obj.npz", data=np.ones((1, 3)), fs=np.float64(1.0),
             labels=np.array([{"a": 1}], dtype=object))
    with pytest.raises(SpecbasisError, match="never unpickles"):
        read_time(tmp_path / "obj.npz")


def test_npy_needs_fs_and_says_how(tmp_path, rig):
    path = write_time(tmp_path / "rig.npy", rig)
    with pytest.raises(SpecbasisError, match=r"stores no sampling rate.*pass fs= .*--fs"):
        read_time(path)
    td = read_time(path, fs=rig.fs, labels=rig.labels, excitation=["1:+Z"])
    np.testing.assert_array_equal(td.data, rig.data)
    assert td.labels == rig.labels and td.forces.tolist() == [0]


def test_npy_one_dimensional_is_one_channel_and_channels_lie_along_the_shorter_axis(tmp_path):
    # A 1-D array is one channel, even when it increases evenly (it is no time of its own).
    np.save(tmp_path / "one.npy", np.arange(6.0))
    assert read_time(tmp_path / "one.npy", fs=10.0).data.shape == (1, 6)
    tall = np.random.default_rng(2).normal(size=(100, 3))
    np.save(tmp_path / "tall.npy", tall)
    with warnings.catch_warnings():
        warnings.simplefilter("error")                 # 3 channels of 100: no doubt
        td = read_time(tmp_path / "tall.npy", fs=10.0)
    np.testing.assert_array_equal(td.data, tall.T)
    # 300 x 100 could be either: read by the rule, said in a warning, silenced by --layout.
    np.save(tmp_path / "either.npy", np.random.default_rng(3).normal(size=(300, 100)))
    with pytest.warns(TimeReadWarning, match=r"read as columns of channels: 100 channels of "
                                             r"300 samples.*layout='columns'"):
        assert read_time(tmp_path / "either.npy", fs=10.0).n_channels == 100
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert read_time(tmp_path / "either.npy", fs=10.0, layout="rows").n_channels == 300
    # An archive's labels say which axis the channels are, whatever its shape.
    np.savez(tmp_path / "wide.npz", data=tall, fs=np.float64(10.0),
             labels=np.array([f"{k}:+Z" for k in range(1, 101)]))
    assert read_time(tmp_path / "wide.npz").n_channels == 100
    # The layout forced: 100 channels of 3 samples, as stored.
    assert read_time(tmp_path / "tall.npy", fs=10.0, layout="rows").data.shape == (100, 3)
    assert read_time(tmp_path / "tall.npy", fs=10.0, layout="columns").n_channels == 3
    with pytest.raises(SpecbasisError, match=r"layout: 'sideways' is not a layout"):
        read_time(tmp_path / "tall.npy", fs=10.0, layout="sideways")


def test_csv_round_trip_is_exact(tmp_path, rig):
    back = read_time(write_time(tmp_path / "rig.csv", rig))
    np.testing.assert_array_equal(back.data, rig.data)
    assert back.fs == rig.fs and back.t0 == rig.t0
    assert back.labels == rig.labels
    first = (tmp_path / "rig.csv").read_text().splitlines()[0]
    assert first == '"time [s]","1:+Z","2:-Y","3:+RX","4"'


def test_csv_time_column_gives_fs_and_t0(tmp_path):
    t = 2.0 + np.arange(50) / 400.0
    np.savetxt(tmp_path / "a.csv", np.column_stack([t, np.sin(t), np.cos(t)]), delimiter=";",
               fmt="%.10g")
    td = read_time(tmp_path / "a.csv")
    assert td.fs == 400.0 and td.t0 == 2.0 and td.n_channels == 2
    np.testing.assert_allclose(td.data[1], np.cos(t), rtol=1e-9)


def test_csv_with_fs_and_no_time_column_is_all_channels(tmp_path):
    table = np.array([[0.0, 1, 2], [3, -1, 5], [6, 7, 9], [2, 10, 11]])
    np.savetxt(tmp_path / "b.csv", table, delimiter=",")
    td = read_time(tmp_path / "b.csv", fs=8.0)
    assert td.data.shape == (3, 4) and td.fs == 8.0
    np.testing.assert_array_equal(td.data[0], [0.0, 3.0, 6.0, 2.0])
    # Evenly increasing columns look like time axes: --time-channel none says they are not.
    # An evenly increasing first column is the time: --time-channel none says it is not.
    np.savetxt(tmp_path / "ramps.csv", np.arange(12.0).reshape(4, 3) / 8, delimiter=",")
    assert read_time(tmp_path / "ramps.csv", fs=8 / 3).n_channels == 2
    assert read_time(tmp_path / "ramps.csv", fs=8.0, time_channel="none").n_channels == 3


def test_csv_with_fs_and_a_time_header_drops_the_time_column(tmp_path):
    (tmp_path / "c.csv").write_text("Time (s),force\n0.0,1\n0.001,2\n0.002,3\n")
    td = read_time(tmp_path / "c.csv", fs=1000.0)
    assert td.labels == ("force",) and td.fs == 1000.0
    np.testing.assert_array_equal(td.data, [[1.0, 2.0, 3.0]])


def test_csv_uneven_time_column_is_refused(tmp_path):
    t = np.arange(20) / 100.0
    t = np.delete(t, 7)  # a lost sample
    np.savetxt(tmp_path / "d.csv", np.column_stack([t, t]), delimiter=",")
    with pytest.raises(SpecbasisError, match="not uniformly sampled.*pass fs="):
        read_time(tmp_path / "d.csv")


def test_csv_header_must_match_the_columns(tmp_path):
    (tmp_path / "e.csv").write_text("time,a\n0,1,2\n1,2,3\n")
    with pytest.raises(SpecbasisError, match="2 header fields over 3 columns"):
        read_time(tmp_path / "e.csv")


def test_csv_with_text_in_the_data_is_refused_naming_the_path(tmp_path):
    (tmp_path / "f.csv").write_text("time,a\n0,1\n1,oops\n")
    with pytest.raises(SpecbasisError, match=r"f\.csv' is not a table of numbers"):
        read_time(tmp_path / "f.csv")


# --- a time channel among the arrays' channels ---------------------------------------------


def hammer_rows():
    """Rows time, force, acceleration of a triggered hammer record (25.6 kHz, 1 s)."""
    from specbasis.examples import hammer_records

    return hammer_records(1, noise=0.01, seed=3)[0]


@pytest.mark.parametrize("columns", [False, True])
def test_npy_time_row_gives_fs_and_is_no_channel(tmp_path, columns):
    rows = hammer_rows()
    np.save(tmp_path / "m.npy", rows.T if columns else rows)
    td = read_time(tmp_path / "m.npy")
    # The rate is the whole number the row was written from (k / 25600), exactly.
    assert td.fs == 25600.0 and td.t0 == 0.0 and td.n_channels == 2
    np.testing.assert_array_equal(td.data, rows[1:])
    # Unlabelled channels are named by their position in the file, the time counted.
    assert td.labels == ("2:+X", "3:+X")
    # Given, fs is checked against the time row (to 0.1 %, as against any stored rate).
    assert read_time(tmp_path / "m.npy", fs=25610.0).fs == 25610.0
    with pytest.raises(SpecbasisError, match=r"fs: 12800 Hz differs from the 25600 Hz"):
        read_time(tmp_path / "m.npy", fs=12800.0)


def test_excitation_indices_count_the_files_channels_time_included(tmp_path):
    np.save(tmp_path / "m.npy", hammer_rows())
    td = read_time(tmp_path / "m.npy", excitation=["1"])
    assert td.excitation == (True, False) and td.labels[td.forces[0]] == "2:+X"
    assert read_time(tmp_path / "m.npy", excitation="2").forces.tolist() == [1]
    assert read_time(tmp_path / "m.npy", excitation=["2:+X"]).forces.tolist() == [0]
    with pytest.raises(SpecbasisError, match=r"excitation: index 0 is the file's time channel"):
        read_time(tmp_path / "m.npy", excitation=[0])
    with pytest.raises(SpecbasisError, match=r"index 3 is out of range; the file has 3"):
        read_time(tmp_path / "m.npy", excitation="3")


def test_labels_name_the_channels_beside_the_time(tmp_path):
    np.save(tmp_path / "m.npy", hammer_rows())
    td = read_time(tmp_path / "m.npy", labels=["1:+Z", "2:+Z"], excitation=["1:+Z"])
    assert td.labels == ("1:+Z", "2:+Z") and td.forces.tolist() == [0]


def test_time_channel_named_by_index_label_or_none(tmp_path):
    rows = hammer_rows()
    moved = rows[[1, 0, 2]]                                  # force, time, acceleration
    np.save(tmp_path / "m.npy", moved)
    td = read_time(tmp_path / "m.npy", time_channel=1)
    np.testing.assert_array_equal(td.data, rows[1:])
    assert td.labels == ("1:+X", "3:+X")
    assert read_time(tmp_path / "m.npy").fs == 25600.0       # found wherever it is
    every = read_time(tmp_path / "m.npy", time_channel="none", fs=25600.0)
    assert every.n_channels == 3
    np.savez(tmp_path / "m.npz", data=moved, labels=np.array(["F", "t", "a"]))
    assert read_time(tmp_path / "m.npz", time_channel="t").labels == ("F", "a")
    with pytest.raises(SpecbasisError, match=r"time_channel: channel 0 \('F'\) .* is no time "
                       r"axis: it does not increase"):
        read_time(tmp_path / "m.npz", time_channel=0)
    with pytest.raises(SpecbasisError, match=r"time_channel: 'x' is no channel .*F, t, a"):
        read_time(tmp_path / "m.npz", time_channel="x")
    with pytest.raises(SpecbasisError, match=r"time_channel: applies to \.npy, \.npz and \.csv"):
        read_time(tmp_path / "m.uff", time_channel=0)


def test_npz_time_channel_must_agree_with_its_stored_rate(tmp_path):
    np.savez(tmp_path / "m.npz", data=hammer_rows(), fs=np.float64(25600.0))
    assert read_time(tmp_path / "m.npz").n_channels == 2
    np.savez(tmp_path / "bad.npz", data=hammer_rows(), fs=np.float64(2560.0))
    with pytest.raises(SpecbasisError, match=r"stores fs 2560 Hz, but its time channel 0 is "
                       r"sampled at 25600 Hz"):
        read_time(tmp_path / "bad.npz")


def test_two_time_like_channels_are_refused_asking_which(tmp_path):
    rows = hammer_rows()
    np.save(tmp_path / "m.npy", np.vstack([rows, np.arange(rows.shape[1], dtype=float)]))
    with pytest.raises(SpecbasisError, match=r"2 channels that each look like a time axis.*"
                       r": 0, 3; name the time with --time-channel"):
        read_time(tmp_path / "m.npy")
    assert read_time(tmp_path / "m.npy", time_channel=0).n_channels == 3


def test_csv_time_column_named_anywhere_or_by_option(tmp_path):
    rows = hammer_rows()[:, :400]
    (tmp_path / "h.csv").write_text("force,Time (s),acc\n" + "\n".join(
        f"{f:.17g},{t:.17g},{a:.17g}" for t, f, a in rows.T) + "\n")
    td = read_time(tmp_path / "h.csv")
    assert td.labels == ("force", "acc") and td.fs == 25600.0
    np.testing.assert_array_equal(td.data, rows[1:])
    assert read_time(tmp_path / "h.csv", time_channel="none", fs=1.0).n_channels == 3


# --- the dispatcher --------------------------------------------------------------------------


def test_missing_file_is_a_time_file_not_found_error(tmp_path):
    with pytest.raises(TimeFileNotFoundError, match="no time-data file there") as info:
        read_time(tmp_path / "gone.uff")
    assert isinstance(info.value, FileNotFoundError)


def test_unknown_suffix_lists_the_formats(tmp_path):
    with pytest.raises(SpecbasisError, match=r"suffix '\.wav'.*\.csv, \.npy, \.npz, \.tdms"):
        read_time(tmp_path / "x.wav")
    assert set(TIME_FORMATS) == {".csv", ".npy", ".npz", ".tdms", ".uff", ".unv"}


@pytest.mark.parametrize("name", ["x.uff", "x.npz", "x.npy", "x.tdms"])
def test_damaged_file_is_a_specbasis_error_naming_the_path(tmp_path, name):
    path = tmp_path / name
    path.write_bytes(b"\x00\x01 this is no such file \xff" * 20)
    if name == "x.tdms":
        pytest.importorskip("nptdms")
    with pytest.raises(SpecbasisError, match=re.escape(str(path))):
        read_time(path, fs=10.0)


def test_fs_given_must_agree_with_the_file(tmp_path, rig):
    path = write_time(tmp_path / "rig.npz", rig)
    with pytest.raises(SpecbasisError, match="fs: 48000 Hz differs from the 51200 Hz"):
        read_time(path, fs=48000.0)
    assert read_time(path, fs=51200.02).fs == 51200.02


def test_labels_given_replace_the_files_and_are_checked(tmp_path, rig):
    path = write_time(tmp_path / "rig.npz", rig)
    assert read_time(path, labels=["a", "b", "c", "d"]).labels == ("a", "b", "c", "d")
    with pytest.raises(SpecbasisError, match=r"rig\.npz'.*labels: got 2 labels for 4 channels"):
        read_time(path, labels=["a", "b"])


def test_nan_in_a_file_is_refused_naming_path_and_channel(tmp_path):
    data = np.ones((2, 6))
    data[1, 4] = np.nan
    np.savez(tmp_path / "nan.npz", data=data, fs=np.float64(10.0),
             labels=np.array(["f", "a"]))
    with pytest.raises(SpecbasisError, match=r"nan\.npz'.*channel 'a' at index \(1, 4\)"):
        read_time(tmp_path / "nan.npz")


def test_write_refuses_tdms_binary_npz_and_non_timedata(tmp_path, rig):
    with pytest.raises(SpecbasisError, match="TDMS files are read, not written"):
        write_time(tmp_path / "x.tdms", rig)
    with pytest.raises(SpecbasisError, match="binary: only UFF"):
        write_time(tmp_path / "x.npz", rig, binary=True)
    with pytest.raises(SpecbasisError, match="expected a TimeData, got ndarray"):
        write_time(tmp_path / "x.npz", rig.data)


# --- TDMS (optional npTDMS) ------------------------------------------------------------------


def write_tdms(path, channels):
    nptdms = pytest.importorskip("nptdms")
    with nptdms.TdmsWriter(str(path)) as writer:
        writer.write_segment([nptdms.ChannelObject(g, c, d, properties=p)
                              for g, c, d, p in channels])
    return path


def wave(step=1 / 2048, offset=0.1, unit=None):
    props = {"wf_increment": step, "wf_start_offset": offset}
    return props | ({"unit_string": unit} if unit else {})


def test_tdms_channels_units_and_waveform(tmp_path):
    rng = np.random.default_rng(1)
    force, acc = rng.normal(size=(2, 64))
    path = write_tdms(tmp_path / "rig.tdms", [
        ("rig", "hammer", force, wave(unit="N")),
        ("rig", "acc 1", acc, wave(unit="m/s^2")),
        ("rig", "note", np.array(["a", "b"]), {}),
    ])
    with pytest.warns(TimeReadWarning, match=r"skipped 1 channel\(s\).*rig/note"):
        td = read_time(path)
    assert td.labels == ("hammer", "acc 1")
    assert td.quantities == ("force", "acceleration") and td.excitation == (True, False)
    assert td.fs == 2048.0 and td.t0 == 0.1
    np.testing.assert_array_equal(td.data, [force, acc])


def test_tdms_repeated_names_across_groups_get_the_group(tmp_path):
    path = write_tdms(tmp_path / "g.tdms", [
        ("run1", "a", np.ones(4), wave()), ("run2", "a", np.zeros(4), wave()),
    ])
    assert read_time(path).labels == ("run1/a", "run2/a")


def test_tdms_different_sampling_is_refused(tmp_path):
    path = write_tdms(tmp_path / "d.tdms", [
        ("g", "a", np.ones(4), wave(step=1e-3)), ("g", "b", np.ones(4), wave(step=2e-3)),
    ])
    with pytest.raises(SpecbasisError, match="channel 'b' has 4 samples at 500 Hz, but 'a'"):
        read_time(path)


def test_tdms_without_wf_increment_needs_fs(tmp_path):
    path = write_tdms(tmp_path / "raw.tdms", [("g", "a", np.ones(4), {})])
    with pytest.raises(SpecbasisError, match="stores no sampling rate; pass fs="):
        read_time(path)
    assert read_time(path, fs=100.0).fs == 100.0


def test_tdms_without_nptdms_says_how_to_install(tmp_path, monkeypatch):
    path = tmp_path / "x.tdms"
    path.write_bytes(b"TDSm")
    monkeypatch.setitem(sys.modules, "nptdms", None)  # import nptdms now fails
    with pytest.raises(SpecbasisError, match=re.escape("pip install specbasis[tdms]")):
        read_time(path)


def test_reading_stays_quiet_on_clean_files(tmp_path, rig):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for name, binary in (("a.uff", True), ("b.npz", False), ("c.csv", False)):
            read_time(write_time(tmp_path / name, rig, binary=binary))


@pytest.mark.parametrize("binary", [False, True])
def test_a_driving_point_force_and_response_share_a_node_and_direction(tmp_path, binary):
    rng = np.random.default_rng(3)
    td = TimeData(rng.standard_normal((3, 128)), 256.0, ["1:+Z", "1:+Z", "2:+Z"],
                  quantities=["force", "acceleration", "acceleration"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # ASCII precision
        back = read_time(write_time(tmp_path / "dp.uff", td, binary=binary))
    assert back.labels == ("1:+Z", "1:+Z", "2:+Z")
    assert back.excitation == (True, False, False)
    np.testing.assert_allclose(back.data, td.data, rtol=1e-6 if not binary else 0)


def test_an_evenly_rising_signal_in_a_labelled_archive_is_not_taken_for_the_time(tmp_path):
    # write_time's archives label every channel and store fs: a ramp among them (an
    # encoder's angle, at any slope, even that of the time itself) is a signal, read back
    # whole; an archive whose labels name a time channel still gives it up as the time,
    # and one without fs is still searched for its time.
    rng = np.random.default_rng(0)
    n = 4096
    for ramp in (np.arange(n) * 0.5, np.arange(n) / 1000.0):
        td = TimeData(np.vstack([rng.standard_normal(n), ramp]), 1000.0)
        back = read_time(write_time(tmp_path / "x.npz", td))
        assert back.labels == td.labels and back.fs == 1000.0
        np.testing.assert_array_equal(back.data, td.data)
    signal = rng.standard_normal(n)
    np.savez(tmp_path / "t.npz", data=np.vstack([np.arange(n) / 1000.0, signal]),
             labels=np.array(["time", "1:+Z"]))
    timed = read_time(tmp_path / "t.npz")
    assert timed.labels == ("1:+Z",) and timed.fs == pytest.approx(1000.0, rel=1e-12)
    np.testing.assert_array_equal(timed.data[0], signal)
    np.savez(tmp_path / "z.npz", data=np.vstack([np.arange(n) / 1000.0, signal]),
             labels=np.array(["Zeit", "1:+Z"]))
    found = read_time(tmp_path / "z.npz")
    assert found.labels == ("1:+Z",) and found.fs == pytest.approx(1000.0, rel=1e-12)
