import os
from pathlib import Path

import pytest

# Headless and quick: the same settings the README's test command uses.
os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("COURSE_QUICK", "1")
os.environ.setdefault("MPLBACKEND", "Agg")

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def repo_root() -> Path:
    return ROOT
