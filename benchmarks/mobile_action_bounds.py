"""Mobile robot: how often do the trained policies ask for actions outside the bounds [-1, 1]^2?

PPO's Gaussian policy is unbounded; the agent clips its actions to the Box before the env sees
them. Where the mean lies outside the bounds, the deterministic action ``clip(mean)`` is a
saturated wheel speed, and the log-probabilities that PPO and SIL's imitation loss work with
are those of actions the robot never executed (issue 14's lead). This script drives each
checkpoint on the 100 held-out maps (episode i on test map i) and counts, per action dimension
(left wheel, right wheel), the steps where the policy's deterministic output lies outside
[-1, 1] (for a tanh-squashed policy: never) and where it is saturated (|a| >= 0.99 after
clipping), with the deterministic policy and with the sampled one (where the sample itself is
counted too: a sample outside the bounds is executed clipped).

    python benchmarks/mobile_action_bounds.py                                # the shipped PPO / PPO+SIL
    python benchmarks/mobile_action_bounds.py --checkpoints runs/x.pt --out mobile_action_bounds_x.json

writes ``benchmarks/results/mobile_action_bounds.json`` (or ``--out``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from course_lib import experiments
from course_lib.agents import load_policy
from course_lib.experiments.mobilenav import test_map_options
from course_lib.records import result_header, write_result

SATURATED = 0.99  # |clipped action| at or above this counts as a saturated wheel command


def drive(policy, env, episodes: int, deterministic: bool, seed: int = 0) -> dict:
    """Episodes on the held-out maps; per step, the policy's deterministic output (the Gaussian's
    mean, or tanh of it) and the action it takes, both before the clip to the bounds."""
    outputs, taken, successes = [], [], []
    generator = torch.Generator().manual_seed(seed)
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i, options=test_map_options(i))
        done = False
        while not done:
            batch = obs[None].astype(np.float32)
            if policy.obs_rms is not None:
                batch = policy.obs_rms.normalize(batch)
            with torch.no_grad():
                x = torch.from_numpy(batch)
                out = policy.actor.act(x, deterministic=True).numpy()[0]
                act = out if deterministic else policy.actor.act(x, False, generator).numpy()[0]
            outputs.append(out)
            taken.append(act)
            obs, _, terminated, truncated, info = env.step(policy.action_map(act))
            done = terminated or truncated
        successes.append(bool(info.get("success")))
    outputs, taken = np.array(outputs), np.array(taken)
    res = {
        "episodes": episodes,
        "steps": len(outputs),
        "success_rate": float(np.mean(successes)),
        "output_outside_bounds": [round(float(v), 4) for v in (np.abs(outputs) > 1.0).mean(0)],
        "output_saturated": [round(float(v), 4) for v in (np.clip(np.abs(outputs), 0, 1) >= SATURATED).mean(0)],
        "output_abs_median": [round(float(v), 3) for v in np.median(np.abs(outputs), 0)],
        "output_abs_p90": [round(float(v), 3) for v in np.percentile(np.abs(outputs), 90, 0)],
    }
    if not deterministic:
        res["sample_outside_bounds"] = [round(float(v), 4) for v in (np.abs(taken) > 1.0).mean(0)]
    return res


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    default = [str(experiments.get("mobilenav", a).checkpoint) for a in ("ppo", "ppo_sil")]
    parser.add_argument("--checkpoints", nargs="+", default=default)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--sampled-episodes", type=int, default=50)
    parser.add_argument("--out", default="mobile_action_bounds.json", help="file name under benchmarks/results/")
    args = parser.parse_args()
    torch.set_num_threads(1)
    env = experiments.get("mobilenav", "ppo").make_env()
    header = result_header("mobile_action_bounds", torch_threads=1)
    out = {
        "benchmark": "benchmarks/mobile_action_bounds.py",
        "what": "fraction of held-out-map steps where the policy's deterministic output (Gaussian mean) lies "
        "outside the action bounds [-1, 1], per action dimension [left wheel, right wheel]; "
        f"saturated: |clip(output)| >= {SATURATED}",
        "eval": "episode i on held-out test map i; deterministic and sampled policy",
        **{k: header[k] for k in ("date", "machine")},
        "checkpoints": {},
    }
    for path in args.checkpoints:
        policy = load_policy(path, env)
        name = Path(path).name
        out["checkpoints"][name] = {
            "step": policy.metadata.get("step"),
            "std": [round(float(v), 3) for v in policy.actor.log_std.detach().exp()]
            if hasattr(policy.actor, "log_std")
            else None,
            "deterministic": drive(policy, env, args.episodes, deterministic=True),
            "sampled": drive(policy, env, args.sampled_episodes, deterministic=False),
        }
        print(name, json.dumps(out["checkpoints"][name]), flush=True)
    env.close()
    write_result(args.out, out)


if __name__ == "__main__":
    main()
