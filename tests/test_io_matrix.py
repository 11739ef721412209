"""Tests of specbasis.io: model matrices (M, K, C) read from and written to files.

Each format gets a write -> read round trip that must give back the same numbers
bit for bit (pyuff's habit), sparse matrices must come back sparse where the
format stores them so, and every way a file can be wrong must end in a
SpecbasisError that names the file or the argument.
"""

from __future__ import annotations

import os
import pickle

import numpy as np
import pytest
import scipy.io as sio
import scipy.sparse as sp

from specbasis.errors import EmptyDataError, NonFiniteError, ShapeError, SpecbasisError
from specbasis.io import MATRIX_FORMATS, read_matrix, read_matrix_labels, write_matrix
from specbasis.io import matrix as io_matrix

ALL = sorted(MATRIX_FORMATS)
SPARSE = [".mat", ".mtx", ".npz"]
LABELLED = [".csv", ".mat", ".npz", ".txt"]
UNLABELLED = [".mtx", ".npy"]


def bits(A):
    """The bytes of a dense array, so -0.0 and 0.0 differ and last-bit errors show."""
    return np.ascontiguousarray(A).view(np.uint8)


def hard_values(rng, shape=(4, 5), complex_=False):
    """Values whose decimal forms need all 17 digits, plus extremes and a negative zero."""
    A = rng.standard_normal(shape) * 10.0 ** rng.integers(-30, 30, shape)
    A.flat[:4] = [1e-300, -1e300, 5e-324, -0.0]  # tiny, huge, subnormal, signed zero
    if complex_:
        A = A + 1j * rng.permutation(A.ravel()).reshape(shape)
    return A


def sparse_stiffness(n=6, complex_=False):
    """A tridiagonal chain stiffness, (n, n), sparse, non-symmetric by one entry."""
    # Entries like 7/3 need all 17 digits in decimal.
    K = 7 / 3 * np.eye(n) - 5 / 3 * (np.eye(n, k=1) + np.eye(n, k=-1))
    K[0, n - 1] = np.pi
    return sp.csr_array(K * (1 + 0.05j) if complex_ else K)


@pytest.fixture
def rng():
    return np.random.default_rng(19880101)


# ---------------------------------------------------------------- round trips


@pytest.mark.parametrize("suffix", ALL)
@pytest.mark.parametrize("complex_", [False, True], ids=["real", "complex"])
def test_dense_round_trip_is_exact(tmp_path, rng, suffix, complex_):
    A = hard_values(rng, complex_=complex_)
    path = write_matrix(tmp_path / f"K{suffix}", A)
    B = read_matrix(path)
    assert type(B) is np.ndarray
    assert B.dtype == A.dtype and B.shape == A.shape
    assert np.array_equal(bits(B), bits(A))  # -0 included (Matrix Market: written "-0")


@pytest.mark.parametrize("suffix", SPARSE)
@pytest.mark.parametrize("complex_", [False, True], ids=["real", "complex"])
def test_sparse_stays_sparse_and_round_trips_exactly(tmp_path, suffix, complex_):
    K = sparse_stiffness(complex_=complex_)
    B = read_matrix(write_matrix(tmp_path / f"K{suffix}", K))
    assert isinstance(B, sp.csr_array)
    assert B.shape == K.shape and B.dtype == K.dtype
    assert (B != K).nnz == 0
    assert B.has_canonical_format


@pytest.mark.parametrize("suffix", SPARSE)
def test_sparse_symmetric_matrix_round_trips(tmp_path, suffix):
    """Matrix Market stores this one as 'symmetric' (one triangle); it reads back whole."""
    K = sparse_stiffness().toarray()
    K[0, 5] = 0.0
    K = sp.csr_array(K)
    path = write_matrix(tmp_path / f"K{suffix}", K)
    if suffix == ".mtx":
        assert "symmetric" in path.read_text().splitlines()[0]
    assert (read_matrix(path) != K).nnz == 0


@pytest.mark.parametrize("suffix", [".mat", ".mtx", ".npy", ".npz"])
def test_integer_matrix_reads_as_float64_with_its_values(tmp_path, suffix):
    A = np.arange(12, dtype=np.int64).reshape(3, 4) - 5
    B = read_matrix(write_matrix(tmp_path / f"A{suffix}", A))
    assert B.dtype == np.float64
    np.testing.assert_array_equal(B, A)


@pytest.mark.parametrize("dtype", ["int8", "uint64", "float16", "float32", "complex64"])
def test_narrow_dtypes_are_cast_at_the_door_so_symmetrising_does_not_overflow(tmp_path, dtype):
    # int8 100 + 100 wraps to -56 and uint64 0 - 1 to 2**64 - 1 in (A + A.T) / 2; float16 is
    # refused by LAPACK. Read as float64 (complex128), the symmetric part is the exact one.
    A = np.array([[100, 100], [100, 120]], dtype=dtype)
    np.save(tmp_path / "A.npy", A)
    B = read_matrix(tmp_path / "A.npy")
    assert B.dtype == (np.complex128 if dtype == "complex64" else np.float64)
    np.testing.assert_array_equal((B + B.T) / 2, [[100, 100], [100, 120]])
    assert np.linalg.eigvalsh(B.real).min() > 0  # positive definite, as the values say


def test_suffix_is_case_insensitive(tmp_path):
    A = np.eye(2)
    np.testing.assert_array_equal(read_matrix(write_matrix(tmp_path / "M.NPY", A)), A)


def test_npz_from_scipy_save_npz_is_read_and_ours_is_read_by_load_npz(tmp_path):
    K = sparse_stiffness(complex_=True)
    sp.save_npz(tmp_path / "theirs.npz", sp.coo_matrix(K))
    assert (read_matrix(tmp_path / "theirs.npz") != K).nnz == 0
    ours = write_matrix(tmp_path / "ours.npz", K, labels=list("abcdef"))
    assert (sp.load_npz(ours) != K).nnz == 0


@pytest.mark.parametrize("layout", ["csr", "csc", "bsr", "coo", "dia"])
@pytest.mark.parametrize("kind", ["array", "matrix"])
def test_every_save_npz_layout_reads_back_the_same_matrix(tmp_path, layout, kind):
    K = sparse_stiffness(complex_=True)
    sp.save_npz(tmp_path / "K.npz", getattr(sp, f"{layout}_{kind}")(K))
    B = read_matrix(tmp_path / "K.npz")
    assert isinstance(B, sp.csr_array) and (B != K).nnz == 0


@pytest.mark.parametrize("layout", ["csr", "csc"])
def test_sparse_npz_whose_indptr_ends_short_of_its_entries_is_refused(tmp_path, layout):
    # scipy keeps the entries up to indptr[-1] and drops the rest without a word.
    K = getattr(sp, f"{layout}_array")(sparse_stiffness())
    np.savez(tmp_path / "K.npz", format=np.array(layout.encode()), shape=np.array(K.shape),
             data=K.data, indices=K.indices, indptr=np.r_[K.indptr[:-1], K.indptr[-1] - 1])
    with pytest.raises(ShapeError, match=rf"K\.npz': the sparse {layout.upper()} matrix "
                       rf"stores {K.nnz} indices and {K.nnz} values but its indptr ends at "
                       rf"{K.nnz - 1}"):
        read_matrix(tmp_path / "K.npz")


@pytest.mark.parametrize("key", ["row", "col"])
def test_sparse_npz_with_fractional_indices_is_refused(tmp_path, key):
    coords = {"row": np.array([0, 1, 2]), "col": np.array([0, 1, 2])}
    coords[key] = coords[key] + np.array([0.5, 0.0, 0.0])  # 0.5 would be truncated to 0
    np.savez(tmp_path / "K.npz", format=np.array(b"coo"), shape=np.array([3, 3]),
             data=np.ones(3), **coords)
    with pytest.raises(ShapeError, match=rf"'{key}' of dtype float64; expected integers"):
        read_matrix(tmp_path / "K.npz")


def test_sparse_npz_of_an_unknown_layout_is_named(tmp_path):
    np.savez(tmp_path / "K.npz", format=np.array(b"lil"), shape=np.array([3, 3]),
             data=np.ones(3))
    with pytest.raises(SpecbasisError, match=r"K\.npz' holds a sparse matrix of format 'lil'"):
        read_matrix(tmp_path / "K.npz")


def test_sparse_matrix_is_densified_for_csv_when_small(tmp_path):
    K = sparse_stiffness()
    B = read_matrix(write_matrix(tmp_path / "K.csv", K))
    assert type(B) is np.ndarray
    assert np.array_equal(bits(B), bits(K.toarray()))


def test_large_sparse_matrix_is_refused_by_dense_formats(tmp_path):
    big = sp.csr_array(([1.0], ([0], [0])), shape=(2000, 1000))
    with pytest.raises(SpecbasisError, match=r"A: is sparse .*\.mtx"):
        write_matrix(tmp_path / "big.csv", big)
    assert not any(tmp_path.iterdir())


# ---------------------------------------------------------------- labels


@pytest.mark.parametrize("suffix", LABELLED)
@pytest.mark.parametrize("sparse", [False, True], ids=["dense", "sparse"])
def test_labels_round_trip(tmp_path, suffix, sparse):
    labels = ["101:+X", "101:+Y", "7", "Knoten 12 Ωz", "", "a,b;c"]
    if suffix == ".txt":
        labels[3] = "Knoten 12\tΩz"
    K = sparse_stiffness()
    A = K if sparse else K.toarray()
    path = write_matrix(tmp_path / f"K{suffix}", A, labels=labels)
    B, got = read_matrix(path, with_labels=True)
    assert got == labels
    assert read_matrix_labels(path) == labels
    assert np.array_equal(bits(sp.csr_array(B).toarray()), bits(K.toarray()))


@pytest.mark.parametrize("suffix", ALL)
def test_file_without_labels_gives_none(tmp_path, suffix):
    path = write_matrix(tmp_path / f"K{suffix}", np.eye(3))
    assert read_matrix(path, with_labels=True)[1] is None
    assert read_matrix_labels(path) is None


@pytest.mark.parametrize("suffix", UNLABELLED)
def test_labels_refused_by_formats_without_labels(tmp_path, suffix):
    with pytest.raises(SpecbasisError, match=rf"labels: a \{suffix} file cannot carry labels"):
        write_matrix(tmp_path / f"K{suffix}", np.eye(2), labels=["a", "b"])
    assert not any(tmp_path.iterdir())


def test_labels_must_be_one_str_per_column(tmp_path):
    with pytest.raises(ShapeError, match="labels: got 1 labels .* 2 columns"):
        write_matrix(tmp_path / "K.npz", np.eye(2), labels=["a"])
    with pytest.raises(SpecbasisError, match="labels: expected a sequence of str"):
        write_matrix(tmp_path / "K.npz", np.eye(2), labels="ab")
    with pytest.raises(SpecbasisError, match="labels: expected str entries"):
        write_matrix(tmp_path / "K.npz", np.eye(2), labels=[1, 2])


def test_matlab_char_matrix_labels_are_read_without_padding(tmp_path):
    path = tmp_path / "K.mat"
    sio.savemat(path, {"K": np.eye(2), "labels": np.array(["1X", "12Y"])})
    assert read_matrix(path, with_labels=True)[1] == ["1X", "12Y"]


def test_csv_header_is_read_from_files_of_other_tools(tmp_path):
    path = tmp_path / "K.csv"
    path.write_text("x1;x2\n1.5;2\n3;4\n", encoding="utf-8-sig")  # with a byte-order mark
    A, labels = read_matrix(path, with_labels=True)
    assert labels == ["x1", "x2"]
    np.testing.assert_array_equal(A, [[1.5, 2.0], [3.0, 4.0]])


def test_matlab_v73_file_is_refused_with_the_way_out(tmp_path):
    path = tmp_path / "K.mat"
    header = b"MATLAB 7.3 MAT-file".ljust(116) + bytes(8) + b"\x00\x02IM"  # HDF5 follows
    path.write_bytes(header + bytes(512))
    with pytest.raises(SpecbasisError, match=r"path: .*K\.mat.*'-v7'"):
        read_matrix(path)


def test_labels_in_a_file_not_matching_the_columns_are_refused(tmp_path):
    path = tmp_path / "K.npz"
    np.savez(path, K=np.eye(3), labels=np.array(["a", "b"]))
    with pytest.raises(ShapeError, match=r"K\.npz.*2 labels for a matrix with 3 columns"):
        read_matrix(path)


# ---------------------------------------------------------------- delimited text


@pytest.mark.parametrize(
    "text",
    [
        "1,2.5,-3\n4,5,6\n",
        "1;2.5;-3\n4;5;6\n",
        "1 2.5\t-3\n  4   5 6\n",
        "# exported by a test\n\n1, 2.5, -3\n4, 5, 6\n",
    ],
    ids=["comma", "semicolon", "whitespace", "comments-and-blanks"],
)
def test_csv_delimiter_is_detected(tmp_path, text):
    path = tmp_path / "K.csv"
    path.write_text(text)
    np.testing.assert_array_equal(read_matrix(path), [[1, 2.5, -3], [4, 5, 6]])


def test_comma_separated_entries_are_not_taken_for_decimal_commas(tmp_path):
    # '1,5' is two entries in a comma-separated file; only ';' or blank-separated files
    # can hold a decimal comma, and quoted labels are labels whatever they look like.
    (tmp_path / "a.csv").write_text("1,5\n2,25\n")
    (tmp_path / "b.csv").write_text('"0x1A","1,5"\n1,5\n')
    np.testing.assert_array_equal(read_matrix(tmp_path / "a.csv"), [[1, 5], [2, 25]])
    A, labels = read_matrix(tmp_path / "b.csv", with_labels=True)
    np.testing.assert_array_equal(A, [[1, 5]])
    assert labels == ["0x1A", "1,5"]


def test_csv_inline_comments_are_comments_and_quoted_hashes_are_text(tmp_path):
    # An inline comment on the first row does not make it a header (the row was lost).
    (tmp_path / "a.csv").write_text("1,2 # first row\n3,4\n")
    (tmp_path / "b.csv").write_text('"#1","x#2" # labels\n1,2\n')
    np.testing.assert_array_equal(read_matrix(tmp_path / "a.csv"), [[1, 2], [3, 4]])
    assert read_matrix(tmp_path / "b.csv", with_labels=True)[1] == ["#1", "x#2"]


def test_csv_complex_entries_are_read_as_complex(tmp_path):
    path = tmp_path / "Z.csv"
    path.write_text("1+2j,-3.5e-3-0j\n(4-1j),5\n")
    A = read_matrix(path)
    assert A.dtype == np.complex128
    np.testing.assert_array_equal(A, [[1 + 2j, -3.5e-3], [4 - 1j, 5]])


def test_csv_ragged_rows_are_refused_naming_the_file(tmp_path):
    path = tmp_path / "K.csv"
    path.write_text("1,2\n3\n")
    with pytest.raises(SpecbasisError, match=r"path: .*K\.csv.*number of columns changed"):
        read_matrix(path)


def test_csv_single_row_and_single_column_stay_2d(tmp_path):
    (tmp_path / "r.csv").write_text("1,2,3\n")
    (tmp_path / "c.csv").write_text("1\n2\n3\n")
    assert read_matrix(tmp_path / "r.csv").shape == (1, 3)
    assert read_matrix(tmp_path / "c.csv").shape == (3, 1)


def test_csv_writes_17_significant_digits(tmp_path):
    path = write_matrix(tmp_path / "K.csv", np.array([[0.1, 1 / 3]]))
    assert path.read_text() == "0.10000000000000001,0.33333333333333331\n"


# ---------------------------------------------------------------- names


@pytest.mark.parametrize("suffix", [".npz", ".mat"])
def test_name_picks_the_matrix(tmp_path, suffix):
    path = tmp_path / f"model{suffix}"
    K, M = sparse_stiffness().toarray(), np.diag([1.0, 0.5, 0.5, 1, 1, 1])
    if suffix == ".npz":
        np.savez(path, K=K, M=M)
    else:
        sio.savemat(path, {"K": K, "M": M})
    np.testing.assert_array_equal(read_matrix(path, name="K"), K)
    np.testing.assert_array_equal(read_matrix(path, "M"), M)
    with pytest.raises(SpecbasisError, match=r"name: .*model.* holds 2 .*'K', 'M'.*pass name="):
        read_matrix(path)
    with pytest.raises(SpecbasisError, match=r"name: no \w+ 'C' in .*; it holds 'K', 'M'"):
        read_matrix(path, name="C")


@pytest.mark.parametrize("suffix", [".npz", ".mat"])
@pytest.mark.parametrize("default", ["matrix", "A"])
def test_default_name_is_picked_among_several(tmp_path, suffix, default):
    path = tmp_path / f"model{suffix}"
    arrays = {default: np.eye(2), "other": np.ones((2, 2))}
    np.savez(path, **arrays) if suffix == ".npz" else sio.savemat(path, arrays)
    np.testing.assert_array_equal(read_matrix(path), np.eye(2))


@pytest.mark.parametrize("suffix", [".npz", ".mat"])
def test_written_name_is_read_back(tmp_path, suffix):
    path = write_matrix(tmp_path / f"K{suffix}", np.eye(2), name="K", labels=["a", "b"])
    np.testing.assert_array_equal(read_matrix(path, name="K"), np.eye(2))
    np.testing.assert_array_equal(read_matrix(path), np.eye(2))  # labels are not a candidate


@pytest.mark.parametrize("suffix", [".csv", ".mtx", ".npy", ".txt"])
def test_name_refused_by_formats_holding_one_unnamed_matrix(tmp_path, suffix):
    path = write_matrix(tmp_path / f"K{suffix}", np.eye(2))
    with pytest.raises(SpecbasisError, match=rf"name: a \{suffix} file holds one unnamed"):
        read_matrix(path, name="K")
    with pytest.raises(SpecbasisError, match="name:"):
        write_matrix(path, np.eye(2), name="K")


def test_sparse_npz_refuses_a_name(tmp_path):
    with pytest.raises(SpecbasisError, match="name: .*save_npz"):
        write_matrix(tmp_path / "K.npz", sparse_stiffness(), name="K")
    path = write_matrix(tmp_path / "K.npz", sparse_stiffness())
    with pytest.raises(SpecbasisError, match="name: .*K.npz.* unnamed sparse"):
        read_matrix(path, name="K")


@pytest.mark.parametrize(("suffix", "name"), [(".mat", "2K"), (".mat", "labels"),
                                              (".npz", "labels"), (".mat", "_K")])
def test_names_the_format_cannot_hold_are_refused(tmp_path, suffix, name):
    with pytest.raises(SpecbasisError, match=f"name: '{name}' cannot"):
        write_matrix(tmp_path / f"K{suffix}", np.eye(2), name=name)
    assert not any(tmp_path.iterdir())


# ---------------------------------------------------------------- refused input


_unpickled = []


def _record_unpickling():
    _unpickled.append(True)
    return "unpickled"


class _Tripwire:
    """Unpickling this calls _record_unpickling; the test checks that never happens."""

    def __reduce__(self):
        return (_record_unpickling, ())


@pytest.mark.parametrize(
    ("kind", "message"),
    [
        ("object-npy", "pickled Python objects.*never unpickles"),
        ("object-in-npz", "pickled Python objects.*never unpickles"),
        ("raw-pickle", "neither an .npy array nor an .npz archive.*will not unpickle"),
    ],
)
def test_pickles_are_refused_without_being_unpickled(tmp_path, kind, message):
    payload = np.array([[_Tripwire(), 1.0]], dtype=object)
    if kind == "object-npy":
        path = tmp_path / "K.npy"
        np.save(path, payload, allow_pickle=True)
    elif kind == "object-in-npz":
        path = tmp_path / "K.npz"
        np.savez(path, K=payload)
    else:
        path = tmp_path / "K.npy"
        path.write_bytes(pickle.dumps(payload))
    pickle.loads(pickle.dumps(_Tripwire()))  # the tripwire works ...
    assert _unpickled == [True]
    _unpickled.clear()
    with pytest.raises(SpecbasisError, match=rf"path: .*K\.np.*{message}"):
        read_matrix(path)
    assert _unpickled == []  # ... and was not touched


@pytest.mark.parametrize("name", ["K.xyz", "K", "K.npy.bak"])
def test_unknown_suffix_names_the_path_and_the_supported_ones(tmp_path, name):
    path = tmp_path / name
    with pytest.raises(SpecbasisError, match=rf"path: .*{name}.*\.csv, \.mat, \.mtx, \.npy"):
        read_matrix(path)
    with pytest.raises(SpecbasisError, match=rf"path: .*{name}"):
        write_matrix(path, np.eye(2))


@pytest.mark.parametrize("suffix", ALL)
def test_missing_file_is_a_specbasis_error_and_a_file_not_found_error(tmp_path, suffix):
    path = tmp_path / f"absent{suffix}"
    with pytest.raises(SpecbasisError, match=rf"path: .*No such file.*absent\{suffix}") as info:
        read_matrix(path)
    assert isinstance(info.value, FileNotFoundError)
    with pytest.raises(FileNotFoundError):
        read_matrix_labels(path)


@pytest.mark.parametrize("shape", [(3,), (2, 2, 2), ()])
def test_array_that_is_not_2d_is_refused(tmp_path, shape):
    path = tmp_path / "K.npy"
    np.save(path, np.ones(shape))
    with pytest.raises(ShapeError, match=r"path: .*K\.npy.*expected a 2-D matrix"):
        read_matrix(path)
    with pytest.raises(ShapeError, match="A: expected a 2-D matrix"):
        write_matrix(tmp_path / "out.npy", np.ones(shape))


def test_empty_and_non_numeric_arrays_are_refused(tmp_path):
    np.save(tmp_path / "e.npy", np.ones((0, 3)))
    np.save(tmp_path / "s.npy", np.array([["a", "b"]]))
    with pytest.raises(EmptyDataError, match=r"e\.npy.*empty"):
        read_matrix(tmp_path / "e.npy")
    with pytest.raises(ShapeError, match=r"s\.npy.*expected a numeric"):
        read_matrix(tmp_path / "s.npy")
    with pytest.raises(ShapeError, match="A: expected a numeric"):
        write_matrix(tmp_path / "b.npy", np.eye(2, dtype=bool))


def _write_with_nan(path):
    A = np.eye(3)
    A[1, 2] = np.nan
    if path.suffix == ".npy":
        np.save(path, A)
    elif path.suffix == ".npz":
        sp.save_npz(path, sp.csr_array(A))
    elif path.suffix == ".mat":
        sio.savemat(path, {"K": sp.csc_array(A)})
    elif path.suffix == ".mtx":
        sio.mmwrite(path, A)
    else:
        path.write_text("1,0,0\n0,1,nan\n0,0,1\n")


@pytest.mark.parametrize("suffix", ALL)
def test_nan_content_is_refused_naming_the_file(tmp_path, suffix):
    path = tmp_path / f"K{suffix}"
    _write_with_nan(path)
    with pytest.raises(NonFiniteError, match=rf"path: .*K\{suffix}.*1 NaN .* \(1, 2\)"):
        read_matrix(path)


@pytest.mark.parametrize("sparse", [False, True], ids=["dense", "sparse"])
def test_nan_is_refused_on_write(tmp_path, sparse):
    A = np.eye(2)
    A[0, 0] = np.inf
    with pytest.raises(NonFiniteError, match=r"A: holds 1 NaN or infinite .* \(0, 0\)"):
        write_matrix(tmp_path / "K.npz", sp.csr_array(A) if sparse else A)
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("suffix", [".mat", ".mtx", ".npy", ".npz"])
def test_damaged_file_is_a_specbasis_error_naming_it(tmp_path, suffix):
    path = tmp_path / f"K{suffix}"
    path.write_bytes(b"\x00\x01 not a matrix file \xff" * 8)
    with pytest.raises(SpecbasisError, match=rf"path: .*K\{suffix}"):
        read_matrix(path)


# ---------------------------------------------------------------- atomic writes

# The library call that writes the bytes of each format.
WRITERS = {
    ".csv": (np, "savetxt"),
    ".txt": (np, "savetxt"),
    ".npy": (np, "save"),
    ".npz": (np, "savez_compressed"),
    ".mat": (sio, "savemat"),
    ".mtx": (sio, "mmwrite"),
}


def _interrupt_writer(monkeypatch, suffix):
    """Make the format's writer stop half-way through, as a full disk would."""
    module, attr = WRITERS[suffix]
    real = getattr(module, attr)

    def half_then_fail(target, *args, **kwargs):
        real(target, *args, **kwargs)
        if hasattr(target, "truncate"):
            target.flush()
            target.truncate(target.tell() // 2)
        else:
            os.truncate(target, os.path.getsize(target) // 2)
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(module, attr, half_then_fail)


@pytest.mark.parametrize("suffix", ALL)
def test_interrupted_write_leaves_no_partial_target_nor_temp_file(tmp_path, monkeypatch, suffix):
    _interrupt_writer(monkeypatch, suffix)
    with pytest.raises(OSError, match="No space left"):
        write_matrix(tmp_path / f"K{suffix}", np.eye(3))
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("suffix", ALL)
def test_interrupted_write_leaves_an_existing_target_intact(tmp_path, monkeypatch, suffix):
    path = write_matrix(tmp_path / f"K{suffix}", np.eye(3))
    before = path.read_bytes()
    _interrupt_writer(monkeypatch, suffix)
    with pytest.raises(OSError, match="No space left"):
        write_matrix(path, 2 * np.eye(3))
    assert list(tmp_path.iterdir()) == [path]
    assert path.read_bytes() == before
    np.testing.assert_array_equal(read_matrix(path), np.eye(3))


def test_write_returns_the_path_and_creates_folders(tmp_path):
    path = write_matrix(str(tmp_path / "a" / "b" / "K.npy"), np.eye(2))
    assert path == tmp_path / "a" / "b" / "K.npy" and path.is_file()


def test_matrix_formats_lists_every_suffix():
    assert set(MATRIX_FORMATS) == {".csv", ".mat", ".mtx", ".npy", ".npz", ".txt"}
    assert io_matrix.DENSIFY_LIMIT >= 10_000


# ---------------------------------------------------------------- Matrix Market, line by line

MM = "%%MatrixMarket matrix "


@pytest.mark.parametrize(("text", "message"), [
    # Both triangles of a symmetric matrix were added: K[0, 1] = 2 + 5 = 7.
    (MM + "coordinate real symmetric\n3 3 4\n1 1 1.0\n2 1 2.0\n1 2 5.0\n3 3 3.0\n",
     r"line 5: the entry \(row 1, column 2\) lies above the diagonal, but a symmetric file "
     r"stores the lower triangle only"),
    (MM + "coordinate complex hermitian\n2 2 2\n1 1 1 0\n1 2 2 1\n",
     r"line 4: the entry \(row 1, column 2\) lies above the diagonal, but a hermitian"),
    (MM + "coordinate real skew-symmetric\n3 3 2\n2 1 2.0\n3 3 1.0\n",
     r"line 4: the entry \(row 3, column 3\) lies on the diagonal, but a skew-symmetric"),
    (MM + "coordinate complex hermitian\n2 2 2\n1 1 1.0 5.0\n2 1 2.0 1.0\n",
     r"line 3: the entry \(row 1, column 1\) = \(1\+5j\) is complex, on the diagonal of a "
     r"hermitian"),
    (MM + "array complex hermitian\n2 2\n1 0\n2 1\n3 4\n",
     r"line 5: the entry \(row 2, column 2\) = \(3\+4j\) is complex, on the diagonal"),
    # The imaginary part missing on one line, or on every line.
    (MM + "coordinate complex general\n2 2 2\n1 1 1.0 0.5\n2 2 2.0\n",
     r"line 4: holds 3 field\(s\) \(the imaginary part is missing\); a complex coordinate "
     r"file gives 4 on each line: a row, a column and a real and an imaginary part"),
    (MM + "coordinate complex general\n% note\n2 2 2\n1 1 1.0\n2 2 2.0\n",
     r"line 4: holds 3 field\(s\) \(the imaginary part is missing\)"),
    (MM + "array complex general\n1 2\n1 0\n2\n", r"line 4: holds 1 field\(s\) \(the "
     r"imaginary part is missing\); a complex array file gives 2 on each line"),
    # Extra fields (a value on a line of its own was dropped).
    (MM + "coordinate real general\n2 2 2\n1 1 1.0 7.0\n2 2 2.0\n",
     r"line 3: holds 4 field\(s\) \(extra fields are not part of the format\)"),
    (MM + "coordinate real general\n2 2 2\n1 1 1.0\n2 2 2.0 7.0\n", r"line 4: holds 4 field"),
    (MM + "array real general\n2 1\n1 2\n3 4\n", r"line 3: holds 2 field\(s\) \(extra"),
    (MM + "coordinate pattern general\n2 2 1\n1 1 1.0\n", r"line 3: holds 3 field"),
    # The banner's words.
    (MM + "coordinate real symmetrical\n2 2 1\n1 1 1.0\n",
     r"line 1: the banner's symmetry is 'symmetrical'; expected one of general, symmetric, "
     r"skew-symmetric, hermitian"),
    (MM + "coordinate reel general\n2 2 1\n1 1 1.0\n", r"line 1: the banner's field is 'reel'"),
    ("%%MatrixMarket vector coordinate real general\n2 2 1\n1 1 1.0\n",
     r"line 1: the banner's object is 'vector'"),
    (MM + "coordinate real general extra\n2 2 1\n1 1 1.0\n", r"line 1: the banner has 6 words"),
    (MM + "array pattern general\n1 1\n1\n", r"line 1: an array file cannot be 'pattern'"),
    (MM + "coordinate real symmetric\n2 3 1\n1 1 1.0\n",
     r"line 2: a symmetric matrix is square, but the size line gives 2 x 3"),
    # Indices, values and counts.
    (MM + "coordinate real general\n3 3 2\n1 1 1.0\n1.5 2 2.0\n",
     r"line 4: the row index 1.5 is not a whole number within 1..3"),
    (MM + "coordinate real general\n3 3 2\n1 1 1.0\n%\n2 4 2.0\n",
     r"line 5: the column index 4 is not a whole number within 1..3"),
    (MM + "coordinate integer general\n2 2 1\n1 1 1.5\n",
     r"line 3: the value 1.5 is not a whole number, in an integer file"),
    (MM + "coordinate real general\n2 2 1\n1 1 1.0\n2 2 2.0\n",
     r"line 4: a data line beyond the 1 the size line \(line 2\) announces"),
    (MM + "array real general\n2 2\n1\n2\n3\n",
     r"holds 3 data line\(s\) but the size line \(line 2\) says 4"),
    (MM + "array real general\n2 1\n1\n1_000\n", r"line 4: '1_000' is not a number"),
])
def test_matrix_market_file_breaking_the_format_is_refused_naming_the_line(tmp_path, text,
                                                                           message):
    (tmp_path / "K.mtx").write_text(text)
    with pytest.raises(SpecbasisError, match=r"K\.mtx': " + message):
        read_matrix(tmp_path / "K.mtx")


@pytest.mark.parametrize(("text", "expected"), [
    (MM + "coordinate real symmetric\n% a comment\n\n3 3 3\n1 1 1.0\n\n3 1 2.0\n3 3 3\n",
     [[1, 0, 2], [0, 0, 0], [2, 0, 3]]),
    (MM + "coordinate real skew-symmetric\n2 2 1\n2 1 2.0\n", [[0, -2], [2, 0]]),
    (MM + "coordinate complex hermitian\n2 2 2\n1 1 1 0\n2 1 2 1\n",
     [[1, 2 - 1j], [2 + 1j, 0]]),
    (MM + "coordinate pattern symmetric\n2 2 2\n1 1\n2 1\n", [[1, 1], [1, 0]]),
    ("%%MATRIXMARKET MATRIX COORDINATE DOUBLE GENERAL\r\n1 2 1\r\n1 2 -4\r\n", [[0, -4]]),
    (MM + "coordinate integer general\n1 1 1\n1\t1\t+7", [[7]]),  # no last line end
    (MM + "array real skew-symmetric\n3 3\n1\n2\n3\n", [[0, -1, -2], [1, 0, -3], [2, 3, 0]]),
    (MM + "array complex hermitian\n2 2\n1 0\n2 1\n3 0\n", [[1, 2 - 1j], [2 + 1j, 3]]),
    (MM + "array real general\n2 3\n1\n2\n3\n4\n5\n6\n", [[1, 3, 5], [2, 4, 6]]),
])
def test_matrix_market_layouts_read_as_the_format_defines(tmp_path, text, expected):
    (tmp_path / "K.mtx").write_text(text)
    A = read_matrix(tmp_path / "K.mtx")
    assert sp.issparse(A) == ("coordinate" in text.lower())
    B = A.toarray() if sp.issparse(A) else A
    np.testing.assert_array_equal(B, np.array(expected))


@pytest.mark.parametrize("A", [np.eye(80), np.diag(np.arange(80.0)), np.zeros((80, 80))])
def test_symmetric_matrix_market_array_of_short_values_reads_back(tmp_path, A):
    # One triangle of 80 x 80 with values "0": 3,240 values in ~6.5 kB, which a size check
    # counting all 6,400 values took for a damaged file.
    back = read_matrix(write_matrix(tmp_path / "s.mtx", A))
    np.testing.assert_array_equal(back.toarray() if sp.issparse(back) else back, A)
