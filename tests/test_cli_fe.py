"""FE matrix files on the command line: ``--stiffness model.pch:KAAX`` and its kin.

A labelled DMIG model is matched to the FRF responses by label, as labelled ``.npz``
files are; ``FILE:NAME`` picks one matrix of a file holding several, and is split
only where the part before the colon is a matrix file (Windows drive letters and
file names holding a colon stay whole).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from specbasis.cli import main
from specbasis.cli.common import matrix_path
from specbasis.errors import SpecbasisError
from specbasis.examples import chain
from specbasis.io import FRFData, read_matrix, write_frf
from specbasis.io.nastran import write_dmig

LABELS = ["1:+Z", "2:+Z", "3:+Z", "4:+Z"]
OMEGA = np.linspace(2.0, 300.0, 1200)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli_fe")
    system = chain([1.0, 0.8, 0.6, 0.5], [900.0, 700.0, 500.0, 300.0],
                   viscous=[0.4, 0.3, 0.6, 0.2])
    H = -(OMEGA**2)[:, None, None] * system.frf(OMEGA)
    frf = write_frf(d / "test.uff", FRFData(H, OMEGA, "accelerance", LABELS, LABELS),
                    binary=True)
    # One punch file with K and M, coordinates in another order than the FRFs':
    # matched by label, as Nastran users hand them over.
    perm = [2, 0, 3, 1]
    labels = [LABELS[i] for i in perm]
    text = ""
    for name, A in (("KAAX", system.K), ("MAAX", system.M)):
        text += write_dmig(d / f"{name}.pch", A[np.ix_(perm, perm)], name=name,
                           labels=labels).read_text()
    (d / "model.pch").write_text(text)
    return {"dir": d, "frf": frf, "system": system, "model": d / "model.pch"}


def run(capsys, *argv):
    rc = main([str(a) for a in argv])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def test_matrix_path_splits_only_at_a_matrix_file(tmp_path):
    assert matrix_path("model.pch:KAAX") == (Path("model.pch"), "KAAX")
    assert matrix_path(r"C:\models\K.mtx") == (Path(r"C:\models\K.mtx"), None)
    assert matrix_path(r"C:\models\model.pch:KAAX") == (Path(r"C:\models\model.pch"), "KAAX")
    assert matrix_path("K.mtx") == (Path("K.mtx"), None)
    assert matrix_path("run:3/K.npz") == (Path("run:3/K.npz"), None)
    odd = tmp_path / "K:v2.npz"  # an existing file whose name holds a colon
    odd.write_bytes(b"")
    assert matrix_path(str(odd)) == (odd, None)
    no_suffix = tmp_path / "stiffness"  # an existing file without a suffix, then :NAME
    no_suffix.write_bytes(b"")
    assert matrix_path(f"{no_suffix}:K") == (no_suffix, "K")
    with pytest.raises(SpecbasisError, match="no matrix name after ':'"):
        matrix_path("model.pch:")


def test_identify_with_a_dmig_model_file_name_matched_by_label(files, capsys):
    out = files["dir"] / "C.npz"
    rc, stdout, err = run(capsys, "identify", "damping", files["frf"], "--mass",
                          f"{files['model']}:MAAX", "--stiffness", f"{files['model']}:kaax",
                          "--out", out, "--weighting", "none", "--json")
    assert rc == 0, err
    r = json.loads(stdout)
    C_true = files["system"].C
    # DMIG keeps 10-11 digits of K and M; C follows to about that.
    np.testing.assert_allclose(r["matrix"], C_true, atol=1e-7 * np.abs(C_true).max())
    assert r["labels"] == LABELS
    np.testing.assert_allclose(read_matrix(out), C_true, atol=1e-7 * np.abs(C_true).max())


def test_a_file_of_several_matrices_without_name_says_how_to_pick(files, capsys):
    rc, _, err = run(capsys, "identify", "damping", files["frf"], "--mass",
                     f"{files['model']}:MAAX", "--stiffness", files["model"],
                     "--out", files["dir"] / "C2.npz")
    assert rc == 2
    assert "--stiffness:" in err and "2 DMIG names ('KAAX', 'MAAX')" in err
    assert f"pick one as {files['model']}:NAME" in err


def test_an_unknown_name_is_refused_naming_those_there(files, capsys):
    rc, _, err = run(capsys, "identify", "damping", files["frf"], "--mass",
                     f"{files['model']}:MAAX", "--stiffness", f"{files['model']}:KGG",
                     "--out", files["dir"] / "C3.npz")
    assert rc == 2 and "no DMIG name 'KGG'" in err and "'KAAX', 'MAAX'" in err


def test_output_may_not_overwrite_the_file_named_with_a_matrix(files, capsys):
    # A FILE:NAME input is still an input file: no output may be written over it.
    npz = files["dir"] / "both.npz"
    np.savez(npz, K=files["system"].K, M=files["system"].M, labels=np.array(LABELS))
    rc, _, err = run(capsys, "identify", "damping", files["frf"], "--mass", f"{npz}:M",
                     "--stiffness", f"{npz}:K", "--out", npz)
    assert rc == 2 and "is the --mass input file" in err


def test_validate_with_a_dmig_model(files, capsys):
    C = files["system"].C
    write_dmig(files["dir"] / "C.pch", C, name="C", labels=LABELS)
    rc, stdout, err = run(capsys, "validate", files["frf"], "--mass", f"{files['model']}:MAAX",
                          "--stiffness", f"{files['model']}:KAAX", "--damping",
                          files["dir"] / "C.pch", "--json")
    assert rc == 0, err
    assert json.loads(stdout)["overall_error"] < 1e-8


def test_condense_with_a_dmig_model(files, capsys):
    rc, stdout, err = run(capsys, "condense", "--mass", f"{files['model']}:MAAX",
                          "--stiffness", f"{files['model']}:KAAX", "--retain", "1:+Z,4:+Z",
                          "--band", "1:60", "--lines", "50", "--out",
                          files["dir"] / "r.npz", "--json")
    assert rc == 0, err
    assert json.loads(stdout)["retained_labels"] == ["1:+Z", "4:+Z"]
