# Two commands do all the set-up on a fresh clone: `make demo` and `make test`.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test typecheck docs dist browser lint bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test,docs]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/specbasis demo --out demo-output --report demo-output/report.html

# The HTML report test renders a page in headless Chromium (Debian package `chromium`).
# Run as root with apt-get (CI), `make test` installs it; elsewhere, or with
# NO_BROWSER_INSTALL=1, that one test is skipped and says why.
browser:
	@if command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1; then :; \
	elif [ -z "$(NO_BROWSER_INSTALL)" ] && [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	  echo "installing Debian's chromium for the HTML report render test"; \
	  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium) \
	    >/dev/null 2>&1 || echo "could not install chromium: the render test will be skipped"; \
	else echo "chromium not found (install Debian's chromium): the render test will be skipped"; fi

# mypy on src/ (configured in pyproject.toml [tool.mypy]); `make test` runs it first.
typecheck: $(STAMP)
	$(PY) -m mypy

test: $(STAMP) browser typecheck
	$(PY) -m ruff check src tests benchmarks examples docs
	$(PY) -m pytest -m "not slow"

# The documentation site (Sphinx, warnings as errors; the gallery runs examples/).
docs: $(STAMP)
	$(PY) -m sphinx -b html -W --keep-going docs docs/_build/html
	@echo "open docs/_build/html/index.html"

# A wheel and an sdist in dist/.
dist: $(STAMP)
	$(PY) -m build --outdir dist .

bench: $(STAMP)
	$(PY) benchmarks/bench_identify.py

clean:
	rm -rf $(VENV) demo-output build dist src/*.egg-info docs/_build docs/auto_examples \
	  docs/api docs/benchmarks docs/changelog.md docs/sg_execution_times.rst
