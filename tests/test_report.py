"""docs/results.md and the README's matrix block are what `python -m course_lib report` gives from the
result files now, and every number in their tables is in the result file its row names."""

from __future__ import annotations

import json
import re
import shutil
from functools import cache
from pathlib import Path

import pytest

from course_lib import report
from course_lib.records import SHIPPED_RESULTS_DIR
from course_lib.report import catalogue
from course_lib.report.tables import Results

ROOT = Path(__file__).resolve().parents[1]
# a printed number, with the suffix that says how it was scaled from the file's value (tables.py's formatters)
NUMBER = re.compile(r"(?<![\w.])(-?\d[\d,]*(?:\.\d+)?)(%| min| h| s|k|x)?(?!\w)")
SCALE = {"%": 100.0, " min": 1 / 60, " h": 1 / 3600, "k": 1e-3}
SOURCE = re.compile(r"\]\((?:\.\./)?benchmarks/results/([\w.-]+)\.json\)")


def fmt(value: float, digits: int) -> str:
    text = f"{value:.{digits}f}"
    return text[1:] if text.startswith("-") and float(text) == 0 else text


def file_numbers(data: object) -> list[float]:
    """Every number a result file holds: its values, its numeric keys and the numbers inside its strings."""
    out: list[float] = []
    stack = [data]
    while stack:
        item = stack.pop()
        if isinstance(item, dict):
            stack += [*item.values(), *(k for k in item)]
        elif isinstance(item, list):
            stack += item
        elif isinstance(item, bool) or item is None:
            continue
        elif isinstance(item, (int, float)):
            out.append(float(item))
        elif isinstance(item, str):
            out += [float(m.group(1).replace(",", "")) for m in NUMBER.finditer(item)]
    return out


@cache
def printed(folder: Path, name: str, digits: int, scale: float) -> frozenset[str]:
    data = json.loads((folder / f"{name}.json").read_text())
    return frozenset(fmt(v * scale, digits) for v in file_numbers(data) if v == v and abs(v) != float("inf"))


def table_rows(markdown: str) -> list[list[str]]:
    """The body rows of every table (header and separator lines left out), as lists of cells."""
    rows, previous = [], ""
    for line in markdown.splitlines():
        if line.startswith("|") and previous.startswith("|") and not line.startswith("|---"):
            rows.append([c.strip() for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]])
        previous = line if line.startswith("|") else ""
    return [r for r in rows if r]


def unsourced(markdown: str, folder: Path) -> list[str]:
    """The numbers of the tables' cells that the files their rows name do not hold at the printed precision."""
    bad = []
    for cells in table_rows(markdown):
        files = SOURCE.findall(cells[-1])
        if not files:
            if any(NUMBER.search(cell) for cell in cells[:-1]):
                bad.append(f"a row names no result file: {cells}")
            continue
        for cell in cells[:-1]:
            for match in NUMBER.finditer(cell):
                text, suffix = match.group(1).replace(",", ""), match.group(2) or ""
                digits = len(text.split(".")[1]) if "." in text else 0
                scale = SCALE.get(suffix, 1.0)
                if not any(fmt(float(text), digits) in printed(folder, f, digits, scale) for f in files):
                    bad.append(f"{match.group(0)!r} in {cell!r} is in none of {files}")
    return bad


def readme_block(text: str) -> str:
    return text[text.index(report.START) : text.index(report.END) + len(report.END)]


def test_the_page_and_the_readme_block_are_current():
    results = Results(SHIPPED_RESULTS_DIR)
    committed = (ROOT / report.PAGE).read_text()
    assert committed == report.page(results), "docs/results.md is stale: run  python -m course_lib report"
    readme = (ROOT / "README.md").read_text()
    assert readme_block(readme) == report.readme_block(results), "README's matrix is stale: python -m course_lib report"


def test_the_benchmarks_running_times_are_current_and_sourced():
    text = (ROOT / "benchmarks" / "README.md").read_text()
    block = text[text.index(catalogue.START) : text.index(catalogue.END) + len(catalogue.END)]
    assert block == catalogue.block(Results(SHIPPED_RESULTS_DIR), ROOT / "benchmarks"), (
        "benchmarks/README.md's running times are stale: run  python -m course_lib report"
    )
    scripts = sorted(p.stem for p in (ROOT / "benchmarks").glob("*.py"))
    assert all(f"| `{s}.py` |" in block for s in scripts)
    assert unsourced(block, SHIPPED_RESULTS_DIR) == []


def test_every_number_in_the_tables_is_in_the_file_its_row_names():
    page = (ROOT / report.PAGE).read_text()
    assert len(table_rows(page)) > 50
    assert unsourced(page, SHIPPED_RESULTS_DIR) == []
    assert unsourced(readme_block((ROOT / "README.md").read_text()), SHIPPED_RESULTS_DIR) == []


def test_the_check_finds_a_typed_number():
    row = "| PPO | 0.97 ✓ | 1.234 mm | [matrix.json](../benchmarks/results/matrix.json) |"
    assert unsourced(f"| a | b | c | source |\n|---|---|---|---|\n{row}\n", SHIPPED_RESULTS_DIR) == [
        "'1.234' in '1.234 mm' is in none of ['matrix']"
    ]
    assert unsourced("| a | source |\n|---|---|\n| 0.97 | none |\n", SHIPPED_RESULTS_DIR)[0].startswith("a row names")


def test_the_figures_are_drawn_small_and_are_the_ones_committed(tmp_path):
    report.page(Results(SHIPPED_RESULTS_DIR), tmp_path)
    drawn = sorted(p.name for p in tmp_path.glob("*.png"))
    assert drawn == ["learning_curves.png", "matrix.png"]
    assert sum(p.stat().st_size for p in tmp_path.glob("*.png")) < 400_000
    assert drawn == sorted(p.name for p in (ROOT / report.FIGURES).glob("*.png"))
    for name in drawn:
        assert f"figures/{name}" in (ROOT / report.PAGE).read_text()


def five_seed_folder(tmp_path: Path) -> Path:
    """The shipped matrix.json with one cell given ``seeds5`` and another a matrix_seeds_<cell>.json (the
    shipped five-seed files come along: the shipped cells' ``seeds5`` name them)."""
    folder = tmp_path / "results"
    shutil.copytree(SHIPPED_RESULTS_DIR, folder, ignore=shutil.ignore_patterns("*.png"))
    matrix = json.loads((folder / "matrix.json").read_text())
    stats = {"values": [0.91, 0.97, 0.93, 1.0, 0.88], "mean": 0.938, "iqm": 0.9367, "worst": 0.88}
    stats |= {"ci95": [0.896, 0.976], "met_on_mean": False, "met_every_seed": False, "seeds": 5}
    matrix["cells"]["underwater/dqn"]["seeds5"] = {
        "kept": stats,
        "final": {**stats, "mean": 0.902},
        "train_wall_clock_s": [301.5, 288.0, 310.2, 295.9, 305.1],
        "steps": 700000,
        "source": "matrix_seeds_underwater_dqn.json",
    }
    (folder / "matrix.json").write_text(json.dumps(matrix))
    (folder / "matrix_seeds_underwater_dqn.json").write_text(json.dumps({"cells": {}}))
    kept = {**stats, "values": [0.5, 0.6, 0.7, 0.8, 0.9], "mean": 0.7, "ci95": [0.58, 0.82], "met_on_mean": False}
    cell = {"kept": kept, "final": None, "train_wall_clock_s": [60.0] * 5, "steps": 800768}
    (folder / "matrix_seeds_mobilenav_ppo.json").write_text(json.dumps({"cells": {"mobilenav_ppo": cell}}))
    return folder


def test_five_seed_cells_are_shown_where_present_and_checked(tmp_path):
    folder = five_seed_folder(tmp_path)
    results = Results(folder)
    page = report.page(results)
    assert "## The matrix over five training seeds" in page
    five = page.split("## The matrix over five training seeds")[1].split("\n## ")[0]
    assert "0.91 / 0.97 / 0.93 / 1.00 / 0.88" in five and "0.90–0.98" in five and "5.0 min" in five
    assert "0.50 / 0.60 / 0.70 / 0.80 / 0.90" in five and "matrix_seeds_mobilenav_ppo.json" in five
    earlier = page.split("## Cells over their earlier training seeds")[1].split("\n## ")[0]
    assert (
        "| underwater (soft landings) | DQN |" not in earlier
        and "| mobile robot (held-out maps) | PPO |" not in earlier
    )
    assert unsourced(page, folder) == []
    block = report.readme_block(results)
    assert "0.94 [0.90–0.98]" in block and "0.70 [0.58–0.82]" in block
    assert unsourced(block, folder) == []


def test_the_readme_block_is_replaced_between_its_markers():
    text = f"before\n{report.START}\nold\n{report.END}\nafter\n"
    assert report.replace_block(text, f"{report.START}\nnew\n{report.END}") == (
        f"before\n{report.START}\nnew\n{report.END}\nafter\n"
    )
    with pytest.raises(ValueError, match="no <!-- matrix:start -->"):
        report.replace_block("no markers", "x")


def test_the_command_writes_the_page_and_the_readme_block(tmp_path, capsys):
    from course_lib import cli

    (tmp_path / "benchmarks").mkdir()
    (tmp_path / "benchmarks" / "results").symlink_to(SHIPPED_RESULTS_DIR)
    (tmp_path / "README.md").write_text(f"# title\n\n{report.START}\nold\n{report.END}\n\nthe rest\n")
    assert cli.main(["report", "--root", str(tmp_path), "--no-figures"]) == 0
    assert (tmp_path / report.PAGE).read_text() == (ROOT / report.PAGE).read_text()
    readme = (tmp_path / "README.md").read_text()
    assert readme.startswith("# title\n\n") and readme.endswith("\n\nthe rest\n") and "old" not in readme
    assert readme_block(readme) == readme_block((ROOT / "README.md").read_text())
    assert "wrote" in capsys.readouterr().out


def test_a_mean_just_short_of_its_aim_is_not_rounded_onto_it():
    from course_lib.report.matrix_tables import mean_text

    assert mean_text(0.946, 0.95) == "0.946"  # "0.95" would read as met
    assert mean_text(0.976, 0.95) == "0.98" and mean_text(0.95, 0.95) == "0.95" and mean_text(None, 0.95) == "–"
