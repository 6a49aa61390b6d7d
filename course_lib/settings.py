"""Course-wide settings read from the environment.

``COURSE_QUICK=1`` shrinks every long budget (training steps, evaluation episodes) so
that the notebooks run in seconds under test. The test command sets it; a student
running JupyterLab gets the full budgets.
"""

from __future__ import annotations

import os
from typing import TypeVar

T = TypeVar("T")  # budget() returns what it is given: a number of steps, of episodes, a list ...
QUICK: bool = os.environ.get("COURSE_QUICK", "0").strip().lower() in {"1", "true", "yes"}


def budget(full: T, quick: T) -> T:
    """Return ``quick`` under ``COURSE_QUICK=1`` and ``full`` otherwise.

    Every notebook sizes its long work through this one call, e.g.
    ``TOTAL_STEPS = course_lib.budget(full=100_000, quick=2_000)``.
    """
    return quick if QUICK else full
