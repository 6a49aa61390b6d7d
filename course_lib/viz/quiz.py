"""Quick-check quizzes: multiple-choice questions as ipywidgets that tell right from wrong.

Every chapter ends with one, written in a line or two::

    from course_lib.viz.quiz import Question, QuickCheck
    QuickCheck([
        Question("What does gamma trade off?", ["speed vs accuracy", "now vs later"], answer=1,
                 explain="gamma < 1 makes a reward k steps away worth gamma**k of one now."),
    ])

The grading logic (``Question.check``) is plain Python, so tests and headless runs can
answer without a browser: ``quiz.answer(0, 1)`` picks option 1 of question 0.
"""
from __future__ import annotations

from dataclasses import dataclass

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
            raise ValueError(f"answer index {self.answer} is out of range for {len(self.options)} options: {self.text!r}")

    def check(self, choice: int | None) -> tuple[bool, str]:
        """(is it right, the feedback to show) for the option index ``choice``."""
        if choice is None:
            return False, "Pick an option first."
        if not 0 <= choice < len(self.options):
            raise ValueError(f"choice {choice} is out of range for {len(self.options)} options")
        if choice == self.answer:
            return True, "✅ Correct. " + self.explain
        return False, "❌ Not quite. Think again, or read the section above once more."


class QuickCheck:
    """A list of questions, each with its options, a Check button and a feedback line."""

    def __init__(self, questions: list[Question], title: str = "Quick check", show: bool = True):
        self.questions = list(questions)
        self._choices, self._feedback, self._buttons = [], [], []
        rows = [widgets.HTML(f"<h4>{title}</h4>")]
        for i, q in enumerate(self.questions):
            choice = widgets.RadioButtons(options=[(o, k) for k, o in enumerate(q.options)], value=None,
                                          layout=widgets.Layout(width="auto"))
            button = widgets.Button(description="Check", button_style="info")
            feedback = widgets.HTML("")
            button.on_click(lambda _b, i=i: self._grade(i))
            self._choices.append(choice)
            self._buttons.append(button)
            self._feedback.append(feedback)
            rows.append(widgets.VBox([widgets.HTML(f"<b>Q{i + 1}.</b> {q.text}"), choice,
                                      widgets.HBox([button, feedback])]))
        self.widget = widgets.VBox(rows)
        self.results: list[bool | None] = [None] * len(self.questions)
        if show:
            display(self.widget)

    def _grade(self, i: int) -> bool:
        right, message = self.questions[i].check(self._choices[i].value)
        self._feedback[i].value = message
        self.results[i] = right
        return right

    def answer(self, i: int, choice: int) -> bool:
        """Pick option ``choice`` of question ``i`` and press Check, as a student would."""
        self._choices[i].value = choice
        self._buttons[i].click()
        return bool(self.results[i])

    @property
    def score(self) -> int:
        return sum(bool(r) for r in self.results)
