"""The HTML report renders in a real browser: headless Chromium screenshots it.

Checks that the page a user opens is not blank, that the embedded figure
decodes and shows (its bars' colour appears on screen), and, through
``--dump-dom``, that the title is in the rendered document and every image
has a non-zero natural width. Skipped where Chromium is not installed.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess

import numpy as np
import pytest
from matplotlib.image import imread

from specbasis import add_noise, spectral_basis
from specbasis.examples import FABUNMI_PAIRS, fabunmi_1988, fabunmi_1988_omega
from specbasis.html_report import HtmlReport
from specbasis.plots import plot_residuals

#: Seconds Chromium may take: it can be slow to start on a loaded 2-core machine.
TIMEOUT = 60
WIDTH, HEIGHT = 1200, 1600
TITLE = "Spectral basis of the paper's example"
TAB_BLUE = np.array([0x1F, 0x77, 0xB4]) / 255  # the dynamical bars of plot_residuals


def find_chromium() -> str | None:
    """Path of a Chromium executable on PATH, or None."""
    for name in ("chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    return None


@pytest.fixture(scope="module")
def chromium():
    path = find_chromium()
    if path is None:
        pytest.skip("chromium not found: install the Debian package 'chromium' "
                    "(make test does this when run as root with apt-get)")
    return path


def run_chromium(chromium, profile, *args):
    """Run headless Chromium with a fresh profile and no network services."""
    command = [
        chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
        "--no-first-run", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", f"--user-data-dir={profile}", "--hide-scrollbars",
        f"--window-size={WIDTH},{HEIGHT}", *args,
    ]
    # Its own session, so that on a timeout the whole process group (Chromium
    # forks zygote and utility processes) is ended, not just the launcher.
    with subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                          start_new_session=True) as proc:
        try:
            out, err = proc.communicate(timeout=TIMEOUT)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
            pytest.fail(f"chromium did not finish within {TIMEOUT} s: {' '.join(args)}")
    return subprocess.CompletedProcess(command, proc.returncode, out, err)


@pytest.fixture(scope="module")
def report_path(tmp_path_factory):
    omega = fabunmi_1988_omega()
    H = fabunmi_1988().frf(omega)
    Y = np.array([H[:, i, j] for i, j in FABUNMI_PAIRS])
    basis = spectral_basis(add_noise(Y, 0.05, np.random.default_rng(5)), noise=0.05)
    labels = [f"Y{i + 1}{j + 1}" for i, j in FABUNMI_PAIRS]
    report = (
        HtmlReport(TITLE, subtitle="3-mass chain, 5 % noise, 100 lines in 0.1-3.0 rad/s")
        .heading("Dynamical rank")
        .figure(plot_residuals(basis, labels=labels), caption="Gram–Schmidt residuals")
        .table([[lab, f"{r:.3g}", "yes" if d else "no"]
                for lab, r, d in zip(labels, basis.residuals, basis.dynamical, strict=True)],
               header=["coordinate", "residual", "dynamical"])
        .matrix(fabunmi_1988().K, labels=["1:+Z", "2:+Z", "3:+Z"], caption="stiffness K")
    )
    return report.write(tmp_path_factory.mktemp("report") / "report.html")


def test_report_screenshot_in_headless_chromium_is_not_blank(chromium, report_path,
                                                             tmp_path):
    shot = tmp_path / "shot.png"
    done = run_chromium(chromium, tmp_path / "profile", f"--screenshot={shot}",
                        report_path.resolve().as_uri())
    assert shot.exists(), f"no screenshot (exit {done.returncode}):\n{done.stderr[-2000:]}"
    image = imread(shot)
    assert image.shape[:2] == (HEIGHT, WIDTH)
    rgb = image[..., :3]
    assert np.ptp(rgb) > 0.5, "the screenshot is a single colour"
    non_white = np.mean(rgb.min(axis=-1) < 0.95)
    assert non_white > 0.03, f"only {non_white:.1%} of the page is not white"
    # The embedded figure decoded and is on screen: its blue bars show.
    blue = np.mean(np.abs(rgb - TAB_BLUE).max(axis=-1) < 0.04)
    assert blue > 0.005, f"bar colour on {blue:.2%} of the screenshot"
    # The matrix cells are shaded: the light reds of positive stiffness values show
    # (the page's bars, lines and text have no light red).
    tinted = (rgb[..., 0] > rgb[..., 2] + 0.05) & (rgb.min(axis=-1) > 0.6)
    assert tinted.mean() > 0.0005


def test_rendered_dom_has_the_title_and_decoded_images(chromium, report_path, tmp_path):
    # A test-only copy with a script that records each image's natural width
    # once the page has loaded; the report itself has and needs no script.
    probe = tmp_path / "probe.html"
    script = ("<script>window.addEventListener('load', function () {"
              "document.body.setAttribute('data-widths', Array.from(document.images)"
              ".map(function (i) { return i.naturalWidth; }).join(','));});</script>")
    probe.write_text(report_path.read_text(encoding="utf-8").replace("</body>",
                                                                     script + "</body>"),
                     encoding="utf-8")
    done = run_chromium(chromium, tmp_path / "profile", "--dump-dom",
                        "--virtual-time-budget=5000", probe.resolve().as_uri())
    dom = done.stdout
    assert f"<title>{TITLE}</title>" in dom and f"<h1>{TITLE}</h1>" in dom, dom[:500]
    (widths,) = re.findall(r'data-widths="([^"]*)"', dom)
    # One image (the residual figure, 6.5 in at 110 dpi) with its pixel width.
    assert widths == "715", widths


def test_the_demo_command_report_renders_with_every_figure(chromium, tmp_path):
    """The page ``specbasis demo --report`` writes, not just a hand-built one."""
    from specbasis.cli import main

    page = tmp_path / "demo.html"
    assert main(["demo", "--out", str(tmp_path / "demo"), "--report", str(page),
                 "--quiet"]) == 0
    html = page.read_text(encoding="utf-8")
    n_images = html.count("data:image/png;base64,")
    probe = tmp_path / "probe.html"
    script = ("<script>window.addEventListener('load', function () {"
              "document.body.setAttribute('data-widths', Array.from(document.images)"
              ".map(function (i) { return i.naturalWidth; }).join(','));});</script>")
    probe.write_text(html.replace("</body>", script + "</body>"), encoding="utf-8")
    done = run_chromium(chromium, tmp_path / "profile", "--dump-dom",
                        "--virtual-time-budget=10000", probe.resolve().as_uri())
    (widths,) = re.findall(r'data-widths="([^"]*)"', done.stdout)
    widths = [int(w) for w in widths.split(",")]
    # Every embedded figure decoded to a real picture (a broken one has width 0).
    assert len(widths) == n_images >= 5 and min(widths) > 300, widths
    shot = tmp_path / "shot.png"
    run_chromium(chromium, tmp_path / "profile2", f"--screenshot={shot}",
                 page.resolve().as_uri())
    rgb = imread(shot)[..., :3]
    assert np.mean(rgb.min(axis=-1) < 0.95) > 0.03
