"""Every figure the command line writes, as matplotlib draws it.

Each command that writes figures runs on small files built here, whose coordinate
labels hold dollar signs (``$x^2$``, ``$\\frac{a$``). Every ``Figure.savefig`` the
command makes is captured, and while it draws, every ``Text`` and legend drawn is
recorded with the string matplotlib lays out (``Text._preprocess_math``: the same
call ``Text.draw`` makes, which tells mathtext from literal text) and its extent on the
canvas. Then, for every figure:

- matplotlib's own tick labels and offset texts are mathtext (``10^{1}`` drawn as a
  power), never their ``$\\mathdefault{...}$`` source drawn as characters;
- the users' labels are literal: a drawn ``$`` comes from a label of the files only,
  and those labels are drawn (somewhere in the command's figures) as the very
  characters of the file;
- every text and legend lies on the canvas (within a pixel of its edge: extents are
  rounded to whole pixels).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.legend import Legend
from matplotlib.text import Text

from specbasis.cli import main
from specbasis.examples import chain
from specbasis.io import FRFData, write_frf, write_matrix, write_time
from specbasis.io.model import read_model_labels
from specbasis.system import System
from specbasis.timedata import TimeData

SQUARE = "$x^2$"            # mathtext would draw a superscript
BROKEN = r"$\frac{a$"       # mathtext raised at drawing: every plot failed
PLANTED = (BROKEN, SQUARE)  # longest first: BROKEN holds no SQUARE, nor the reverse
LABELS = ["1:+Z", "2:+Z", SQUARE, BROKEN]
REFERENCES = [LABELS[0], LABELS[3]]
TOLERANCE = 1.0  # pixels: window extents are rounded to whole pixels by Agg


def _system() -> System:
    """A 3-mass chain (coordinates 0-2) and a decoupled mass (3): its cross FRFs are 0."""
    c = chain([1.0, 0.8, 0.6], [900.0, 700.0, 500.0], viscous=[0.4, 0.3, 0.6])
    M, K, C = np.zeros((4, 4)), np.zeros((4, 4)), np.zeros((4, 4))
    M[:3, :3], K[:3, :3], C[:3, :3] = c.M, c.K, c.C
    M[3, 3], K[3, 3], C[3, 3] = 0.5, 800.0, 0.3
    return System(M, K, C=C)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("render")
    system = _system()
    # 160 lines over the four modes (about 2.3-8 Hz), 1 % multiplicative noise and an
    # absolute floor: the decoupled mass's cross FRFs are that floor alone, noise only.
    omega = np.linspace(3.0, 80.0, 160)
    H = system.frf(omega)[:, :, [0, 3]]
    rng = np.random.default_rng(3)

    def noise(scale):
        return scale * (rng.standard_normal(H.shape) + 1j * rng.standard_normal(H.shape))

    H = H * (1 + noise(0.01)) + noise(1e-4 * np.abs(H).max())
    out = {"dir": d, "frf": write_frf(d / "frf.npz",
                                      FRFData(H, omega, "receptance", LABELS, REFERENCES))}
    for name, A in (("M", system.M), ("K", system.K), ("C", system.C)):
        out[name] = write_matrix(d / f"{name}.npz", A, labels=LABELS)
    out["model"] = d / "reduced.npz"
    assert main(["condense", "--mass", str(out["M"]), "--stiffness", str(out["K"]),
                 "--retain", "0,2,3", "--band", "3:80", "--lines", "100", "--out",
                 str(out["model"]), "--quiet"]) == 0
    return out


@dataclass
class Drawing:
    """What one ``savefig`` drew: ``(string laid out, is mathtext, extent)`` per text."""

    width: float
    height: float
    texts: list = field(default_factory=list)
    legends: list = field(default_factory=list)

    def outside(self, bbox) -> bool:
        return (bbox.x0 < -TOLERANCE or bbox.y0 < -TOLERANCE
                or bbox.x1 > self.width + TOLERANCE or bbox.y1 > self.height + TOLERANCE)


@pytest.fixture
def drawn(monkeypatch):
    """The drawings of every ``Figure.savefig`` made while the test runs."""
    drawings: list[Drawing] = []
    savefig, text_draw, legend_draw = Figure.savefig, Text.draw, Legend.draw

    def recording_savefig(self, *args, **kwargs):
        drawings.append(Drawing(0.0, 0.0))
        return savefig(self, *args, **kwargs)

    def recording_text_draw(self, renderer):
        text_draw(self, renderer)
        if drawings and self.get_visible() and self.get_text().strip():
            d = drawings[-1]
            d.width, d.height = renderer.width, renderer.height
            s, math = self._preprocess_math(self.get_text())
            d.texts.append((s, bool(math), self.get_window_extent(renderer)))

    def recording_legend_draw(self, renderer):
        legend_draw(self, renderer)
        if drawings and self.get_visible():
            drawings[-1].legends.append(self.get_window_extent(renderer))

    monkeypatch.setattr(Figure, "savefig", recording_savefig)
    monkeypatch.setattr(Text, "draw", recording_text_draw)
    monkeypatch.setattr(Legend, "draw", recording_legend_draw)
    return drawings


def run(capsys, *argv, as_json=True):
    rc = main([str(a) for a in argv] + (["--json"] if as_json else []))
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    return json.loads(cap.out) if as_json else cap.out


def check(drawings: list[Drawing], planted=PLANTED) -> list[str]:
    """Every drawn text's string and extent judged; returns the literal strings drawn."""
    assert drawings, "no figure was saved"
    literal = []
    for k, d in enumerate(drawings):
        assert d.texts, f"figure {k} drew no text"
        for s, math, bbox in d.texts:
            where = f"figure {k}: {s!r}"
            if math:
                # Only matplotlib's formatters write mathtext here (10^{1}, x10^{3}).
                assert r"\mathdefault" in s and not any(p in s for p in planted), where
            else:
                rest = s
                for p in planted:
                    rest = rest.replace(p, "")
                assert r"\mathdefault" not in s and "$" not in rest, where
                literal.append(s)
            assert not d.outside(bbox), f"{where} at {bbox.extents} is off the canvas " \
                                        f"{d.width:.0f} x {d.height:.0f}"
        for bbox in d.legends:
            assert not d.outside(bbox), f"figure {k}: a legend at {bbox.extents} is off " \
                                        f"the canvas {d.width:.0f} x {d.height:.0f}"
    return literal


def assert_labels_drawn(literal: list[str], labels=PLANTED) -> None:
    for label in labels:
        assert any(label in s for s in literal), f"{label!r} is not drawn literally"


def test_demo_draws_its_log_axes_as_powers_of_ten(drawn, capsys, tmp_path):
    run(capsys, "demo", "--out", tmp_path / "demo", "--report", tmp_path / "demo.html")
    # Fig. 2, Fig. 3, and the report's residuals, Fig. 2, Fig. 3, overlay and K + iD.
    assert len(drawn) == 7
    check(drawn)
    maths = [s for d in drawn for s, math, _ in d.texts if math]
    assert any(r"\mathdefault{10^{" in s for s in maths)


def test_basis_figures_draw_the_labels_of_the_file(files, drawn, capsys, tmp_path):
    run(capsys, "basis", files["frf"], "--plot", tmp_path / "b.png", "--residual-plot",
        tmp_path / "r.png", "--report", tmp_path / "b.html")
    assert len(drawn) == 5  # basis, residuals; in the report residuals, basis, FRFs
    literal = check(drawn)
    assert_labels_drawn(literal)
    # The decoupled mass's basis function is seen by the second reference alone: it is
    # drawn there, and its panel says so (in the first load case it is zero).
    assert any(s.startswith("basis 4") and f"100% in {BROKEN}" in s for s in literal)


def test_identify_report_draws_the_labels_of_the_file(files, drawn, capsys, tmp_path):
    run(capsys, "identify", "damping", files["frf"], "--mass", files["M"], "--stiffness",
        files["K"], "--no-refine", "--out", tmp_path / "C.npz", "--report",
        tmp_path / "i.html")
    assert len(drawn) == 3  # residuals, the matrix's heat map, the overlay
    assert_labels_drawn(check(drawn))


# The decoupled mass (coordinate 3) and the chain (0-2) do not see each other's force:
# these cross FRFs are the noise floor alone.
NOISE_ONLY = [f"{LABELS[i]} / {BROKEN}" for i in range(3)] + [f"{BROKEN} / {LABELS[0]}"]


def overlay_titles(drawings: list[Drawing]) -> list[str]:
    """The panel titles of the overlays drawn: ``response / reference  err x %``."""
    return [s for d in drawings for s, _, _ in d.texts if " err " in s]


def test_validate_figures_leave_noise_only_frfs_out_and_say_so(files, drawn, capsys,
                                                              tmp_path):
    model = ["--mass", files["M"], "--stiffness", files["K"], "--damping", files["C"]]
    # The FRFs basis names noise only, by the same judgement.
    assert sorted(run(capsys, "basis", files["frf"])["noise_only"]) == sorted(NOISE_ONLY)
    r = run(capsys, "validate", files["frf"], *model, "--plot", tmp_path / "v.png",
            "--report", tmp_path / "v.html")
    assert len(drawn) == 2  # the overlay, saved and in the report
    assert_labels_drawn(check(drawn))
    assert sorted(r["noise_only"]) == sorted(NOISE_ONLY)
    assert [row["noise_only"] for row in r["per_frf"]] == [
        f"{row['response']} / {row['reference']}" in NOISE_ONLY for row in r["per_frf"]]
    assert r["overlays_include_noise_only"] is False
    titles = overlay_titles(drawn[:1])
    assert len(titles) == 8 - 4
    assert not any(t.startswith(label + "  ") for t in titles for label in NOISE_ONLY)
    headings = [s for s, _, _ in drawn[0].texts if "noise-only" in s]
    assert headings and "4 noise-only FRFs left out" in headings[0]
    page = (tmp_path / "v.html").read_text(encoding="utf-8")
    assert "4 noise-only FRFs left out of the overlays (--all-frfs draws them)" in page
    text = run(capsys, "validate", files["frf"], *model, as_json=False)
    assert "noise-only FRFs (left out of the overlays; --all-frfs draws them): " in text
    assert all(label in text for label in NOISE_ONLY)

    drawn.clear()
    r = run(capsys, "validate", files["frf"], *model, "--all-frfs", "--plot",
            tmp_path / "all.png")
    assert r["overlays_include_noise_only"] is True
    check(drawn)
    assert len(overlay_titles(drawn)) == 8
    assert not any("noise-only" in s for d in drawn for s, _, _ in d.texts)


def test_condense_report_draws_the_labels_of_the_matrices(files, drawn, capsys, tmp_path):
    run(capsys, "condense", "--mass", files["M"], "--stiffness", files["K"], "--retain",
        "0,2,3", "--band", "3:80", "--lines", "60", "--out", tmp_path / "r.npz",
        "--report", tmp_path / "c.html")
    assert len(drawn) == 3  # M_R and K_R heat maps, the overlay
    assert_labels_drawn(check(drawn))


def test_predict_figures_draw_the_labels_of_the_model(files, drawn, capsys, tmp_path):
    r = run(capsys, "predict", "--model", files["model"], "--add-mass", "0:0.1", "--band",
            "3:80", "--lines", "60", "--plot", tmp_path / "p.png", "--report",
            tmp_path / "p.html", "--save-model", tmp_path / "modified.npz")
    assert len(drawn) == 2  # the overlay, saved and in the report
    assert r["coordinate_labels"] == [LABELS[0], SQUARE, BROKEN]
    # The plot's names once replaced the model's labels that --save-model writes.
    assert read_model_labels(tmp_path / "modified.npz") == [LABELS[0], SQUARE, BROKEN]
    # The model's coordinates 0, 2 and 3 are 1:+Z, $x^2$ and $\frac{a$.
    literal = check(drawn)
    assert_labels_drawn(literal)
    assert any("point mass 0.1 at coordinate 0 (1:+Z)" in s.replace("\n", " ")
               for s in literal)


def test_frf_figures_draw_the_channel_names(drawn, capsys, tmp_path):
    # A hammer test of the chain's first mass: one period holds 4 hits of 1 s each.
    fs, n = 256.0, 1024
    force = np.zeros(n)
    for k in range(4):
        force[k * 256 + 13:k * 256 + 17] = 100.0 * np.sin(np.pi * (np.arange(4) + 0.3) / 4.1)
    omega = 2 * np.pi * np.fft.rfftfreq(n, 1 / fs)
    H = -(omega**2)[:, None] * _system().frf(omega)[:, :3, 0]
    acc = np.fft.irfft(H * np.fft.rfft(force)[:, None], n=n, axis=0).T
    labels = ["100:+Z", "1:+Z", SQUARE, BROKEN]
    path = write_time(tmp_path / "hammer.npz", TimeData(
        np.vstack([force, acc]), fs, labels,
        quantities=["force", "acceleration", "acceleration", "acceleration"]))
    run(capsys, "frf", path, "--impacts", "--out", tmp_path / "frf.npz", "--plot",
        tmp_path / "f.png", "--report", tmp_path / "f.html")
    assert len(drawn) == 3  # FRFs and coherence, saved and in the report; the force
    assert_labels_drawn(check(drawn))


def test_figures_of_many_long_labels_keep_every_text_on_the_canvas(drawn, capsys, tmp_path):
    # 12 coordinates, two references, names of up to 61 characters (dollars in some).
    R = 12
    system = chain(list(np.linspace(1.0, 0.5, R)), list(np.linspace(2000.0, 800.0, R)),
                   viscous=[0.5] * R)
    labels = [f"upper-flange-accelerometer-{k:04d}$:+Z" if k % 3 == 0 else f"{k}:+Z"
              for k in range(R)]
    labels[1] = "x" * 58 + ":+Z"
    omega = np.linspace(3.0, 120.0, 160)
    H = system.frf(omega)[:, :, [0, 7]]
    H = H * (1 + 0.01 * np.random.default_rng(1).standard_normal(H.shape))
    frf = write_frf(tmp_path / "frf.npz",
                    FRFData(H, omega, "receptance", labels, [labels[0], labels[7]]))
    M, K, C = (write_matrix(tmp_path / f"{n}.npz", A, labels=labels)
               for n, A in (("M", system.M), ("K", system.K), ("C", system.C)))
    run(capsys, "basis", frf, "--plot", tmp_path / "b.png", "--residual-plot",
        tmp_path / "r.png")
    run(capsys, "validate", frf, "--mass", M, "--stiffness", K, "--damping", C, "--plot",
        tmp_path / "v.png", "--max-plots", "9")
    assert len(drawn) == 2 + 1
    # Names are cut in the middle to fit; the only dollar of theirs is before ":+Z".
    literal = check(drawn, planted=("$:+Z",))
    assert any("upper-flange-accelerometer-0003$:+Z" in s for s in literal)


LONG = "an-extremely-long-sensor-name-on-the-upper-flange-of-the-wing-0042$:+Z"
TITLE = "Validation of the WING-BOX-7 MODEL AGAINST THE GROUND VIBRATION TEST, RUN 12, " * 3


@pytest.mark.parametrize("which", ["residuals", "overlay", "frfs", "matrix", "prediction",
                                   "impacts"])
def test_plots_of_long_names_and_titles_keep_every_text_on_the_canvas(drawn, tmp_path,
                                                                      which):
    from specbasis import spectral_basis
    from specbasis.plots import (
        plot_frf_overlay,
        plot_frfs,
        plot_impacts,
        plot_matrix,
        plot_prediction,
        plot_residuals,
        save_figure,
    )

    w = np.linspace(1.0, 10.0, 60)
    Y = np.array([1 / (k + 1.5 - w**2 / 4 + 0.05j * w) for k in range(12)])
    names = [f"{LONG}{k}" for k in range(40)]
    fig = {
        "residuals": lambda: plot_residuals(
            spectral_basis(np.random.default_rng(0).standard_normal((40, 80)) + 0j, noise=0.01),
            labels=names, title=TITLE),
        "overlay": lambda: plot_frf_overlay(w, Y[:1], Y[:1], [f"{LONG} / {LONG}"], errors=[0.5],
                                            title=TITLE),
        "frfs": lambda: plot_frfs(w, Y, names[:12], title=TITLE),
        "matrix": lambda: plot_matrix(np.eye(16) + 0.1j, labels=names[:16], title=TITLE),
        "prediction": lambda: plot_prediction(w, Y[:6], Y[:6], names[:6], title=TITLE),
        "impacts": lambda: plot_impacts(w, w, [2.0], 0.1, 1.0, label=LONG, title=TITLE),
    }[which]()
    save_figure(fig, tmp_path / "f.png", dpi=110)
    # Long names are cut in the middle; the only dollar of theirs is before ":+Z".
    check(drawn, planted=("$:+Z",))
