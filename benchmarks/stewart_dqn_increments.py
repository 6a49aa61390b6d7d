"""DQN on the Stewart platform through per-leg increments (issue 13's lead), against the 13-action row.

The course's first DQN row (``stewart_dqn_levels``) sees the platform through ``DiscretizeAction(bins=3,
mode="axes")``: 13 absolute force levels, one leg at a time at -F_max, 0 or +F_max. No menu
entry holds the platform up (that takes about 0.2 F_max per leg), so it drops the platform in
every episode. Here the only change is the discretisation: ``IncrementalAction`` with
``mode="axes"``, steps of 0.1 and 0.01 (``--increments``; 25 actions: hold, or one leg nudged
by one of four increments), the held command starting at 0.2 F_max (near what holds the platform
up) and appended to the observation. Same DQN settings, same reward (``PrecisionReward``).

Measured, on the same 20 held-out circle episodes (seeds 1000..), deterministic policy:

- the DQN trained here (its final policy; the learning curve on 2 validation episodes, seeds
  2000.., every ``--eval-every`` steps);
- the shipped 13-action checkpoint (``course_lib/checkpoints/stewart_dqn_levels.pt``, 2e4 steps);
- the menu's ceiling: IK+PD followed through the same menu (each step, the increment that
  brings the held command closest to IK+PD's), i.e. the precision the discretisation allows.

    python benchmarks/stewart_dqn_increments.py --steps 150000   # -> benchmarks/results/stewart_dqn_increments_150k.json

The run lives in ``runs/stewart_dqn_increments/``; the course's checkpoints are not touched.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import time

import numpy as np
import torch

from course_lib import experiments
from course_lib.agents import load_policy
from course_lib.controllers.ik_pd import IKPDController
from course_lib.envs.stewart_rewards import PrecisionReward
from course_lib.envs.wrappers import IncrementalAction
from course_lib.evaluate import evaluate
from course_lib.experiments.stewart import DQN_INCREMENTS, DQN_INITIAL
from course_lib.records import result_header, write_result

# the row's menu; the first run (60k steps) had (0.05, 0.005): its ceiling was 5.8 mm, 17/20 full
STEPS, INITIAL = DQN_INCREMENTS, DQN_INITIAL
EVAL_SEED, VALIDATION_SEED = 1000, 2000


def increments_row(total_steps: int, steps=STEPS, mode: str = "axes", n_step: int = 1) -> experiments.Experiment:
    """The stewart_dqn_levels row with its DiscretizeAction replaced by IncrementalAction (not registered).
    ``mode="branches"``: every leg picks its own increment at each step, through DQN's branching head;
    ``n_step``: the DQN's n-step returns (1: the row's one-step target)."""
    row = experiments.get("stewart", "dqn", "levels")
    task = "increments" + ("" if mode == "axes" else f"_{mode}") + ("" if n_step == 1 else f"_{n_step}step")
    return dataclasses.replace(
        row,
        task=task,
        total_steps=total_steps,
        wrappers=(PrecisionReward, functools.partial(IncrementalAction, steps=steps, mode=mode, initial=INITIAL)),
        config=dataclasses.replace(row.config, n_step=n_step),
        notes=f"The stewart_dqn_levels row's DQN settings and reward; IncrementalAction(steps={steps}, mode={mode!r}, "
        f"initial={INITIAL}) instead of DiscretizeAction(bins=3, mode='axes')"
        + ("" if n_step == 1 else f"; {n_step}-step returns")
        + f"; {total_steps} steps.",
    )


def circle(policy, env, episodes: int, seed: int) -> dict:
    r = evaluate(policy, env, episodes=episodes, seed=seed, progress=False, reset_options={"trajectory": "circle"})
    return {
        "rms_position_mm": 1000 * r.extra["rms_position_error"],
        "full_episodes": int(sum(n >= 1000 for n in r.lengths)),
        "episodes": r.episodes,
        "mean_steps": r.mean_steps,
        "mean_return": r.mean_return,
    }


class MenuFollowsIKPD:
    """IK+PD seen through an IncrementalAction menu: the increment that brings the held command closest to IK+PD's."""

    def __init__(self, env: IncrementalAction):
        self.env, self.ikpd = env, IKPDController(env.unwrapped)
        self.obs_size = env.env.observation_space.shape[0]

    def act(self, obs):
        target = self.ikpd.act(obs[: self.obs_size])
        if self.env.menu is None:  # branches: each leg's closest increment, all legs at once
            reachable = np.clip(
                self.env.command[:, None] + self.env.increments, self.env.low[:, None], self.env.high[:, None]
            )
            return np.argmin(np.abs(reachable - target[:, None]), axis=1)
        reachable = np.clip(self.env.command + self.env.menu, self.env.low, self.env.high)
        return int(np.argmin(np.abs(reachable - target).sum(axis=1)))


def action_count(space) -> str:
    """``25`` for a menu; ``5 per leg x 6 legs (branching head)`` for branches."""
    if hasattr(space, "nvec"):
        return f"{int(space.nvec[0])} per leg x {len(space.nvec)} legs (branching head):"
    return str(space.n)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=120_000)
    p.add_argument("--eval-every", type=int, default=20_000)
    p.add_argument("--episodes", type=int, default=20, help="held-out circle episodes of the final test")
    p.add_argument("--increments", type=float, nargs="+", default=list(STEPS), help="the menu's step sizes")
    p.add_argument(
        "--mode", choices=("axes", "branches"), default="axes", help="one leg at a time, or every leg (branching head)"
    )
    p.add_argument("--n-step", type=int, default=1, help="DQN's n-step returns (default 1: the one-step target)")
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    exp = increments_row(args.steps, tuple(args.increments), args.mode, args.n_step)
    old = experiments.get("stewart", "dqn", "levels")
    name = f"stewart_dqn_{exp.task}_{args.steps // 1000}k"
    header = result_header(
        name,
        budget={
            "total_steps": args.steps,
            "eval_every": args.eval_every,
            "validation_episodes": 2,
            "test_episodes": args.episodes,
        },
        seeds={
            "train": exp.config.seed,
            "validation": f"{VALIDATION_SEED}..",
            "test": f"{EVAL_SEED}..{EVAL_SEED + args.episodes - 1}",
        },
        torch_threads=1,
    )
    eval_env = exp.make_env()
    curve = {"step": [], "rms_mm": [], "mean_steps": [], "wall_s": []}
    start, next_eval = time.perf_counter(), [args.eval_every]

    def callback(agent):
        if agent.step >= next_eval[0]:
            next_eval[0] += args.eval_every
            r = circle(agent.policy(), eval_env, 2, VALIDATION_SEED)
            curve["step"].append(agent.step)
            curve["rms_mm"].append(r["rms_position_mm"])
            curve["mean_steps"].append(r["mean_steps"])
            curve["wall_s"].append(round(time.perf_counter() - start, 1))
            print(
                f"step {agent.step:>7d}  validation rms {r['rms_position_mm']:7.2f} mm  len {r['mean_steps']:6.0f}  "
                f"{curve['wall_s'][-1]:6.0f} s",
                flush=True,
            )
        return True

    agent, record = experiments.train(exp, callback=callback, progress=False, checkpoint_every=args.eval_every)
    print(f"trained {exp.name}: {record['total_steps']} steps in {record['wall_clock_s']:.0f} s", flush=True)
    rows = {
        "dqn_increments": {
            "label": f"DQN, {action_count(exp.make_env().action_space)} per-leg increments",
            "total_steps": record["total_steps"],
            "wall_clock_s": record["wall_clock_s"],
            "test": circle(agent.policy(), eval_env, args.episodes, EVAL_SEED),
        }
    }
    old_env = old.make_env()
    rows["dqn_13_levels"] = {
        "label": "DQN, 13 absolute levels (shipped stewart_dqn_levels.pt)",
        "checkpoint": "course_lib/checkpoints/stewart_dqn_levels.pt",
        "test": circle(load_policy(old.checkpoint, old_env), old_env, args.episodes, EVAL_SEED),
    }
    rows["menu_ceiling"] = {
        "label": "IK+PD followed through the increments menu (no learning)",
        "test": circle(MenuFollowsIKPD(eval_env), eval_env, args.episodes, EVAL_SEED),
    }
    for label, row in rows.items():
        t = row["test"]
        print(f"{label:15s} rms {t['rms_position_mm']:7.2f} mm  full {t['full_episodes']}/{t['episodes']}", flush=True)
    result = {
        **header,
        "experiment": exp.name,
        "notes": exp.notes,
        "wrappers": record["wrappers"],
        "aim": "at most 5 mm RMS on the circle, every episode full length (issue 13)",
        "rows": rows,
        "validation_curve": curve,
        "wall_s": round(time.perf_counter() - start, 1),
    }
    write_result(name, result)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
