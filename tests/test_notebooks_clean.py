"""Notebooks are committed without outputs, and every chapter ends with a quick check.

What is checked is what git would ship: the notebooks in git's index (`git show :path`), not the
working tree, where JupyterLab saves the outputs a student produced. Outside a git checkout (an
unpacked archive) the files themselves are checked.
"""

import subprocess
from pathlib import Path

import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = ("notebooks", "solutions", "exercises")


def _git(*args) -> str | None:
    try:
        done = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, check=True)
    except (OSError, subprocess.CalledProcessError):
        return None
    return done.stdout


IN_GIT = _git("rev-parse", "--is-inside-work-tree") is not None and bool(_git("ls-files", "--", *FOLDERS))
if IN_GIT:
    NOTEBOOKS = sorted(ROOT / p for p in _git("ls-files", "--", *FOLDERS).splitlines() if p.endswith(".ipynb"))
else:
    NOTEBOOKS = sorted(
        p for folder in FOLDERS for p in (ROOT / folder).rglob("*.ipynb") if ".ipynb_checkpoints" not in p.parts
    )


def committed(path: Path):
    """The notebook as git's index holds it (what the next commit ships), else as on disk."""
    if IN_GIT:
        text = _git("show", f":{path.relative_to(ROOT).as_posix()}")
        if text is not None:
            return nbformat.reads(text, as_version=4)
    return nbformat.read(path, as_version=4)


def test_there_are_notebooks():
    names = {p.name for p in NOTEBOOKS}
    assert {"00_welcome.ipynb", "01_mdp_basics.ipynb"} <= names


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: str(p.relative_to(ROOT)))
def test_committed_without_outputs(path):
    nb = committed(path)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [], f"{path.name}: a cell has outputs; clear them before committing"
            assert cell.execution_count is None, f"{path.name}: a cell has an execution count"


@pytest.mark.parametrize("path", sorted((ROOT / "notebooks").glob("[0-9][0-9]*_*.ipynb")), ids=lambda p: p.name)
def test_chapters_end_with_a_quiz(path):
    source = "\n".join(c.source for c in committed(path).cells)
    assert f'quiz("{path.name.split("_")[0]}")' in source, f"{path.name} has no quick-check quiz"
