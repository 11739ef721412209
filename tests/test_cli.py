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
    assert "--noise" in capsys.readouterr().err


def test_no_command_prints_help_and_exits_2(capsys):
    assert main([]) == 2
    assert "demo" in capsys.readouterr().out


def test_help_shows_examples(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    assert "examples:" in capsys.readouterr().out


def test_a_run_parses_its_command_as_the_whole_parser_does(capsys):
    # main builds only the parser of the command it runs; the whole one is the truth.
    from specbasis.cli import build_parser

    runs = {"frf": ["frf", "a.npy", "b.npy", "--excitation", "1", "--out", "f.npz", "-q"],
            "basis": ["--debug", "basis", "test.uff", "--band", "20:400", "--hz"],
            "identify": ["identify", "damping", "t.uff", "--mass", "M.mtx", "--stiffness",
                         "K.mtx", "--out", "C.mtx"]}
    for command, argv in runs.items():
        whole = build_parser().parse_args(argv)
        alone = build_parser(command).parse_args(argv)
        assert {k: v for k, v in vars(alone).items() if k != "func"} == \
            {k: v for k, v in vars(whole).items() if k != "func"}
        assert alone.func is whole.func
    helps = []
    for parser in (build_parser(), build_parser("frf")):
        with pytest.raises(SystemExit):
            parser.parse_args(["frf", "--help"])
        helps.append(capsys.readouterr().out)
    assert helps[0] == helps[1] and "--time-channel" in helps[0]
    # Help before the command, or an unknown one, is the whole parser's: every command.
    with pytest.raises(SystemExit):
        main(["--help", "frf"])
    assert "condense" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["frff"])
    assert "choose from" in capsys.readouterr().err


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
    assert "modes of the full model at or below" in text
    model, info = read_model(out, with_info=True)
    assert model.retained == (26, 52, 78)
    # The default is method="auto": the file holds what the library computes for it, and
    # the command says which method it picked and every method's band FRF error.
    expected = condense(beam.M, beam.K, [26, 52, 78], np.linspace(0.7, 86, 300),
                        method="auto", full_output=True)
    np.testing.assert_allclose(model.M, expected.model.M, rtol=1e-12)
    np.testing.assert_allclose(model.K, expected.model.K, rtol=1e-12)
    assert info["modes_below_band_top"] == 3 and info["method"] == expected.method
    assert f"picked {expected.method!r}: the least band FRF error" in text
    assert "band FRF error by method: " + expected.method in text
    for name in expected.skipped_methods or {}:  # iterated IRS, here: SEREP keeps its limit
        assert f"{name}: not run" in text
    # The spectral method, named, prints its basis diagnostics.
    assert main(["condense", "--mass", str(folder / "M.mtx"), "--stiffness",
                 str(folder / "K.npz"), "--retain", "26,52,78", "--band", "0.7:86",
                 "--lines", "300", "--out", str(out), "--method", "spectral"]) == 0
    text = capsys.readouterr().out
    assert "dynamical rank 3" in text and "picked" not in text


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


# --------------------------------------------------------------------------- predict


@pytest.fixture()
def reduced_model(tmp_path):
    from specbasis import condense
    from specbasis.examples import clamped_beam
    from specbasis.io.model import write_model

    beam = clamped_beam(20)
    retained = [8, 18, 28, 38]
    reduced = condense(beam.M, beam.K, retained, np.linspace(1.0, 150.0, 200))
    path = write_model(tmp_path / "reduced.npz", reduced)
    return tmp_path, path, reduced


def test_predict_command_writes_report_plot_and_frfs(reduced_model, capsys):
    from specbasis.io.model import read_model
    from specbasis.modify import Modification, predict_modification

    folder, path, reduced = reduced_model
    code = main(["predict", "--model", str(path), "--add-mass", "38:0.1",
                 "--add-spring", "18-38:30", "--ground-spring", "28:100",
                 "--add-damper", "8-38:0.05", "--band", "1:150", "--lines", "300",
                 "--report", str(folder / "out.html"), "--plot", str(folder / "out.png"),
                 "--out", str(folder / "predicted.npz"),
                 "--save-model", str(folder / "modified.npz")])
    assert code == 0
    text = capsys.readouterr().out
    assert "point mass 0.1 at coordinate 38" in text and "before (rad/s)" in text
    page = (folder / "out.html").read_text()
    assert page.startswith("<!DOCTYPE html>") and "data:image/png;base64," in page
    assert (folder / "out.png").stat().st_size > 10_000
    mod = Modification(dM=[(38, 38, 0.1)], dK=[(18, 38, 30.0), (28, 28, 100.0)],
                       dC=[(8, 38, 0.05)])
    w = np.linspace(1.0, 150.0, 300)
    with np.load(folder / "predicted.npz") as f:
        np.testing.assert_allclose(f["omega"], w)
        assert f["coordinates"].tolist() == [8, 18, 28, 38]
        np.testing.assert_allclose(f["H_predicted"], predict_modification(reduced, mod, w),
                                   rtol=1e-12)
        np.testing.assert_allclose(f["H_original"], reduced.frf(w), rtol=1e-12)
        before, after = f["natural_frequencies_before"], f["natural_frequencies_after"]
    np.testing.assert_allclose(before, reduced.natural_frequencies())
    assert after[0] > before[0]  # the grounded spring stiffens the first mode
    new = read_model(folder / "modified.npz")
    assert new.retained == (8, 18, 28, 38) and new.C is not None


def test_predict_command_runs_as_a_user_would_in_a_temp_folder(reduced_model):
    folder, path, _ = reduced_model
    proc = subprocess.run(
        [sys.executable, "-m", "specbasis.cli", "predict", "--model", path.name,
         "--add-mass", "38:0.2", "--band", "1:20", "--hz", "--lines", "50",
         "--plot", "p.png"],
        cwd=folder, capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert "before (Hz)" in proc.stdout and (folder / "p.png").exists()


def test_predict_command_reports_bad_arguments_with_exit_2(reduced_model, capsys):
    folder, path, _ = reduced_model
    base = ["predict", "--model", str(path), "--band", "1:150"]
    assert main(base + ["--add-mass", "7:0.1"]) == 2
    assert "[7]" in capsys.readouterr().err  # not a retained coordinate
    assert main(base + ["--add-mass", "38:-1"]) == 2
    assert "--add-mass" in capsys.readouterr().err
    assert main(base + ["--add-spring", "18-x:3"]) == 2
    assert "--add-spring" in capsys.readouterr().err
    assert main(base) == 2
    assert "no modification" in capsys.readouterr().err
    assert main(["predict", "--model", str(folder / "none.npz"), "--band", "1:10",
                 "--add-mass", "8:1"]) == 2
    assert "none.npz" in capsys.readouterr().err
    assert main(base + ["--add-mass", "8:1", "--out", str(folder / "x.txt")]) == 2
    assert "--out" in capsys.readouterr().err
    assert not (folder / "x.txt").exists()


def test_out_never_overwrites_an_input(beam_files, capsys):
    folder, _ = beam_files
    before = (folder / "K.npz").read_bytes()
    code = main(["condense", "--mass", str(folder / "M.mtx"), "--stiffness",
                 str(folder / "K.npz"), "--retain", "26,52", "--band", "1:30",
                 "--out", str(folder / "K.npz")])
    assert code == 2
    assert "inputs are never overwritten" in capsys.readouterr().err
    assert (folder / "K.npz").read_bytes() == before


def test_debug_shows_the_traceback(beam_files):
    from specbasis import SpecbasisError

    folder, _ = beam_files
    with pytest.raises(SpecbasisError, match="--retain"):
        main(["--debug", "condense", "--mass", str(folder / "M.mtx"), "--stiffness",
              str(folder / "K.npz"), "--retain", "x", "--band", "1:30"])


def test_condense_without_out_keeps_an_existing_default_model(beam_files, capsys, monkeypatch):
    from specbasis.io.model import read_model

    folder, _ = beam_files
    work = folder / "cwd"
    work.mkdir()
    monkeypatch.chdir(work)
    argv = ["condense", "--mass", str(folder / "M.mtx"), "--stiffness", str(folder / "K.npz"),
            "--retain", "26,52,78", "--band", "0.7:86", "--lines", "50"]
    assert main(argv) == 0 and (work / "reduced.npz").exists()
    first = (work / "reduced.npz").read_bytes()
    capsys.readouterr()
    # A second run would replace the first result unasked: refused, the file untouched.
    assert main([*argv[:-2], "--lines", "60"]) == 2
    assert "--force" in capsys.readouterr().err
    assert (work / "reduced.npz").read_bytes() == first
    assert main([*argv[:-2], "--lines", "60", "--force"]) == 0
    assert read_model(work / "reduced.npz").retained == (26, 52, 78)
    assert (work / "reduced.npz").read_bytes() != first


def test_warnings_no_command_collects_are_one_line_each_and_said_once(tmp_path, capsys):
    # A label matplotlib's font cannot draw warns from the plot and from the report; the
    # warning is the command's, not a source line of a library.
    import specbasis
    from specbasis.examples import random_system

    w = np.linspace(0.3, 6.0, 120)
    labels = ["1:+X", "rocket \N{ROCKET}", "x" * 3000]
    H = random_system(3, rng=0, damping="viscous").frf(w)
    path = specbasis.write_frf(tmp_path / "f.npz", specbasis.FRFData(H, w, "receptance",
                                                                     labels, labels))
    assert main(["basis", str(path), "--plot", str(tmp_path / "b.png"),
                 "--report", str(tmp_path / "r.html")]) == 0
    err = capsys.readouterr().err
    assert err.count("Glyph 128640") == 1, err
    assert ".py:" not in err and "constrained_layout" not in err, err
