"""Quick-check quizzes: multiple-choice questions as ipywidgets that tell right from wrong.

Every chapter ends with one::

    from course_lib.viz.quiz import quiz
    quiz("01")

The questions live in ``course_lib/quizzes/<chapter>.json``, not in the notebook. That file holds each
question's text, its options, whether it asks for reasoning or recall (``kind``), and two things that
let the widget grade a click without saying which option is right:

- ``answer_hash``: ``sha256(salt, id, right option)`` (:func:`answer_digest`), with a fixed random
  ``salt`` per question. A click is right when the hash of the clicked option matches.
- ``explain_sealed``: the explanation shown once the question is found, XOR-ed with a key stream
  drawn from the right option (:func:`seal`), so the file does not carry it in plain text either.

This keeps the answer out of what a student reads; it is not a lock. With the salt in the file,
anyone who writes a few lines of Python can hash each of the three or four options and find the
match. That is the same work as asking the widget, which is the point of a self-check.

The plain answers and explanations are kept for maintainers in ``tests/quiz_answers.json``, which
no chapter points to. After editing a question or its key there, rebuild the hashes and the
sealed explanations, then check them::

    python -m course_lib.viz.quiz --build    # rewrite answer_hash / explain_sealed from the keys
    python -m course_lib.viz.quiz --check    # every hash and sealed explanation matches its key
    python -m course_lib.viz.quiz --stats    # longest-right share, reasoning share

Each question's options are shuffled with a fixed seed (the chapter and the question's number)
when loaded: the same order for everyone, every time.

The grading logic (``Question.check``) is plain Python, so tests and headless runs can answer
without a browser: ``check = QuickCheck(load("01"), show=False); check.answer(0, 1)`` picks option 1
of question 0.
"""

from __future__ import annotations

import argparse
import base64
import hashlib
import json
import random
import secrets
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import ipywidgets as widgets
from IPython.display import display

KINDS = ("reasoning", "recall")
_SEP = "\x1f"  # the unit separator: no option, id or salt contains it


def _normal(option: str) -> str:
    return " ".join(option.split())


def answer_digest(qid: str, option: str, salt: str) -> str:
    """The hash stored for the right option: sha256 of the salt, the question's id and the option's text
    (whitespace normalised)."""
    return hashlib.sha256(_SEP.join(("answer", salt, qid, _normal(option))).encode("utf-8")).hexdigest()


def _keystream(qid: str, option: str, salt: str, n: int) -> bytes:
    key = hashlib.sha256(_SEP.join(("explain", salt, qid, _normal(option))).encode("utf-8")).digest()
    blocks = (hashlib.sha256(key + i.to_bytes(4, "big")).digest() for i in range((n + 31) // 32))
    return b"".join(blocks)[:n]


def seal(text: str, qid: str, option: str, salt: str) -> str:
    """``text`` XOR-ed with a key stream drawn from the right option, in base64: it reads back only with
    that option (:func:`unseal`)."""
    data = text.encode("utf-8")
    return base64.b64encode(
        bytes(a ^ b for a, b in zip(data, _keystream(qid, option, salt, len(data)), strict=True))
    ).decode()


def unseal(sealed: str, qid: str, option: str, salt: str) -> str:
    """The text that :func:`seal` sealed with ``option``; only call it once the option is known to be right."""
    data = base64.b64decode(sealed.encode())
    return bytes(a ^ b for a, b in zip(data, _keystream(qid, option, salt, len(data)), strict=True)).decode("utf-8")


@dataclass
class Question:
    """One multiple-choice question as the quiz file stores it: no answer index, no plain explanation."""

    text: str
    options: list[str]
    answer_hash: str
    salt: str
    id: str
    kind: str = "recall"
    explain_sealed: str = ""
    chapter: str = field(default="", compare=False)

    def __post_init__(self):
        if len(self.options) < 2:
            raise ValueError(f"a question needs at least two options, got {len(self.options)}: {self.text!r}")
        if len({_normal(o) for o in self.options}) != len(self.options):
            raise ValueError(f"two options of a question are the same: {self.text!r}")
        if self.kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {self.kind!r}: {self.text!r}")

    @classmethod
    def sealed(
        cls,
        text: str,
        options: list[str],
        answer: int | str,
        explain: str = "",
        *,
        id: str | None = None,
        salt: str | None = None,
        kind: str = "recall",
    ) -> Question:
        """A question built from its plain answer (an option's index or text), as a maintainer writes it."""
        if isinstance(answer, int):
            if not 0 <= answer < len(options):
                raise ValueError(f"answer index {answer} is out of range for {len(options)} options: {text!r}")
            right = options[answer]
        else:
            if _normal(answer) not in [_normal(o) for o in options]:
                raise ValueError(f"the answer is not one of the options: {answer!r} for {text!r}")
            right = answer
        qid = id or hashlib.sha256(text.encode("utf-8")).hexdigest()[:12]
        salt = salt or secrets.token_hex(8)
        return cls(
            text=text,
            options=list(options),
            answer_hash=answer_digest(qid, right, salt),
            salt=salt,
            id=qid,
            kind=kind,
            explain_sealed=seal(explain, qid, right, salt),
        )

    def is_right(self, option: str) -> bool:
        return answer_digest(self.id, option, self.salt) == self.answer_hash

    def check(self, choice: int | None) -> tuple[bool, str]:
        """(is it right, the feedback to show) for the option index ``choice``."""
        if choice is None:
            return False, "Pick an option first."
        if not 0 <= choice < len(self.options):
            raise ValueError(f"choice {choice} is out of range for {len(self.options)} options")
        option = self.options[choice]
        if self.is_right(option):
            explain = unseal(self.explain_sealed, self.id, option, self.salt) if self.explain_sealed else ""
            return True, ("✅ Correct. " + explain).strip()
        return False, "❌ Not quite. Think again, or read the section above once more."


QUIZ_DIR = Path(__file__).resolve().parents[1] / "quizzes"
ANSWERS = Path(__file__).resolve().parents[2] / "tests" / "quiz_answers.json"  # maintainers only
_STORED = ("id", "kind", "text", "options", "salt", "answer_hash", "explain_sealed")


def chapters() -> list[str]:
    """The chapters that have a quiz ("00", "01", ...)."""
    return sorted(p.stem for p in QUIZ_DIR.glob("*.json"))


def _chapter_name(chapter: str | int) -> str:
    return f"{int(chapter):02d}" if str(chapter).isdigit() else str(chapter)


def _path(chapter: str | int) -> Path:
    chapter = _chapter_name(chapter)
    path = QUIZ_DIR / f"{chapter}.json"
    if not path.exists():
        raise ValueError(f"no quiz for chapter {chapter!r}; chapters with a quiz: {', '.join(chapters())}")
    return path


def shuffled(question: Question, seed: str) -> Question:
    """The question with its options in a fixed random order (``seed``)."""
    order = list(range(len(question.options)))
    random.Random(seed).shuffle(order)
    return replace(question, options=[question.options[k] for k in order])


def load(chapter: str | int, shuffle: bool = True) -> list[Question]:
    """The questions of a chapter (``"01"`` or ``1``), options shuffled with a fixed seed."""
    name = _chapter_name(chapter)
    data = json.loads(_path(name).read_text(encoding="utf-8"))
    questions = [Question(**{k: q[k] for k in _STORED if k in q}, chapter=name) for q in data["questions"]]
    return [shuffled(q, f"{name}:{i}") if shuffle else q for i, q in enumerate(questions)]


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


# ---------------------------------------------------------------------------------------------
# Maintainers: the plain keys (tests/quiz_answers.json), rebuilding and checking the quiz files.


def read_answers(path: Path | str = ANSWERS) -> dict[str, dict[str, str]]:
    """The plain keys, ``{question id: {"answer": right option's text, "explain": explanation}}``."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no answer keys at {path}: they ship with the repository, not the package")
    return json.loads(path.read_text(encoding="utf-8"))["answers"]


def right_index(question: Question, answers: dict[str, dict[str, str]]) -> int:
    """The index of the right option of ``question`` (in its current order), from the plain keys."""
    key = _normal(answers[question.id]["answer"])
    return [_normal(o) for o in question.options].index(key)


def problems(answers: dict[str, dict[str, str]] | None = None) -> list[str]:
    """Everything wrong between the quiz files and the keys: an empty list when all match."""
    answers = read_answers() if answers is None else answers
    found, seen = [], set()
    for chapter in chapters():
        for q in load(chapter, shuffle=False):
            where = f"{chapter}/{q.id}"
            if q.id in seen:
                found.append(f"{where}: the id is used twice")
            seen.add(q.id)
            if q.id not in answers:
                found.append(f"{where}: no key in the answers file")
                continue
            key = answers[q.id]
            matches = [o for o in q.options if q.is_right(o)]
            if _normal(key["answer"]) not in [_normal(o) for o in q.options]:
                found.append(f"{where}: the key's answer is not one of the options")
            elif len(matches) != 1 or _normal(matches[0]) != _normal(key["answer"]):
                found.append(f"{where}: answer_hash does not match the key's answer")
            elif unseal(q.explain_sealed, q.id, key["answer"], q.salt) != key.get("explain", ""):
                found.append(f"{where}: explain_sealed does not match the key's explanation")
    found += [f"{qid}: a key with no question" for qid in sorted(set(answers) - seen)]
    return found


def build(answers: dict[str, dict[str, str]] | None = None) -> list[Path]:
    """Rewrite every quiz file's ``answer_hash`` and ``explain_sealed`` from the keys, keeping each
    question's salt (a question without one gets a new random salt). Returns the files changed."""
    answers = read_answers() if answers is None else answers
    changed = []
    for chapter in chapters():
        path = _path(chapter)
        data = json.loads(path.read_text(encoding="utf-8"))
        for q in data["questions"]:
            key = answers[q["id"]]
            q["salt"] = q.get("salt") or secrets.token_hex(8)
            if _normal(key["answer"]) not in [_normal(o) for o in q["options"]]:
                raise ValueError(f"{chapter}/{q['id']}: the key's answer is not one of the options")
            q["answer_hash"] = answer_digest(q["id"], key["answer"], q["salt"])
            q["explain_sealed"] = seal(key.get("explain", ""), q["id"], key["answer"], q["salt"])
        text = json.dumps(data, indent=2, ensure_ascii=False) + "\n"
        if text != path.read_text(encoding="utf-8"):
            path.write_text(text, encoding="utf-8")
            changed.append(path)
    return changed


def stats(answers: dict[str, dict[str, str]] | None = None) -> dict[str, Any]:
    """How many questions there are, in how many the right option is strictly the longest, and how
    many are tagged ``reasoning``."""
    answers = read_answers() if answers is None else answers
    questions = [q for ch in chapters() for q in load(ch, shuffle=False)]
    longest = 0
    for q in questions:
        right = _normal(answers[q.id]["answer"])
        others = [len(_normal(o)) for o in q.options if _normal(o) != right]
        longest += len(right) > max(others)
    reasoning = sum(q.kind == "reasoning" for q in questions)
    return {"questions": len(questions), "right_is_longest": longest, "reasoning": reasoning}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m course_lib.viz.quiz", description=__doc__.split("\n\n")[0])
    parser.add_argument("--answers", default=str(ANSWERS), help="the plain keys (default: tests/quiz_answers.json)")
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--check", action="store_true", help="check every hash and sealed explanation against the keys")
    mode.add_argument("--build", action="store_true", help="rewrite the hashes and sealed explanations from the keys")
    mode.add_argument("--stats", action="store_true", help="print the longest-right and reasoning shares")
    args = parser.parse_args(argv)
    answers = read_answers(args.answers)
    if args.build:
        for path in build(answers):
            print("rewrote", path)
    if args.stats:
        s = stats(answers)
        n = s["questions"]
        print(
            f"{n} questions; the right option is the longest in {s['right_is_longest']} "
            f"({s['right_is_longest'] / n:.0%}); reasoning: {s['reasoning']} ({s['reasoning'] / n:.0%})"
        )
        return 0
    found = problems(answers)
    for line in found:
        print(line, file=sys.stderr)
    if not found:
        print(f"all {sum(len(load(c, shuffle=False)) for c in chapters())} questions match their keys")
    return 1 if found else 0


if __name__ == "__main__":
    raise SystemExit(main())
