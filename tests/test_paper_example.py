"""The paper's numerical example, claim by claim (Fabunmi 1988, Figs. 2 and 3)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from specbasis.paper_example import run_paper_example
from specbasis.report import write_paper_example


@pytest.fixture(scope="module")
def example():
    return run_paper_example(seed=0)


def test_band_holds_exactly_two_of_three_resonances(example):
    assert example.resonances_in_band == 2
    np.testing.assert_allclose(example.natural_frequencies, [0.616, 1.603, 6.407], atol=1e-3)


def test_the_six_mobilities_are_the_distinct_receptances(example):
    # Y_ij in the paper's order, noise-free rows equal the FRF of the model.
    H = example.system.frf(example.omega)
    expected = np.array([H[:, i, j] for i, j in [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)]])
    np.testing.assert_allclose(example.Y_exact, expected, rtol=1e-14)
    assert example.labels == ["Y11", "Y22", "Y33", "Y12", "Y13", "Y23"]
    # The noise of add_noise is bounded: |Y/Y_exact - 1| <= 0.05·sqrt(2).
    assert np.abs(example.Y / example.Y_exact - 1).max() <= 0.05 * np.sqrt(2) + 1e-12


def test_fig3_only_first_two_basis_functions_are_dynamical(example):
    assert example.basis.rank == 2
    assert example.basis.dynamical.tolist() == [True, True, False, False, False, False]
    assert example.basis_given_noise.rank == 2


def test_numerical_rank_is_full_though_dynamical_rank_is_two(example):
    assert np.linalg.matrix_rank(example.Y) == 6


def test_noise_free_mobilities_have_rank_three(example):
    # Without noise the third mode's quasi-static residual (about 5e-4) is visible.
    assert example.basis_exact.rank == 3
    assert 1e-4 < example.basis_exact.residuals[2] < 1e-3


def test_summary_matches_the_computed_basis(example):
    s = example.summary()
    assert s["dynamic_rank"] == example.basis.rank
    np.testing.assert_allclose(s["basis_residuals"], example.basis.residuals)
    assert s["moore_penrose_max_error"] < 1e-12
    assert s["identification"]["paper_band"]["non_unique_warning"] is True


def test_demo_outputs_written(tmp_path, example):
    results = write_paper_example(example, tmp_path / "out")
    out = tmp_path / "out"
    for name in ("fig2_mobilities.png", "fig3_basis.png", "results.json", "report.md"):
        assert (out / name).stat().st_size > 0
    assert (out / "fig2_mobilities.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    on_disk = json.loads((out / "results.json").read_text())
    assert on_disk["dynamic_rank"] == 2 == results["dynamic_rank"]
    assert len(on_disk["basis_residuals"]) == 6
    report = (out / "report.md").read_text()
    assert "only the first two" in report and "fig3_basis.png" in report
    # Atomic writes leave no temporary files behind.
    assert sorted(p.name for p in out.iterdir()) == [
        "fig2_mobilities.png", "fig3_basis.png", "report.md", "results.json"
    ]
