"""The README's Python examples run, and the docs' code layout names every module there is."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
# "How the code is laid out" lives in the documentation site's user guide.
LAYOUT = (ROOT / "docs" / "guide" / "layout.md").read_text(encoding="utf-8")


@pytest.mark.parametrize("k", range(len(re.findall(r"```python\n", README))))
def test_the_readme_python_examples_run(k, capsys):
    block = re.findall(r"```python\n(.*?)```", README, re.S)[k]
    namespace: dict = {}
    # Blocks build on the first one (imports, the system), as a reader runs them in order.
    for earlier in re.findall(r"```python\n(.*?)```", README, re.S)[:k]:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            exec(earlier, namespace)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        exec(block, namespace)
    assert capsys.readouterr().out  # each example prints what it computed


def test_the_layout_section_names_every_module_and_package():
    section = LAYOUT.split("# How the code is laid out", 1)[1]
    package = ROOT / "src" / "specbasis"
    names = {p.stem for p in package.glob("*.py") if p.stem not in ("__init__", "__main__")}
    names |= {p.name for p in package.iterdir() if (p / "__init__.py").exists()}
    missing = sorted(n for n in names if f"`{n}.py`" not in section and f"`{n}/`" not in section)
    assert missing == []
