# The course's two entry points: `make lab` (set up and open the course) and
# `make test` (set up when needed and run every test). Both create .venv on first use.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
PORT ?= 8888
# Tools the tests start (alembic for nbgrader, jupyter kernels) come from the venv.
export PATH := $(abspath $(BIN)):$(PATH)

.PHONY: lab teach test test-fast setup demo release clean git-filter

setup: $(STAMP)

# torch first, pinned to the CPU build; a bare `torch` would pull a multi-GB CUDA build.
$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet "torch==2.13.0"
	$(BIN)/python -m pip install --quiet -e ".[test,cluster]"
	@$(MAKE) --no-print-directory git-filter
	@touch $(STAMP)

# JupyterLab saves outputs into the notebooks; nbstripout, as a git filter, keeps them out of
# commits (and out of `git diff`); --keep-id keeps the cell ids nbgrader's release relies on. The
# kernel also writes metadata.language_info (Python's version, ...) into a notebook it runs:
# stripped too, so a chapter only opened and run stays clean in `git status` (the kernelspec stays:
# JupyterLab starts the kernel it names). The committed notebooks are this filter's output
# (tests/test_notebook_filter.py). Only in a git checkout: an unpacked archive has nothing to filter.
NBSTRIPOUT_ARGS = --keep-id --extra-keys metadata.language_info
git-filter:
	@if git rev-parse --is-inside-work-tree >/dev/null 2>&1; then \
		$(BIN)/nbstripout --install --attributes .gitattributes && \
		git config filter.nbstripout.clean "'$(abspath $(BIN))/python' -m nbstripout $(NBSTRIPOUT_ARGS)" && \
		echo "nbstripout: notebooks are committed without outputs"; \
	else echo "nbstripout: not a git checkout, no filter installed"; fi

# JupyterLab on the repository, opening chapter 00; notebooks/ holds the chapters, exercises/ the
# graded assignments. The student's view: nbgrader's instructor tools are off (.jupyter-student/).
LAB_ARGS = --notebook-dir=. --LabApp.default_url=/lab/tree/notebooks/00_welcome.ipynb \
	--ip=127.0.0.1 --port=$(PORT) $$( [ "$$(id -u)" = 0 ] && echo --allow-root )

lab: $(STAMP)
	JUPYTER_CONFIG_PATH="$(CURDIR)/.jupyter-student" $(BIN)/jupyter lab $(LAB_ARGS)

# The same with nbgrader's Formgrader, Create Assignment and course tools (docs/teaching.md).
teach: $(STAMP)
	$(BIN)/jupyter lab $(LAB_ARGS)

# Every test: lint (ruff check), format (ruff format --check) and types (mypy), then unit and
# integration tests, then every notebook and solution run top to bottom on a fresh kernel,
# with COURSE_QUICK=1 shrinking the long budgets. No MUJOCO_GL: as for a user, `import course_lib`
# picks EGL or OSMesa on a machine without a display (course_lib/rendering_backend.py).
# Tests and notebooks run on every core (pytest-xdist: WORKERS=auto is one worker per core; WORKERS=0
# runs them one after another in one process); --dist loadgroup keeps tests that share a result
# (an xdist_group mark, tests/test_grading.py) on one worker. OMP_NUM_THREADS=1: one torch thread per kernel.
WORKERS ?= auto
XDIST = -n $(WORKERS) --dist loadgroup

test: $(STAMP)
	$(BIN)/ruff check course_lib tests benchmarks
	$(BIN)/ruff format --check course_lib tests benchmarks
	$(BIN)/mypy course_lib
	COURSE_QUICK=1 $(BIN)/python -m pytest -q $(XDIST) tests
	COURSE_QUICK=1 OMP_NUM_THREADS=1 $(BIN)/python -m pytest -q $(XDIST) --nbmake --nbmake-timeout=600 notebooks/ solutions/

demo: $(STAMP)
	$(BIN)/python -m course_lib demo

# Regenerate the student release exercises/ from the instructor source solutions/.
release: $(STAMP)
	$(BIN)/python -m course_lib release

clean:
	rm -rf $(VENV) outputs .pytest_cache
