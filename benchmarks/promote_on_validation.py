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

The mobile robot has validation *maps* of its own and its rows are chosen in
``benchmarks/mobile_bounded.py``; it is refused here.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from course_lib import experiments
from course_lib.analysis.every_robot import measure_cell
from course_lib.records import result_header, write_record, write_result
from matrix import AIMS  # the matrix's columns: which robot and task, which figure, which way is better

VALIDATION_SEED = 5000  # validation episode i from seed 5000 + i; the held-out ones start at 1000


def column_of(exp: experiments.Experiment) -> str:
    """The matrix column a row is judged in (its robot and task, as ``matrix.AIMS`` has them)."""
    if exp.robot == "mobilenav":
        raise ValueError(
            "the mobile robot's seeds are chosen on its validation maps by benchmarks/mobile_bounded.py, not here"
        )
    columns = [name for name, aim in AIMS.items() if (aim.robot, aim.task) == (exp.robot, exp.task)]
    if not columns:
        raise ValueError(f"{exp.name}: no column of the matrix judges {exp.robot} with task {exp.task!r}")
    return columns[0]


def choose(exp: experiments.Experiment, sweep_dir: Path, episodes: int, seed: int = VALIDATION_SEED) -> dict:
    """Each trained seed's validation figure, and the seed kept (the best; ties: the lowest seed)."""
    column = column_of(exp)
    trials = sorted(
        (int(d.name.removeprefix("seed")), d)
        for d in Path(sweep_dir).glob("seed*")
        if d.name.removeprefix("seed").isdigit() and (d / experiments.POLICY_FILE).exists()
    )
    if not trials:
        raise FileNotFoundError(f"no seed*/{experiments.POLICY_FILE} in {sweep_dir}: train the cell first")
    figures = {
        k: float(measure_cell(column, exp, episodes, seed=seed, checkpoint=d / experiments.POLICY_FILE)["figure"])
        for k, d in trials
    }
    sign = 1.0 if AIMS[column].higher_is_better else -1.0
    kept = max(figures, key=lambda k: (sign * figures[k], -k))
    return {
        "experiment": exp.name,
        "column": column,
        "sweep_dir": str(sweep_dir),
        "validation_seed": seed,
        "episodes": episodes,
        "figures": figures,
        "kept_seed": kept,
        "lower_is_better": not AIMS[column].higher_is_better,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cell", required=True, help="robot:algo[:task], e.g. humanoid:ppo_sil:stand")
    parser.add_argument("--sweep", required=True, type=Path, help="the cell's sweep folder (seed<k>/ inside)")
    parser.add_argument("--episodes", type=int, default=20, help="validation episodes per seed (default 20)")
    parser.add_argument("--no-promote", action="store_true", help="measure and write the result file only")
    args = parser.parse_args()
    try:
        exp = experiments.get(*args.cell.split(":"))
        if args.episodes < 1:
            raise ValueError(f"--episodes must be positive, got {args.episodes}")
        result = choose(exp, args.sweep, args.episodes)
    except (ValueError, FileNotFoundError) as err:
        parser.error(str(err))
    shown = " / ".join(f"{v:.3g}" for v in result["figures"].values())
    print(
        f"{exp.name}: validation figures of seeds {list(result['figures'])}: {shown}; kept seed {result['kept_seed']}"
    )
    write_result(
        f"validation_{exp.name}", {**result_header("promote_on_validation", seeds=list(result["figures"])), **result}
    )
    if not args.no_promote:
        kept_dir = args.sweep / f"seed{result['kept_seed']}"
        path = experiments.promote(exp, kept_dir)
        record = json.loads(path.with_suffix(".json").read_text())
        record["notes"] = exp.notes
        record["selection"] = (
            f"benchmarks/promote_on_validation.py: the final policy of the seed with the best validation figure "
            f"({result['column']}, {args.episodes} episodes from seed {result['validation_seed']}; seeds "
            f"{list(result['figures'])}: {shown}; ties: the lowest seed), seed {result['kept_seed']} of {args.sweep}"
        )
        write_record(path, record)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
