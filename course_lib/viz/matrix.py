"""The robot x algorithm matrix as a heat map and a table, drawn from its result file alone.

``benchmarks/matrix.py`` writes ``benchmarks/results/matrix.json``; chapter 11 and the
benchmark draw it with the same two functions::

    from course_lib.results import load_result
    from course_lib.viz.matrix import plot_matrix, matrix_rows
    result = load_result("matrix")
    plot_matrix(result)

Colour is the figure against its aim (``cell["score"]``: 1 at the aim): red to yellow below
it, green at or above it, grey where a cell has no checkpoint.
"""

from __future__ import annotations

from typing import Any

import numpy as np

ALGOS = ("dqn", "ppo", "ppo_sil", "sac", "td3")
ALGO_LABELS = {"dqn": "DQN", "ppo": "PPO", "ppo_sil": "PPO+SIL", "sac": "SAC", "td3": "TD3"}
SCORE_CAP = 2.0  # scores above twice the aim are drawn as twice the aim
WALK_SECONDS = 10.0  # a walking episode's length (measure_walking): a robot up that long never fell


def _duration(seconds: float | None) -> str:
    if seconds is None:
        return "?"
    return f"{seconds / 60:.0f} min" if seconds < 5400 else f"{seconds / 3600:.1f} h"


def figure_text(cell: dict, unit: str) -> str:
    """The cell's figure with its unit (a share as a percentage), or why it has none."""
    if "missing" in cell:
        return "not asked" if cell.get("not_asked") else "missing"
    text = f"{cell['figure']:.2f}{unit}" if unit else f"{cell['figure']:.0%}"
    if cell.get("full_fraction") is not None and cell["full_fraction"] < 1:
        text += f", {cell['full_fraction']:.0%} full"
    # walking's figure is distance over the whole 10 s, so a fast start and a fall can reach it: say how long it stood
    seconds = cell.get("measured", {}).get("mean_seconds")
    if seconds is not None and seconds < WALK_SECONDS - 0.05:
        text += f", up {seconds:.1f} s"
    return text


def cell_text(cell: dict, unit: str) -> str:
    """What a square of the heat map says: figure, training steps and wall-clock, training seeds."""
    text = figure_text(cell, unit)
    if "missing" in cell:
        return text
    return f"{text}\n{steps_text(cell, 1e3, 'k')} steps, {_duration(cell['wall_clock_s'])}\nseeds: {cell['training_seeds']}"


def run_steps(cell: dict) -> int:
    """The steps of the run whose wall-clock the cell gives: more than the policy's own where it was kept along
    a longer run."""
    return cell.get("run_steps", cell["training_steps"])


def steps_text(cell: dict, scale: float = 1, suffix: str = "") -> str:
    """The policy's training steps, and the run's where it was kept along a longer run (whose wall-clock the cell
    gives)."""
    kept, run = cell["training_steps"], run_steps(cell)
    text = f"{kept / scale:,.0f}{suffix}"
    return text if run == kept else f"{text} of {run / scale:,.0f}{suffix}"


def aim_label(aim: dict) -> str:
    sign = ">=" if aim["higher_is_better"] else "<="
    return f"{sign} {aim['aim']:g}{aim['unit']}" if aim["unit"] else f"{sign} {aim['aim']:.0%}"


def _colormap():
    """Red to yellow for 0..1 (below the aim), greens for 1..SCORE_CAP (met)."""
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    base = plt.get_cmap("RdYlGn")
    below, above = base(np.linspace(0.0, 0.45, 128)), base(np.linspace(0.7, 1.0, 128))
    cmap = ListedColormap(np.vstack([below, above]))
    cmap.set_bad("#dddddd")
    return cmap


def score_grid(result: dict) -> np.ndarray:
    """The cells' scores, rows algorithms and columns the result's aims (NaN where missing)."""
    columns = list(result["aims"])
    grid = np.full((len(ALGOS), len(columns)), np.nan)
    for i, algo in enumerate(ALGOS):
        for j, column in enumerate(columns):
            score = result["cells"][f"{column}/{algo}"].get("score")
            grid[i, j] = np.nan if score is None else min(score, SCORE_CAP)
    return grid


def plot_matrix(result: dict, ax: Any = None) -> Any:
    """The heat map of ``result`` (the dict of ``matrix.json``). Returns the figure."""
    import matplotlib.pyplot as plt
    from matplotlib.colors import TwoSlopeNorm

    columns, aims = list(result["aims"]), result["aims"]
    if ax is None:
        fig, ax = plt.subplots(figsize=(12, 7.5))
    else:
        fig = ax.figure
    image = ax.imshow(
        np.ma.masked_invalid(score_grid(result)),
        cmap=_colormap(),
        norm=TwoSlopeNorm(vmin=0, vcenter=1, vmax=SCORE_CAP),
        aspect="auto",
    )
    for i, algo in enumerate(ALGOS):
        for j, column in enumerate(columns):
            cell = result["cells"][f"{column}/{algo}"]
            ax.text(
                j,
                i,
                cell_text(cell, aims[column]["unit"]),
                ha="center",
                va="center",
                fontsize=8.5,
                fontweight="bold" if cell["met"] else "normal",
            )
    ax.set_xticks(range(len(columns)), [f"{aims[c]['label']}\naim {aim_label(aims[c])}" for c in columns], fontsize=9)
    ax.set_yticks(range(len(ALGOS)), [ALGO_LABELS[a] for a in ALGOS])
    bar = fig.colorbar(image, ax=ax, fraction=0.03)
    bar.set_label("figure against its aim (1 = aim; Stewart: x share of full-length episodes)")
    budget, s = result["budget"], result["summary"]
    how = (
        f"measured: {budget['episodes']} held-out episodes per cell, deterministic policy"
        if budget["measured"]
        else "as the result files report them"
    )
    ax.set_title(
        f"The robot x algorithm matrix: {s['met']} of {s['cells']} cells meet their aim ({s['missing']} "
        f"missing; {s['with_3_seeds']} with 3+ training seeds, {s.get('met_over_3_seeds', 0)} of them met on the "
        f"seeds' mean); walking {s['walking']['met']} of "
        f"{s['walking']['cells']}\n({how}; bold = aim met; wall-clock on a shared 2-core machine)",
        fontsize=10,
    )
    fig.tight_layout()
    return fig


def plot_seed_matrix(result: dict) -> Any:
    """Every cell as its training seeds: one panel per column (robot), the algorithms along x; each
    seed's kept policy held out (dots), the mean with its 95% bootstrap interval (bar), the final
    policies' mean (cross) and the aim (dashed line). Cells not yet trained over seeds are left empty."""
    import matplotlib.pyplot as plt

    columns = list(result["aims"])
    fig, axes = plt.subplots(1, len(columns), figsize=(3.1 * len(columns), 3.4), squeeze=False)
    for ax, column in zip(axes[0], columns, strict=True):
        aim = result["aims"][column]
        scale = 100.0 if not aim["unit"] else 1.0  # shares in percent
        for x, algo in enumerate(ALGOS):
            seeds5 = result["cells"].get(f"{column}/{algo}", {}).get("seeds5")
            if not seeds5:
                continue
            kept, final = seeds5["kept"], seeds5["final"]
            values = np.asarray(kept["values"]) * scale
            ax.scatter(x + np.linspace(-0.15, 0.15, len(values)), values, s=14, color="C0", alpha=0.7, zorder=3)
            lo, hi = (np.asarray(kept["ci95"]) * scale).tolist()
            ax.errorbar(
                x,
                kept["mean"] * scale,
                yerr=[[kept["mean"] * scale - lo], [hi - kept["mean"] * scale]],
                fmt="o",
                color="C1",
                ms=6,
                capsize=5,
                zorder=4,
            )
            if final:
                ax.scatter([x + 0.3], [final["mean"] * scale], marker="x", color="0.4", zorder=4)
        ax.axhline(aim["aim"] * scale, color="C2", ls="--", lw=1)
        ax.set_xticks(range(len(ALGOS)), [ALGO_LABELS[a] for a in ALGOS], fontsize=8)
        ax.set_xlim(-0.6, len(ALGOS) - 0.4)
        ax.set_title(aim["label"].replace("\n", " "), fontsize=9)
        ax.set_ylabel(f"{aim['metric']}{' (%)' if not aim['unit'] else ' (' + aim['unit'].strip() + ')'}", fontsize=8)
    fig.suptitle(
        "each seed's kept policy held out (dots), mean and 95% interval (bar), final policies' mean (x), aim (dashed)",
        fontsize=9,
    )
    fig.tight_layout()
    return fig


def _seed_text(cell: dict) -> str:
    runs = cell.get("seed_runs")
    if not runs:
        return "-"
    lo, hi = runs["range"]
    return f"{runs['mean']:.3g} ({lo:.3g}-{hi:.3g})"


def matrix_rows(result: dict) -> list[dict]:
    """One row per cell (figure, aim, met, seeds, steps, wall-clock), for ``course_lib.results.show_table``."""
    rows = []
    for cell in result["cells"].values():
        aim = result["aims"][cell["column"]]
        missing = "missing" in cell
        rows.append(
            {
                "robot": cell["column"],
                "algorithm": ALGO_LABELS[cell["algo"]],
                "figure": cell["missing"] if missing else figure_text(cell, aim["unit"]),
                "aim": aim_label(aim),
                "met": "-" if cell["met"] is None else ("yes" if cell["met"] else "no"),
                "seeds": cell.get("training_seeds", "-"),
                "mean over seeds (range)": _seed_text(cell),
                "steps": "-" if missing else steps_text(cell),
                "wall-clock": "-" if missing else _duration(cell["wall_clock_s"]),
            }
        )
    return rows
