PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
# two stamps: the base install (what `cricket` needs: make reproduce, figures, urdf) and
# the developer install on top of it ([dev]: pytest, hypothesis, ruff and Ray, so the
# tests exercise the real Ray executor).  Each is redone when pyproject.toml changes.
BASE := $(VENV)/.installed-base
DEV := $(VENV)/.installed-dev

.PHONY: install install-dev test test-all reproduce timestep tuned figures gallery bench lint format urdf clean

install: $(BASE)

install-dev: $(DEV)

$(BASE): pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e .
	touch $@

$(DEV): $(BASE)
	$(BIN)/pip install -q -e '.[dev]'
	touch $@

# CRICKET_REQUIRE_RAY: the Ray executor's test fails, not skips, when Ray is missing.
# Two pytest workers, one test file each at a time (module fixtures stay in one process):
# about 1.7 min instead of 3 on 2 cores.
TEST_JOBS ?= 2
test: install-dev
	CRICKET_REQUIRE_RAY=1 $(BIN)/pytest -m "not slow" -n $(TEST_JOBS) --dist loadfile

test-all: install-dev
	CRICKET_REQUIRE_RAY=1 $(BIN)/pytest

reproduce: install
	$(BIN)/cricket reproduce --config configs/paper.toml --out results --report docs/RESULTS.md

figures: install
	$(BIN)/cricket figures --results results --out results/figures

gallery: install
	$(BIN)/cricket figures --results results --out results/figures --gallery docs/gallery

timestep: install
	$(BIN)/cricket timestep --config configs/paper.toml --out results/timestep --report docs/RESULTS.md --gallery docs/gallery

tuned: install
	$(BIN)/cricket tuned --tuned configs/tuned.toml --out results/tuned --report docs/RESULTS.md --gallery docs/gallery $(foreach d,results/paper results/dense,$(if $(wildcard $(d)),--reuse $(d)))

bench: install
	$(BIN)/python -m cricket_batch.study.bench --out results/bench.json

lint: install-dev
	$(BIN)/ruff check cricket_batch tests
	$(BIN)/ruff format --check cricket_batch tests

format: install-dev
	$(BIN)/ruff format cricket_batch tests
	$(BIN)/ruff check --fix cricket_batch tests

urdf: install
	$(BIN)/python -m cricket_batch.model.urdfgen --config configs/default.toml

columns: install
	$(BIN)/python -m cricket_batch.study.row --out docs/COLUMNS.md

clean:
	rm -rf results
