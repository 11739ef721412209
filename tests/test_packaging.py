"""The package as users get it: a wheel and an sdist that build, a wheel that works alone.

The wheel is installed into a fresh virtual environment with ``--no-deps``; its
dependencies come from the environment running the tests, but only the ones the wheel
declares (and theirs), linked into a folder the new environment sees. So an import of
an undeclared package, or a file missing from the wheel, fails here; and no network is
needed. ``specbasis demo`` then runs from a folder outside the source tree.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import zipfile
from importlib import metadata
from pathlib import Path

import pytest
from packaging.requirements import Requirement

import specbasis

ROOT = Path(__file__).resolve().parents[1]

pytest.importorskip("build", reason="python -m build needs the 'build' package (test extra)")


def _closure(name: str) -> set[str]:
    """Distributions ``name`` needs to run, itself excluded: its requirements, recursively."""
    seen: set[str] = set()
    todo = [name]
    while todo:
        for text in metadata.requires(todo.pop()) or []:
            req = Requirement(text)
            if req.marker is not None and not req.marker.evaluate({"extra": ""}):
                continue
            key = req.name.lower()
            if key not in seen:
                seen.add(key)
                todo.append(req.name)
    return seen


def _link_distributions(names: set[str], folder: Path) -> None:
    """Symlink every top-level file and folder the distributions installed into ``folder``."""
    folder.mkdir()
    for name in names:
        dist = metadata.distribution(name)
        base = Path(dist.locate_file(""))
        tops = {Path(f).parts[0] for f in dist.files or [] if not str(f).startswith("..")}
        for top in tops:
            target = base / top
            if target.exists() and not (folder / top).exists():
                (folder / top).symlink_to(target)


@pytest.fixture(scope="module")
def dist(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("dist")
    run = subprocess.run(
        [sys.executable, "-m", "build", "--outdir", str(out), str(ROOT)],
        capture_output=True, text=True, timeout=600,
    )
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    # The license as an SPDX string: setuptools no longer warns about a license table.
    assert "License :: " not in run.stderr and "license" not in run.stderr.lower(), run.stderr
    return out


def test_build_makes_a_wheel_and_an_sdist_of_this_version(dist):
    v = specbasis.__version__
    assert (dist / f"specbasis-{v}-py3-none-any.whl").is_file()
    assert (dist / f"specbasis-{v}.tar.gz").is_file()


def test_the_wheel_holds_py_typed_the_license_and_the_command(dist):
    wheel = next(dist.glob("*.whl"))
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        meta = z.read(f"specbasis-{specbasis.__version__}.dist-info/METADATA").decode()
        entry = z.read(f"specbasis-{specbasis.__version__}.dist-info/entry_points.txt").decode()
    assert "specbasis/py.typed" in names
    assert "specbasis/io/__init__.py" in names and "specbasis/cli/demo.py" in names
    assert re.search(r"^License-Expression: MIT$", meta, re.M)
    assert "specbasis = specbasis.cli:main" in entry


def test_the_wheel_installed_alone_runs_the_demo(dist, tmp_path):
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    bindir = venv / ("Scripts" if os.name == "nt" else "bin")
    python = bindir / "python"
    site = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True, text=True, check=True,
    ).stdout.strip()
    deps = tmp_path / "deps"
    _link_distributions(_closure("specbasis"), deps)
    Path(site, "specbasis_test_deps.pth").write_text(f"{deps}\n")

    wheel = next(dist.glob("*.whl"))
    install = subprocess.run(
        [str(python), "-m", "pip", "install", "--no-deps", "--no-index", "--quiet", str(wheel)],
        capture_output=True, text=True, timeout=300,
    )
    assert install.returncode == 0, install.stderr
    assert "deprecat" not in install.stderr.lower(), install.stderr

    work = tmp_path / "elsewhere"  # outside the source tree: nothing there to import
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env["MPLBACKEND"] = "Agg"
    where = subprocess.run(
        [str(python), "-c", "import specbasis; print(specbasis.__file__, specbasis.__version__)"],
        capture_output=True, text=True, cwd=work, env=env, timeout=120,
    )
    assert where.returncode == 0, where.stderr
    path, version = where.stdout.split()
    assert Path(path).resolve().is_relative_to(venv.resolve())
    assert version == specbasis.__version__

    command = bindir / "specbasis"
    shown = subprocess.run([str(command), "--version"], capture_output=True, text=True,
                           cwd=work, env=env, timeout=120)
    assert shown.returncode == 0 and shown.stdout.strip() == f"specbasis {specbasis.__version__}"

    demo = subprocess.run([str(command), "demo", "--out", "out", "--json"],
                          capture_output=True, text=True, cwd=work, env=env, timeout=600)
    assert demo.returncode == 0, demo.stderr[-3000:]
    out = work / "out"
    for name in ("fig2_mobilities.png", "fig3_basis.png", "results.json", "report.md"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    results = json.loads((out / "results.json").read_text())
    assert results["dynamic_rank"] == 2  # the paper's answer
    assert json.loads(demo.stdout)["dynamic_rank"] == 2
