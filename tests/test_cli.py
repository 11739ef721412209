"""The command line, run as a user would."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from specbasis.cli import main


def test_demo_command_in_a_temp_folder_writes_its_files(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "specbasis.cli", "demo", "--out", "out", "--seed", "3"],
        cwd=tmp_path, capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert "dynamical rank           : 2" in proc.stdout
    out = tmp_path / "out"
    results = json.loads((out / "results.json").read_text())
    assert results["seed"] == 3 and results["dynamic_rank"] == 2
    for key in ("basis_residuals", "moore_penrose_max_error", "natural_frequencies_rad_s"):
        assert key in results
    assert (out / "fig2_mobilities.png").exists() and (out / "fig3_basis.png").exists()
    assert (out / "report.md").exists()


def test_bad_option_value_exits_2_with_a_message(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path), "--noise", "-0.1"]) == 2
    assert "level" in capsys.readouterr().err


def test_no_command_prints_help_and_exits_2(capsys):
    assert main([]) == 2
    assert "demo" in capsys.readouterr().out


def test_help_shows_examples(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    assert "examples:" in capsys.readouterr().out


@pytest.fixture()
def beam_files(tmp_path):
    from specbasis.examples import clamped_beam
    from specbasis.io import write_matrix

    beam = clamped_beam(40, sparse=True)
    write_matrix(tmp_path / "M.mtx", beam.M)
    write_matrix(tmp_path / "K.npz", beam.K)
    return tmp_path, beam


def test_condense_command_writes_the_reduced_model_and_prints_frequencies(beam_files, capsys):
    from specbasis import condense
    from specbasis.io.model import read_model

    folder, beam = beam_files
    out = folder / "reduced.npz"
    code = main(["condense", "--mass", str(folder / "M.mtx"), "--stiffness",
                 str(folder / "K.npz"), "--retain", "26,52,78", "--band", "0.7:86",
                 "--lines", "300", "--out", str(out)])
    assert code == 0
    text = capsys.readouterr().out
    assert "dynamical rank 3" in text and "modes of the full model at or below" in text
    model, info = read_model(out, with_info=True)
    assert model.retained == (26, 52, 78)
    # The file holds what the library computes for the same call.
    expected = condense(beam.M, beam.K, [26, 52, 78], np.linspace(0.7, 86, 300))
    np.testing.assert_allclose(model.M, expected.M, rtol=1e-12)
    np.testing.assert_allclose(model.K, expected.K, rtol=1e-12)
    assert info["modes_below_band_top"] == 3


def test_condense_command_reports_bad_arguments_with_exit_2(beam_files, capsys):
    folder, _ = beam_files
    base = ["condense", "--mass", str(folder / "M.mtx"), "--stiffness", str(folder / "K.npz")]
    assert main(base + ["--retain", "2,x", "--band", "1:10"]) == 2
    assert "--retain" in capsys.readouterr().err
    assert main(base + ["--retain", "2", "--band", "10:1"]) == 2
    assert "--band" in capsys.readouterr().err
    assert main(["condense", "--mass", str(folder / "none.mtx"), "--stiffness",
                 str(folder / "K.npz"), "--retain", "2", "--band", "1:10"]) == 2
    assert "none.mtx" in capsys.readouterr().err
