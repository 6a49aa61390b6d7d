"""Assignment 02_robots_2d's tests as data (the visible tests and the hidden ones): the shaping term, its
telescoping sum and the underwater landing terms, each compared with the reference's value."""

from __future__ import annotations

from typing import Any

from course_lib.grading_specs import Check, Spec, Test, array


def _task(id_: str, about: str, call: str, *args, **kwargs) -> dict:
    task: dict[str, Any] = {"id": id_, "about": about, "call": call, "args": list(args)}
    if kwargs:
        task["kwargs"] = kwargs
    return task


SHAPING_TASKS: list[dict] = [
    _task("sh_visible", "shaping(1.0, 2.0, 0.5)", "shaping", 1.0, 2.0, 0.5),
    _task("sh_visible2", "shaping(0.0, 3.0, 0.9)", "shaping", 0.0, 3.0, 0.9),
    _task("sh_arrays", "shaping on numpy arrays", "shaping", array([1.0, -2.0]), array([0.0, 4.0]), 1.0),
    _task("sh_same", "shaping between states of the same potential", "shaping", -0.5, -0.5, 0.99),
]


def _shaping(c: Check) -> None:
    for task in ("sh_visible", "sh_visible2", "sh_same"):
        c.scalar(task)
        c.close(task)
    c.close("sh_arrays", what=" (one value per state)")


REWARDS, POTENTIALS = [1.0, 0.0, -1.0, 2.0], [0.5, 1.0, -2.0, 0.0, 3.0]
RETURN_TASKS: list[dict] = [
    _task("dr_visible", "discounted_return on the visible episode", "discounted_return", REWARDS, 0.9),
    _task("sr_visible", "shaped_return on the visible episode", "shaped_return", REWARDS, POTENTIALS, 0.9),
    _task("tel_visible", "telescoped on the visible potentials", "telescoped", POTENTIALS, 0.9),
    _task("sr_gamma1", "shaped_return with gamma = 1", "shaped_return", [0.0, 0.0, 0.0], [1.0, 2.0, 3.0, 4.0], 1.0),
    _task("tel_gamma1", "telescoped with gamma = 1", "telescoped", [1.0, 2.0, 3.0, 4.0], 1.0),
    _task("sr_round_trip", "shaped_return of a round trip", "shaped_return", [2.0, -1.0], [0.0, 5.0, 0.0], 0.5),
    _task("dr_round_trip", "discounted_return of a hidden episode", "discounted_return", [2.0, -1.0], 0.5),
    _task("dr_empty", "discounted_return of an empty episode", "discounted_return", [], 0.9),
]


def _returns(c: Check) -> None:
    for task in [t["id"] for t in RETURN_TASKS]:
        c.scalar(task)
        c.close(task)
    gap = c.scalar("sr_visible") - c.scalar("dr_visible")
    c.require(abs(gap - c.scalar("tel_visible")) < 1e-6, "shaped - plain return must equal the telescoped closed form")


LANDING_TASKS: list[dict] = [
    _task("lr_fast", "landing_reward(2.0, 0.0): too fast, on the flag", "landing_reward", 2.0, 0.0),
    _task("lr_soft", "landing_reward(0.5, 0.3)", "landing_reward", 0.5, 0.3),
    _task("lr_away", "landing_reward(0.5, 3.0)", "landing_reward", 0.5, 3.0),
    _task("lr_limits", "landing_reward at both limits", "landing_reward", 1.0, 1.0),
    _task("lr_just_fast", "landing_reward just too fast", "landing_reward", 1.01, 5.0),
    _task(
        "lr_penalty",
        "landing_reward with its own limit and penalty",
        "landing_reward",
        0.8,
        1.5,
        max_speed=0.5,
        crash_penalty=50.0,
    ),
    _task(
        "lr_bonus",
        "landing_reward with its own tolerance and bonus",
        "landing_reward",
        0.2,
        1.5,
        tolerance=2.0,
        bonus=10.0,
    ),
]


def _landing(c: Check) -> None:
    for task in [t["id"] for t in LANDING_TASKS]:
        c.scalar(task)
        c.close(task, atol=1e-9, rtol=1e-9)


SPEC = Spec(
    "02_robots_2d",
    tests=[
        Test("test_shaping", SHAPING_TASKS, _shaping),
        Test("test_returns", RETURN_TASKS, _returns),
        Test("test_landing_reward", LANDING_TASKS, _landing),
    ],
)
