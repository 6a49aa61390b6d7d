"""Assignment 11_matrix's test as data: the per-leg increments wrapper, driven on a recording robot."""

from __future__ import annotations

import numpy as np

from course_lib.grading_specs import Check, Spec, Test

BOX = {"$env": "box6"}


def _wrapper(env, **kwargs):
    return {"$call": "PerLegIncrements", "args": [env], "kwargs": kwargs}


STEWART = {"$make": ["course_lib/Stewart-v0", {}]}
ACTIONS = [0, 2, 2, 2, 11, 12, 1, 3]
EXPECTED_SENT = np.array(
    [
        [0.2, 0.2, 0.2, 0.2, 0.2, 0.2],
        [0.5, 0.2, 0.2, 0.2, 0.2, 0.2],
        [0.8, 0.2, 0.2, 0.2, 0.2, 0.2],
        [1.0, 0.2, 0.2, 0.2, 0.2, 0.2],  # clipped at the top of the box
        [1.0, 0.2, 0.2, 0.2, 0.2, -0.1],
        [1.0, 0.2, 0.2, 0.2, 0.2, 0.2],
        [0.7, 0.2, 0.2, 0.2, 0.2, 0.2],
        [0.7, -0.1, 0.2, 0.2, 0.2, 0.2],
    ]
)
TASKS: list[dict] = [
    {
        "id": "stewart",
        "about": "PerLegIncrements on the Stewart platform",
        "let": {"e": _wrapper(STEWART, step=0.05)},
        "script": [["e", "reset", [], {"seed": 0}], ["e", "step", [2]]],
        "record": ["ret.0", "e.command"],
        "after": ["e.action_space.n"],
    },
    {
        "id": "box",
        "about": "PerLegIncrements(step=0.3, initial=0.2) on a 6-d box",
        "let": {"e": _wrapper(BOX, step=0.3, initial=0.2)},
        "script": [["e", "reset", [], {"seed": 0}]]
        + [["e", "step", [a]] for a in ACTIONS]
        + [["e", "step", [3]]] * 10
        + [["e", "reset", [], {"seed": 1}]],
        "record": ["ret.0", "e.command", "e.unwrapped.received"],
        "after": ["e.observation_space.low", "e.observation_space.high"],
    },
    {
        "id": "numpy_action",
        "about": "PerLegIncrements given a numpy integer action",
        "let": {"e": _wrapper(BOX, step=0.3, initial=0.2)},
        "script": [["e", "reset", [], {"seed": 0}], ["e", "step", [{"$array": 3, "dtype": "int64"}]]],
        "record": ["e.unwrapped.received"],
    },
    {
        "id": "per_leg",
        "about": "PerLegIncrements with an initial command per leg",
        "let": {"e": _wrapper(BOX, step=0.1, initial=[0.1, 0.2, 0.3, 0.4, 0.5, 2.0])},
        "script": [["e", "reset", [], {"seed": 0}]],
        "record": ["e.command"],
    },
    {
        "id": "bad_step0",
        "about": "step = 0",
        "catch": True,
        "call": "PerLegIncrements",
        "args": [BOX],
        "kwargs": {"step": 0.0},
    },
    {
        "id": "bad_step",
        "about": "step < 0",
        "catch": True,
        "call": "PerLegIncrements",
        "args": [BOX],
        "kwargs": {"step": -0.1},
    },
    {
        "id": "bad_space",
        "about": "a Discrete action space",
        "catch": True,
        "call": "PerLegIncrements",
        "args": [{"$make": ["CartPole-v1", {}]}],
    },
]


def _records(c: Check, task: str) -> list[dict]:
    records = c.value(task, "records")
    c.require(isinstance(records, list) and all(isinstance(r, dict) for r in records), f"{c.describe[task]}: no record")
    return records


def _arr(c: Check, task: str, value, what: str) -> np.ndarray:
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise AssertionError(f"{c.describe[task]}: {what} is not numbers") from None


def _increments(c: Check) -> None:
    n = c.value("stewart", "e.action_space.n")
    c.require(n == 13, "the Stewart platform's menu has 13 actions")
    first, second = _records(c, "stewart")
    c.require(
        _arr(c, "stewart", first.get("ret.0"), "obs").shape == (30,), "the observation holds the command (30 numbers)"
    )
    c.require(
        bool(np.allclose(_arr(c, "stewart", first["ret.0"], "obs")[24:], 0.0)), "reset starts from the initial command"
    )
    command = _arr(c, "stewart", second.get("e.command"), "the command")
    c.require(bool(np.allclose(command, [0.05, 0, 0, 0, 0, 0])), "action 2 raises leg 0 by one step")
    c.require(
        bool(np.allclose(_arr(c, "stewart", second["ret.0"], "obs")[24:], command)),
        "the observation ends with the command",
    )

    records = _records(c, "box")
    c.require(len(records) == 20, "every call of the script returned")
    obs = _arr(c, "box", records[0].get("ret.0"), "obs")
    c.require(
        bool(np.allclose(obs, [0.5, -0.5, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2])),
        "reset: the robot's observation, then the command",
    )
    low = _arr(c, "box", c.value("box", "e.observation_space.low"), "observation_space.low")
    high = _arr(c, "box", c.value("box", "e.observation_space.high"), "observation_space.high")
    c.require(
        bool(np.allclose(low, [-5, -5, -1, -1, -1, -1, -1, -1]) and np.allclose(high, [5, 5, 1, 1, 1, 1, 1, 1])),
        "the observation space: the robot's, then the action box",
    )
    sent = np.array([_arr(c, "box", r.get("e.unwrapped.received"), "the action sent") for r in records[1:9]])
    c.require(
        sent.shape == (8, 6) and bool(np.allclose(sent, EXPECTED_SENT, atol=1e-6)),
        "the commands sent to the robot are wrong",
    )
    c.require(
        bool(np.isclose(_arr(c, "box", records[18].get("e.command"), "the command")[1], -1.0)),
        "the command is clipped at the bottom of the box",
    )
    last = records[19]
    c.require(
        bool(
            np.allclose(_arr(c, "box", last.get("e.command"), "the command"), 0.2)
            and np.allclose(_arr(c, "box", last.get("ret.0"), "obs")[2:], 0.2)
        ),
        "reset puts the command back to initial",
    )
    received = _arr(c, "numpy_action", _records(c, "numpy_action")[1].get("e.unwrapped.received"), "the action sent")
    c.require(bool(np.allclose(received, [0.2, -0.1, 0.2, 0.2, 0.2, 0.2])), "a numpy integer action must work too")
    command = _arr(c, "per_leg", _records(c, "per_leg")[0].get("e.command"), "the command")
    c.require(bool(np.allclose(command, [0.1, 0.2, 0.3, 0.4, 0.5, 1.0])), "initial per leg, clipped to the box")
    for task in ("bad_step0", "bad_step", "bad_space"):
        c.require(c.raised(task, "ValueError"), f"{c.describe[task]} must raise ValueError")


SPEC = Spec("11_matrix", hide=["envs/wrappers"], tests=[Test("test_increments", TASKS, _increments)])
