"""Assignment 01b_model_free's tests as data (the visible tests and the hidden ones)."""

from __future__ import annotations

from typing import Any

import numpy as np

from course_lib.envs.gridworld import GridWorldEnv
from course_lib.grading_specs import Check, Failed, Spec, Test, array, is_integer

CLIFF: dict[str, Any] = dict(
    layout=["............", "............", "............", "STTTTTTTTTTG"],
    slip=0.0,
    step_reward=-1.0,
    goal_reward=-1.0,
    trap_reward=-100.0,
)
SETTINGS = ("EPISODES", "ALPHA", "EPSILON", "GAMMA")


def _eg(id_, about, q, epsilon, rng, repeat=1, out="return", let=None):
    task = {"id": id_, "about": about, "call": "epsilon_greedy", "args": [array(q), epsilon, rng]}
    task.update(repeat=repeat, out=[out])
    if let:
        task["let"] = let
    return task


def _actions(c: Check, task: str, n: int) -> np.ndarray:
    picks = c.value(task, "returns")
    c.require(isinstance(picks, list) and len(picks) == n, f"{c.describe[task]}: not every call returned")
    if not all(is_integer(a) for a in picks):
        raise Failed(f"{c.describe[task]}: every action must be an int")
    actions = np.array(picks)
    c.require(bool(actions.min() >= 0 and actions.max() < 4), f"{c.describe[task]}: an action outside 0-3")
    return actions


def _epsilon_greedy(c: Check) -> None:
    best = c.value("eg_greedy")
    c.require(is_integer(best) and best == 1, "with epsilon = 0, the best action")
    c.require(set(_actions(c, "eg_explore", 3000).tolist()) == {0, 1, 2}, "with epsilon = 1, every action is tried")
    counts = np.bincount(_actions(c, "eg_freq", 20_000), minlength=4) / 20_000
    expected = [0.075, 0.075, 0.775, 0.075]  # greedy action 2: 1 - 0.3 + 0.3 / 4; the others 0.3 / 4
    c.require(bool(np.allclose(counts, expected, atol=0.015)), f"wrong frequencies {np.round(counts, 3).tolist()}")
    ties = np.bincount(_actions(c, "eg_ties", 9000), minlength=4) / 9000
    c.require(bool(np.allclose(ties, [1 / 3, 1 / 3, 0, 1 / 3], atol=0.03)), "ties must be broken at random")
    c.require(is_integer(c.value("eg_type")), "epsilon_greedy must return an int")
    c.require(len(set(_actions(c, "eg_same", 5).tolist())) == 1, "the same rng state must give the same action")


def _td0(c: Check) -> None:
    for task in ("td_visible", "td_terminal", "td_self", "td_repeat"):
        if task != "td_repeat":
            c.scalar(task)
            c.close(task)
        c.close(task, "arg0", what=" (the table V afterwards)")


def _q_update(c: Check) -> None:
    for task in ("qu_visible", "qu_terminal", "qu_max"):
        c.scalar(task)
        c.close(task)
        c.close(task, "arg0", what=" (the table Q afterwards)")


def greedy_return(Q: np.ndarray, max_steps: int = 100) -> float:
    env = GridWorldEnv(**{**CLIFF, "layout": tuple(CLIFF["layout"])})
    s, _ = env.reset(seed=0)
    total = 0.0
    for _ in range(max_steps):
        s, r, terminated, truncated, _ = env.step(int(np.argmax(Q[s])))
        total += r
        if terminated or truncated:
            break
    return total


def _q_learning(c: Check) -> None:
    episodes = c.scalar("settings", "return")
    c.require(episodes <= 300, f"use at most 300 episodes, not {episodes:g}")
    for seed in (0, 1, 2):
        Q = c.numbers(f"ql_seed{seed}", shape=(48, 4))
        c.require(bool(np.all(np.isfinite(Q))), f"seed {seed}: Q holds NaN or infinite values")
        result = greedy_return(Q)
        c.require(result == -13, f"seed {seed}: the greedy policy's return is {result:g}, not -13")


def _td(id_, about, V, args, repeat=1):
    task = {"id": id_, "about": about, "call": "td0_update", "args": [array(V), *args]}
    return {**task, "repeat": repeat, "out": ["return", "arg0"]}


def _qu(id_, about, Q, args):
    return {
        "id": id_,
        "about": about,
        "call": "q_learning_update",
        "args": [array(Q), *args],
        "out": ["return", "arg0"],
    }


def _ql(seed):
    env = {"$make": ["course_lib/GridWorld-v0", CLIFF]}
    settings = [{"$global": name} for name in SETTINGS]
    return {
        "id": f"ql_seed{seed}",
        "about": f"q_learning, seed {seed}",
        "call": "q_learning",
        "args": [env, *settings],
        "kwargs": {"seed": seed},
    }


SPEC = Spec(
    "01b_model_free",
    hide=["model_free.py"],
    tests=[
        Test(
            "test_epsilon_greedy",
            [
                _eg("eg_greedy", "epsilon_greedy with epsilon = 0", [0.0, 3.0, 1.0], 0.0, {"$rng": 0}),
                _eg(
                    "eg_explore",
                    "epsilon_greedy with epsilon = 1",
                    [0.0, 3.0, 1.0],
                    1.0,
                    {"$ref": "rng"},
                    3000,
                    "returns",
                    {"rng": {"$rng": 0}},
                ),
                _eg(
                    "eg_freq",
                    "epsilon_greedy's frequencies",
                    [0.2, -1.0, 0.7, 0.1],
                    0.3,
                    {"$ref": "rng"},
                    20_000,
                    "returns",
                    {"rng": {"$rng": 123}},
                ),
                _eg(
                    "eg_ties",
                    "epsilon_greedy with ties",
                    [1.0, 1.0, 0.0, 1.0],
                    0.0,
                    {"$ref": "rng"},
                    9000,
                    "returns",
                    {"rng": {"$rng": 124}},
                ),
                _eg("eg_type", "epsilon_greedy's type", [0.0] * 4, 0.5, {"$rng": 3}),
                _eg("eg_same", "epsilon_greedy with the same rng state", [0.0] * 4, 0.5, {"$rng": 7}, 5, "returns"),
            ],
            _epsilon_greedy,
        ),
        Test(
            "test_td0_update",
            [
                _td("td_visible", "td0_update (the visible example)", [0.5, -0.2, 1.0], [0, -0.04, 2, False, 0.1, 0.9]),
                _td("td_terminal", "td0_update at a terminal step", [0.5, -0.2, 1.0], [1, 1.0, 2, True, 0.5, 0.9]),
                _td("td_self", "td0_update on a self-loop", [2.0, 0.0], [0, 0.0, 0, False, 1.0, 0.5]),
                _td("td_repeat", "td0_update repeated", [0.0, 0.0, 0.0], [1, 1.0, 1, False, 0.5, 0.8], repeat=200),
            ],
            _td0,
        ),
        Test(
            "test_q_learning_update",
            [
                _qu(
                    "qu_visible",
                    "q_learning_update (the visible example)",
                    [[0.0, 1.0], [2.0, -1.0], [0.5, 0.5]],
                    [0, 1, 1.0, 1, False, 0.5, 0.9],
                ),
                _qu(
                    "qu_terminal",
                    "q_learning_update at a terminal step",
                    [[0.0, 1.0], [2.0, -1.0], [0.5, 0.5]],
                    [2, 0, -1.0, 1, True, 0.25, 0.9],
                ),
                _qu(
                    "qu_max",
                    "q_learning_update (the max over actions)",
                    [[0.0, 0.0], [-3.0, -1.0]],
                    [0, 0, 0.0, 1, False, 1.0, 0.5],
                ),
            ],
            _q_update,
        ),
        Test(
            "test_q_learning",
            [
                {"id": "settings", "about": "EPISODES", "value": {"$global": "EPISODES"}},
                _ql(0),
                _ql(1),
                _ql(2),
            ],
            _q_learning,
        ),
    ],
)
