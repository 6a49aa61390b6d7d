"""The robot x algorithm matrix on the results page and in the README, read from ``matrix.json``
and, where a cell was trained over five seeds, from its ``seeds5`` entry or its
``matrix_seeds_<cell>.json`` (``benchmarks/matrix_train.py``'s format: ``cells.<name>.kept``,
``.final``, ``.train_wall_clock_s``, ``.steps``)."""

from __future__ import annotations

from course_lib.report.tables import Results, Table, interval, minutes, num, values
from course_lib.viz.matrix import ALGO_LABELS, ALGOS

WALK_SECONDS = 10.0  # a walking episode's length: a robot up less long fell


def column_label(aim: dict) -> str:
    return aim["label"].replace("\n", " ")


def aim_text(aim: dict) -> str:
    sign = "≥" if aim["higher_is_better"] else "≤"
    return f"{sign} {aim['aim']:g}{aim['unit']}"


def figure_text(cell: dict, unit: str) -> str:
    """The shipped policy's figure with its unit, and what qualifies it (full-length share, time up)."""
    if "missing" in cell:
        return "not asked" if cell.get("not_asked") else "missing"
    text = f"{num(cell['figure'])}{unit}"
    if cell.get("full_fraction") is not None and cell["full_fraction"] < 1:
        text += f", {num(cell['full_fraction'])} of episodes full length"
    seconds = cell.get("measured", {}).get("mean_seconds")
    if seconds is not None and seconds < WALK_SECONDS - 0.05:
        text += f", up {num(seconds, 1)} s"  # distance over 10 s: a fall can reach it
    return text


def mean_text(value: float | None, aim: float) -> str:
    """A five-seed mean at two decimals, or three where two would round it onto its aim (0.946 against
    an aim of 0.95 reads "0.95" and looks met)."""
    text = num(value)
    if value is not None and value != aim and text == num(aim):
        return num(value, 3)
    return text


def met_text(met: bool | None) -> str:
    return "–" if met is None else ("yes" if met else "no")


def seeds5(results: Results, cell: dict) -> tuple[dict, list[str]] | None:
    """The cell over five training seeds: matrix.json's ``seeds5`` if it has one, else a finished
    ``matrix_seeds_<cell>.json``; with the files its numbers come from. None where neither exists."""
    if cell.get("seeds5"):
        entry = cell["seeds5"]
        return entry, ["matrix", entry["source"]] if entry.get("source") else ["matrix"]
    name = cell.get("experiment")
    data = results.get(f"matrix_seeds_{name}") if name else None
    trained = (data or {}).get("cells", {}).get(name)
    if not trained or not trained.get("kept"):
        return None
    entry = {k: trained.get(k) for k in ("kept", "final", "train_wall_clock_s", "steps")}
    return entry, [f"matrix_seeds_{name}"]


def cells(matrix: dict) -> list[tuple[str, str, dict]]:
    """The cells in a fixed order: by column (robot), then algorithm."""
    return [(column, algo, matrix["cells"][f"{column}/{algo}"]) for column in matrix["aims"] for algo in ALGOS]


def shipped_table(matrix: dict) -> Table:
    """Each cell's shipped checkpoint on held-out episodes, against its aim."""
    table = Table(["robot (figure)", "algorithm", "shipped policy", "episodes", "aim", "met", "steps", "wall-clock"])
    for column, algo, cell in cells(matrix):
        aim = matrix["aims"][column]
        missing = "missing" in cell
        table.add(
            [
                column_label(aim),
                ALGO_LABELS[algo],
                figure_text(cell, aim["unit"]),
                "–" if missing else str(cell["episodes"]),
                aim_text(aim),
                met_text(cell["met"]),
                "–" if missing else f"{cell['training_steps']:,}",
                "–" if missing else minutes(cell.get("wall_clock_s")),
            ],
            "matrix",
        )
    return table


def five_seed_table(results: Results, matrix: dict) -> Table:
    """The cells trained over five seeds: each seed's kept policy held out (mean, IQM, worst, 95% interval,
    aim met on the mean), the final policies' mean and each seed's training wall-clock."""
    table = Table(
        ["robot", "algorithm", "kept: per seed", "mean", "IQM", "worst", "95% interval", "met on mean"]
        + ["final: mean", "wall-clock per seed"]
    )
    for column, algo, cell in cells(matrix):
        found = seeds5(results, cell)
        if not found:
            continue
        entry, sources = found
        kept, final = entry["kept"], entry.get("final") or {}
        table.add(
            [
                column_label(matrix["aims"][column]),
                ALGO_LABELS[algo],
                values(kept["values"]),
                mean_text(kept["mean"], matrix["aims"][column]["aim"]),
                num(kept["iqm"]),
                num(kept["worst"]),
                interval(*kept["ci95"]),
                met_text(kept.get("met_on_mean")),
                num(final.get("mean")),
                " / ".join(minutes(s) for s in entry.get("train_wall_clock_s") or []) or "–",
            ],
            *sources,
        )
    return table


def earlier_seeds_table(results: Results, matrix: dict) -> Table:
    """The cells not (yet) trained over five seeds: the earlier seed runs matrix.json collects."""
    table = Table(["robot", "algorithm", "seeds", "per seed", "mean", "what"])
    for column, algo, cell in cells(matrix):
        runs = cell.get("seed_runs")
        if seeds5(results, cell) or not runs:
            continue
        table.add(
            [
                column_label(matrix["aims"][column]),
                ALGO_LABELS[algo],
                str(cell["training_seeds"]),
                values(runs["figures"]),
                num(runs["mean"]),
                runs["what"],
            ],
            "matrix",
            *[f.strip() for f in runs["file"].split(",")],
        )
    return table


def summary_table(matrix: dict) -> Table:
    """The counts of ``summary``: cells that meet their aim, standing and 2-D apart from walking."""
    table = Table(["cells", "asked", "met (shipped policy)", "missed", "with 3+ seeds", "met on the seeds' mean"])
    s = matrix["summary"]
    for label, group in (("four robots (the humanoid standing)", s), ("humanoid walking", s["walking"])):
        table.add(
            [
                label,
                str(group["cells"]),
                str(group["met"]),
                str(group["missed"]),
                str(group["with_3_seeds"]),
                str(group["met_over_3_seeds"]),
            ],
            "matrix",
        )
    return table


def small_table(results: Results, matrix: dict, root: str) -> Table:
    """The README's matrix: one row per algorithm, one column per robot; a cell's five-seed mean and
    95% interval where it has them, else its shipped policy's figure; ✓ where the aim is met."""
    columns = list(matrix["aims"])
    table = Table(["", *(f"{column_label(matrix['aims'][c])} {aim_text(matrix['aims'][c])}" for c in columns)])
    table.root = root
    for algo in ALGOS:
        row, sources = [ALGO_LABELS[algo]], {"matrix"}
        for column in columns:
            cell, unit = matrix["cells"][f"{column}/{algo}"], matrix["aims"][column]["unit"]
            found = seeds5(results, cell)
            if found:
                kept = found[0]["kept"]
                mark = " ✓" if kept.get("met_on_mean") else ""
                mean = mean_text(kept["mean"], matrix["aims"][column]["aim"])
                row.append(f"{mean}{unit} [{interval(*kept['ci95'])}]{mark}")
                sources.update(found[1])
            elif "missing" in cell:
                row.append("not asked" if cell.get("not_asked") else "missing")
            else:
                row.append(f"{num(cell['figure'])}{unit}{' ✓' if cell['met'] else ''}")
        table.add(row, *sorted(sources, key=lambda s: (s != "matrix", s)))
    return table
