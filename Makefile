# railvib: `make serve` runs the service on the embedded default, `make test` the suite.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
# pytest-xdist processes (the machine has 2 cores); tests that share the Redis test
# database run in one of them (xdist group "redis", tests/conftest.py); the work units are
# handed out in the order tests/conftest.py gives them (costliest first), not by size
PYTEST_WORKERS ?= 2
XDIST := -n $(PYTEST_WORKERS) --dist loadgroup --no-loadscope-reorder
PYTEST_ARGS ?=

# plotly.js's basic bundle for the web page, vendored from the npm registry at build time
# (without it the page falls back to the full bundle inside the plotly Python package)
PLOTLY_JS := 4.1.1
PLOTLY_SHA256 := 99784e3abfb07b142a15e521a439e6d9addceadb3f79553fd24c72774f0649ba
VENDOR := app/static/vendor/plotly-basic.min.js

.PHONY: serve test test-fast lint typecheck bench clean vendor

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $(STAMP)

vendor: $(VENDOR)

$(VENDOR):
	mkdir -p app/static/vendor
	cd app/static/vendor && rm -rf package \
	  && npm pack --silent plotly.js-basic-dist-min@$(PLOTLY_JS) >/dev/null \
	  && tar xzf plotly.js-basic-dist-min-$(PLOTLY_JS).tgz \
	  && echo "$(PLOTLY_SHA256)  package/plotly-basic.min.js" | sha256sum -c --quiet \
	  && mv package/plotly-basic.min.js plotly-basic.min.js && mv package/LICENSE LICENSE.plotly.txt \
	  && rm -rf package plotly.js-basic-dist-min-$(PLOTLY_JS).tgz \
	  || { rm -rf package *.tgz; echo "plotly.js not vendored: the page uses the plotly package's bundle"; }

serve: $(STAMP) vendor
	$(BIN)/railvib serve

# Python's bytecode cache stays on for the suite even where the environment turns it off
# (PYTHONDONTWRITEBYTECODE=1): without it every pytest process rewrites the asserts of
# every test module from source, and every service and CLI process compiles app/ and
# solver/ again (collecting tests/test_[st]*.py: 12.2-13.2 s of CPU without the cache,
# 7.3-7.7 s with it, load ~4). __pycache__/ is in .gitignore.
NO_DONTWRITE := PYTHONDONTWRITEBYTECODE=

# mypy runs beside pytest (its ~20 s of one core on a clean checkout, where there is no
# .mypy_cache, overlap the suite's waits for services and its last tests); its output is
# printed once it is done, and either failing fails the target
test: $(STAMP) vendor
	$(BIN)/ruff check .
	@$(BIN)/mypy > .mypy.out 2>&1 & mypy=$$!; \
	$(NO_DONTWRITE) $(BIN)/pytest -q $(XDIST) --durations=25 --durations-cpu=25 $(PYTEST_ARGS); \
	status=$$?; wait $$mypy; typed=$$?; echo "$(BIN)/mypy"; cat .mypy.out; rm -f .mypy.out; \
	[ $$status -eq 0 ] && [ $$typed -eq 0 ]

# the suite without the tests that start a real service or take long (-m to choose)
test-fast: $(STAMP)
	$(NO_DONTWRITE) $(BIN)/pytest -q $(XDIST) -m "not service and not slow"

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(MAKE) --no-print-directory typecheck

# static types: mypy with the configuration in pyproject.toml ([tool.mypy])
typecheck: $(STAMP)
	$(BIN)/mypy

bench: $(STAMP)
	for f in benchmarks/bench_*.py; do echo "== $$f"; $(BIN)/python $$f || exit 1; done

clean:
	rm -rf $(VENV) data .pytest_cache
