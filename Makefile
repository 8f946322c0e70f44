# The two commands of the README: `make run` and `make test`. Everything else is underneath.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
INSTALLED := $(VENV)/.installed
HOST ?= 127.0.0.1
PORT ?= 8000

.PHONY: run test test-fast test-js docs install clips demo-clips db system-deps node-deps lint bench clean

run: install demo-clips db
	$(BIN)/perceptlab serve --host $(HOST) --port $(PORT) --experiments experiments

# The whole suite, as CI runs it (.ci/run): the page's unit tests in Node, then every Python test
# on every core (pytest-xdist; a module's tests stay on one worker, so a module's fixtures,
# such as its Chromium, start once), then alone the few that time a load of their own (marker
# serial). PYTEST_WORKERS=0 runs the first part in this one process.
PYTEST_WORKERS ?= auto
XDIST = -n $(PYTEST_WORKERS) --dist loadfile
test: install system-deps node-deps
	npm test
	$(BIN)/python -m pytest $(XDIST) -m "not serial" $(PYTEST_ARGS)
	$(BIN)/python -m pytest -m serial $(PYTEST_ARGS)

# SQLite only, no browser, no server or command-line processes, nothing that costs seconds by
# itself: a few minutes on two cores. The markers are set in tests/conftest.py and the test
# modules; the page's unit tests run too when node is here.
FAST := not browser and not postgres and not slow
test-fast: install
	$(BIN)/python -m pytest $(XDIST) -m "$(FAST)" $(PYTEST_ARGS)
	@if command -v node >/dev/null && command -v npm >/dev/null; then npm test; \
	else echo "note: node is missing: the page's unit tests (make test-js) did not run"; fi

# The page's unit tests (tests/js) in Node's test runner.
test-js: node-deps
	npm test

install: $(INSTALLED)

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(INSTALLED): pyproject.toml setup.py | $(BIN)/python
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,docs]'
	touch $@

demo-clips: install
	$(BIN)/perceptlab stimuli build experiments/demo.yaml

clips: install
	$(BIN)/perceptlab stimuli build experiments/*.yaml

db: install
	$(BIN)/perceptlab db upgrade

# The browser tests inject axe-core (package.json, pinned in package-lock.json) from
# node_modules into each participant screen; nothing is fetched by the browser.
AXE := node_modules/axe-core/axe.min.js
node-deps: $(AXE)

$(AXE): package.json package-lock.json
	@if ! command -v npm >/dev/null && [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq npm; fi
	npm ci --no-audit --no-fund
	touch $@

# Browser tests drive Debian's Chromium, proxy tests Debian's nginx, the replication bundle's
# analysis.R runs in Debian's R; install them when missing and we may (root). Without them those
# tests are skipped, saying why.
RLIB := /usr/lib/R/site-library
SYSTEM_DEPS := /usr/bin/chromium:chromium /usr/sbin/nginx:nginx /usr/bin/Rscript:r-base-core \
	$(RLIB)/afex:r-cran-afex $(RLIB)/emmeans:r-cran-emmeans $(RLIB)/lmerTest:r-cran-lmertest \
	$(RLIB)/pbkrtest:r-cran-pbkrtest
system-deps:
	@missing=""; for pair in $(SYSTEM_DEPS); do [ -x "$${pair%%:*}" ] || missing="$$missing $${pair##*:}"; done; \
	if [ -z "$$missing" ]; then :; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $$missing; \
	else echo "note: missing$$missing; their tests will be skipped (apt-get install$$missing)"; fi

LINTED := perceptlab server analysis stimuli migrations tests bench docs setup.py

# Python (ruff, mypy over analysis, server/design and server/store: [tool.mypy]), the page
# (eslint, prettier: package.json) and the documentation, built strictly.
lint: install node-deps
	$(BIN)/ruff format --check $(LINTED)
	$(BIN)/ruff check $(LINTED)
	$(BIN)/mypy
	npm run lint
	$(MAKE) docs

# The documentation site (docs/, mkdocs.yml) in site/; the reference is written from the code.
docs: install
	NO_MKDOCS_2_WARNING=1 DISABLE_MKDOCS_2_WARNING=true $(BIN)/mkdocs build --strict --quiet

bench: install
	$(BIN)/python bench/server.py

clean:
	rm -rf $(VENV) node_modules perceptlab.db perceptlab.db-wal perceptlab.db-shm stimuli/clips
