# The two set-up commands: `make demo` and `make test`. Both create .venv when it is missing.
# Dependencies are installed at the tested versions of constraints.txt; `make test-latest`
# tries the newest releases in a separate venv (CONTRIBUTING.md, "Dependency versions").
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
TEST_STAMP := $(VENV)/.installed-test
LATEST := .venv-latest
CONSTRAINTS := constraints.txt

.PHONY: demo test browser fuzz test-latest constraints samples bench clean

$(BIN)/python:
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "error: $(PYTHON) not found (install Python 3.11 or run make PYTHON=python3)"; exit 2; }
	$(PYTHON) -m venv $(VENV)

$(STAMP): $(BIN)/python pyproject.toml $(CONSTRAINTS)
	$(BIN)/python -m pip install -q -c $(CONSTRAINTS) -e .
	touch $@

$(TEST_STAMP): $(BIN)/python pyproject.toml $(CONSTRAINTS)
	$(BIN)/python -m pip install -q -c $(CONSTRAINTS) -e '.[test]'
	touch $@ $(STAMP)

demo: $(STAMP)
	$(BIN)/robconf demo --out demo_out

test: $(TEST_STAMP) browser
	$(BIN)/python -m pytest -n 2 --dist loadfile

# The Chromium of the report's browser tests: found, or (root with apt-get) installed, saying so;
# otherwise what to install is printed and those tests skip (tests/browser.py).
browser: $(TEST_STAMP)
	$(BIN)/python tests/browser.py --install

# Exploratory fuzzing: new random examples each run, failures kept in .hypothesis/ (not part of make test).
fuzz: $(TEST_STAMP)
	ROBCONF_FUZZ=explore $(BIN)/python -m pytest tests/test_fuzz.py -q

# The suite against the newest releases of every dependency, in a venv of its own.
test-latest:
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "error: $(PYTHON) not found"; exit 2; }
	$(PYTHON) -m venv $(LATEST)
	$(LATEST)/bin/python -m pip install -q --upgrade pip
	$(LATEST)/bin/python -m pip install -q --upgrade --upgrade-strategy eager -e '.[test]'
	$(LATEST)/bin/python -m pip freeze --exclude-editable | diff $(CONSTRAINTS) - | grep '^[<>]' || true
	$(LATEST)/bin/python -m pytest -n 2 --dist loadfile

# Refresh constraints.txt from the newest releases, once `make test-latest` passed.
constraints: test-latest
	{ sed -n '1,2p' $(CONSTRAINTS); $(LATEST)/bin/python -m pip freeze --exclude-editable; } > $(CONSTRAINTS).new
	mv $(CONSTRAINTS).new $(CONSTRAINTS)

samples: $(STAMP)
	$(BIN)/python -m robconf.simulation.samples sample_logs

bench: $(STAMP)
	@for b in bench/bench_*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) $(LATEST) demo_out .pytest_cache
