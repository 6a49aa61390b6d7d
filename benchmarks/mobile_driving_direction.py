"""Mobile robot: which way do the trained policies drive, forwards or backwards?

The e-puck's eight IR sensors look ahead and to the sides ([15, 45, 90, 150, -150, -90, -45, -15]
degrees): only the +-150 degree pair looks back. A robot that reverses sees fewer obstacles, so
it pays the training reward's proximity term less often, until it hits one. This script drives
each checkpoint (any policy: Gaussian, tanh, categorical over a wheel-speed grid) on the 100
held-out maps (episode i on test map i) and reads, from the robot's own motion (the pose in
``info``), the share of steps it drives backwards (speed along its heading below
``-BACKWARD`` of full speed), forwards (above it) or turns on the spot, with the outcome of
each episode (success, contact, time-out). Deterministic policy, and the sampled one::

    python benchmarks/mobile_driving_direction.py                                   # shipped PPO / PPO+SIL
    python benchmarks/mobile_driving_direction.py --checkpoints runs/mobile_bounded/ppo_norev_s0/policy.pt \
        --labels "PPO, reverse cost, seed 0"

writes ``benchmarks/results/mobile_driving_direction.json`` (``--out`` names another file); a
checkpoint already in the file is measured again and replaced.
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
import torch
from tqdm.auto import tqdm

from course_lib import experiments
from course_lib.agents import load_policy
from course_lib.envs.mobile_nav import MobileNavConfig
from course_lib.experiments.mobilenav import test_map_options
from course_lib.records import result_header, result_path, write_result

BACKWARD = 0.1  # |speed along the heading| below this share of full speed counts as turning on the spot
FULL_STEP = MobileNavConfig.wheel_radius * MobileNavConfig.max_wheel_speed * MobileNavConfig.dt  # m per step


def drive(policy, env, episodes: int, deterministic: bool, seed: int = 0) -> dict:
    """Episodes on held-out maps 0..episodes-1: the shares of steps backwards / on the spot / forwards, and outcomes."""
    along = []  # per step: displacement along the heading before the step, as a share of a full-speed step
    outcomes = {"success": 0, "contact": 0, "time_out": 0}
    for i in range(episodes):
        obs, info = env.reset(seed=seed + i, options=test_map_options(i))
        done = False
        x, y, yaw = info["pose"]
        while not done:
            obs, _, terminated, truncated, info = env.step(policy.act(obs, deterministic=deterministic))
            done = terminated or truncated
            x1, y1, yaw1 = info["pose"]
            along.append(((x1 - x) * math.cos(yaw) + (y1 - y) * math.sin(yaw)) / FULL_STEP)
            x, y, yaw = x1, y1, yaw1
        key = "success" if info["success"] else "contact" if info["collision"] else "time_out"
        outcomes[key] += 1
    along = np.array(along)
    return {
        "episodes": episodes,
        "steps": int(along.size),
        "backward_share": round(float(np.mean(along < -BACKWARD)), 3),
        "on_the_spot_share": round(float(np.mean(np.abs(along) <= BACKWARD)), 3),
        "forward_share": round(float(np.mean(along > BACKWARD)), 3),
        "mean_speed_share": round(float(along.mean()), 3),
        **{f"{k}_rate": v / episodes for k, v in outcomes.items()},
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    default = [str(experiments.get("mobilenav", a).checkpoint) for a in ("ppo", "ppo_sil")]
    parser.add_argument("--checkpoints", nargs="+", default=default)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--sampled-episodes", type=int, default=50)
    parser.add_argument(
        "--labels", nargs="+", default=None, help="a name per checkpoint in the file (default: its path)"
    )
    parser.add_argument("--out", default="mobile_driving_direction", help="result name under benchmarks/results/")
    args = parser.parse_args()
    torch.set_num_threads(1)
    path_out = result_path(args.out)
    out = json.loads(path_out.read_text()) if path_out.exists() else {"checkpoints": {}}
    header = result_header("mobile_driving_direction", torch_threads=1)
    out.update(
        {
            "benchmark": "benchmarks/mobile_driving_direction.py",
            "what": "share of held-out-map steps the robot drives backwards / turns on the spot / drives forwards, "
            f"read from its pose (|speed along the heading| <= {BACKWARD} of full speed: on the spot), and the "
            "episodes' outcomes",
            "eval": "episode i on held-out test map i; deterministic and sampled policy",
            **{k: header[k] for k in ("date", "machine")},
        }
    )
    labels = args.labels or args.checkpoints
    if len(labels) != len(args.checkpoints):
        parser.error(f"--labels gives {len(labels)} names for {len(args.checkpoints)} checkpoints")
    for path, name in tqdm(list(zip(args.checkpoints, labels, strict=True)), desc="checkpoints"):
        policy = load_policy(path)
        env = policy.make_env(interface_only=True)  # the wrappers the policy acts through, the source's reward
        out["checkpoints"][name] = {
            "checkpoint": path,
            "step": policy.metadata.get("step"),
            "deterministic": drive(policy, env, args.episodes, deterministic=True),
            "sampled": drive(policy, env, args.sampled_episodes, deterministic=False),
        }
        env.close()
        print(name, json.dumps(out["checkpoints"][name]), flush=True)
        write_result(path_out.stem, out)


if __name__ == "__main__":
    main()
