# The two commands a newcomer types: `make demo` and `make test`.
# Each creates .venv if it is missing and installs the package (editable) with
# what it needs; the install is skipped when pyproject.toml has not changed.

# Python 3.11 when it is on the PATH, else whatever python3 is (>= 3.11 needed).
PYTHON ?= $(shell command -v python3.11 2>/dev/null || echo python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-dev
DEMO_DIR ?= demo-output
BENCH_ARGS ?=
# The documentation (Sphinx, docs/conf.py): a fresh build (-E), warnings are errors.
DOCS_BUILD = $(BIN)/sphinx-build -E -W --keep-going -q -b html docs docs/_build/html

.PHONY: demo test test-fast lint typecheck pytest bench clean docs browser fuzz

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/smarttire demo $(DEMO_DIR)

test: $(STAMP) browser
	$(BIN)/ruff check src tests $(wildcard benchmarks) examples
	$(BIN)/mypy
	$(BIN)/python -m pytest
	$(DOCS_BUILD)

# Everything but the tests marked slow (over about 5 s: the demo's), for a quick look.
test-fast: $(STAMP)
	$(BIN)/ruff check src tests $(wildcard benchmarks) examples
	$(BIN)/python -m pytest -m "not slow"

# The browser test (tests/test_report_browser.py) opens the HTML report in Debian's
# headless chromium through chromedriver: installed here with apt-get when missing and
# running as root (CI is); otherwise the test skips and says why (on CI it fails).
BROWSER_PACKAGES := chromium chromium-driver
browser:
	@if ! command -v chromium >/dev/null || ! command -v chromedriver >/dev/null; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    echo "browser: installing $(BROWSER_PACKAGES) with apt-get"; \
	    apt-get update -q >/dev/null && \
	    DEBIAN_FRONTEND=noninteractive apt-get install -y -q $(BROWSER_PACKAGES) >/dev/null \
	      || echo "browser: apt-get could not install $(BROWSER_PACKAGES)"; \
	  else \
	    echo "browser: no chromium or chromedriver and not root: the browser test will skip"; \
	  fi; \
	fi

# The fuzzing harness (tests/fuzz) at 10^4 cases; prints the counts of tracebacks,
# hangs over 10 s and cases over 1 GB of RSS (`make test` runs a few cases).
FUZZ_CASES ?= 10000
fuzz: $(STAMP)
	FUZZ_CASES=$(FUZZ_CASES) FUZZ_REPORT=fuzz-report.json $(BIN)/python -m pytest -q \
		-p no:cacheprovider tests/fuzz
	$(BIN)/python -m tests.fuzz.harness fuzz-report.json

docs: $(STAMP)
	$(DOCS_BUILD)
	@echo "docs: docs/_build/html/index.html"

bench: $(STAMP)
	$(BIN)/python benchmarks/run_all.py $(BENCH_ARGS)

clean:
	rm -rf $(VENV) $(DEMO_DIR) .pytest_cache .mypy_cache .ruff_cache .hypothesis fuzz-report.json
