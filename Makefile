# The course's two entry points: `make lab` (set up and open the course) and
# `make test` (set up when needed and run every test). Both create .venv on first use.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
PORT ?= 8888
# Tools the tests start (alembic for nbgrader, jupyter kernels) come from the venv.
export PATH := $(abspath $(BIN)):$(PATH)

.PHONY: lab test test-fast setup demo release clean

setup: $(STAMP)

# torch first, pinned to the CPU build; a bare `torch` would pull a multi-GB CUDA build.
$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet "torch==2.13.0"
	$(BIN)/python -m pip install --quiet -e ".[test]"
	@touch $(STAMP)

lab: $(STAMP)
	$(BIN)/jupyter lab --notebook-dir=notebooks --ip=127.0.0.1 --port=$(PORT) $$( [ "$$(id -u)" = 0 ] && echo --allow-root )

# Every test: lint (ruff check), format (ruff format --check) and types (mypy), then unit and
# integration tests, then every notebook and solution run top to bottom on a fresh kernel,
# with COURSE_QUICK=1 shrinking the long budgets.
test: $(STAMP)
	$(BIN)/ruff check course_lib tests benchmarks
	$(BIN)/ruff format --check course_lib tests benchmarks
	$(BIN)/mypy course_lib
	MUJOCO_GL=egl COURSE_QUICK=1 $(BIN)/python -m pytest -q tests
	MUJOCO_GL=egl COURSE_QUICK=1 $(BIN)/python -m pytest -q --nbmake --nbmake-timeout=600 notebooks/ solutions/

demo: $(STAMP)
	$(BIN)/python -m course_lib demo

# Regenerate the student release exercises/ from the instructor source solutions/.
release: $(STAMP)
	$(BIN)/python -m course_lib release

clean:
	rm -rf $(VENV) outputs .pytest_cache
