"""Assignment 09_humanoid's tests as data (the visible tests and the hidden ones): the feet-clearance and
action-smoothness kernels on the visible cases and on 20 hidden random cases each, compared with the
reference's values; the return type (a Python float) and the ValueError on shapes that differ are
checked in the grader."""

from __future__ import annotations

import numpy as np

from course_lib.grading_specs import Check, Spec, Test, array


def _clear(id_: str, about: str, heights, speeds, target: float = 0.08, sigma: float = 0.01) -> dict:
    return {"id": id_, "about": about, "call": "feet_clearance_reward", "args": [heights, speeds, target, sigma]}


_rng = np.random.default_rng(0)
CLEARANCE_TASKS: list[dict] = [
    _clear("fc_rest", "feet_clearance_reward with the feet at rest", [0.0, 0.0], [0.0, 0.0]),
    _clear("fc_target", "a swinging foot at the target height", [0.08, 0.0], [1.0, 0.0]),
    _clear("fc_drag", "a dragged foot", [0.0, 0.0], [1.0, 0.0]),
    *[
        _clear(f"fc_random{k}", "feet_clearance_reward on hidden feet", array(h), array(v))
        for k, (h, v) in enumerate((_rng.uniform(0, 0.2, 2), _rng.uniform(0, 2, 2)) for _ in range(20))
    ],
    _clear("fc_type", "feet_clearance_reward of one foot", [0.1], [0.5]),
    _clear("fc_other", "feet_clearance_reward with its own target and sigma", [0.0], [2.0], 0.1, 0.02),
]


def _clearance(c: Check) -> None:
    c.require(c.scalar("fc_rest") == 1.0, "feet at rest cost nothing (exactly 1.0)")
    c.require(c.scalar("fc_drag") < 0.6, "dragging a foot is penalised")
    c.require(type(c.value("fc_type")) is float, "feet_clearance_reward must return a Python float")
    for task in [t["id"] for t in CLEARANCE_TASKS]:
        c.scalar(task)
        c.close(task)


def _smooth(id_: str, about: str, action, previous) -> dict:
    return {
        "id": id_,
        "about": about,
        "call": "action_smoothness_reward",
        "args": [array(action), array(previous), 0.5],
    }


_rng = np.random.default_rng(1)
SMOOTHNESS_TASKS: list[dict] = [
    _smooth("as_still", "action_smoothness_reward of an unchanged action", np.zeros(18), np.zeros(18)),
    _smooth("as_half", "action_smoothness_reward of a 0.5 step", np.full(4, 0.5), np.zeros(4)),
    *[
        _smooth(f"as_random{k}", "action_smoothness_reward on hidden actions", *_rng.uniform(-1, 1, (2, 18)))
        for k in range(20)
    ],
    {**_smooth("as_shapes", "actions of different shapes", np.zeros(3), np.zeros(4)), "catch": True},
]


def _smoothness(c: Check) -> None:
    c.require(c.scalar("as_still") == 1.0, "an unchanged action costs nothing (exactly 1.0)")
    for task in [t["id"] for t in SMOOTHNESS_TASKS if not t.get("catch")]:
        c.scalar(task)
        c.close(task)
    c.require(c.raised("as_shapes", "ValueError"), "different shapes must raise ValueError")


SPEC = Spec(
    "09_humanoid",
    hide=["envs/humanoid_rewards.py"],
    tests=[
        Test("test_feet_clearance", CLEARANCE_TASKS, _clearance),
        Test("test_action_smoothness", SMOOTHNESS_TASKS, _smoothness),
    ],
)
