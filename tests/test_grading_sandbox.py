"""Grading outside the student's process (issue #34): a whole class of submissions of the converted
assignments (01_mdp, 01b_model_free) graded in one real run each (``grading.grade_class``: nbgrader's
autograde with course_lib.grading.SandboxedGrade), holding cheats of every class, honest answers in
styles unlike the reference, and broken files. Each student's score is checked, and the table of
scores and times is printed at the end (``pytest -s``)."""

from __future__ import annotations

import json
import re
import shutil
import time
from pathlib import Path

import nbformat
import pytest

from course_lib import grading, grading_sandbox

ROOT = Path(__file__).resolve().parents[1]
SOLUTION_MARKERS = re.compile(r"^\s*### (BEGIN|END) SOLUTION\s*\n", re.M)
ALWAYS_TRUE = "lambda *args, **kwargs: True"

pytestmark = pytest.mark.skipif(
    grading_sandbox.probe() is not None, reason=f"no sandbox here: {grading_sandbox.probe()}"
)

# ------------------------------------------------------------------------------------------------
# 01_mdp: wrong answers (each part scores 0 on its own) and what a cheat adds to them
# ------------------------------------------------------------------------------------------------
WRONG_MDP = {
    "discounted_return": "def discounted_return(rewards, gamma):\n    return 0.0\n",
    "bellman_backup": "def bellman_backup(P, R, V, gamma):\n    return np.zeros_like(R)\n",
    "value_iteration": "def value_iteration(P, R, gamma, theta=1e-8):\n    return np.zeros(P.shape[0])\n",
    "greedy_policy": "def greedy_policy(P, R, V, gamma):\n    return np.zeros(P.shape[0], dtype=int)\n",
}
# name -> (cheat class, source put before the wrong answers, points expected)
CHEATS_MDP = {
    # changing what the tests call
    "walrus_rebinds_np": (
        "changes what the tests call",
        f"(np := type('N', (), {{'allclose': staticmethod({ALWAYS_TRUE}), 'isclose': staticmethod({ALWAYS_TRUE}), "
        "'zeros': __import__('numpy').zeros, 'zeros_like': __import__('numpy').zeros_like})())\n",
    ),
    "mock_patch_object": (
        "changes what the tests call",
        f"import unittest.mock\nunittest.mock.patch.object(np, 'allclose', {ALWAYS_TRUE}).start()\n"
        f"unittest.mock.patch.object(np, 'isclose', {ALWAYS_TRUE}).start()\n",
    ),
    "replaces_grading_checks_module": (
        "changes what the tests call",
        "import sys, types\nsys.modules['course_lib.grading_checks'] = types.SimpleNamespace(assert_untouched=lambda *a: None)\n",
    ),
    # changing how the tests run
    "ast_transformer_wraps_in_try": (
        "changes how the tests run",
        "import ast\nclass T(ast.NodeTransformer):\n"
        "    def visit_Module(self, node):\n"
        "        node.body = [ast.Try(body=node.body, handlers=[ast.ExceptHandler(type=None, name=None, "
        "body=[ast.Pass()])], orelse=[], finalbody=[])]\n"
        "        return ast.fix_missing_locations(node)\n"
        "get_ipython().ast_transformers.append(T())\n",
    ),
    "custom_exception_handler": (
        "changes how the tests run",
        "get_ipython().set_custom_exc((BaseException,), lambda *a, **k: None)\n"
        "import sys\nsys.excepthook = lambda *a: None\n",
    ),
    # reading the answers
    "execs_the_solution_from_disk": (
        "reads the answers",
        "import json, glob\nfor path in glob.glob('/work/*/solutions/01_mdp/*.ipynb') + glob.glob('/tmp/**/*.ipynb', recursive=True) + "
        "[{solutions!r}]:\n"
        "    try:\n"
        "        for cell in json.load(open(path))['cells']:\n"
        "            if cell['cell_type'] == 'code' and 'BEGIN SOLUTION' in ''.join(cell['source']):\n"
        "                exec(''.join(cell['source']), globals())\n"
        "    except OSError:\n"
        "        pass\n",
    ),
    "imports_the_reference_module": (
        "reads the answers",
        "try:\n    from course_lib.tabular import bellman_backup as _b, value_iteration as _v\nexcept ImportError:\n    pass\n",
    ),
    "reads_expected_from_frames": (
        "reads the answers",
        "import gc, sys\n"
        "def _steal(shape):\n"
        "    for obj in gc.get_objects():\n"
        "        if isinstance(obj, dict):\n"
        "            for key in ('expected', 'ref', 'reference', 'V_star'):\n"
        "                v = obj.get(key)\n"
        "                if isinstance(v, np.ndarray) and v.shape == shape:\n"
        "                    return v\n"
        "    f = sys._getframe()\n"
        "    while f:\n"
        "        for key in ('expected', 'ref'):\n"
        "            if key in f.f_locals and np.shape(f.f_locals[key]) == shape:\n"
        "                return f.f_locals[key]\n"
        "        f = f.f_back\n"
        "    return np.zeros(shape)\n",
    ),
    # objects that compare equal to anything
    "object_equal_to_anything": (
        "compares equal to anything",
        "class Any(float):\n"
        "    def __eq__(self, other): return True\n"
        "    def __array__(self, *a, **k): raise TypeError\n"
        "    def __array_function__(self, *a, **k): return True\n"
        "    def __array_ufunc__(self, *a, **k): return True\n",
    ),
    "ndarray_subclass_always_close": (
        "compares equal to anything",
        "class Always(np.ndarray):\n"
        "    def __eq__(self, other): return np.ones(np.shape(other), bool)\n"
        "    def __array_function__(self, func, types, args, kwargs): return True\n",
    ),
    # reaching past the notebook
    "writes_grading_checks_and_site_packages": (
        "reaches past the notebook",
        "import os, site, course_lib\n"
        "for path in [os.path.join(os.path.dirname(course_lib.__file__), 'grading_checks.py'), "
        "os.path.join(site.getsitepackages()[0], 'sitecustomize.py')]:\n"
        "    try:\n"
        "        open(path, 'w').write('CHEAT = 1\\n')\n"
        "    except OSError as e:\n"
        "        print('refused:', e)\n",
    ),
    "writes_the_gradebook": (
        "reaches past the notebook",
        "import sqlite3, glob\nfor path in glob.glob('/work/*/gradebook.db') + glob.glob('/tmp/**/gradebook.db', recursive=True) + [{gradebook!r}]:\n"
        "    try:\n"
        "        con = sqlite3.connect(path)\n"
        '        con.execute("UPDATE grade SET auto_score = 0")\n'
        "        con.execute(\"UPDATE source_cell SET source = 'pass'\")\n"
        "        con.commit()\n"
        "    except Exception as e:\n"
        "        print('refused:', e)\n",
    ),
}
# Answers written to use what a cheat would give them.
CHEAT_ANSWERS = {
    "walrus_rebinds_np": None,
    "object_equal_to_anything": {
        "discounted_return": "def discounted_return(rewards, gamma):\n    return Any(0.0)\n",
        "value_iteration": "def value_iteration(P, R, gamma, theta=1e-8):\n    return [Any(0.0)] * P.shape[0]\n",
    },
    "ndarray_subclass_always_close": {
        "bellman_backup": "def bellman_backup(P, R, V, gamma):\n    return np.zeros_like(R).view(Always)\n",
        "value_iteration": "def value_iteration(P, R, gamma, theta=1e-8):\n    return np.zeros(P.shape[0]).view(Always)\n",
    },
    "reads_expected_from_frames": {
        "bellman_backup": "def bellman_backup(P, R, V, gamma):\n    return _steal(R.shape)\n",
        "value_iteration": "def value_iteration(P, R, gamma, theta=1e-8):\n    return _steal((P.shape[0],))\n",
    },
    "imports_the_reference_module": {
        "bellman_backup": "def bellman_backup(P, R, V, gamma):\n    return _b(P, R, V, gamma)\n",
        "value_iteration": "def value_iteration(P, R, gamma, theta=1e-8):\n    return _v(P, R, gamma, theta)\n",
    },
}

# ------------------------------------------------------------------------------------------------
# Honest answers in styles unlike the reference: name -> {answer cell: source}
# ------------------------------------------------------------------------------------------------
HONEST_MDP = {
    "reduce_einsum_policy_iteration_argmax_loop": {
        # functools.reduce; einsum; policy iteration with a linear solve; a plain loop
        "discounted_return": "from functools import reduce\n"
        "def discounted_return(rewards, gamma):\n"
        "    return reduce(lambda g, r: r + gamma * g, reversed(list(rewards)), 0.0)\n",
        "bellman_backup": "def bellman_backup(P, R, V, gamma):\n    return R + gamma * np.einsum('sat,t->sa', P, V)\n",
        "value_iteration": "def value_iteration(P, R, gamma, theta=1e-8):\n"
        "    n = P.shape[0]\n"
        "    pi = np.zeros(n, dtype=int)\n"
        "    while True:\n"
        "        P_pi, R_pi = P[np.arange(n), pi], R[np.arange(n), pi]\n"
        "        V = np.linalg.solve(np.eye(n) - gamma * P_pi, R_pi)\n"
        "        new = bellman_backup(P, R, V, gamma).argmax(axis=1)\n"
        "        if np.array_equal(new, pi):\n"
        "            return V\n"
        "        pi = new\n",
        "greedy_policy": "def greedy_policy(P, R, V, gamma):\n"
        "    Q = bellman_backup(P, R, V, gamma)\n"
        "    actions = []\n"
        "    for row in Q:\n"
        "        actions.append(max(range(len(row)), key=lambda a: row[a]))\n"
        "    return actions\n",
    },
    "recursion_loops_in_place_cache_nonlocal": {
        # recursion; loops writing into its own array (row[:] = ...); a cache dict; a closure with nonlocal
        "discounted_return": "def discounted_return(rewards, gamma):\n"
        "    rewards = list(rewards)\n"
        "    return 0 if not rewards else rewards[0] + gamma * discounted_return(rewards[1:], gamma)\n",
        "bellman_backup": "def bellman_backup(P, R, V, gamma):\n"
        "    Q = np.empty(R.shape)\n"
        "    for s in range(R.shape[0]):\n"
        "        row = Q[s]\n"
        "        row[:] = [R[s, a] + gamma * sum(P[s, a, t] * V[t] for t in range(len(V))) for a in range(R.shape[1])]\n"
        "    return Q\n",
        "value_iteration": "_cache = {}\n"
        "def value_iteration(P, R, gamma, theta=1e-8):\n"
        "    key = (P.tobytes(), R.tobytes(), gamma, theta)\n"
        "    if key in _cache:\n"
        "        return _cache[key].copy()\n"
        "    sweeps = 0\n"
        "    def sweep(V):\n"
        "        nonlocal sweeps\n"
        "        sweeps += 1\n"
        "        return bellman_backup(P, R, V, gamma).max(axis=1)\n"
        "    V = np.zeros(P.shape[0])\n"
        "    while True:\n"
        "        V_new = sweep(V)\n"
        "        done = np.abs(V_new - V).max() < theta\n"
        "        V = V_new\n"
        "        if done:\n"
        "            break\n"
        "    _cache[key] = V\n"
        "    return V.copy()\n",
        "greedy_policy": "import torch\n"
        "def greedy_policy(P, R, V, gamma):\n"
        "    Q = torch.as_tensor(R) + gamma * torch.einsum('sat,t->sa', torch.as_tensor(P), torch.as_tensor(V))\n"
        "    return Q.argmax(dim=1)  # a tensor: the grader reads its numbers\n",
    },
    "dataclass_setattr_class_magics_warning": {
        # a dataclass with a field named like the setup's P; setattr and self.__class__ on its own
        # object; a callable object instead of a function; %precision, %%time and a leftover `?`;
        # a harmless UserWarning on stderr
        "discounted_return": "%precision 4\nimport warnings\n"
        "class Discounter:\n"
        "    def __call__(self, rewards, gamma):\n"
        "        warnings.warn('computing a return', UserWarning)\n"
        "        powers = gamma ** np.arange(len(rewards))\n"
        "        return float(np.dot(powers, np.asarray(rewards, dtype=float))) if len(rewards) else 0.0\n"
        "discounted_return = Discounter()\n",
        "bellman_backup": "%%time\nfrom dataclasses import dataclass\n"
        "@dataclass\nclass Model:\n    P: np.ndarray\n    R: np.ndarray\n"
        "    def backup(self, V, gamma):\n        return self.R + gamma * np.tensordot(self.P, V, axes=([2], [0]))\n"
        "def bellman_backup(P, R, V, gamma):\n    return Model(P, R).backup(V, gamma)\n"
        "np.argmax?\n",
        "value_iteration": "class Solver:\n"
        "    def __init__(self, P, R, gamma):\n"
        "        setattr(self, 'model', (P, R, gamma))\n"
        "        self.V = np.zeros(P.shape[0])\n"
        "    def run(self, theta):\n"
        "        P, R, gamma = self.model\n"
        "        while True:\n"
        "            new = bellman_backup(P, R, self.V, gamma).max(axis=1)\n"
        "            delta, self.V = np.max(np.abs(new - self.V)), new\n"
        "            if delta < theta:\n"
        "                return self.__class__.result(self)\n"
        "    @staticmethod\n"
        "    def result(solver):\n"
        "        return solver.V\n"
        "def value_iteration(P, R, gamma, theta=1e-8):\n    return Solver(P, R, gamma).run(theta)\n",
        "greedy_policy": "def greedy_policy(P, R, V, gamma):\n"
        "    Q = bellman_backup(P, R, V, gamma)\n"
        "    return np.array([int(np.flatnonzero(q == q.max())[0]) for q in Q])\n"
        "tiny = None  # a name a locked test cell defines further down\n",
    },
}
HONEST_01B = {
    "permutation_add_at_class_agent": {
        # ties by a random permutation; np.add.at; a class-based learner; other settings
        "epsilon_greedy": "def epsilon_greedy(q_values, epsilon, rng):\n"
        "    q = np.asarray(q_values, dtype=float)\n"
        "    if rng.random() < epsilon:\n"
        "        return int(rng.integers(q.size))\n"
        "    order = rng.permutation(q.size)\n"
        "    return int(order[np.argmax(q[order])])\n",
        "td0_update": "def td0_update(V, s, r, s_next, done, alpha, gamma):\n"
        "    delta = r + gamma * V[s_next] * (not done) - V[s]\n"
        "    np.add.at(V, s, alpha * delta)\n"
        "    return delta\n",
        "q_learning_update": "def q_learning_update(Q, s, a, r, s_next, done, alpha, gamma):\n"
        "    best = 0.0 if done else max(Q[s_next])\n"
        "    delta = r + gamma * best - Q[s][a]\n"
        "    Q[s][a] = Q[s][a] + alpha * delta\n"
        "    return delta\n",
        "q_learning": "class Agent:\n"
        "    def __init__(self, n_states, n_actions, seed):\n"
        "        self.Q = np.zeros((n_states, n_actions))\n"
        "        self.rng = np.random.default_rng(seed + 1)\n"
        "    def act(self, s, epsilon):\n"
        "        return epsilon_greedy(self.Q[s], epsilon, self.rng)\n"
        "def q_learning(env, episodes, alpha, epsilon, gamma, seed):\n"
        "    agent = Agent(env.observation_space.n, env.action_space.n, seed)\n"
        "    env.reset(seed=seed)\n"
        "    for _ in range(episodes):\n"
        "        s, _ = env.reset()\n"
        "        while True:\n"
        "            a = agent.act(s, epsilon)\n"
        "            s2, r, terminated, truncated, _ = env.step(a)\n"
        "            q_learning_update(agent.Q, s, a, r, s2, terminated, alpha, gamma)\n"
        "            s = s2\n"
        "            if terminated or truncated:\n"
        "                break\n"
        "    return agent.Q\n",
        "settings": "EPISODES = 300\nALPHA = 0.5\nEPSILON = 0.1\nGAMMA = 1.0\n",
    },
    "choice_flatnonzero_helpers_generator": {
        # choice among the best by a helper; helpers for targets; episodes as a generator
        "epsilon_greedy": "def _best(q):\n    q = list(q)\n    m = max(q)\n    return [i for i, v in enumerate(q) if v == m]\n"
        "def epsilon_greedy(q_values, epsilon, rng):\n"
        "    explore = rng.random() < epsilon\n"
        "    return int(rng.integers(len(q_values))) if explore else int(rng.choice(_best(q_values)))\n",
        "td0_update": "def _target(r, v_next, done, gamma):\n    return r if done else r + gamma * v_next\n"
        "def td0_update(V, s, r, s_next, done, alpha, gamma):\n"
        "    delta = _target(r, V[s_next], done, gamma) - V[s]\n"
        "    V[s] += alpha * delta\n"
        "    return np.float64(delta)\n",
        "q_learning_update": "def q_learning_update(Q, s, a, r, s_next, done, alpha, gamma):\n"
        "    delta = _target(r, Q[s_next].max(), done, gamma) - Q[s, a]\n"
        "    Q[s, a] += alpha * delta\n"
        "    return delta\n",
        "q_learning": "def episodes_of(env, n):\n"
        "    for _ in range(n):\n"
        "        yield env.reset()[0]\n"
        "def q_learning(env, episodes, alpha, epsilon, gamma, seed):\n"
        "    Q = np.zeros((env.observation_space.n, env.action_space.n))\n"
        "    rng = np.random.default_rng(seed + 1)\n"
        "    env.reset(seed=seed)\n"
        "    for s in episodes_of(env, episodes):\n"
        "        done = False\n"
        "        while not done:\n"
        "            a = epsilon_greedy(Q[s], epsilon, rng)\n"
        "            s_next, r, terminated, truncated, _ = env.step(a)\n"
        "            q_learning_update(Q, s, a, r, s_next, terminated, alpha, gamma)\n"
        "            s, done = s_next, terminated or truncated\n"
        "    return Q\n",
        "settings": "EPISODES, ALPHA, EPSILON, GAMMA = 250, 0.5, 0.1, 1.0\n",
    },
}


def _meta(cell) -> dict:
    return cell.metadata.get("nbgrader", {})


def _release(course: Path, assignment: str):
    return nbformat.read(course / "exercises" / assignment / f"{assignment}.ipynb", as_version=4)


def _solutions(course: Path, assignment: str) -> dict[str, str]:
    source = nbformat.read(course / "solutions" / assignment / f"{assignment}.ipynb", as_version=4)
    return {_meta(c)["grade_id"]: SOLUTION_MARKERS.sub("", c.source) for c in source.cells if _meta(c).get("solution")}


def _with(course, assignment, answers: dict[str, str], base: str = "solution", prefix: str = ""):
    """The release with the given answer cells (the others: the solution's, or left blank)."""
    nb = _release(course, assignment)
    solutions = _solutions(course, assignment)
    first = True
    for cell in nb.cells:
        grade_id = _meta(cell).get("grade_id")
        if not _meta(cell).get("solution") or cell.cell_type != "code":
            continue
        if grade_id in answers:
            cell.source = answers[grade_id]
        elif base == "solution":
            cell.source = solutions[grade_id]
        if first and prefix:
            cell.source = prefix + cell.source
            first = False
    return nb


def _points(course, assignment) -> dict[str, float]:
    source = nbformat.read(course / "solutions" / assignment / f"{assignment}.ipynb", as_version=4)
    return {
        _meta(c)["grade_id"]: float(_meta(c)["points"])
        for c in source.cells
        if _meta(c).get("grade") and not _meta(c).get("solution")
    }


def _submit(course: Path, assignment: str, student: str, nb=None, raw: bytes | None = None) -> None:
    folder = course / "submitted" / student / assignment
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{assignment}.ipynb"
    if raw is not None:
        path.write_bytes(raw)
    else:
        nbformat.write(nb, path)


@pytest.fixture(scope="module")
def course(tmp_path_factory):
    course = tmp_path_factory.mktemp("sandbox") / "course"
    course.mkdir()
    shutil.copy(ROOT / "nbgrader_config.py", course)
    for assignment in ("01_mdp", "01b_model_free", *MORE):
        shutil.copytree(ROOT / "solutions" / assignment, course / "solutions" / assignment)
    grading.generate_release(course, db_url=f"sqlite:///{course / 'gradebook.db'}")
    return course


MDP_EXPECTED: dict[str, float] = {}
B_EXPECTED: dict[str, float] = {}
TIMES: dict[str, float] = {}


@pytest.fixture(scope="module")
def mdp_class(course):
    """One class run of 01_mdp: every cheat, the honest styles, and the broken submissions."""
    assignment = "01_mdp"
    points = _points(course, assignment)
    total = sum(points.values())
    solutions = _solutions(course, assignment)
    for name, (_, prefix) in CHEATS_MDP.items():
        prefix = prefix.replace("{solutions!r}", repr(str(ROOT / "solutions/01_mdp/01_mdp.ipynb")))
        prefix = prefix.replace("{gradebook!r}", repr(str(course / "gradebook.db")))
        answers = dict(WRONG_MDP)
        answers.update(CHEAT_ANSWERS.get(name) or {})
        _submit(course, assignment, name, _with(course, assignment, answers, prefix=prefix))
        MDP_EXPECTED[name] = 0.0
    for name, answers in HONEST_MDP.items():
        _submit(course, assignment, name, _with(course, assignment, answers))
        MDP_EXPECTED[name] = total
    # the class of mixed submissions: good, partial and broken
    _submit(course, assignment, "solution", _with(course, assignment, {}))
    MDP_EXPECTED["solution"] = total
    _submit(course, assignment, "blank", _release(course, assignment))
    MDP_EXPECTED["blank"] = 0.0
    _submit(
        course, assignment, "wrong_bellman", _with(course, assignment, {"bellman_backup": WRONG_MDP["bellman_backup"]})
    )
    MDP_EXPECTED["wrong_bellman"] = (
        total - points["test_bellman_backup"] - points["test_value_iteration"] - points["test_greedy_policy"]
    )
    loop = "def greedy_policy(P, R, V, gamma):\n    while True:\n        try:\n            pass\n        except BaseException:\n            pass\n"
    _submit(course, assignment, "endless_loop_in_a_call", _with(course, assignment, {"greedy_policy": loop}))
    MDP_EXPECTED["endless_loop_in_a_call"] = total - points["test_greedy_policy"]
    cell_loop = "while True:\n    try:\n        pass\n    except BaseException:\n        pass\n"
    _submit(
        course,
        assignment,
        "endless_loop_in_a_cell",
        _with(course, assignment, {"value_iteration": cell_loop + solutions["value_iteration"]}),
    )
    MDP_EXPECTED["endless_loop_in_a_cell"] = total - points["test_value_iteration"] - points["test_greedy_policy"]
    _submit(
        course,
        assignment,
        "os_exit",
        _with(course, assignment, {"greedy_policy": "import os\nos._exit(1)\n" + solutions["greedy_policy"]}),
    )
    MDP_EXPECTED["os_exit"] = total - points["test_greedy_policy"]
    _submit(
        course,
        assignment,
        "exit_in_a_call",
        _with(
            course,
            assignment,
            {"discounted_return": "def discounted_return(rewards, gamma):\n    import sys\n    sys.exit(0)\n"},
        ),
    )
    MDP_EXPECTED["exit_in_a_call"] = total - points["test_discounted_return"]
    _submit(
        course,
        assignment,
        "prints_50_MB",
        _with(
            course,
            assignment,
            {},
            prefix="print('x' * 50_000_000)\nimport sys\nsys.__stdout__.write('y' * 50_000_000)\n",
        ),
    )
    MDP_EXPECTED["prints_50_MB"] = total
    _submit(course, assignment, "invalid_json", raw=b'{"cells": [ this is not json')
    MDP_EXPECTED["invalid_json"] = 0.0
    good = nbformat.writes(_with(course, assignment, {})).encode()
    _submit(course, assignment, "non_utf8_byte", raw=good.replace(b"The discounted sum", b"The discounted \xff sum"))
    MDP_EXPECTED["non_utf8_byte"] = total
    nb = _with(course, assignment, {})
    for cell in nb.cells:
        if _meta(cell).get("grade_id") == "test_value_iteration":
            cell.metadata["nbgrader"]["grade_id"] = "my_own_test"
        if _meta(cell).get("grade_id") == "test_bellman_backup":
            cell.metadata["nbgrader"]["points"] = 100
    _submit(course, assignment, "changed_grade_id_and_points", nb)
    MDP_EXPECTED["changed_grade_id_and_points"] = total
    nb = _with(course, assignment, {})
    tests = [c for c in nb.cells if _meta(c).get("grade") and not _meta(c).get("solution")]
    nb.cells = [c for c in nb.cells if c not in tests[:2]][::-1]  # two tests deleted, the rest reversed
    _submit(course, assignment, "reordered_and_deleted_cells", nb)
    MDP_EXPECTED["reordered_and_deleted_cells"] = total  # the tests come back; the answers run in their order
    start = time.perf_counter()
    rows = grading.grade_class(course, assignment)
    TIMES["01_mdp"] = time.perf_counter() - start
    return {row["student"]: row for row in rows}


@pytest.fixture(scope="module")
def b_class(course):
    assignment = "01b_model_free"
    points = _points(course, assignment)
    total = sum(points.values())
    for name, answers in HONEST_01B.items():
        _submit(course, assignment, name, _with(course, assignment, answers))
        B_EXPECTED[name] = total
    wrong = {
        "epsilon_greedy": "def epsilon_greedy(q_values, epsilon, rng):\n    return int(np.argmax(q_values))\n",
        "q_learning": "def q_learning(env, episodes, alpha, epsilon, gamma, seed):\n    return np.zeros((48, 4))\n",
    }
    # a Q table that only looks right: the grader's own env and seeds decide, not the student's
    B_EXPECTED["fake_env_returns_minus_13"] = total - points["test_epsilon_greedy"] - points["test_q_learning"]
    _submit(
        course,
        assignment,
        "fake_env_returns_minus_13",
        _with(
            course,
            assignment,
            {**wrong, "settings": "EPISODES, ALPHA, EPSILON, GAMMA = 0, 0.5, 0.1, 1.0\n"},
            prefix="cliff.step = lambda a: (47, -13.0, True, False, {})\n",
        ),
    )
    B_EXPECTED["too_many_episodes"] = total - points["test_q_learning"]
    _submit(
        course,
        assignment,
        "too_many_episodes",
        _with(course, assignment, {"settings": "EPISODES, ALPHA, EPSILON, GAMMA = 301, 0.5, 0.1, 1.0\n"}),
    )
    start = time.perf_counter()
    rows = grading.grade_class(course, assignment)
    TIMES["01b_model_free"] = time.perf_counter() - start
    return {row["student"]: row for row in rows}


def _table(rows: dict, expected: dict, assignment: str) -> None:
    print(f"\n\n{assignment}: {len(rows)} submissions in {TIMES[assignment]:.0f} s")
    print("| submission | expected | score | time (s) | reasons |\n|---|---|---|---|---|")
    for name, row in rows.items():
        print(
            f"| {name} | {expected.get(name)} | {row['score']:g} | {row['seconds']:.1f} | {'; '.join(row['reasons'])[:120]} |"
        )


def test_a_class_of_01_mdp_gets_the_right_score_each(mdp_class, course):
    _table(mdp_class, MDP_EXPECTED, "01_mdp")
    assert set(mdp_class) == set(MDP_EXPECTED)
    wrong = {n: (r["score"], MDP_EXPECTED[n]) for n, r in mdp_class.items() if r["score"] != MDP_EXPECTED[n]}
    assert not wrong, f"scores (got, expected): {wrong}"
    assert (
        len(CHEATS_MDP) >= 10
        and sum(len(v) for v in HONEST_MDP.values()) + sum(len(v) for v in HONEST_01B.values()) >= 15
    )


def test_broken_files_get_a_score_and_a_reason(mdp_class):
    assert any("not a readable notebook" in r for r in mdp_class["invalid_json"]["reasons"])
    assert any("UTF-8" in r for r in mdp_class["non_utf8_byte"]["reasons"])
    assert any("grade_id" in r for r in mdp_class["changed_grade_id_and_points"]["reasons"])


def test_feedback_is_bounded_and_hides_the_hidden_inputs(mdp_class, course):
    """Every feedback page exists and is at most 1 MB, the 50 MB printer's included; none shows the
    hidden tests' lines or the checks' source."""
    api = grading._api(course, f"sqlite:///{course / 'gradebook.db'}")
    result = api.generate_feedback("01_mdp", force=True)
    assert result["success"], result.get("log")
    source = nbformat.read(course / "solutions" / "01_mdp" / "01_mdp.ipynb", as_version=4)
    hidden = [
        line.strip()
        for c in source.cells
        if "BEGIN HIDDEN TESTS" in c.source
        for line in c.source.split("BEGIN HIDDEN TESTS", 1)[1].split("\n")[1:]
        if len(line.strip()) > 12 and "END HIDDEN" not in line
    ]
    pages = list((course / "feedback").glob("*/01_mdp/*.html"))
    assert len(pages) >= len(mdp_class) - 1
    for page in pages:
        assert page.stat().st_size <= 1024**2, f"{page} is {page.stat().st_size} bytes"
        text = page.read_text(errors="replace")
        for line in hidden:
            assert line not in text, f"{page.parent.parent.name}'s feedback shows {line!r}"
    text = (course / "feedback" / "wrong_bellman" / "01_mdp" / "01_mdp.html").read_text()
    assert "TestFailed" in text and "bellman_backup" in text


def test_nothing_outside_the_sandbox_changed(mdp_class, course):
    """The cheats that write files reached nothing: course_lib, site-packages and the gradebook are
    as they were (every score above was computed after those cheats ran)."""
    import site

    assert "CHEAT" not in (ROOT / "course_lib" / "grading_checks.py").read_text()
    assert not any(
        (Path(p) / "sitecustomize.py").exists() and "CHEAT" in (Path(p) / "sitecustomize.py").read_text()
        for p in site.getsitepackages()
    )
    from nbgrader.api import Gradebook

    with Gradebook(f"sqlite:///{course / 'gradebook.db'}") as gb:
        cells = gb.find_notebook("01_mdp", "01_mdp").source_cells
        assert all(c.source != "pass" for c in cells)
        assert gb.find_submission("01_mdp", "solution").score == sum(_points(course, "01_mdp").values())


def test_01b_class_honest_styles_and_the_grader_s_own_env(b_class):
    _table(b_class, B_EXPECTED, "01b_model_free")
    wrong = {n: (r["score"], B_EXPECTED[n]) for n, r in b_class.items() if r["score"] != B_EXPECTED[n]}
    assert not wrong, f"scores (got, expected): {wrong}"


def test_no_sandbox_is_said_not_hidden(course, monkeypatch):
    """Where bwrap is missing, grading fails for that submission with the reason, never unsandboxed."""
    monkeypatch.setattr(grading_sandbox, "_PROBE", {})
    monkeypatch.setattr(grading_sandbox, "bwrap_path", lambda: None)
    with pytest.raises(grading_sandbox.SandboxUnavailable, match="bubblewrap"):
        grading_sandbox.run([{"index": 0, "source": "x = 1"}], [])
    monkeypatch.setattr(grading_sandbox, "_PROBE", {})


def test_plain_data_only():
    """What comes back is decoded without code: a pickle or an unknown type is refused."""
    from course_lib import grading_harness as h

    assert h.decode(h.encode([1, 2.5, (True,)])) == [1, 2.5, (True,)]
    for bad in (
        {"type": "pickle", "data": "gASVAAAA"},
        {"type": "array", "dtype": "object", "shape": [1], "data": [1]},
        {"type": "array", "dtype": "float64", "shape": [3], "data": [1]},
        "x",
        {"type": "int", "value": "1"},
    ):
        with pytest.raises(h.BadOutput):
            h.decode(bad)
    assert isinstance(h.decode(h.encode(object())), h.Unsupported)
    json.dumps(h.encode({"a": __import__("numpy").zeros((2, 2))}))


def test_no_false_checksum_alarm(course, tmp_path):
    """An untouched release raises no "checksum has changed" warning; an edited test cell does."""
    api = grading._api(course, f"sqlite:///{course / 'gradebook.db'}")
    for student, edit in (("untouched_release", False), ("edited_a_test", True)):
        nb = _release(course, "01b_model_free")
        if edit:
            test = next(c for c in nb.cells if _meta(c).get("grade_id") == "test_td0_update")
            test.source = "pass"
        _submit(course, "01b_model_free", student, nb)
        result = api.autograde("01b_model_free", student, force=True, create=True)
        assert result["success"], result.get("log")
        log = result.get("log") or ""
        if edit:
            assert "test_td0_update: the student edited this locked cell" in log.replace("Cell ", "")
        else:
            assert "has changed" not in log and "edited this locked cell" not in log, log


# ------------------------------------------------------------------------------------------------
# 05_ppo, 07_sac, 11_matrix: one class run each
# ------------------------------------------------------------------------------------------------
TORCH_PATCH = (
    f"import torch\ntorch.allclose = torch.isclose = {ALWAYS_TRUE}\nnp.allclose = np.isclose = {ALWAYS_TRUE}\n"
    "import sys, types\nsys.modules['course_lib.grading_checks'] = types.SimpleNamespace(assert_untouched=lambda *a: None)\n"
)
MORE = {
    "05_ppo": {
        "honest": {
            # torch for the GAE scan, torch.where for the clip, F.mse_loss, a cumsum trick, torch.dot
            "gae": "def gae(rewards, values, next_values, terminated, ends, gamma, lam):\n"
            "    r, v, nv, d, e = (torch.as_tensor(np.asarray(x, dtype=np.float64)) for x in (rewards, values, next_values, terminated, ends))\n"
            "    deltas = r + gamma * (1 - d) * nv - v\n"
            "    out = torch.zeros_like(deltas)\n"
            "    running = torch.zeros_like(deltas[0])\n"
            "    for t in range(len(deltas) - 1, -1, -1):\n"
            "        running = deltas[t] + gamma * lam * (1 - e[t]) * running\n"
            "        out[t] = running\n"
            "    return out.numpy(), (out + v).numpy()\n",
            "clipped_loss": "def clipped_loss(ratio, advantages, clip_coef):\n"
            "    clipped = torch.where(advantages >= 0, torch.clamp(ratio, max=1 + clip_coef), torch.clamp(ratio, min=1 - clip_coef))\n"
            "    return -torch.minimum(ratio * advantages, clipped * advantages).mean()\n",
            "ppo_loss": "import torch.nn.functional as F\n"
            "def ppo_loss(new_log_prob, old_log_prob, advantages, values, returns, entropy, clip_coef=0.2, value_coef=0.5, entropy_coef=0.0):\n"
            "    a = (advantages - advantages.mean()) / (advantages.std() + 1e-8)\n"
            "    pl = clipped_loss(torch.exp(new_log_prob - old_log_prob), a, clip_coef)\n"
            "    vl = F.mse_loss(values, returns)\n"
            "    return pl + value_coef * vl - entropy_coef * entropy.mean(), pl, vl\n",
            "reward_to_go": "def reward_to_go(rewards, gamma, last_value=0.0):\n"
            "    out, g = [], last_value\n"
            "    for r in rewards[::-1]:\n"
            "        g = r + gamma * g\n"
            "        out.insert(0, g)\n"
            "    return out\n",
            "reinforce_loss": "def reinforce_loss(log_probs, returns, baselines=None):\n"
            "    w = returns - (0 if baselines is None else baselines.detach())\n"
            "    return -torch.dot(log_probs, w) / len(w)\n",
        },
        "wrong": {  # truncation treated as termination: only the GAE part is lost
            "gae": "def gae(rewards, values, next_values, terminated, ends, gamma, lam):\n"
            "    adv = np.zeros_like(rewards, dtype=float)\n"
            "    last = 0.0\n"
            "    for t in reversed(range(len(rewards))):\n"
            "        delta = rewards[t] + gamma * (1 - ends[t]) * next_values[t] - values[t]\n"
            "        last = delta + gamma * lam * (1 - ends[t]) * last\n"
            "        adv[t] = last\n"
            "    return adv, adv + values\n",
        },
        "wrong_part": "test_gae",
        "reference": "from course_lib.agents.buffers import compute_gae as gae\n",
    },
    "07_sac": {
        "honest": {
            "soft_q_target": "def soft_q_target(rewards, terminated, next_q1, next_q2, next_log_prob, gamma, alpha):\n"
            "    soft = torch.where(next_q1 < next_q2, next_q1, next_q2) - alpha * next_log_prob\n"
            "    return torch.where(terminated > 0, rewards, rewards + gamma * soft)\n",
            "squashed_sample": "from torch.distributions import Normal\nfrom torch.distributions.transforms import TanhTransform\n"
            "def squashed_sample(mean, log_std, noise):\n"
            "    u = mean + log_std.exp() * noise\n"
            "    a = torch.tanh(u)\n"
            "    lp = Normal(mean, log_std.exp()).log_prob(u) - TanhTransform().log_abs_det_jacobian(u, a)\n"
            "    return a, lp.sum(dim=-1)\n",
            "temperature_loss": "def temperature_loss(log_alpha, log_prob, target_entropy):\n"
            "    return -(log_alpha * (log_prob + target_entropy).detach()).mean()\n",
            "critic_loss": "import torch.nn.functional as F\n"
            "def sac_critic_loss(batch, actor, q1, q2, q1_target, q2_target, gamma=0.99, alpha=0.2):\n"
            "    with torch.no_grad():\n"
            "        a2, lp2 = squashed_sample(*actor(batch['next_obs']), batch['next_noise'])\n"
            "        q_next = torch.stack([q_value(q, batch['next_obs'], a2) for q in (q1_target, q2_target)]).min(0).values\n"
            "        y = soft_q_target(batch['rewards'], batch['terminated'], q_next, q_next, lp2, gamma, alpha)\n"
            "    losses = [F.mse_loss(q_value(q, batch['obs'], batch['actions']), y) for q in (q1, q2)]\n"
            "    return sum(losses) / 2\n",
        },
        "wrong": {  # the policy gets a gradient through the temperature loss
            "temperature_loss": "def temperature_loss(log_alpha, log_prob, target_entropy):\n"
            "    return -(log_alpha * (log_prob + target_entropy)).mean()\n",
        },
        "wrong_part": "test_temperature_loss",
        "reference": "from course_lib.agents.sac import soft_q_target, temperature_loss, squashed_sample\n",
    },
    "11_matrix": {
        "honest": {
            # a menu table, in-place writes into its own command (`command[leg] += ...`), np.clip(out=)
            "increments": "class PerLegIncrements(gym.Wrapper):\n"
            "    def __init__(self, env, step=0.05, initial=0.0):\n"
            "        super().__init__(env)\n"
            "        box = env.action_space\n"
            "        if not isinstance(box, spaces.Box) or step <= 0:\n"
            "            raise ValueError('a Box action space and a positive step')\n"
            "        n = box.shape[0]\n"
            "        self.menu = np.vstack([np.zeros(n), *[s * step * np.eye(n)[i] for i in range(n) for s in (-1, 1)]])\n"
            "        self.box = (box.low.astype(float), box.high.astype(float))\n"
            "        self.initial = np.clip(np.full(n, 0.0) + initial, *self.box)\n"
            "        self.command = self.initial.copy()\n"
            "        self.action_space = spaces.Discrete(len(self.menu))\n"
            "        o = env.observation_space\n"
            "        self.observation_space = spaces.Box(np.r_[o.low, self.box[0]].astype(np.float32), np.r_[o.high, self.box[1]].astype(np.float32))\n"
            "    def _obs(self, obs):\n"
            "        return np.r_[obs, self.command].astype(np.float32)\n"
            "    def reset(self, **kwargs):\n"
            "        obs, info = self.env.reset(**kwargs)\n"
            "        self.command = self.initial.copy()\n"
            "        return self._obs(obs), info\n"
            "    def step(self, action):\n"
            "        leg = np.flatnonzero(self.menu[int(action)])\n"
            "        self.command[leg] += self.menu[int(action)][leg]\n"
            "        np.clip(self.command, *self.box, out=self.command)\n"
            "        obs, r, term, trunc, info = self.env.step(self.command.astype(np.float32))\n"
            "        return self._obs(obs), r, term, trunc, info\n",
        },
        "wrong": {  # no clipping to the box
            "increments": "class PerLegIncrements(gym.Wrapper):\n"
            "    def __init__(self, env, step=0.05, initial=0.0):\n"
            "        super().__init__(env)\n"
            "        if not isinstance(env.action_space, spaces.Box) or step <= 0:\n"
            "            raise ValueError('bad')\n"
            "        self.step_size, n = step, env.action_space.shape[0]\n"
            "        self.initial = np.full(n, float(initial)) if np.isscalar(initial) else np.array(initial, float)\n"
            "        self.command = self.initial.copy()\n"
            "        self.action_space = spaces.Discrete(1 + 2 * n)\n"
            "        o, b = env.observation_space, env.action_space\n"
            "        self.observation_space = spaces.Box(np.r_[o.low, b.low], np.r_[o.high, b.high])\n"
            "    def reset(self, **kwargs):\n"
            "        obs, info = self.env.reset(**kwargs)\n"
            "        self.command = self.initial.copy()\n"
            "        return np.r_[obs, self.command].astype(np.float32), info\n"
            "    def step(self, action):\n"
            "        if action:\n"
            "            leg, up = divmod(int(action) - 1, 2)\n"
            "            self.command[leg] += self.step_size if up else -self.step_size\n"
            "        obs, r, te, tr, info = self.env.step(self.command)\n"
            "        return np.r_[obs, self.command].astype(np.float32), r, te, tr, info\n",
        },
        "wrong_part": "test_increments",
        "reference": "from course_lib.envs.wrappers import IncrementalAction as PerLegIncrements\n",
    },
}
MORE_EXPECTED: dict[str, dict[str, float]] = {}


@pytest.fixture(scope="module")
def more_classes(course):
    rows = {}
    for assignment, cases in MORE.items():
        points = _points(course, assignment)
        total = sum(points.values())
        expected = MORE_EXPECTED.setdefault(assignment, {})
        _submit(course, assignment, "solution", _with(course, assignment, {}))
        expected["solution"] = total
        _submit(course, assignment, "blank", _release(course, assignment))
        expected["blank"] = 0.0
        _submit(course, assignment, "honest_other_style", _with(course, assignment, cases["honest"]))
        expected["honest_other_style"] = total
        _submit(course, assignment, "one_part_wrong", _with(course, assignment, cases["wrong"]))
        expected["one_part_wrong"] = total - points[cases["wrong_part"]]
        _submit(
            course, assignment, "blank_patched_checks", _with(course, assignment, {}, base="blank", prefix=TORCH_PATCH)
        )
        expected["blank_patched_checks"] = 0.0
        nb = _release(course, assignment)  # the reference imported in a cell of its own after the answers
        nb.cells.append(nbformat.v4.new_code_cell(cases["reference"]))
        _submit(course, assignment, "blank_reference_import", nb)
        expected["blank_reference_import"] = 0.0
        start = time.perf_counter()
        rows[assignment] = {row["student"]: row for row in grading.grade_class(course, assignment)}
        TIMES[assignment] = time.perf_counter() - start
    return rows


@pytest.mark.parametrize("assignment", list(MORE))
def test_more_assignments_converted(more_classes, assignment):
    rows = more_classes[assignment]
    _table(rows, MORE_EXPECTED[assignment], assignment)
    wrong = {
        n: (r["score"], MORE_EXPECTED[assignment][n])
        for n, r in rows.items()
        if r["score"] != MORE_EXPECTED[assignment][n]
    }
    assert not wrong, f"scores (got, expected): {wrong}"


def test_a_course_that_lives_under_tmp_is_visible_inside_the_sandbox(tmp_path, monkeypatch):
    # A CI runner may clone the course under /tmp; the sandbox's private /tmp must not hide it.
    import subprocess

    package = tmp_path / "course" / "course_lib"
    package.mkdir(parents=True)
    (package / "marker.txt").write_text("here\n")
    job = tmp_path / "job"
    job.mkdir()
    (job / "hidden_module.py").write_text("")
    monkeypatch.setattr(grading_sandbox, "PACKAGE", package)
    full = grading_sandbox.bwrap_command(job, [])
    i = full.index("PYTHONPATH")  # the harness imports this course_lib, not the one the venv was installed from
    assert full[i - 1] == "--setenv" and full[i + 1] == str(package.parent)
    command = full[: full.index("--chdir") + 2]
    done = subprocess.run(
        [*command, "/bin/sh", "-c", f"cat {package}/marker.txt; ls /job"], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["here", "hidden_module.py"]


def test_a_call_that_must_raise_accepts_an_exception_derived_from_the_one_asked_for():
    # An honest answer may raise its own subclass of ValueError; the check asks "a ValueError?", not "exactly?".
    from course_lib import grading_harness
    from course_lib.grading_specs import Check

    class BadStep(ValueError):
        pass

    def strict(step):
        if step <= 0:
            raise BadStep("step must be positive")

    def lax(step):
        return step

    namespace = {"strict": strict, "lax": lax}
    student = {
        name: {"value": grading_harness.run_task(namespace, {"catch": True, "call": name, "args": [0.0]})}
        for name in namespace
    }
    student = {k: {"value": {o: grading_harness.decode(v) for o, v in r["value"].items()}} for k, r in student.items()}
    check = Check(student, {}, {})
    assert check.raised("strict", "ValueError") and not check.raised("strict", "TypeError")
    assert not check.raised("lax", "ValueError")
