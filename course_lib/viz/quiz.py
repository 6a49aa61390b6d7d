"""Quick-check quizzes: multiple-choice questions as ipywidgets that tell right from wrong.

Every chapter ends with one::

    from course_lib.viz.quiz import quiz
    quiz("01")

The questions live in ``course_lib/quizzes/<chapter>.json`` (text, options, the index of the right
option, an explanation shown once it is found), not in the notebook, so the answer is not in the
cell above the widget. Each question's options are shuffled with a fixed seed (the chapter and the
question's number): the same order for everyone, every time, and the right one anywhere.

The grading logic (``Question.check``) is plain Python, so tests and headless runs can answer
without a browser: ``check = QuickCheck(load("01"), show=False); check.answer(0, 1)`` picks option 1
of question 0.
"""

from __future__ import annotations

import json
import random
from dataclasses import dataclass, replace
from pathlib import Path

import ipywidgets as widgets
from IPython.display import display


@dataclass
class Question:
    text: str
    options: list[str]
    answer: int  # index of the right option
    explain: str = ""

    def __post_init__(self):
        if len(self.options) < 2:
            raise ValueError(f"a question needs at least two options, got {len(self.options)}: {self.text!r}")
        if not 0 <= self.answer < len(self.options):
            raise ValueError(
                f"answer index {self.answer} is out of range for {len(self.options)} options: {self.text!r}"
            )

    def check(self, choice: int | None) -> tuple[bool, str]:
        """(is it right, the feedback to show) for the option index ``choice``."""
        if choice is None:
            return False, "Pick an option first."
        if not 0 <= choice < len(self.options):
            raise ValueError(f"choice {choice} is out of range for {len(self.options)} options")
        if choice == self.answer:
            return True, "✅ Correct. " + self.explain
        return False, "❌ Not quite. Think again, or read the section above once more."


QUIZ_DIR = Path(__file__).resolve().parents[1] / "quizzes"


def chapters() -> list[str]:
    """The chapters that have a quiz ("00", "01", ...)."""
    return sorted(p.stem for p in QUIZ_DIR.glob("*.json"))


def shuffled(question: Question, seed: str) -> Question:
    """The question with its options in a fixed random order (``seed``), the answer index following."""
    order = list(range(len(question.options)))
    random.Random(seed).shuffle(order)
    return replace(question, options=[question.options[k] for k in order], answer=order.index(question.answer))


def load(chapter: str | int) -> list[Question]:
    """The questions of a chapter (``"01"`` or ``1``), options shuffled with a fixed seed."""
    chapter = f"{int(chapter):02d}" if str(chapter).isdigit() else str(chapter)
    path = QUIZ_DIR / f"{chapter}.json"
    if not path.exists():
        raise ValueError(f"no quiz for chapter {chapter!r}; chapters with a quiz: {', '.join(chapters())}")
    data = json.loads(path.read_text(encoding="utf-8"))
    return [shuffled(Question(**q), f"{chapter}:{i}") for i, q in enumerate(data["questions"])]


def quiz(chapter: str | int) -> None:
    """Show the chapter's quick check. Returns nothing, so that the cell prints no stray line."""
    QuickCheck(
        load(chapter), title=f"Quick check: chapter {int(chapter):02d}" if str(chapter).isdigit() else "Quick check"
    )


class QuickCheck:
    """A list of questions, each with its options, a Check button and a feedback line, and the
    chapter's score below them."""

    def __init__(self, questions: list[Question], title: str = "Quick check", show: bool = True):
        self.questions = list(questions)
        self._choices, self._feedback, self._buttons = [], [], []
        rows = [widgets.HTML(f"<h4>{title}</h4>")]
        for i, q in enumerate(self.questions):
            choice = widgets.RadioButtons(
                options=[(o, k) for k, o in enumerate(q.options)], value=None, layout=widgets.Layout(width="auto")
            )
            button = widgets.Button(description="Check", button_style="info")
            feedback = widgets.HTML("")
            button.on_click(lambda _b, i=i: self._grade(i))
            self._choices.append(choice)
            self._buttons.append(button)
            self._feedback.append(feedback)
            rows.append(
                widgets.VBox([widgets.HTML(f"<b>Q{i + 1}.</b> {q.text}"), choice, widgets.HBox([button, feedback])])
            )
        self.results: list[bool | None] = [None] * len(self.questions)
        self.first_try: list[bool | None] = [None] * len(self.questions)  # right at the first Check?
        self.score_line = widgets.HTML(self._score_text())
        self.widget = widgets.VBox(rows + [self.score_line])
        if show:
            display(self.widget)

    def _grade(self, i: int) -> bool:
        right, message = self.questions[i].check(self._choices[i].value)
        self._feedback[i].value = message
        if self._choices[i].value is not None:
            self.results[i] = right
            if self.first_try[i] is None:
                self.first_try[i] = right
        self.score_line.value = self._score_text()
        return right

    def _score_text(self) -> str:
        n, found = len(self.questions), sum(bool(r) for r in self.results)
        first = sum(bool(r) for r in self.first_try)
        return f"<b>Score: {found} / {n}</b> found, {first} / {n} at the first try"

    def answer(self, i: int, choice: int) -> bool:
        """Pick option ``choice`` of question ``i`` and press Check, as a student would."""
        self._choices[i].value = choice
        self._buttons[i].click()
        return bool(self.results[i])

    @property
    def score(self) -> int:
        """Questions answered right so far (after any number of tries)."""
        return sum(bool(r) for r in self.results)

    def _ipython_display_(self):
        display(self.widget)
