"""The robot x algorithm matrix, trained: chosen cells over seeds, each cell one sweep on Ray.

Each cell is a registered experiment (``course_lib/experiments/``), written ``robot:algo`` or
``robot:algo:task``. Its seeds train as one sweep (``course_lib.sweep``: in parallel on a local
Ray instance sized to the machine, or on a lab's cluster with ``--address``), each trial the very
``experiments.train`` run of ``python -m course_lib train``, in
``runs/sweeps/matrix/<cell>-<steps>/seed<k>/``. When a trial has trained, the sweep's metrics hook
evaluates its final policy (``policy.pt``) with the course's protocol,
``experiments.evaluate_checkpoint`` (deterministic policy, ``--episodes`` held-out episodes from
seed 1000, the cell's evaluation options, e.g. the mobile robot's held-out maps). A rerun skips
finished trials and resumes interrupted ones::

    python benchmarks/matrix_train.py --cells underwater:ppo,mobilenav:dqn --seeds 0-2 --steps 200000
    python benchmarks/matrix_train.py --cells humanoid:ppo:stand --seeds 0-4      # the cell's own budget
    python benchmarks/matrix_train.py --cells underwater:td3 --checkpoint-every 5000  # more snapshots to keep from

writes ``benchmarks/results/matrix_train.{json,png}`` (``--out`` names another file); cells
already in the file and not named again are kept. Per cell (key ``<robot>_<algo>[_<task>]``, the
experiment's name): ``seeds``, ``steps``, ``wall_clock_s`` (the whole sweep: its trials' span where a rerun only gathers them) and
``train_wall_clock_s`` (each seed's training), ``checkpoint_every`` (the interval of the snapshots kept, for
``promote_on_validation.py --along``), ``per_seed`` (each seed's held-out figures) and
``held_out``: for ``mean_return`` and, where the env reports success, ``success_rate``, the
values over seeds with their ``mean``, ``std`` (n - 1) and ``ci95`` (95 % t-interval of the
mean). ``benchmarks/matrix.py``, which collects the matrix from the result files, can read this
file.
"""

from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path

import numpy as np

from course_lib import experiments, seed_stats, sweep
from course_lib.experiments.protocol import measure
from course_lib.records import result_header, result_path, save_figure, write_record, write_result

# the figures kept per seed (NaN: none)
HELD_OUT = ("mean_return", "success_rate", "survived", "mean_speed", "rms_position_mm", "full_fraction", "upright")


def parse_cells(text: str) -> list[experiments.Experiment]:
    """``"underwater:ppo,humanoid:ppo:stand"`` -> the registered experiments (ValueError names the known ones)."""
    cells = []
    for part in text.split(","):
        names = part.strip().split(":")
        if len(names) not in (2, 3) or not all(names):
            raise ValueError(f"bad cell {part!r}: write robot:algo or robot:algo:task, e.g. underwater:ppo")
        cells.append(experiments.get(*names))
    return cells


class HeldOut:
    """Sweep hook: keep the policy at every periodic checkpoint (``snapshots/step<N>.pt``), and judge a
    trial's two policies on held-out episodes by the row's protocol (``experiments.protocol.measure``):
    its kept policy (``best.pt``, the best on validation episodes during training: the seed's figure)
    as ``kept_<figure>``, and its final one (``policy.pt``) as ``held_out_<figure>``."""

    def __init__(self, exp: experiments.Experiment, episodes: int):
        self.exp, self.episodes = exp, episodes

    def callback(self, agent, trial, run_dir):
        experiments.snapshot_policy(agent, run_dir)

    def metrics(self, agent, trial, run_dir):
        exp = sweep.apply(self.exp, trial["settings"])
        out = figures(exp, measure(exp, Path(run_dir) / experiments.POLICY_FILE, self.episodes), "held_out")
        best = Path(run_dir) / experiments.BEST_FILE
        if best.exists():
            out.update(figures(exp, measure(exp, best, self.episodes), "kept"))
            out["kept_at_step"] = json.loads(best.with_suffix(".json").read_text())["kept_at_step"]
        return out


def figures(exp: experiments.Experiment, measured: dict, prefix: str) -> dict:
    """One measurement's figures under the names of HELD_OUT (NaN where the row's protocol has none)."""
    out = {f"{prefix}_{k}": math.nan for k in HELD_OUT}
    out[f"{prefix}_{exp.evaluation.figure}"] = float(measured["figure"])
    for key in ("mean_return", "full_fraction", "upright"):
        if key in measured:
            out[f"{prefix}_{key}"] = float(measured[key])
    return out


def over_seeds(exp: experiments.Experiment, finished: list[dict], prefix: str) -> dict | None:
    """The row's figure over the seeds (mean, IQM, worst, 95% bootstrap interval), with the aims of its
    protocol met or not on the mean and on every seed; None where a seed lacks it."""
    protocol = exp.evaluation
    rows = []
    for t in finished:
        r = t["record"]
        row = {"figure": r.get(f"{prefix}_{protocol.figure}", math.nan)}
        for key in ("full_fraction", "upright"):
            if math.isfinite(r.get(f"{prefix}_{key}", math.nan)):
                row[key] = r[f"{prefix}_{key}"]
        rows.append(row)
    if not rows or not all(math.isfinite(row["figure"]) for row in rows):
        return None
    out = seed_stats.over_seeds([row["figure"] for row in rows], protocol.higher_is_better)
    mean = {"figure": out["mean"]}
    for key in ("full_fraction", "upright"):
        if all(key in row for row in rows):
            out[key] = [row[key] for row in rows]
            mean[key] = float(np.mean(out[key]))
    out["met_on_mean"] = protocol.met(mean, over="mean")
    out["met_every_seed"] = all(protocol.met(row, over="seed") for row in rows) if protocol.seed_aim else None
    return out


def train_cell(
    exp,
    seeds: list[int],
    steps: int,
    episodes: int,
    address: str | None,
    use_ray: bool | None = None,
    checkpoint_every: int | None = None,
) -> dict:
    """One cell's seeds as one sweep, and its entry in the result file."""
    result = sweep.run(
        exp,
        seeds,
        steps=steps,
        checkpoint_every=checkpoint_every,
        name=f"{exp.name}-{steps}",
        root=experiments.runs_dir() / "sweeps" / "matrix",
        hooks=HeldOut(exp, episodes),
        address=address,
        use_ray=use_ray,
        metric="held_out_mean_return",
    )
    finished = sorted(
        (t for t in result["trials"] if t["status"] == "finished" and t["seed"] in seeds), key=lambda t: t["seed"]
    )
    failed = [t["name"] for t in result["trials"] if t["status"] != "finished"]
    if failed:
        print(f"{exp.name}: trials {failed} did not finish; run the same command again to resume them")
    held_out = {}
    for key in HELD_OUT:
        values = [t["record"].get(f"held_out_{key}", math.nan) for t in finished]
        if values and all(math.isfinite(v) for v in values):  # success_rate is NaN where the env has no success
            held_out[key] = statistics(values)
    return {
        "experiment": exp.name,
        "robot": exp.robot,
        "algo": exp.algo,
        "task": exp.task,
        "seeds": [t["seed"] for t in finished],
        "steps": steps,
        "trained_steps": [t["record"]["total_steps"] for t in finished],
        # the snapshots a kept policy is chosen from
        "checkpoint_every": checkpoint_every or exp.checkpoint_every or experiments.default_checkpoint_every(steps),
        "episodes": episodes,
        "eval": "experiments.evaluate_checkpoint: deterministic policy, held-out seeds "
        "from 1000, the cell's eval options; returns in the units of the cell's env "
        "with its wrappers (a ScaleReward wrapper scales them)",
        "wrappers": finished[0]["record"]["wrappers"] if finished else None,
        # a re-gather of trials trained earlier (or by other processes) counts their span, not its own seconds
        "wall_clock_s": max(result["wall_clock_s"], result.get("trials_span_s", 0.0)),
        "train_wall_clock_s": [round(t["record"]["wall_clock_s"], 1) for t in finished],
        "per_seed": [
            {
                "seed": t["seed"],
                **{k: t["record"].get(f"held_out_{k}", math.nan) for k in HELD_OUT},
                "kept": {k: t["record"].get(f"kept_{k}", math.nan) for k in HELD_OUT},
            }
            for t in finished
        ],
        "held_out": held_out,
        # the row's figure over seeds, each seed's kept policy (best.pt: its seed's figure) and its final one
        "figure": exp.evaluation.figure,
        "aim": {"mean": exp.evaluation.aim, "every_seed": exp.evaluation.seed_aim, "text": exp.evaluation.text},
        "kept": over_seeds(exp, finished, "kept"),
        "final": over_seeds(exp, finished, "held_out"),
        "kept_at_step": [t["record"].get("kept_at_step") for t in finished],
        "failed": failed,
        "scheduler": result["scheduler"],
        "cpus_per_trial": result["cpus_per_trial"],
        "sweep_dir": os.path.relpath(result["sweep_dir"]),
        "machine_at_start": result["machine_at_start"],
        "machine_at_end": result["machine_at_end"],
        "notes": exp.notes,
    }


def promote_median(exp: experiments.Experiment, cell: dict) -> dict:
    """Ship the median seed's kept policy as the cell's checkpoint: what the chapters show is then what a
    student's run should give, not the luckiest seed's. The seeds are ordered by their kept policy's
    validation figure (``best.json``, the protocol's rank; the held-out figures choose nothing), and the
    middle one (the lower middle for an even count) is promoted with ``experiments.promote``."""
    protocol = exp.evaluation
    kept = []
    for seed in cell["seeds"]:
        folder = Path(cell["sweep_dir"]) / f"seed{seed}"
        record = json.loads((folder / experiments.BEST_FILE).with_suffix(".json").read_text())
        kept.append((protocol.rank(record["validation"]), seed, folder, record))
    kept.sort(key=lambda k: (k[0], -k[1]))  # worst first; ties: the higher seed first
    _, seed, folder, record = kept[(len(kept) - 1) // 2]
    target = experiments.promote(exp, folder, policy=experiments.BEST_FILE)
    selection = {
        "rule": f"the median of {len(kept)} seeds by their kept policy's validation {protocol.figure}",
        "seed": seed,
        "kept_at_step": record["kept_at_step"],
        "validation_figure": record["validation"]["figure"],
        "validation_by_seed": {str(k[1]): k[3]["validation"]["figure"] for k in sorted(kept, key=lambda k: k[1])},
        "result_file": f"benchmarks/results/{cell['result_file']}",
    }
    shipped = json.loads(target.with_suffix(".json").read_text())
    write_record(target, {**shipped, "selection": selection})
    return selection


def statistics(values: list[float]) -> dict:
    """Mean, standard deviation (n - 1) and 95 % t-interval over seeds, as the sweep gives them."""
    stats = sweep.summarise(
        [
            {"group": "g", "seed": i, "settings": {}, "status": "finished", "record": {"v": v}}
            for i, v in enumerate(values)
        ]
    )
    return stats["g"]["metrics"]["v"]


def plot(out: dict, path: Path) -> None:
    """One panel per cell: each seed's held-out return (dots), the mean and its 95 % interval."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cells = [c for c in out["cells"].values() if "mean_return" in c["held_out"]]
    if not cells:
        return
    fig, axes = plt.subplots(1, len(cells), figsize=(2.6 * len(cells) + 1, 3.4), squeeze=False)
    for ax, cell in zip(axes[0], cells, strict=True):
        m = cell["held_out"]["mean_return"]
        ax.scatter(np.zeros(len(m["values"])), m["values"], color="C0", alpha=0.6, label="seeds")
        ax.errorbar(
            0,
            m["mean"],
            yerr=[[m["mean"] - m["ci95"][0]], [m["ci95"][1] - m["mean"]]],
            fmt="o",
            color="C1",
            ms=8,
            capsize=6,
            label="mean, 95% interval",
        )
        success = cell["held_out"].get("success_rate")
        lo, hi = success["ci95"] if success else (0, 0)
        shown = f"\nsuccess {success['mean']:.2f} [{lo:.2f}, {hi:.2f}]" if success else ""
        ax.set(
            xticks=[],
            title=f"{cell['experiment']}\n{cell['steps']} steps, {len(cell['seeds'])} seeds{shown}",
            ylabel="held-out mean return",
        )
        ax.title.set_fontsize(9)
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path.stem, dpi=100)
    plt.close(fig)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cells", required=True, help="robot:algo[:task] cells, comma-separated")
    parser.add_argument("--seeds", default="0-2", help="a range 0-4 or a list 0,2,7 (default 0-2)")
    parser.add_argument("--steps", type=int, default=None, help="training steps per trial (default: each cell's)")
    parser.add_argument("--episodes", type=int, default=20, help="held-out evaluation episodes per trial (default 20)")
    parser.add_argument(
        "--checkpoint-every",
        type=int,
        default=None,
        help="steps between checkpoints, each kept as a snapshot to choose from on validation (default: a tenth)",
    )
    parser.add_argument("--address", default=None, help="a Ray cluster: auto or ray://HOST:10001 (default: local)")
    parser.add_argument(
        "--no-ray",
        action="store_true",
        help="run the trials here, one after another (what a failed Ray start suggests)",
    )
    parser.add_argument("--out", default="matrix_train.json", help="result file name in benchmarks/results")
    parser.add_argument(
        "--promote-median",
        action="store_true",
        help="make the median seed's best.pt (by its validation figure) the cell's shipped checkpoint",
    )
    args = parser.parse_args()
    try:
        cells, seeds = parse_cells(args.cells), sweep.parse_seeds(args.seeds)
        if args.steps is not None and args.steps < 1 or args.episodes < 1:
            raise ValueError(f"--steps and --episodes must be positive, got {args.steps} and {args.episodes}")
        if args.checkpoint_every is not None and args.checkpoint_every < 1:
            raise ValueError(f"--checkpoint-every must be positive, got {args.checkpoint_every}")
    except ValueError as err:  # SweepError is a ValueError too
        parser.error(str(err))
    path = result_path(args.out)
    out = json.loads(path.read_text()) if path.exists() else {}
    out.update(
        {
            "benchmark": "benchmarks/matrix_train.py",
            "what": "robot x algorithm cells trained over seeds "
            "through course_lib.sweep, each trial's final policy evaluated on held-out episodes",
        }
    )
    out.setdefault("cells", {})
    for exp in cells:
        steps = args.steps or exp.total_steps
        print(f"{exp.name}: seeds {seeds}, {steps} steps each", flush=True)
        try:
            out["cells"][exp.name] = cell = train_cell(
                exp,
                seeds,
                steps,
                args.episodes,
                args.address,
                use_ray=False if args.no_ray else None,
                checkpoint_every=args.checkpoint_every,
            )
        except sweep.SweepError as err:
            print(f"matrix_train: {exp.name}: {err}")
            return 2
        cell["result_file"] = path.name
        if args.promote_median and cell["kept"] and not cell["failed"]:
            cell["shipped"] = promote_median(exp, cell)
            print(f"{exp.name}: shipped seed {cell['shipped']['seed']}'s kept policy (the median on validation)")
        header = result_header("matrix_train", seeds=seeds)
        out["date"], out["machine"] = header["date"], header["machine"]
        write_result(path.stem, out)
        plot(out, path)
        for key, m in cell["held_out"].items():
            print(
                f"{exp.name}: held-out {key} {m['mean']:.3g} +- {m['std']:.3g} (95% [{m['ci95'][0]:.3g}, "
                f"{m['ci95'][1]:.3g}], seeds {cell['seeds']}); sweep {cell['wall_clock_s']:.0f} s",
                flush=True,
            )
        for which in ("kept", "final"):
            if cell[which]:
                k = cell[which]
                print(
                    f"{exp.name}: {which} policies' {cell['figure']}: mean {k['mean']:.3g}, IQM {k['iqm']:.3g}, "
                    f"worst {k['worst']:.3g}, 95% [{k['ci95'][0]:.3g}, {k['ci95'][1]:.3g}]; aim met on the mean: "
                    f"{k['met_on_mean']}, every seed: {k['met_every_seed']}",
                    flush=True,
                )
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
