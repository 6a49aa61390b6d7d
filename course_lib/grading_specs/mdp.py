"""Assignment 01_mdp's tests as data (the visible tests and the hidden ones)."""

from __future__ import annotations

import numpy as np

from course_lib.envs.gridworld import GridWorldEnv
from course_lib.grading_specs import Check, Spec, Test, array

GRID = GridWorldEnv()  # the notebook's env (course_lib/GridWorld-v0)
TINY = GridWorldEnv(layout=("S.G",), slip=0.0, step_reward=-0.1)
SLIPPERY = GridWorldEnv(layout=("S.G",), slip=0.2, step_reward=-0.1)
P, R = array(GRID.P), array(GRID.R)
V_RAND = np.random.default_rng(0).normal(size=GRID.P.shape[0])


def _call(name, *args):
    return {"$call": name, "args": list(args)}


def _discounted_return(c: Check) -> None:
    for task in ("dr_ones", "dr_late", "dr_empty", "dr_one", "dr_costs"):
        c.scalar(task)
        c.close(task)


def _bellman(c: Check) -> None:
    c.numbers("bb_zero", shape=GRID.R.shape)
    c.close("bb_zero")
    c.close("bb_random")


def _value_iteration(c: Check) -> None:
    c.close("vi_tiny", atol=1e-6)
    V = c.numbers("vi_grid", shape=(GRID.P.shape[0],))
    residual = np.max(np.abs(V - (GRID.R + 0.95 * GRID.P @ V).max(axis=1)))
    c.require(
        bool(residual < 1e-6), "value iteration on the grid world: V does not satisfy the Bellman optimality equation"
    )
    c.close("vi_slippery", atol=1e-6)


def _greedy(c: Check) -> None:
    pi = c.numbers("gp_tiny")
    c.require(pi.ndim == 1 and pi.size == 3 and pi[0] == 1 and pi[1] == 1, "in the corridor, go right (action 1)")
    pi = c.numbers("gp_grid", shape=(GRID.P.shape[0],))
    c.require(
        bool(np.all(pi == np.round(pi)) and pi.min() >= 0 and pi.max() < GRID.P.shape[1]),
        "actions must be integers 0-3",
    )
    env = GridWorldEnv()
    successes = 0
    for episode in range(50):
        s, _ = env.reset(seed=episode)
        for _ in range(100):
            s, r, terminated, _, _ = env.step(int(pi[s]))
            if terminated:
                successes += r > 0
                break
    c.require(successes >= 40, f"the greedy policy reached the goal in only {successes}/50 episodes")


SPEC = Spec(
    "01_mdp",
    hide=["tabular.py"],
    tests=[
        Test(
            "test_discounted_return",
            [
                {
                    "id": "dr_ones",
                    "about": "discounted_return([1, 1, 1], 0.5)",
                    "call": "discounted_return",
                    "args": [[1, 1, 1], 0.5],
                },
                {
                    "id": "dr_late",
                    "about": "discounted_return([0, 0, 10], 0.9)",
                    "call": "discounted_return",
                    "args": [[0, 0, 10], 0.9],
                },
                {
                    "id": "dr_empty",
                    "about": "discounted_return of an empty list",
                    "call": "discounted_return",
                    "args": [[], 0.9],
                },
                {
                    "id": "dr_one",
                    "about": "discounted_return of a hidden one-step list",
                    "call": "discounted_return",
                    "args": [[5], 0.0],
                },
                {
                    "id": "dr_costs",
                    "about": "discounted_return of a hidden list",
                    "call": "discounted_return",
                    "args": [[-0.04] * 3 + [1.0], 0.95],
                },
            ],
            _discounted_return,
        ),
        Test(
            "test_bellman_backup",
            [
                {
                    "id": "bb_zero",
                    "about": "bellman_backup with V = 0",
                    "call": "bellman_backup",
                    "args": [P, R, array(np.zeros(GRID.P.shape[0])), 0.9],
                },
                {
                    "id": "bb_random",
                    "about": "bellman_backup with hidden values V",
                    "call": "bellman_backup",
                    "args": [P, R, array(V_RAND), 0.9],
                },
            ],
            _bellman,
        ),
        Test(
            "test_value_iteration",
            [
                {
                    "id": "vi_tiny",
                    "about": "value_iteration on the corridor S . G",
                    "call": "value_iteration",
                    "args": [array(TINY.P), array(TINY.R), 0.9],
                },
                {
                    "id": "vi_grid",
                    "about": "value_iteration on the grid world",
                    "call": "value_iteration",
                    "args": [P, R, 0.95],
                },
                {
                    "id": "vi_slippery",
                    "about": "value_iteration on a hidden slippery corridor",
                    "call": "value_iteration",
                    "args": [array(SLIPPERY.P), array(SLIPPERY.R), 0.9],
                },
            ],
            _value_iteration,
        ),
        Test(
            "test_greedy_policy",
            [
                {
                    "id": "gp_tiny",
                    "about": "greedy_policy on the corridor",
                    "call": "greedy_policy",
                    "args": [
                        array(TINY.P),
                        array(TINY.R),
                        _call("value_iteration", array(TINY.P), array(TINY.R), 0.9),
                        0.9,
                    ],
                },
                {
                    "id": "gp_grid",
                    "about": "greedy_policy on the grid world",
                    "call": "greedy_policy",
                    "args": [P, R, _call("value_iteration", P, R, 0.95), 0.95],
                },
            ],
            _greedy,
        ),
    ],
)
