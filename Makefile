# Two commands: `make run` (the main job) and `make test` (the test suite).
# Each creates .venv and installs the package when it is missing.
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# A local wheel directory (if this machine has one) lets pip take the CPU build of torch.
FIND_LINKS := $(if $(wildcard /opt/wheels),--find-links /opt/wheels,)

.PHONY: run test lint docs bench clean

$(STAMP): pyproject.toml constraints.txt
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet $(FIND_LINKS) -c constraints.txt -e ".[dev]"
	touch $(STAMP)

run: $(STAMP)
	$(VENV)/bin/covering experiment pinball-offline --out runs

test: $(STAMP)
	$(PY) -m pytest -q -m "not slow"

lint: $(STAMP)
	$(VENV)/bin/ruff check src tests benchmarks

# The API reference, generated from the docstrings into docs/api (tests/test_api_docs.py
# builds it too, so CI fails when it breaks)
docs: $(STAMP)
	$(VENV)/bin/pdoc covering -o docs/api

bench: $(STAMP)
	$(VENV)/bin/covering sweep eigen-benchmark --out runs/eigen-benchmark --resume
	$(VENV)/bin/covering report runs/eigen-benchmark

clean:
	rm -rf $(VENV) build *.egg-info src/*.egg-info
