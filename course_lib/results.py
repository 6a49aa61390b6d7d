"""Small helpers the chapters share: read a benchmark's result file, show rows as a table.

    from course_lib.results import load_result, show_table
    agents = load_result("mobile_agents")          # benchmarks/results/mobile_agents.json, or None
    show_table([{"robot": "mobile", "success": 0.83}, ...])

A running mean for noisy curves is :func:`course_lib.viz.curves.smooth`; the random policy
that every controller must beat is :class:`course_lib.controllers.random_policy.RandomPolicy`.
"""

from __future__ import annotations

import json
from typing import Any

from course_lib.records import result_path


def load_result(name: str, script: str | None = None) -> dict | None:
    """The result file ``name`` of ``benchmarks/results`` (``"mobile_agents"`` or
    ``"mobile_agents.json"``) as a dict; None, with a message naming the command that writes
    it (``script``, default ``<name>.py``), when it is not there yet."""
    path = result_path(name)
    if not path.exists():
        print(f"not measured yet: run  python benchmarks/{script or path.stem + '.py'}")
        return None
    return json.loads(path.read_text())


def _cell(value: Any) -> str:
    if value is None:
        return ""
    return f"{value:.2f}" if isinstance(value, float) else str(value)


def markdown_table(rows: list[dict]) -> str:
    """A list of dicts as a Markdown table: the columns are the first row's keys (a key a row
    lacks gives an empty cell), floats with two decimals."""
    if not rows:
        raise ValueError("markdown_table needs at least one row")
    keys = list(rows[0])
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(_cell(r.get(k)) for k in keys) + " |" for r in rows]
    return "\n".join(lines)


def show_table(rows: list[dict]) -> None:
    """Show ``rows`` as a table: rendered Markdown in a notebook, plain text elsewhere."""
    text = markdown_table(rows)
    try:
        from IPython import get_ipython
        from IPython.display import Markdown, display
    except ImportError:  # no IPython: a plain terminal
        print(text)
        return
    if get_ipython() is None:
        print(text)
    else:
        display(Markdown(text))
