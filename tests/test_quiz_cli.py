"""The quick-check quiz and the headless demo."""

import collections
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest

from course_lib.viz import quiz as quiz_module
from course_lib.viz.quiz import Question, QuickCheck, load, read_answers, right_index

CHAPTERS = sorted(
    p.name.split("_")[0] for p in (Path(__file__).resolve().parents[1] / "notebooks").glob("[0-9][0-9]*_*.ipynb")
)
ANSWERS = read_answers()  # tests/quiz_answers.json: the plain keys, which no chapter points to


def test_quiz_tells_right_from_wrong():
    quiz = QuickCheck(
        [
            Question.sealed("2 + 2?", ["3", "4", "5"], answer=1, explain="arithmetic"),
            Question.sealed("gamma in", ["[0, 1)", "[1, 2)"], answer="[0, 1)"),
        ],
        show=False,
    )
    assert quiz.answer(0, 0) is False and "Not quite" in quiz._feedback[0].value
    assert "arithmetic" not in quiz._feedback[0].value  # no explanation before the right answer
    assert quiz.answer(0, 1) is True and "Correct" in quiz._feedback[0].value
    assert "arithmetic" in quiz._feedback[0].value  # the sealed explanation opens with the right option
    assert quiz.score == 1
    assert quiz.answer(1, 0) and quiz.score == 2


def test_every_chapter_has_a_quiz_in_the_package():
    assert quiz_module.chapters() == CHAPTERS
    texts = collections.Counter(q.text for ch in CHAPTERS for q in load(ch))
    assert all(n == 1 for n in texts.values()), [t for t, n in texts.items() if n > 1]
    assert load(1) == load("01")


def test_answer_positions_are_shuffled_with_a_fixed_seed():
    for shuffle in (False, True):  # neither the file's order nor the shown one gives the answer away
        positions = collections.Counter(right_index(q, ANSWERS) for ch in CHAPTERS for q in load(ch, shuffle=shuffle))
        total = sum(positions.values())
        assert len(positions) >= 3 and max(positions.values()) < 0.5 * total, (shuffle, positions)
    assert [q.options for q in load("05")] == [q.options for q in load("05")]  # same order every time
    for ch in CHAPTERS:
        for q in load(ch):  # the hash and the explanation follow the right option through the shuffle
            k = right_index(q, ANSWERS)
            right, message = q.check(k)
            assert right and message == ("✅ Correct. " + ANSWERS[q.id]["explain"]).strip()
            assert not any(q.check(j)[0] for j in range(len(q.options)) if j != k)


def test_the_chapter_score_is_shown():
    check = QuickCheck(load("04"), show=False)
    n = len(check.questions)
    assert f"Score: 0 / {n}" in check.score_line.value
    first, second = (right_index(q, ANSWERS) for q in check.questions[:2])
    check.answer(0, (first + 1) % len(check.questions[0].options))
    check.answer(0, first)
    check.answer(1, second)
    assert check.score == 2
    assert f"Score: 2 / {n}" in check.score_line.value and f"1 / {n} at the first try" in check.score_line.value


def test_quiz_cell_prints_no_stray_line(capsys):
    assert quiz_module.quiz("00") is None
    assert "QuickCheck at 0x" not in capsys.readouterr().out
    with pytest.raises(ValueError, match="no quiz for chapter"):
        load("99")


@pytest.mark.parametrize("chapter", CHAPTERS)
def test_notebook_loads_its_quiz_and_holds_no_answers(chapter):
    path = next((Path(__file__).resolve().parents[1] / "notebooks").glob(f"{chapter}_*.ipynb"))
    source = "\n".join(c.source for c in nbformat.read(path, as_version=4).cells if c.cell_type == "code")
    assert f'quiz("{chapter}")' in source, f"{path.name} does not end with its quick check"
    assert "Question" not in source and "answer=" not in source, f"{path.name} still holds quiz answers"
    assert "quiz_answers" not in path.read_text(encoding="utf-8"), f"{path.name} points to the answer keys"


def test_quiz_refuses_bad_questions():
    with pytest.raises(ValueError, match="out of range"):
        Question.sealed("?", ["a", "b"], answer=2)
    with pytest.raises(ValueError, match="not one of the options"):
        Question.sealed("?", ["a", "b"], answer="c")
    with pytest.raises(ValueError, match="at least two"):
        Question.sealed("?", ["a"], answer=0)
    with pytest.raises(ValueError, match="kind"):
        Question.sealed("?", ["a", "b"], answer=0, kind="trivia")


def test_demo_prints_and_writes_png(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "course_lib", "demo", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    assert "Value iteration converged" in out.stdout
    png = tmp_path / "gridworld_value_iteration.png"
    assert png.exists() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert str(png) in out.stdout
    landing = tmp_path / "underwater_landing.png"
    assert landing.exists() and "scripted controller" in out.stdout
    # the 2-D agents: the underwater PPO's curve and landing, the mobile robot's paths beside the APF
    for name in ("underwater_ppo_curve.png", "underwater_ppo.gif", "mobilenav_paths.png"):
        assert (tmp_path / name).stat().st_size > 1000, name
    assert "APF map 0:" in out.stdout and "PPO map 0:" in out.stdout and "PPO+SIL map 0:" in out.stdout
