"""The quick checks' content: the quiz files do not give the answer away, the keys match the hashes, and the
questions are of the kind issue #35 asks for (similar-length options, mostly reasoning, no absurd distractors)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from course_lib.results import load_result
from course_lib.viz import quiz as quiz_module
from course_lib.viz.quiz import KINDS, chapters, load, problems, read_answers, stats

ROOT = Path(__file__).resolve().parents[1]
ANSWERS = read_answers()
QUESTIONS = [q for ch in chapters() for q in load(ch, shuffle=False)]


def _right(q):
    return ANSWERS[q.id]["answer"]


def _others(q):
    return [o for o in q.options if o != _right(q)]


def test_the_keys_match_the_hashes_and_the_sealed_explanations():
    assert problems(ANSWERS) == []
    assert set(ANSWERS) == {q.id for q in QUESTIONS}


def test_the_check_finds_a_wrong_key():
    q = QUESTIONS[0]
    wrong = {**ANSWERS, q.id: {**ANSWERS[q.id], "answer": _others(q)[0]}}
    assert any("answer_hash does not match" in p for p in problems(wrong))
    other = {**ANSWERS, q.id: {**ANSWERS[q.id], "explain": "something else"}}
    assert any("explain_sealed does not match" in p for p in problems(other))
    missing = {k: v for k, v in ANSWERS.items() if k != q.id}
    assert any("no key" in p for p in problems(missing))


def test_the_maintainer_command_checks_and_fails(tmp_path):
    ok = subprocess.run([sys.executable, "-m", "course_lib.viz.quiz", "--check"], capture_output=True, text=True)
    assert ok.returncode == 0 and f"all {len(QUESTIONS)} questions match" in ok.stdout, ok.stderr
    q = QUESTIONS[-1]
    bad = tmp_path / "answers.json"
    bad.write_text(json.dumps({"answers": {**ANSWERS, q.id: {**ANSWERS[q.id], "answer": _others(q)[0]}}}))
    out = subprocess.run(
        [sys.executable, "-m", "course_lib.viz.quiz", "--check", "--answers", str(bad)], capture_output=True, text=True
    )
    assert out.returncode == 1 and q.id in out.stderr


@pytest.mark.parametrize("chapter", chapters())
def test_a_quiz_file_holds_no_answer(chapter):
    text = (quiz_module.QUIZ_DIR / f"{chapter}.json").read_text(encoding="utf-8")
    data = json.loads(text)
    for q in data["questions"]:
        assert set(q) <= {"id", "kind", "text", "options", "salt", "answer_hash", "explain_sealed"}, set(q)
        assert len(q["salt"]) >= 16 and len(q["answer_hash"]) == 64
        explain = ANSWERS[q["id"]]["explain"]
        assert explain and explain not in text, f"{q['id']}: the explanation is in plain text"


def test_the_right_option_is_seldom_the_longest():
    s = stats(ANSWERS)
    assert s["questions"] == len(QUESTIONS) >= 52
    assert s["right_is_longest"] <= s["questions"] / 3, s


def test_options_are_of_similar_length():
    for q in QUESTIONS:
        right, others = len(_right(q)), [len(o) for o in _others(q)]
        assert right <= 1.2 * max(others), (q.id, q.options)
        lengths = [len(o) for o in q.options]
        if max(lengths) > 8:  # numeric options ("50", "100", "2") are exempt
            assert min(lengths) >= 0.6 * max(lengths), (q.id, q.options)


def test_at_least_half_ask_for_reasoning():
    assert all(q.kind in KINDS for q in QUESTIONS)
    reasoning = sum(q.kind == "reasoning" for q in QUESTIONS)
    assert reasoning >= len(QUESTIONS) / 2, reasoning
    assert all(any(q.kind == "reasoning" for q in load(ch)) for ch in chapters())  # every chapter has some


GIVE_AWAYS = (
    "is broken",
    "computed wrongly",
    "the source says so",
    "none of the above",
    "all of the above",
    "to save memory",
    "to halve the computation",
    "faster to compute",
    "simulator faster",
    "significantly faster",  # chapter 03's old answer: a speed-up the course never measured
)


def test_no_absurd_or_give_away_options():
    for q in QUESTIONS:
        for option in q.options:
            assert not any(g in option.lower() for g in GIVE_AWAYS), (q.id, option)
        assert _right(q).lower() not in q.text.lower(), q.id


def test_chapter_05_argmax_question_matches_its_result_file():
    """The benchmark's 100-episode figures for the shipped underwater PPO, as the key states them."""
    table = load_result("underwater_agents")["table"]["underwater_ppo"]
    argmax, sampled = table["deterministic"]["100"]["success_rate"], table["sampled"]["100"]["success_rate"]
    assert argmax > sampled  # the chapter measures the argmax landing more often than sampling
    (q,) = [q for q in load("05") if q.id == "05-argmax"]
    assert _right(q).startswith(f"argmax {argmax:.2f}, sampled {sampled:.2f}")


def test_no_notebook_or_chapter_points_to_the_keys():
    for path in (ROOT / "notebooks").glob("*.ipynb"):
        assert "quiz_answers" not in path.read_text(encoding="utf-8"), path.name
    assert quiz_module.ANSWERS == ROOT / "tests" / "quiz_answers.json"
