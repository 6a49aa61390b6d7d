"""The course stands on its own: a student's clone has no planning folder beside it, so no file
may point into one. Sources are cited through docs/sources.md ("[sources: mobile robot, 4.3]")."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FORBIDDEN = re.compile("shared" + r"/(seeds|DESIGN)")  # split so this file does not match itself
CITATION = re.compile(r"\[sources: ([a-z -]+?)[,\]]")


def tracked_text_files() -> list[Path]:
    try:
        out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
        names = out.split()
    except (OSError, subprocess.CalledProcessError):  # not a git checkout: the files on disk
        names = [str(p.relative_to(ROOT)) for p in ROOT.rglob("*") if p.is_file() and ".venv" not in p.parts]
    return [ROOT / n for n in names if n.endswith((".py", ".md", ".ipynb", ".json", ".toml", ".cfg", ".txt"))]


def test_no_file_points_into_a_folder_the_clone_does_not_have():
    offenders = [
        str(p.relative_to(ROOT))
        for p in tracked_text_files()
        if p.exists() and FORBIDDEN.search(p.read_text(encoding="utf-8", errors="replace"))
    ]
    assert not offenders, f"these files cite a path a student's clone lacks (cite docs/sources.md): {offenders}"


@pytest.mark.parametrize("key", ["underwater robot", "parallel robots", "mobile robot", "humanoid"])
def test_every_citation_key_has_its_entry_in_the_bibliography(key):
    text = (ROOT / "docs" / "sources.md").read_text()
    assert f"### `{key}`" in text
    used = {
        m.group(1)
        for p in tracked_text_files()
        if p.exists()
        for m in CITATION.finditer(p.read_text(encoding="utf-8", errors="replace"))
    }
    unknown = used - {"underwater robot", "parallel robots", "mobile robot", "humanoid"}
    assert not unknown, f"citations with no entry in docs/sources.md: {sorted(unknown)}"


# "Silver et al., 2014", "Kingma and Welling, 2014", "Ng, Harada and Russell (1999)": a first author and a year
PAPER = re.compile(
    r"\b([A-Z][a-zA-Z-]+)(?: et al\.,?| and [A-Z][a-zA-Z-]+,?|, [A-Z][a-zA-Z-]+ and [A-Z][a-zA-Z-]+,?)\s*\(?((?:19|20)\d\d)\)?"
)


def papers_missing_from(bibliography: str, text: str) -> set[tuple[str, str]]:
    """The (author, year) citations of ``text`` that no entry of ``bibliography`` (one paragraph each) holds."""
    entries = bibliography.split("\n- ")
    return {(a, y) for a, y in PAPER.findall(text) if not any(a in e and y in e for e in entries)}


def test_every_paper_a_chapter_cites_is_in_the_bibliography():
    bibliography = (ROOT / "docs" / "sources.md").read_text()
    chapters = "\n".join(p.read_text(encoding="utf-8") for p in sorted((ROOT / "notebooks").glob("*.ipynb")))
    assert PAPER.findall(chapters), "the pattern finds no citation at all"
    assert not papers_missing_from(bibliography, chapters), "cite these in docs/sources.md's list of papers"
    assert papers_missing_from(bibliography, "as Nobody et al. (2031) showed") == {("Nobody", "2031")}
    assert papers_missing_from(bibliography, "Silver et al., 2015") == {("Silver", "2015")}  # the year counts
