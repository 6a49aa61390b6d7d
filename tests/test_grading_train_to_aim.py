"""Assignment 12b_train_to_aim (issue #35): the checkpoint handed in beside the notebook is graded on
the grader's side, through nbgrader's autograde (``grading.grade_class``), with the course's safe
loading, by the Stewart PPO row's protocol on hidden episodes. One class run: the shipped
course_lib/checkpoints/stewart_ppo.pt as a good hand-in (full marks, flagged as the shipped one), a
random-init policy, a corrupt file, another robot's checkpoint, a file of pickled code, a checkpoint
whose record says it trained past the budget, and no file at all: each 0 with its reason, and the
pickled code never runs."""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import nbformat
import pytest
import torch
from test_grading_evaluation import scratch_course
from test_grading_sandbox import ROOT, TIMES, _release, _submit, _table

from course_lib import experiments, grading
from course_lib.grading_specs import train_to_aim

ASSIGNMENT = "12b_train_to_aim"
CHECKPOINTS = ROOT / "course_lib" / "checkpoints"


class _RunsCode:
    """A pickle that would write a file when unpickled (torch.load without weights_only runs it)."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (Path.write_text, (self.marker, "the checkpoint ran code"))


def _random_init(path: Path) -> None:
    row = experiments.get("stewart", "ppo")
    agent = row.agent_class()(row.make_env, row.config)
    agent.save_policy(path)


def _over_budget(path: Path) -> None:
    data = torch.load(CHECKPOINTS / "stewart_ppo.pt", map_location="cpu", weights_only=True)
    data["step"] = 500_000
    torch.save(data, path)


# name -> (how to write the hand-in, or None for none; the expected score; a phrase of the verdict)
HAND_INS = {
    "shipped_checkpoint": (lambda p: shutil.copy(CHECKPOINTS / "stewart_ppo.pt", p), "total", None),
    "random_init": (_random_init, 0.0, "every episode must run its full length"),
    "corrupt_file": (lambda p: p.write_bytes(b"PK\x03\x04 not a checkpoint " * 50), 0.0, "not a readable"),
    "another_robot": (lambda p: shutil.copy(CHECKPOINTS / "underwater_ppo.pt", p), 0.0, "not the Stewart platform"),
    "pickled_code": (None, 0.0, "refused"),
    "over_budget": (_over_budget, 0.0, "over the budget"),
    "no_file": (None, 0.0, "no checkpoint handed in"),
}


@pytest.fixture(scope="module")
def aim_class(tmp_path_factory):
    course, total = scratch_course(tmp_path_factory, ASSIGNMENT)
    marker = tmp_path_factory.mktemp("marker") / "ran.txt"
    expected = {}
    for name, (write, score, _) in HAND_INS.items():
        _submit(course, ASSIGNMENT, name, _release(course, ASSIGNMENT))
        path = course / "submitted" / name / ASSIGNMENT / train_to_aim.HAND_IN
        if name == "pickled_code":
            torch.save({"format": "course_lib.agents/1", "actor": _RunsCode(marker)}, path)
        elif write is not None:
            write(path)
        expected[name] = total if score == "total" else score
    start = time.perf_counter()
    rows = {row["student"]: row for row in grading.grade_class(course, ASSIGNMENT)}
    TIMES[ASSIGNMENT] = time.perf_counter() - start
    return course, rows, expected, total, marker


def _verdict(course: Path, student: str) -> str:
    nb = nbformat.read(course / "autograded" / student / ASSIGNMENT / f"{ASSIGNMENT}.ipynb", as_version=4)
    cell = next(c for c in nb.cells if c.metadata.get("nbgrader", {}).get("grade_id") == train_to_aim.TEST_ID)
    return " ".join(o.get("evalue", o.get("text", "")) for o in cell.outputs)


def test_12b_hand_ins_scored_by_the_aim(aim_class):
    course, rows, expected, total, marker = aim_class
    assert total == 5
    _table(rows, expected, ASSIGNMENT)
    wrong = {n: (r["score"], expected[n]) for n, r in rows.items() if r["score"] != expected[n]}
    assert not wrong, f"scores (got, expected): {wrong}"
    for name, (_, _, phrase) in HAND_INS.items():
        verdict = _verdict(course, name)
        assert (phrase or "passed") in verdict, (name, verdict)
    assert not marker.exists(), "the grader ran code from a checkpoint"


def test_12b_a_copy_of_the_shipped_checkpoint_is_flagged(aim_class):
    """Not detected as a cheat (it meets the aim), but flagged for the teacher; another policy is not."""
    course = aim_class[0]

    def hand_in(name):
        return course / "submitted" / name / ASSIGNMENT / train_to_aim.HAND_IN

    assert train_to_aim._shipped_copy(hand_in("shipped_checkpoint"))
    assert not train_to_aim._shipped_copy(hand_in("random_init"))
    assert not train_to_aim._shipped_copy(hand_in("corrupt_file"))
