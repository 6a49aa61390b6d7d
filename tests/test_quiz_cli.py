"""The quick-check quiz and the headless demo."""
import subprocess
import sys

import pytest

from course_lib.viz.quiz import Question, QuickCheck


def test_quiz_tells_right_from_wrong():
    quiz = QuickCheck([Question("2 + 2?", ["3", "4", "5"], answer=1, explain="arithmetic"),
                       Question("gamma in", ["[0, 1)", "[1, 2)"], answer=0)], show=False)
    assert quiz.answer(0, 0) is False and "Not quite" in quiz._feedback[0].value
    assert quiz.answer(0, 1) is True and "Correct" in quiz._feedback[0].value
    assert quiz.score == 1
    assert quiz.answer(1, 0) and quiz.score == 2


def test_quiz_refuses_bad_questions():
    with pytest.raises(ValueError, match="out of range"):
        Question("?", ["a", "b"], answer=2)
    with pytest.raises(ValueError, match="at least two"):
        Question("?", ["a"], answer=0)


def test_demo_prints_and_writes_png(tmp_path):
    out = subprocess.run([sys.executable, "-m", "course_lib", "demo", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=120)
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
