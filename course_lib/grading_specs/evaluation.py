"""Assignment 12_evaluation's tests as data: the IQM, a stratified bootstrap interval, the probability
of improvement, and the decision computed from the matrix's per-seed files.

The bootstrap is random: the student's draws need not be the reference's, so its intervals are compared
with a tolerance that is a share of the reference interval's width (the Monte Carlo error of a 2.5%
quantile over 20,000 resamples is about 0.5% of that width; a plain bootstrap that pools the tasks, or the
wrong quantiles, misses by far more), and on a statistic whose interval is exact whatever the draws
(the maximum, whose quantiles fall on data values).
"""

from __future__ import annotations

import numpy as np

from course_lib.grading_specs import Check, Failed, Spec, Test, array

_rng = np.random.default_rng(12)
NP = {"$global": "np"}
MEAN, MAX = {"$attr": [NP, "mean"]}, {"$attr": [NP, "max"]}

IQM_TASKS: list[dict] = [
    {
        "id": f"iqm_{n}",
        "about": f"iqm of {n} hidden values",
        "call": "iqm",
        "args": [_rng.normal(size=n).round(4).tolist() if n % 2 else array(_rng.normal(size=n))],
    }
    for n in (1, 2, 3, 5, 6, 7, 9, 12, 13)
] + [{"id": "iqm_ints", "about": "iqm of a list of ints", "call": "iqm", "args": [[7, 3, 1, 2, 9, 4]]}]

# Three tasks far apart, with 5, 4 and 7 runs: resampling within each task keeps their proportions.
STRATA = [array(level + _rng.normal(size=n)) for level, n in ((0.0, 5), (10.0, 4), (5.0, 7))]


def _bootstrap(id_, about, scores, statistic, **kwargs):
    return {"id": id_, "about": about, "call": "stratified_bootstrap_ci", "args": [scores, statistic], "kwargs": kwargs}


BOOTSTRAP_TASKS: list[dict] = [
    _bootstrap("bs_mean", "the interval of the mean over three hidden tasks", STRATA, MEAN, resamples=20_000, seed=3),
    _bootstrap("bs_level", "a 50% interval over three hidden tasks", STRATA, MEAN, resamples=20_000, level=0.5, seed=4),
    _bootstrap(
        "bs_one", "the interval of one hidden task", [array(_rng.normal(size=8))], MEAN, resamples=20_000, seed=5
    ),
    _bootstrap(
        "bs_max",
        "the interval of the maximum over two hidden tasks",
        [array([0.0, 1.0, 2.0]), array([10.0, 11.0, 12.0, 13.0])],
        MAX,
        resamples=20_000,
        seed=6,
    ),
    {
        **_bootstrap("bs_seed", "the same seed twice", STRATA, MEAN, resamples=500, seed=7),
        "repeat": 2,
        "out": ["returns"],
    },
]

_a, _b = _rng.integers(0, 5, size=7), _rng.integers(0, 5, size=9)
_x, _y = _rng.normal(size=5), _rng.normal(0.3, 1.0, size=6)


def _poi(id_, about, x, y, **kwargs):
    return {"id": id_, "about": about, "call": "probability_of_improvement", "args": [x, y], "kwargs": kwargs}


IMPROVEMENT_TASKS: list[dict] = [
    _poi("poi_ties", "hidden scores with ties", array(_a), array(_b)),
    _poi("poi_lower", "hidden scores with ties, lower is better", _a.tolist(), _b.tolist(), higher_is_better=False),
    _poi("poi_floats", "hidden scores of different lengths", array(_x), array(_y)),
    _poi("poi_lower_floats", "hidden scores, lower is better", array(_y), array(_x), higher_is_better=False),
    _poi("poi_tie", "one run each, equal", [1.0], [1.0]),
]

DECISION_TASKS: list[dict] = [{"id": "decision", "about": "DECISION", "value": {"$global": "DECISION"}}]
DECISION_KEYS = {"iqm_ppo", "iqm_sil", "ci_ppo", "ci_sil", "p_ppo_beats_sil"}


def _iqm(c: Check) -> None:
    for task in IQM_TASKS:
        c.scalar(task["id"])
        c.close(task["id"], atol=1e-9, rtol=1e-9)


def _interval(c: Check, task: str, value) -> tuple[float, float]:
    name = c.describe.get(task, task)
    try:
        pair = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        pair = np.array([])
    c.require(pair.size == 2, f"{name}: return (low, high), two numbers")
    c.require(bool(np.all(np.isfinite(pair))) and pair[0] <= pair[1], f"{name}: (low, high) with low <= high")
    return float(pair[0]), float(pair[1])


def _near(c: Check, task: str, mine, reference, share: float) -> None:
    low, high = _interval(c, task, mine)
    ref_low, ref_high = (float(v) for v in reference)
    tolerance = share * (ref_high - ref_low) + 1e-9
    c.require(
        abs(low - ref_low) <= tolerance and abs(high - ref_high) <= tolerance,
        f"{c.describe[task]}: the interval is not the stratified bootstrap's (off by more than the resampling explains)",
    )


def _bootstrap_check(c: Check) -> None:
    for task in ("bs_mean", "bs_level", "bs_one"):
        _near(c, task, c.value(task), c.ref(task), 0.05)
    _near(c, "bs_max", c.value("bs_max"), c.ref("bs_max"), 0.0)
    first, second = (_interval(c, "bs_seed", v) for v in (c.value("bs_seed", "returns") or [None, None])[:2])
    c.require(first == second, "the same seed must give the same interval")


def _improvement(c: Check) -> None:
    for task in IMPROVEMENT_TASKS:
        c.scalar(task["id"])
        c.close(task["id"], atol=1e-12, rtol=0.0)


def _decision(c: Check) -> None:
    mine, ref = c.value("decision"), c.ref("decision")
    c.require(isinstance(mine, dict), "DECISION must be a dict")
    c.require(set(mine) == DECISION_KEYS, "DECISION must hold " + ", ".join(sorted(DECISION_KEYS)))
    for key in ("iqm_ppo", "iqm_sil", "p_ppo_beats_sil"):
        try:
            value = float(np.asarray(mine[key], dtype=float).reshape(()))
        except (TypeError, ValueError):
            raise Failed(f"DECISION[{key!r}] must be one number") from None
        c.require(bool(np.isclose(value, ref[key], rtol=0, atol=1e-9)), f"DECISION[{key!r}] is wrong")
    for key in ("ci_ppo", "ci_sil"):
        c.describe[key] = f"DECISION[{key!r}]"
        _near(c, key, mine[key], ref[key], 0.1)


SPEC = Spec(
    "12_evaluation",
    hide=["seed_stats.py"],
    tests=[
        Test("test_iqm", IQM_TASKS, _iqm),
        Test("test_bootstrap", BOOTSTRAP_TASKS, _bootstrap_check),
        Test("test_improvement", IMPROVEMENT_TASKS, _improvement),
        Test("test_decision", DECISION_TASKS, _decision),
    ],
)
