"""Assignment 06_sil's tests as data (the visible tests and the hidden ones)."""

from __future__ import annotations

import math

import numpy as np
import torch

from course_lib.grading_specs import Check, Spec, Test, array
from course_lib.grading_specs.ppo import tensor

_r = np.random.default_rng(0).normal(size=40)
RETURN_TASKS: list[dict] = [
    {"id": id_, "about": about, "call": "discounted_returns", "args": [array(rewards), gamma]}
    for id_, about, rewards, gamma in (
        ("dr_visible", "discounted_returns([1, 0, 2], 0.5)", [1.0, 0.0, 2.0], 0.5),
        ("dr_one", "discounted_returns of one step", [3.0], 0.9),
        ("dr_random", "discounted_returns on a hidden episode", _r, 0.99),
        ("dr_gamma0", "discounted_returns with gamma = 0", _r, 0.0),
        ("dr_gamma1", "discounted_returns with gamma = 1", _r, 1.0),
    )
]


def _returns(c: Check) -> None:
    for task in [t["id"] for t in RETURN_TASKS]:
        c.require(c.numbers(task).ndim == 1, f"{c.describe[task]}: one return per step")
        c.close(task)


_g = torch.Generator().manual_seed(3)
_R, _V = torch.randn(100, generator=_g) * 5, torch.randn(100, generator=_g) * 5
ADVANTAGE_TASKS: list[dict] = [
    {
        "id": "pa_visible",
        "about": "positive_advantage on the visible example",
        "call": "positive_advantage",
        "args": [tensor([5.0, 1.0, 30.0]), tensor([2.0, 3.0, 0.0], True), 10.0],
        "out": ["return", "requires_grad"],
    },
    {
        "id": "pa_random",
        "about": "positive_advantage on a hidden batch",
        "call": "positive_advantage",
        "args": [tensor(_R), tensor(_V, True), 2.0],
        "out": ["return", "requires_grad"],
    },
]


def _advantage(c: Check) -> None:
    for task in ("pa_visible", "pa_random"):
        c.close(task, atol=1e-6)
        c.require(c.value(task, "requires_grad") is False, f"{c.describe[task]}: the weight must be detached")


_g = torch.Generator().manual_seed(9)
_n = 128
_lp = -torch.rand(_n, generator=_g) * 3
_v = torch.randn(_n, generator=_g) * 50
_R2 = torch.randn(_n, generator=_g) * 300
LOSS_TASKS: list[dict] = [
    {
        "id": "sl_visible",
        "about": "sil_losses on the visible example",
        "call": "sil_losses",
        "args": [tensor(torch.log(torch.tensor([0.5, 0.5])), True), tensor([0.0, 0.0], True), tensor([4.0, -4.0])]
        + [10.0, 200.0],
        "backward": 0,
        "out": ["return", "grad0"],
    },
    {
        "id": "sl_random",
        "about": "sil_losses on a hidden batch",
        "call": "sil_losses",
        "args": [tensor(_lp), tensor(_v), tensor(_R2), 10.0, 200.0],
    },
    {
        "id": "sl_detached",
        "about": "sil_losses' policy loss and the critic",
        "call": "sil_losses",
        "args": [tensor(_lp, True), tensor(_v, True), tensor(_R2), 10.0, 200.0],
        "backward": 0,
        "out": ["return", "grad0", "grad1"],
    },
]


def _pair(c: Check, task: str) -> tuple[float, float]:
    pair = c.value(task)
    c.require(isinstance(pair, (tuple, list)) and len(pair) == 2, f"{c.describe[task]}: return (L_pi, L_V)")
    losses = [np.asarray(x, dtype=float) for x in pair]
    c.require(all(x.shape == () for x in losses), f"{c.describe[task]}: each loss must be a scalar (0-d)")
    return float(losses[0]), float(losses[1])


def _losses(c: Check) -> None:
    for task, rtol in (("sl_visible", 1e-6), ("sl_random", 1e-5), ("sl_detached", 1e-5)):
        mine, ref = _pair(c, task), [float(np.asarray(x)) for x in c.ref(task)]
        for name, a, b in zip(("policy loss", "value loss"), mine, ref, strict=True):
            c.require(math.isclose(a, b, rel_tol=rtol, abs_tol=1e-5), f"{c.describe[task]}: wrong {name}")
    grad = c.value("sl_visible", "grad0")
    c.require(grad is not None, "no gradient reached log_prob through the policy loss")
    grad = np.asarray(grad, dtype=float)
    c.require(grad.shape == (2,) and grad[1] == 0, "a worse-than-expected action gets no gradient")
    c.require(grad[0] < 0, "a better-than-expected action is made more likely (the loss falls as log_prob rises)")
    c.close("sl_detached", "grad0", atol=1e-6, what=" (its gradient in log_prob)")
    to_critic = c.value("sl_detached", "grad1")
    c.require(
        to_critic is None or bool(np.all(np.asarray(to_critic, dtype=float) == 0)),
        "no gradient may reach the critic through the policy loss",
    )


SPEC = Spec(
    "06_sil",
    hide=["agents"],
    tests=[
        Test("test_discounted_returns", RETURN_TASKS, _returns),
        Test("test_positive_advantage", ADVANTAGE_TASKS, _advantage),
        Test("test_sil_losses", LOSS_TASKS, _losses),
    ],
)
