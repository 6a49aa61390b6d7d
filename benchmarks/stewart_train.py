"""The Stewart rows' learning curve in millimetres: train one row, RMS circle error every ``--eval-every`` steps.

    python benchmarks/stewart_train.py sac --promote  # the row's full budget, then the course's checkpoint
    python benchmarks/stewart_train.py td3 --steps 20000 --resume
    python benchmarks/stewart_train.py sac --seed 1      # another training seed, in its own folder

It is ``experiments.train`` (the run under ``runs/stewart_<algo>/``: full checkpoint, policy-only
export and its ``.json`` record; ``--promote`` then makes it the course's
``course_lib/checkpoints/stewart_<algo>.pt``) plus a callback
that, every ``--eval-every`` steps, runs the current deterministic policy on a few
circle episodes with held-out seeds and writes their RMS position error to
``benchmarks/results/stewart_<algo>_progress.json``: the learning curve in millimetres
that ``benchmarks/stewart_agents.py`` plots beside the return curve. ``--seed K`` (other than the
row's) trains in ``runs/stewart_<algo>_seed<K>/`` and writes ``stewart_<algo>_progress_seed<K>.json``,
so the row's own run and curve are left alone.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
import torch

from course_lib import experiments
from course_lib.evaluate import evaluate
from course_lib.records import result_header, result_path, write_result


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("algo", choices=sorted({e.algo for e in experiments.all_experiments() if e.robot == "stewart"}))
    p.add_argument("--steps", type=int, default=None, help="training budget (default: the row's)")
    p.add_argument("--eval-every", type=int, default=5000)
    p.add_argument("--eval-episodes", type=int, default=2)
    p.add_argument("--seed", type=int, default=None, help="training seed (default: the row's)")
    p.add_argument("--resume", action="store_true")
    p.add_argument("--promote", action="store_true", help="make the finished run the course's checkpoint")
    args = p.parse_args(argv)
    torch.set_num_threads(1)

    exp = experiments.get("stewart", args.algo)
    if args.steps is not None and args.steps < 1 or args.eval_every < 1 or args.eval_episodes < 1:
        p.error("--steps, --eval-every and --eval-episodes must be positive")
    if args.seed is not None and not 0 <= args.seed < 2**32:
        p.error(f"--seed must lie in [0, 2**32), got {args.seed}")
    seed = exp.config.seed if args.seed is None else args.seed
    own = seed != exp.config.seed  # another seed: its own run folder and curve
    name = f"stewart_{args.algo}_progress" + (f"_seed{seed}" if own else "")
    run_dir = exp.run_dir.with_name(f"{exp.run_dir.name}_seed{seed}") if own else None
    out = result_path(name)
    history = (
        json.loads(out.read_text())
        if (args.resume and out.exists())
        else {"step": [], "rms_mm": [], "return": [], "steps": [], "wall_s": []}
    )
    history.update(
        result_header(
            name,
            budget={
                "total_steps": args.steps or exp.total_steps,
                "eval_every": args.eval_every,
                "eval_episodes": args.eval_episodes,
            },
            seeds={"train": seed, "eval": "2000.."},
            torch_threads=1,
        )
    )
    eval_env = exp.make_env()
    start = time.perf_counter() - (history["wall_s"][-1] if history["wall_s"] else 0.0)
    next_eval = [history["step"][-1] + args.eval_every if history["step"] else args.eval_every]

    def callback(agent):
        if agent.step < next_eval[0]:
            return True
        next_eval[0] += args.eval_every
        r = evaluate(
            agent.policy(),
            eval_env,
            episodes=args.eval_episodes,
            seed=2000,
            progress=False,
            reset_options={"trajectory": "circle"},
        )
        rms = 1000 * r.extra.get("rms_position_error", np.nan)
        history["step"].append(agent.step)
        history["rms_mm"].append(float(rms))
        history["return"].append(float(r.mean_return))
        history["steps"].append(float(r.mean_steps))  # < 1000: it fell or left the workspace
        history["wall_s"].append(time.perf_counter() - start)
        history.update(
            experiment=exp.name,
            eval_seed=2000,
            eval_episodes=args.eval_episodes,
            note="deterministic policy on circle episodes with seeds 2000.., during training; "
            "machine shared with other engineers",
        )
        write_result(name, history)
        print(
            f"step {agent.step:>7d}  rms {rms:7.2f} mm  return {r.mean_return:9.1f}  "
            f"len {r.mean_steps:6.0f}  train recent {agent.log.recent_return():9.1f}  {history['wall_s'][-1]:6.0f} s",
            flush=True,
        )
        return True

    _, record = experiments.train(
        exp,
        total_steps=args.steps,
        seed=seed,
        run_dir=run_dir,
        resume=args.resume,
        callback=callback,
        progress=False,
        checkpoint_every=10_000,
    )
    print(
        f"trained {exp.name} (seed {seed}): {record['total_steps']} steps in {record['wall_clock_s']:.0f} s", flush=True
    )
    if args.promote:
        experiments.promote(exp, run_dir)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
