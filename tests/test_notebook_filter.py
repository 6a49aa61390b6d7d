"""A clean `git status` for the student: the committed notebooks are what the Makefile's nbstripout
filter writes, so `make setup` shows nothing modified, and running a notebook changes nothing the
filter keeps (the kernel's metadata.language_info is stripped; the kernelspec is the one JupyterLab
writes for the course's kernel)."""

import re
import runpy
import shutil
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest
from jupyter_client.kernelspec import get_kernel_spec

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted(p for folder in ("notebooks", "solutions", "exercises") for p in (ROOT / folder).rglob("*.ipynb"))
NOTEBOOKS = [p for p in NOTEBOOKS if ".ipynb_checkpoints" not in p.parts]


def filter_args() -> list[str]:
    """nbstripout's options in the Makefile's git-filter target."""
    found = re.search(r"^NBSTRIPOUT_ARGS\s*=\s*(.+)$", (ROOT / "Makefile").read_text(), re.M)
    assert found, "the Makefile sets NBSTRIPOUT_ARGS for the git filter"
    return found.group(1).split()


def clean(text: bytes) -> bytes:
    """What git stores for a notebook: the clean filter's output."""
    cmd = [sys.executable, "-m", "nbstripout", *filter_args()]
    return subprocess.run(cmd, input=text, capture_output=True, check=True, timeout=300).stdout


def test_the_filter_keeps_cell_ids_and_strips_language_info():
    args = filter_args()
    assert "--keep-id" in args  # nbgrader's release relies on the cell ids
    assert args[args.index("--extra-keys") + 1].split() == ["metadata.language_info"]


def test_committed_notebooks_are_the_filters_output(tmp_path):
    # one nbstripout run over copies (in place), the same options as the git filter
    copies = []
    for i, path in enumerate(NOTEBOOKS):
        copies.append(tmp_path / f"{i:02d}_{path.name}")
        shutil.copyfile(path, copies[-1])
    subprocess.run([sys.executable, "-m", "nbstripout", *filter_args(), *map(str, copies)], check=True, timeout=600)
    changed = [
        str(p.relative_to(ROOT)) for p, c in zip(NOTEBOOKS, copies, strict=True) if c.read_bytes() != p.read_bytes()
    ]
    assert not changed, f"git status would show these as modified after make setup: {changed}"


def test_every_notebook_names_the_kernel_as_jupyterlab_writes_it():
    spec = get_kernel_spec("python3")  # JupyterLab writes the running kernel's spec into the notebook
    want = {"name": "python3", "display_name": spec.display_name, "language": spec.language}
    wrong = [str(p.relative_to(ROOT)) for p in NOTEBOOKS if nbformat.read(p, as_version=4).metadata.kernelspec != want]
    assert not wrong, f"kernelspec differs from {want} in {wrong}"
    assert not [p for p in NOTEBOOKS if "language_info" in nbformat.read(p, as_version=4).metadata]


def git(repo: Path, *args: str) -> str:
    return subprocess.run(["git", *args], cwd=repo, capture_output=True, text=True, check=True, timeout=300).stdout


def student_post_save_hook():
    """The hook `make lab`'s server config (.jupyter-student/jupyter_server_config.py) installs."""
    from traitlets.config import Config

    c = Config()
    runpy.run_path(str(ROOT / ".jupyter-student" / "jupyter_server_config.py"), init_globals={"c": c})
    return c.ContentsManager.post_save_hook


@pytest.mark.skipif(shutil.which("git") is None, reason="needs git")
def test_running_a_notebook_leaves_git_status_clean(tmp_path):
    """A notebook committed through the filter, run by a kernel and saved by the student's Jupyter
    server (outputs, execution counts, language_info): git shows no change, and real edits still show."""
    from jupyter_server.services.contents.filemanager import FileContentsManager
    from nbclient import NotebookClient

    repo = tmp_path / "repo"
    repo.mkdir()
    git(repo, "init", "-q")
    git(repo, "config", "user.email", "t@example.com")
    git(repo, "config", "user.name", "test")
    for name in (".gitattributes", ".gitignore"):  # the filter on *.ipynb; .ipynb_checkpoints/ ignored
        shutil.copyfile(ROOT / name, repo / name)
    python = sys.executable.replace("'", "'\\''")
    git(repo, "config", "filter.nbstripout.clean", f"'{python}' -m nbstripout {' '.join(filter_args())}")
    git(repo, "config", "filter.nbstripout.smudge", "cat")
    git(repo, "config", "filter.nbstripout.required", "true")

    nb = nbformat.v4.new_notebook()
    grade = {"grade": True, "grade_id": "t1", "locked": True, "points": 1, "schema_version": 3, "solution": False}
    nb.cells = [
        nbformat.v4.new_markdown_cell("# A chapter"),
        nbformat.v4.new_code_cell("x = 6 * 7\nprint(x)"),
        nbformat.v4.new_code_cell("assert x == 42", metadata={"nbgrader": {**grade, "task": False}}),
    ]
    spec = get_kernel_spec("python3")
    nb.metadata.kernelspec = {"name": "python3", "display_name": spec.display_name, "language": spec.language}
    path = repo / "chapter.ipynb"
    path.write_bytes(clean(nbformat.writes(nb).encode() + b"\n"))  # as committed here
    git(repo, "add", ".")
    git(repo, "commit", "-q", "-m", "chapter")
    assert git(repo, "status", "--porcelain") == ""

    ran = nbformat.read(path, as_version=4)
    NotebookClient(ran, kernel_name="python3", timeout=120).execute()
    assert ran.cells[1].outputs and ran.cells[1].execution_count == 1
    assert "version" in ran.metadata.language_info  # what the kernel wrote
    server = FileContentsManager(root_dir=str(repo), post_save_hook=student_post_save_hook())
    server.save({"type": "notebook", "format": "json", "content": ran}, "chapter.ipynb")  # JupyterLab's save
    assert b'"output_type"' in path.read_bytes() and b'"codemirror_mode"' in path.read_bytes()

    assert git(repo, "status", "--porcelain") == "", git(repo, "diff")
    committed = nbformat.reads(git(repo, "show", "HEAD:chapter.ipynb"), as_version=4)
    assert committed.cells[2].metadata.nbgrader["grade_id"] == "t1"  # nbgrader's metadata kept
    assert [c.id for c in committed.cells] == [c.id for c in nb.cells]  # and the cell ids

    ran.cells[1].source = "x = 42"  # a real edit shows, and nothing is staged for the student
    server.save({"type": "notebook", "format": "json", "content": ran}, "chapter.ipynb")
    assert git(repo, "status", "--porcelain") == " M chapter.ipynb\n"
    assert "x = 42" in git(repo, "diff")
