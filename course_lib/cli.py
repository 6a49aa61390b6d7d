"""Command line: ``python -m course_lib <command>``.

- ``demo``: a short, visible piece of the course for a machine without a browser.
- ``release``: regenerate the student release ``exercises/`` from ``solutions/`` (nbgrader).
- ``list``: the robot x algorithm experiments that can be trained.
- ``train --robot R --algo A [--task T] [--out DIR]``: train one experiment into ``runs/<name>/``
  (or ``DIR``), with a progress bar and periodic checkpoints (``--resume`` continues an
  interrupted run). The course's shipped checkpoints are never touched.
- ``promote --robot R --algo A [--task T] [--run-dir DIR]``: make a finished run the course's
  checkpoint (``course_lib/checkpoints/``), saying what it replaces.
- ``evaluate --robot R --algo A [--task T]``: evaluate its checkpoint with the course's protocol.
- ``report``: regenerate ``docs/results.md``, its figures and the README's matrix from ``benchmarks/results/``.

An unknown robot, algorithm or task is a one-line error naming the known ones (exit code 2).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def demo(args: argparse.Namespace) -> int:
    """Value iteration on the GridWorld, then the 2-D robots: printed and drawn to PNGs (course_lib/demo.py)."""
    from course_lib import demo as course_demo

    return course_demo.run(args.out, gamma=args.gamma, skip_robots=args.skip_robots)


def release(args: argparse.Namespace) -> int:
    from course_lib.grading import generate_release

    for name in generate_release(Path(args.root), args.assignment or None):
        print(f"released {name} -> {Path(args.root) / 'exercises' / name}")
    return 0


def list_experiments(args: argparse.Namespace) -> int:
    """The robots, the algorithms and the rows of the matrix, read from the registries."""
    from course_lib import experiments
    from course_lib.agents import registry
    from course_lib.envs import ROBOTS

    print("robots (course_lib.envs.ROBOTS):")
    for robot, env_ids in ROBOTS.items():
        print(f"  {robot:10s} {', '.join(env_ids)}")
    print("algorithms (course_lib.agents.registry):")
    for name, entry in registry.ALGORITHMS.items():
        print(f"  {name:10s} {entry.description}")
    print("experiments (robot, algorithm, task, env, budget; 'checkpoint' when the course ships one):")
    for robot in ROBOTS:
        for exp in (e for e in experiments.all_experiments() if e.robot == robot):
            mark = "checkpoint" if exp.checkpoint.exists() else "-"
            print(
                f"  {exp.robot:10s} {exp.algo:8s} {exp.task or '':13s} {exp.env_id:36s} {exp.total_steps:>10,d} steps"
                f"  {mark}"
            )
    return 0


class UsageError(Exception):
    """A command line that names something that does not exist: printed on one line, exit code 2."""


def _experiment(args):
    """The experiment the command line names, or a UsageError naming the known robots, algorithms or tasks."""
    from course_lib import experiments
    from course_lib.agents import registry

    rows = experiments.all_experiments()
    robots = sorted({e.robot for e in rows})
    if args.robot not in robots:
        raise UsageError(f"unknown robot {args.robot!r}; known robots: {', '.join(robots)}")
    if args.algo not in registry.ALGORITHMS:  # any registered algorithm trains on any robot (a default row)
        raise UsageError(f"unknown algorithm {args.algo!r}; known: {', '.join(registry.names())}")
    tuned = [e for e in rows if e.robot == args.robot and e.algo == args.algo]
    tasks = sorted({(e.task or "") for e in (tuned or [e for e in rows if e.robot == args.robot])})
    if (args.task or "") not in tasks:
        known = ", ".join(repr(t) if t else "none (leave out --task)" for t in tasks)
        raise UsageError(f"unknown task {args.task!r} for {args.robot} {args.algo}; known tasks: {known}")
    return experiments.get(args.robot, args.algo, args.task)


def train(args: argparse.Namespace) -> int:
    from course_lib import experiments

    exp = _experiment(args)
    _, record = experiments.train(
        exp, total_steps=args.steps, seed=args.seed, run_dir=args.out, resume=args.resume, keep_best=not args.no_best
    )
    folder = Path(args.out) if args.out else exp.run_dir
    if "best" in record:
        b = record["best"]
        print(
            f"kept {folder / experiments.BEST_FILE}: the policy after {b['kept_at_step']:,} steps, "
            f"{exp.evaluation.figure} {b['figure']:.3g} on {b['episodes']} validation episodes (seeds {b['seeds']})"
        )
    extra = (
        ""
        if record["total_steps"] == record["requested_steps"]
        else f" (asked for {record['requested_steps']:,}; the last rollout is always finished)"
    )
    print(
        f"trained {exp.name} for {record['total_steps']:,} steps{extra} in {record['wall_clock_s']:.0f} s; "
        f"saved {folder / experiments.POLICY_FILE} (policy), {folder / experiments.RUN_FILE} (resumable) and "
        f"{folder / 'policy.json'} (record). The course's checkpoint is unchanged; to replace it: "
        f"python -m course_lib promote --robot {exp.robot} --algo {exp.algo}"
        + (f" --task {exp.task}" if exp.task else "")
        + (f" --run-dir {folder}" if args.out else "")
    )
    return 0


def promote(args: argparse.Namespace) -> int:
    from course_lib import experiments

    exp = _experiment(args)
    target = experiments.promote(
        exp, args.run_dir, policy=experiments.POLICY_FILE if args.final else experiments.BEST_FILE
    )
    print(f"promoted to {target}")
    return 0


def evaluate_cmd(args: argparse.Namespace) -> int:
    from course_lib import experiments
    from course_lib.experiments.protocol import measure

    exp = _experiment(args)
    result = experiments.evaluate_checkpoint(exp, args.checkpoint, episodes=args.episodes, seed=args.seed)
    print(result)
    # the row's own figure, by its protocol: what the matrix and the chapters report for this cell
    protocol = exp.evaluation
    figure = measure(exp, args.checkpoint or exp.checkpoint, args.episodes, seed=args.seed)
    extra = ", ".join(f"{k} {figure[k]:.2f}" for k in ("full_fraction", "upright") if k in figure)
    met = protocol.met(figure, over="seed")
    print(
        f"{exp.name}: {protocol.figure} {figure['figure']:.3g}{protocol.unit}"
        + (f" ({extra})" if extra else "")
        + f" on {args.episodes} episodes from seed {args.seed}"
        + (
            ""
            if met is None
            else f"; one seed's aim, {'>=' if protocol.higher_is_better else '<='} {protocol.seed_aim:g}"
            f"{protocol.unit}{' and every episode full length' if protocol.full_length else ''}: "
            + ("met" if met else "not met")
        )
    )
    return 0


def sweep_cmd(args: argparse.Namespace) -> int:
    from course_lib import sweep

    return sweep.main(args, _experiment(args))


def report_cmd(args: argparse.Namespace) -> int:
    """docs/results.md, docs/figures/ and the README's matrix block, from the result files (course_lib/report/)."""
    from course_lib import report

    for path in report.write(Path(args.root), figures=not args.no_figures):
        print(f"wrote {path}")
    return 0


def _experiment_args(p) -> None:
    """--robot, --algo and --task, their help read from the registries (course_lib.envs.ROBOTS and
    course_lib.agents.registry); ``list`` shows which robot x algorithm x task rows exist."""
    from course_lib.agents import registry
    from course_lib.envs import ROBOTS

    p.add_argument("--robot", required=True, help="one of: " + ", ".join(ROBOTS))
    p.add_argument("--algo", required=True, help="one of: " + ", ".join(registry.names()))
    p.add_argument(
        "--task",
        default=None,
        help="the row's variant, if it has one (e.g. humanoid stand or walk); python -m course_lib list shows them",
    )


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} is not positive")
    return value


def _seed(text: str) -> int:
    from course_lib.seeds import check_seed

    try:
        return check_seed(int(text))
    except ValueError as err:
        raise argparse.ArgumentTypeError(
            str(err) if text.lstrip("-").isdigit() else f"{text!r} is not a whole number"
        ) from err


def grade_cmd(args: argparse.Namespace) -> int:
    from course_lib import grading

    rows = grading.grade_class(Path(args.root), args.assignment, args.student)
    for row in rows:
        why = "; ".join(row["reasons"]) or "ok"
        print(f"{row['student']}\t{row['score']:g}/{row['max_score']:g}\t{row['seconds']:.1f} s\t{why}")
    print(
        f"{len(rows)} submissions graded; report: {Path(args.root) / 'grading_reports' / (args.assignment + '.json')}"
    )
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m course_lib", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("demo", help="a short headless run of the course, written to PNG files")
    p.add_argument("--out", default="outputs/demo", help="folder for the pictures (default: outputs/demo)")
    p.add_argument("--gamma", type=float, default=0.95, help="discount factor (default 0.95)")
    p.add_argument("--skip-robots", action="store_true", help="only the GridWorld part")
    p.set_defaults(func=demo)
    p = sub.add_parser("release", help="regenerate exercises/ from solutions/ with nbgrader")
    p.add_argument("assignment", nargs="*", help="assignment ids (default: all under solutions/)")
    p.add_argument("--root", default=".", help="course root holding nbgrader_config.py (default: .)")
    p.set_defaults(func=release)
    p = sub.add_parser("list", help="the experiments that can be trained")
    p.set_defaults(func=list_experiments)
    p = sub.add_parser("train", help="train one robot x algorithm experiment into runs/")
    _experiment_args(p)
    p.add_argument(
        "--out",
        default=None,
        help="the run's folder (default: runs/<robot>_<algo>[_<task>], or under $COURSE_RUNS_DIR)",
    )
    p.add_argument("--steps", type=_positive_int, default=None, help="training budget (default: the experiment's)")
    p.add_argument("--seed", type=_seed, default=None, help="seed, 0 <= seed < 2**32 (default: the experiment's)")
    p.add_argument("--resume", action="store_true", help="continue the run in its folder if it has a run.pt")
    p.add_argument(
        "--no-best",
        action="store_true",
        help="do not judge the policy on validation episodes at each checkpoint nor keep the best as best.pt",
    )
    p.set_defaults(func=train)
    p = sub.add_parser("promote", help="make a finished run the course's shipped checkpoint")
    _experiment_args(p)
    p.add_argument("--run-dir", default=None, help="the run's folder (default: runs/<robot>_<algo>[_<task>])")
    p.add_argument(
        "--final", action="store_true", help="promote the run's final policy.pt instead of best.pt (kept on validation)"
    )
    p.set_defaults(func=promote)
    p = sub.add_parser("evaluate", help="evaluate a trained experiment's checkpoint")
    _experiment_args(p)
    p.add_argument(
        "--checkpoint",
        default=None,
        help="policy file to evaluate (default: the course's checkpoint; a run's is runs/<name>/policy.pt)",
    )
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--seed", type=int, default=1000, help="first evaluation seed (default 1000, unseen in training)")
    p.set_defaults(func=evaluate_cmd)
    p = sub.add_parser("sweep", help="train one experiment over seeds x settings, the trials in parallel on Ray")
    _experiment_args(p)
    p.add_argument("--seeds", default="0", help="seeds: a range 0-4 or a list 0,2,7 (default 0)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=V1,V2",
        help="a config field and the values to try (repeat for a grid; nested: sil.updates_per_rollout=10; "
        "an env setting: env.tau=0.1,0.3)",
    )
    p.add_argument("--steps", type=int, default=None, help="training budget per trial (default: the experiment's)")
    p.add_argument("--checkpoint-every", type=int, default=None, help="steps between checkpoints (default: a tenth)")
    p.add_argument("--name", default=None, help="the sweep's name and folder under --root (default: the experiment's)")
    p.add_argument(
        "--root", default=None, help="where sweeps keep their trials (default: runs/sweeps, or $COURSE_RUNS_DIR/sweeps)"
    )
    p.add_argument("--out", default=None, help="also write the result file here (default: <root>/<name>/sweep.json)")
    p.add_argument(
        "--address",
        default=None,
        help="a Ray cluster: auto (on its head node) or ray://HOST:10001 "
        "(default: a local instance sized to this machine)",
    )
    p.add_argument("--cpus-per-trial", type=int, default=1, help="CPUs (and torch threads) per trial (default 1)")
    p.add_argument("--no-ray", action="store_true", help="run the trials one after another in this process")
    p.add_argument("--metric", default="final_recent_return", help="the record field the progress view ranks by")
    p.set_defaults(func=sweep_cmd)
    p = sub.add_parser("report", help="regenerate docs/results.md and the README's matrix from the result files")
    p.add_argument(
        "--root", default=str(Path(__file__).resolve().parents[1]), help="the course's root (default: this clone)"
    )
    p.add_argument("--no-figures", action="store_true", help="write the page only, not docs/figures/*.png")
    p.set_defaults(func=report_cmd)
    p = sub.add_parser(
        "grade", help="autograde every submission of an assignment (nbgrader, sandboxed; docs/teaching.md)"
    )
    p.add_argument("assignment", help="the assignment id, e.g. 01_mdp")
    p.add_argument("--student", action="append", default=None, help="only this student (repeatable)")
    p.add_argument("--root", default=".", help="course root holding nbgrader_config.py (default: .)")
    p.set_defaults(func=grade_cmd)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except UsageError as err:
        print(f"{parser.prog} {args.command}: error: {err}", file=sys.stderr)
        return 2
    except FileNotFoundError as err:  # a checkpoint or run that is not there yet; the message says how to make it
        print(f"{parser.prog} {args.command}: error: {err}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
