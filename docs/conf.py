"""Sphinx configuration of the specbasis documentation (``make docs``)."""

from __future__ import annotations

import os
import shutil
import socket
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE / "_ext"))

import specbasis  # noqa: E402

project = "specbasis"
author = "the specbasis authors"
copyright = "2026, the specbasis authors"
release = specbasis.__version__
version = ".".join(release.split(".")[:2])

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.intersphinx",
    "sphinx.ext.mathjax",
    # MathJax from the pip package, copied into _static/mathjax: the site typesets its
    # equations without a network (sphinx.ext.mathjax alone loads it from a CDN).
    "sphinx-mathjax-offline",
    "sphinx.ext.viewcode",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
    "cli_reference",  # docs/_ext: the command-line reference, read from the parsers
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
# sg_execution_times.rst: sphinx-gallery's timing pages load jQuery and DataTables from
# CDNs; they are not written (write_computation_times), and copies left by older builds
# are not read.
exclude_patterns = ["_build", "**.ipynb_checkpoints", "auto_examples/*.md5",
                    "auto_examples/*.py", "auto_examples/*.zip", "auto_examples/*.json",
                    "sg_execution_times.rst", "auto_examples/sg_execution_times.rst"]
templates_path = ["_templates"]

# --- API reference -------------------------------------------------------------------
autosummary_generate = True
autodoc_default_options = {"members": True, "inherited-members": False}
autodoc_typehints = "none"  # numpydoc's Parameters sections say the types
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
default_role = "py:obj"

# --- Markdown (the benchmark results, the changelog) -----------------------------------
myst_enable_extensions = ["dollarmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
# The benchmark pages are included as they are written; their heading levels are theirs.
suppress_warnings = ["myst.header"]

# The benchmark results are copied here unchanged at each build (docs/benchmarks/ is not
# kept in git): one page per benchmarks/results/*.md, with the figures beside them.
_bench = HERE / "benchmarks"
shutil.rmtree(_bench, ignore_errors=True)
shutil.copytree(ROOT / "benchmarks" / "results", _bench)
shutil.copy(ROOT / "CHANGELOG.md", HERE / "changelog.md")


# --- intersphinx: only when the network is there; never fail the build on it ----------
def _reachable(host: str) -> bool:
    if os.environ.get("SPECBASIS_DOCS_OFFLINE"):
        return False
    try:
        socket.create_connection((host, 443), timeout=2).close()
        return True
    except OSError:
        return False


intersphinx_mapping = {}
if _reachable("docs.python.org"):
    intersphinx_mapping = {
        "python": ("https://docs.python.org/3", None),
        "numpy": ("https://numpy.org/doc/stable", None),
        "scipy": ("https://docs.scipy.org/doc/scipy", None),
        "matplotlib": ("https://matplotlib.org/stable", None),
    }
intersphinx_timeout = 5

# --- The gallery: examples/ executed at build time -------------------------------------
sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "auto_examples",
    # Every script in examples/ runs (about 20 s together); _cli.py is their helper.
    "filename_pattern": r"/[a-z][a-z_]+\.py$",
    "ignore_pattern": r"(^|/)_cli\.py$|__init__\.py$",
    "reset_argv": "gallery_helpers.reset_argv",
    "image_scrapers": ("gallery_helpers.written_figures",),
    "within_subsection_order": "gallery_helpers.ExampleOrder",
    "abort_on_example_error": True,
    "download_all_examples": False,
    "remove_config_comments": True,
    "show_memory": False,
    "write_computation_times": False,
    "plot_gallery": os.environ.get("SPECBASIS_DOCS_GALLERY", "1") != "0",
}

# --- HTML --------------------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = f"specbasis {release}"
html_static_path = ["_static"]
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "secondary_sidebar_items": ["page-toc"],
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version"],
}
html_show_sourcelink = False


# --- The API reference lists every public name (generated at each build) ---------------
def _write_api_page() -> None:
    import inspect

    import specbasis.io as sio

    groups: dict[str, list[str]] = {"Functions": [], "Classes and results": [],
                                    "Errors": [], "Warnings": [], "Modules": []}
    for name in sorted(specbasis.__all__, key=str.lower):
        obj = getattr(specbasis, name)
        if inspect.ismodule(obj):
            groups["Modules"].append(name)
        elif inspect.isclass(obj) and issubclass(obj, Warning):
            groups["Warnings"].append(name)
        elif inspect.isclass(obj) and issubclass(obj, Exception):
            groups["Errors"].append(name)
        elif inspect.isclass(obj):
            groups["Classes and results"].append(name)
        else:
            groups["Functions"].append(name)
    top = {id(getattr(specbasis, n)) for n in specbasis.__all__}
    io_names = [n for n in sio.__all__ if id(getattr(sio, n)) not in top]
    lines = [
        ".. This page is written by docs/conf.py from specbasis.__all__ and",
        "   specbasis.io.__all__ at every build; edit those, not this file.",
        "",
        "API reference",
        "=============",
        "",
        "Every public name: ``import specbasis as sb`` gives the first ones,",
        ":mod:`specbasis.io` the file formats. Numbers like Eq. (21) are the paper's",
        "(see :doc:`../theory`).",
        "",
        ".. currentmodule:: specbasis",
        "",
    ]
    for title, names in groups.items():
        if not names:
            continue
        lines += [title, "-" * len(title), "", ".. autosummary::", "   :toctree: generated",
                  "", *[f"   {n}" for n in names], ""]
    lines += ["Files: ``specbasis.io``", "-----------------------", "",
              "Readers and writers of the file formats (:doc:`../guide/files`); "
              ":func:`~specbasis.read_frf`, :func:`~specbasis.write_frf`, "
              ":func:`~specbasis.read_time` and :func:`~specbasis.write_time` are above.",
              "", ".. currentmodule:: specbasis.io", "", ".. autosummary::",
              "   :toctree: generated", "", *[f"   {n}" for n in io_names], "",
              "Command line", "------------", "",
              "The ``specbasis`` command is :func:`specbasis.cli.main`; "
              ":doc:`../cli` lists every subcommand, its options and examples "
              "(``specbasis COMMAND --help`` shows the same).", "",
              ".. currentmodule:: specbasis.cli", "", ".. autosummary::",
              "   :toctree: generated", "", "   main", ""]
    (HERE / "api").mkdir(exist_ok=True)
    path = HERE / "api" / "index.rst"
    text = "\n".join(lines)
    if not path.exists() or path.read_text() != text:
        path.write_text(text)


_write_api_page()
