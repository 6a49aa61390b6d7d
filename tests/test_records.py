"""The records module (one results writer for every benchmark) and the notebooks' results helper."""

from __future__ import annotations

import ast
import json
import shutil
import subprocess
from pathlib import Path

import pytest

from course_lib import records, results

ROOT = Path(__file__).resolve().parents[1]
BENCHMARKS = sorted((ROOT / "benchmarks").glob("*.py"))


@pytest.fixture
def results_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("COURSE_RESULTS_DIR", str(tmp_path))
    return tmp_path


def test_header_names_benchmark_date_machine_budget_and_seeds():
    header = records.result_header("demo", budget={"episodes": 3}, seeds=[0, 1], torch_threads=1, note="idle")
    assert header["benchmark"] == "demo" and header["budget"] == {"episodes": 3} and header["seeds"] == [0, 1]
    assert header["date"].endswith("+00:00")
    machine = header["machine"]
    assert machine["cpu_count"] >= 1 and machine["python"].startswith("3.")
    assert machine["torch_threads"] == 1 and machine["note"] == "idle"
    assert "load_average" not in machine and "load_average_before" in machine


def _git(folder, *args):
    subprocess.run(["git", "-C", str(folder), *args], check=True, capture_output=True)


@pytest.mark.skipif(shutil.which("git") is None, reason="needs git")
def test_code_version_names_the_commit_and_whether_tracked_files_changed(tmp_path):
    assert records.code_version(tmp_path) is None  # not a clone: nothing to name
    _git(tmp_path, "init", "-q")
    (tmp_path / "a.py").write_text("x = 1\n")
    _git(tmp_path, "add", "a.py")
    _git(tmp_path, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "one")
    head = subprocess.run(["git", "-C", str(tmp_path), "rev-parse", "HEAD"], capture_output=True, text=True).stdout
    assert records.code_version(tmp_path) == {"commit": head.strip(), "dirty": False}
    (tmp_path / "new.py").write_text("untracked files do not count\n")
    assert records.code_version(tmp_path)["dirty"] is False
    (tmp_path / "a.py").write_text("x = 2\n")
    assert records.code_version(tmp_path)["dirty"] is True


def test_write_result_adds_the_final_load_and_writes_where_told(results_dir):
    import numpy as np

    out = {**records.result_header("demo"), "value": np.float32(0.5), "array": np.arange(3)}
    path = records.write_result("demo", out)
    assert path == results_dir / "demo.json"
    data = json.loads(path.read_text())
    assert data["value"] == 0.5 and data["array"] == [0, 1, 2]
    assert "load_average_after" in data["machine"]
    assert not list(results_dir.glob("*.tmp"))  # the atomic write left no temp file


def test_result_names_are_plain_file_stems(results_dir):
    for bad in ("", "../x", "a/b", ".hidden"):
        with pytest.raises(ValueError, match="plain file stem"):
            records.result_path(bad)
    assert records.result_path("x.json") == results_dir / "x.json"


def test_load_result_reads_a_result_or_names_the_command(results_dir, capsys):
    assert results.load_result("nothing_here") is None
    assert "python benchmarks/nothing_here.py" in capsys.readouterr().out
    assert results.load_result("nothing_here", "other.py --flag") is None
    assert "python benchmarks/other.py --flag" in capsys.readouterr().out
    records.write_result("there", {"x": 1})
    assert results.load_result("there.json") == {"x": 1} == results.load_result("there")


def test_shipped_results_load_from_the_package():
    agents = results.load_result("underwater_agents")
    assert agents is not None and "table" in agents


def test_markdown_table_formats_floats_and_missing_cells():
    text = results.markdown_table([{"a": 1, "b": 0.123}, {"a": None}])
    assert text.splitlines() == ["| a | b |", "|---|---|", "| 1 | 0.12 |", "|  |  |"]
    with pytest.raises(ValueError, match="at least one row"):
        results.markdown_table([])


def test_show_table_prints_outside_a_notebook(capsys):
    results.show_table([{"x": 2.0}])
    assert "| 2.00 |" in capsys.readouterr().out


@pytest.mark.parametrize("script", BENCHMARKS, ids=lambda p: p.name)
def test_every_benchmark_is_documented_and_writes_through_records(script):
    """Each script says what it measures and the command that runs it, is listed in
    benchmarks/README.md, and writes its results with course_lib.records (no private header)."""
    tree = ast.parse(script.read_text())
    doc = ast.get_docstring(tree) or ""
    assert len(doc.splitlines()[0]) > 20, f"{script.name}: the docstring's first line says what it measures"
    assert f"python benchmarks/{script.name}" in doc, f"{script.name}: the docstring gives its command"
    assert f"`{script.name}`" in (ROOT / "benchmarks" / "README.md").read_text(), f"{script.name} not in README"
    imported = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert "course_lib.records" in imported, f"{script.name} does not use the shared results writer"
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call)]
    names = {ast.unparse(n.func) for n in calls}
    assert not names & {"platform.platform", "os.getloadavg", "experiments.machine"}, (
        f"{script.name} builds its own machine record; use course_lib.records.result_header"
    )
    hand_written = [
        ast.unparse(n)
        for n in calls
        if ast.unparse(n.func).endswith(("write_text", "json.dump")) and "json" in ast.unparse(n)
    ]
    assert not hand_written, f"{script.name} writes JSON by hand; use course_lib.records.write_result: {hand_written}"
