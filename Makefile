# Set-up, build, run and test. `make run`, `make build` and `make test` each create the
# virtual environment and install the project first, so any works on a fresh clone: `run` and
# `build` the package alone (what running needs), `test` the package and the dev extra (pytest,
# pytest-xdist, playwright, libcosimpy, ecospy, hypothesis, pipx), added to the same environment.
VENV   ?= .venv
PYTHON ?= python3
PY      = $(VENV)/bin/python
STAMP   = $(VENV)/.installed-stamp
DEV_STAMP = $(VENV)/.installed-dev-stamp

.PHONY: install browser tbb strace build run test test-quick clean distclean

# the package (editable) and what it needs to run
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e .
	touch $@

# the package and the dev extra: what the tests need (after the package, so a change of
# pyproject.toml installs both again)
$(DEV_STAMP): $(STAMP)
	$(PY) -m pip install --quiet -e '.[dev]'
	touch $@

# a developer's set-up: everything `make test` installs into the environment
install: $(DEV_STAMP)

# headless Chromium renders the HTML report in the tests (Debian's package, as root)
browser:
	@command -v chromium >/dev/null 2>&1 || { \
	  echo "installing Debian's chromium for the report tests"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; }

# Ecos (PyPI ecospy, in the dev extra) runs the paper SSP in the interop tests; its binaries
# link Debian's libtbb12 (oneTBB), which the wheel does not ship (as root)
tbb:
	@dpkg -s libtbb12 >/dev/null 2>&1 || { \
	  echo "installing Debian's libtbb12 for Ecos"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libtbb12 >/dev/null; }

# strace lists the files an FMU opens in auvtrack check's self-contained check (as root)
strace:
	@command -v strace >/dev/null 2>&1 || { \
	  echo "installing Debian's strace for the self-contained check"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq strace >/dev/null; }

build: $(STAMP)
	$(VENV)/bin/auvtrack build

run: $(STAMP)
	$(VENV)/bin/auvtrack run

# the project's bytecode, written once: the tests start ~200 Python processes, and where
# PYTHONDONTWRITEBYTECODE is set each would compile the project's modules again
BYTECODE = $(PY) -m compileall -q auvtrack master fmus components tests >/dev/null

# every test, on every core (pytest-xdist: one worker per core; the FMUs are built once),
# in a private temporary folder that must be left as it was found (--leak-check); removed
# when every test passed, kept (and named) for a look when one failed
test: $(DEV_STAMP) browser tbb strace
	$(BYTECODE)
	@tmp=$$(mktemp -d -t auvtrack-test.XXXXXX); \
	TMPDIR=$$tmp $(PY) -m pytest -n auto --dist loadgroup --leak-check $(PYTEST_ARGS); \
	status=$$?; if [ $$status = 0 ]; then rm -rf $$tmp; else echo "test files kept in $$tmp"; fi; \
	exit $$status

# the inner loop: the components, the master on small test FMUs, the layout and the CLI's
# errors, none marked slow; the paper FMUs from the per-user build cache
QUICK = tests/components tests/master tests/test_layout.py tests/e2e/test_cli_errors.py
test-quick: $(DEV_STAMP)
	$(BYTECODE)
	$(PY) -m pytest -n auto --dist loadgroup --quick $(QUICK)

clean:
	rm -rf build out results .pytest_cache

distclean: clean
	rm -rf $(VENV) *.egg-info
