"""The documentation site builds, names every public name, and renders in a browser.

The whole site is built once per module, as ``make docs`` builds it (warnings are errors,
the gallery runs every script in examples/), into a temporary folder; about 30 s.
The network is not used (intersphinx is off), and the site must not need it: no page loads
a script or stylesheet from elsewhere, and headless Chromium, its network cut off, typesets
the theory page's equations with the MathJax shipped in the site. Chromium also opens the
index and a gallery page; without Chromium those tests are skipped and say why.
"""

from __future__ import annotations

import argparse
import hashlib
import html
import inspect
import os
import re
import subprocess
import sys
import tempfile
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlparse

import numpy as np
import pytest

import specbasis
import specbasis.errors
import specbasis.io
from specbasis.cli import build_parser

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
    for name in ("numpydoc", "sphinx_gallery", "myst_parser", "pydata_sphinx_theme",
                 "sphinx-mathjax-offline"):
        pytest.importorskip(name, reason=f"{name} missing: install the docs extra")
    out = tmp_path_factory.mktemp("html")
    env = {**os.environ, "SPECBASIS_DOCS_OFFLINE": "1", "MPLBACKEND": "Agg"}
    run = subprocess.run(
        # Every example runs, even if docs/auto_examples holds its page from an earlier
        # build: its figures are checked in docs/_build/gallery-output, which this build
        # writes (a fresh clone runs them all anyway).
        [sys.executable, "-m", "sphinx", "-b", "html", "-W", "--keep-going", "-q",
         "-D", "sphinx_gallery_conf.run_stale_examples=1", str(DOCS), str(out)],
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


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize("name", GALLERY)
def test_each_gallery_page_shows_every_figure_its_script_wrote(site, name):
    # The gallery's header says each page's figures are the PNG files its script wrote
    # into its output folder (docs/_build/gallery-output/NAME, written by this build).
    sys.path.insert(0, str(DOCS / "_ext"))
    try:
        from gallery_helpers import OUTPUT
    finally:
        sys.path.remove(str(DOCS / "_ext"))
    written = sorted((OUTPUT / name).rglob("*.png"))
    assert written, f"{name} writes no figure: plot something or reword the gallery header"
    page = site / "auto_examples" / f"{name}.html"
    images = sorted({link for link in _links(page.read_text(encoding="utf-8"))
                     if re.search(rf"sphx_glr_{name}_\d{{3}}\.png$", link)})
    shown = [page.parent / unquote(link) for link in images]
    assert all(p.is_file() for p in shown), images
    # the very files: same bytes, none left out, none twice
    assert sorted(_digest(p) for p in shown) == sorted(_digest(p) for p in written)


def test_the_gallery_shows_what_the_scripts_printed(site):
    page = (site / "auto_examples" / "paper_example.html").read_text(encoding="utf-8")
    assert "dynamical rank 2 (paper: 2)" in page
    # the commands as run, their files named inside the output folder
    assert "specbasis demo --out paper_example --seed 0" in html.unescape(
        re.sub(r"<[^>]+>", "", page))


def _served_text_files(site: Path) -> list[Path]:
    """What a reader of the site can open: the pages, their sources, the search index.

    Not _static (the theme's and MathJax's own files) nor .doctrees (Sphinx's cache).
    """
    files = [p for p in site.rglob("*.html") if "_static" not in p.relative_to(site).parts]
    files += list((site / "_sources").rglob("*.txt")) + [site / "searchindex.js"]
    return files


def _machine_paths(site: Path) -> list[str]:
    """Absolute paths of the machine that built ``site``: none may show in it."""
    paths = {str(ROOT), str(ROOT.parent), str(site), tempfile.gettempdir(), str(Path.home()),
             "/" + ROOT.parts[1]}
    return sorted(p.rstrip("/") + "/" for p in paths if p.rstrip("/"))


def test_no_page_shows_an_absolute_path_of_the_build_machine(site):
    paths = _machine_paths(site)
    assert "/tmp/" in paths or tempfile.gettempdir() != "/tmp"
    found = {}
    for path in _served_text_files(site):
        text = path.read_text(encoding="utf-8", errors="replace")
        hits = sorted({m.group(0) for p in paths
                       for m in re.finditer(re.escape(p) + r"[^\s\"'<>]*", text)})
        if hits:
            found[str(path.relative_to(site))] = hits[:3]
    assert found == {}


#: A script or stylesheet from another host: src or href with a scheme and //, or just //.
_EXTERNAL = re.compile(
    r"""<(script|link)\b[^>]*?\b(src|href)\s*=\s*["']?((?:[a-z][a-z0-9+.-]*:)?//[^"'\s>]+)""",
    re.I)


def test_no_page_loads_a_script_or_stylesheet_from_the_network(site):
    # A regular expression, not an HTML parser: a <link> inside a <style> block (as
    # sphinx-gallery's timing pages had) is no tag to a parser but a browser loads it.
    pages = _served_text_files(site)
    external = {str(p.relative_to(site)): sorted({m.group(3) for m in _EXTERNAL.finditer(
        p.read_text(encoding="utf-8"))}) for p in pages if p.suffix == ".html"}
    assert {k: v for k, v in external.items() if v} == {}
    # nor do the stylesheets the pages load (fonts, @import)
    remote_css = [str(p.relative_to(site)) for p in (site / "_static").rglob("*.css")
                  if re.search(r"""(url\(\s*["']?|@import\s+["']?)(https?:)?//""",
                               p.read_text(encoding="utf-8", errors="replace"))]
    assert remote_css == []


def _mathjax_script(page: Path) -> Path:
    scripts = [src for src in re.findall(r"<script[^>]*\bsrc=\"([^\"]+)\"",
                                         page.read_text(encoding="utf-8"))
               if "mathjax" in src.lower()]
    assert len(scripts) == 1, scripts
    return page.parent / unquote(urlparse(scripts[0]).path)


def test_the_maths_is_typeset_by_a_mathjax_shipped_with_the_site(site):
    theory = site / "theory.html"
    assert theory.read_text(encoding="utf-8").count('class="math notranslate') >= 20
    script = _mathjax_script(theory)
    assert script.is_file() and script.resolve().is_relative_to(site.resolve())
    # the MathJax bundle itself (TeX input, CHTML output), and its fonts beside it
    assert script.stat().st_size > 500_000
    assert list((script.parent / "output" / "chtml" / "fonts").rglob("*.woff"))


def _sections(page: str) -> dict[str, str]:
    """The HTML of each section of the command-line reference, by its id."""
    parts = re.split(r'<section id="([^"]+)">', page)
    return dict(zip(parts[1::2], parts[2::2], strict=True))


def _text(fragment: str) -> str:
    return " ".join(html.unescape(re.sub(r"<[^>]+>", " ", fragment)).split())


def _subparsers(parser):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def test_the_command_line_reference_lists_every_subcommand_and_option(site):
    page = (site / "cli.html").read_text(encoding="utf-8")
    sections = _sections(page)
    parser = build_parser()
    commands = _subparsers(parser)
    assert len(commands) >= 7
    missing = []
    for name, sub in [("", parser), *commands.items()]:
        section = sections.get(f"specbasis-{name}" if name else "specbasis")
        if section is None:
            missing.append(f"specbasis {name}: no section")
            continue
        text = _text(section)
        for action in sub._actions:
            if action.help == argparse.SUPPRESS or isinstance(action,
                                                               argparse._SubParsersAction):
                continue
            # a positional is named by its metavar, else {its,choices}, else its dest
            choices = action.choices and "{" + ",".join(map(str, action.choices)) + "}"
            shown = action.option_strings or [action.metavar or choices or action.dest]
            for option in shown:
                if f'<span class="pre">{html.escape(option, quote=False)}</span>' not in section:
                    missing.append(f"specbasis {name} {option}")
            # its help, as --help prints it (first words: %(default)s filled in)
            words = " ".join((action.help or "").split()[:4])
            if "%" not in words and words not in text:
                missing.append(f"specbasis {name} {shown[0]}: help {words!r}")
        # the examples of its epilog, line by line
        for line in (sub.epilog or "").splitlines():
            if line.strip().startswith("specbasis ") and " ".join(line.split()) not in text:
                missing.append(f"specbasis {name}: example {line.strip()!r}")
    assert missing == []
    # linked from the site's navigation
    index = (site / "index.html").read_text(encoding="utf-8")
    assert 'href="cli.html"' in index


# ----------------------------------------------------------------- in a browser

from test_report_render import find_chromium, run_chromium  # noqa: E402


@pytest.fixture(scope="module")
def chromium():
    path = find_chromium()
    if path is None:
        pytest.skip("chromium not found: install the Debian package 'chromium' "
                    "(make test does this when run as root with apt-get)")
    return path


#: Chromium without a network: every host name fails to resolve and every request would go
#: through a proxy that is not there. file:// pages load as usual.
OFFLINE = ("--host-resolver-rules=MAP * ~NOTFOUND", "--proxy-server=127.0.0.1:9")


def test_the_equations_are_typeset_with_the_network_cut_off(site, chromium, tmp_path):
    page = site / "theory.html"
    n_maths = page.read_text(encoding="utf-8").count('class="math notranslate')
    # MathJax typesets after the page has loaded: give it (virtual) time to finish.
    dom = run_chromium(chromium, tmp_path / "profile", *OFFLINE, "--virtual-time-budget=20000",
                       "--dump-dom", page.as_uri()).stdout
    assert "<nav" in dom  # the page itself was rendered
    typeset = dom.count("<mjx-container")
    assert typeset >= n_maths > 0, f"{typeset} of {n_maths} equations typeset"
    assert "<mjx-merror" not in dom  # no TeX error
    assert "\\(" not in _text(dom)  # no equation left as raw LaTeX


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
