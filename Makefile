# Set-up is part of every target: a fresh clone needs only `make run` or `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
OUT    ?= runs/paper-step
# the fast suite's processes (pytest-xdist; each test file stays in one process)
TEST_WORKERS ?= 2

.PHONY: run test test-all lint bench docs install bytecode clean help

help:
	@echo "make run        set up .venv, install, run the paper's step comparison (configs/paper/step.yaml)"
	@echo "make test       set up, then the fast test suite (TEST_WORKERS=2 processes)"
	@echo "make test-all   set up, then every test including the slow ones (many seeds)"
	@echo "make lint       set up, then ruff (lint and format check), mypy and the layers' import contract"
	@echo "make bench      set up with the benchmark extras, then print the speed table (a few minutes)"
	@echo "make docs       set up with the docs extras, write docs/outputs.md and docs/reference/, build the site into site/ (mkdocs --strict)"
	@echo "make clean      remove .venv and build artefacts"

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	@touch $(STAMP)

install: $(STAMP)

# the package's bytecode, compiled once: where the environment does not write it (PYTHONDONTWRITEBYTECODE),
# every mpc-depth process would compile each module again (about 0.15 s a process; the tests start hundreds)
bytecode: $(STAMP)
	@$(BIN)/python -m compileall -q mpc_depth

run: bytecode
	$(BIN)/mpc-depth run configs/paper/step.yaml --out $(OUT) --force

test: bytecode
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist loadfile

test-all: bytecode
	$(BIN)/python -m pytest -q -m ""

# the same checks as .pre-commit-config.yaml, on the whole tree
LINT_PATHS := mpc_depth tests tools benchmarks docs examples
lint: $(STAMP)
	$(BIN)/ruff check $(LINT_PATHS)
	$(BIN)/ruff format --check $(LINT_PATHS)
	$(BIN)/mypy
	$(BIN)/lint-imports

DOCS_STAMP := $(VENV)/.installed-docs

$(DOCS_STAMP): $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[dev,docs]'
	@touch $(DOCS_STAMP)

# the generated pages (docs/outputs.md, docs/reference/), then the site; any warning fails it
docs: $(DOCS_STAMP)
	$(BIN)/python docs/build.py
	$(BIN)/mkdocs build --strict

BENCH_STAMP := $(VENV)/.installed-bench

$(BENCH_STAMP): $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[dev,bench]'
	@touch $(BENCH_STAMP)

bench: $(BENCH_STAMP) bytecode
	$(BIN)/python benchmarks/bench.py

clean:
	rm -rf $(VENV) build dist *.egg-info mpc_depth.egg-info .pytest_cache docs/reference site
