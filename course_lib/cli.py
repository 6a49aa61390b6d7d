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

An unknown robot, algorithm or task is a one-line error naming the known ones (exit code 2).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path


def demo(args) -> int:
    """Value iteration on the GridWorld, then the underwater robot landing: printed and drawn to PNGs."""
    import matplotlib

    matplotlib.use("Agg")
    import gymnasium as gym
    import matplotlib.pyplot as plt

    import course_lib  # noqa: F401  (registers the environments)
    from course_lib.tabular import value_iteration
    from course_lib.viz.value_maps import plot_convergence, plot_value_map

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    env = gym.make("course_lib/GridWorld-v0").unwrapped
    print(f"GridWorld: {env.n_states} states, {env.n_actions} actions, slip {env.config.slip}, gamma {args.gamma}")
    print(env.render_text(), "\n")
    result = value_iteration(env.P, env.R, gamma=args.gamma, progress=True)
    print(f"\nValue iteration converged in {result.iterations} sweeps.\nValues:")
    print(_format_grid(env.to_grid(result.V)))
    print("\nGreedy policy:")
    print(env.render_text(result.policy))

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    plot_value_map(env, result.V, result.policy, ax=axes[0], title=f"V* and greedy policy (gamma={args.gamma})")
    plot_convergence(result.deltas, ax=axes[1])
    fig.tight_layout()
    path = out / "gridworld_value_iteration.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f"\nWrote {path.resolve()}")
    if not args.skip_robots:
        _demo_underwater(out)
        _demo_agents(out)
    return 0


def _demo_agents(out: Path) -> None:
    """The 2-D robots' learned agents: the underwater PPO's learning curve and one landing as a
    GIF (trained briefly when no checkpoint is there), and the mobile robot's paths on held-out
    maps, PPO and PPO+SIL beside the potential field."""
    from course_lib.experiments import mobile, underwater

    print("\nUnderwater PPO: learning curve and one landing")
    result = underwater.demo(out, "ppo")
    print(f"  {result['policy']} policy: {'soft landing' if result['success'] else 'no soft landing'}")
    print("Mobile robot on held-out maps: APF, PPO and PPO+SIL")
    result = mobile.demo(out)
    for name, outcome in result["outcomes"].items():
        print(f"  {name}: {outcome}")
    for name in ["underwater_ppo_curve.png", "underwater_ppo.gif", *result["files"]]:
        print(f"Wrote {(out / name).resolve()}")


def _demo_underwater(out: Path) -> None:
    """The underwater robot: one landing by the scripted controller (and by the pretrained PPO
    policy when its checkpoint is there), drawn as a strip of frames, then a short evaluation."""
    import gymnasium as gym
    import matplotlib.pyplot as plt

    from course_lib.controllers.underwater_scripted import UnderwaterScriptedController
    from course_lib.evaluate import evaluate
    from course_lib.experiments import CHECKPOINT_DIR

    env_id = "course_lib/Underwater-v0"
    pilots = {"scripted controller": UnderwaterScriptedController()}
    checkpoint = CHECKPOINT_DIR / "underwater_ppo.pt"
    if checkpoint.exists():
        from course_lib.agents import load_policy

        pilots["PPO (pretrained checkpoint)"] = load_policy(checkpoint, env_id)
    print("\nUnderwater robot: land softly on the flag (seed 0)")
    fig, axes = plt.subplots(len(pilots), 6, figsize=(15, 2.3 * len(pilots)), squeeze=False)
    for row, (name, pilot) in enumerate(pilots.items()):
        env = gym.make(env_id, render_mode="rgb_array")
        obs, info = env.reset(seed=0)
        frames, done, total = [env.render()], False, 0.0
        while not done:
            obs, reward, terminated, truncated, info = env.step(pilot.act(obs))
            total += reward
            done = terminated or truncated
            frames.append(env.render())
        env.close()
        picks = [round(i * (len(frames) - 1) / 5) for i in range(6)]
        for ax, k in zip(axes[row], picks):
            ax.imshow(frames[k])
            ax.set_title(f"{name}\nstep {k}" if k == 0 else f"step {k}", fontsize=9)
            ax.axis("off")
        outcome = "soft landing on the flag" if info.get("success") else "no soft landing"
        print(f"  {name}: {outcome}, return {total:.1f}, {len(frames) - 1} steps")
        result = evaluate(pilot, env_id, episodes=10, seed=1000, progress=True, name=name)
        print(f"  {name} over 10 test episodes: success {result.success_rate:.0%}, mean return {result.mean_return:.1f}")
    fig.tight_layout()
    path = out / "underwater_landing.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    print(f"Wrote {path.resolve()}")


def _format_grid(grid) -> str:
    return "\n".join(" ".join("  ####" if v != v else f"{v:6.2f}" for v in row) for row in grid)


def release(args) -> int:
    from course_lib.grading import generate_release

    for name in generate_release(Path(args.root), args.assignment or None):
        print(f"released {name} -> {Path(args.root) / 'exercises' / name}")
    return 0


def list_experiments(args) -> int:
    from course_lib import experiments

    rows = experiments.all_experiments()
    if not rows:
        print("no experiments registered yet")
    for exp in rows:
        mark = "checkpoint" if exp.checkpoint.exists() else "-"
        print(f"{exp.robot:10s} {exp.algo:8s} {exp.task or '':6s} {exp.env_id:36s} {exp.total_steps:>10,d} steps  {mark}")
    return 0


class UsageError(Exception):
    """A command line that names something that does not exist: printed on one line, exit code 2."""


def _experiment(args):
    """The experiment the command line names, or a UsageError naming the known robots, algorithms or tasks."""
    from course_lib import experiments

    rows = experiments.all_experiments()
    robots = sorted({e.robot for e in rows})
    if args.robot not in robots:
        raise UsageError(f"unknown robot {args.robot!r}; known robots: {', '.join(robots)}")
    algos = sorted({e.algo for e in rows if e.robot == args.robot})
    if args.algo not in algos:
        raise UsageError(f"unknown algorithm {args.algo!r} for robot {args.robot!r}; known: {', '.join(algos)}")
    tasks = sorted((e.task or "") for e in rows if e.robot == args.robot and e.algo == args.algo)
    if (args.task or "") not in tasks:
        known = ", ".join(repr(t) if t else "none (leave out --task)" for t in tasks)
        raise UsageError(f"unknown task {args.task!r} for {args.robot} {args.algo}; known tasks: {known}")
    return experiments.get(args.robot, args.algo, args.task)


def train(args) -> int:
    from course_lib import experiments

    exp = _experiment(args)
    _, record = experiments.train(exp, total_steps=args.steps, seed=args.seed, run_dir=args.out, resume=args.resume)
    folder = Path(args.out) if args.out else exp.run_dir
    extra = "" if record["total_steps"] == record["requested_steps"] else \
        f" (asked for {record['requested_steps']:,}; the last rollout is always finished)"
    print(f"trained {exp.name} for {record['total_steps']:,} steps{extra} in {record['wall_clock_s']:.0f} s; "
          f"saved {folder / experiments.POLICY_FILE} (policy), {folder / experiments.RUN_FILE} (resumable) and "
          f"{folder / 'policy.json'} (record). The course's checkpoint is unchanged; to replace it: "
          f"python -m course_lib promote --robot {exp.robot} --algo {exp.algo}"
          + (f" --task {exp.task}" if exp.task else "") + (f" --run-dir {folder}" if args.out else ""))
    return 0


def promote(args) -> int:
    from course_lib import experiments

    exp = _experiment(args)
    target = experiments.promote(exp, args.run_dir)
    print(f"promoted to {target}")
    return 0


def evaluate_cmd(args) -> int:
    from course_lib import experiments

    exp = _experiment(args)
    result = experiments.evaluate_checkpoint(exp, args.checkpoint, episodes=args.episodes, seed=args.seed)
    print(result)
    return 0


def _experiment_args(p) -> None:
    p.add_argument("--robot", required=True, help="underwater, mobilenav, stewart or humanoid")
    p.add_argument("--algo", required=True, help="dqn, ppo, ppo_sil, sac or td3")
    p.add_argument("--task", default=None, help="the variant: humanoid stand, walk, stand_dr or stand_smooth; stewart dr; underwater source or source_gamma (dqn)")


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} is not positive")
    return value


def _seed(text: str) -> int:
    from course_lib.agents.base import check_seed

    try:
        return check_seed(int(text))
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err) if text.lstrip("-").isdigit() else f"{text!r} is not a whole number")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m course_lib", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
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
    p.add_argument("--out", default=None, help="the run's folder (default: runs/<robot>_<algo>[_<task>], "
                                               "or under $COURSE_RUNS_DIR)")
    p.add_argument("--steps", type=_positive_int, default=None, help="training budget (default: the experiment's)")
    p.add_argument("--seed", type=_seed, default=None, help="seed, 0 <= seed < 2**32 (default: the experiment's)")
    p.add_argument("--resume", action="store_true", help="continue the run in its folder if it has a run.pt")
    p.set_defaults(func=train)
    p = sub.add_parser("promote", help="make a finished run the course's shipped checkpoint")
    _experiment_args(p)
    p.add_argument("--run-dir", default=None, help="the run's folder (default: runs/<robot>_<algo>[_<task>])")
    p.set_defaults(func=promote)
    p = sub.add_parser("evaluate", help="evaluate a trained experiment's checkpoint")
    _experiment_args(p)
    p.add_argument("--checkpoint", default=None, help="policy file to evaluate (default: the course's checkpoint; "
                                                       "a run's is runs/<name>/policy.pt)")
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--seed", type=int, default=1000, help="first evaluation seed (default 1000, unseen in training)")
    p.set_defaults(func=evaluate_cmd)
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
