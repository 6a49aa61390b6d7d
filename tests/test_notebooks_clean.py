"""Notebooks are committed without outputs, and every chapter ends with a quick check."""
from pathlib import Path

import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted(p for folder in ("notebooks", "solutions", "exercises") for p in (ROOT / folder).rglob("*.ipynb")
                   if ".ipynb_checkpoints" not in p.parts)


def test_there_are_notebooks():
    names = {p.name for p in NOTEBOOKS}
    assert {"00_welcome.ipynb", "01_mdp_basics.ipynb"} <= names


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: str(p.relative_to(ROOT)))
def test_committed_without_outputs(path):
    nb = nbformat.read(path, as_version=4)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [], f"{path.name}: a cell has outputs; clear them before committing"
            assert cell.execution_count is None, f"{path.name}: a cell has an execution count"


@pytest.mark.parametrize("path", sorted((ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb")), ids=lambda p: p.name)
def test_chapters_end_with_a_quiz(path):
    if path.name.startswith("00_"):
        return
    source = "\n".join(c.source for c in nbformat.read(path, as_version=4).cells)
    assert "QuickCheck" in source, f"{path.name} has no quick-check quiz"
