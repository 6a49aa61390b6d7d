"""Mobile robot, the source's Tables 1-2: APF vs PPO vs PPO+SIL on training and held-out maps.

Source: [sources: mobile robot] (Table 1, 100 episodes: APF 0.65 / 260 steps /
0.6 collisions / reward 40, PPO 0.80 / 280 / 0.3 / 80, PPO+SIL 0.92 / 190 / 0.1 / 95; Table 2,
trained on 5 maps, tested on 100 held-out maps: APF 0.43, PPO 0.70, PPO+SIL 0.82).

It evaluates the pretrained policies ``course_lib/checkpoints/mobilenav_<algo>.pt`` that exist
(made by ``course_lib.experiments.train``, rows in ``course_lib/experiments/mobilenav.py``) and the
APF controller with ``course_lib.evaluate``, with the protocol of ``mobile_baselines.py``:
100 episodes on the 5 training maps (episode i on map i % 5) and one episode on each of the
100 held-out test maps, seeds 0..99, deterministic policies. ``benchmarks/matrix.py`` plays the
same 100 held-out maps from the course's held-out seeds 1000..1099 instead: the seed draws the
start jitter and the IR noise, so the two files can differ by a few episodes for one checkpoint
(mobile SAC 0.75 here, 0.77 in ``matrix.json``); each figure is quoted from its own file.

    python benchmarks/mobile_agents.py     # writes benchmarks/results/mobile_agents.{json,png}

Which way do the policies drive, forwards or backwards? The e-puck's eight IR sensors look ahead and
to the sides ([15, 45, 90, 150, -150, -90, -45, -15] degrees): only the +-150 degree pair looks back. A
robot that reverses sees fewer obstacles, so it pays the training reward's proximity term less often,
until it hits one. ``direction`` drives each checkpoint (any policy: Gaussian, tanh, categorical over a
wheel-speed grid) on the 100 held-out maps (episode i on test map i) and reads, from the robot's own
motion (the pose in ``info``), the share of steps it drives backwards (speed along its heading below
``-BACKWARD`` of full speed), forwards (above it) or turns on the spot, with the outcome of each episode
(success, contact, time-out). Deterministic policy, and the sampled one::

    python benchmarks/mobile_agents.py direction                                   # shipped PPO / PPO+SIL
    python benchmarks/mobile_agents.py direction --checkpoints runs/mobile_bounded/ppo_norev_s0/policy.pt \
        --labels "PPO, reverse cost, seed 0"

writes ``benchmarks/results/mobile_driving_direction.json`` (``--out`` names another file); a checkpoint
already in the file is measured again and replaced (the file was first written by
``mobile_driving_direction.py``, folded in here by issue #36).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import gymnasium as gym
import numpy as np
import torch
from tqdm.auto import tqdm

import course_lib
from course_lib import experiments
from course_lib.agents import load_policy
from course_lib.agents.checkpoint import read_checkpoint
from course_lib.agents.logs import TrainingLog
from course_lib.controllers.apf import APFController
from course_lib.envs.mobile_nav import MobileNavConfig
from course_lib.experiments.mobilenav import ENV_ID, SOURCE_REWARD, test_map_options
from course_lib.records import result_header, result_path, save_figure, write_result

EPISODES, SEED = 100, 0
ALGOS = tuple(e.algo for e in experiments.rows("mobilenav"))  # ppo, ppo_sil, sac, td3, dqn
# Table 1 (success .. total_reward) and Table 2 (train_success, test_success, drop in %).
SOURCE = {
    "APF": {
        "success": 0.65,
        "mean_steps": 260,
        "collisions": 0.6,
        "total_reward": 40,
        "train_success": 0.67,
        "test_success": 0.43,
        "drop": 36,
    },
    "PPO": {
        "success": 0.80,
        "mean_steps": 280,
        "collisions": 0.3,
        "total_reward": 80,
        "train_success": 0.83,
        "test_success": 0.70,
        "drop": 16,
    },
    "PPO+SIL": {
        "success": 0.92,
        "mean_steps": 190,
        "collisions": 0.1,
        "total_reward": 95,
        "train_success": 0.93,
        "test_success": 0.82,
        "drop": 12,
    },
}


def train_options(i: int) -> dict:
    return {"map_set": "train", "map_index": i % 5}


def test_options(i: int) -> dict:
    return {"map_set": "test", "map_index": i}


def summarise(r) -> dict:
    return {
        "success_rate": r.success_rate,
        "mean_steps": r.mean_steps,
        "mean_steps_success": r.mean_steps_success,
        "collisions": r.collisions,
        "mean_return": r.mean_return,
    }


def main():
    torch.set_num_threads(1)
    header = result_header("mobile_agents", torch_threads=1)
    started = time.perf_counter()
    policies, records, logs = {"APF": APFController()}, {}, {}
    for algo in ALGOS:
        exp = experiments.get("mobilenav", algo)
        if not exp.checkpoint.exists():
            print(f"skipping {exp.name}: no checkpoint")
            continue
        env = exp.make_env()
        policies[exp.name] = load_policy(exp.checkpoint, env)
        records[exp.name] = json.loads(exp.checkpoint.with_suffix(".json").read_text())
        logs[exp.name] = TrainingLog.from_dict(read_checkpoint(exp.checkpoint)["log"])
        env.close()

    table = {}
    for name, policy in policies.items():
        # The source's reward for every row (the rows train with a reshaped one), so returns compare
        # with Table 1; each row keeps its wrappers (the previous action, DQN's action menu).
        exp = None if name == "APF" else next(e for e in experiments.all_experiments() if e.name == name)
        env = gym.make(ENV_ID) if exp is None else exp.make_env(**SOURCE_REWARD)
        table[name] = {}
        for split, options in (("train", train_options), ("test", test_options)):
            r = course_lib.evaluate(
                policy, env, episodes=EPISODES, seed=SEED, reset_options=options, progress=False, name=f"{name} {split}"
            )
            table[name][split] = summarise(r)
            s = table[name][split]
            print(
                f"{name:20s} {split:5s}: success {s['success_rate']:.2f}  steps {s['mean_steps']:.0f}  "
                f"collisions {s['collisions']:.2f}  return {s['mean_return']:.1f}",
                flush=True,
            )
        train, test = table[name]["train"]["success_rate"], table[name]["test"]["success_rate"]
        table[name]["drop_percent"] = round(100 * (train - test) / train, 1) if train > 0 else None  # Table 2
        if name in ("mobilenav_ppo", "mobilenav_ppo_sil"):
            # The Gaussian policies also with sampled actions (the source tests deterministically): with SIL the
            # mean action can fail where the distribution still works (chapter 06, section 8).
            policy = load_policy(exp.checkpoint, env)  # a fresh sampling stream, from the policy's seed
            r = course_lib.evaluate(
                policy,
                env,
                episodes=EPISODES,
                seed=SEED,
                reset_options=test_options,
                progress=False,
                deterministic=False,
                name=f"{name} test sampled",
            )
            table[name]["test_sampled"] = summarise(r)
            print(
                f"{name:20s} test, sampled actions: success {r.success_rate:.2f}  collisions {r.collisions:.2f}",
                flush=True,
            )
        env.close()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from course_lib.viz.curves import smooth

    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    names = list(table)
    x = np.arange(len(names))
    axes[0].bar(x - 0.2, [table[n]["train"]["success_rate"] for n in names], 0.4, label="training maps")
    axes[0].bar(x + 0.2, [table[n]["test"]["success_rate"] for n in names], 0.4, label="100 held-out maps")
    axes[0].set_xticks(x, [n.replace("mobilenav_", "") for n in names])
    axes[0].set(ylabel="success rate", ylim=(0, 1.05), title="Tables 1-2, measured")
    axes[0].legend()
    for name, log in logs.items():
        success = np.array([bool(s) for s in log.episodes["success"]], float)
        axes[1].plot(log.steps, smooth(success, 100), label=name.replace("mobilenav_", ""))
    axes[1].set(
        xlabel="environment steps", ylabel="training success (mean of 100 episodes)", title="learning curves (one seed)"
    )
    axes[1].legend()
    fig.tight_layout()
    save_figure(fig, "mobile_agents", dpi=100)

    out = {
        **header,
        "what": "Tables 1-2 of [sources: mobile robot]: APF vs the trained rows on the 5 training maps and 100 held-out maps",
        "budget": {
            "episodes": EPISODES,
            "seeds": f"{SEED}..{SEED + EPISODES - 1}",
            "train": "episode i on training map i % 5",
            "test": "episode i on held-out test map i",
            "policy": "deterministic; test_sampled: the PPO rows with sampled actions",
        },
        "source": SOURCE,
        "table": table,
        "training_records": {
            k: {f: v.get(f) for f in ("total_steps", "seed", "wall_clock_s", "episodes", "date", "notes")}
            for k, v in records.items()
        },
        "seeds": "one training run per row (seed 0); benchmarks/mobile_seeds.py trains the PPO rows over seeds",
        "wall_seconds": round(time.perf_counter() - started, 1),
    }
    path = write_result("mobile_agents", out)
    print(f"wrote {path} in {out['wall_seconds']} s")


# ``direction``: which way the policies drive (the module docstring says how it is read)
DIRECTION_DOC = "which way each mobile checkpoint drives on the held-out maps, read from its pose"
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


def direction(argv: list[str] | None = None) -> None:
    """``mobile_agents.py direction``: which way each checkpoint drives (see the module docstring)."""
    parser = argparse.ArgumentParser(prog="mobile_agents.py direction", description=DIRECTION_DOC)
    default = [str(experiments.get("mobilenav", a).checkpoint) for a in ("ppo", "ppo_sil")]
    parser.add_argument("--checkpoints", nargs="+", default=default)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--sampled-episodes", type=int, default=50)
    parser.add_argument(
        "--labels", nargs="+", default=None, help="a name per checkpoint in the file (default: its path)"
    )
    parser.add_argument("--out", default="mobile_driving_direction", help="result name under benchmarks/results/")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    path_out = result_path(args.out)
    out = json.loads(path_out.read_text()) if path_out.exists() else {"checkpoints": {}}
    header = result_header("mobile_driving_direction", torch_threads=1)
    out.update(
        {
            "benchmark": "mobile_agents_direction",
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
    if sys.argv[1:2] == ["direction"]:
        direction(sys.argv[2:])
    else:
        main()
