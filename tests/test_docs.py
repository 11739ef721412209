"""The documentation site builds, names every public name, and renders in a browser.

The whole site is built once per module, as ``make docs`` builds it (warnings are errors,
the gallery runs every script in examples/), into a temporary folder; about 30 s.
The network is not used (intersphinx is off). Headless Chromium then opens the index and a
gallery page; without Chromium those two tests are skipped and say why.
"""

from __future__ import annotations

import inspect
import os
import re
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlparse

import numpy as np
import pytest

import specbasis
import specbasis.errors
import specbasis.io

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
GALLERY = sorted(p.stem for p in (ROOT / "examples").glob("*.py") if not p.name.startswith("_"))


def test_the_errors_page_names_every_error_and_warning():
    text = (DOCS / "guide" / "errors.md").read_text(encoding="utf-8")
    classes = [n for n, c in vars(specbasis.errors).items()
               if inspect.isclass(c) and issubclass(c, Exception | Warning)
               and c.__module__ == "specbasis.errors"]
    assert classes
    assert [n for n in classes if f"specbasis.{n}`" not in text] == []


def _python_blocks(path: Path) -> list[str]:
    return re.findall(r"```python\n(.*?)```", path.read_text(encoding="utf-8"), re.S)


PAGES_WITH_CODE = sorted(str(p.relative_to(DOCS)) for p in DOCS.rglob("*.md")
                         if "_build" not in p.parts and _python_blocks(p))


@pytest.mark.parametrize("page", PAGES_WITH_CODE)
def test_the_python_examples_of_the_guide_run(page):
    import warnings

    namespace: dict = {}
    # Pages build on Getting started's example (its imports, system and data).
    blocks = _python_blocks(DOCS / "getting_started.md")
    if page != "getting_started.md":
        blocks += _python_blocks(DOCS / page)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for block in blocks:
            exec(block, namespace)


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    pytest.importorskip("sphinx", reason="the docs extra is not installed (pip install '.[docs]')")
    for name in ("numpydoc", "sphinx_gallery", "myst_parser", "pydata_sphinx_theme"):
        pytest.importorskip(name, reason=f"{name} missing: install the docs extra")
    out = tmp_path_factory.mktemp("html")
    env = {**os.environ, "SPECBASIS_DOCS_OFFLINE": "1", "MPLBACKEND": "Agg"}
    run = subprocess.run(
        [sys.executable, "-m", "sphinx", "-b", "html", "-W", "--keep-going", "-q",
         str(DOCS), str(out)],
        capture_output=True, text=True, env=env, timeout=900,
    )
    assert run.returncode == 0, run.stderr[-5000:]
    return out


def test_every_page_of_the_site_is_built(site):
    pages = ["index", "getting_started", "theory", "benchmarks", "changelog", "api/index",
             "auto_examples/index", "guide/index", "guide/basis", "guide/identification",
             "guide/condensation", "guide/modification", "guide/files", "guide/errors",
             "guide/layout"]
    pages += [f"auto_examples/{name}" for name in GALLERY]
    pages += [f"benchmarks/{p.stem}" for p in (ROOT / "benchmarks" / "results").glob("*.md")]
    assert [p for p in pages if not (site / f"{p}.html").is_file()] == []


def test_the_api_reference_has_a_page_for_every_public_name(site):
    generated = site / "api" / "generated"
    missing = [n for n in specbasis.__all__
               if not (generated / f"specbasis.{n}.html").is_file()]
    top = {id(getattr(specbasis, n)) for n in specbasis.__all__}
    missing += [n for n in specbasis.io.__all__ if id(getattr(specbasis.io, n)) not in top
                and not (generated / f"specbasis.io.{n}.html").is_file()]
    assert missing == []
    # numpydoc rendered the sections, not raw text
    page = (generated / "specbasis.identify_damping.html").read_text(encoding="utf-8")
    assert "Parameters" in page and "Returns" in page and "Eq. (20)" in page


def test_the_theory_page_links_each_equation_to_its_function(site):
    page = (site / "theory.html").read_text(encoding="utf-8")
    for name in ("identify_damping", "identify_complex_stiffness", "identify_mass",
                 "spectral_basis", "condense", "mck_least_squares"):
        assert f"api/generated/specbasis.{name}.html" in page, name
    for eq in ("(20)", "(21)", "(22)", "(23)", "(24)", "(25)", "(19)"):
        assert eq in page


def _links(html: str) -> list[str]:
    found = []

    class Parser(HTMLParser):
        def handle_starttag(self, tag, attrs):
            for key, value in attrs:
                if key in ("href", "src") and value:
                    found.append(value)

    Parser().feed(html)
    return found


def _broken_local_links(page: Path, root: Path) -> list[str]:
    broken = []
    for link in _links(page.read_text(encoding="utf-8")):
        url = urlparse(link)
        if url.scheme or url.netloc or link.startswith(("#", "mailto:", "javascript:")):
            continue
        target = (page.parent / unquote(url.path)).resolve()
        if not target.exists() or not target.is_relative_to(root.resolve()):
            broken.append(link)
    return broken


def test_no_page_has_a_broken_local_link(site):
    # _static holds the theme's templates (Jinja, not pages).
    pages = [p for p in site.rglob("*.html") if "_static" not in p.relative_to(site).parts]
    assert len(pages) > 100
    broken = {str(p.relative_to(site)): b for p in pages if (b := _broken_local_links(p, site))}
    assert broken == {}


def test_the_gallery_ran_every_example_and_embeds_the_figures_it_wrote(site):
    for name in ("paper_example", "simulated_beam_test", "measured_beam_bands",
                 "condensation_study"):
        page = (site / "auto_examples" / f"{name}.html").read_text(encoding="utf-8")
        images = [s for s in _links(page) if f"sphx_glr_{name}_0" in s]
        assert images, f"{name}: no figure embedded"
    page = (site / "auto_examples" / "paper_example.html").read_text(encoding="utf-8")
    assert "dynamical rank 2 (paper: 2)" in page  # the output the script printed


# ----------------------------------------------------------------- in a browser

from test_report_render import find_chromium, run_chromium  # noqa: E402


@pytest.fixture(scope="module")
def chromium():
    path = find_chromium()
    if path is None:
        pytest.skip("chromium not found: install the Debian package 'chromium' "
                    "(make test does this when run as root with apt-get)")
    return path


@pytest.mark.parametrize("page", ["index.html", "auto_examples/paper_example.html"])
def test_the_page_renders_in_chromium_not_blank_and_with_its_links(site, chromium, page,
                                                                   tmp_path):
    from matplotlib.image import imread

    url = (site / page).as_uri()
    shot = tmp_path / "page.png"
    run = run_chromium(chromium, tmp_path / "profile", f"--screenshot={shot}", url)
    assert shot.is_file(), run.stderr[-2000:]
    pixels = imread(shot)[..., :3]
    # Not blank: text and figures make many distinct colours and a spread of brightness.
    assert pixels.std() > 0.05
    assert len(np.unique((pixels * 255).astype(np.uint8).reshape(-1, 3), axis=0)) > 50

    dom = run_chromium(chromium, tmp_path / "profile2", "--dump-dom", url).stdout
    assert "specbasis" in dom and "<nav" in dom  # the theme's navigation was rendered
    rendered = tmp_path / page
    rendered.parent.mkdir(parents=True, exist_ok=True)
    rendered.write_text(dom, encoding="utf-8")
    # Links of the rendered document, resolved against the built page's folder.
    broken = [link for link in _links(dom)
              if not urlparse(link).scheme and not link.startswith(("#", "mailto:"))
              and not ((site / page).parent / unquote(urlparse(link).path)).exists()]
    assert broken == []
    if page.startswith("auto_examples"):
        assert re.search(r'<img[^>]+sphx_glr_paper_example_001', dom)
