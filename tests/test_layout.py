"""The package's layout: no import cycles, small files, layers, public names, old paths.

These read the source with :mod:`ast` (imports inside functions count too), so a
change that reintroduces a cycle, a layer violation or a cross-module private import
fails here, not in review.
"""

from __future__ import annotations

import ast
import importlib
import io
import tokenize
import warnings
from pathlib import Path

import pytest

import specbasis

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "specbasis"

# Modules that compute: they read no files, draw nothing and know no command line.
COMPUTATION = (
    "specbasis.basis", "specbasis.baselines", "specbasis.condense", "specbasis.coordinates",
    "specbasis.data", "specbasis.edits", "specbasis.estimators", "specbasis.identify",
    "specbasis.labels", "specbasis.modify", "specbasis.noise", "specbasis.resampling",
    "specbasis.selection", "specbasis.sweep", "specbasis.system", "specbasis.uncertainty",
    "specbasis.uniqueness", "specbasis.validate", "specbasis._linalg", "specbasis._validate",
    "specbasis.errors", "specbasis.eigen", "specbasis.correlation", "specbasis.timedata",
    "specbasis.impacts", "specbasis.spectra", "specbasis.frfestimate", "specbasis.starts",
    "specbasis.refine", "specbasis.outputerror", "specbasis.verdict", "specbasis.fisher",
    "specbasis.identification", "specbasis.freefree", "specbasis.reductions",
    "specbasis.banderror", "specbasis.spikes", "specbasis.unitscale",
)
PRESENTATION = ("specbasis.io", "specbasis.cli", "specbasis.plots", "specbasis.html_report",
                "specbasis.report", "specbasis.plots_correlation")


def _modules() -> dict[str, tuple[Path, bool]]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        if is_package:
            parts = parts[:-1]
        out[".".join(parts)] = (path, is_package)
    return out


MODULES = _modules()


def _imports(name: str) -> set[str]:
    """Modules of the package that ``name`` imports, anywhere in its body."""
    path, is_package = MODULES[name]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        targets = []
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_package else name.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                base = ".".join(base + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            subs = [f"{base}.{a.name}" for a in node.names if f"{base}.{a.name}" in MODULES]
            targets += subs
            if len(subs) < len(node.names):  # names taken from the module ``base`` itself
                targets.append(base)
        elif isinstance(node, ast.Import):
            targets += [a.name for a in node.names]
        for t in targets:
            while t not in MODULES and "." in t:
                t = t.rsplit(".", 1)[0]
            if t in MODULES and t != name:
                found.add(t)
    return found


GRAPH = {name: _imports(name) for name in MODULES}


def _cycles() -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in GRAPH[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(GRAPH):
        if v not in index:
            visit(v)
    return out


def _code_lines(path: Path) -> int:
    """Lines holding code: no blank lines, comments or docstrings."""
    text = path.read_text(encoding="utf-8")
    docs = set()
    for node in ast.walk(ast.parse(text)):
        body = getattr(node, "body", None)
        if (isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef)
                and body and isinstance(body[0], ast.Expr)
                and isinstance(getattr(body[0], "value", None), ast.Constant)
                and isinstance(body[0].value.value, str)):
            docs.update(range(body[0].lineno, body[0].end_lineno + 1))
    lines = set()
    skip = (tokenize.COMMENT, tokenize.NL, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT,
            tokenize.ENDMARKER)
    for tok in tokenize.generate_tokens(io.StringIO(text).readline):
        if tok.type not in skip:
            lines.update(range(tok.start[0], tok.end[0] + 1))
    return len(lines - docs)


def test_the_package_has_no_import_cycle():
    assert _cycles() == []


def test_the_checker_sees_a_cycle_through_an_import_inside_a_function(monkeypatch):
    # The graph is built from every import statement: a function-level one counts.
    monkeypatch.setitem(GRAPH, "specbasis.errors", {"specbasis._validate"})
    assert ["specbasis._validate", "specbasis.errors"] in _cycles()


@pytest.mark.parametrize("name", sorted(MODULES))
def test_no_source_file_is_above_600_lines(name):
    path = MODULES[name][0]
    total = len(path.read_text(encoding="utf-8").splitlines())
    assert _code_lines(path) <= 600 and total <= 650, (path, _code_lines(path), total)


@pytest.mark.parametrize("name", COMPUTATION)
def test_computation_modules_import_no_file_format_plot_or_command_line(name):
    below = {m for m in GRAPH[name] if m.startswith(PRESENTATION)}
    # Within a package (sweep/) its own modules are fine; nothing from the presentation layer.
    assert not below, f"{name} imports {sorted(below)}"


def _private_imports(path: Path) -> list[str]:
    bad = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and (node.level or
                                                 (node.module or "").startswith("specbasis")):
            bad += [f"{path.name}:{node.lineno} {a.name}" for a in node.names
                    if a.name.startswith("_") and not a.name.startswith("__")]
    return bad


@pytest.mark.parametrize("folder", ["src", "tests", "benchmarks", "examples"])
def test_nothing_imports_a_private_name_of_another_module(folder):
    bad = [b for p in sorted((ROOT / folder).rglob("*.py")) for b in _private_imports(p)]
    assert bad == []


def test_measured_data_and_its_files_are_at_the_top_level():
    from specbasis import data, io

    assert specbasis.FRFData is data.FRFData is io.FRFData
    assert specbasis.read_frf is io.read_frf and specbasis.write_frf is io.write_frf
    for name in ("FRFData", "read_frf", "write_frf", "ResponseData", "System", "condense"):
        assert name in specbasis.__all__


def test_old_import_paths_are_re_exports_of_the_new_homes():
    from specbasis import coordinates, labels, plots
    from specbasis.cli import reports
    from specbasis.io import frf, uff

    assert frf.FRFData is specbasis.FRFData
    assert uff.label is labels.label and uff.node_direction is labels.node_direction
    assert uff.DIRECTIONS is labels.DIRECTIONS
    assert coordinates.fold_directions is labels.fold_directions
    modify = importlib.import_module("specbasis.modify")
    with pytest.warns(DeprecationWarning, match="moved to specbasis.plots.plot_prediction"):
        assert modify.plot_prediction is plots.plot_prediction
    with pytest.warns(DeprecationWarning, match="specbasis.cli.reports.prediction_html"):
        assert modify.prediction_html is reports.prediction_html
    with pytest.raises(AttributeError):
        modify.no_such_name  # noqa: B018


def test_importing_specbasis_imports_no_plotting_and_no_command_line():
    import subprocess
    import sys

    code = ("import sys, specbasis; print(sorted(m for m in sys.modules if m.startswith("
            "('matplotlib', 'specbasis.cli', 'specbasis.plots', 'pyuff'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]"


def test_the_version_is_one_string_in_one_place():
    from specbasis._version import __version__

    assert specbasis.__version__ == __version__
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert isinstance(__version__, str) and __version__.count(".") >= 1


# The modules whose import takes most of a second: none of them is needed to print the
# version or a help text.
_HEAVY = ("numpy", "scipy", "matplotlib", "pyuff")


def _heavy_modules_after(code: str) -> list[str]:
    """The heavy top-level modules in ``sys.modules`` after ``code`` ran in a new interpreter."""
    import subprocess
    import sys

    probe = (f"{code}\nimport sys\n"
             f"print(sorted({{m.split('.')[0] for m in sys.modules}} & set({_HEAVY!r})))")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          check=True)
    return ast.literal_eval(done.stdout.strip().splitlines()[-1])


def test_building_the_parsers_imports_no_numpy_scipy_or_matplotlib():
    assert _heavy_modules_after("import specbasis.cli; specbasis.cli.build_parser()") == []


@pytest.mark.parametrize("argv", [["--version"], ["--help"]] + [
    [command, "--help"] for command in
    ("demo", "frf", "basis", "identify", "validate", "condense", "predict")])
def test_version_and_help_import_no_numpy_scipy_or_matplotlib(argv):
    code = ("import contextlib, io\nfrom specbasis.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()) as text:\n"
            f"    try:\n        main({argv!r})\n    except SystemExit:\n        pass\n"
            "assert text.getvalue().startswith(('specbasis ', 'usage: specbasis')), "
            "text.getvalue()[:200]")
    assert _heavy_modules_after(code) == []


def test_the_lazy_public_names_are_the_type_checkers_and_all_of_them():
    """``__init__``'s table of lazy names, its TYPE_CHECKING imports and ``__all__`` agree."""
    tree = ast.parse((PACKAGE / "__init__.py").read_text(encoding="utf-8"))
    block = next(n for n in tree.body if isinstance(n, ast.If)
                 and isinstance(n.test, ast.Name) and n.test.id == "TYPE_CHECKING")
    seen = {}
    for node in block.body:
        assert isinstance(node, ast.ImportFrom) and node.level == 1
        for alias in node.names:
            seen[alias.name] = node.module or alias.name
    lazy = {name: module for name, module in specbasis._MODULE_OF.items()}
    lazy.update({name: name for name in specbasis._SUBMODULES})
    assert seen == lazy
    eager = {n for n in specbasis.__all__ if n not in lazy}
    assert all(getattr(specbasis.errors, n) is getattr(specbasis, n) for n in eager)
    for name in specbasis.__all__:
        assert name in dir(specbasis)
    assert specbasis.examples is importlib.import_module("specbasis.examples")


def test_a_function_named_as_its_module_stays_the_function_whoever_imports_first():
    """The import system binds a submodule loaded first to the package's attribute."""
    import subprocess
    import sys

    code = ("import sys, specbasis.condense, specbasis.validate, specbasis\n"
            "print(type(specbasis.condense).__name__, type(specbasis.validate).__name__, "
            "specbasis.condense is sys.modules['specbasis.condense'].condense)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["function", "function", "True"]
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        specbasis.no_such_name  # noqa: B018
