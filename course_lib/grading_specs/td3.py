"""Assignment 08_td3's tests as data (the visible tests and the hidden ones).

The learning check runs the student's ``td3_updates`` on a one-step problem (one state, reward
``-|a - 0.5|^2``) from networks whose weights the grader chose, and takes back the trained actor's and
critic's weights as arrays. The grader loads them into networks of its own and measures them here, on
its own states and actions: what the student's process says about its own training decides nothing.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from course_lib.grading_specs import Check, Failed, Spec, Test
from course_lib.grading_specs.ppo import tensor

OBS, ACT = 24, 6
ACTOR = [["Linear", OBS, 32], ["ReLU"], ["Linear", 32, ACT], ["Tanh"]]
CRITIC = [["Linear", OBS + ACT, 32], ["ReLU"], ["Linear", 32, 1]]
BEST = 0.5  # the best action on every leg of the one-step problem


def network(layers: list, state: dict | None = None) -> torch.nn.Sequential:
    """The grader's own network of ``layers`` (as the harness builds it), with ``state``'s weights when
    given: arrays of exactly the shapes the network has, else ``Failed``."""
    net = torch.nn.Sequential(*(getattr(torch.nn, name)(*sizes) for name, *sizes in layers))
    if state is not None:
        own = net.state_dict()
        if not isinstance(state, dict) or set(state) != set(own):
            raise Failed(f"the weights that came back are not those of the network ({sorted(own)})")
        for name, value in state.items():
            array = np.asarray(value, dtype=float)
            if array.shape != tuple(own[name].shape) or not np.all(np.isfinite(array)):
                raise Failed(f"the weights `{name}` that came back are not {tuple(own[name].shape)} finite numbers")
        net.load_state_dict({k: torch.as_tensor(np.asarray(v), dtype=torch.float32) for k, v in state.items()})
    return net


def weights(layers: list, seed: int) -> dict:
    """A freshly initialised network's weights, drawn here from ``seed``, as task inputs."""
    with torch.random.fork_rng():
        torch.manual_seed(seed)
        net = network(layers)
    return {name: tensor(value) for name, value in net.state_dict().items()}


def _sequential(layers: list, seed: int) -> dict:
    return {"$sequential": layers, "state": weights(layers, seed)}


_g = torch.Generator().manual_seed(2)
_a = torch.rand(100, ACT, generator=_g) * 2 - 1
_eps = 0.2 * torch.randn(100, ACT, generator=_g) * 5
SMOOTH_TASKS: list[dict] = [
    {
        "id": "sm_visible",
        "about": "smooth_target_action on the visible example",
        "call": "smooth_target_action",
        "args": [tensor([[0.0, 0.9, -0.5]]), tensor([[0.2, 0.3, -2.0]]), 0.5],
    },
    {
        "id": "sm_random",
        "about": "smooth_target_action on a hidden batch",
        "call": "smooth_target_action",
        "args": [tensor(_a), tensor(_eps), 0.5],
    },
    {
        "id": "sm_no_noise",
        "about": "smooth_target_action without noise",
        "call": "smooth_target_action",
        "args": [tensor(_a), tensor(torch.zeros_like(_a)), 0.5],
    },
]


def _smooth(c: Check) -> None:
    for task in ("sm_visible", "sm_random"):
        c.close(task, atol=1e-6)
    c.close("sm_no_noise", atol=1e-7, rtol=0.0, what=" (no noise must leave the action as it is)")


TARGET_ARGS = [{"$global": name} for name in ("batch", "actor_target", "q1_target", "q2_target")]
TARGET_TASKS: list[dict] = [
    {
        "id": "tt_visible",
        "about": "td3_target on the notebook's batch",
        "call": "td3_target",
        "args": [*TARGET_ARGS, 0.99, {"$global": "noise"}],
        "out": ["return", "requires_grad"],
    },
    {
        "id": "tt_hidden",
        "about": "td3_target with gamma 0.9",
        "call": "td3_target",
        "args": [*TARGET_ARGS, 0.9, {"$global": "noise"}],
    },
    {
        "id": "tt_big_noise",
        "about": "td3_target with a huge noise",
        "call": "td3_target",
        "args": [*TARGET_ARGS, 0.9, tensor(100 * torch.ones(16, ACT))],
    },
]


def _target(c: Check) -> None:
    c.require(c.numbers("tt_visible").shape == (16,), "td3_target: one target per transition, shape (n,)")
    c.require(c.value("tt_visible", "requires_grad") is False, "the target must not be part of a graph (no_grad)")
    for task in ("tt_visible", "tt_hidden", "tt_big_noise"):
        c.close(task, atol=1e-5)


DUE = [(k, 2) for k in range(1, 7)] + [(k, 3) for k in range(1, 31)] + [(k, 1) for k in range(1, 6)]
DUE_TASKS: list[dict] = [
    {"id": f"due_{k}_{d}", "about": f"actor_update_due({k}, {d})", "call": "actor_update_due", "args": [k, d]}
    for k, d in DUE
]


def _linear2(seed: int) -> dict:
    return _sequential([["Linear", 2, 2]], seed)


SOFT_TASKS: list[dict] = [
    {
        "id": f"su_{name}",
        "about": f"soft_update with tau = {tau}",
        "call": "soft_update",
        "let": {"target": target, "source": source},
        "args": [{"$ref": "target"}, {"$ref": "source"}, tau],
        "out": ["params0"],
    }
    for name, target, source, tau in (
        ("visible", _linear2(10), _linear2(11), 0.25),
        ("copy", _sequential(CRITIC, 12), _sequential(CRITIC, 13), 1.0),
        ("keep", _sequential(CRITIC, 14), _sequential(CRITIC, 13), 0.0),
        ("small", _sequential(CRITIC, 14), _sequential(CRITIC, 13), 0.005),
    )
]


def _delayed(c: Check) -> None:
    for k, d in DUE:
        task = f"due_{k}_{d}"
        due = c.scalar(task)
        c.require(due in (0.0, 1.0), f"{c.describe[task]}: return True or False")
        c.require(bool(due) == bool(c.ref(task)), f"{c.describe[task]}: wrong")
    for task in [t["id"] for t in SOFT_TASKS]:
        mine, ref = c.value(task, "params0"), c.ref(task, "params0")
        c.require(isinstance(mine, list) and len(mine) == len(ref), f"{c.describe[task]}: wrong parameters")
        for p, r in zip(mine, ref, strict=True):
            p = np.asarray(p, dtype=float)
            c.require(p.shape == np.shape(r), f"{c.describe[task]}: wrong parameters")
            c.require(
                bool(np.allclose(p, r, atol=1e-7, rtol=1e-6)),
                f"{c.describe[task]}: wrong values in the target's own parameters (update them in place)",
            )


def _update_task(id_, about, seed, lr, batches, kwargs, out) -> dict:
    nets = {name: _sequential(ACTOR if name == "actor" else CRITIC, seed) for name in ("actor", "q1", "q2")}
    let = {**nets, **{f"{name}_target": nets[name] for name in nets}}
    let["actor_opt"] = {"$optimizer": "Adam", "modules": [{"$ref": "actor"}], "lr": lr}
    let["critic_opt"] = {"$optimizer": "Adam", "modules": [{"$ref": "q1"}, {"$ref": "q2"}], "lr": lr}
    names = ("actor", "q1", "q2", "actor_target", "q1_target", "q2_target", "actor_opt", "critic_opt")
    return {
        "id": id_,
        "about": about,
        "call": "td3_updates",
        "let": let,
        "args": [batches, *[{"$ref": n} for n in names]],
        "kwargs": kwargs,
        "out": out,
    }


_g = torch.Generator().manual_seed(20)
_batch = {
    "obs": tensor(torch.randn(16, OBS, generator=_g)),
    "actions": tensor(torch.rand(16, ACT, generator=_g) * 2 - 1),
    "rewards": tensor(torch.randn(16, generator=_g)),
    "next_obs": tensor(torch.randn(16, OBS, generator=_g)),
    "terminated": tensor((torch.rand(16, generator=_g) < 0.2).float()),
}
LEARN: dict[str, Any] = {"count": 400, "size": 128, "obs_dim": OBS, "act_dim": ACT, "best": BEST, "seed": 4}
UPDATE_TASKS: list[dict] = [
    _update_task(
        "tu_visible",
        "td3_updates on six batches",
        1,
        1e-3,
        [_batch] * 6,
        {"generator": {"$generator": 0}},
        ["return", "state1", "state4"],
    ),
    _update_task(
        "tu_learn",
        "td3_updates on a one-step problem (the trained actor, measured by the grader)",
        3,
        3e-3,
        {"$one_step_batches": LEARN},
        {"gamma": 0.0, "tau": 0.05, "generator": {"$generator": 5}},
        ["return", "state1", "state2"],
    ),
]


def _score(actor: torch.nn.Module) -> float:
    """The mean reward of the actor's action in the problem's one state, on the grader's side."""
    with torch.no_grad():
        return float(-(actor(torch.zeros(256, OBS)) - BEST).pow(2).sum(-1).mean())


def _critic_error(q: torch.nn.Module) -> float:
    """The critic's mean squared error against the true reward, on actions drawn here."""
    actions = torch.rand(4096, ACT, generator=torch.Generator().manual_seed(123)) * 2 - 1
    with torch.no_grad():
        predicted = q(torch.cat([torch.zeros(4096, OBS), actions], -1)).squeeze(-1)
    return float((predicted + (actions - BEST).pow(2).sum(-1)).pow(2).mean())


def _count(c: Check, task: str, expected: int) -> None:
    count = c.scalar(task)
    c.require(count == expected, f"{c.describe[task]}: {count:g} actor updates, not {expected}")


def _updates(c: Check) -> None:
    _count(c, "tu_visible", 3)
    actor, target = (network(ACTOR, c.value("tu_visible", out)) for out in ("state1", "state4"))
    c.require(
        not torch.equal(actor.state_dict()["0.weight"], target.state_dict()["0.weight"]),
        "the targets must trail the online networks",
    )
    _count(c, "tu_learn", LEARN["count"] // 2)
    start = _score(network(ACTOR, _initial("actor")))
    end = _score(network(ACTOR, c.value("tu_learn", "state1")))
    c.require(end > start + 0.5 and end > -0.5, f"the actor did not learn the best action (reward {end:.2f})")
    error = _critic_error(network(CRITIC, c.value("tu_learn", "state2")))
    c.require(error < 0.5 * _critic_error(network(CRITIC, _initial("q1"))), "the critic did not learn the reward")


def _initial(name: str) -> dict:
    """The weights the learning check started from, as arrays."""
    state = UPDATE_TASKS[1]["let"][name]["state"]
    return {k: np.asarray(v["$tensor"]) for k, v in state.items()}


SPEC = Spec(
    "08_td3",
    hide=["agents"],
    tests=[
        Test("test_smooth_action", SMOOTH_TASKS, _smooth),
        Test("test_td3_target", TARGET_TASKS, _target),
        Test("test_delayed", DUE_TASKS + SOFT_TASKS, _delayed),
        Test("test_td3_updates", UPDATE_TASKS, _updates),
    ],
)
