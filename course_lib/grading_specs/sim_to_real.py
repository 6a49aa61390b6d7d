"""Assignment 10_sim_to_real's tests as data (the visible tests and the hidden ones): the low-pass action
filter driven by scripts of reset / action / step calls (on the pendulum, a recording 6-d robot and the
Stewart platform), and the domain-randomisation sampler on the humanoid's nominal physics, each compared
in the grader with the reference's outputs."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

import course_lib.envs  # noqa: F401  (registers the robots)
from course_lib.grading_specs import Check, Failed, Spec, Test, array

PENDULUM = {"$make": ["Pendulum-v1", {}]}
BOX = {"$env": "box6"}
STEWART = {"$make": ["course_lib/Stewart-v0", {}]}


def _filter(env: dict, alpha: float) -> dict:
    return {"e": {"$call": "LowPassFilter", "args": [env], "kwargs": {"alpha": alpha}}}


def _actions(values) -> list[list]:
    return [["e", "action", [array([v])]] for v in values]


def _jittery(seed: int, steps: int) -> np.ndarray:
    """A smooth command per leg with sensor-noise-like jitter on top, inside the action box [-1, 1]."""
    rng = np.random.default_rng(seed)
    t = np.arange(steps)[:, None]
    return np.clip(0.5 * np.sin(t / 8.0 + rng.uniform(0, 2 * np.pi, 6)) + 0.3 * rng.normal(size=(steps, 6)), -1, 1)


JITTER_BOX, JITTER_STEWART = _jittery(10, 60), _jittery(11, 25)
RESET = ["e", "reset", [], {"seed": 0}]
LOW_PASS_TASKS: list[dict] = [
    {
        "id": "lp_visible",
        "about": "LowPassFilter(alpha=0.5) on the pendulum: the visible step input",
        "let": _filter(PENDULUM, 0.5),
        "script": [RESET, *_actions([0.0, 1.0, 1.0, 1.0])],
        "record": ["ret"],
    },
    {
        "id": "lp_reset",
        "about": "LowPassFilter after a reset",
        "let": _filter(PENDULUM, 0.5),
        "script": [RESET, *_actions([1.0, -1.0]), RESET, *_actions([0.7])],
        "record": ["ret"],
    },
    {
        "id": "lp_plain",
        "about": "LowPassFilter(alpha=1.0)",
        "let": _filter(PENDULUM, 1.0),
        "script": [RESET, *_actions([0.3, -1.0, 2.0])],
        "record": ["ret"],
    },
    *[
        {
            "id": f"lp_bad{k}",
            "about": f"LowPassFilter(alpha={alpha})",
            "catch": True,
            "call": "LowPassFilter",
            "args": [PENDULUM],
            "kwargs": {"alpha": alpha},
        }
        for k, alpha in enumerate((0.0, 1.5, -0.1))
    ],
    {
        "id": "lp_box",
        "about": "LowPassFilter(alpha=0.3) on jittery commands: what the robot receives",
        "let": _filter(BOX, 0.3),
        "script": [RESET, *[["e", "step", [array(a)]] for a in JITTER_BOX]],
        "record": ["e.unwrapped.received"],
    },
    {
        "id": "lp_stewart",
        "about": "LowPassFilter(alpha=0.3) on the Stewart platform",
        "let": _filter(STEWART, 0.3),
        "script": [RESET, *[["e", "step", [array(a, "float32")]] for a in JITTER_STEWART]],
        "record": ["ret.0"],
    },
]


_SCRIPTS = {t["id"]: t["script"] for t in LOW_PASS_TASKS if "script" in t}


def _matches(c: Check, task: str, key: str, atol: float = 1e-6) -> np.ndarray:
    """The values recorded after each call of the script but the resets, as a float array, refused
    unless they match the reference's."""
    calls = [k for k, row in enumerate(_SCRIPTS[task]) if row[1] != "reset"]
    records = c.value(task, "records")
    if not isinstance(records, list) or not all(isinstance(r, dict) for r in records):
        raise Failed(f"{c.describe[task]}: nothing was recorded")
    try:
        values = np.array([records[k].get(key) for k in calls if k < len(records)], dtype=float)
    except (TypeError, ValueError):
        raise Failed(f"{c.describe[task]}: the actions are not arrays of numbers") from None
    reference = np.array([c.ref(task, "records")[k][key] for k in calls], dtype=float)
    if values.shape != reference.shape:
        raise Failed(f"{c.describe[task]}: got values of shape {values.shape}, expected {reference.shape}")
    c.require(bool(np.all(np.isfinite(values))), f"{c.describe[task]}: NaN or infinite values")
    c.require(bool(np.allclose(values, reference, atol=atol, rtol=1e-5)), f"{c.describe[task]}: wrong values")
    return values


def _mean_change(actions: np.ndarray) -> float:
    return float(np.mean(np.linalg.norm(np.diff(actions, axis=0), axis=1)))


def _low_pass(c: Check) -> None:
    sent = _matches(c, "lp_visible", "ret")
    c.require(sent.shape == (4, 1), "the filter returns one action of the pendulum's shape per call")
    after = _matches(c, "lp_reset", "ret")
    c.require(bool(np.isclose(after[-1, 0], 0.7)), "reset must forget the previous action")
    _matches(c, "lp_plain", "ret")
    for k in range(3):
        c.require(c.raised(f"lp_bad{k}", "ValueError"), f"{c.describe[f'lp_bad{k}']} must raise ValueError")
    received = _matches(c, "lp_box", "e.unwrapped.received")
    c.require(
        _mean_change(received) < 0.6 * _mean_change(JITTER_BOX),
        "the filter must smooth what the robot receives",
    )
    _matches(c, "lp_stewart", "ret.0", atol=1e-4)


_MODEL = gym.make("course_lib/HumanoidStand-v0").unwrapped.model
M0, I0, F0 = _MODEL.body_mass.copy(), _MODEL.body_inertia.copy(), _MODEL.geom_friction[:, 0].copy()
NOMINAL = [array(M0), array(I0), array(F0)]


def _sample(id_: str, about: str, seed: int, **kwargs) -> dict:
    task: dict[str, Any] = {"id": id_, "about": about, "call": "sample_physics", "args": [{"$rng": seed}, *NOMINAL]}
    if kwargs:
        task["kwargs"] = kwargs
    return task


SAMPLER_TASKS: list[dict] = [
    {**_sample("dr_seed0", "sample_physics on the humanoid, seed 0", 0), "out": ["return", "arg1", "arg2", "arg3"]},
    _sample("dr_again", "sample_physics again with seed 0", 0),
    _sample("dr_seed5", "sample_physics with a hidden seed", 5),
    _sample(
        "dr_fixed",
        "sample_physics with mass_range 0 and a fixed friction",
        1,
        mass_range=0.0,
        friction_range={"$tuple": [0.5, 0.5]},
    ),
]


def _physics(c: Check, task: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    value = c.value(task)
    c.require(isinstance(value, (tuple, list)) and len(value) == 3, f"{c.describe[task]}: return (m, i, f)")
    try:
        m, i, f = (np.asarray(x, dtype=float) for x in value)
    except (TypeError, ValueError):
        raise Failed(f"{c.describe[task]}: masses, inertias and frictions must be arrays of numbers") from None
    c.require(
        m.shape == M0.shape and i.shape == I0.shape and f.shape == F0.shape,
        f"{c.describe[task]}: shapes {m.shape}, {i.shape}, {f.shape}, not those of the inputs",
    )
    return m, i, f


def _sampler(c: Check) -> None:
    m, i, f = _physics(c, "dr_seed0")
    c.require(bool(np.all(m <= 1.2 * M0 + 1e-12) and np.all(m >= 0.8 * M0 - 1e-12)), "masses outside +-20 %")
    for k, nominal in enumerate((M0, I0, F0), start=1):
        c.require(bool(np.array_equal(c.numbers("dr_seed0", f"arg{k}"), nominal)), "do not modify the inputs")
    again = _physics(c, "dr_again")
    c.require(all(np.allclose(a, b) for a, b in zip((m, i, f), again, strict=True)), "same seed, same physics")
    for b in np.flatnonzero(M0 > 0):
        nz = I0[b] > 0
        c.require(bool(np.allclose(i[b][nz] / I0[b][nz], m[b] / M0[b])), "inertia scales with its body's mass")
    ratio = f[F0 > 0] / F0[F0 > 0]
    c.require(bool(np.allclose(ratio, ratio[0]) and 0.7 <= ratio[0] <= 1.3), "one friction scale for the whole robot")
    for task in ("dr_seed0", "dr_seed5"):
        mine, ref = _physics(c, task), c.ref(task)
        c.require(
            all(np.allclose(a, np.asarray(b, dtype=float)) for a, b in zip(mine, ref, strict=True)),
            "draw the body scales first, then the friction",
        )
    m4, _, f4 = _physics(c, "dr_fixed")
    c.require(bool(np.allclose(m4, M0) and np.allclose(f4, 0.5 * F0)), "mass_range 0 and a fixed friction range")


SPEC = Spec(
    "10_sim_to_real",
    hide=["envs/wrappers"],
    tests=[Test("test_low_pass", LOW_PASS_TASKS, _low_pass), Test("test_dr_sampler", SAMPLER_TASKS, _sampler)],
)
