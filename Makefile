# Two commands do all set-up on a fresh machine (see README):
#   make demo   -- create .venv if needed, install, check and run examples/tapping.hrc (headless)
#   make test   -- create .venv if needed, install, run the whole test suite
# '.[dev]' includes every extra ('all': sim, learn, view, study); the core alone is lark+numpy+pygls.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.hrcdsl-installed

.PHONY: demo test lint bench clean mutation browser sysdeps

# mutation testing (docs/testing.md): a seeded sample of each module's mutants in
# `make test`, every mutant in `make mutation`
MUTATION_SAMPLE ?= 4
MUTATION_SEED   ?= 20

$(STAMP): pyproject.toml constraints.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -c constraints.txt -e '.[dev,cluster]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/hrcdsl check examples/tapping.hrc
	$(VENV)/bin/hrcdsl run examples/tapping.hrc

test: $(STAMP) sysdeps
	$(PY) -m ruff check hrcdsl tests bench
	$(PY) -m mypy
	$(PY) -m pytest
	$(PY) tests/mutation/mutate.py --sample $(MUTATION_SAMPLE) --seed $(MUTATION_SEED) --check

mutation: $(STAMP)
	$(PY) tests/mutation/mutate.py --check --json mutation-report.json

lint: $(STAMP)
	$(PY) -m ruff check hrcdsl tests bench
	$(PY) -m mypy

clean:
	rm -rf $(VENV) build *.egg-info

# Debian packages the tests use, installed when missing and we are root with apt
# (otherwise their tests skip loudly): Chromium and its driver for the web-viewer
# test (tests/view/test_browser.py), Graphviz's dot for `hrcdsl graph --format svg`.
APT_PKGS = $(shell command -v chromium >/dev/null && command -v chromedriver >/dev/null || echo chromium chromium-driver) \
           $(shell command -v dot >/dev/null || echo graphviz)
sysdeps:
	@[ -z "$(strip $(APT_PKGS))" ] || \
	{ [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null && \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(APT_PKGS); } || \
	echo "!!! $(APT_PKGS) missing and not installable here: the browser / SVG tests will be SKIPPED"

browser: sysdeps
