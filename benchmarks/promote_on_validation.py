"""Choose a cell's shipped seed on validation episodes, then promote it.

``benchmarks/matrix_train.py`` trains a cell over seeds and scores each seed's final policy on
the held-out episodes (seeds from 1000). Which seed becomes the course's checkpoint is chosen here,
on **validation** episodes that the held-out figure never sees (seeds from 5000, by default): each
seed's final policy (``seed<k>/policy.pt`` in the cell's sweep folder) gets the matrix's figure for
its column (``course_lib.analysis.every_robot.measure_cell``: soft landings, the Stewart RMS error,
standing under the evaluation pushes, walking speed), the best one is promoted with
``experiments.promote`` (ties: the lowest seed), and its record says how it was chosen
(``selection``). The validation figures go to ``benchmarks/results/validation_<cell>.json``::

    python benchmarks/promote_on_validation.py --cell humanoid:ppo_sil:stand \\
        --sweep runs/sweeps/matrix/humanoid_ppo_sil_stand-400000 --episodes 20
    python benchmarks/promote_on_validation.py --cell underwater:ppo_sil --sweep ... --no-promote   # measure only
    python benchmarks/promote_on_validation.py --cell underwater:sac --sweep ... --along
    python benchmarks/promote_on_validation.py --cell underwater:sac --sweep ... --along --from-result  # promote
        # the choice an earlier --no-promote run wrote, without measuring again

``--along`` also scores the policies that ``matrix_train`` kept along each seed's training
(``seed<k>/snapshots/step<N>.pt``, one per periodic checkpoint): an off-policy agent's last
policy is often not its best. The best (seed, step) is kept (ties: the lowest seed, then the
latest step), copied to ``seed<k>/kept/`` with its record, and promoted; the result file has
every candidate's figure, and the final policies' beside them.

The mobile robot's episodes are scored on its held-out *maps* whatever their seed, so its
validation episodes run on validation maps instead
(``course_lib.experiments.mobilenav.validation_map_options``, as ``benchmarks/mobile_bounded.py``
chooses its kept policies): random-set maps that are neither test maps nor, but for a negligible
chance, training ones.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import shutil
from pathlib import Path

from tqdm.auto import tqdm

from course_lib import experiments
from course_lib.analysis.every_robot import VALIDATION_SEED, measure_cell
from course_lib.experiments.mobilenav import VALIDATION_MAPS
from course_lib.records import result_header, result_path, write_record, write_result
from matrix import AIMS  # the matrix's columns: which robot and task, which figure, which way is better


def column_of(exp: experiments.Experiment) -> str:
    """The matrix column a row is judged in (its robot and task, as ``matrix.AIMS`` has them)."""
    columns = [name for name, aim in AIMS.items() if (aim.robot, aim.task) == (exp.robot, exp.task)]
    if not columns:
        raise ValueError(f"{exp.name}: no column of the matrix judges {exp.robot} with task {exp.task!r}")
    return columns[0]


def validation_row(exp: experiments.Experiment) -> experiments.Experiment:
    """The row as its validation episodes run it: the mobile robot on its validation maps (its held-out
    figure is on the test maps whatever the episode seeds), every other robot as it is."""
    protocol = exp.evaluation
    if protocol.validation_options is not None and protocol.validation_options is not protocol.test_options:
        return dataclasses.replace(
            exp, protocol=dataclasses.replace(protocol, test_options=protocol.validation_options)
        )
    return exp


def candidates(trial_dir: Path, along: bool) -> dict[int | None, Path]:
    """A trial's policies to score, in training order: step -> file (step None, last: the final ``policy.pt``)."""
    found: dict[int | None, Path] = {}
    if along:
        snapshots = (trial_dir / experiments.SNAPSHOT_DIR).glob("step*.pt")
        steps = sorted(int(f.stem.removeprefix("step")) for f in snapshots if f.stem.removeprefix("step").isdigit())
        found = {s: trial_dir / experiments.SNAPSHOT_DIR / f"step{s}.pt" for s in steps}
    found[None] = trial_dir / experiments.POLICY_FILE
    return found


def rank_key(figure: float, full: float | None, sign: float, seed: int, step: int | None) -> tuple:
    """The order in which kept policies are ranked (the largest is kept): where episodes must run their full
    length (Stewart), the share that did comes first, then the figure (``sign`` -1 where lower is better);
    ties: the lowest seed, then the latest step (``None``, the final policy, counts as the latest)."""
    return (1.0 if full is None else full, sign * figure, -seed, math.inf if step is None else step)


def choose(
    exp: experiments.Experiment, sweep_dir: Path, episodes: int, seed: int = VALIDATION_SEED, along: bool = False
) -> dict:
    """Each trained seed's validation figure, and the seed kept (the best; ties: the lowest seed).
    ``along``: every policy kept along each seed's training too; the best (seed, step) is kept."""
    column = column_of(exp)
    validated = validation_row(exp)
    trials = sorted(
        (int(d.name.removeprefix("seed")), d)
        for d in Path(sweep_dir).glob("seed*")
        if d.name.removeprefix("seed").isdigit() and (d / experiments.POLICY_FILE).exists()
    )
    if not trials:
        raise FileNotFoundError(f"no seed*/{experiments.POLICY_FILE} in {sweep_dir}: train the cell first")

    def measure(path: Path) -> tuple[float, float | None]:
        cell = measure_cell(column, validated, episodes, seed=seed, checkpoint=path)
        return float(cell["figure"]), cell.get("full_fraction")

    todo = [(k, step, f) for k, d in trials for step, f in candidates(d, along).items()]
    measured: dict = {k: {} for k, _ in trials}
    for k, step, f in tqdm(todo, desc=f"{exp.name} on validation", unit="policy"):  # minutes a policy on a robot
        measured[k][step] = measure(f)
    scored = {k: {step: fig for step, (fig, _) in steps.items()} for k, steps in measured.items()}
    figures = {k: steps[None] for k, steps in scored.items()}  # the final policies'
    sign = 1.0 if AIMS[column].higher_is_better else -1.0

    def rank(ks: tuple) -> tuple:
        return rank_key(*measured[ks[0]][ks[1]], sign, *ks)

    kept_seed, kept_step = max(((k, s) for k, steps in scored.items() for s in steps), key=rank)
    out = {
        "experiment": exp.name,
        "column": column,
        "sweep_dir": str(sweep_dir),
        "validation_seed": seed,
        "episodes": episodes,
        "figures": figures,
        "kept_seed": kept_seed,
        "lower_is_better": not AIMS[column].higher_is_better,
    }
    if validated is not exp:
        out["validation_maps"] = f"random-set map {VALIDATION_MAPS} + i (experiments.mobilenav.validation_map_options)"
    fulls = {k: steps[None][1] for k, steps in measured.items()}
    if any(f is not None for f in fulls.values()):
        out["full_fractions"] = fulls  # the final policies' share of full-length episodes
    if along:
        out["along"] = {
            str(k): {("final" if s is None else str(s)): v for s, v in steps.items()} for k, steps in scored.items()
        }
        if "full_fractions" in out:
            out["along_full_fractions"] = {
                str(k): {("final" if s is None else str(s)): f for s, (_, f) in steps.items()}
                for k, steps in measured.items()
            }
        out["kept_step"] = "final" if kept_step is None else kept_step
        out["kept_figure"] = scored[kept_seed][kept_step]
        if "full_fractions" in out:
            out["kept_full_fraction"] = measured[kept_seed][kept_step][1]
    return out


def saved_choice(exp: experiments.Experiment, sweep_dir: Path, episodes: int, along: bool = False) -> dict:
    """The choice a finished measurement made (``validation_<cell>.json``), to promote it without measuring
    again (a mobile or Stewart cell with ``--along`` takes 15-30 min): it must be of this cell, sweep folder,
    number of episodes and kind (``along`` or not)."""
    path = result_path(f"validation_{exp.name}")
    if not path.exists():
        raise FileNotFoundError(f"{path} does not exist: measure first (without --from-result)")
    saved = json.loads(path.read_text())
    wanted = {"experiment": exp.name, "sweep_dir": str(sweep_dir), "episodes": episodes, "along": along}
    found = {**{k: saved.get(k) for k in ("experiment", "sweep_dir", "episodes")}, "along": "along" in saved}
    for key, value in wanted.items():
        if found[key] != value:
            raise ValueError(f"{path.name} holds {key} = {found[key]!r}, not {value!r}: measure again")
    header = set(result_header("promote_on_validation"))
    result = {k: v for k, v in saved.items() if k not in header}
    result["figures"] = {int(k): v for k, v in result["figures"].items()}  # JSON made the seeds strings
    if "full_fractions" in result:
        result["full_fractions"] = {int(k): v for k, v in result["full_fractions"].items()}
    return result


def keep(sweep_dir: Path, result: dict) -> Path:
    """The kept policy as a run folder of its own (``seed<k>/kept/``) for ``experiments.promote``."""
    trial = sweep_dir / f"seed{result['kept_seed']}"
    step = result.get("kept_step", "final")
    if step == "final":
        return trial
    kept = trial / "kept"
    kept.mkdir(exist_ok=True)
    shutil.copyfile(trial / experiments.SNAPSHOT_DIR / f"step{step}.pt", kept / experiments.POLICY_FILE)
    record = json.loads((trial / experiments.POLICY_FILE).with_suffix(".json").read_text())
    record.update(total_steps=int(step), kept_at_step=int(step), final_steps=record["total_steps"])
    write_record(kept / experiments.POLICY_FILE, record)
    return kept


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cell", required=True, help="robot:algo[:task], e.g. humanoid:ppo_sil:stand")
    parser.add_argument("--sweep", required=True, type=Path, help="the cell's sweep folder (seed<k>/ inside)")
    parser.add_argument("--episodes", type=int, default=20, help="validation episodes per seed (default 20)")
    parser.add_argument("--no-promote", action="store_true", help="measure and write the result file only")
    parser.add_argument(
        "--along", action="store_true", help="also score the policies kept along training (seed<k>/snapshots/)"
    )
    parser.add_argument(
        "--from-result",
        action="store_true",
        help="promote the choice in validation_<cell>.json (made by an earlier run with the same arguments) "
        "instead of measuring again",
    )
    args = parser.parse_args()
    try:
        exp = experiments.get(*args.cell.split(":"))
        if args.episodes < 1:
            raise ValueError(f"--episodes must be positive, got {args.episodes}")
        if args.from_result:
            result = saved_choice(exp, args.sweep, args.episodes, along=args.along)
        else:
            result = choose(exp, args.sweep, args.episodes, along=args.along)
    except (ValueError, FileNotFoundError) as err:
        parser.error(str(err))
    shown = " / ".join(f"{v:.3g}" for v in result["figures"].values())
    full = f", {result['kept_full_fraction']:.0%} full length" if "kept_full_fraction" in result else ""
    where = f", step {result['kept_step']} ({result['kept_figure']:.3g}{full})" if args.along else ""
    print(
        f"{exp.name}: validation figures of seeds {list(result['figures'])} (final policies): {shown}; "
        f"kept seed {result['kept_seed']}{where}"
    )
    if not args.from_result:  # a saved measurement keeps its file, and the date it was measured
        write_result(
            f"validation_{exp.name}",
            {**result_header("promote_on_validation", seeds=list(result["figures"])), **result},
        )
    if not args.no_promote:
        path = experiments.promote(exp, keep(args.sweep, result))
        record = json.loads(path.with_suffix(".json").read_text())
        record["notes"] = exp.notes
        # the episodes' seeds, and on the mobile robot the maps they ran on
        episodes = f"{args.episodes} episodes from seed {result['validation_seed']}" + (
            f" on {result['validation_maps']}" if "validation_maps" in result else ""
        )
        if args.along:
            what = (
                f"the policy with the best validation figure among every seed's policies kept along training and "
                f"its final one ({result['column']}, {episodes}; "
                f"where episodes must run full length, the share that did first; ties: the lowest seed, then the "
                f"latest step): seed {result['kept_seed']}, step "
                f"{result['kept_step']}, {result['kept_figure']:.3g}{full}; the final policies' figures, seeds "
                f"{list(result['figures'])}: {shown}"
            )
        else:
            what = (
                f"the final policy of the seed with the best validation figure ({result['column']}, {episodes}; "
                f"seeds {list(result['figures'])}: {shown}; ties: "
                f"the lowest seed), seed {result['kept_seed']}"
            )
        record["selection"] = f"benchmarks/promote_on_validation.py: {what}, of {args.sweep}"
        write_record(path, record)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
