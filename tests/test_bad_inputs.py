"""Bad inputs across the public API and the command line: one table.

Each row is a call that must fail at the door with a :class:`specbasis.SpecbasisError`
subclass whose message names the argument and what was wrong (DESIGN.md, "Errors"). The
rows are checked for the error class and a fragment of the message (a regex for
``pytest.raises(match=...)``). Command-line rows run ``specbasis.cli.main(argv)``, which must
return exit code 2 and print a one-line message; they are checked through :class:`CliFailed`,
raised by the test with the captured stderr (stdout for the help printed without a command).
"""

from __future__ import annotations

import numpy as np
import pytest

import specbasis
from specbasis import (
    ResponseData,
    condense,
    identify_complex_stiffness,
    identify_damping,
    identify_mass,
    modified,
    spectral_basis,
)
from specbasis.cli import main
from specbasis.errors import (
    EmptyDataError,
    MatrixPropertyError,
    NonFiniteError,
    RedundantCoordinateError,
    ShapeError,
    SingularPartitionError,
    SpecbasisError,
    ZeroFrequencyError,
)
from specbasis.examples import random_system
from specbasis.io import read_matrix, write_matrix
from specbasis.io.model import write_model

# --------------------------------------------------------------------------- fixtures
# A small well-conditioned model and its noise-free receptances (module level, built once).

SYS = random_system(3, rng=0, damping="viscous")
M, K, C = SYS.M, SYS.K, SYS.C
W = np.linspace(0.3, 6.0, 40)
H = SYS.frf(W)
DATA = ResponseData.from_frf(H, W)
X, F = DATA.X, DATA.forces
W0 = np.concatenate([[0.0], W[1:]])  # a 0 rad/s line first
DATA_W0 = ResponseData.from_frf(SYS.frf(W0), W0)


def _with(a, index, value):
    out = np.array(a, dtype=np.result_type(a, type(value)))
    out[index] = value
    return out


def _nonsymmetric(a):
    return _with(a, (0, 1), a[0, 1] + 1.0)


def _redundant_data():
    """Sensor 2 reads x0 + 2 x1 exactly: a linear combination of sensors 0 and 1."""
    X3 = X[:2].copy()
    X3 = np.vstack([X3, X3[0] + 2.0 * X3[1]])
    return ResponseData(X3, F, DATA.omega)


# Free two-mass chain plus a third coordinate with no stiffness at all: retaining 0 and 1
# leaves K_SS = [[0]], singular (nothing holds coordinate 2).
K_FREE = np.array([[1.0, -1.0, 0.0], [-1.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
# Mass-coupled to the retained coordinate, so the free motion cannot be constrained away.
M_FREE = np.array([[1.0, 0.0, 0.1], [0.0, 1.0, 0.0], [0.1, 0.0, 1.0]])


class Cli:
    """A command-line row: ``main(argv)`` must return 2 with ``fragment`` in its message."""

    def __init__(self, *argv):
        self.argv = list(argv)

    def __repr__(self) -> str:
        return f"Cli({' '.join(self.argv)})"


class CliFailed(Exception):
    """Raised by the test with the message a failing command printed."""


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """Matrix files for the io and CLI rows."""
    d = tmp_path_factory.mktemp("bad_inputs")
    _hostile_files(d)
    _held_out_files(d)
    write_matrix(d / "M.npy", M)
    write_matrix(d / "K.npy", K)
    np.save(d / "pickled.npy", np.array([{"a": 1}, None], dtype=object), allow_pickle=True)
    np.save(d / "cube.npy", np.ones((2, 2, 2)))
    (d / "M.xyz").write_text("1 0\n0 1\n")
    write_model(d / "model.npz", SYS)
    for name in ("empty.uff", "empty.npz", "empty.mtx", "empty.csv"):
        (d / name).write_bytes(b"")
    # Numbers np.loadtxt does not read, in the first line: not a header of labels.
    (d / "hex.csv").write_text("0x1A,2\n3,4\n5,6\n")
    (d / "comma.csv").write_text("1,5;2,25\n3,5;4,0\n")
    (d / "comma.txt").write_text("1,5 2,25\n3,5 4,0\n")
    (d / "comma_data.csv").write_text('"a";"b"\n1,5;2,25\n')
    (d / "typo.csv").write_text("0,0.125,0.0125e,0.5\n1,2,3,4\n")
    (d / "complex_i.csv").write_text("1+2i,2\n2,3\n")
    (d / "thousands.csv").write_text("1,000.5,2,000.25\n3,4,5,6\n")
    (d / "thousands.txt").write_text("1.000,5;2\n3;4\n")
    (d / "nul.csv").write_bytes(b"1,2\x00\n3,4\n")
    # One value of 1e308 among FRFs of order 1: finite, and it would decide everything.
    labels = ["1:+X", "2:+X", "3:+X"]
    specbasis.write_frf(d / "spike.uff", specbasis.FRFData(_with(H, (20, 1, 0), 1e308), W,
                                                           "receptance", labels, labels),
                        binary=True)
    _campaign_files(d)
    _fe_files_issue24(d)
    _modes_files(d)
    _uff_files(d)
    return d


def _campaign_files(d):
    """Inputs of the held-out campaign's command-line rows (issue 15)."""
    labels = ["1:+X", "2:+X", "3:+X"]
    specbasis.write_frf(d / "frf.npz", specbasis.FRFData(H, W, "receptance", labels, labels))
    write_matrix(d / "K_rect.npy", K[:, :2])
    write_matrix(d / "K_order2.npy", K[:2, :2])
    write_matrix(d / "K_unsym.npy", _nonsymmetric(K))
    write_matrix(d / "M_neg.npy", -M)
    # The FRFs at 1e-310 (subnormal): of a model 1e310 times stiffer than K.
    specbasis.write_frf(d / "tiny_H.npz", specbasis.FRFData(H * 1e-310, W, "receptance",
                                                            labels, labels))
    # A hammer test: four hits 1 s apart and a ringing response.
    force = np.zeros(4000)
    force[[500, 1500, 2500, 3500]] = 1.0
    ring = np.convolve(force, np.exp(-np.arange(200) / 20.0) * np.sin(np.arange(200) / 3.0))
    samples = np.vstack([force, ring[:4000]])
    np.savez(d / "hammer.npz", data=samples, fs=np.float64(1000.0),
             labels=np.array(["1:+Z", "2:+Z"]), excitation=np.array([True, False]),
             quantities=np.array(["force", "acceleration"]))
    np.save(d / "samples.npy", samples)
    # Random excitation whose response holds one sample of 1e200.
    rng = np.random.default_rng(0)
    shaker = np.vstack([rng.standard_normal(4096), rng.standard_normal(4096)])
    shaker[1, 2000] = 1e200
    np.savez(d / "spike_time.npz", data=shaker, fs=np.float64(1000.0),
             labels=np.array(["1:+Z", "2:+Z"]), excitation=np.array([True, False]),
             quantities=np.array(["force", "acceleration"]))
    # Two responses under one label, in an archive and in a CSV header.
    np.savez(d / "dup_labels.npz", data=samples[[0, 1, 1]], fs=np.float64(1000.0),
             labels=np.array(["1:+Z", "2:+Z", "2:+Z"]),
             excitation=np.array([True, False, False]),
             quantities=np.array(["force", "acceleration", "acceleration"]))
    rows = np.column_stack([np.arange(4000) / 1000.0, samples[[0, 1, 1]].T])
    (d / "dup_labels.csv").write_text('"time [s]","1:+Z","2:+Z","2:+Z"\n' + "\n".join(
        ",".join(f"{v:.17g}" for v in row) for row in rows) + "\n")
    # The FRFs of frf.npz at 1e300 times their frequencies.
    specbasis.write_frf(d / "huge_w.npz", specbasis.FRFData(H, W * 1e300, "receptance", labels,
                                                            labels))


def _modes_files(d):
    """Measured-mode files for ``validate --modes`` (issue 24): two shapes of the 3 responses."""
    shapes = np.eye(3)[:, :2]
    np.savez(d / "modes_str_hz.npz", shapes=shapes, frequency_hz=np.array(["12.5", "x"]))
    np.savez(d / "modes_neg_omega.npz", shapes=shapes, omega=np.array([2.0, -1.0]))
    np.savez(d / "modes_rep_labels.npz", shapes=shapes, omega=np.array([1.0, 2.0]),
             labels=np.array(["2:+X", "3:+X", "2:+X"]))
    # An FRF archive whose window member is not a record of specbasis.windows.encode.
    labels = np.array(["1:+X", "2:+X", "3:+X"])
    np.savez(d / "frf_bad_window.npz", H=H, omega=W, kind=np.array("receptance"),
             responses=labels, references=labels,
             window=np.array("specbasis window: exponential decay -4.6 1/s"))


def _csr_npz(path, indices, indptr, shape=(3, 3)):
    np.savez(path, format=np.array(b"csr"), shape=np.array(shape), data=np.ones(len(indices)),
             indices=np.array(indices, dtype=np.int32), indptr=np.array(indptr, dtype=np.int32))


def _hostile_files(d):
    """Files of the second reliability campaign (issue 15): small, claiming much, or damaged."""
    import hostile

    hostile.zeros_npz(d / "bomb.npz", (1 << 17, 1 << 10))  # 1 GiB of zeros in ~1 MB
    hostile.mtx_size_line(d / "huge.mtx", 3_000_000_000, 3_000_000_000)
    _csr_npz(d / "csr_column.npz", [0, 7, 2], [0, 1, 2, 3])  # column 7 of 3
    _csr_npz(d / "csr_indptr.npz", [0, 1, 2], [0, 2, 1, 3])  # indptr goes down
    _csr_npz(d / "csr_row.npz", [0, 1, 2], [0, 1, 2, 3], shape=(2, 3))  # indptr too long


def _claiming_npz(path, members):
    """An .npz of ``members``: name -> array, or -> a shape that the header claims over
    16 bytes of data (names as given: np.load reads a member without '.npy' as an array)."""
    import io
    import zipfile

    with zipfile.ZipFile(path, "w") as zf:
        for name, value in members.items():
            buf = io.BytesIO()
            if isinstance(value, tuple):
                np.lib.format.write_array_header_1_0(
                    buf, {"descr": "<c16", "fortran_order": False, "shape": value})
                buf.write(bytes(16))
            else:
                np.save(buf, value)
            zf.writestr(name, buf.getvalue())


def _held_out_files(d):
    """Files of the held-out campaign (issue 15): reader holes, each a few bytes."""
    import hostile

    hostile.zeros_npz(d / "bomb_bare.npz", (1 << 17, 1 << 10), suffix="")  # member 'matrix'
    _claiming_npz(d / "claim_bare.npz", {"matrix": (99_999_999, 99_999)})
    hostile.zeros_npz(d / "frf_bomb_bare.npz", (1 << 16, 32, 32), "<c16", name="H", suffix="")
    labels = np.array(["1:+X", "2:+X", "3:+X"])
    _claiming_npz(d / "frf_claim_bare.npz", {
        "H": (10**6, 3, 3), "omega.npy": W, "kind.npy": np.array("receptance"),
        "responses.npy": labels, "references.npy": labels})
    _claiming_npz(d / "model_claim_bare.npz", {"M.npy": M, "K": (10**6, 10**6)})
    _csr_npz(d / "csr_indptr_short.npz", [0, 1, 2], [0, 1, 2, 2])  # entry 3 beyond indptr
    np.savez(d / "coo_float_row.npz", format=np.array(b"coo"), shape=np.array([3, 3]),
             data=np.ones(3), row=np.array([0.5, 1.0, 2.0]), col=np.arange(3))
    from specbasis.io.nastran import write_dmig

    text = write_dmig(d / "K.pch", np.diag([47.9, 37.4, 11.607568409])).read_text()
    (d / "K_cut.pch").write_text(text.rstrip("\n")[:-27])  # '1.1607568409E+01' cut to '1.160'
    mm = "%%MatrixMarket matrix coordinate "
    for name, text in {
        "mm_sym_both": "real symmetric\n3 3 4\n1 1 1.0\n2 1 2.0\n1 2 5.0\n3 3 3.0\n",
        "mm_skew_diag": "real skew-symmetric\n2 2 1\n2 2 1.0\n",
        "mm_herm_diag": "complex hermitian\n2 2 1\n1 1 1.0 5.0\n",
        "mm_no_imag": "complex general\n2 2 2\n1 1 1.0 0.5\n2 2 2.0\n",
        "mm_extra": "real general\n2 2 2\n1 1 1.0\n2 2 2.0 7.0\n",
        "mm_banner": "real symmetrical\n2 2 1\n1 1 1.0\n",
    }.items():
        (d / f"{name}.mtx").write_text(mm + text)
    # A first member of an unknown compression method (99) that zipfile cannot open.
    _claiming_npz(d / "claim_after_damaged.npz", {"a.npy": M, "matrix": (10**7, 10**7)})
    raw = bytearray((d / "claim_after_damaged.npz").read_bytes())
    raw[8] = raw[raw.index(b"PK\x01\x02") + 10] = 99
    (d / "claim_after_damaged.npz").write_bytes(bytes(raw))


# --------------------------------------------------------------------------- issue 24: FE files
# Nastran DMIG and OP4, Abaqus matrix text under the third campaign (rd24's block).


def _fe_files_issue24(d):
    import hostile

    head = hostile.small_field("DMIG", "K", "0", "6", "1")
    (d / "spill_small.dmig").write_text(head + "\n" + hostile.small_field(
        "DMIG", "K", "1", "1", "", "1", "1", "-1.234567E+04") + "\n")
    (d / "spill_large.pch").write_text("\n".join([
        hostile.large_field("DMIG*", "K", "0", "6", "2"),
        hostile.large_field("*", "2", "0", "", "0"), hostile.large_field("DMIG*", "K", "1", "1"),
        hostile.large_field("*", "1", "1", "-1.2345678901234567E+04")]) + "\n")
    (d / "imag_real.dmig").write_text("DMIG,K,0,6,1\nDMIG,K,1,1,,1,1,2.0,3.0\n")
    (d / "cycle_a.bdf").write_text("DMIG,K,0,6,2\nINCLUDE 'cycle_b.bdf'\n")
    (d / "cycle_b.bdf").write_text("DMIG,K,1,0,,1,0,1.0\nINCLUDE 'cycle_a.bdf'\n")
    (d / "include_missing.bdf").write_text("DMIG,K,0,6,2\nDMIG,K,1,0,,1,0,1.0\n"
                                           "INCLUDE 'cols/k11.bdf'\n")
    big = 2**61 + 1
    (d / "grid_2_61.dmig").write_text(f"DMIG,K,0,6,2\nDMIG,K,{big},3,,{big},3,2.0\n"
                                      "DMIG,K,1,3,,1,3,1.0\n")
    (d / "rect.dmig").write_text("DMIG,R,0,9,2,0,,,2\n" + "".join(
        f"DMIG,R,{j},1,,{i},1,{i + j}.0\n" for j in (3, 4) for i in (1, 2)))
    write_matrix(d / "M2.npy", np.eye(2))
    (d / "nw_short.op4").write_bytes(hostile.op4_binary(
        {1: (1, [3.0, -1.0]), 2: (1, [-1.0, 2.0])}, 2, 2, nw={1: 2}))
    # Order 2**31 - 2 (its closing record's ICOL = n + 1 the largest int32) in 120 bytes:
    # 650 GB to read and condense.
    n = 2**31 - 2
    (d / "claim.op4").write_bytes(hostile.op4_binary({1: (1, [1.0])}, n, n))
    (d / "abaqus_claim.mtx").write_text(f"1, 1, 1.0\n{2**52}, {2**52}, 1.0\n")


def _write_dmig_17_digits(d):
    from specbasis.io.nastran import write_dmig

    return write_dmig(d / "w17.pch", np.eye(2), labels=["12345678901234567:+X", "1:+X"])


FE_CASES_ISSUE24 = [
    ("dmig-small-field-value-runs-over", lambda d: read_matrix(d / "spill_small.dmig"),
     SpecbasisError, r"spill_small\.dmig': line 2: columns 57-69: the value '-1\.234567E\+04' "
                     r"runs over the 8-column field of columns 57-64 into the next"),
    ("dmig-large-field-23-characters", lambda d: read_matrix(d / "spill_large.pch"),
     SpecbasisError, r"spill_large\.pch': line 4: columns 41-63: the value "
                     r"'-1\.2345678901234567E\+04' runs over the 16-column field"),
    ("dmig-imaginary-with-real-tin", lambda d: read_matrix(d / "imag_real.dmig"),
     SpecbasisError, r"imag_real\.dmig': line 2: .*has an imaginary part Bi = 3\.0, but TIN 1 "
                     r"says the matrix is real"),
    ("dmig-include-cycle", lambda d: read_matrix(d / "cycle_a.bdf"),
     SpecbasisError, r"cycle_a\.bdf': line 2 of '.*cycle_b\.bdf': INCLUDE 'cycle_a\.bdf' leads "
                     r"back to a file being read"),
    ("dmig-include-missing", lambda d: read_matrix(d / "include_missing.bdf"),
     SpecbasisError, r"include_missing\.bdf': line 3: INCLUDE 'cols/k11\.bdf': no such file"),
    ("dmig-grid-2-61-plus-1", lambda d: read_matrix(d / "grid_2_61.dmig"),
     SpecbasisError, r"line 2: DMIG 'K': column grid 2305843009213693953; expected a grid or "
                     r"scalar point id 1\.\.99,999,999"),
    ("cli-condense-rectangular-dmig",
     Cli("condense", "--mass", "{d}/M2.npy", "--stiffness", "{d}/rect.dmig", "--retain", "0",
         "--band", "1:10", "--out", "{d}/rect_out.npz"),
     CliFailed, r"--stiffness: '.*rect\.dmig' is a rectangular matrix \(rows 1:\+X, 2:\+X; "
                r"columns 3:\+X, 4:\+X\).*no model matrix"),
    ("write-dmig-17-digit-grid", _write_dmig_17_digits,
     SpecbasisError, r"labels: '12345678901234567:\+X': grid 12345678901234567 does not fit a "
                     r"Nastran grid id \(1\.\.99,999,999, 8 digits\); nothing was written"),
    ("op4-record-shorter-nw", lambda d: read_matrix(d / "nw_short.op4"),
     SpecbasisError, r"nw_short\.op4': byte 32: column 1: the record holds 4 words after ICOL, "
                     r"IROW, NW but NW is 2"),
    ("op4-claims-order-2-31", lambda d: read_matrix(d / "claim.op4"),
     specbasis.MemoryBudgetError, r"claim\.op4': OP4 matrix 'K' \(header at byte 0\): a sparse "
                                  r"matrix of 2,147,483,646 x 2,147,483,646 with 1 entries "
                                  r"would need about 6\d\d\.\d GiB"),
    ("cli-condense-op4-claims-order-2-31",
     Cli("condense", "--mass", "{d}/claim.op4", "--stiffness", "{d}/claim.op4", "--retain", "0",
         "--band", "1:10", "--out", "{d}/claim_out.npz"),
     CliFailed, r"condense: error: --mass: .*claim\.op4'.*would need about 6\d\d\.\d GiB"),
    ("abaqus-coordinate-claims-2-52-equations", lambda d: read_matrix(d / "abaqus_claim.mtx"),
     specbasis.MemoryBudgetError, r"abaqus_claim\.mtx': the Abaqus FORMAT=COORDINATE file "
                                  r"\(equation 4,503,599,627,370,496 on line 2\)"),
]


def _cond(*extra):
    return ("condense", "--mass", "{d}/M.npy", "--stiffness", "{d}/K.npy", *extra)


# (id, callable or Cli, expected error class, regex fragment of the message). Callables that
# need the files take the folder as their one argument.
CASES = [
    # -- NaN / Inf
    ("H-nan", lambda: ResponseData.from_frf(_with(H, (3, 1, 2), np.nan), W),
     NonFiniteError, r"H: holds 1 NaN or infinite value\(s\), the first at index \(3, 1, 2\)"),
    ("X-inf", lambda: ResponseData(_with(X, (0, 5), np.inf), F, DATA.omega),
     NonFiniteError, r"X: holds 1 NaN .* index \(0, 5\)"),
    ("forces-nan", lambda: ResponseData(X, _with(F, (1, 1), np.nan), DATA.omega),
     NonFiniteError, r"forces: holds"),
    ("omega-nan", lambda: ResponseData.from_frf(H, _with(W, 4, np.nan)),
     NonFiniteError, r"omega: holds"),
    ("M-nan", lambda: identify_damping(DATA, _with(M, (1, 1), np.nan), K, noise=0),
     NonFiniteError, r"M: holds"),
    ("K-inf", lambda: identify_mass(DATA, _with(K, (0, 0), np.inf), noise=0),
     NonFiniteError, r"K: holds"),
    # -- shapes
    ("forces-shape", lambda: ResponseData(X, F[:, :-1], DATA.omega),
     ShapeError, r"forces: shape \(3, 119\) does not match X \(3, 120\)"),
    ("omega-length", lambda: ResponseData(X, F, DATA.omega[:-1]),
     ShapeError, r"omega: has 119 entries but 120 are expected"),
    ("frf-omega-length", lambda: ResponseData.from_frf(H, W[:-1]),
     ShapeError, r"omega: has 39 entries but 40"),
    ("H-2d", lambda: ResponseData.from_frf(H[:, :, 0], W),
     ShapeError, r"H: expected a 3-D array"),
    ("frf-inputs-missing", lambda: ResponseData.from_frf(H[:, :, :2], W),
     ShapeError, r"inputs: H has 3 outputs and 2 inputs"),
    ("frf-inputs-range", lambda: ResponseData.from_frf(H, W, inputs=[0, 1, 3]),
     ShapeError, r"inputs: indices must lie in 0\.\.2"),
    ("M-order", lambda: identify_damping(DATA, M[:2, :2], K, noise=0),
     ShapeError, r"M: has order 2 but the data has R = 3"),
    ("M-nonsquare", lambda: identify_complex_stiffness(DATA, M[:, :2], noise=0),
     MatrixPropertyError, r"M: must be square, got shape \(3, 2\)"),
    ("M-nonsymmetric", lambda: identify_damping(DATA, _nonsymmetric(M), K, noise=0),
     MatrixPropertyError, r"M: must be symmetric"),
    ("K-nonsymmetric", lambda: identify_damping(DATA, M, _nonsymmetric(K), noise=0),
     MatrixPropertyError, r"K: must be symmetric"),
    ("K-complex", lambda: identify_damping(DATA, M, K + 0.1j * np.eye(3), noise=0),
     MatrixPropertyError, r"K: must be real"),
    ("C-complex", lambda: identify_mass(DATA, K, C=C + 1j * np.eye(3), noise=0),
     MatrixPropertyError, r"C: must be real"),
    # -- zero frequency
    ("viscous-omega0", lambda: identify_damping(DATA_W0, M, K, noise=0),
     ZeroFrequencyError, r"data\.omega: .* 0 rad/s .* Eq\. \(20\)"),
    ("mass-omega0", lambda: identify_mass(DATA_W0, K, C=C, noise=0),
     ZeroFrequencyError, r"Eqs\. \(23\)-\(24\)"),
    ("accelerance-omega0", lambda: ResponseData.from_frf(SYS.frf(W0), W0, kind="accelerance"),
     ZeroFrequencyError, r"omega: line 0 is 0 rad/s, where accelerance"),
    ("spectral-condense-omega0", lambda: condense(M, K, [0, 1], W0),
     ZeroFrequencyError, r"omega: is 0 rad/s"),
    # -- empty data / too few columns
    ("X-empty", lambda: ResponseData(np.zeros((3, 0)), np.zeros((3, 0)), np.zeros(0)),
     EmptyDataError, r"X: is empty"),
    ("repeats-empty", lambda: identify_damping([], M, K),
     EmptyDataError, r"data: the sequence of repeats is empty"),
    ("fewer-columns", lambda: spectral_basis(X[:, :2], noise=0),
     ShapeError, r"X: has 3 coordinates \(rows\) but only 2 columns"),
    ("fewer-columns-identify",
     lambda: identify_damping(ResponseData(X[:, :2], F[:, :2], DATA.omega[:2]), M, K, noise=0),
     ShapeError, r"only 2 columns"),
    # -- unknown options
    ("kind", lambda: ResponseData.from_frf(H, W, kind="inertance"),
     SpecbasisError, r"kind: 'inertance' is not one of"),
    ("model", lambda: identify_damping(DATA, M, K, model="coulomb", noise=0),
     SpecbasisError, r"model: 'coulomb' is not one of"),
    ("weighting", lambda: identify_damping(DATA, M, K, weighting="ols", noise=0),
     SpecbasisError, r"weighting: 'ols' is not one of"),
    ("weighting-iv-single", lambda: identify_mass(DATA, K, C=C, weighting="iv", noise=0),
     SpecbasisError, r"needs at least 2 independent repeated"),
    ("method", lambda: condense(M, K, [0, 1], W, method="craig"),
     SpecbasisError, r"method: 'craig' is not one of"),
    ("load_cases", lambda: condense(M, K, [0, 1], W, load_cases="some"),
     SpecbasisError, r"load_cases: 'some' is not one of"),
    ("C-and-D", lambda: identify_mass(DATA, K, C=C, D=C, noise=0),
     SpecbasisError, r"C, D: .* not both"),
    # -- noise
    ("noise-basis", lambda: spectral_basis(X, noise=-0.01),
     SpecbasisError, r"noise: must be >= 0, got -0\.01"),
    ("noise-identify", lambda: identify_complex_stiffness(DATA, M, noise=-1.0),
     SpecbasisError, r"noise: must be >= 0"),
    ("noise-nan", lambda: spectral_basis(X, noise=float("nan")),
     SpecbasisError, r"noise: expected a finite real number"),
    ("add-noise-negative", lambda: specbasis.add_noise(H, -0.05, 0),
     SpecbasisError, r"level: must be a finite number >= 0"),
    # -- redundant sensor
    ("redundant-sensor", lambda: identify_damping(_redundant_data(), M, K, noise=0),
     RedundantCoordinateError, r"coordinate\(s\) \[2\] are linear combinations"),
    ("redundant-sensor-pinv", lambda: spectral_basis(_redundant_data().X, noise=0).pinv(),
     RedundantCoordinateError, r"coordinate\(s\) \[2\]"),
    # -- condensation
    ("retained-range", lambda: condense(M, K, [0, 3], W, method="guyan"),
     ShapeError, r"index 3 is out of range; expected indices in 0\.\.2"),
    ("retained-repeated", lambda: condense(M, K, [1, 1], W),
     ShapeError, r"index 1 is repeated"),
    ("retained-negative", lambda: condense(M, K, [-1], W),
     ShapeError, r"index -1 is out of range"),
    ("K_SS-singular", lambda: condense(M_FREE, K_FREE, [0, 1], method="guyan"),
     SingularPartitionError, r"K: its block at the 1 condensed-out coordinates is singular"),
    ("K_SS-singular-spectral", lambda: condense(M_FREE, K_FREE, [0, 1], W),
     SingularPartitionError, r"is singular"),
    ("condense-K-shape", lambda: condense(M, K[:2, :2], [0], W),
     SpecbasisError, r"K: has shape \(2, 2\) but M has shape \(3, 3\)"),
    ("condense-shift", lambda: condense(M, K, [0, 1], W, shift=-1.0),
     SpecbasisError, r"shift: must be >= 0, got -1"),
    # -- files
    ("read-missing", lambda d: read_matrix(d / "absent.npy"),
     SpecbasisError, r"path: no matrix file there"),
    ("read-suffix", lambda d: read_matrix(d / "M.xyz"),
     SpecbasisError, r"suffix '\.xyz', which names no matrix format"),
    ("read-pickle", lambda d: read_matrix(d / "pickled.npy"),
     SpecbasisError, r"holds pickled Python objects"),
    ("read-3d", lambda d: read_matrix(d / "cube.npy"),
     ShapeError, r"expected a 2-D matrix, got shape \(2, 2, 2\)"),
    ("write-model-suffix", lambda d: write_model(d / "model.mat", SYS),
     SpecbasisError, r"path: a model file must end in \.npz"),
    ("read-model-missing", lambda d: specbasis.io.model.read_model(d / "absent.npz"),
     SpecbasisError, r"path: no such model file"),
    # -- hostile files and sizes of work (issue 15)
    ("npz-bomb", lambda d: read_matrix(d / "bomb.npz"),
     specbasis.MemoryBudgetError, r"bomb\.npz': array 'matrix\.npy' inflates 1,0\d\d-fold"),
    ("mtx-3e9", lambda d: read_matrix(d / "huge.mtx"),
     specbasis.MemoryBudgetError, r"3,000,000,000 x 3,000,000,000 .* 849\.4 GiB"),
    ("csr-column-range", lambda d: read_matrix(d / "csr_column.npz"),
     # The words in brackets are scipy's: "indices must be < 3" in 1.17, "column index
     # values must be < 3" in 1.13.
     ShapeError, r"the sparse CSR matrix of shape \(3, 3\) is inconsistent \([a-z ]*must be "
                 r"< 3\); the file is damaged"),
    ("csr-indptr-down", lambda d: read_matrix(d / "csr_indptr.npz"),
     ShapeError, r"is inconsistent \(.*indptr"),
    ("csr-indptr-length", lambda d: read_matrix(d / "csr_row.npz"),
     # scipy's words: "size 4 should be 3" in 1.17, "size (4) should be (3)" in 1.13.
     SpecbasisError, r"csr_row\.npz.*index pointer size \(?4\)? should be \(?3\)?"),
    ("cli-npz-bomb", Cli(*_cond()[:4], "{d}/bomb.npz", "--retain", "0", "--band", "1:10"),
     CliFailed, r"--stiffness: .*bomb\.npz.* decompression bomb"),
    ("cli-lines-billion", Cli(*_cond("--retain", "0,1", "--band", "1:10", "--lines",
                                     "1000000000")),
     CliFailed, r"--lines: 1,000,000,000 lines of .* would need about \d+\.\d GiB"),
    ("cli-budget-env-bad", Cli(*_cond("--retain", "0,1", "--band", "1:10")),
     CliFailed, r"SPECBASIS_MAX_BYTES: 'lots' in the environment"),
    # -- structural modification
    ("modify-range", lambda: modified(SYS, dK=[(0, 3, 1.0)]),
     ShapeError, r"dK: entry 0 \(0, 3, 1\) refers to coordinate 3, outside .* 0\.\.2"),
    ("modify-negative-mass", lambda: modified(SYS, dM=[(1, 1, -0.5)]),
     MatrixPropertyError, r"dM: entry 0 adds a negative mass -0\.5 at coordinate 1"),
    ("modify-connecting-mass", lambda: modified(SYS, dM=[(0, 1, 0.5)]),
     MatrixPropertyError, r"connects two coordinates"),
    ("modify-nan", lambda: modified(SYS, dC=[(0, 0, np.nan)]),
     NonFiniteError, r"dC: entry 0 \(0, 0\) has value nan"),
    ("modify-indefinite", lambda: modified(SYS, dK=[(0, 0, -1e6)]),
     MatrixPropertyError, r"dK: makes K indefinite"),
    # -- command line (main(argv) returns 2 and prints the message)
    ("cli-no-command", Cli(), CliFailed, r"usage: specbasis"),
    ("cli-bad-retain", Cli(*_cond("--retain", "0,x", "--band", "1:10")),
     CliFailed, r"specbasis condense: error: --retain: 'x' is not an index"),
    ("cli-empty-retain", Cli(*_cond("--retain", ",", "--band", "1:10")),
     CliFailed, r"--retain: give at least one coordinate index"),
    ("cli-bad-band", Cli(*_cond("--retain", "0,1", "--band", "10:1")),
     CliFailed, r"--band: expected 0 < W1 < WF, got 10:1"),
    ("cli-band-text", Cli(*_cond("--retain", "0,1", "--band", "fast")),
     CliFailed, r"--band: expected W1:WF \(two numbers\), got 'fast'"),
    ("cli-missing-matrix",
     Cli("condense", "--mass", "{d}/nothing.mtx", "--stiffness", "{d}/K.npy",
         "--retain", "0,1", "--band", "1:10"),
     CliFailed, r"specbasis condense: error: --mass: no matrix file there"),
    ("cli-retain-range", Cli(*_cond("--retain", "0,7", "--band", "1:10", "--lines", "20")),
     CliFailed, r"index 7 is out of range"),
    ("cli-demo-noise", Cli("demo", "--noise", "-0.1", "--out", "{d}/demo"),
     CliFailed, r"specbasis demo: error: --noise: must be a fraction >= 0"),
    # -- small inputs and mistakes (issue 15)
    ("omega-negative", lambda: ResponseData.from_frf(H, -W[::-1]),
     SpecbasisError, r"omega: \d+ of the \d+ lines are negative .* keep omega >= 0"),
    ("omega-mixed-sign", lambda: ResponseData.from_frf(H, W - W[W.size // 2]),
     SpecbasisError, r"omega: \d+ of the \d+ lines are negative"),
    ("H-frequency-last", lambda: ResponseData.from_frf(np.moveaxis(H, 0, -1), W),
     ShapeError, r"H looks like \(n_out, n_in, n_freq\).*np.moveaxis\(H, -1, 0\)"),
    ("four-line-band", lambda: specbasis.spectral_basis(
        ResponseData.from_frf(H[:4], W[:4]).X),
     EmptyDataError, r"too few to estimate the noise level.*--hz"),
    ("empty-uff", lambda d: specbasis.read_frf(d / "empty.uff"),
     EmptyDataError, r"is empty \(0 bytes\); expected an FRF file"),
    ("empty-npz-frf", lambda d: specbasis.read_frf(d / "empty.npz"),
     EmptyDataError, r"is empty \(0 bytes\)"),
    ("empty-mtx", lambda d: read_matrix(d / "empty.mtx"),
     EmptyDataError, r"is empty \(0 bytes\); expected a matrix file"),
    ("empty-csv", lambda d: read_matrix(d / "empty.csv"),
     EmptyDataError, r"is empty \(0 bytes\)"),
    ("csv-hex-first-row", lambda d: read_matrix(d / "hex.csv"),
     SpecbasisError, r"the first line holds '0x1A', a hexadecimal number"),
    ("csv-decimal-comma", lambda d: read_matrix(d / "comma.csv"),
     SpecbasisError, r"the first line holds '1,5', a number written with a decimal comma"),
    ("txt-decimal-comma", lambda d: read_matrix(d / "comma.txt"),
     SpecbasisError, r"the first line holds '1,5', a number written with a decimal comma"),
    ("csv-decimal-comma-after-header", lambda d: read_matrix(d / "comma_data.csv"),
     SpecbasisError, r"the second line holds '1,5'.*decimal comma"),
    ("csv-typo-first-row", lambda d: read_matrix(d / "typo.csv"),
     SpecbasisError, r"the first line holds '0.0125e', neither a number nor a label"),
    ("csv-complex-i", lambda d: read_matrix(d / "complex_i.csv"),
     SpecbasisError, r"'1\+2i'.*complex entries are written 1\+2j"),
    ("csv-thousands", lambda d: read_matrix(d / "thousands.csv"),
     SpecbasisError, r"'000.5', the rest of a number written with a thousands separator"),
    ("csv-thousands-decimal-comma", lambda d: read_matrix(d / "thousands.txt"),
     SpecbasisError, r"'1.000,5', a number written with a decimal comma"),
    ("csv-nul", lambda d: read_matrix(d / "nul.csv"),
     SpecbasisError, r"line 1 holds a NUL byte"),
    ("cli-time-typo", Cli("frf", "{d}/typo.csv", "--fs", "100", "--out", "{d}/typo_frf.npz"),
     CliFailed, r"neither a number nor a label"),
    ("cli-hex-stiffness",
     Cli("condense", "--mass", "{d}/M.npy", "--stiffness", "{d}/hex.csv",
         "--retain", "0", "--band", "1:10"),
     CliFailed, r"hexadecimal number"),
    # -- one value far above the lines beside it (issue 15)
    ("X-spike-1e308", lambda: ResponseData.from_frf(_with(H, (20, 1, 0), 1e308), W),
     SpecbasisError, r"X: 1 isolated spike\(s\), the largest at X\[1, 20\] \(coordinate 1, "
     r"load case 0, ω = .*no structure's response peaks like that"),
    ("basis-spike-1e308", lambda: spectral_basis(_with(X, (2, 7), 1e300)),
     SpecbasisError, r"isolated spike.*X\[2, 7\]"),
    ("cli-spike-uff", Cli("basis", "{d}/spike.uff"),
     CliFailed, r"isolated spike\(s\), the largest at response 2:\+X, reference 1:\+X, "
     r"line 21 of 40 \(.* Hz\)"),
    ("cli-identify-spike-uff",
     Cli("identify", "damping", "{d}/spike.uff", "--mass", "{d}/M.npy", "--stiffness",
         "{d}/K.npy", "--out", "{d}/C_spike.npy"),
     CliFailed, r"isolated spike.*response 2:\+X, reference 1:\+X"),
    # -- data and known matrices in different units (issue 15)
    ("units-apart-1e300", lambda: identify_damping(
        ResponseData(X * 1e300, F, DATA.omega), M, K, refine=False),
     SpecbasisError, r"are 1e\+30\d times the forces .* in the same units\?"),
    ("units-apart-subnormal", lambda: identify_mass(
        ResponseData(X * 1e-310, F, DATA.omega), K, C=C),
     SpecbasisError, r"are 1e-3\d\d times the forces"),
    # -- reader holes of the held-out campaign (issue 15)
    ("npz-bomb-member-without-suffix", lambda d: read_matrix(d / "bomb_bare.npz"),
     specbasis.MemoryBudgetError, r"bomb_bare\.npz': array 'matrix' inflates 1,0\d\d-fold"),
    ("npz-claim-member-without-suffix", lambda d: read_matrix(d / "claim_bare.npz"),
     SpecbasisError, r"claim_bare\.npz': array 'matrix' claims 159,998,398,400,016 bytes of "
                     r"data but the file holds only \d+; the file is damaged"),
    ("npz-claim-after-a-damaged-member", lambda d: read_matrix(d / "claim_after_damaged.npz"),
     SpecbasisError, r"claim_after_damaged\.npz': array 'matrix' claims 1,600,000,000,000,000 "),
    ("csr-indptr-ends-short", lambda d: read_matrix(d / "csr_indptr_short.npz"),
     ShapeError, r"csr_indptr_short\.npz': the sparse CSR matrix stores 3 indices and 3 values "
                 r"but its indptr ends at 2; the file is damaged"),
    ("coo-float-row-index", lambda d: read_matrix(d / "coo_float_row.npz"),
     ShapeError, r"coo_float_row\.npz': the sparse COO matrix has 'row' of dtype float64; "
                 r"expected integers"),
    ("dmig-punch-cut-short", lambda d: read_matrix(d / "K_cut.pch"),
     SpecbasisError, r"K_cut\.pch': line 9: the file ends, without a line end, at column 45 "
                     r"inside the field of columns 41-56 \('1\.160'\).*looks cut short"),
    ("mtx-symmetric-both-triangles", lambda d: read_matrix(d / "mm_sym_both.mtx"),
     SpecbasisError, r"mm_sym_both\.mtx': line 5: the entry \(row 1, column 2\) lies above "
                     r"the diagonal, but a symmetric file stores the lower triangle only"),
    ("mtx-skew-diagonal", lambda d: read_matrix(d / "mm_skew_diag.mtx"),
     SpecbasisError, r"line 3: the entry \(row 2, column 2\) lies on the diagonal, but a "
                     r"skew-symmetric file stores none"),
    ("mtx-hermitian-complex-diagonal", lambda d: read_matrix(d / "mm_herm_diag.mtx"),
     SpecbasisError, r"line 3: .* = \(1\+5j\) is complex, on the diagonal of a hermitian"),
    ("mtx-complex-missing-imaginary", lambda d: read_matrix(d / "mm_no_imag.mtx"),
     SpecbasisError, r"mm_no_imag\.mtx': line 4: holds 3 field\(s\) \(the imaginary part is "
                     r"missing\)"),
    ("mtx-extra-field", lambda d: read_matrix(d / "mm_extra.mtx"),
     SpecbasisError, r"mm_extra\.mtx': line 4: holds 4 field\(s\) \(extra fields"),
    ("mtx-banner-word", lambda d: read_matrix(d / "mm_banner.mtx"),
     SpecbasisError, r"mm_banner\.mtx': line 1: the banner's symmetry is 'symmetrical'"),
    ("frf-npz-bomb-member-without-suffix", lambda d: specbasis.read_frf(d / "frf_bomb_bare.npz"),
     specbasis.MemoryBudgetError, r"frf_bomb_bare\.npz': array 'H' inflates 1,0\d\d-fold"),
    ("frf-npz-claim-member-without-suffix",
     lambda d: specbasis.read_frf(d / "frf_claim_bare.npz"),
     SpecbasisError, r"frf_claim_bare\.npz': array 'H' claims 144,000,000 bytes"),
    ("model-npz-claim-member-without-suffix",
     lambda d: specbasis.io.model.read_model(d / "model_claim_bare.npz"),
     SpecbasisError, r"model_claim_bare\.npz': array 'K' claims 16,000,000,000,000 bytes"),
    ("cli-empty-frf", Cli("basis", "{d}/empty.uff"),
     CliFailed, r"is empty \(0 bytes\)"),
    # -- command-line holes of the held-out campaign (issue 15)
    ("cli-condense-K-not-square", Cli(*_cond()[:4], "{d}/K_rect.npy", "--retain", "0",
                                      "--band", "1:10"),
     CliFailed, r"--stiffness: '.*K_rect\.npy' holds a 3 x 2 matrix; a model matrix must be "
                r"square"),
    ("cli-condense-K-order", Cli(*_cond()[:4], "{d}/K_order2.npy", "--retain", "0",
                                 "--band", "1:10"),
     CliFailed, r"--stiffness: '.*K_order2\.npy' is 2 x 2 but --mass '.*M\.npy' is 3 x 3"),
    ("cli-condense-K-nonsymmetric", Cli(*_cond()[:4], "{d}/K_unsym.npy", "--retain", "0",
                                        "--band", "1:10"),
     CliFailed, r"condense: error: --stiffness: '.*K_unsym\.npy': must be symmetric"),
    ("cli-condense-M-negative", Cli("condense", "--mass", "{d}/M_neg.npy", "--stiffness",
                                    "{d}/K.npy", "--retain", "0", "--band", "1:10"),
     CliFailed, r"--mass: '.*M_neg\.npy': must be positive definite"),
    ("cli-identify-K-nonsymmetric",
     Cli("identify", "damping", "{d}/frf.npz", "--mass", "{d}/M.npy", "--stiffness",
         "{d}/K_unsym.npy", "--out", "{d}/C_unsym.npy"),
     CliFailed, r"identify: error: --stiffness: '.*K_unsym\.npy': must be symmetric"),
    ("cli-validate-K-nonsymmetric",
     Cli("validate", "{d}/frf.npz", "--mass", "{d}/M.npy", "--stiffness", "{d}/K_unsym.npy"),
     CliFailed, r"validate: error: --stiffness: '.*K_unsym\.npy': must be symmetric"),
    ("cli-validate-K-order",
     Cli("validate", "{d}/frf.npz", "--mass", "{d}/M.npy", "--stiffness", "{d}/K_order2.npy"),
     CliFailed, r"--stiffness: '.*K_order2\.npy' is 2 x 2 but --mass '.*M\.npy' is 3 x 3"),
    ("cli-validate-full-K-nonsymmetric",
     Cli("validate", "{d}/frf.npz", "--model", "{d}/model.npz", "--full-mass", "{d}/M.npy",
         "--full-stiffness", "{d}/K_unsym.npy", "--retained", "0,1,2"),
     CliFailed, r"--full-stiffness: '.*K_unsym\.npy': must be symmetric"),
    ("cli-condense-kidder-1e155", Cli(*_cond("--retain", "0,1", "--band", "1:10", "--method",
                                             "kidder", "--frequency", "1e155")),
     CliFailed, r"--frequency: 1e\+155 rad/s has a square beyond the float range"),
    # The spectral method named: auto leaves it out there (and picks a static method).
    ("cli-condense-band-1e-308", Cli(*_cond("--retain", "0,1", "--band", "1e-308:1e-307",
                                            "--method", "spectral")),
     CliFailed, r"--band: the lowest line, 1e-308 rad/s, has a square below the smallest"),
    ("cli-condense-band-1e154", Cli(*_cond("--retain", "0,1", "--band", "1e153:1e154")),
     CliFailed, r"--band: at the top line, 1e\+154 rad/s, omega² M reaches about 1e3\d\d"),
    ("cli-condense-shift-1e308", Cli(*_cond("--retain", "0,1", "--band", "1:10", "--method",
                                            "guyan", "--shift", "1e308")),
     CliFailed, r"--shift: 1e\+308 times M \(max \|M\| = .*\) is beyond the float range"),
    ("cli-condense-band-inf", Cli(*_cond("--retain", "0,1", "--band", "0.1:inf")),
     CliFailed, r"--band: expected two finite numbers W1:WF, got '0\.1:inf'"),
    ("cli-predict-band-1e155",
     Cli("predict", "--model", "{d}/model.npz", "--band", "1e154:1e155", "--add-mass", "0:1"),
     CliFailed, r"--band: the top line, 1e\+155 rad/s, has a square beyond the float range"),
    ("cli-predict-mass-1e200",
     Cli("predict", "--model", "{d}/model.npz", "--band", "1:10", "--add-mass", "0:1e200"),
     CliFailed, r"--add-mass: the modified model cannot be solved on the band where the model "
                r"alone can \(the impedance"),
    ("cli-validate-omega-1e300", Cli("validate", "{d}/huge_w.npz", "--model", "{d}/model.npz"),
     CliFailed, r"FRF_FILE '.*huge_w\.npz': omega: the top line, .* rad/s, has a square "
                r"beyond the float range"),
    ("cli-basis-noise-1e308", Cli("basis", "{d}/frf.npz", "--noise", "1e308"),
     CliFailed, r"basis: error: --noise: expected a fraction <= 1 \(0\.02 for 2 %\), got "
                r"1e\+308"),
    ("cli-identify-noise-inf",
     Cli("identify", "damping", "{d}/frf.npz", "--mass", "{d}/M.npy", "--stiffness",
         "{d}/K.npy", "--out", "{d}/C_noise.npy", "--noise", "inf"),
     CliFailed, r"identify: error: --noise: expected a fraction <= 1"),
    ("cli-identify-noise-floor-1e200",
     Cli("identify", "damping", "{d}/frf.npz", "--mass", "{d}/M.npy", "--stiffness",
         "{d}/K.npy", "--out", "{d}/C_floor.npy", "--noise-floor", "1e200"),
     CliFailed, r"--noise-floor: expected a fraction <= 1 \(1e-5 for 100 dB below the peak\)"),
    ("cli-demo-noise-1e308", Cli("demo", "--noise", "1e308", "--out", "{d}/demo_big"),
     CliFailed, r"demo: error: --noise: expected a fraction <= 1 \(0\.05 for 5 %\)"),
    ("cli-demo-seed-negative", Cli("demo", "--seed", "-1", "--out", "{d}/demo_seed"),
     CliFailed, r"demo: error: --seed: expected an integer >= 0, got -1"),
    ("cli-frf-pretrigger-1e308",
     Cli("frf", "{d}/hammer.npz", "--out", "{d}/h1.npz", "--impacts", "--pretrigger", "1e308"),
     CliFailed, r"frf: error: --pretrigger: .*hammer\.npz: 1e\+308 s is longer than the "
                r"recording \(4 s, 4000 samples\)"),
    ("cli-frf-length-1e308",
     Cli("frf", "{d}/hammer.npz", "--out", "{d}/h2.npz", "--impacts", "--length", "1e308"),
     CliFailed, r"frf: error: --length: .*hammer\.npz: 1e\+308 s is longer than the recording"),
    ("cli-frf-force-window-1e-320",
     Cli("frf", "{d}/hammer.npz", "--out", "{d}/h3.npz", "--impacts", "--window", "force",
         "--force-window", "1e-320"),
     CliFailed, r"--force-window: .* s keeps no sample of the force"),
    ("cli-frf-fs-1e308",
     Cli("frf", "{d}/samples.npy", "--fs", "1e308", "--excitation", "1:+X", "--kind",
         "accelerance", "--out", "{d}/h4.npz"),
     CliFailed, r"frf: error: .*fs: 1e\+308 Hz puts the spectrum's top line \(pi fs rad/s\)"),
    ("cli-basis-accelerance-at-1e300", Cli("basis", "{d}/huge_w.npz", "--kind", "accelerance"),
     CliFailed, r"basis: error: --kind accelerance: the accelerance of these receptance FRFs "
                r"\(times \(i omega\)\^2, omega .* rad/s\) reaches about 1e60\d, beyond the "
                r"float range"),
    ("cli-identify-omega-1e300",
     Cli("identify", "damping", "{d}/huge_w.npz", "--mass", "{d}/M.npy", "--stiffness",
         "{d}/K.npy", "--out", "{d}/C_huge_w.npy"),
     CliFailed, r"identify: error: FRF_FILE '.*huge_w\.npz': omega: the lines span .* rad/s; "
                r"identification forms omega⁴ \(the refinement\)"),
    ("cli-identify-matrix-beyond-range",
     Cli("identify", "damping", "{d}/tiny_H.npz", "--mass", "{d}/M.npy", "--stiffness",
         "{d}/K.npy", "--out", "{d}/C_tiny.npy"),
     CliFailed, r"identify: error: .*are 1e-30\d times the forces .* in the same units\?"),
    ("cli-frf-duplicate-response-labels",
     Cli("frf", "{d}/dup_labels.npz", "--out", "{d}/dup1.npz"),
     CliFailed, r"frf: error: TIME_FILE: .*dup_labels\.npz.*labels: '2:\+Z' names more than "
                r"one channel"),
    ("cli-frf-duplicate-csv-labels",
     Cli("frf", "{d}/dup_labels.csv", "--excitation", "1:+Z", "--kind", "accelerance", "--out",
         "{d}/dup2.npz"),
     CliFailed, r"frf: error: TIME_FILE: .*dup_labels\.csv.*labels: '2:\+Z' names more than "
                r"one channel"),
    ("cli-validate-n-modes-100",
     Cli("validate", "{d}/frf.npz", "--model", "{d}/model.npz", "--full-mass", "{d}/M.npy",
         "--full-stiffness", "{d}/K.npy", "--retained", "0,1,2", "--n-modes", "100"),
     CliFailed, r"validate: error: --n-modes: asks for 100 modes but the model has n = 3"),
    ("cli-frf-spike-1e200", Cli("frf", "{d}/spike_time.npz", "--segment", "512", "--out",
                                "{d}/spike_frf.npz"),
     CliFailed, r"frf: error: TIME_FILE '.*spike_time\.npz': the variance of response 2:\+Z "
                r"per force 1:\+Z is beyond the float range .* or cut the spike"),
    ("cli-predict-empty", Cli("predict", "--model", "{d}/model.npz", "--band", "1:10"),
     CliFailed, r"predict: no modification given"),
    ("cli-predict-negative-mass",
     Cli("predict", "--model", "{d}/model.npz", "--band", "1:10", "--add-mass", "0:-1"),
     CliFailed, r"--add-mass: '0:-1' is a negative mass"),
]

# Issue 24: the measured modes of validate --modes (once a ValueError traceback, a printed
# -0.159 Hz with an error of +inf, and "coordinates: index 0 is repeated").
CASES += [
    ("cli-validate-modes-frequency-strings",
     Cli("validate", "{d}/frf.npz", "--model", "{d}/model.npz", "--modes",
         "{d}/modes_str_hz.npz"),
     CliFailed, r"validate: error: --modes: 'frequency_hz' of .*modes_str_hz\.npz holds "
                r"strings, not real numbers"),
    ("cli-validate-modes-negative-omega",
     Cli("validate", "{d}/frf.npz", "--model", "{d}/model.npz", "--modes",
         "{d}/modes_neg_omega.npz"),
     CliFailed, r"validate: error: --modes: 'omega' of .*modes_neg_omega\.npz gives mode 2 "
                r"\(column 1 of 'shapes'\) a natural frequency of -1 rad/s"),
    ("cli-validate-modes-repeated-label",
     Cli("validate", "{d}/frf.npz", "--model", "{d}/model.npz", "--modes",
         "{d}/modes_rep_labels.npz"),
     CliFailed, r"validate: error: --modes: 'labels' of .*modes_rep_labels\.npz names '2:\+X' "
                r"twice \(rows 0 and 2\)"),
]


def _window(kind, decay):
    from specbasis.windows import Window

    return Window(kind, decay)


def _windowed(decay):
    return specbasis.FRFData(H * (1 + decay * 1e-3), W, window=_window("exponential", decay))


# Issue 23: the window an FRF records (specbasis.windows) and its correction.
CASES += [
    ("window-decay-for-hann", lambda: _window("hann", 1.0),
     SpecbasisError, r"window: decay 1.0 1/s does not fit kind 'hann': expected decay 0"),
    ("frf-npz-window-negative-decay", lambda d: specbasis.read_frf(d / "frf_bad_window.npz"),
     SpecbasisError, r"frf_bad_window\.npz' 'window': .*expected a decay rate >= 0"),
    ("window-correction-str",
     lambda: identify_damping(DATA, M, K, noise=0, window_correction="no"),
     SpecbasisError, r"window_correction: expected True or False, got 'no'"),
    ("repeats-different-windows",
     lambda: identify_damping([_windowed(1.0), _windowed(2.0)], M, K, noise=0),
     SpecbasisError, r"data: the repeats were estimated under different windows \(exponential "
                     r"window, decay 1 1/s, exponential window, decay 2 1/s\)"),
]


CASES += FE_CASES_ISSUE24  # issue 24, rd24's block above


# -- UFF 58 / 58b written and read by specbasis itself (issue 24)
def _uff_files(d):
    import hostile

    hostile.uff_files(d)


_NODE11 = ["1:+X", "12345678901:+Z"]
CASES += [
    ("uff-write-node-11-digits",
     lambda d: specbasis.write_frf(d / "node11.uff", specbasis.FRFData(
         H[:, :2, :1], W, "receptance", _NODE11, ["1:+X"])),
     SpecbasisError, r"responses: label '12345678901:\+Z': node number 12345678901 has 11 "
                     r"digits; UFF dataset 58 holds node numbers in an I10 field"),
    ("uff-write-time-node-11-digits",
     lambda d: specbasis.io.write_time(d / "node11_time.uff", specbasis.io.read_time(
         d / "node11_time.npz")),
     SpecbasisError, r"labels: label '12345678901:\+Z': node number 12345678901 has 11 digits"),
    ("cli-frf-out-uff-node-11-digits",
     Cli("frf", "{d}/node11_time.npz", "--out", "{d}/node11_frf.uff", "--quiet"),
     CliFailed, r"frf: error: --out: channels: label '12345678901:\+Z': node number "
                r"12345678901 has 11 digits.*or write \.npz"),
    ("uff-ascii-value-spilling-over-its-field",
     lambda d: specbasis.read_frf(d / "uff_spilled.uff"),
     SpecbasisError, r"uff_spilled\.uff', dataset 58 from line 1: line 14, columns 1-20: "
                     r"'  1\.00000000000000e\+' is no number"),
    ("uff-58b-cut-in-its-binary-block", lambda d: specbasis.read_frf(d / "uff_b_cut.uff"),
     SpecbasisError, r"its header announces 8 values \(192 bytes of data; the ID line says "
                     r"192\), and only 100 bytes follow: the file is truncated"),
    ("uff-58b-not-ieee", lambda d: specbasis.read_frf(d / "uff_b_vax.uff"),
     SpecbasisError, r"line 2: binary dataset 58 with byte order 1, floating point format 1"),
    ("uff-58b-count-beyond-its-block", lambda d: specbasis.read_frf(d / "uff_b_count.uff"),
     SpecbasisError, r"announces 9 values \(216 bytes of data; the ID line says 192\), and no "
                     r"closing '    -1' follows them"),
]


@pytest.mark.parametrize(
    ("call", "error", "match"), [c[1:] for c in CASES], ids=[c[0] for c in CASES]
)
def test_bad_input(call, error, match, files, capsys, monkeypatch):
    assert issubclass(error, SpecbasisError) or error is CliFailed
    monkeypatch.delenv("SPECBASIS_MAX_BYTES", raising=False)
    if "SPECBASIS_MAX_BYTES" in match:
        monkeypatch.setenv("SPECBASIS_MAX_BYTES", "lots")
    with pytest.raises(error, match=match) as info:
        if isinstance(call, Cli):
            rc = main([a.format(d=files) for a in call.argv])
            out = capsys.readouterr()
            assert rc == 2, (rc, out)
            message = out.err or out.out
            if out.err:
                assert message.count("\n") == 1, f"not a one-line message: {message!r}"
            raise CliFailed(message)
        elif call.__code__.co_argcount == 1:
            call(files)
        else:
            call()
    if error is not CliFailed:
        # Every input error is also a ValueError (DESIGN.md, "Errors").
        assert isinstance(info.value, ValueError)


# Bad inputs that once failed deep inside scipy or numpy, or with a message naming the wrong
# argument (found by this table, fixed since): kept as regression rows.
def _npy_as_npz(d):
    np.save(d / "array.npy", M)
    (d / "array.npy").replace(d / "array_renamed.npz")
    return specbasis.io.model.read_model(d / "array_renamed.npz")


BUGS = [
    ("condense-M-indefinite", lambda: condense(-M, K, [0, 1], W, method="guyan"),
     MatrixPropertyError, r"M",
     "condense() with omega and a mass matrix that is not positive definite raises "
     "numpy.linalg.LinAlgError from scipy.linalg.eigh(K, M) in _count_modes_below "
     "(condense.py _diagnose) instead of a SpecbasisError naming M", np.linalg.LinAlgError),
    ("iterated-irs-max_iter-0",
     lambda: condense(M, K, [0, 1], W, method="iterated-irs", max_iter=0),
     SpecbasisError, r"max_iter",
     "condense(method='iterated-irs', max_iter=0) raises IndexError (history[-1] of an "
     "empty list, condense.py _iterated_irs); max_iter is never validated", IndexError),
    ("kidder-frequency-nan",
     lambda: condense(M, K, [0, 1], W, method="kidder", frequency=float("nan")),
     SpecbasisError, r"frequency: expected a finite real number",
     "condense(method='kidder', frequency=nan) is not validated: the NaN reaches the reduced "
     "System and the error names 'M: holds 4 NaN' instead of 'frequency'", AssertionError),
    ("read-model-npy-renamed", _npy_as_npz,
     SpecbasisError, r"holds a single array, not a model archive",
     "read_model() of a .npz path holding a plain .npy array raises TypeError ('numpy.ndarray' "
     "object does not support the context manager protocol, io/model.py read_model: "
     "np.load returns an ndarray, not an NpzFile)", TypeError),
    ("identify-noise-str", lambda: identify_damping(DATA, M, K, noise="a"),
     SpecbasisError, r"noise: expected a finite real number",
     "identify_*(noise='a') raises TypeError from np.isfinite (identify.py _prepare); "
     "spectral_basis(X, noise='a') likewise (basis.py)", TypeError),
    ("condense-shift-str", lambda: condense(M, K, [0, 1], W, shift="a"),
     SpecbasisError, r"shift: expected a finite real number",
     "condense(shift='a') raises TypeError from np.isfinite (condense.py condense)", TypeError),
]


@pytest.mark.parametrize(
    ("call", "error", "match"),
    [
        pytest.param(*c[1:4])
        for c in BUGS
    ],
    ids=[c[0] for c in BUGS],
)
@pytest.mark.filterwarnings("ignore::specbasis.NotPositiveDefiniteWarning")
def test_bad_input_bug(call, error, match, files):
    with pytest.raises(error, match=match):
        if call.__code__.co_argcount == 1:
            call(files)
        else:
            call()


def test_table_size():
    assert len(CASES) >= 30
    assert len({c[0] for c in CASES}) == len(CASES)


def test_redundant_sensor_is_named():
    with pytest.raises(RedundantCoordinateError) as info:
        identify_mass(_redundant_data(), K, C=C, noise=0)
    assert info.value.coordinates == (2,)


@pytest.mark.parametrize("dtype", ["int8", "uint64", "float16", "bool"])
def test_narrow_matrix_dtypes_give_the_float64_answer(dtype):
    # int8 K = 100 I wraps in K + K.T; uint64 in K - K.T; float16 is refused by LAPACK.
    # Cast at the door, the identified damping is the one of the float64 matrices.
    K3 = np.eye(3) if dtype == "bool" else np.array([[120, 60, 0], [60, 120, 60], [0, 60, 90]])
    Kn, Mn = K3.astype(dtype), np.eye(3).astype(dtype)
    system = specbasis.System(np.eye(3), K3.astype(float), C=0.1 * np.eye(3))
    w = np.linspace(0.5, 15.0, 30)
    data = ResponseData.from_frf(system.frf(w), w)
    got = identify_damping(data, Mn, Kn, noise=0, refine=False)
    want = identify_damping(data, np.eye(3), K3.astype(float), noise=0, refine=False)
    np.testing.assert_allclose(got, want, rtol=1e-12)
    np.testing.assert_allclose(got, 0.1 * np.eye(3), atol=1e-9)


# --------------------------------------------------------------------------- time files
# Issue 23 (raw arrays, triggered records) and issue 24 (frf messages): each row a file
# generated here and a command that must stop at the door naming the option or field.


@pytest.fixture(scope="module")
def time_files(tmp_path_factory):
    """Triggered hammer records as arrays, and time files with a subnormal interval."""
    import pyuff

    from specbasis.examples import hammer_records

    d = tmp_path_factory.mktemp("bad_time_inputs")
    rows = hammer_records(1, noise=0.01, seed=5)[0]
    np.save(d / "rows.npy", rows)                              # time, force, acceleration
    np.save(d / "two_times.npy", np.vstack([rows, np.arange(rows.shape[1], dtype=float)]))
    np.save(d / "no_samples.npy", np.zeros((0, 5)))            # channels of no sample
    np.savez(d / "two_clocks.npz", data=rows, fs=np.float64(25600.0), t0=np.float64(5.0))
    specbasis.write_time(d / "typed.uff", specbasis.TimeData(
        rows[1:], 25600.0, ["1:+Z", "2:+Z"], quantities=["force", "acceleration"]),
        binary=True)
    # A sampling interval of 1e-320 s (subnormal): its rate 1/dx overflows to inf.
    record = pyuff.prepare_58(
        binary=1, func_type=1, rsp_node=1, rsp_dir=3, ref_node=0, ref_dir=0,
        data=np.arange(1.0, 9.0), x=1e-320 * np.arange(8), abscissa_spacing=1,
        abscissa_spec_data_type=17, ordinate_spec_data_type=13, orddenom_spec_data_type=0)
    pyuff.UFF(str(d / "subnormal.uff")).write_sets([record], mode="add")
    t = 1e-320 * np.arange(20)
    (d / "subnormal.csv").write_text("time,force,acc\n" + "\n".join(
        f"{a:.17g},{b:.17g},{c:.17g}" for a, b, c in zip(t, np.sin(t * 1e320),
                                                     np.cos(t * 1e320), strict=True)) + "\n")
    (d / "afile").write_text("")
    return d


TIME_CASES = [
    ("cli-frf-subnormal-uff-interval",
     Cli("frf", "{d}/subnormal.uff", "--out", "{d}/o.npz"),
     r"frf: error: TIME_FILE: .*subnormal\.uff'?: time record 0 \(1:\+Z\) has a sampling "
     r"interval \(abscissa increment\) of 1e-320 s, whose rate 1/dx lies beyond the float "
     r"range"),
    ("cli-frf-subnormal-csv-time",
     Cli("frf", "{d}/subnormal.csv", "--kind", "accelerance", "--excitation", "1", "--out",
         "{d}/o.npz"),
     r"frf: error: TIME_FILE: fs: .*subnormal\.csv' stores no sampling rate and its time "
     r"channel 0 \('time'\) is no time axis: its spacing of [0-9.e-]+ s puts the rate 1/dt "
     r"beyond the float range"),
    ("cli-frf-excitation-is-an-acceleration",
     Cli("frf", "{d}/typed.uff", "--excitation", "2:+Z", "--out", "{d}/o.npz"),
     r"frf: error: --excitation: .*typed\.uff: 2:\+Z names no force channel: 2:\+Z is "
     r"'acceleration' \(the file says so\).*name the force channel \(1:\+Z\)"),
    ("cli-frf-excitation-rings-like-a-response",
     Cli("frf", "{d}/rows.npy", "--excitation", "2", "--kind", "accelerance", "--out",
         "{d}/o.npz"),
     r"frf: error: --excitation: .*rows\.npy: channel 3:\+X does not look like a hammer's "
     r"force: it swings to -0\.\d\d of its peak"),
    ("cli-frf-out-inside-a-file",
     Cli("frf", "{d}/rows.npy", "--excitation", "1", "--kind", "accelerance", "--out",
         "{d}/afile/o.npz"),
     r"frf: error: --out: '.*afile' is a file, so '.*afile/o\.npz' cannot be made inside it"),
    ("cli-frf-excitation-is-the-time-row",
     Cli("frf", "{d}/rows.npy", "--excitation", "0", "--kind", "accelerance", "--out",
         "{d}/o.npz"),
     r"frf: error: --excitation: .*rows\.npy: index 0 is the file's time channel"),
    ("cli-frf-two-time-axes",
     Cli("frf", "{d}/two_times.npy", "--excitation", "1", "--kind", "accelerance", "--out",
         "{d}/o.npz"),
     r"frf: error: --time-channel: .*two_times\.npy.* has 2 channels that each look like a "
     r"time axis .*: 0, 3; name the time"),
    ("cli-frf-time-channel-out-of-range",
     Cli("frf", "{d}/rows.npy", "--time-channel", "7", "--excitation", "1", "--kind",
         "accelerance", "--out", "{d}/o.npz"),
     r"frf: error: --time-channel: .*index 7 is out of range; .* has 3 channels, 0\.\.2"),
    ("cli-frf-fs-disagrees-with-the-time-row",
     Cli("frf", "{d}/rows.npy", "--fs", "1000", "--excitation", "1", "--kind",
         "accelerance", "--out", "{d}/o.npz"),
     r"frf: error: TIME_FILE: fs: 1000 Hz differs from the 25600 Hz that .*rows\.npy"),
    ("cli-frf-stored-t0-against-the-time-row",
     Cli("frf", "{d}/two_clocks.npz", "--excitation", "1", "--kind", "accelerance", "--out",
         "{d}/o.npz"),
     r"frf: error: .*two_clocks\.npz' stores t0 5 s, but its time channel 0 .*starts at 0 s; "
     r"repair one of them"),
    ("cli-frf-empty-array-without-fs",
     Cli("frf", "{d}/no_samples.npy", "--out", "{d}/o.npz"),
     r"frf: error: .*no_samples\.npy' holds no samples \(an empty array: 0 channel\(s\) "
     r"of 5 sample\(s\)\)"),
    ("cli-frf-layout-for-uff",
     Cli("frf", "{d}/typed.uff", "--layout", "columns", "--out", "{d}/o.npz"),
     r"frf: error: --layout: .*typed\.uff: applies to \.npy, \.npz and \.csv files"),
]


@pytest.mark.parametrize(("call", "match"), [c[1:] for c in TIME_CASES],
                         ids=[c[0] for c in TIME_CASES])
def test_bad_time_input(call, match, time_files, capsys, monkeypatch):
    monkeypatch.delenv("SPECBASIS_MAX_BYTES", raising=False)
    rc = main([a.format(d=time_files) for a in call.argv])
    out = capsys.readouterr()
    assert rc == 2, (rc, out)
    message = out.err.splitlines()[-1]
    assert message.startswith("specbasis frf: error: ") and "Traceback" not in out.err
    import re

    assert re.search(match, message), message
    assert not (time_files / "o.npz").exists()


def test_bad_time_input_subnormal_tdms_interval(tmp_path):
    nptdms = pytest.importorskip("nptdms")
    path = tmp_path / "subnormal.tdms"
    with nptdms.TdmsWriter(str(path)) as writer:
        writer.write_segment([nptdms.ChannelObject("g", "force", np.arange(8.0),
                                                   properties={"wf_increment": 1e-320})])
    with pytest.raises(SpecbasisError, match=r"channel 'force' has wf_increment 1e-320 s, "
                                             r"whose rate 1/wf_increment lies beyond the "
                                             r"float range"):
        specbasis.read_time(path)
# --------------------------------------------------------------------------- variances (issue 24)
# Negative variances are judged relative to |H|^2 (round-off: down to -1e-12 |H|^2, read as
# 0); one of -1e-12 on FRFs of receptance size (|H| ~ 1e-5) passed an absolute 1e-9.
H_SMALL = 1e-5 * H / np.abs(H).max()


def _variance_files(d):
    labels = ["1:+X", "2:+X", "3:+X"]
    variance = (0.01 * np.abs(H_SMALL)) ** 2
    variance[12, 0, 1] = -1e-12
    np.savez(d / "negvar.npz", H=H_SMALL, omega=W, kind=np.array("receptance"),
             responses=np.array(labels), references=np.array(labels), variance=variance)
    write_matrix(d / "M.npy", M)
    write_matrix(d / "K.npy", K)


VARIANCE_CASES = [
    ("frfdata-variance-minus-1e-12",
     lambda: specbasis.FRFData(H_SMALL, W, variance=np.where(
         np.arange(H.size).reshape(H.shape) == 5, -1e-12, 0.0)),
     SpecbasisError, r"variance: 1 negative value\(s\) beyond round-off, first -1e-12 at "
                     r"index \(0, 1, 2\) where \|H\| is .* \(round-off allows down to -1e-12"),
    ("spectral-basis-variance-minus-1e-3-of-x2",
     lambda: specbasis.spectral_basis(X, variance=-1e-3 * np.abs(X) ** 2),
     SpecbasisError, r"variance: 360 negative value\(s\) beyond round-off, first .* at "
                     r"index \(0, 0\) where \|x\| is"),
    ("identify-variance-minus-1e-3-of-x2",
     lambda: identify_damping(DATA, M, K, variance=-1e-3 * np.abs(X) ** 2),
     SpecbasisError, r"variance: 360 negative value\(s\) beyond round-off, first .* at "
                     r"index \(0, 0\) where \|x\| is"),
    ("cli-basis-variance-minus-1e-12", Cli("basis", "{d}/negvar.npz"),
     CliFailed, r"basis: error: FRF_FILE: '.*negvar\.npz': variance: 1 negative value\(s\) "
                r"beyond round-off, first -1e-12 at index \(12, 0, 1\)"),
    ("cli-identify-variance-minus-1e-12",
     Cli("identify", "damping", "{d}/negvar.npz", "--mass", "{d}/M.npy", "--stiffness",
         "{d}/K.npy", "--out", "{d}/C_negvar.npy"),
     CliFailed, r"identify: error: FRF_FILE: '.*negvar\.npz': variance: 1 negative "
                r"value\(s\) beyond round-off"),
]


@pytest.fixture(scope="module")
def variance_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("bad_variances")
    _variance_files(d)
    return d


@pytest.mark.parametrize(("call", "error", "match"), [c[1:] for c in VARIANCE_CASES],
                         ids=[c[0] for c in VARIANCE_CASES])
def test_bad_variance(call, error, match, variance_files, capsys):
    with pytest.raises(error, match=match) as info:
        if isinstance(call, Cli):
            rc = main([a.format(d=variance_files) for a in call.argv])
            out = capsys.readouterr()
            assert rc == 2, (rc, out)
            assert out.err.count("\n") == 1, f"not a one-line message: {out.err!r}"
            raise CliFailed(out.err)
        call()
    if error is not CliFailed:
        assert isinstance(info.value, ValueError)


def test_round_off_negative_variances_are_read_as_zero(variance_files):
    variance = (0.01 * np.abs(H_SMALL)) ** 2
    variance[12, 0, 1] = -1e-13 * np.abs(H_SMALL[12, 0, 1]) ** 2
    frf = specbasis.FRFData(H_SMALL, W, variance=variance)
    assert frf.variance[12, 0, 1] == 0.0
    assert frf.variance[12, 0, 0] == variance[12, 0, 0]
    # The same tolerance for the variances given to the functions: round-off is 0.
    off = np.where(np.arange(X.size).reshape(X.shape) == 3, -1e-14 * np.abs(X) ** 2,
                   (0.01 * np.abs(X)) ** 2)
    with pytest.warns(specbasis.VarianceWarning, match="1 of 360 variances are zero"):
        assert specbasis.spectral_basis(X, variance=off).rank == 3
# --------------------------------------------------------------------------- spectra (spec23)
# Time recordings whose FRFs cannot be estimated as asked (issues 23 and 24): each refused
# by `specbasis frf` with exit 2 and one line naming the channels, files or option.

@pytest.fixture(scope="module")
def spectral_files(tmp_path_factory):
    from specbasis.io import write_time
    from specbasis.timedata import TimeData

    d = tmp_path_factory.mktemp("bad_spectra")
    rng = np.random.default_rng(23)
    n, fs = 8192, 1024.0
    f = np.fft.rfftfreq(1024, 1 / fs)
    spec = np.where((f >= 2) & (f <= 80), rng.standard_normal(f.size) + 1j, 0)
    force = np.tile(np.fft.irfft(spec, n=1024), n // 1024)
    response = np.convolve(force, [0.5, 0.3, 0.1])[:n] + 1e-3 * rng.standard_normal(n)
    labels, quantities = ["1:+Z", "2:+Z"], ["force", "acceleration"]
    write_time(d / "band.npz", TimeData(np.vstack([force, response]), fs, labels,
                                        quantities=quantities))
    # The same test sampled twice as fast: no repeat of the first.
    write_time(d / "band_2048.npz", TimeData(np.vstack([force, response]), 2 * fs, labels,
                                             quantities=quantities))
    # Force x 1e200, response x 1e-200: the FRF is ~1e-400, below the float range.
    write_time(d / "tiny_frf.npz", TimeData(np.vstack([1e200 * force, 1e-200 * response]), fs,
                                            labels, quantities=quantities))
    # Two shakers driven by one signal: coherent at every line.
    write_time(d / "coherent.npz", TimeData(np.vstack([force, -0.5 * force, response]), fs,
                                            ["1:+Z", "3:+Z", "2:+Z"],
                                            quantities=["force", "force", "acceleration"]))
    return d


SPECTRAL_CASES = [
    ("frf-below-float-range", ("{d}/tiny_frf.npz", "--segment", "1024", "--out",
                               "{d}/o1.npz"),
     r"frf: error: TIME_FILE '.*tiny_frf\.npz': the FRF of response 2:\+Z per force 1:\+Z is "
     r"below the float range"),
    ("frf-same-file-twice", ("{d}/band.npz", "{d}/band.npz", "--out", "{d}/o2.npz"),
     r"frf: error: TIME_FILE .*band\.npz: holds the same samples as TIME_FILE .*band\.npz; "
     r"repeated measurements must be independent runs"),
    ("frf-files-of-two-rates", ("{d}/band.npz", "{d}/band_2048.npz", "--out", "{d}/o6.npz"),
     r"frf: error: TIME_FILE: .*band_2048\.npz is sampled at 2048 Hz, .*band\.npz at 1024 Hz; "
     r"repeated measurements need one sampling rate"),
    ("frf-band-outside-the-excitation", ("{d}/band.npz", "--segment", "1024", "--band",
                                         "200:300", "--hz", "--out", "{d}/o3.npz"),
     r"frf: error: --excitation: '1:\+Z' carries no power at any line of 200-300 Hz"),
    ("frf-band-without-lines", ("{d}/band.npz", "--segment", "1024", "--band", "0.1:0.5",
                                "--hz", "--out", "{d}/o4.npz"),
     r"frf: error: --band 0\.1:0\.5 Hz: holds no line of the FRFs \(1-512 Hz"),
    ("frf-forces-coherent-everywhere", ("{d}/coherent.npz", "--segment", "1024", "--out",
                                        "{d}/o5.npz"),
     r"frf: error: --excitation: the references \['1:\+Z', '3:\+Z'\] are coherent with each "
     r"other at every excited line"),
]


@pytest.mark.parametrize(("argv", "match"), [c[1:] for c in SPECTRAL_CASES],
                         ids=[c[0] for c in SPECTRAL_CASES])
def test_bad_spectral_input(argv, match, spectral_files, capsys):
    import re

    rc = main(["frf", *(a.format(d=spectral_files) for a in argv)])
    out = capsys.readouterr()
    assert rc == 2 and out.out == "", out
    assert out.err.count("\n") == 1 and "Traceback" not in out.err, out.err
    assert re.search(match, out.err), out.err
