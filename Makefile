# Two commands do all the set-up on a fresh clone: `make demo` and `make test`.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# Every package make installs, at the exact version CI ran (`make lock` writes it). pip
# reads it from the environment, so the package's isolated build (setuptools) and the
# builds and venvs the tests make are pinned too.
CONSTRAINTS := $(CURDIR)/constraints.txt
PINNED := PIP_CONSTRAINT=$(CONSTRAINTS) PIP_DISABLE_PIP_VERSION_CHECK=1
CHECKS := src tests benchmarks examples docs .ci

.PHONY: demo test typecheck docs dist browser lint bench clean lock test-latest test-oldest

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(PINNED) $(PY) -m pip install --quiet --upgrade pip setuptools
	$(PINNED) $(PY) -m pip install --quiet -e '.[test,docs]'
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
	$(PY) -m ruff check $(CHECKS)
	$(PINNED) $(PY) -m pytest -m "not slow"

# The suite on the newest releases of everything (no pins): run it on a schedule, so that a
# release that breaks specbasis is seen before it reaches constraints.txt. It lists what
# differs from the pins first, runs every check even when one fails, and fails if any did.
test-latest: browser
	rm -rf .venv-latest
	$(PYTHON) -m venv .venv-latest
	.venv-latest/bin/python -m pip install --quiet --upgrade pip setuptools
	.venv-latest/bin/python -m pip install --quiet --upgrade --upgrade-strategy eager -e '.[test,docs]'
	.venv-latest/bin/python .ci/pins.py drift
	@failed=""; \
	.venv-latest/bin/python -m mypy || failed="$$failed mypy"; \
	.venv-latest/bin/python -m ruff check $(CHECKS) || failed="$$failed ruff"; \
	.venv-latest/bin/python -m pytest -m "not slow" || failed="$$failed pytest"; \
	if [ -n "$$failed" ]; then echo "test-latest: failed:$$failed (see the drift list above)"; exit 1; fi; \
	echo "test-latest: every check passed on the newest releases"

# The suite on the lowest runtime dependencies pyproject.toml admits (numpy, scipy,
# matplotlib, pyuff at their lower bounds; the tools as pinned): the bounds are tested.
test-oldest:
	rm -rf .venv-oldest
	$(PYTHON) -m venv .venv-oldest
	$(PINNED) .venv-oldest/bin/python -m pip install --quiet --upgrade pip setuptools
	.venv-oldest/bin/python .ci/pins.py oldest > .venv-oldest/constraints.txt
	PIP_CONSTRAINT=$(CURDIR)/.venv-oldest/constraints.txt .venv-oldest/bin/python -m pip install \
	  --quiet -e '.[test,docs]'
	.venv-oldest/bin/python -m pip list --format=freeze | grep -iE '^(numpy|scipy|matplotlib|pyuff)=='
	PIP_CONSTRAINT=$(CURDIR)/.venv-oldest/constraints.txt .venv-oldest/bin/python -m pytest -m "not slow"

# Rewrite constraints.txt from a fresh install of the newest releases (then run
# `make test` and commit both when it passes).
lock:
	rm -rf .venv-lock
	$(PYTHON) -m venv .venv-lock
	.venv-lock/bin/python -m pip install --quiet --upgrade pip setuptools
	.venv-lock/bin/python -m pip install --quiet -e '.[test,docs]'
	.venv-lock/bin/python .ci/pins.py lock
	rm -rf .venv-lock

# The documentation site (Sphinx, warnings as errors; the gallery runs examples/).
docs: $(STAMP)
	$(PY) -m sphinx -b html -W --keep-going docs docs/_build/html
	@echo "open docs/_build/html/index.html"

# A wheel and an sdist in dist/.
dist: $(STAMP)
	$(PINNED) $(PY) -m build --outdir dist .

bench: $(STAMP)
	$(PY) benchmarks/bench_identify.py

clean:
	rm -rf $(VENV) .venv-latest .venv-oldest .venv-lock demo-output build dist src/*.egg-info \
	  docs/_build docs/auto_examples docs/api docs/benchmarks docs/changelog.md \
	  docs/sg_execution_times.rst
