"""Learning curves over training seeds, one panel per robot, drawn from what the result files hold:

- ``validation_<cell>.json``'s ``along``: every policy kept along each seed's training scored on
  validation episodes (``benchmarks/promote_on_validation.py --along``);
- ``mobile_sil_variants.json``: the registered mobile PPO and PPO+SIL rows' held-out success along training;
- ``humanoid_walk_assist50_fade05_3M[_s1,_s2].json``: walking PPO's validation speed along training.

Cells whose files hold no curve are left out, and the table beside the figure says which are drawn.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from course_lib.report.tables import Results, Table
from course_lib.viz.matrix import ALGO_LABELS, ALGOS

MOBILE_VARIANTS = {"ppo": "ppo_norev", "ppo_sil": "ppo_sil_norev_early_mean_only"}  # the registered rows
WALK_FILES = (
    "humanoid_walk_assist50_fade05_3M",
    "humanoid_walk_assist50_fade05_3M_s1",
    "humanoid_walk_assist50_fade05_3M_s2",
)


@dataclass
class Curve:
    """One cell's curve: per seed, the steps and the figure there."""

    column: str
    algo: str
    seeds: dict[str, tuple[list[float], list[float]]]
    what: str
    files: list[str]


def _validation(results: Results, column: str, algo: str, experiment: str) -> Curve | None:
    data = results.get(f"validation_{experiment}")
    if not data or not data.get("along"):
        return None
    seeds = {}
    for seed, along in sorted(data["along"].items(), key=lambda kv: int(kv[0])):
        steps = sorted((int(k), v) for k, v in along.items() if k != "final" and v is not None)
        seeds[seed] = ([float(s) for s, _ in steps], [float(v) for _, v in steps])
    return Curve(column, algo, seeds, f"validation, {data['episodes']} episodes", [f"validation_{experiment}"])


def _mobile(results: Results, algo: str) -> Curve | None:
    data = results.get("mobile_sil_variants")
    variant = MOBILE_VARIANTS.get(algo)
    runs = [r for r in (data or {}).get("runs", {}).values() if r.get("variant") == variant]
    if len(runs) < 2:
        return None
    seeds = {str(r["seed"]): ([float(s) for s in r["steps"]], [float(v) for v in r["test_success"]]) for r in runs}
    return Curve("mobilenav", algo, dict(sorted(seeds.items())), "held-out maps", ["mobile_sil_variants"])


def _walking(results: Results) -> Curve | None:
    seeds, files = {}, []
    for name in WALK_FILES:
        data = results.get(name)
        if data and data.get("curve"):
            seeds[str(data["seed"])] = (
                [float(p["step"]) for p in data["curve"]],
                [p["mean_speed"] for p in data["curve"]],
            )
            files.append(name)
    return Curve("humanoid_walk", "ppo", seeds, "validation speed", files) if len(seeds) > 1 else None


def collect(results: Results, matrix: dict) -> list[Curve]:
    """Every cell's curve over seeds that the result files hold, in the matrix's order."""
    out = []
    for column in matrix["aims"]:
        for algo in ALGOS:
            cell = matrix["cells"][f"{column}/{algo}"]
            curve = _validation(results, column, algo, cell["experiment"]) if cell.get("experiment") else None
            if curve is None and column == "mobilenav":
                curve = _mobile(results, algo)
            if curve is None and (column, algo) == ("humanoid_walk", "ppo"):
                curve = _walking(results)
            if curve is not None and len(curve.seeds) > 1:
                out.append(curve)
    return out


def common_grid(curve: Curve) -> tuple[np.ndarray, np.ndarray]:
    """The seeds on one grid of steps (the sparsest seed's, inside the range every seed covers), by linear
    interpolation: rows seeds, columns steps."""
    start = max(s[0] for s, _ in curve.seeds.values())
    end = min(s[-1] for s, _ in curve.seeds.values())
    sparsest = min(curve.seeds.values(), key=lambda sv: len(sv[0]))[0]
    grid = np.array([s for s in sparsest if start <= s <= end])
    return grid, np.array([np.interp(grid, s, v) for s, v in curve.seeds.values()])


def plot(curves: list[Curve], matrix: dict, path: Path) -> Path:
    """One panel per robot: each algorithm's mean over seeds, the band from the lowest to the highest seed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    columns = [c for c in matrix["aims"] if any(cv.column == c for cv in curves)]
    fig, axes = plt.subplots(1, len(columns), figsize=(3.4 * len(columns), 3.0), squeeze=False)
    for ax, column in zip(axes[0], columns, strict=True):
        aim = matrix["aims"][column]
        for curve in (cv for cv in curves if cv.column == column):
            grid, ys = common_grid(curve)
            color = f"C{ALGOS.index(curve.algo)}"
            ax.plot(grid, ys.mean(axis=0), color=color, lw=1.5, label=f"{ALGO_LABELS[curve.algo]} ({len(ys)} seeds)")
            ax.fill_between(grid, ys.min(axis=0), ys.max(axis=0), color=color, alpha=0.2, lw=0)
        ax.axhline(aim["aim"], color="0.3", ls="--", lw=0.8)
        ax.set_title(aim["label"].replace("\n", " "), fontsize=9)
        ax.set_xlabel("training steps", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 0))
        ax.legend(fontsize=6.5, loc="best")
    fig.suptitle("mean over training seeds, band from the lowest to the highest seed; dashed: the aim", fontsize=9)
    fig.tight_layout()
    return save(fig, path)


def save(fig: Any, path: Path, dpi: int = 72) -> Path:
    """A small PNG without the library's version in it (so a redraw with the same data changes nothing)."""
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi, metadata={"Software": None})
    plt.close(fig)
    return path


def table(curves: list[Curve], matrix: dict) -> Table:
    """Which curves the figure draws, over which seeds, measured how."""
    out = Table(["robot", "algorithm", "seeds", "figure along training"])
    for curve in curves:
        label = matrix["aims"][curve.column]["label"].replace("\n", " ")
        out.add([label, ALGO_LABELS[curve.algo], ", ".join(curve.seeds), curve.what], *curve.files, "matrix")
    return out
