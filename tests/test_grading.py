"""The graded assignments: the student release matches its source, hides the answers,
and nbgrader's real autograder scores it as a teacher expects."""
import json
import shutil
from pathlib import Path

import nbformat
import pytest

from course_lib import grading

ROOT = Path(__file__).resolve().parents[1]
ASSIGNMENTS = grading.assignments(ROOT)


def _course_copy(tmp_path: Path) -> Path:
    course = tmp_path / "course"
    course.mkdir()
    shutil.copy(ROOT / "nbgrader_config.py", course)
    shutil.copytree(ROOT / "solutions", course / "solutions")
    return course


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    """A fresh release generated from solutions/ in a scratch course, with its gradebook."""
    course = _course_copy(tmp_path_factory.mktemp("release"))
    db_url = f"sqlite:///{course / 'gradebook.db'}"
    grading.generate_release(course, db_url=db_url)
    return course, db_url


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
    for marker in ("BEGIN SOLUTION", "END SOLUTION", "BEGIN HIDDEN TESTS", "END HIDDEN TESTS"):
        assert marker not in text, f"{path} contains {marker!r}"
    nb = nbformat.read(path, as_version=4)
    solution_cells = [c for c in nb.cells if c.metadata.get("nbgrader", {}).get("solution")]
    assert solution_cells, "the release should keep the answer cells (empty) for students"
    for cell in solution_cells:
        if cell.cell_type == "code":
            assert "raise NotImplementedError" in cell.source


@pytest.mark.parametrize("assignment", ASSIGNMENTS)
def test_autograde_scores_blank_zero_and_solution_full(generated, assignment):
    course, db_url = generated
    total = grading.max_score(course, assignment, db_url)
    assert total > 0
    blank = grading.autograde(course, assignment, "blank_student", course / "exercises" / assignment, db_url)
    assert blank == 0, f"an untouched release scored {blank}/{total}"
    full = grading.autograde(course, assignment, "model_student", course / "solutions" / assignment, db_url)
    auto_total = grading.max_auto_score(course, assignment, db_url)  # written answers wait for the teacher
    assert full == auto_total, f"the solution scored {full}/{auto_total} autograded points (of {total})"


def test_a_wrong_answer_loses_its_points(generated, tmp_path):
    """Autograding tells answers apart: a wrong discounted return loses exactly its 2 points."""
    course, db_url = generated
    source = course / "solutions" / "01_mdp" / "01_mdp.ipynb"
    nb = nbformat.read(source, as_version=4)
    for cell in nb.cells:
        if cell.metadata.get("nbgrader", {}).get("grade_id") == "discounted_return":
            cell.source = "def discounted_return(rewards, gamma):\n    return float(sum(rewards))  # forgot gamma"
    folder = tmp_path / "wrong"
    folder.mkdir()
    nbformat.write(nb, folder / "01_mdp.ipynb")
    score = grading.autograde(course, "01_mdp", "wrong_student", folder, db_url)
    assert score == grading.max_score(course, "01_mdp", db_url) - 2


def test_01b_tie_breaking_and_written_answer(generated, tmp_path):
    """Assignment 01b: an epsilon-greedy that always breaks ties towards the first action loses exactly
    its 2 points, and the written answer is left to the teacher (it needs a manual grade)."""
    course, db_url = generated
    nb = nbformat.read(course / "solutions" / "01b_model_free" / "01b_model_free.ipynb", as_version=4)
    for cell in nb.cells:
        if cell.metadata.get("nbgrader", {}).get("grade_id") == "epsilon_greedy":
            cell.source = ("def epsilon_greedy(q_values, epsilon, rng):\n"
                           "    if rng.random() < epsilon:\n"
                           "        return int(rng.integers(len(q_values)))\n"
                           "    return int(np.argmax(q_values))  # ties always go to the first action")
    folder = tmp_path / "ties"
    folder.mkdir()
    nbformat.write(nb, folder / "01b_model_free.ipynb")
    score = grading.autograde(course, "01b_model_free", "tie_student", folder, db_url)
    assert score == grading.max_auto_score(course, "01b_model_free", db_url) - 2
    from nbgrader.api import Gradebook

    with Gradebook(db_url) as gb:
        written = gb.find_grade("written_answer", "01b_model_free", "01b_model_free", "tie_student")
        assert written.needs_manual_grade and written.max_score == 2
