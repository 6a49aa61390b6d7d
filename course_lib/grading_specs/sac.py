"""Assignment 07_sac's tests as data (the visible tests and the hidden ones)."""

from __future__ import annotations

import math

import numpy as np
import torch

from course_lib.grading_specs import Check, Spec, Test
from course_lib.grading_specs.ppo import tensor

_g = torch.Generator().manual_seed(1)
_n = 64
_r, _q1, _q2, _lp = (torch.randn(_n, generator=_g) for _ in range(4))
_d = (torch.rand(_n, generator=_g) < 0.3).float()


def _sqt(id_, about, *args):
    return {"id": id_, "about": about, "call": "soft_q_target", "args": list(args)}


SOFT_TASKS: list[dict] = [
    _sqt(
        "sq_visible",
        "soft_q_target on the visible example",
        tensor([1.0, 0.0]),
        tensor([0.0, 1.0]),
        tensor([10.0, 5.0]),
        tensor([12.0, 3.0]),
        tensor([-2.0, 0.5]),
        0.9,
        0.5,
    ),
    _sqt("sq_random", "soft_q_target on a hidden batch", *map(tensor, (_r, _d, _q1, _q2, _lp)), 0.99, 0.2),
    _sqt("sq_alpha0", "soft_q_target with alpha = 0, equal critics", *map(tensor, (_r, _d, _q1, _q1, _lp)), 0.99, 0.0),
    _sqt(
        "sq_terminal", "soft_q_target on terminal steps", *map(tensor, (_r, torch.ones(_n), _q1, _q2, _lp)), 0.99, 0.2
    ),
]


def _soft(c: Check) -> None:
    for task in [t["id"] for t in SOFT_TASKS]:
        c.close(task, atol=1e-6)


_g = torch.Generator().manual_seed(3)
_mean, _log_std = torch.randn(32, 6, generator=_g), 0.5 * torch.randn(32, 6, generator=_g)
_noise = torch.randn(32, 6, generator=_g)
SQUASH_TASKS: list[dict] = [
    {
        "id": "ss_zero",
        "about": "squashed_sample at u = 0",
        "call": "squashed_sample",
        "args": [tensor([[0.0]]), tensor([[0.0]]), tensor([[0.0]])],
    },
    {
        "id": "ss_one",
        "about": "squashed_sample at noise 1",
        "call": "squashed_sample",
        "args": [tensor([[0.0]]), tensor([[0.0]]), tensor([[1.0]])],
    },
    {
        "id": "ss_random",
        "about": "squashed_sample on a hidden (32, 6) batch",
        "call": "squashed_sample",
        "args": [tensor(_mean), tensor(_log_std), tensor(_noise)],
    },
    {
        "id": "ss_tails",
        "about": "squashed_sample far in the tails",
        "call": "squashed_sample",
        "args": [tensor([[30.0] * 3] * 2), tensor([[0.0] * 3] * 2), tensor([[0.0] * 3] * 2)],
    },
    {
        "id": "ss_grad",
        "about": "squashed_sample's gradient to the mean",
        "call": "squashed_sample",
        "args": [tensor([[0.0, 0.0]] * 4, True), tensor([[0.0, 0.0]] * 4), tensor(torch.randn(4, 2, generator=_g))],
        "backward": "sum0",
        "out": ["return", "grad0"],
    },
]


def _pair(c: Check, task: str, shapes: tuple) -> tuple[np.ndarray, np.ndarray]:
    pair = c.value(task)
    c.require(isinstance(pair, (tuple, list)) and len(pair) == 2, f"{c.describe[task]}: return (action, log_prob)")
    a, lp = (np.asarray(x, dtype=float) for x in pair)
    c.require(a.shape == shapes[0] and lp.shape == shapes[1], f"{c.describe[task]}: shapes {a.shape}, {lp.shape}")
    return a, lp


def _squashed(c: Check) -> None:
    a, lp = _pair(c, "ss_zero", ((1, 1), (1,)))
    c.require(bool(np.allclose(lp, [-0.5 * math.log(2 * math.pi)], atol=1e-6)), "at u = 0: wrong log-probability")
    a, lp = _pair(c, "ss_one", ((1, 1), (1,)))
    c.require(bool(np.allclose(lp, np.asarray(c.ref("ss_one")[1]), atol=1e-5)), "at noise 1: wrong log-probability")
    a, lp = _pair(c, "ss_random", ((32, 6), (32,)))
    ref_a, ref_lp = (np.asarray(x, dtype=float) for x in c.ref("ss_random"))
    c.require(bool(np.allclose(a, ref_a, atol=1e-6)), "the hidden batch: wrong actions")
    c.require(bool(np.allclose(lp, ref_lp, atol=1e-4)), "the hidden batch: wrong log-probabilities")
    a, lp = _pair(c, "ss_tails", ((2, 3), (2,)))
    c.require(bool(np.all(np.isfinite(lp))), "log(1 - tanh^2) must stay finite for large |u|")
    grad = c.value("ss_grad", "grad0")
    c.require(
        grad is not None and float(np.abs(np.asarray(grad, dtype=float)).sum()) > 0,
        "the sample must be reparameterised: no gradient reached the mean",
    )


TEMP_TASKS: list[dict] = [
    {
        "id": "tl_visible",
        "about": "temperature_loss on the visible example",
        "call": "temperature_loss",
        "args": [tensor(0.0, True), tensor([-1.0, -3.0]), -6.0],
        "backward": None,
        "out": ["return", "grad0"],
    },
    {
        "id": "tl_below",
        "about": "temperature_loss below the target entropy",
        "call": "temperature_loss",
        "args": [tensor(0.3, True), tensor([4.0, 8.0, 10.0], True), -6.0],
        "backward": None,
        "out": ["return", "grad0", "grad1"],
    },
    {
        "id": "tl_other_alpha",
        "about": "temperature_loss at another alpha",
        "call": "temperature_loss",
        "args": [tensor(1.5, True), tensor([10.0] * 8), -6.0],
        "backward": None,
        "out": ["return", "grad0"],
    },
]


def _temperature(c: Check) -> None:
    for task in ("tl_visible", "tl_below", "tl_other_alpha"):
        loss = c.numbers(task)
        c.require(loss.shape == (), f"{c.describe[task]}: the loss must be a scalar (0-d)")
        c.close(task, atol=1e-6)
        c.require(c.value(task, "grad0") is not None, f"{c.describe[task]}: no gradient reached log_alpha")
        c.close(task, "grad0", atol=1e-6, what=" (its gradient in log_alpha)")
    c.require(float(c.scalar("tl_below", "grad0")) < 0, "below the target entropy, alpha must grow")
    grad_lp = c.value("tl_below", "grad1")
    c.require(
        grad_lp is None or bool(np.all(np.asarray(grad_lp, dtype=float) == 0)),
        "no gradient may reach the policy through the temperature loss",
    )


NETS = ["actor", "q1", "q2", "q1_target", "q2_target"]
CRITIC_TASKS: list[dict] = [
    {
        "id": "cl_default",
        "about": "sac_critic_loss on the notebook's batch",
        "call": "sac_critic_loss",
        "args": [{"$global": "batch"}] + [{"$global": n} for n in NETS],
        "zero_grad": NETS,
        "backward": None,
        "out": ["return", "grad:q1.0.weight", "grad:q2.0.weight", "grad:q1_target.0.weight", "grad:actor.net.weight"],
    },
    {
        "id": "cl_other",
        "about": "sac_critic_loss with gamma 0.9, alpha 0.1",
        "call": "sac_critic_loss",
        "args": [{"$global": "batch"}] + [{"$global": n} for n in NETS] + [0.9, 0.1],
    },
]


def _critic(c: Check) -> None:
    loss = c.numbers("cl_default")
    c.require(loss.shape == () and bool(np.isfinite(loss)), "the loss must be a finite scalar")
    c.close("cl_default", rtol=1e-4, atol=1e-5)
    c.require(c.value("cl_default", "grad:q1.0.weight") is not None, "the critics get no gradient")
    c.require(c.value("cl_default", "grad:q2.0.weight") is not None, "the second critic gets no gradient")
    c.require(c.value("cl_default", "grad:q1_target.0.weight") is None, "the target critics get no gradient")
    c.require(c.value("cl_default", "grad:actor.net.weight") is None, "the critic loss does not train the actor")
    c.close("cl_other", rtol=1e-4, atol=1e-5)


SPEC = Spec(
    "07_sac",
    hide=["agents"],
    tests=[
        Test("test_soft_q_target", SOFT_TASKS, _soft),
        Test("test_squashed_sample", SQUASH_TASKS, _squashed),
        Test("test_temperature_loss", TEMP_TASKS, _temperature),
        Test("test_critic_loss", CRITIC_TASKS, _critic),
    ],
)
