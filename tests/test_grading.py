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


def _manual_points(assignment: str) -> float:
    """Points of the answers a teacher grades by hand (nbgrader: graded cells that are not code
    tests, i.e. written answers); the autograder gives them 0 until a teacher has read them."""
    points = 0.0
    for path in (ROOT / "solutions" / assignment).rglob("*.ipynb"):
        for cell in nbformat.read(path, as_version=4).cells:
            meta = cell.metadata.get("nbgrader", {})
            if meta.get("grade") and meta.get("solution"):
                points += float(meta.get("points", 0))
    return points


@pytest.mark.parametrize("assignment", ASSIGNMENTS)
def test_autograde_scores_blank_zero_and_solution_full(generated, assignment):
    course, db_url = generated
    total = grading.max_score(course, assignment, db_url)
    assert total > 0
    blank = grading.autograde(course, assignment, "blank_student", course / "exercises" / assignment, db_url)
    assert blank == 0, f"an untouched release scored {blank}/{total}"
    full = grading.autograde(course, assignment, "model_student", course / "solutions" / assignment, db_url)
    manual = _manual_points(assignment)
    assert full == total - manual, f"the solution scored {full}/{total} ({manual} of them graded by hand)"


def test_written_answers_wait_for_a_teacher(generated):
    """Assignment 11's written answer counts toward the total, but the autograder leaves it to a teacher."""
    course, db_url = generated
    assert _manual_points("11_matrix") == 2
    from nbgrader.api import Gradebook

    grading.autograde(course, "11_matrix", "written_student", course / "solutions" / "11_matrix", db_url)
    with Gradebook(db_url) as gb:
        submission = gb.find_submission_notebook("11_matrix", "11_matrix", "written_student")
        assert submission.needs_manual_grade
        grade = gb.find_grade("choose_algorithm", "11_matrix", "11_matrix", "written_student")
        assert grade.max_score == 2 and grade.auto_score is None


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
