"""The figures a chapter's text quotes come from the result files it names (issues #35 and #37).

The rule, for the markdown cells of every chapter in notebooks/ (no notebook is run):

- a cell *names* a result file when its text holds ``<name>.json`` and ``benchmarks/results/<name>.json``
  exists (with or without the folder in front);
- in a cell that names one or more, every *figure* (a number written with one of the units of the matrix's
  figures: ``%``, ``mm`` or ``m/s``; both ends of a range such as ``45-62 %`` or ``0.30-0.63 m/s``) must be a
  number of one of those files, as written: the file's value, or that value x 100 for a percentage
  (files store shares, 0.97) or x 1000 for millimetres (some files store metres), rounded to the decimals the
  text writes. Signs are ignored (the text writes a minus as "−"); numbers inside a file's strings (its notes)
  do not count, only its numeric values;
- a figure in mm or m/s must be a value whose place in the file says so: its file name or one of its keys holds
  a word of ``UNIT_WORDS`` (``rms_position_mm``, ``mean_speed``, ``stewart_...``), so that a Stewart platform's
  0.77 mm cannot stand in for a walker's 0.77 m/s. A percentage may be any value (shares have many names);
- a figure that is not a result (an aim, a setting such as a threshold of ``training_phases``) is listed in
  ``NOT_RESULTS`` with its reason.

What it does not check: a figure in a cell that names no result file (the first remedy is to name the file,
which puts the figure under this test; the better one is a code cell that prints it through
``course_lib.results.load_result``, as most chapters do), and whether a figure that is in the file is the right
one of its numbers (a file of a thousand numbers holds many). It is a necessary condition, cheap and honest:
a figure retyped by hand and later left behind by a new measurement fails it.
"""

from __future__ import annotations

import json
import re
from functools import cache
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
CHAPTERS = sorted((ROOT / "notebooks").glob("*.ipynb"))

FILE = re.compile(r"([A-Za-z0-9_]+)\.json")
_NUMBER = r"\d+(?:\.\d+)?"
FIGURE = re.compile(rf"(?<![\w.,^])({_NUMBER})(?:\s*(?:-|–|to|and)\s*[−-]?({_NUMBER}))?\s*(%|mm|m/s)(?![\w/])")
SCALES = {"%": (100.0, 1.0), "mm": (1.0, 1000.0), "m/s": (1.0,)}

# (chapter, figure as written): why it is not a measured result
NOT_RESULTS = {
    ("07_sac", "10 %"): "a setting: training_phases puts the phases' boundaries at 10 % and 90 % of the rise",
    ("07_sac", "90 %"): "a setting: training_phases puts the phases' boundaries at 10 % and 90 % of the rise",
    ("09_humanoid", "80 %"): "a setting: the walking reward's share of the standing terms at first",
    ("11_matrix", "95 %"): "an aim of the matrix (course_lib/experiments/*.py, each row's protocol)",
    ("11_matrix", "0.3 m/s"): "an aim of the matrix (the walking row's protocol)",
    ("11_matrix", "5 mm"): "an aim of the matrix (the Stewart rows' protocol)",
    ("11_matrix", "0.5 m/s"): "a setting: the walking rows' commanded speed",
}


UNIT_WORDS = {"%": ("",), "mm": ("mm", "rms", "error", "stewart"), "m/s": ("speed", "walk", "m_s")}


def numbers(obj, where: str = "", out: list | None = None) -> list[tuple[str, float]]:
    """Every numeric value of a parsed JSON document with its place (the keys above it, lower case), not the
    numbers inside its strings."""
    out = [] if out is None else out
    if isinstance(obj, bool):
        return out
    if isinstance(obj, (int, float)):
        out.append((where.lower(), abs(float(obj))))
    elif isinstance(obj, dict):
        for k, v in obj.items():
            numbers(v, f"{where}.{k}", out)
    elif isinstance(obj, list):
        for v in obj:
            numbers(v, where, out)
    return out


def by_unit(placed: list[tuple[str, float]]) -> dict[str, np.ndarray]:
    """For each unit, the values whose place holds one of its words."""
    return {
        unit: np.array([v for where, v in placed if any(w in where for w in words)])
        for unit, words in UNIT_WORDS.items()
    }


@cache
def file_numbers(name: str) -> tuple[tuple[str, float], ...]:
    return tuple(numbers(json.loads((RESULTS / f"{name}.json").read_text(encoding="utf-8")), name))


def cell_values(names: list[str]) -> dict[str, np.ndarray]:
    """The values of the files ``names``, by the unit they may stand for."""
    return by_unit([placed for name in names for placed in file_numbers(name)])


def cited_files(text: str) -> list[str]:
    """The result files a cell names, in order, each once."""
    return list(dict.fromkeys(m for m in FILE.findall(text) if (RESULTS / f"{m}.json").exists()))


def figures(text: str) -> list[tuple[str, str]]:
    """Every (number as written, unit) of the text, both ends of a range."""
    found = []
    for m in FIGURE.finditer(text):
        found += [(written, m.group(3)) for written in (m.group(1), m.group(2)) if written]
    return found


def supported(written: str, unit: str, values) -> bool:
    """Is the figure ``written`` (in ``unit``) one of ``values`` (those of that unit), scaled for the unit and
    rounded as written?"""
    decimals = len(written.split(".")[1]) if "." in written else 0
    target, half = float(written), 0.5 * 10.0**-decimals + 1e-9
    scaled = np.outer(np.asarray(values, dtype=float), SCALES[unit])
    return bool(np.any(np.abs(scaled - target) <= half))


def unsupported(text: str, values: dict[str, np.ndarray], chapter: str = "") -> list[str]:
    """The figures of ``text`` that are not among ``values`` (by unit; nor listed in NOT_RESULTS for ``chapter``)."""
    return [
        f"{written} {unit}"
        for written, unit in figures(text)
        if (chapter, f"{written} {unit}") not in NOT_RESULTS and not supported(written, unit, values[unit])
    ]


def markdown_cells(path: Path) -> list[str]:
    cells = json.loads(path.read_text(encoding="utf-8"))["cells"]
    return ["".join(c["source"]) for c in cells if c["cell_type"] == "markdown"]


@pytest.mark.parametrize("path", CHAPTERS, ids=lambda p: p.stem)
def test_every_figure_is_in_a_result_file_its_cell_names(path):
    problems = []
    for i, text in enumerate(markdown_cells(path)):
        names = cited_files(text)
        if not names:
            continue
        values = cell_values(names)
        for figure in unsupported(text, values, path.stem):
            problems.append(f"markdown cell {i}: {figure} is in none of {', '.join(n + '.json' for n in names)}")
    assert not problems, f"{path.name}: figures not found in the files their cell names:\n" + "\n".join(problems)


def test_the_rule_reads_units_ranges_and_rounding():
    assert figures("lands in 97 % of them, 45-62 % before; 7.9 mm and −0.16 to 0.30 m/s; 2 × 10⁵ steps") == [
        ("97", "%"), ("45", "%"), ("62", "%"), ("7.9", "mm"), ("0.16", "m/s"), ("0.30", "m/s")
    ]  # fmt: skip
    values = by_unit(
        numbers({"success_rate": 0.97, "range": [0.45, 0.621], "rms_m": 0.00791, "speed": -0.1648, "note": "62 %"})
    )
    assert unsupported("97 %, 45-62 %, 7.9 mm, −0.16 m/s", values) == []
    assert unsupported("98 %", values) == ["98 %"]  # a wrong share
    assert unsupported("7.91 mm", values) == []  # rounded as written
    assert unsupported("7.93 mm", values) == ["7.93 mm"]
    assert unsupported("0.166 m/s", values) == ["0.166 m/s"]  # more decimals than the file rounds to
    assert unsupported("the aim, 95 %", values) == ["95 %"]
    assert unsupported("0.97 m/s", values) == ["0.97 m/s"]  # a share's 0.97 is no speed
    assert unsupported("0.45 mm", values) == ["0.45 mm"]  # nor a length
    assert unsupported("the aim, 95 %", values, "11_matrix") == []  # listed in NOT_RESULTS, with its reason


def _absent_number(written: str, unit: str, values) -> str:
    """A number near ``written``, with as many decimals, that none of ``values`` gives (for planting)."""
    decimals = len(written.split(".")[1]) if "." in written else 0
    scaled = np.sort(np.concatenate([np.asarray(values, dtype=float) * s for s in SCALES[unit]] + [[-1.0, -1.0]]))
    candidates = np.round(float(written) + 0.37 * np.arange(1, 10_000), decimals)
    i = np.clip(np.searchsorted(scaled, candidates), 1, len(scaled) - 1)
    nearest = np.minimum(np.abs(scaled[i] - candidates), np.abs(scaled[i - 1] - candidates))
    return f"{candidates[np.argmax(nearest > 0.5 * 10.0**-decimals + 1e-9)]:.{decimals}f}"


def test_a_wrong_number_planted_in_a_real_chapter_fails():
    """In every cell the rule checks, each figure changed to a number its files do not hold is caught."""
    planted_figures = 0
    for path in CHAPTERS:
        for text in markdown_cells(path):
            names = cited_files(text)
            values = cell_values(names)
            if not names:
                continue
            assert unsupported(text, values, path.stem) == []  # the real cell passes (the test above)
            for m in FIGURE.finditer(text):
                written, unit = m.group(1), m.group(3)
                if (path.stem, f"{written} {unit}") in NOT_RESULTS:
                    continue
                wrong = _absent_number(written, unit, values[unit])
                planted = text[: m.start(1)] + wrong + text[m.end(1) :]
                assert f"{wrong} {unit}" in unsupported(planted, values, path.stem), (path.name, written, wrong)
                planted_figures += 1
    assert planted_figures >= 50, planted_figures  # the rule has real figures to check
