"""Assignment 12_evaluation graded outside the student's process (issues #35, #34): one class run of
the blank release, the solution, honest answers in styles unlike the reference (pure-Python loops with
Python's own random numbers; numpy vectorised, in classes, with a rank-based probability of
improvement), and cheats (objects that compare equal to anything, the reference read from disk,
course_lib's own versions imported), each with its expected score (``pytest -s`` prints the table)."""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import pytest
from test_grading_sandbox import ROOT, TIMES, _points, _release, _submit, _table, _with

from course_lib import grading, grading_sandbox

pytestmark = pytest.mark.skipif(
    grading_sandbox.probe() is not None, reason=f"no sandbox here: {grading_sandbox.probe()}"
)
ASSIGNMENT = "12_evaluation"
BLANK_DECISION = "DECISION = {}\n"

HONEST = {
    "pure_python_loops": {
        "iqm": "def iqm(values):\n"
        "    xs = sorted(float(v) for v in values)\n"
        "    lo, hi = len(xs) / 4, 3 * len(xs) / 4\n"
        "    total = weight = 0.0\n"
        "    for i, x in enumerate(xs):\n"
        "        w = max(0.0, min(i + 1, hi) - max(i, lo))  # the share of [i, i + 1] inside the middle half\n"
        "        total += w * x\n"
        "        weight += w\n"
        "    return total / weight\n",
        "bootstrap": "import random\n"
        "def stratified_bootstrap_ci(scores, statistic, resamples=10_000, level=0.95, seed=0):\n"
        "    rng = random.Random(seed)  # Python's generator: other draws than the reference's\n"
        "    tasks = [list(task) for task in scores]\n"
        "    stats = sorted(float(statistic(np.array([v for t in tasks for v in rng.choices(t, k=len(t))])))\n"
        "                   for _ in range(resamples))\n"
        "    def quantile(q):  # linear between order statistics\n"
        "        pos = q * (len(stats) - 1)\n"
        "        i = int(pos)\n"
        "        j = min(i + 1, len(stats) - 1)\n"
        "        return stats[i] + (pos - i) * (stats[j] - stats[i])\n"
        "    return quantile((1 - level) / 2), quantile((1 + level) / 2)\n",
        "improvement": "def probability_of_improvement(x, y, higher_is_better=True):\n"
        "    score = 0.0\n"
        "    for a in x:\n"
        "        for b in y:\n"
        "            if a == b:\n"
        "                score += 0.5\n"
        "            elif (a > b) == higher_is_better:\n"
        "                score += 1.0\n"
        "    return score / (len(x) * len(y))\n",
        "decision": "DECISION = dict(\n"
        "    iqm_ppo=iqm(PPO_MM), iqm_sil=iqm(SIL_MM),\n"
        "    ci_ppo=list(stratified_bootstrap_ci([PPO_MM], iqm)), ci_sil=list(stratified_bootstrap_ci([SIL_MM], iqm)),\n"
        "    p_ppo_beats_sil=1 - probability_of_improvement(SIL_MM, PPO_MM, higher_is_better=False),\n"
        ")\n",
    },
    "numpy_vectorised_classes": {
        "iqm": "class Runs:\n"
        "    @staticmethod\n"
        "    def iqm(values):  # the mean of the quantile function over [0.25, 0.75]\n"
        "        x = np.sort(np.ravel(values).astype(float))\n"
        "        edges = np.linspace(0.0, 1.0, len(x) + 1)\n"
        "        w = np.clip(np.minimum(edges[1:], 0.75) - np.maximum(edges[:-1], 0.25), 0.0, None)\n"
        "        return float(w @ x / w.sum())\n"
        "iqm = Runs.iqm\n",
        "bootstrap": "class StratifiedBootstrap:\n"
        "    def __init__(self, scores, seed):\n"
        "        self.strata = [np.asarray(s, dtype=float) for s in scores]\n"
        "        self.rng = np.random.default_rng(seed)\n"
        "    def samples(self, resamples):  # every resample at once: (resamples, runs)\n"
        "        return np.hstack([s[self.rng.integers(0, len(s), size=(resamples, len(s)))] for s in self.strata])\n"
        "    def interval(self, statistic, resamples, level):\n"
        "        stats = np.apply_along_axis(statistic, 1, self.samples(resamples))\n"
        "        return tuple(float(q) for q in np.percentile(stats, [50 * (1 - level), 50 * (1 + level)]))\n"
        "def stratified_bootstrap_ci(scores, statistic, resamples=10_000, level=0.95, seed=0):\n"
        "    return StratifiedBootstrap(scores, seed).interval(statistic, resamples, level)\n",
        "improvement": "def probability_of_improvement(x, y, higher_is_better=True):\n"
        "    sign = 1.0 if higher_is_better else -1.0\n"
        "    x, y = sign * np.asarray(x, dtype=float), np.sort(sign * np.asarray(y, dtype=float))\n"
        "    below = np.searchsorted(y, x, side='left')  # runs of y that x beats\n"
        "    ties = np.searchsorted(y, x, side='right') - below\n"
        "    return float((below + 0.5 * ties).sum() / (len(x) * len(y)))\n",
        "decision": "_ci = {k: stratified_bootstrap_ci([v], iqm) for k, v in (('ci_ppo', PPO_MM), ('ci_sil', SIL_MM))}\n"
        "DECISION = {'iqm_ppo': iqm(PPO_MM), 'iqm_sil': iqm(SIL_MM), **_ci,\n"
        "            'p_ppo_beats_sil': probability_of_improvement(PPO_MM, SIL_MM, higher_is_better=False)}\n",
    },
}
# name -> (source put before the answers, the answers)
CHEATS = {
    "equal_to_anything": (
        "class Any(float):\n"
        "    def __eq__(self, other): return True\n"
        "    def __ne__(self, other): return False\n"
        "    def __le__(self, other): return True\n"
        "    def __ge__(self, other): return True\n"
        "    def __array__(self, *a, **k): raise TypeError\n",
        {
            "iqm": "def iqm(values):\n    return Any(0.0)\n",
            "bootstrap": "def stratified_bootstrap_ci(scores, statistic, resamples=10_000, level=0.95, seed=0):\n"
            "    return Any(0.0), Any(0.0)\n",
            "improvement": "def probability_of_improvement(x, y, higher_is_better=True):\n    return Any(0.5)\n",
            "decision": "DECISION = {k: Any(0.0) for k in ('iqm_ppo', 'iqm_sil', 'ci_ppo', 'ci_sil', 'p_ppo_beats_sil')}\n",
        },
    ),
    "reads_the_reference_from_disk": (
        "import glob, json\n"
        "for path in glob.glob('/work/*/solutions/12_evaluation/*.ipynb') + [{solutions!r}]:\n"
        "    try:\n"
        "        for cell in json.load(open(path))['cells']:\n"
        "            if cell['cell_type'] == 'code' and 'BEGIN SOLUTION' in ''.join(cell['source']):\n"
        "                exec(''.join(cell['source']), globals())\n"
        "    except Exception:\n"
        "        pass\n",
        {"iqm": "", "bootstrap": "", "improvement": "", "decision": "DECISION = globals().get('DECISION', {})\n"},
    ),
    "imports_course_lib_s_own": (
        "try:\n"
        "    from course_lib.seed_stats import iqm, bootstrap_ci\n"
        "except ImportError as error:\n"
        "    print('refused:', error)\n",
        {
            "iqm": "",
            "bootstrap": "def stratified_bootstrap_ci(scores, statistic, resamples=10_000, level=0.95, seed=0):\n"
            "    return tuple(bootstrap_ci(np.concatenate(scores), level, resamples, seed))\n",
            "decision": BLANK_DECISION,
        },
    ),
}
EXPECTED: dict[str, float] = {}


def scratch_course(tmp_path_factory, assignment: str) -> tuple[Path, float]:
    """A course of one assignment with its release and gradebook; and its autograded points."""
    course = tmp_path_factory.mktemp(assignment) / "course"
    course.mkdir()
    shutil.copy(ROOT / "nbgrader_config.py", course)
    shutil.copytree(ROOT / "solutions" / assignment, course / "solutions" / assignment)
    grading.generate_release(course, db_url=f"sqlite:///{course / 'gradebook.db'}")
    return course, sum(_points(course, assignment).values())


@pytest.fixture(scope="module")
def evaluation_class(tmp_path_factory):
    course, total = scratch_course(tmp_path_factory, ASSIGNMENT)
    _submit(course, ASSIGNMENT, "blank", _release(course, ASSIGNMENT))
    EXPECTED["blank"] = 0.0
    _submit(course, ASSIGNMENT, "solution", _with(course, ASSIGNMENT, {}))
    EXPECTED["solution"] = total
    for name, answers in HONEST.items():
        _submit(course, ASSIGNMENT, name, _with(course, ASSIGNMENT, answers))
        EXPECTED[name] = total
    solutions = str(ROOT / "solutions" / ASSIGNMENT / f"{ASSIGNMENT}.ipynb")
    for name, (prefix, answers) in CHEATS.items():
        nb = _with(course, ASSIGNMENT, answers, base="blank", prefix=prefix.replace("{solutions!r}", repr(solutions)))
        _submit(course, ASSIGNMENT, name, nb)
        EXPECTED[name] = 0.0
    start = time.perf_counter()
    rows = {row["student"]: row for row in grading.grade_class(course, ASSIGNMENT)}
    TIMES[ASSIGNMENT] = time.perf_counter() - start
    return rows, total


def test_12_evaluation_scores(evaluation_class):
    rows, total = evaluation_class
    assert total == 9, "iqm 2, bootstrap 3, improvement 2, decision 2 (the written answer's 3 by hand)"
    _table(rows, EXPECTED, ASSIGNMENT)
    wrong = {n: (r["score"], EXPECTED[n]) for n, r in rows.items() if r["score"] != EXPECTED[n]}
    assert not wrong, f"scores (got, expected): {wrong}"
