"""Assignment 05_ppo's tests as data (the visible tests and the hidden ones)."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from course_lib.grading_specs import Check, Spec, Test, array


def tensor(values: Any, requires_grad: bool = False) -> dict:
    values = values.tolist() if isinstance(values, torch.Tensor) else values
    return {"$tensor": values, "dtype": "float32", "requires_grad": requires_grad}


def _gae_task(id_, about, r, v, nv, term, ends, gamma, lam):
    args = [array(r), array(v), array(nv), array(term), array(ends), gamma, lam]
    return {"id": id_, "about": about, "call": "gae", "args": args}


_rng = np.random.default_rng(0)
T, N = 50, 3
_r, _v, _nv = _rng.normal(size=(T, N)), _rng.normal(size=(T, N)), _rng.normal(size=(T, N))
_ends = (_rng.random((T, N)) < 0.1).astype(float)
_term = _ends * (_rng.random((T, N)) < 0.5)
ONE = np.ones((3, 1))
END = np.array([[0.0], [0.0], [1.0]])
Z = np.zeros((3, 1))
GAE_TASKS: list[dict] = [
    _gae_task("gae_visible", "gae on the visible 3-step episode", ONE, Z, Z, END, END, 0.5, 1.0),
    _gae_task(
        "gae_td",
        "gae with lambda = 0",
        ONE,
        np.array([[0.5], [0.2], [0.1]]),
        np.array([[0.2], [0.1], [0.7]]),
        Z,
        Z,
        0.9,
        0.0,
    ),
    _gae_task("gae_random", "gae on a hidden (50, 3) rollout", _r, _v, _nv, _term, _ends, 0.99, 0.95),
    _gae_task("gae_truncated", "gae at a time-limit cut", [[0.0]], [[0.0]], [[1.0]], [[0.0]], [[1.0]], 0.9, 0.95),
    _gae_task("gae_terminal", "gae at a terminal step", [[0.0]], [[0.0]], [[1.0]], [[1.0]], [[1.0]], 0.9, 0.95),
]


def _gae(c: Check) -> None:
    for task in [t["id"] for t in GAE_TASKS]:
        pair = c.value(task)
        c.require(
            isinstance(pair, (tuple, list)) and len(pair) == 2, f"{c.describe[task]}: return (advantages, returns)"
        )
        reference = c.ref(task)
        for k, name in enumerate(("advantages", "returns")):
            mine = np.asarray(pair[k], dtype=float)
            ref = np.asarray(reference[k], dtype=float)
            c.require(mine.shape == ref.shape, f"{c.describe[task]}: {name} of shape {mine.shape}, not {ref.shape}")
            c.require(bool(np.allclose(mine, ref, atol=1e-6)), f"{c.describe[task]}: wrong {name}")


_g = torch.Generator().manual_seed(2)
_ratio = torch.rand(200, generator=_g) * 2
_adv = torch.randn(200, generator=_g)
CLIP_TASKS: list[dict[str, Any]] = [
    {
        "id": "clip_visible",
        "about": "clipped_loss on the visible example",
        "call": "clipped_loss",
        "args": [tensor([1.5, 0.5, 1.1]), tensor([1.0, -1.0, 2.0]), 0.2],
    },
    {
        "id": "clip_random",
        "about": "clipped_loss on hidden ratios",
        "call": "clipped_loss",
        "args": [tensor(_ratio), tensor(_adv), 0.1],
    },
]
for _id, _about, _r0, _a0 in (
    ("clip_grad_high", "the gradient past 1 + eps with a positive advantage", 1.5, 1.0),
    ("clip_grad_low_neg", "the gradient below 1 - eps with a negative advantage", 0.5, -1.0),
    ("clip_grad_low_pos", "the gradient below 1 - eps with a positive advantage", 0.5, 1.0),
):
    CLIP_TASKS.append(
        {
            "id": _id,
            "about": _about,
            "call": "clipped_loss",
            "args": [tensor([_r0], True), tensor([_a0]), 0.2],
            "backward": None,
            "out": ["return", "grad0"],
        }
    )


def _scalar_loss(c: Check, task: str, atol: float = 1e-6) -> None:
    loss = c.numbers(task)
    c.require(loss.shape == (), f"{c.describe[task]}: the loss must be a scalar (0-d), not of shape {loss.shape}")
    c.close(task, atol=atol)


def _clipped(c: Check) -> None:
    _scalar_loss(c, "clip_visible")
    _scalar_loss(c, "clip_random")
    for task in ("clip_grad_high", "clip_grad_low_neg", "clip_grad_low_pos"):
        grad = c.value(task, "grad0")
        c.require(grad is not None, f"{c.describe[task]}: no gradient reached the ratio")
        c.close(task, "grad0", atol=1e-6)


_g = torch.Generator().manual_seed(7)
_n = 64
_new, _old = torch.randn(_n, generator=_g) * 0.1 - 1, torch.randn(_n, generator=_g) * 0.1 - 1
_adv2, _vals, _ret, _ent = (torch.randn(_n, generator=_g) for _ in range(4))
_lp = torch.log(torch.tensor([0.5, 0.25, 0.4, 0.1]))
PPO_TASKS: list[dict] = [
    {
        "id": "ppo_visible",
        "about": "ppo_loss on the visible example",
        "call": "ppo_loss",
        "args": [tensor(_lp), tensor(_lp), tensor([1.0, -1.0, 2.0, 0.0]), tensor([0.0, 1.0, 2.0, 3.0])]
        + [tensor([1.0] * 4), tensor([1.0] * 4), 0.2, 0.5, 0.01],
    },
    {
        "id": "ppo_random",
        "about": "ppo_loss on a hidden minibatch",
        "call": "ppo_loss",
        "args": [tensor(_new), tensor(_old), tensor(_adv2), tensor(_vals), tensor(_ret), tensor(_ent), 0.2, 0.7, 0.05],
    },
]


def _ppo(c: Check) -> None:
    for task in ("ppo_visible", "ppo_random"):
        triple = c.value(task)
        c.require(
            isinstance(triple, (tuple, list)) and len(triple) == 3,
            f"{c.describe[task]}: return (total, policy_loss, value_loss)",
        )
        for k, name in enumerate(("total", "policy_loss", "value_loss")):
            mine = np.asarray(triple[k], dtype=float)
            c.require(mine.size == 1, f"{c.describe[task]}: {name} must be one number")
            c.require(
                bool(np.allclose(mine.reshape(()), float(np.asarray(c.ref(task)[k])), atol=1e-6)),
                f"{c.describe[task]}: wrong {name}",
            )


RTG_TASKS: list[dict] = [
    {
        "id": "rtg_visible",
        "about": "reward_to_go([1, 2, 3], 0.5)",
        "call": "reward_to_go",
        "args": [[1.0, 2.0, 3.0], 0.5],
    },
    {
        "id": "rtg_mixed",
        "about": "reward_to_go on a hidden episode",
        "call": "reward_to_go",
        "args": [[1.0, 0.0, 2.0, -1.0], 0.9],
    },
    {
        "id": "rtg_cut",
        "about": "reward_to_go at a time-limit cut",
        "call": "reward_to_go",
        "args": [[0.5, 0.5, 0.5], 0.8],
        "kwargs": {"last_value": 2.0},
    },
    {"id": "rtg_one", "about": "reward_to_go of one step", "call": "reward_to_go", "args": [[4.0], 1.0]},
]


def _rtg(c: Check) -> None:
    for task in [t["id"] for t in RTG_TASKS]:
        mine = c.numbers(task)
        c.require(mine.ndim == 1 and mine.size == len(c.ref(task)), f"{c.describe[task]}: one return per step")
        c.close(task)


_lp4 = torch.log(torch.tensor([0.5, 0.2, 0.9, 0.6]))
_G = [3.0, -1.0, 2.0, 0.5]
_b = [1.0, 0.0, 2.5, 0.5]
REINFORCE_TASKS: list[dict] = [
    {
        "id": "rf_visible",
        "about": "reinforce_loss on the visible example",
        "call": "reinforce_loss",
        "args": [tensor(torch.log(torch.tensor([0.5, 0.25]))), tensor([1.0, 2.0])],
    },
    {
        "id": "rf_baseline",
        "about": "reinforce_loss with a baseline",
        "call": "reinforce_loss",
        "args": [tensor(_lp4, True), tensor(_G), tensor(_b, True)],
        "backward": None,
        "out": ["return", "grad0", "grad2"],
    },
    {
        "id": "rf_plain",
        "about": "reinforce_loss without a baseline",
        "call": "reinforce_loss",
        "args": [tensor(_lp4), tensor(_G)],
    },
]


def _reinforce(c: Check) -> None:
    _scalar_loss(c, "rf_visible", atol=1e-5)
    _scalar_loss(c, "rf_baseline", atol=1e-5)
    _scalar_loss(c, "rf_plain", atol=1e-5)
    c.require(c.value("rf_baseline", "grad0") is not None, "no gradient reached the log-probabilities")
    c.close("rf_baseline", "grad0", atol=1e-6, what=" (d loss / d log pi = -(G - b) / N)")
    grad_b = c.value("rf_baseline", "grad2")
    c.require(grad_b is None or bool(np.all(np.asarray(grad_b, dtype=float) == 0)), "the baseline must be detached")


SPEC = Spec(
    "05_ppo",
    hide=["agents"],
    tests=[
        Test("test_gae", GAE_TASKS, _gae),
        Test("test_clipped_loss", CLIP_TASKS, _clipped),
        Test("test_ppo_loss", PPO_TASKS, _ppo),
        Test("test_reward_to_go", RTG_TASKS, _rtg),
        Test("test_reinforce_loss", REINFORCE_TASKS, _reinforce),
    ],
)
