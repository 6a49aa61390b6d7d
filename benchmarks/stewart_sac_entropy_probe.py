"""The Stewart SAC row under other SAC settings (entropy target, gamma, temperature): RMS circle error along training.

Does a lower entropy target help SAC track the Stewart circle? A probe beside the SAC row.

The SAC row (``course_lib/experiments/stewart.py``, entropy target -6 = -dim A) had not
reached the 5 mm aim after 6e4 steps, while PPO with the same env and reward got there in
about 4e4. One hypothesis: SAC's entropy target keeps its training policy noisy (a spread
of about 0.1 F_max per leg at 100 Hz), which disturbs millimetre tracking. This probe trains
the same row with a lower target (``--target-entropy``, default -18, i.e. -3 per leg) and
measures the deterministic policy's RMS error on the circle every 5000 steps, on the same
held-out seeds as ``stewart_train.py``.

    python benchmarks/stewart_sac_entropy_probe.py --steps 30000   # results/stewart_sac_entropy_probe.json

Other settings of the same row can be probed the same way, each to its own result file:

    python benchmarks/stewart_sac_entropy_probe.py --gamma 0.95 --alpha 0.1 --target-entropy -6 --tag gamma095
    # -> results/stewart_sac_probe_gamma095.json
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
import torch

from course_lib import experiments
from course_lib.agents import SAC
from course_lib.evaluate import evaluate
from course_lib.records import result_header, write_result


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=30_000)
    p.add_argument("--target-entropy", type=float, default=-18.0)
    p.add_argument("--eval-every", type=int, default=5000)
    p.add_argument("--gamma", type=float, default=None, help="discount (default: the row's)")
    p.add_argument("--alpha", type=float, default=None, help="initial temperature (default: the row's)")
    p.add_argument("--tag", default=None, help="result file results/stewart_sac_probe_<tag>.json")
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    exp = experiments.get("stewart", "sac")
    changes = {"target_entropy": args.target_entropy}
    changes.update({k: v for k, v in (("gamma", args.gamma), ("alpha", args.alpha)) if v is not None})
    config = dataclasses.replace(exp.config, **changes)
    agent = SAC(exp.make_env, config)
    eval_env = exp.make_env()
    out = "stewart_sac_entropy_probe" if args.tag is None else f"stewart_sac_probe_{args.tag}"
    history = {
        **result_header(
            out,
            budget={"total_steps": args.steps, "eval_every": args.eval_every},
            seeds={"train": config.seed, "eval": "2000.."},
            torch_threads=1,
        ),
        "probe": "stewart_sac_entropy_probe",
        "target_entropy": args.target_entropy,
        "row_target_entropy": -6.0,
        "changes": changes,
        "config": config.to_dict(),
        "env_kwargs": exp.env_kwargs,
        "eval": "deterministic policy, 2 circle episodes, seeds 2000..",
        "step": [],
        "rms_mm": [],
        "steps": [],
        "return": [],
        "wall_s": [],
    }
    start = time.perf_counter()
    next_eval = [args.eval_every]

    def callback(a):
        if a.step < next_eval[0]:
            return True
        next_eval[0] += args.eval_every
        r = evaluate(
            a.policy(), eval_env, episodes=2, seed=2000, progress=False, reset_options={"trajectory": "circle"}
        )
        history["step"].append(a.step)
        history["rms_mm"].append(1000 * r.extra.get("rms_position_error", np.nan))
        history["steps"].append(r.mean_steps)
        history["return"].append(r.mean_return)
        history["wall_s"].append(time.perf_counter() - start)
        write_result(out, history)
        print(
            f"step {a.step:>7d}  rms {history['rms_mm'][-1]:7.2f} mm  len {r.mean_steps:6.0f}  "
            f"{history['wall_s'][-1]:6.0f} s",
            flush=True,
        )
        return True

    agent.learn(args.steps, callback=callback, progress=False)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
