"""Does a walking policy walk, or lean on the helping hand? Each policy along a run, with and without it.

The walking rows train with a helping hand (``AssistForce``: up to 50 N forward on the torso while the
robot is slower than its command, withdrawn by half of the run) and are tested without it. A policy
that walks keeps its speed when the hand is gone; one that lets the hand carry it slows down or
stands. This benchmark plays every policy kept along a training run (``seed<k>/snapshots/step<N>.pt``
and the final ``policy.pt``) deterministically at a 0.5 m/s command on validation seeds (5000 on;
the test seeds stay unseen), once without the hand (the matrix's test) and once with it at full
force (the start of training)::

    python benchmarks/walking_hand.py --cell humanoid:sac:walk \\
        --run runs/sweeps/matrix/humanoid_sac_walk-700000/seed0 --episodes 20 --out humanoid_sac_walk_hand

writes ``benchmarks/results/<out>.{json,png}``: per policy (by training step) the mean speed over
10 s and the seconds up, alone and with the hand.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from course_lib import experiments
from course_lib.agents import load_policy
from course_lib.analysis import measure_walking
from course_lib.analysis.every_robot import VALIDATION_SEED, measured_env
from course_lib.records import result_header, save_figure, write_result
from promote_on_validation import candidates  # the policies along a run, as the kept one is chosen from


def alone_and_with_hand(act, exp: experiments.Experiment, episodes: int, seed: int = VALIDATION_SEED) -> dict:
    """``act`` on ``episodes`` walking episodes from ``seed``, without the helping hand and with it
    (the row's own env at the start of its curriculum: the hand at full force)."""
    out = {}
    for label, env in (("alone", measured_env("humanoid_walk", exp)), ("with_hand", exp.make_env())):
        try:
            r = measure_walking(act, env, episodes=episodes, seed=seed)
        finally:
            env.close()
        out[label] = {"mean_speed": round(r["mean_speed"], 4), "mean_seconds": round(r["mean_seconds"], 2)}
    return out


def policies_of(run: Path) -> list[tuple[int | str, Path]]:
    """The policies kept along a run (by step), then its final one where it exists."""
    return [
        ("final" if step is None else step, path) for step, path in candidates(run, along=True).items() if path.exists()
    ]


def plot(result: dict, name: str) -> None:
    import matplotlib.pyplot as plt

    rows = [r for r in result["policies"] if isinstance(r["step"], int)]
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for label, style in (("alone", "o-"), ("with_hand", "s--")):
        ax.plot([r["step"] for r in rows], [r[label]["mean_speed"] for r in rows], style, label=label.replace("_", " "))
    ax.axhline(0.3, color="grey", lw=0.8, ls=":", label="aim (alone)")
    ax.set_xlabel("training step")
    ax.set_ylabel("mean speed over 10 s (m/s)")
    ax.set_title(f"{result['cell']}: {result['episodes']} validation episodes per point")
    ax.legend()
    fig.tight_layout()
    save_figure(fig, name)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cell", required=True, help="a walking row, robot:algo:walk")
    parser.add_argument("--run", required=True, help="a training seed's folder (snapshots/ and policy.pt inside)")
    parser.add_argument("--episodes", type=int, default=20, help="validation episodes per policy and setting")
    parser.add_argument("--out", required=True, help="result file name in benchmarks/results")
    args = parser.parse_args(argv)
    exp = experiments.get(*args.cell.split(":"))
    if exp.task != "walk":
        parser.error(f"{args.cell} is not a walking row")
    if args.episodes < 1:
        parser.error(f"--episodes must be positive, got {args.episodes}")
    policies = policies_of(Path(args.run))
    if not policies:
        parser.error(f"no snapshots/step*.pt or policy.pt in {args.run}")
    rows = []
    env = measured_env("humanoid_walk", exp)
    for step, path in policies:
        policy = load_policy(path, env)
        r = {"step": step, **alone_and_with_hand(policy, exp, args.episodes)}
        rows.append(r)
        print(
            f"{step}: alone {r['alone']['mean_speed']:.3f} m/s ({r['alone']['mean_seconds']:.1f} s up), "
            f"with the hand {r['with_hand']['mean_speed']:.3f} m/s ({r['with_hand']['mean_seconds']:.1f} s up)",
            flush=True,
        )
    env.close()
    header = result_header(
        "walking_hand",
        budget={"episodes": args.episodes},
        seeds=f"{VALIDATION_SEED}..{VALIDATION_SEED + args.episodes - 1}",
    )
    result = {
        **header,
        "cell": exp.name,
        "run": args.run,
        "command_m_s": 0.5,
        "episodes": args.episodes,
        "policies": rows,
    }
    write_result(args.out, result)
    plot(result, args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
