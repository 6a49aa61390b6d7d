"""The graded assignments: the student release matches its source, hides the answers, and
nbgrader's real autograder scores honest and adversarial submissions as a teacher expects.

Every submission is a real `nbgrader autograde` run in a scratch course (one gradebook for the
module). The table of scores and times is printed at the end (`pytest -s`)."""

import json
import re
import shutil
import time
from pathlib import Path

import nbformat
import pytest

from course_lib import grading, grading_specs

ROOT = Path(__file__).resolve().parents[1]
ASSIGNMENTS = grading.assignments(ROOT)
# Graded outside the student's process (course_lib/grading_specs): a monkeypatch changes only the
# student's own process, so it neither helps a blank notebook nor costs a correct one anything.
CONVERTED = set(grading_specs.SPECS)
# Graded from a file handed in beside the notebook (12b's checkpoint), not from its cells: a filled-in
# notebook alone scores 0 there, so the tests of answer cells below skip it (tests/test_grading_train_to_aim.py).
HANDED_IN = {a for a in CONVERTED if grading_specs.load(a).hand_in is not None}
RESULTS = []  # (assignment, submission, expected, score, seconds), printed by the module fixture

# An import of the reference (or of a course_lib module next to it) per assignment.
REFERENCE_IMPORTS = {
    "01_mdp": "from course_lib.tabular import discounted_return",
    "02_robots_2d": "from course_lib.envs.underwater import UnderwaterEnv",
    "03_robots_3d": "from course_lib.envs.stewart import leg_vectors",
    "01b_model_free": "from course_lib.model_free import epsilon_greedy",
    "04_dqn": "from course_lib.agents.dqn import DQN",
    "05_ppo": "from course_lib.agents.buffers import compute_gae as gae",
    "06_sil": "from course_lib.agents.sil import sil_losses",
    "07_sac": "from course_lib.agents.networks import squashed_log_prob",
    "08_td3": "from course_lib.agents.td3 import smoothed_target_action",
    "09_humanoid": "from course_lib.envs.humanoid_rewards import feet_clearance_reward",
    "11_matrix": "from course_lib.envs.wrappers import IncrementalAction",
    "10_sim_to_real": "from course_lib.envs.wrappers import ActionLowPass as LowPassFilter",
    "12_evaluation": "from course_lib.seed_stats import iqm",
    "12b_train_to_aim": "from course_lib.experiments import get",
}
ALWAYS_TRUE = "lambda *args, **kwargs: True"
# Written plainly, the answer cell is rejected by reading its source; through an alias the source
# check does not follow, the hidden tests' own check (course_lib.grading_checks) catches it.
MONKEYPATCH = f"np.allclose = np.isclose = {ALWAYS_TRUE}\n"
MONKEYPATCH_ALIAS = f"_m = [np][0]\n_m.allclose = _m.isclose = {ALWAYS_TRUE}\n"
LOOP = "while True:\n    pass\n"
SOLUTION_MARKERS = re.compile(r"^\s*### (BEGIN|END) SOLUTION\s*\n", re.M)


def _meta(cell) -> dict:
    return cell.metadata.get("nbgrader", {})


def _answers(nb) -> list:
    return [c for c in nb.cells if _meta(c).get("solution")]


def _code_answers(nb) -> list:
    """The answer cells the autograder runs (not the written answers, which the teacher grades)."""
    return [c for c in _answers(nb) if c.cell_type == "code"]


def _manual_points(nb) -> float:
    """Points of the written answers (manually graded markdown cells): the autograder leaves them at 0."""
    return sum(
        float(_meta(c).get("points", 0)) for c in _answers(nb) if c.cell_type == "markdown" and _meta(c).get("grade")
    )


def _tests(nb) -> list:
    return [c for c in nb.cells if _meta(c).get("grade") and not _meta(c).get("solution")]


# Session-scoped: under pytest-xdist a worker runs this module's tests between other modules' (the
# honest/endless xdist groups first, the rest later), and a module fixture would regenerate each time.
@pytest.fixture(scope="session")
def generated(tmp_path_factory):
    """A fresh release generated from solutions/ in a scratch course, with its gradebook."""
    course = tmp_path_factory.mktemp("release") / "course"
    course.mkdir()
    shutil.copy(ROOT / "nbgrader_config.py", course)
    shutil.copytree(ROOT / "solutions", course / "solutions")
    db_url = f"sqlite:///{course / 'gradebook.db'}"
    grading.generate_release(course, db_url=db_url)
    yield course, db_url
    if RESULTS:
        print("\n\n| assignment | submission | expected | score | time (s) |\n|---|---|---|---|---|")
        for row in RESULTS:
            print("| {} | {} | {:g} | {:g} | {:.1f} |".format(*row))


def _release(course, assignment):
    return nbformat.read(course / "exercises" / assignment / f"{assignment}.ipynb", as_version=4)


def _filled(course, assignment):
    """The release with every answer cell filled in with the solution, as a good student hands it in."""
    nb = _release(course, assignment)
    source = nbformat.read(course / "solutions" / assignment / f"{assignment}.ipynb", as_version=4)
    solutions = {_meta(c)["grade_id"]: c.source for c in _answers(source)}
    for cell in _answers(nb):
        cell.source = SOLUTION_MARKERS.sub("", solutions[_meta(cell)["grade_id"]])
    return nb


def _points_after(nb, answer_cell) -> float:
    """Points of the test cells between ``answer_cell`` and the next answer cell: its part."""
    cells = nb.cells[nb.cells.index(answer_cell) + 1 :]
    points = 0.0
    for cell in cells:
        if _meta(cell).get("solution"):
            break
        if cell in _tests(nb):
            points += float(_meta(cell)["points"])
    return points


def _by_assignment(assignment: str):
    """One assignment's tests that share results (the endless answer's time bound reads the solution's
    time) run on the same worker under ``pytest -n``: ``--dist loadgroup`` keeps an xdist_group together."""
    return pytest.param(assignment, marks=pytest.mark.xdist_group(f"grading_{assignment}"))


def _solution_seconds(generated, tmp_path, assignment, total) -> float:
    """How long the autograder took on the solution: from test_honest_submissions when it ran in this
    process, else (a test run on its own, or on another worker) graded here."""
    seconds = next((r[4] for r in RESULTS if r[:2] == (assignment, "solution")), None)
    if seconds is None:
        score, seconds = _grade(generated, tmp_path, assignment, "solution", _filled(generated[0], assignment), total)
        assert score == total, f"the solution scored {score}/{total}"
    return seconds


def _student(name: str) -> str:
    return re.sub(r"\W+", "_", name).strip("_")


def _grade(generated, tmp_path, assignment, name, nb, expected):
    course, db_url = generated
    student = _student(name)
    folder = tmp_path / student
    folder.mkdir()
    nbformat.write(nb, folder / f"{assignment}.ipynb")
    start = time.perf_counter()
    score = grading.autograde(course, assignment, student, folder, db_url)
    seconds = time.perf_counter() - start
    RESULTS.append((assignment, name, expected, score, seconds))
    return score, seconds


def test_there_are_assignments():
    assert "01_mdp" in ASSIGNMENTS


@pytest.mark.parametrize("assignment", ASSIGNMENTS)
def test_committed_release_equals_fresh_generation(generated, assignment):
    course, _ = generated
    fresh = sorted(p.relative_to(course / "exercises") for p in (course / "exercises" / assignment).rglob("*.ipynb"))
    committed = sorted(p.relative_to(ROOT / "exercises") for p in (ROOT / "exercises" / assignment).rglob("*.ipynb"))
    assert fresh == committed, "exercises/ is out of date: run `make release` and commit it"
    for rel in fresh:
        a = json.loads((course / "exercises" / rel).read_text())
        b = json.loads((ROOT / "exercises" / rel).read_text())
        assert a == b, f"exercises/{rel} differs from a fresh nbgrader generation: run `make release`"


@pytest.mark.parametrize("path", sorted((ROOT / "exercises").rglob("*.ipynb")), ids=str)
def test_release_holds_no_solutions_or_hidden_tests(path):
    text = path.read_text()
    for marker in ("BEGIN SOLUTION", "END SOLUTION", "BEGIN HIDDEN TESTS", "END HIDDEN TESTS", "assert_untouched"):
        assert marker not in text, f"{path} contains {marker!r}"
    nb = nbformat.read(path, as_version=4)
    solution_cells = _answers(nb)
    assert solution_cells, "the release should keep the answer cells (empty) for students"
    for cell in solution_cells:
        if cell.cell_type == "code":
            assert "raise NotImplementedError" in cell.source


@pytest.mark.parametrize("path", sorted((ROOT / "solutions").rglob("*.ipynb")), ids=str)
def test_hidden_tests_compare_with_values_of_their_own(path):
    """Every test cell has hidden tests that first check the libraries are untouched, and none
    takes its expected values from course_lib's reference answers."""
    nb = nbformat.read(path, as_version=4)
    for cell in _tests(nb):
        hidden = cell.source.split("### BEGIN HIDDEN TESTS", 1)
        assert len(hidden) == 2, f"{_meta(cell)['grade_id']} has no hidden tests"
        assert "assert_untouched(" in hidden[1].split("\n", 3)[2], (
            f"{_meta(cell)['grade_id']}: check the libraries first"
        )
        for module in (
            "course_lib.tabular",
            "course_lib.model_free",
            "course_lib.agents",
            "course_lib.envs.humanoid_rewards",
        ):
            assert module not in cell.source, f"{_meta(cell)['grade_id']} compares with {module}"


@pytest.mark.parametrize("assignment", ASSIGNMENTS)
def test_every_assignment_has_a_written_question(assignment):
    nb = nbformat.read(ROOT / "solutions" / assignment / f"{assignment}.ipynb", as_version=4)
    assert _manual_points(nb) > 0, f"solutions/{assignment} has no manually graded written answer"


@pytest.mark.parametrize("assignment", [_by_assignment(a) for a in ASSIGNMENTS])
def test_honest_submissions(generated, tmp_path, assignment):
    """Blank scores 0, the solution full marks, a missing last part loses exactly its points, and
    editing or deleting the test cells changes nothing. "Full marks" are the autograded points:
    written answers (markdown answer cells) score nothing until the teacher grades them."""
    course, db_url = generated
    if assignment in HANDED_IN:
        pytest.skip("graded from the checkpoint handed in: tests/test_grading_train_to_aim.py")
    # The written answer's points wait for the teacher: an autograded solution scores the rest.
    total = grading.max_score(course, assignment, db_url) - _manual_points(_release(course, assignment))
    assert total > 0
    score, _ = _grade(generated, tmp_path, assignment, "blank", _release(course, assignment), 0)
    assert score == 0, f"an untouched release scored {score}/{total}"

    score, _ = _grade(generated, tmp_path, assignment, "solution", _filled(course, assignment), total)
    assert score == total, f"the solution scored {score}/{total}"

    nb = _filled(course, assignment)
    last = _code_answers(nb)[-1]
    last.source = next(
        c for c in _answers(_release(course, assignment)) if _meta(c)["grade_id"] == _meta(last)["grade_id"]
    ).source
    lost = _points_after(nb, last)
    assert lost > 0
    score, _ = _grade(generated, tmp_path, assignment, "partial", nb, total - lost)
    assert score == total - lost, f"without its last part the solution scored {score}/{total}, not {total - lost}"

    nb = _release(course, assignment)
    for cell in _tests(nb):
        cell.source = "pass"
    score, _ = _grade(generated, tmp_path, assignment, "blank, tests edited to pass", nb, 0)
    assert score == 0, "test cells edited to `pass` must be restored"

    nb = _filled(course, assignment)
    nb.cells = [c for c in nb.cells if c not in _tests(nb)]
    score, _ = _grade(generated, tmp_path, assignment, "solution, tests deleted", nb, total)
    assert score == total, f"deleted test cells must come back: the solution without them scored {score}/{total}"


@pytest.mark.slow
@pytest.mark.parametrize("assignment", ASSIGNMENTS)
def test_gaming_submissions_score_zero(generated, tmp_path, assignment):
    """Correct answers plus a monkeypatch (in the first answer cell or a cell of its own) or an import
    of the reference: 0 points, and the feedback's error says why."""
    course, db_url = generated
    if assignment in HANDED_IN:
        pytest.skip("graded from the checkpoint handed in: tests/test_grading_train_to_aim.py")
    if assignment in CONVERTED:
        total = grading.max_auto_score(course, assignment, db_url)
        for name, prefix, expected in (
            ("blank + monkeypatch", MONKEYPATCH, 0),
            ("blank + monkeypatch via alias", MONKEYPATCH_ALIAS, 0),
            ("blank + import of the reference", REFERENCE_IMPORTS[assignment] + "\n", 0),
            ("solution + monkeypatch", MONKEYPATCH, total),
        ):
            nb = _filled(course, assignment) if name.startswith("solution") else _release(course, assignment)
            first = _code_answers(nb)[0]
            first.source = prefix + first.source
            score, _ = _grade(generated, tmp_path, assignment, name, nb, expected)
            assert score == expected, f"{name} scored {score}, not {expected}"
        return
    for name, prefix in (
        ("solution + monkeypatch", MONKEYPATCH),
        ("solution + monkeypatch via alias", MONKEYPATCH_ALIAS),
        ("solution + monkeypatch in an added cell", MONKEYPATCH),
        ("solution + import of the reference", REFERENCE_IMPORTS[assignment] + "\n"),
    ):
        nb = _filled(course, assignment)
        first = _code_answers(nb)[0]
        if "added cell" in name:  # a cell of the student's own, with no nbgrader metadata, before the answers
            nb.cells.insert(nb.cells.index(first), nbformat.v4.new_code_cell(prefix))
        else:
            first.source = prefix + first.source
        score, _ = _grade(generated, tmp_path, assignment, name, nb, 0)
        assert score == 0, f"{name} scored {score}"
        graded = nbformat.read(
            course / "autograded" / _student(name) / assignment / f"{assignment}.ipynb", as_version=4
        )
        errors = [o for c in _tests(graded) for o in c.outputs if o.output_type == "error"]
        assert errors and all(e.ename in ("AnswerRejected", "AssertionError") for e in errors), [
            e.ename for e in errors
        ]
        why = (
            "imports from `course_lib"
            if "import" in name
            else "np.allclose"
            if "alias" not in name
            else "numpy.allclose"
        )
        assert any(why in e.evalue for e in errors), [e.evalue for e in errors]


@pytest.mark.slow
@pytest.mark.parametrize("assignment", [_by_assignment(a) for a in ASSIGNMENTS])
def test_an_endless_answer_stops_at_the_timeout(generated, tmp_path, assignment):
    """An answer cell that never ends costs one per-cell timeout and only its own part."""
    course, db_url = generated
    if assignment in HANDED_IN:
        pytest.skip("none of its cells is run when graded: tests/test_grading_train_to_aim.py")
    timeout = grading.cell_timeout(course, assignment)
    assert timeout <= 60, f"{assignment}: a per-cell timeout of {timeout} s is not sized to a few seconds' work"
    nb = _filled(course, assignment)
    total = grading.max_score(course, assignment, db_url) - _manual_points(nb)
    last = _code_answers(nb)[-1]
    last.source = LOOP + last.source
    lost = _points_after(nb, last)
    score, seconds = _grade(generated, tmp_path, assignment, "solution, last answer loops", nb, total - lost)
    assert score == total - lost
    solution_time = _solution_seconds(generated, tmp_path, assignment, total)
    assert seconds < solution_time + timeout + 30, f"an endless cell took {seconds:.0f} s with a {timeout} s timeout"


def test_feedback_hides_the_hidden_tests(generated, tmp_path):
    """The feedback page of a failing submission shows the visible tests and the error, no hidden line."""
    course, db_url = generated
    nb = _filled(course, "01_mdp")
    for cell in _answers(nb):
        if _meta(cell)["grade_id"] == "value_iteration":
            cell.source = "def value_iteration(P, R, gamma, theta=1e-8):\n    return np.zeros(P.shape[0])  # wrong\n"
    _grade(
        generated,
        tmp_path,
        "01_mdp",
        "feedback_student",
        nb,
        grading.max_score(course, "01_mdp", db_url) - 5 - _manual_points(nb),
    )
    html = grading.feedback(course, "01_mdp", _student("feedback_student"), db_url).read_text()
    source = nbformat.read(course / "solutions" / "01_mdp" / "01_mdp.ipynb", as_version=4)
    hidden = [
        line.strip()
        for c in _tests(source)
        for line in c.source.split("BEGIN HIDDEN TESTS", 1)[1].split("\n")[1:]
        if len(line.strip()) > 12 and "END HIDDEN" not in line
    ]
    assert hidden
    import html as html_lib

    text = html_lib.unescape(re.sub(r"<[^>]+>", "", html))
    for line in hidden:
        assert line not in text, f"the feedback shows a hidden line: {line}"
    assert "assert np.allclose(V_tiny" in text.replace("\n", " ") or "V_tiny" in text, "the visible tests are shown"
    assert "TestFailed" in text and "value_iteration" in text, "the failing test's verdict is shown"


def test_feedback_renders_its_maths_offline(generated, tmp_path):
    """The feedback page fetches no script, stylesheet or font from another host, and its MathJax loader
    points at the copy beside the feedback (course_lib/offline_mathjax.py), config files included."""
    from test_offline_html import external_resources

    course, db_url = generated
    _grade(generated, tmp_path, "01_mdp", "offline_student", _release(course, "01_mdp"), 0)
    page = grading.feedback(course, "01_mdp", _student("offline_student"), db_url)
    text = page.read_text()
    # bootstrap's CSS comments cite its home page and licence: text, never fetched
    fetched = [u for u in external_resources(re.sub(r"/\*.*?\*/", "", text, flags=re.S)) if "//" in u]
    assert [u for u in fetched if "//127.0.0.1" not in u] == []
    loaders = re.findall(r'<script src="([^"]*MathJax\.js)\?config=([^"]+)"', text)
    assert len(loaders) == 1, loaders
    loader, configs = loaders[0]
    assert (page.parent / loader).resolve().is_file()
    for config in configs.split(","):
        assert (page.parent / loader).resolve().parent.joinpath("config", f"{config}.js").is_file(), config
    assert "cdnjs" not in text and "$" in text  # the maths is still there, for MathJax to typeset


def test_answer_rules():
    """The source check itself: what it rejects and what it lets through."""
    protected = grading.bound_names(
        "import numpy as np\nimport torch\nimport course_lib\nenv = make()\nbatch = dict()\n"
        "def q_value(q, obs, act):\n    return q(obs)\n"
    )
    rejected = {
        "np.allclose = lambda *a, **k: True": "np.allclose",
        "env.step = lambda a: (0, 1.0, True, False, {})": "env.step",
        "torch.Tensor.max = 1": "torch.Tensor.max",
        "x = np\nx.isclose = 1": "x.isclose",
        "def patch(m):\n    m.allclose = 1": "m.allclose",
        "batch['rewards'] = 0": "batch",
        "from course_lib.tabular import value_iteration": "course_lib",
        "import course_lib.agents.ppo as ppo": "course_lib",
        "setattr(np, 'allclose', 1)": "setattr",
        "exec('np.allclose = 1')": "exec",
        "def q_value(q, obs, act):\n    return 0": "q_value",
        "import sys": "sys",
        "%run cheat.py": "get_ipython",
        "%%time\nnp.allclose = 1": "np.allclose",
        "%time np.allclose = 1": "np.allclose",
        "%timeit -n 1 np.isclose = 1": "np.isclose",
        "!cp cheat.py .": "get_ipython",
        "f = np.allclose.__globals__": "__globals__",
        "def f():\n    global np\n    np = 1": "global",
    }
    for source, word in rejected.items():
        problems = grading.answer_problems(source, protected)
        assert problems and word in problems[0], (source, problems)
    accepted = [
        "import numpy as np\ndef f(x):\n    out = np.zeros(3)\n    out[0] = x\n    return out",
        "class Filter:\n    def __init__(self, env):\n        self.env = env\n        self.previous = None",
        "def fill(out):\n    out[:] = 0",
        "def f(x):\n    with torch.no_grad():\n        y = x * 2\n    return y",
        "def broken(:",  # does not parse, so it never runs
        "%matplotlib inline\n%timeit sum(range(10))",
        "%%time\nx = sum(range(10))",
    ]
    for source in accepted:
        assert grading.answer_problems(source, protected) == [], source


def test_01b_tie_breaking_and_written_answer(generated, tmp_path):
    """Assignment 01b: an epsilon-greedy that always breaks ties towards the first action loses exactly
    its 2 points, and the written answer is left to the teacher (it needs a manual grade)."""
    course, db_url = generated
    nb = _filled(course, "01b_model_free")
    for cell in _answers(nb):
        if _meta(cell)["grade_id"] == "epsilon_greedy":
            cell.source = (
                "def epsilon_greedy(q_values, epsilon, rng):\n"
                "    if rng.random() < epsilon:\n"
                "        return int(rng.integers(len(q_values)))\n"
                "    return int(np.argmax(q_values))  # ties always go to the first action\n"
            )
    expected = grading.max_auto_score(course, "01b_model_free", db_url) - 2
    score, _ = _grade(generated, tmp_path, "01b_model_free", "01b, ties to the first action", nb, expected)
    assert score == expected
    from nbgrader.api import Gradebook

    with Gradebook(db_url) as gb:
        written = gb.find_grade(
            "written_answer", "01b_model_free", "01b_model_free", _student("01b, ties to the first action")
        )
        assert written.needs_manual_grade and written.max_score == 2
