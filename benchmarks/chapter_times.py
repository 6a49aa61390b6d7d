"""How long each chapter takes at its full budget: execute the notebooks with COURSE_QUICK unset and time every cell.

The chapters' introductions quote these times. Each notebook runs in a fresh kernel (``nbclient``), from
``notebooks/``, with one torch thread; the times are kernel execution times (no kernel start, no human in the
interactive cells). Nothing is written into the notebooks.

    env -u COURSE_QUICK OMP_NUM_THREADS=1 nice -n 10 python benchmarks/chapter_times.py [00_welcome 05_ppo ...]
    # writes benchmarks/results/chapter_times.json (the chapters named, merged into what is there)
"""

from __future__ import annotations

import datetime
import json
import os
import sys
import time
from pathlib import Path

import nbformat
from nbclient import NotebookClient

from course_lib.records import result_header, result_path, write_result

ROOT = Path(__file__).resolve().parents[1]


def cell_seconds(cell) -> float | None:
    ex = cell.metadata.get("execution", {})
    start, end = ex.get("iopub.execute_input"), ex.get("shell.execute_reply")
    if not (start and end):
        return None
    parse = lambda s: datetime.datetime.fromisoformat(s.replace("Z", "+00:00"))  # noqa: E731
    return (parse(end) - parse(start)).total_seconds()


def time_notebook(name: str) -> dict:
    nb = nbformat.read(ROOT / "notebooks" / f"{name}.ipynb", as_version=4)
    client = NotebookClient(
        nb, timeout=3600, kernel_name="python3", resources={"metadata": {"path": str(ROOT / "notebooks")}}
    )
    start, error = time.perf_counter(), None
    try:
        client.execute()
    except Exception as err:  # noqa: BLE001  (recorded: a chapter that fails at full budget is a result too)
        error = repr(err)[:500]
    cells = [
        (i, round(s, 1), c.source.split("\n")[0][:80])
        for i, c in enumerate(nb.cells)
        if (s := cell_seconds(c)) is not None
    ]
    return {
        "total_s": round(time.perf_counter() - start, 1),
        "error": error,
        "longest_cells": sorted(cells, key=lambda x: -x[1])[:5],
    }


def main(names: list[str]) -> None:
    if os.environ.get("COURSE_QUICK", "0") not in ("", "0"):
        sys.exit("unset COURSE_QUICK: this measures the full budgets")
    names = names or sorted(p.stem for p in (ROOT / "notebooks").glob("*.ipynb"))
    out = result_path("chapter_times")
    results = json.loads(out.read_text()) if out.exists() else {"chapters": {}}
    for name in names:
        results["chapters"][name] = {
            **time_notebook(name),
            "measured_at": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        }
        print(name, results["chapters"][name]["total_s"], "s", results["chapters"][name]["error"] or "", flush=True)
    header = result_header(
        "chapter_times",
        budget={"COURSE_QUICK": "unset (full budgets)", "torch_threads": 1},
        note="2-core machine shared with other jobs while measuring (nice -n 10, one torch thread)",
    )
    results.update({k: header[k] for k in ("benchmark", "date", "machine", "budget")})
    write_result("chapter_times", results)


if __name__ == "__main__":
    main(sys.argv[1:])
