"""The command line, run as a user would."""

from __future__ import annotations

import json
import subprocess
import sys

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
