"""Assignment 04_dqn's tests as data (the visible tests and the hidden ones).

The dense reward is checked against the grader's own underwater robot: the steps below are taken here,
in the grader's process, and the student's ``dense_reward`` gets each step's measurements and must give
the reward the env gave.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import torch

from course_lib.grading_specs import Check, Spec, Test
from course_lib.grading_specs.ppo import tensor

_g = torch.Generator().manual_seed(4)
_n = 128
_r = torch.randn(_n, generator=_g)
_d = (torch.rand(_n, generator=_g) < 0.3).float()
_nq = torch.randn(_n, 4, generator=_g)
_VISIBLE = [tensor([1.0, -2.0]), tensor([0.0, 1.0]), tensor([[0.5, 3.0, 1.0, -1.0], [10.0, 20.0, 30.0, 40.0]])]


def _task(id_, about, call, *args):
    return {"id": id_, "about": about, "call": call, "args": list(args)}


DQN_TASKS: list[dict] = [
    _task("dqn_visible", "dqn_target on the visible example", "dqn_target", *_VISIBLE, 0.9),
    _task("dqn_random", "dqn_target on a hidden batch", "dqn_target", tensor(_r), tensor(_d), tensor(_nq), 0.99),
    _task(
        "dqn_terminal",
        "dqn_target on terminal steps",
        "dqn_target",
        tensor(_r),
        tensor(torch.ones(_n)),
        tensor(_nq),
        0.99,
    ),
    _task(
        "dqn_gamma0", "dqn_target with gamma = 0", "dqn_target", tensor(_r), tensor(torch.zeros(_n)), tensor(_nq), 0.0
    ),
]


def _targets(c: Check, tasks: list[dict], n_of: dict[str, int]) -> None:
    for task in [t["id"] for t in tasks]:
        c.close(task, atol=1e-6)
        c.require(c.numbers(task).shape == (n_of.get(task, _n),), f"{c.describe[task]}: one target per transition")


def _dqn(c: Check) -> None:
    _targets(c, DQN_TASKS, {"dqn_visible": 2})


_g = torch.Generator().manual_seed(5)
_n2 = 64
_r2 = torch.randn(_n2, generator=_g)
_d2 = (torch.rand(_n2, generator=_g) < 0.2).float()
_on, _tg = torch.randn(_n2, 4, generator=_g), torch.randn(_n2, 4, generator=_g)
DOUBLE_TASKS: list[dict] = [
    _task(
        "ddqn_visible",
        "double_dqn_target on the visible example",
        "double_dqn_target",
        tensor([0.0, 1.0]),
        tensor([0.0, 0.0]),
        tensor([[1.0, 5.0, 0.0], [2.0, 0.0, 1.0]]),
        tensor([[7.0, 4.0, 9.0], [3.0, 8.0, 0.0]]),
        0.5,
    ),
    _task(
        "ddqn_random",
        "double_dqn_target on a hidden batch",
        "double_dqn_target",
        *map(tensor, (_r2, _d2, _on, _tg)),
        0.99,
    ),
    _task(
        "ddqn_agree",
        "double_dqn_target when the online and target networks agree",
        "double_dqn_target",
        *map(tensor, (_r2, _d2, _tg, _tg)),
        0.99,
    ),
    _task(
        "ddqn_terminal",
        "double_dqn_target on terminal steps",
        "double_dqn_target",
        *map(tensor, (_r2, torch.ones(_n2), _on, _tg)),
        0.99,
    ),
]


def _double(c: Check) -> None:
    _targets(c, DOUBLE_TASKS, {"ddqn_visible": 2, **{t["id"]: _n2 for t in DOUBLE_TASKS[1:]}})


NETS = [{"$global": "q_net"}, {"$global": "target_net"}]
LOSS_TASKS: list[dict] = [
    {
        "id": "loss_visible",
        "about": "dqn_loss on the notebook's batch",
        "call": "dqn_loss",
        "args": [{"$global": "batch"}, *NETS],
        "zero_grad": ["q_net", "target_net"],
        "backward": None,
        "out": ["return", "grad:q_net.0.weight", "grad:target_net.0.weight"],
    },
    *(
        {
            "id": f"loss_{name}",
            "about": f"dqn_loss with gamma 0.9{', double' if double else ''}",
            "call": "dqn_loss",
            "args": [{"$global": "batch"}, *NETS, 0.9, double],
            "zero_grad": ["q_net", "target_net"],
        }
        for name, double in (("plain", False), ("double", True))
    ),
]


def _loss(c: Check) -> None:
    for task in ("loss_visible", "loss_plain", "loss_double"):
        loss = c.numbers(task)
        c.require(loss.shape == () and bool(np.isfinite(loss)), f"{c.describe[task]}: the loss must be a finite scalar")
        c.close(task, atol=1e-6)
    c.require(c.value("loss_visible", "grad:q_net.0.weight") is not None, "the online network gets no gradient")
    c.require(c.value("loss_visible", "grad:target_net.0.weight") is None, "the target network gets no gradient")


def _tup(*values: float) -> dict:
    return {"$tuple": list(values)}


def _underwater_steps() -> list[tuple[list, float]]:
    """(dense_reward's arguments, the env's reward) for the steps of a fixed action sequence that pass
    no gate and do not land: there the env's reward is the shaped term minus the energy."""
    import gymnasium as gym

    import course_lib  # noqa: F401  (registers the environments)

    env = gym.make("course_lib/Underwater-v0")
    u = env.unwrapped
    c = u.config
    energy = {0: 0.0, 1: c.energy_side, 2: c.energy_bottom, 3: c.energy_side}
    env.reset(seed=0)
    prev, steps = u._measure(), []
    for action in [2, 0, 1, 2, 3, 0, 2, 2, 1, 0] * 5:
        passed_before = sum(u.passed)
        _, reward, terminated, truncated, info = env.step(action)
        now = u._measure()
        if not info["landed"] and sum(u.passed) == passed_before:
            args = [_tup(*map(float, prev)), _tup(*map(float, now))]
            steps.append((args + [c.k_distance, c.k_velocity, c.k_tilt, energy[action]], float(reward)))
        prev = now
        if terminated or truncated:
            break
    env.close()
    if len(steps) <= 20:
        raise RuntimeError("the underwater robot's check needs more than 20 steps without a gate or a landing")
    return steps


_STEPS = _underwater_steps()
_rng = np.random.default_rng(0)
_STATES = [tuple(float(x) for x in _rng.uniform(0, 3, 3)) for _ in range(10)]


def _reward_task(id_: str, about: str, prev: tuple, now: tuple, gains=(10.0, 20.0, 20.0), energy=0.0) -> dict:
    return _task(id_, about, "dense_reward", _tup(*prev), _tup(*now), *gains, energy)


REWARD_TASKS: list[dict] = [
    _reward_task("dr_closer", "dense_reward one metre closer", (5.0, 1.0, 0.1), (4.0, 1.0, 0.1)),
    _reward_task("dr_faster", "dense_reward faster, with energy", (5.0, 1.0, 0.0), (5.0, 1.5, 0.0), energy=0.1),
    *(
        _task(f"dr_env{k}", "dense_reward on a step of the underwater robot", "dense_reward", *args)
        for k, (args, _) in enumerate(_STEPS)
    ),
    *(
        _reward_task(f"dr_path{k}", "dense_reward along a hidden path", a, b)
        for k, (a, b) in enumerate(itertools.pairwise(_STATES))
    ),
    _reward_task(
        "dr_still", "dense_reward of a step that changes nothing", (1.0, 2.0, 0.3), (1.0, 2.0, 0.3), (1.0,) * 3, 0.25
    ),
]


def _phi(s: tuple) -> float:
    return -(10.0 * s[0] + 20.0 * s[1] + 20.0 * s[2])


def _close(a: float, b: float, tol: float) -> bool:
    return math.isclose(a, b, rel_tol=tol, abs_tol=tol)


def _reward(c: Check) -> None:
    c.require(_close(c.scalar("dr_closer"), 10.0, 1e-9), "one metre closer at k_distance = 10: the reward must be 10")
    c.require(_close(c.scalar("dr_faster"), -10.1, 1e-9), "0.5 m/s faster at k_velocity = 20, energy 0.1: -10.1")
    for k, (_, reward) in enumerate(_STEPS):
        c.require(_close(c.scalar(f"dr_env{k}"), reward, 1e-6), f"step {k} of the robot: not the reward the env gives")
    total = sum(c.scalar(f"dr_path{k}") for k in range(len(_STATES) - 1))
    c.require(
        _close(total, _phi(_STATES[-1]) - _phi(_STATES[0]), 1e-9),
        "along a path the shaping must add up to the difference of the potential",
    )
    c.require(_close(c.scalar("dr_still"), -0.25, 1e-9), "a step that changes nothing costs its energy only")


SPEC = Spec(
    "04_dqn",
    hide=["agents", "envs/underwater.py"],
    tests=[
        Test("test_dqn_target", DQN_TASKS, _dqn),
        Test("test_double_dqn_target", DOUBLE_TASKS, _double),
        Test("test_dqn_loss", LOSS_TASKS, _loss),
        Test("test_dense_reward", REWARD_TASKS, _reward),
    ],
)
