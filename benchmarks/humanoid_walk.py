"""The humanoid learns to walk: PPO across the standing-to-walking curriculum.

Source: [sources: humanoid] (standing terms at 80% of the reward at
first, then the walking terms). Aim (issue #8): forward at 0.5 m/s or more for 10 s without
falling, trained within 2 hours on this 2-core machine.

A *variant* is the walking row (:func:`course_lib.experiments.humanoid.walk_row`) with one
reward setting changed; its curriculum (standing share 0.8 -> ``stand_weight_end``) spans
the whole budget, so a short probe runs the same curriculum faster. Every ``--eval-every``
steps the deterministic policy walks 3 test episodes at a 0.5 m/s command (held-out seeds
from 1000, :func:`measure_walking`): the learning curve across the curriculum. The result
file is rewritten after every evaluation, so an interrupted run keeps its curve.

    python benchmarks/humanoid_walk.py linear --steps 600000     # a probe -> results/humanoid_walk_linear_600k.json
    python benchmarks/humanoid_walk.py assist50_fade05 --steps 3000000             # the registered row's recipe
    python benchmarks/humanoid_walk.py assist50_fade05 --steps 3000000 --commands  # its kept policy at 0.3/0.5/0.8 m/s

The registered walking row (``WALK_*`` in ``course_lib/experiments/humanoid.py``, which ``assist50_fade05``
is) trains like every row, ``python -m course_lib train --robot humanoid --algo ppo --task walk``, which keeps
its best policy on validation episodes at every 100k steps (``best.pt``), and ships through ``python -m
course_lib promote``. The shipped ``humanoid_ppo_walk.pt`` was made by this script's ``--promote`` (since
removed) from ``humanoid_walk_assist50_fade05_3M.json``'s run: kept on 3 episodes from seed 2000 (see
``docs/history.md``).

Does a walking policy walk, or lean on the helping hand? The walking rows train with a helping hand
(``AssistForce``: up to 50 N forward on the torso while the robot is slower than its command, withdrawn
by half of the run) and are tested without it. A policy
that walks keeps its speed when the hand is gone; one that lets the hand carry it slows down or
stands. ``hand`` plays every policy kept along a training run (``seed<k>/snapshots/step<N>.pt``
and the final ``policy.pt``) deterministically at a 0.5 m/s command on validation seeds (5000 on;
the test seeds stay unseen), once without the hand (the matrix's test) and once with it at full
force (the start of training)::

    python benchmarks/humanoid_walk.py hand --cell humanoid:sac:walk \\
        --run runs/sweeps/matrix/humanoid_sac_walk-700000/seed0 --episodes 20 --out humanoid_sac_walk_hand

writes ``benchmarks/results/<out>.{json,png}``: per policy (by training step) the mean speed over
10 s and the seconds up, alone and with the hand.
(``hand`` was ``benchmarks/walking_hand.py`` until issue #36 folded it in here.)
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import torch

from course_lib import experiments
from course_lib.agents import load_policy
from course_lib.analysis import measure_walking
from course_lib.analysis.every_robot import VALIDATION_SEED as HAND_SEED  # the course's validation seeds
from course_lib.analysis.every_robot import measured_env
from course_lib.envs import humanoid_rewards as rw
from course_lib.experiments.humanoid import walk_row
from course_lib.records import load_average, result_header, result_path, save_figure, write_result
from promote_on_validation import candidates  # the policies along a run, as the kept one is chosen from

torch.set_num_threads(1)
VALIDATION_SEED, TEST_SEED = 2000, 1000  # the curve picks the kept policy on one set, the final test uses another

# Each variant: the reward settings (RewardConfig fields) and why.
LINEAR = dict(velocity_kernel="linear", velocity_sigma=1.0, forward_velocity=2.0, stand_weight_end=0.2)
# Each variant: the reward settings (RewardConfig fields), the AssistForce and GaitClock settings (or
# None), and why.
VARIANTS = {
    "gaussian": (
        dict(velocity_sigma=0.25, stand_weight_end=0.2),
        None,
        None,
        "the first walking reward: gaussian velocity kernel, sigma 0.25 m/s",
    ),
    "linear": (
        LINEAR,
        None,
        None,
        "linear (tent) velocity kernel of slope 1 per m/s, velocity scale 2 (57% of the walking group)",
    ),
    "assist50": (
        LINEAR,
        dict(force=50.0),
        None,
        "linear, plus a helping hand of at most 50 N, gone at 70% of training",
    ),
    "assist50_fade05": (
        LINEAR,
        dict(force=50.0, fade=0.5),
        None,
        "as assist50, with the hand gone at half of training instead of 70%",
    ),
    "assist50_fade05_end04": (
        dict(LINEAR, stand_weight_end=0.4),
        dict(force=50.0, fade=0.5),
        None,
        "as assist50_fade05, with the curriculum ending at a standing share of 0.4 (not 0.2)",
    ),
    "assist100": (
        LINEAR,
        dict(force=100.0),
        None,
        "linear, plus a helping hand of at most 100 N, gone at 70% of training",
    ),
    "clock": (
        LINEAR,
        None,
        dict(period_s=0.8, weight=0.5),
        "linear, plus a gait clock (period 0.8 s) and its swing/stance reward at weight 0.5",
    ),
    "clock_stand": (
        dict(LINEAR, stand_weight_start=0.5),
        None,
        dict(period_s=0.8, weight=0.5),
        "as clock, with the standing share starting at 0.5 instead of the source's 0.8",
    ),
    "reference": (
        LINEAR,
        None,
        dict(period_s=0.8, weight=0.3, reference=dict(lift=0.3, sweep=0.15)),
        "linear, plus a gait clock whose stepping gait plays under the policy (its action corrects it)",
    ),
    "assist_clock": (
        dict(LINEAR, stand_weight_start=0.5),
        dict(force=50.0),
        dict(period_s=0.8, weight=0.5),
        "clock_stand plus the 50 N helping hand of assist50",
    ),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("variant", choices=sorted(VARIANTS))
    parser.add_argument("--steps", type=int, default=None, help="training budget (default: the row's)")
    parser.add_argument("--eval-every", type=int, default=100_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--resume", action="store_true", help="continue the run's full checkpoint under runs/<label>/")
    parser.add_argument(
        "--commands",
        action="store_true",
        help="do not train: test this finished run's kept policy at several commanded speeds",
    )
    args = parser.parse_args()

    reward, assist, clock, why = VARIANTS[args.variant]
    steps = args.steps or experiments.get("humanoid", "ppo", "walk").total_steps
    exp = walk_row(reward, steps, task=f"walk_{args.variant}", assist=assist, clock=clock)
    # Every run keeps its files in runs/<label>/ (the last policy) and runs/<label>/kept/ (the kept one).
    budget = f"{steps // 1_000_000}M" if steps % 1_000_000 == 0 else f"{steps // 1000}k"
    label = f"humanoid_walk_{args.variant}_{budget}{'' if args.seed == 0 else f'_s{args.seed}'}"
    run_dir = experiments.runs_dir() / label
    checkpoint = run_dir / experiments.POLICY_FILE  # the last policy
    out = result_path(label)
    best_path = run_dir / "kept" / experiments.POLICY_FILE
    if args.commands:
        return test_commands(walk_row(reward, steps, assist={}, clock=clock).make_env(), out, best_path)

    test_env = walk_row(reward, steps, assist={}, clock=clock).make_env()  # the test walks alone: no helping hand
    start = time.perf_counter()
    result = dict(
        **result_header(
            "humanoid_walk",
            budget={"steps": steps, "eval_every": args.eval_every},
            seeds={"train": args.seed, "validation": VALIDATION_SEED, "test": TEST_SEED},
            torch_threads=1,
        ),
        variant=args.variant,
        why=why,
        reward=dataclasses.asdict(exp.env_kwargs["reward"]),
        assist=assist,
        clock=clock,
        steps=steps,
        seed=args.seed,
        eval_every=args.eval_every,
        curve_test=f"validation: deterministic policy, 3 episodes of 10 s at a 0.5 m/s command, seeds "
        f"{VALIDATION_SEED}-{VALIDATION_SEED + 2}; the best of these (walked, then mean speed) is kept",
        final_test_protocol=f"the kept policy and the last one, 10 held-out episodes, seeds {TEST_SEED}-{TEST_SEED + 9}",
        curve=[],
    )
    next_eval, best = [0], [None]
    if args.resume and out.exists():  # carry on the interrupted run's curve and its kept policy
        previous = json.loads(out.read_text())
        result.update(curve=previous["curve"], best=previous.get("best"))
        if result["best"]:
            v = result["best"]["validation"]
            best[0] = (v["walked"], v["mean_seconds"] >= 10.0, v["mean_speed"])

    def evaluate(agent) -> None:
        if agent.step < next_eval[0] and agent.step < steps:
            return
        next_eval[0] = agent.step + args.eval_every
        walk = measure_walking(agent.policy(), test_env, seed=VALIDATION_SEED)
        progress = min(1.0, agent.step / steps)
        result["curve"].append(
            dict(
                step=agent.step,
                wall_clock_s=time.perf_counter() - start,
                stand_weight=rw.curriculum_stand_weight(progress, exp.env_kwargs["reward"]),
                recent_return=float(agent.log.recent_return()) if len(agent.log) else None,
                mean_seconds=walk["mean_seconds"],
                mean_speed=walk["mean_speed"],
                walked=walk["walked"],
                episodes=walk["episodes"],
            )
        )
        result["machine"]["load_average_now"] = load_average()
        score = (walk["walked"], walk["mean_seconds"] >= 10.0, walk["mean_speed"])
        if best[0] is None or score > best[0]:  # keep the best policy seen on the validation seeds
            best[0] = score
            agent.save(best_path.with_name(experiments.RUN_FILE))
            experiments.export_policy(best_path.with_name(experiments.RUN_FILE), best_path)
            result["best"] = dict(step=agent.step, path=str(best_path), validation=walk)
        write_result(label, result, indent=2)
        print(
            f"step {agent.step}: up {walk['mean_seconds']:.1f} s, {walk['mean_speed']:.2f} m/s, "
            f"walked {walk['walked']:.2f}",
            flush=True,
        )

    _, record = experiments.train(
        exp,
        total_steps=steps,
        seed=args.seed,
        run_dir=run_dir,
        resume=args.resume,
        callback=evaluate,
        checkpoint_every=args.eval_every,
    )
    result.update(
        wall_clock_s=record["wall_clock_s"],
        checkpoint=str(checkpoint),
        final_test=measure_walking(load_policy(best_path, test_env), test_env, episodes=10, seed=TEST_SEED),
        last_policy_test=measure_walking(load_policy(checkpoint, test_env), test_env, episodes=10, seed=TEST_SEED),
    )
    write_result(label, result, indent=2)
    save_figure(plot(result), label, dpi=100)
    print(json.dumps({k: result["final_test"][k] for k in ("mean_seconds", "mean_speed", "walked")}))


def test_commands(env, out: Path, best_path: Path, commands=(0.3, 0.5, 0.8)) -> None:
    """The kept policy at the slowest, middle and fastest commands of training (0.3-0.8 m/s)."""
    result = json.loads(out.read_text())
    policy = load_policy(best_path, env)
    result["commands_test"] = {}
    for command in commands:
        walk = measure_walking(policy, env, episodes=10, seed=TEST_SEED, command=command)
        result["commands_test"][str(command)] = {k: walk[k] for k in ("mean_seconds", "mean_speed", "walked")}
        print(
            f"command {command} m/s: up {walk['mean_seconds']:.1f} s, {walk['mean_speed']:.2f} m/s, "
            f"walked {walk['walked']:.1f}"
        )
    write_result(out.stem, result, indent=2)


def plot(result: dict):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    curve = result["curve"]
    steps = [p["step"] for p in curve]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.6))
    ax1.plot(steps, [p["mean_speed"] for p in curve], "o-", label="mean speed over 10 s")
    ax1.axhline(0.5, color="k", ls=":", label="aim 0.5 m/s")
    ax1.set(xlabel="environment steps", ylabel="m/s", title=f"walking test ({result['variant']})")
    twin = ax1.twinx()
    twin.plot(steps, [p["stand_weight"] for p in curve], color="tab:gray", alpha=0.6)
    twin.set_ylabel("standing share of the reward", color="tab:gray")
    ax1.legend(loc="upper left", fontsize=8)
    ax2.plot(steps, [p["mean_seconds"] for p in curve], "o-", color="tab:green")
    ax2.set(xlabel="environment steps", ylabel="seconds up (of 10)", ylim=(0, 10.5), title="staying up")
    fig.tight_layout()
    return fig


# ``hand``: each policy along a run, alone and with the helping hand (the module docstring)
HAND_DOC = "does a walking policy walk, or lean on the helping hand? each policy along a run, with and without it"


def alone_and_with_hand(act, exp: experiments.Experiment, episodes: int, seed: int = HAND_SEED) -> dict:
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


def plot_hand(result: dict, name: str) -> None:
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


def hand(argv: list[str] | None = None) -> int:
    """``humanoid_walk.py hand``: each policy along a run, alone and with the helping hand (module docstring)."""
    parser = argparse.ArgumentParser(prog="humanoid_walk.py hand", description=HAND_DOC)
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
        "humanoid_walk_hand",
        budget={"episodes": args.episodes},
        seeds=f"{HAND_SEED}..{HAND_SEED + args.episodes - 1}",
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
    plot_hand(result, args.out)
    return 0


if __name__ == "__main__":
    if sys.argv[1:2] == ["hand"]:
        raise SystemExit(hand(sys.argv[2:]))
    main()
