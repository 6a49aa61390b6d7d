"""What was measured, on what, and where it is written: one module for every record the course keeps.

- :func:`machine`: the machine a number was measured on (platform, cores, Python, load).
- :func:`code_version`: the git commit of the code that measured it (and whether the tree had changes).
- :func:`result_header` and :func:`write_result`: the result files of ``benchmarks/`` (one JSON
  per benchmark, with its figure beside it), all with the same header: benchmark, date, machine,
  budget and seeds. ``write_result`` adds the load at the end of the run.
- :func:`write_record`: the ``.json`` record beside a checkpoint (replacing what is there).

Result files go to ``benchmarks/results/``, or to the folder named by the environment variable
``COURSE_RESULTS_DIR`` (to rerun a benchmark without touching the files the course ships).
"""

from __future__ import annotations

import dataclasses
import datetime
import json
import os
import platform
import subprocess
from pathlib import Path
from typing import Any

SHIPPED_RESULTS_DIR = Path(__file__).resolve().parents[1] / "benchmarks" / "results"
# The course's numbers were measured on a small machine that other jobs shared.
SHARED_MACHINE_NOTE = "2-core machine shared with other jobs while measuring; timings are noisy (see the load averages)"


def results_dir() -> Path:
    """Where result files are written and read: ``$COURSE_RESULTS_DIR`` or ``benchmarks/results``."""
    override = os.environ.get("COURSE_RESULTS_DIR")
    return Path(override) if override else SHIPPED_RESULTS_DIR


def load_average() -> list[float] | None:
    """The 1, 5 and 15 minute load averages (None where the OS has none)."""
    return [round(x, 2) for x in os.getloadavg()] if hasattr(os, "getloadavg") else None


def machine(**extra: Any) -> dict:
    """The machine this process runs on, plus ``extra`` fields (e.g. ``torch_threads=1``)."""
    return {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "load_average": load_average(),
        **extra,
    }


def code_version(repo: os.PathLike | None = None) -> dict | None:
    """The git commit of the course's code (``repo``: default, the clone this package is in) and
    whether tracked files differed from it (``dirty``), so that a checkpoint's record says which
    code trained it. None where there is no git or no clone (an installed package, a zip)."""
    folder = Path(repo) if repo is not None else Path(__file__).resolve().parents[1]

    def git(*args: str) -> str | None:
        try:
            out = subprocess.run(["git", "-C", str(folder), *args], capture_output=True, text=True, timeout=10)
        except (OSError, subprocess.SubprocessError):
            return None
        return out.stdout.strip() if out.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    if not commit:
        return None
    status = git("status", "--porcelain", "--untracked-files=no")
    return {"commit": commit, "dirty": None if status is None else bool(status)}


def utc_now() -> str:
    """The date and time in UTC, to the second (ISO 8601)."""
    return datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")


def result_header(
    benchmark: str, budget: dict | None = None, seeds: Any = None, note: str = SHARED_MACHINE_NOTE, **machine_extra: Any
) -> dict:
    """The first fields of every result file: which benchmark, when, on what machine (with the
    load before the run and ``note``), with what budget and seeds. Put the measurements after it:
    ``{**result_header("mobile_agents", budget={...}, seeds=[...]), "table": ...}``."""
    info = machine(note=note, **machine_extra)
    info["load_average_before"] = info.pop("load_average")
    return {"benchmark": benchmark, "date": utc_now(), "machine": info, "budget": budget, "seeds": seeds}


def jsonable(value: Any) -> Any:
    """JSON for what a record holds beyond plain types: config dataclasses (e.g. a reward
    config in ``env_kwargs``) as their fields, paths as strings, numpy numbers as numbers."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {"type": type(value).__name__, **dataclasses.asdict(value)}
    if isinstance(value, Path):
        return str(value)
    if hasattr(value, "tolist"):  # numpy scalars and arrays
        return value.tolist()
    return float(value)


def _write_json(path: Path, data: dict, indent: int | None) -> Path:
    """Write atomically: a run stopped midway leaves the old file, never half a new one."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=indent, default=jsonable))
    os.replace(tmp, path)
    return path


def write_json(path: os.PathLike, data: dict, indent: int | None = None) -> Path:
    """Write a JSON file that is not a result (e.g. a trial's curve in its run folder), atomically."""
    return _write_json(Path(path), data, indent)


def result_path(name: str, suffix: str = ".json") -> Path:
    """The file of result ``name`` (``"mobile_agents"`` -> ``benchmarks/results/mobile_agents.json``)."""
    if not name or "/" in name or name.startswith("."):
        raise ValueError(f"a result name is a plain file stem such as 'mobile_agents', got {name!r}")
    return results_dir() / (name.removesuffix(suffix) + suffix)


def write_result(name: str, result: dict, indent: int | None = 1) -> Path:
    """Write ``result`` (a dict that starts with :func:`result_header`) to ``<name>.json``, with
    the load average of now as the machine's ``load_average_after``. Returns the path."""
    if isinstance(result.get("machine"), dict):
        result["machine"]["load_average_after"] = load_average()
    return _write_json(result_path(name), result, indent)


def write_record(checkpoint: os.PathLike, record: dict) -> Path:
    """Write ``record`` as the ``.json`` beside ``checkpoint``, replacing any record there (a record
    describes one run: merging an old one would mix two runs' figures)."""
    return _write_json(Path(checkpoint).with_suffix(".json"), record, indent=2)


def save_figure(fig: Any, name: str, dpi: int = 110) -> Path:
    """Save a matplotlib figure beside the results as ``<name>.png`` and close it."""
    import matplotlib.pyplot as plt

    path = result_path(name, ".png")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
