import os
from pathlib import Path

import pytest

# Headless and quick: the same settings the README's test command uses.
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("COURSE_QUICK", "1")
os.environ.setdefault("MPLBACKEND", "Agg")

# Under pytest-xdist (make test runs `pytest -n auto`) each worker is a process on its share of the
# cores; torch (and the kernels and commands the tests start, which inherit this) would otherwise
# run as many threads as there are cores in every worker, N workers x N threads fighting for N cores.
if os.environ.get("PYTEST_XDIST_WORKER_COUNT"):
    _share = max(1, (os.cpu_count() or 1) // int(os.environ["PYTEST_XDIST_WORKER_COUNT"]))
    os.environ.setdefault("OMP_NUM_THREADS", str(_share))  # read by torch when it loads

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def repo_root() -> Path:
    return ROOT
