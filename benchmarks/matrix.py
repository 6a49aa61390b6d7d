"""The robot x algorithm matrix : every cell's figure against its aim, in one file and one picture.

Rows: the five algorithms (DQN, PPO, PPO+SIL, SAC, TD3). Columns: the four robots, the
humanoid twice (standing under pushes, and walking). Each cell holds

- the figure of the cell's shipped checkpoint (``course_lib/checkpoints/<robot>_<algo>[_<task>].pt``)
  and its aim (the course's, :data:`AIMS`), met or not;
- the training steps, wall-clock and number of training seeds from the checkpoint's record
  and the result files (every shipped checkpoint is one seed; the course asks for 3 per cell,
  and ``training_seeds`` says where that is not done; where a benchmark trained the row over
  more seeds, ``seed_runs`` holds their figures);
- the figure that the robot's own benchmark reported (``reported``) and which file it came from.

Without ``--measure`` the figures are the ones the result files report (on their own
episode counts). With ``--measure`` each checkpoint is measured again here, on held-out
seeds from 1000 (the mobile robot: held-out test map ``i`` for episode ``i``), with the
deterministic policy, through ``course_lib.experiments.evaluate_checkpoint`` (the walking
column through ``course_lib.analysis.measure_walking``, the walking benchmark's test: a
0.5 m/s command, no helping hand)::

    python benchmarks/matrix.py                        # the result files' figures -> benchmarks/results/matrix.{json,png}
    python benchmarks/matrix.py --measure              # measured again, 100 episodes per cell
    python benchmarks/matrix.py --measure --episodes 20
    python benchmarks/matrix.py --measure --cells underwater/ppo_sil,humanoid_stand/ppo_sil   # only these, the
                                                       # other cells kept as matrix.json has them

Set ``COURSE_RESULTS_DIR`` to write somewhere else than the course's shipped results.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import numpy as np

import course_lib  # noqa: F401  (registers the environments)
from course_lib import experiments
from course_lib.analysis.every_robot import EVAL_SEED, measure_cell
from course_lib.records import SHIPPED_RESULTS_DIR, result_header, results_dir, save_figure, write_result
from course_lib.results import markdown_table
from course_lib.viz.matrix import ALGOS, matrix_rows, plot_matrix, plot_seed_matrix


@dataclasses.dataclass(frozen=True)
class Aim:
    """A column of the matrix: which robot (and task), the figure measured and the course's aim for it."""

    robot: str
    task: str | None
    label: str
    metric: str
    unit: str
    aim: float
    higher_is_better: bool
    text: str

    def met(self, figure: float | None, full_fraction: float | None = None) -> bool | None:
        if figure is None or not np.isfinite(figure):
            return None
        ok = figure >= self.aim if self.higher_is_better else figure <= self.aim
        return bool(ok and (full_fraction is None or full_fraction >= 1.0))

    def score(self, figure: float | None, full_fraction: float | None = None) -> float | None:
        """The figure against its aim, 1 at the aim and more above it: figure / aim (aim / figure
        where lower is better), times the share of full-length episodes where that counts."""
        if figure is None or not np.isfinite(figure):
            return None
        ratio = figure / self.aim if self.higher_is_better else self.aim / max(figure, 1e-9)
        return float(ratio * (1.0 if full_fraction is None else full_fraction))


AIMS = {
    "underwater": Aim(
        "underwater", None, "underwater\n(soft landings)", "success_rate", "", 0.95, True, "at least 95% soft landings"
    ),
    "mobilenav": Aim(
        "mobilenav",
        None,
        "mobile robot\n(held-out maps)",
        "success_rate",
        "",
        0.80,
        True,
        "at least 0.80 success on held-out maps",
    ),
    "stewart": Aim(
        "stewart",
        None,
        "Stewart\n(circle, RMS)",
        "rms_position_mm",
        " mm",
        5.0,
        False,
        "at most 5 mm RMS on the circle, every episode full length",
    ),
    "humanoid_stand": Aim(
        "humanoid",
        "stand",
        "humanoid stand\n(100 N pushes)",
        "survived",
        "",
        0.95,
        True,
        "at least 95% survive 10 s with 100 N pushes every 2 s",
    ),
    "humanoid_walk": Aim(
        "humanoid",
        "walk",
        "humanoid walk\n(0.5 m/s command)",
        "mean_speed",
        " m/s",
        0.3,
        True,
        "at least 0.3 m/s mean speed over 10 s",
    ),
}
# The mobile_bounded.py variants that are the registered mobile PPO rows (their env has the reverse cost); the
# first rows, without it, are mobile_seeds.json's.
MOBILE_ROW_VARIANTS = {"ppo": "ppo_norev", "ppo_sil": "ppo_sil_norev_early_mean_only"}
# Cells that the course does not ask for: a reason instead of a figure.
NOT_ASKED = {
    ("humanoid_walk", "dqn"): "no walking row for DQN: the course lets DQN miss on the humanoid (an "
    "18-joint action space discretised), and asks for no DQN walking row"
}


# -- what the result files report ---------------------------------------------------------
def _load(name: str) -> dict | None:
    """A result file: from ``$COURSE_RESULTS_DIR`` where a rerun wrote it there, else the shipped one."""
    for folder in (results_dir(), SHIPPED_RESULTS_DIR):
        if (folder / name).exists():
            return json.loads((folder / name).read_text())
    return None


def _record(exp) -> dict:
    path = exp.checkpoint.with_suffix(".json")
    return json.loads(path.read_text()) if path.exists() else {}


def reported(column: str, algo: str) -> dict | None:
    """The cell's figure as its benchmark's result file reports it: figure, episodes, file (None if none does)."""
    name = experiments.get(AIMS[column].robot, algo, AIMS[column].task).name
    if column == "underwater":
        row = (_load("underwater_agents.json") or {}).get("table", {}).get(name)
        if row:
            ev = row["deterministic"]["100"]
            return {"figure": ev["success_rate"], "episodes": ev["episodes"], "file": "underwater_agents.json"}
    elif column == "mobilenav":
        row = (_load("mobile_agents.json") or {}).get("table", {}).get(name)
        if row:
            return {"figure": row["test"]["success_rate"], "episodes": 100, "file": "mobile_agents.json"}
    elif column == "stewart":
        row = (_load("stewart_agents.json") or {}).get("rows", {}).get(algo)
        if row:
            circle = row["eval"]["circle"]
            return {
                "figure": circle["rms_position_mm"],
                "episodes": circle["episodes"],
                "full_fraction": circle["full_episodes"] / circle["episodes"],
                "file": "stewart_agents.json",
            }
    elif column == "humanoid_stand":
        if algo == "ppo" and _load("humanoid_agents.json"):
            ev = _load("humanoid_agents.json")["ppo"]
            return {"figure": ev["survived"], "episodes": ev["episodes"], "file": "humanoid_agents.json"}
        row = (_load("humanoid_matrix.json") or {}).get("rows", {}).get(algo)
        if row and "survived" in row:
            return {"figure": row["survived"], "episodes": row["episodes"], "file": "humanoid_matrix.json"}
    elif column == "humanoid_walk":
        row = (_load("humanoid_matrix.json") or {}).get("walking", {}).get(algo)
        if row and "mean_speed" in row:
            return {"figure": row["mean_speed"], "episodes": 10, "file": "humanoid_matrix.json"}
    return None


def kept_seed_runs(column: str, algo: str) -> dict | None:
    """Where ``benchmarks/kept_per_seed.py`` measured each training seed's own policy kept on validation:
    their held-out figures (``kept_per_seed_<cell>.json``). None where it did not."""
    name = experiments.get(AIMS[column].robot, algo, AIMS[column].task).name
    data = _load(f"kept_per_seed_{name}.json")
    if not data:
        return None
    kept = data["seeds_kept"]
    fulls = (
        {"full_fractions": [v["full_fraction"] for v in kept.values()]}
        if all(v.get("full_fraction") is not None for v in kept.values())
        else {}
    )  # Stewart: a seed whose policy dropped the platform fails the aim over seeds (_mean_meets)
    return {
        **fulls,
        "seeds": [int(k) for k in kept],
        "steps": [v["step"] for v in kept.values()],
        "figures": [v["held_out_figure"] for v in kept.values()],
        "file": f"kept_per_seed_{name}.json",
        "what": f"each seed's policy kept on validation episodes, {data['episodes']} held-out episodes per seed",
    }


def seed_runs(column: str, algo: str) -> dict | None:
    """Where a benchmark trained the row over several seeds: each seed's final figure (the
    shipped checkpoint is one of them). None where only one seed was trained."""
    name = experiments.get(AIMS[column].robot, algo, AIMS[column].task).name
    trained = (_load("matrix_train.json") or {}).get("cells", {}).get(name)  # the sweeps of matrix_train.py
    if trained and AIMS[column].metric in trained.get("held_out", {}) and len(trained["seeds"]) > 1:
        runs = {
            "seeds": trained["seeds"],
            "figures": trained["held_out"][AIMS[column].metric]["values"],
            "file": "matrix_train.json",
            "what": f"final policy after {trained['steps']} steps, {trained['episodes']} held-out episodes per seed",
        }
        if "full_fraction" in trained["held_out"]:  # Stewart: the share of full-length episodes counts too
            runs["full_fractions"] = trained["held_out"]["full_fraction"]["values"]
        return runs
    if column == "mobilenav" and algo in MOBILE_ROW_VARIANTS:  # the rows as registered now, over seeds
        variant = MOBILE_ROW_VARIANTS[algo]
        row = (_load("mobile_sil_variants.json") or {}).get("table", {}).get(variant)
        if row:
            return {
                "seeds": row["seeds"],
                "figures": row["final_test_success"],
                "file": "mobile_sil_variants.json",
                "what": f"final policy after {row['steps']} steps (mobile_bounded.py, variant {variant}), "
                "100 test maps",
            }
    if column == "humanoid_walk" and algo == "ppo":
        seeds, figures, files = [], [], []
        for suffix in ("", "_s1", "_s2"):
            name = f"humanoid_walk_assist50_fade05_3M{suffix}.json"
            data = _load(name)
            if data and data.get("final_test"):
                seeds.append(data["seed"])
                figures.append(float(np.mean([e["mean_speed"] for e in data["final_test"]["episodes"]])))
                files.append(name)
        if len(seeds) > 1:
            return {
                "seeds": seeds,
                "figures": figures,
                "file": ", ".join(files),
                "what": "mean speed of each seed's kept policy (chosen on validation seeds 2000-2002), "
                "10 test episodes from seed 1000",
            }
    return None


def five_seeds(column: str, algo: str) -> dict | None:
    """The cell trained over seeds 0-4 with each seed's own kept policy (``matrix_train.py --out
    matrix_seeds_<cell>.json``): each seed's ``best.pt`` on held-out episodes (mean, IQM, worst seed,
    95% bootstrap interval, the aims met on the mean and on every seed), its final policy beside it,
    and each seed's wall-clock. None where that file does not exist yet."""
    name = experiments.get(AIMS[column].robot, algo, AIMS[column].task).name
    data = _load(f"matrix_seeds_{name}.json")
    trained = (data or {}).get("cells", {}).get(name)
    if not trained or not trained.get("kept"):
        return None
    return {
        "kept": trained["kept"],
        "final": trained["final"],
        "seeds": trained["seeds"],
        "steps": trained["steps"],
        "kept_at_step": trained["kept_at_step"],
        "train_wall_clock_s": trained["train_wall_clock_s"],
        "episodes": trained["episodes"],
        "shipped": trained.get("shipped"),
        "source": f"matrix_seeds_{name}.json",
    }


# -- measuring again -----------------------------------------------------------------------
def measure(column: str, exp, episodes: int) -> dict:
    """The cell's checkpoint on held-out episodes from seed 1000, deterministic policy: the
    protocol the chapters' "on every robot" sections use too (``course_lib.analysis.every_robot``)."""
    return measure_cell(column, exp, episodes, seed=EVAL_SEED)


# -- the cells -----------------------------------------------------------------------------
def cell(column: str, algo: str, episodes: int | None) -> dict:
    """One cell: its figure (measured again when ``episodes`` is given, else as reported), aim, met, training."""
    aim = AIMS[column]
    out: dict = {
        "column": column,
        "robot": aim.robot,
        "task": aim.task,
        "algo": algo,
        "metric": aim.metric,
        "aim": aim.aim,
        "aim_text": aim.text,
        "higher_is_better": aim.higher_is_better,
    }
    if (column, algo) in NOT_ASKED:
        return {**out, "missing": NOT_ASKED[(column, algo)], "met": None, "not_asked": True}
    try:
        exp = experiments.get(aim.robot, algo, aim.task)
    except ValueError:
        return {
            **out,
            "missing": f"no experiment row {aim.robot}/{algo}/{aim.task} in course_lib.experiments",
            "met": None,
        }
    out["experiment"] = exp.name
    if not exp.checkpoint.exists():
        task = f" --task {aim.task}" if aim.task else ""
        return {
            **out,
            "missing": f"no checkpoint {exp.checkpoint.name}: train it with python -m course_lib train "
            f"--robot {aim.robot} --algo {algo}{task}",
            "met": None,
        }
    record = _record(exp)
    runs = seed_runs(column, algo)
    out.update(
        checkpoint=f"course_lib/checkpoints/{exp.checkpoint.name}",
        training_steps=record.get("total_steps"),
        wall_clock_s=record.get("wall_clock_s"),
        # the steps that wall-clock covers: a policy kept along training comes from a longer run
        run_steps=record.get("final_steps", record.get("total_steps")),
        training_seed=record.get("seed"),
        training_seeds=len(runs["seeds"]) if runs else 1,
        trained_on=record.get("date"),
        notes=exp.notes,
    )
    if runs:
        out["seed_runs"] = _with_spread(runs)
        out["seeds_note"] = (
            f"{len(runs['seeds'])} training seeds in {runs['file']}; the shipped checkpoint is "
            f"seed {record.get('seed')}'s"
        )
    else:
        out["seeds_note"] = "1 training seed (the course asks for at least 3): the spread over seeds is not measured"
    out["reported"] = reported(column, algo)
    source = measure(column, exp, episodes) if episodes else out["reported"]
    if source is None:
        return {**out, "missing": "no result file reports this cell; run with --measure", "met": None}
    out["figure"], out["full_fraction"] = source["figure"], source.get("full_fraction")
    out["figure_from"] = "measured here" if episodes else f"reported in {source['file']}"
    out["episodes"] = source["episodes"]
    if episodes:
        out["measured"] = source
    out["met"] = aim.met(out["figure"], out["full_fraction"])
    out["score"] = aim.score(out["figure"], out["full_fraction"])
    if runs:  # the shipped checkpoint is one seed; the aim over seeds is judged on their mean
        out["met_over_seeds"] = _mean_meets(out)
    seeds5 = five_seeds(column, algo)
    if seeds5:
        out["seeds5"] = seeds5
    kept = kept_seed_runs(column, algo)
    if kept:  # each seed's own kept policy rather than its final one
        out["kept_seed_runs"] = _with_spread(kept)
        out["met_over_kept_seeds"] = _mean_meets(out, "kept_seed_runs")
    return out


def build(episodes: int | None, only: set[str] | None = None, previous: dict | None = None) -> dict:
    """Every cell, or with ``only`` those cells (``column/algo``) and the rest as ``previous`` holds them."""
    cells = {}
    for algo in ALGOS:
        for column in AIMS:
            key = f"{column}/{algo}"
            if only is not None and key not in only:
                cells[key] = previous[key]
                continue
            c = cell(column, algo, episodes)
            cells[key] = c
            shown = "-" if c.get("figure") is None else f"{c['figure']:.3g}"
            print(f"{column:15s} {algo:8s} figure {shown:>7s}  met {c['met']}  {c.get('missing', '')}", flush=True)
    return cells


def _with_spread(runs: dict) -> dict:
    """Seed figures with their mean and range."""
    figures = runs["figures"]
    return {**runs, "mean": float(np.mean(figures)), "range": [float(min(figures)), float(max(figures))]}


def _mean_meets(cell: dict, runs_key: str = "seed_runs") -> bool:
    runs = cell.get(runs_key)
    if not runs:
        return False
    if any(f < 1.0 for f in runs.get("full_fractions", [])):  # a seed whose policy dropped the platform
        return False
    return runs["mean"] >= cell["aim"] if cell["higher_is_better"] else runs["mean"] <= cell["aim"]


def summary(cells: dict) -> dict:
    """Counts over the 20 cells of the four robots (the humanoid standing), and over the walking rows apart."""

    def count(group):
        return {
            "cells": len(group),
            "met": sum(c["met"] is True for c in group),
            "missed": sum(c["met"] is False for c in group),
            "missing": sum("missing" in c for c in group),
            "with_3_seeds": sum(c.get("training_seeds", 0) >= 3 for c in group),
            # of those, how many meet the aim with the mean over their seeds
            "met_over_3_seeds": sum(c.get("training_seeds", 0) >= 3 and _mean_meets(c) for c in group),
            # ... or with the mean of each seed's own policy kept on validation (kept_per_seed.py), where measured
            "met_over_3_seeds_kept": sum(
                c.get("training_seeds", 0) >= 3 and (_mean_meets(c) or _mean_meets(c, "kept_seed_runs")) for c in group
            ),
        }

    def count5(group):  # the five-seed protocol: each seed's best.pt held out
        done = [c["seeds5"]["kept"] for c in group if c.get("seeds5")]
        return {
            "cells": len(group),
            "with_5_seeds": sum(len(k["values"]) >= 5 for k in done),
            "met_on_mean": sum(k["met_on_mean"] is True for k in done),
            "met_every_seed": sum(k["met_every_seed"] is True for k in done),
            "met_both": sum(k["met_on_mean"] is True and k["met_every_seed"] is True for k in done),
        }

    asked = [c for c in cells.values() if not c.get("not_asked")]
    standing = [c for c in asked if c["column"] != "humanoid_walk"]
    walking = [c for c in asked if c["column"] == "humanoid_walk"]
    return {
        "five_seeds": {**count5(standing), "walking": count5(walking)},
        **count([c for c in asked if c["column"] != "humanoid_walk"]),
        "walking": count([c for c in asked if c["column"] == "humanoid_walk"]),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--measure", action="store_true", help="measure every checkpoint again (else: the result files)"
    )
    parser.add_argument("--episodes", type=int, default=100, help="held-out episodes per cell with --measure")
    parser.add_argument(
        "--cells",
        default=None,
        help="only these cells, comma-separated column/algo (e.g. underwater/ppo_sil); the others are kept "
        "as the existing matrix.json has them",
    )
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be at least 1, got {args.episodes}")
    only, previous = None, None
    if args.cells:
        only = {c.strip() for c in args.cells.split(",")}
        known = {f"{column}/{algo}" for algo in ALGOS for column in AIMS}
        if only - known:
            parser.error(f"unknown cells {sorted(only - known)}; a cell is column/algo, one of {sorted(known)}")
        previous = _load("matrix.json")
        if previous is None:
            parser.error("--cells needs an existing matrix.json to keep the other cells from; run without it first")
        previous = previous["cells"]
    import torch

    torch.set_num_threads(1)
    episodes = args.episodes if args.measure else None
    start = time.perf_counter()
    header = result_header(
        "matrix",
        budget={"measured": args.measure, "episodes": episodes, "policy": "deterministic", "first_seed": EVAL_SEED},
        seeds=f"{EVAL_SEED}..{EVAL_SEED + args.episodes - 1}" if args.measure else "as reported",
        torch_threads=1,
    )
    cells = build(episodes, only, previous)
    result = {
        **header,
        "aims": {k: dataclasses.asdict(a) for k, a in AIMS.items()},
        "protocol": {
            "underwater": "evaluate_checkpoint: success rate (soft landing on the flag)",
            "mobilenav": "evaluate_checkpoint: success rate, episode i on held-out test map i",
            "stewart": "evaluate_checkpoint: mean per-episode RMS position error on the circle (mm) "
            "and the share of full-length (1000-step) episodes",
            "humanoid_stand": "evaluate_checkpoint under EVAL_PUSHES (100 N, 0.1 s, every 2 s): share "
            "of 10 s episodes the robot is still up at the end",
            "humanoid_walk": "measure_walking: mean forward speed over 10 s at a 0.5 m/s command, no helping hand",
        },
        "cells": cells,
        "summary": summary(cells),
        "wall_s": round(time.perf_counter() - start, 1),
    }
    path = write_result("matrix", result)
    import matplotlib

    matplotlib.use("Agg")
    save_figure(plot_matrix(result), "matrix")
    if any(c.get("seeds5") for c in cells.values()):
        save_figure(plot_seed_matrix(result), "matrix_seeds")
    print(markdown_table(matrix_rows(result)))
    print(f"wrote {path} and {Path(path).with_suffix('.png')}: {result['summary']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
