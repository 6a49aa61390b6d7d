"""nbgrader plumbing for the course's graded assignments.

``solutions/<id>/`` is the instructor source (with solutions and hidden tests);
``exercises/<id>/`` is the student release that nbgrader generates from it. Teachers use
the ``nbgrader`` command line (see docs/teaching.md); these helpers do the same steps
from Python, for ``python -m course_lib release`` and for the grading tests.
"""
from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

from traitlets.config import Config


def _api(root: Path, db_url: str | None = None):
    # nbgrader migrates its gradebook by running the `alembic` command: make the one beside
    # this Python findable even when the virtual environment is not activated.
    bin_dir = os.path.dirname(sys.executable)
    if bin_dir not in os.environ.get("PATH", "").split(os.pathsep):
        os.environ["PATH"] = bin_dir + os.pathsep + os.environ.get("PATH", "")
    from nbgrader.apps import NbGraderAPI
    from traitlets.config.loader import PyFileConfigLoader

    root = Path(root).resolve()
    config = PyFileConfigLoader("nbgrader_config.py", path=str(root)).load_config()
    config.CourseDirectory.root = str(root)
    if db_url:
        config.CourseDirectory.db_url = db_url
    extra = Config()
    extra.Exchange.root = str(root / ".exchange")  # never touch a system-wide exchange
    config.merge(extra)
    return NbGraderAPI(config=config)


def assignments(root: Path) -> list[str]:
    """Assignment ids: the folders under solutions/."""
    return sorted(p.name for p in (Path(root) / "solutions").iterdir() if p.is_dir() and not p.name.startswith("."))


def generate_release(root: Path, ids: list[str] | None = None, db_url: str | None = None) -> list[str]:
    """Run ``nbgrader generate_assignment`` for each assignment; raise if nbgrader reports failure."""
    root = Path(root).resolve()
    ids = ids or assignments(root)
    api = _api(root, db_url or f"sqlite:///{root / 'gradebook.db'}")
    for assignment_id in ids:
        result = api.generate_assignment(assignment_id, force=True, create=True)
        if not result["success"]:
            raise RuntimeError(f"nbgrader could not release {assignment_id}:\n{result.get('error') or result.get('log')}")
    return ids


def autograde(root: Path, assignment_id: str, student_id: str, notebook_dir: Path, db_url: str) -> float:
    """Autograde one student's submission (a folder of notebooks) and return the total score."""
    root = Path(root).resolve()
    target = root / "submitted" / student_id / assignment_id
    if target.exists():
        shutil.rmtree(target)
    shutil.copytree(notebook_dir, target)
    api = _api(root, db_url)
    result = api.autograde(assignment_id, student_id, force=True, create=True)
    if not result["success"]:
        raise RuntimeError(f"nbgrader could not autograde {student_id}/{assignment_id}:\n{result.get('error') or result.get('log')}")
    from nbgrader.api import Gradebook

    with Gradebook(db_url) as gb:
        return float(gb.find_submission(assignment_id, student_id).score)


def max_score(root: Path, assignment_id: str, db_url: str) -> float:
    from nbgrader.api import Gradebook

    with Gradebook(db_url) as gb:
        return float(gb.find_assignment(assignment_id).max_score)


def max_auto_score(root: Path, assignment_id: str, db_url: str) -> float:
    """The points the autograder can give: all but the written answers (markdown cells graded by hand)."""
    from nbgrader.api import Gradebook

    with Gradebook(db_url) as gb:
        assignment = gb.find_assignment(assignment_id)
        return float(assignment.max_score - assignment.max_written_score)
