"""The hidden tests of the graded assignments, as data: for each test cell, the calls to make on the
student's functions (their inputs) and a check that compares what came back with the reference's
outputs, in the grader's process.

This package is grader-only: the sandbox that runs a student's notebook hides it
(``course_lib.grading_sandbox``), so neither the hidden inputs' construction nor the checks are visible
to the student's code. The reference outputs are computed from ``solutions/`` by the grader
(``course_lib.grading.reference_results``), never shipped anywhere.

An assignment is *converted* when ``SPECS`` names a module for it; the others are graded as before
(nbgrader runs the hidden tests in the notebook's kernel, behind ``GuardAnswers``).
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

SPECS = {
    "01_mdp": "course_lib.grading_specs.mdp",
    "01b_model_free": "course_lib.grading_specs.model_free",
    "02_robots_2d": "course_lib.grading_specs.robots_2d",
    "03_robots_3d": "course_lib.grading_specs.robots_3d",
    "09_humanoid": "course_lib.grading_specs.humanoid",
    "10_sim_to_real": "course_lib.grading_specs.sim_to_real",
    "04_dqn": "course_lib.grading_specs.dqn",
    "05_ppo": "course_lib.grading_specs.ppo",
    "06_sil": "course_lib.grading_specs.sil",
    "07_sac": "course_lib.grading_specs.sac",
    "08_td3": "course_lib.grading_specs.td3",
    "11_matrix": "course_lib.grading_specs.matrix",
    "12_evaluation": "course_lib.grading_specs.evaluation",
    "12b_train_to_aim": "course_lib.grading_specs.train_to_aim",
}


class Failed(AssertionError):
    """A check did not hold; its message is shown to the student (no expected value, no hidden input)."""


@dataclass
class Test:
    """One test cell: the tasks it needs and how to judge them."""

    grade_id: str
    tasks: list[dict]
    verify: Callable[[Check], None]


@dataclass
class Spec:
    assignment: str
    tests: list[Test]
    hide: list[str] = field(default_factory=list)  # course_lib modules holding the reference answers
    # Tests judged from files handed in beside the notebook (12b's checkpoint), in the grader's process:
    # the submission's folder -> (verdict by test id, None when passed; flags for the teacher). An
    # assignment with no tasks has none of its cells run.
    hand_in: Callable[[Path], tuple[dict[str, str | None], list[str]]] | None = None

    def tasks(self) -> list[dict]:
        return [task for test in self.tests for task in test.tasks]


def load(assignment: str) -> Spec | None:
    """The converted assignment's spec, or None for an assignment graded the old way."""
    name = SPECS.get(assignment)
    if name is None:
        return None
    return importlib.import_module(name).SPEC


def array(values: Any, dtype: str = "float64") -> dict:
    """A numpy array input."""
    values = np.asarray(values)
    return {"$array": values.tolist(), "dtype": dtype}


class Check:
    """What one test's ``verify`` reads: the student's outputs and the reference's, by task id."""

    def __init__(self, student: dict[str, Any], reference: dict[str, Any], describe: dict[str, str]):
        self.student, self.reference, self.describe = student, reference, describe

    def value(self, task: str, out: str = "return") -> Any:
        result = self.student.get(task)
        name = self.describe.get(task, task)
        if result is None:
            raise Failed(f"{name}: no result came back")
        if "error" in result:
            raise Failed(f"{name}: {result['error']}")
        values = result["value"]
        if out not in values:
            raise Failed(f"{name}: no result came back")
        return values[out]

    def raised(self, task: str, kind: str) -> bool:
        """Did the student's call of a ``catch`` task raise ``kind`` (or an exception derived from it)?"""
        names = self.value(task, "raised")
        return isinstance(names, list) and kind in names

    def ref(self, task: str, out: str = "return") -> Any:
        result = self.reference[task]
        if "error" in result:
            raise RuntimeError(f"the reference fails on {task}: {result['error']}")
        return result["value"][out]

    def numbers(self, task: str, out: str = "return", shape: tuple | None = None) -> np.ndarray:
        """The output as a float array, refused unless it is numbers (of ``shape`` when given)."""
        value = self.value(task, out)
        name = self.describe.get(task, task)
        try:
            result = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise Failed(f"{name}: expected numbers, got {_kind(value)}") from None
        if shape is not None and result.shape != tuple(shape):
            raise Failed(f"{name}: expected shape {tuple(shape)}, got {result.shape}")
        return result

    def scalar(self, task: str, out: str = "return") -> float:
        result = self.numbers(task, out)
        if result.size != 1:
            raise Failed(f"{self.describe.get(task, task)}: expected one number, got shape {result.shape}")
        return float(result.reshape(()))

    def close(self, task: str, out: str = "return", atol: float = 1e-8, rtol: float = 1e-5, what: str = "") -> None:
        """The output matches the reference's (same shape, np.allclose)."""
        reference = np.asarray(self.ref(task, out), dtype=float)
        mine = self.numbers(task, out, shape=reference.shape if reference.ndim else None)
        if mine.size != reference.size:
            raise Failed(f"{self.describe.get(task, task)}: expected {reference.size} number(s), got {mine.size}")
        mine = mine.reshape(reference.shape)
        if not np.all(np.isfinite(mine)):
            raise Failed(f"{self.describe.get(task, task)}{what}: the result holds NaN or infinite values")
        if not np.allclose(mine, reference, atol=atol, rtol=rtol):
            worst = float(np.max(np.abs(mine - reference)))
            raise Failed(f"{self.describe.get(task, task)}{what}: wrong values (off by up to {worst:.3g})")

    def require(self, condition: bool, message: str) -> None:
        if not condition:
            raise Failed(message)


def _kind(value: Any) -> str:
    if isinstance(value, (list, tuple)):
        return f"a {type(value).__name__} of {len(value)}"
    return type(value).__name__ if not hasattr(value, "name") else str(value)


def is_integer(value: Any) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def finite(x: float) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)
