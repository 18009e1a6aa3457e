PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install test test-all reproduce figures gallery bench lint format urdf clean

install: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[dev]'
	touch $(STAMP)

test: install
	$(BIN)/pytest -m "not slow"

test-all: install
	$(BIN)/pytest

reproduce: install
	$(BIN)/cricket reproduce --config configs/paper.toml --out results --report docs/RESULTS.md

figures: install
	$(BIN)/cricket figures --results results --out results/figures

gallery: install
	$(BIN)/cricket figures --results results --out results/figures --gallery docs/gallery

bench: install
	$(BIN)/python -m cricket_batch.study.bench --out results/bench.json

lint: install
	$(BIN)/ruff check cricket_batch tests
	$(BIN)/ruff format --check cricket_batch tests

format: install
	$(BIN)/ruff format cricket_batch tests
	$(BIN)/ruff check --fix cricket_batch tests

urdf: install
	$(BIN)/python -m cricket_batch.model.urdfgen --config configs/default.toml

clean:
	rm -rf results
