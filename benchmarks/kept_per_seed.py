"""Each training seed's kept policy on the held-out episodes: the mean and range over seeds.

``benchmarks/promote_on_validation.py --along`` scores every policy kept along each seed's training
on validation episodes and ships the best of all seeds. This script takes, from that result file
(``validation_<cell>.json``), the best policy of *each* seed by the same rule (on validation only:
where episodes must run full length, the share that did first, then the figure; ties: the latest
step), and measures each of them on the held-out episodes (seeds from 1000, the matrix's protocol,
``course_lib.analysis.every_robot.measure_cell``). The held-out figures choose nothing; they say how
well the recipe does over seeds once a policy is kept on validation, beside the final policies'
figures that ``matrix_train.py`` reports::

    python benchmarks/kept_per_seed.py --cell humanoid:sac:walk \\
        --sweep runs/sweeps/matrix/humanoid_sac_walk-700000 --episodes 100

A seed whose run folder is gone can still be measured when its kept policy is the shipped
checkpoint (the checkpoint's record names the same step). Writes
``benchmarks/results/kept_per_seed_<cell>.{json,png}``.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from course_lib import experiments
from course_lib.analysis.every_robot import EVAL_SEED, measure_cell
from course_lib.records import result_header, result_path, save_figure, write_result
from matrix import AIMS
from promote_on_validation import rank_key

ROOT = Path(__file__).resolve().parents[1]


def best_per_seed(validation: dict) -> dict[int, dict]:
    """Seed -> the step (an int, or "final") of its best policy on validation, and that figure."""
    if "along" not in validation:
        raise ValueError("the validation file scored the final policies only: run promote_on_validation.py --along")
    sign = -1.0 if validation["lower_is_better"] else 1.0
    fulls = validation.get("along_full_fractions", {})
    out = {}
    for seed, steps in validation["along"].items():

        def key(step: str, seed: str = seed, steps: dict = steps) -> tuple:
            full = fulls.get(seed, {}).get(step)
            return rank_key(steps[step], full, sign, int(seed), None if step == "final" else int(step))

        step = max(steps, key=key)
        out[int(seed)] = {
            "step": step if step == "final" else int(step),
            "validation_figure": steps[step],
            "validation_full_fraction": fulls.get(seed, {}).get(step),
        }
    return out


def policy_file(exp: experiments.Experiment, sweep_dir: Path, seed: int, step: int | str) -> Path:
    """Where seed ``seed``'s policy after ``step`` steps lies: its snapshot or final policy in the sweep, or,
    where the run folder is gone, the shipped checkpoint if that is the same policy (its record says so)."""
    trial = sweep_dir / f"seed{seed}"
    path = trial / (experiments.POLICY_FILE if step == "final" else f"{experiments.SNAPSHOT_DIR}/step{step}.pt")
    if path.exists():
        return path
    shipped = Path(exp.checkpoint)
    record_path = shipped.with_suffix(".json")
    record = json.loads(record_path.read_text()) if record_path.exists() else {}
    if record.get("kept_at_step") == step and record.get("seed") == seed:
        return shipped
    raise FileNotFoundError(
        f"{path} is missing, and the shipped checkpoint {shipped} is not seed {seed}'s policy after step {step}"
    )


def final_figures(exp: experiments.Experiment, sweep_dir: Path, metric: str) -> dict[str, float]:
    """The final policies' held-out figures of this sweep, as ``matrix_train.json`` holds them ({} where its
    cell for this experiment came from another sweep folder, or there is none)."""
    path = result_path("matrix_train")
    cell = json.loads(path.read_text()).get("cells", {}).get(exp.name, {}) if path.exists() else {}
    dirs = cell.get("sweep_dir")
    if set(dirs if isinstance(dirs, list) else [dirs]) != {str(sweep_dir)}:  # a gathered cell lists each seed's
        return {}
    rows = {str(r["seed"]): r.get(metric) for r in cell.get("per_seed", [])}
    return {k: float(v) for k, v in rows.items() if v is not None and math.isfinite(v)}


def shown_path(path: Path) -> str:
    """A path as the result file shows it: from the repository's root where it lies inside it."""
    try:
        return str(Path(path).resolve().relative_to(ROOT))
    except ValueError:
        return str(path)


def plot(result: dict, name: str) -> None:
    import matplotlib.pyplot as plt

    seeds = sorted(result["seeds_kept"], key=int)
    kept = [result["seeds_kept"][s]["held_out_figure"] for s in seeds]
    final = [result["final_held_out"].get(s) for s in seeds]
    x = np.arange(len(seeds))
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.bar(x - 0.2, kept, 0.4, label="kept on validation")
    ax.bar(x + 0.2, [np.nan if f is None else f for f in final], 0.4, color="grey", label="final policy")
    ax.axhline(result["aim"], color="k", lw=0.8, ls="--", label=f"aim {result['aim']:g}")
    ax.set_xticks(x, [f"seed {s}\n(step {result['seeds_kept'][s]['step']})" for s in seeds])
    ax.set_ylabel(result["metric"] + (f" ({result['unit'].strip()})" if result["unit"].strip() else ""))
    ax.set_title(f"{result['experiment']}: {result['episodes']} held-out episodes per policy")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, name)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cell", required=True, help="robot:algo[:task], e.g. humanoid:sac:walk")
    parser.add_argument("--sweep", required=True, type=Path, help="the cell's sweep folder (seed<k>/ inside)")
    parser.add_argument("--episodes", type=int, default=100, help="held-out episodes per policy (default 100)")
    args = parser.parse_args(argv)
    try:
        exp = experiments.get(*args.cell.split(":"))
        path = result_path(f"validation_{exp.name}")
        if not path.exists():
            raise FileNotFoundError(f"{path} does not exist: run promote_on_validation.py --along first")
        validation = json.loads(path.read_text())
        if validation["sweep_dir"] != str(args.sweep):
            raise ValueError(f"{path.name} scored {validation['sweep_dir']}, not {args.sweep}")
        chosen = best_per_seed(validation)
        files = {seed: policy_file(exp, args.sweep, seed, c["step"]) for seed, c in chosen.items()}
    except (ValueError, FileNotFoundError) as err:
        parser.error(str(err))
    column = validation["column"]
    aim = AIMS[column]
    for seed in tqdm(sorted(chosen), desc=f"{exp.name} kept policies, held out", unit="policy"):
        cell = measure_cell(column, exp, args.episodes, seed=EVAL_SEED, checkpoint=files[seed])
        chosen[seed].update(
            file=shown_path(files[seed]),
            held_out_figure=float(cell["figure"]),
            **{k: cell[k] for k in ("full_fraction", "walked", "mean_seconds") if k in cell},
        )
    figures = [c["held_out_figure"] for c in chosen.values()]
    mean = float(np.mean(figures))
    finals = final_figures(exp, args.sweep, aim.metric)
    result = {
        **result_header("kept_per_seed", seeds=sorted(chosen)),
        "experiment": exp.name,
        "column": column,
        "metric": aim.metric,
        "unit": aim.unit,
        "aim": aim.aim,
        "higher_is_better": aim.higher_is_better,
        "episodes": args.episodes,
        "eval_seed": EVAL_SEED,
        "validation_file": path.name,
        "sweep_dir": str(args.sweep),
        "seeds_kept": {str(k): v for k, v in sorted(chosen.items())},
        "mean": mean,
        "min": float(np.min(figures)),
        "max": float(np.max(figures)),
        # as the matrix judges seeds: where episodes must run full length (Stewart), every seed's must
        "mean_meets_aim": aim.met(
            mean, min((c["full_fraction"] for c in chosen.values() if "full_fraction" in c), default=None)
        ),
        "final_held_out": finals,
    }
    name = f"kept_per_seed_{exp.name}"
    write_result(name, result)
    plot(result, name)
    shown = " / ".join(f"{f:.3g}" for f in figures)
    print(f"{exp.name}: each seed's kept policy on {args.episodes} held-out episodes: {shown} (mean {mean:.3g})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
