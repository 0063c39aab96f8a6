# propwatch developer tasks. `make help` lists them.
SHELL := /bin/bash
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.DEFAULT_GOAL := help

.PHONY: help
help: ## list the targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | awk -F ':.*## ' '{printf "  make %-8s %s\n", $$1, $$2}'

$(STAMP): pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

.PHONY: install
install: $(STAMP) ## create the virtual environment and install propwatch with its test tools

.PHONY: run
run: $(STAMP) ## set up, migrate, seed the demo fleet into an empty database, serve on 127.0.0.1:PORT (default 8000)
	PROPWATCH_DEMO=1 $(VENV)/bin/propwatch serve --demo --host 127.0.0.1 --port $${PORT:-8000}

.PHONY: test
test: $(STAMP) ## run the whole test suite (lint first)
	$(MAKE) --no-print-directory lint
	$(PY) -m pytest

.PHONY: lint
lint: $(STAMP) ## ruff, mypy and hadolint (the Dockerfile)
	$(VENV)/bin/ruff check app tests bench
	$(VENV)/bin/mypy app
	$(VENV)/bin/hadolint Dockerfile

.PHONY: bench
bench: $(STAMP) ## run the benchmarks and print their results (see docs/benchmarks.md)
	$(PY) bench/read_speed.py

.PHONY: clean
clean: ## remove the virtual environment and caches
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache .hypothesis
