"""The pieces every section of the results page is built from: the result files, read once, and
tables whose every row names the files its numbers come from.

Numbers are printed by the few formatters here, so that ``tests/test_report.py`` can find each
printed number in the file its row names: a plain number is the file's value at the printed
precision, ``12%`` is a share times 100, ``4.2 min`` seconds / 60, ``1.3 h`` seconds / 3600.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from course_lib.records import SHIPPED_RESULTS_DIR

DASH = "–"  # an en dash between the ends of an interval, never read as a minus sign
LINK_ROOT = "../benchmarks/results"  # docs/results.md links the files relative to docs/


class Results:
    """The JSON result files of one folder (default: the shipped ``benchmarks/results``), each read once."""

    def __init__(self, folder: Path | None = None) -> None:
        self.folder = Path(folder) if folder is not None else SHIPPED_RESULTS_DIR
        self._cache: dict[str, Any] = {}

    def get(self, name: str) -> Any:
        """The file ``<name>.json`` as parsed JSON, or None where it is not there."""
        name = name.removesuffix(".json")
        if name not in self._cache:
            path = self.folder / f"{name}.json"
            self._cache[name] = json.loads(path.read_text()) if path.exists() else None
        return self._cache[name]

    def names(self, prefix: str = "") -> list[str]:
        """The stems of the folder's JSON files that start with ``prefix``, sorted (a fixed order)."""
        return sorted(p.stem for p in self.folder.glob(f"{prefix}*.json"))


def num(value: float | None, digits: int = 2) -> str:
    """A number at ``digits`` decimals; a dash where there is none."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "–"
    return f"{value:,.{digits}f}"


def minutes(seconds: float | None) -> str:
    """A duration: seconds under 2 minutes, minutes (one decimal) up to 90, hours past that."""
    if seconds is None:
        return "–"
    if seconds < 10:
        return f"{seconds:.1f} s"
    if seconds < 120:
        return f"{seconds:.0f} s"
    return f"{seconds / 60:.1f} min" if seconds < 5400 else f"{seconds / 3600:.1f} h"


def interval(lo: float, hi: float, digits: int = 2) -> str:
    return f"{num(lo, digits)}{DASH}{num(hi, digits)}"


def values(xs: list[float], digits: int = 2) -> str:
    """A list of per-seed figures, as 0.84 / 0.96 / 1.00."""
    return " / ".join(num(x, digits) for x in xs)


def link(name: str, root: str = LINK_ROOT) -> str:
    """A result file as a link whose target is its path in the repository."""
    stem = name.removesuffix(".json")
    return f"[{stem}.json]({root}/{stem}.json)"


@dataclass
class Table:
    """A Markdown table with a last column ``source``: the result files each row's numbers are read from."""

    columns: list[str]
    rows: list[tuple[list[str], list[str]]] = field(default_factory=list)
    root: str = LINK_ROOT

    def add(self, cells: list[str], *sources: str) -> None:
        if len(cells) != len(self.columns):
            raise ValueError(f"a row of {len(cells)} cells for {len(self.columns)} columns: {cells}")
        if not sources:
            raise ValueError(f"every row names its result file: {cells}")
        self.rows.append((cells, list(sources)))

    def render(self) -> str:
        if not self.rows:
            return ""
        lines = ["| " + " | ".join([*self.columns, "source"]) + " |", "|" + "---|" * (len(self.columns) + 1)]
        for cells, sources in self.rows:
            files = ", ".join(link(s, self.root) for s in sources)
            lines.append("| " + " | ".join([*(c.replace("|", "\\|") for c in cells), files]) + " |")
        return "\n".join(lines)
