# Set-up is part of every target: a fresh clone needs only `make run` or `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
OUT    ?= runs/paper-step

.PHONY: run test test-all check-solvers install clean help

help:
	@echo "make run        set up .venv, install, run the paper's step comparison (configs/paper/step.yaml)"
	@echo "make test       set up, then the fast test suite"
	@echo "make test-all   set up, then every test including the slow ones (many seeds)"
	@echo "make clean      remove .venv and build artefacts"

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	@touch $(STAMP)

install: $(STAMP)

run: $(STAMP)
	$(BIN)/mpc-depth run configs/paper/step.yaml --out $(OUT) --force

test: $(STAMP)
	$(BIN)/python -m pytest -q

test-all: $(STAMP)
	$(BIN)/python -m pytest -q -m ""

clean:
	rm -rf $(VENV) build *.egg-info mpc_depth.egg-info .pytest_cache
