"""The humanoid with the course's agents: PPO standing under pushes, and what each reward term does.

Source: [sources: humanoid] (reward shaping, PPO settings).

``stand`` (default): evaluates the checkpoint ``course_lib/checkpoints/humanoid_ppo_stand.pt``
(trained with ``python -m course_lib train --robot humanoid --algo ppo --task stand``; its
``.json`` record holds the training wall-clock) on 100 held-out 10 s episodes under the
evaluation pushes (100 N for 0.1 s every 2 s, see ``course_lib/experiments/humanoid.py``
for why), beside the PD stand on the same seeds, and plots the learning curve from the
checkpoint's training log. Target: at least 95% of episodes survive.

``matrix``: every humanoid standing checkpoint present (``humanoid_<algo>_stand.pt``: PPO,
SAC, TD3, DQN through action discretisation), evaluated the same way on 20 episodes, with
the training budget and wall-clock from each checkpoint's record; and every walking
checkpoint (``humanoid_<algo>_walk.pt``: PPO, SAC, TD3) on the walking test of
``benchmarks/humanoid_walk.py`` (10 held-out episodes at a 0.5 m/s command).

``ablations``: what each standing reward term holds in place. Training from scratch four
times (full reward, and one term's scale set to 0) to the point where the full reward stands
under pushes (~250k steps, see the learning curve) did not fit the shared machine's time, so
each ablation starts from the trained standing agent (the full, resumable checkpoint under
``runs/``: networks, optimiser, normaliser) and trains it on for a short budget with the term
removed, against a control that trains on with the full reward, all from the same state and
seed. Each is then evaluated under the same pushes: survival, how far the joints drift from
the standing pose, and how far the torso tilts.

    python benchmarks/humanoid_agents.py             # -> benchmarks/results/humanoid_agents.{json,png}
    python benchmarks/humanoid_agents.py ablations   # -> benchmarks/results/humanoid_ablations.{json,png}
    python benchmarks/humanoid_agents.py ablations --from-scratch --steps 150000   # -> humanoid_ablations_scratch.*
    python benchmarks/humanoid_agents.py matrix      # -> benchmarks/results/humanoid_matrix.json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time

import gymnasium as gym
import numpy as np
import torch

import course_lib  # noqa: F401  (registers the environments)
from course_lib import experiments
from course_lib.agents import PPO, load_policy
from course_lib.agents.checkpoint import read_checkpoint
from course_lib.agents.logs import TrainingLog
from course_lib.analysis import measure_walking
from course_lib.controllers.pd_stand import PDStandController
from course_lib.envs.humanoid_rewards import RewardConfig
from course_lib.experiments.humanoid import EVAL_PUSHES, TRAIN_PUSHES, walk_row
from course_lib.records import result_header, save_figure, write_result

torch.set_num_threads(1)
ENV_ID = "course_lib/HumanoidStand-v0"
EVAL_SEED = 1000
ABLATION_STEPS = 50_000  # steps of training on, from the trained agent, per ablation
ABLATIONS = {
    "full reward": {},
    "without pose": {"pose": 0.0},
    "without upright": {"upright": 0.0},
    "without alive": {"alive": 0.0},
}


def standing_episodes(act, episodes, seed=EVAL_SEED, make_env=None, **env_kwargs):
    """Per episode: time standing (s), RMS joint deviation from the standing pose (rad), mean tilt (rad)."""
    env = make_env() if make_env is not None else gym.make(ENV_ID, **{**EVAL_PUSHES, **env_kwargs})
    base = env.unwrapped
    out = []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        dev, tilt = [], []
        while True:
            obs, _, terminated, truncated, info = env.step(act(obs))
            dev.append(float(np.sqrt(np.mean((base.data.qpos[7:] - base.standing_pose) ** 2))))
            tilt.append(info["tilt"])
            if terminated or truncated:
                break
        out.append(
            {
                "time_s": round(info["time"], 3),
                "survived": bool(truncated and not terminated),
                "joint_rms_dev_rad": float(np.mean(dev)),
                "mean_tilt_rad": float(np.mean(tilt)),
            }
        )
    env.close()
    return out


def summarize(rows):
    return {
        "episodes": len(rows),
        "survived": float(np.mean([r["survived"] for r in rows])),
        "mean_time_s": float(np.mean([r["time_s"] for r in rows])),
        "joint_rms_dev_rad": float(np.mean([r["joint_rms_dev_rad"] for r in rows])),
        "mean_tilt_rad": float(np.mean([r["mean_tilt_rad"] for r in rows])),
    }


def stand(episodes):
    start = time.time()
    exp = experiments.get("humanoid", "ppo", "stand")
    policy = load_policy(exp.checkpoint)
    ppo = lambda obs: policy.act(obs, deterministic=True)  # noqa: E731
    pd = PDStandController(gym.make(ENV_ID)).act
    record = json.loads(exp.checkpoint.with_suffix(".json").read_text())
    results = {
        **result_header(
            "humanoid_agents_stand",
            budget={"episodes": episodes},
            seeds=f"{EVAL_SEED}..{EVAL_SEED + episodes - 1}",
            torch_threads=1,
        ),
        "env_id": ENV_ID,
        "checkpoint": str(exp.checkpoint.relative_to(exp.checkpoint.parents[2])),
        "training": {k: record.get(k) for k in ("total_steps", "seed", "wall_clock_s", "env_kwargs", "date", "notes")},
        "training_machine": record.get("machine"),
        "eval": {"episodes": episodes, "first_seed": EVAL_SEED, "pushes": EVAL_PUSHES},
        "ppo": summarize(standing_episodes(ppo, episodes)),
        "pd_stand": summarize(standing_episodes(pd, episodes)),
        "ppo_at_training_pushes": summarize(standing_episodes(ppo, episodes, **TRAIN_PUSHES)),
        "target_survival": 0.95,
    }
    results["target_met"] = results["ppo"]["survived"] >= results["target_survival"]
    results["eval_wall_s"] = round(time.time() - start, 1)
    write_result("humanoid_agents", results, indent=2)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    log = TrainingLog.from_dict(read_checkpoint(exp.checkpoint)["log"])
    steps, lengths = log.steps, np.array(log.episodes["length"], float)
    window = 50
    smooth = np.convolve(lengths, np.ones(window) / window, mode="valid") * gym.make(ENV_ID).unwrapped.dt
    fig, ax = plt.subplots(figsize=(6.5, 3.5))
    ax.plot(steps[window - 1 :], smooth, label=f"training episodes (stochastic, {TRAIN_PUSHES['push_force']:.0f} N)")
    ax.axhline(
        10 * results["ppo"]["survived"],
        color="tab:green",
        ls="--",
        label=f"deterministic, 100 N: {results['ppo']['survived']:.0%} survive",
    )
    ax.axhline(
        10 * results["pd_stand"]["survived"],
        color="tab:red",
        ls=":",
        label=f"PD stand, 100 N: {results['pd_stand']['survived']:.0%} survive",
    )
    ax.set(
        xlabel="env steps",
        ylabel="episode length (s) / 10 x survival",
        ylim=(0, 10.5),
        title=f"PPO standing under pushes ({record.get('wall_clock_s', 0) / 60:.0f} min, shared 2-core machine)",
    )
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    save_figure(fig, "humanoid_agents")
    print(json.dumps({k: results[k] for k in ("ppo", "pd_stand", "ppo_at_training_pushes", "target_met")}, indent=1))


def ablations(episodes, steps, from_scratch=False):
    start = time.time()
    base = experiments.get("humanoid", "ppo", "stand")
    if not from_scratch and not base.run_checkpoint.exists():
        raise FileNotFoundError(
            f"no full checkpoint at {base.run_checkpoint}: train the standing row first "
            "(python -m course_lib train --robot humanoid --algo ppo --task stand)"
        )
    name = "humanoid_ablations_scratch" if from_scratch else "humanoid_ablations"
    results = {
        **result_header(name, seeds=f"{EVAL_SEED}..{EVAL_SEED + episodes - 1}", torch_threads=1),
        "env_id": ENV_ID,
        "design": (
            "each run trains from scratch with one term removed"
            if from_scratch
            else "each run starts from the trained standing agent and trains on with one term removed"
        ),
        "budget": {
            "train_on_steps_each": steps,
            "start_checkpoint": None if from_scratch else str(base.run_checkpoint),
            "eval_episodes": episodes,
            "first_eval_seed": EVAL_SEED,
            "train_pushes": TRAIN_PUSHES,
            "eval_pushes": EVAL_PUSHES,
        },
        "runs": {},
    }
    for label, scales in ABLATIONS.items():
        reward = dataclasses.replace(RewardConfig(), **scales)
        make = lambda reward=reward: gym.make(ENV_ID, **TRAIN_PUSHES, reward=reward)  # noqa: E731
        t0 = time.time()
        agent = PPO(make, base.config)
        if not from_scratch:
            agent.load_state(base.run_checkpoint)
        begin = agent.step
        agent.learn(begin + steps, progress=False)
        train_s = time.time() - t0
        lengths = agent.log.episodes["length"][-20:]
        policy = agent.policy()
        rows = standing_episodes(lambda obs, policy=policy: policy.act(obs, deterministic=True), episodes)
        results["runs"][label] = {
            "scales_changed": scales,
            "train_wall_s": round(train_s, 1),
            "final_mean_episode_steps": float(np.mean(lengths)),
            **summarize(rows),
        }
        print(label, results["runs"][label], flush=True)
        agent.close()
    results["wall_time_s"] = round(time.time() - start, 1)
    write_result(name, results, indent=2)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = list(results["runs"])
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.2))
    for ax, key, title in zip(
        axes,
        ("survived", "joint_rms_dev_rad", "mean_tilt_rad"),
        ("survived 10 s (100 N pushes)", "RMS joint drift from pose (rad)", "mean torso tilt (rad)"),
        strict=True,
    ):
        ax.bar(labels, [results["runs"][k][key] for k in labels], color=["tab:green"] + ["tab:orange"] * 3)
        ax.set_title(title, fontsize=9)
        ax.tick_params(axis="x", labelrotation=25, labelsize=8)
    fig.suptitle(f"Standing reward ablations: {results['design']}, {steps} steps (shared 2-core machine)", fontsize=9)
    fig.tight_layout()
    save_figure(fig, name)


def matrix(episodes):
    header, start = (
        result_header(
            "humanoid_matrix",
            budget={"episodes": episodes, "walking_episodes": 10},
            seeds=f"{EVAL_SEED}..",
            torch_threads=1,
        ),
        time.time(),
    )
    rows = {}
    for exp in experiments.rows("humanoid", "stand"):  # ppo, sac, td3, dqn
        algo = exp.algo
        if not exp.checkpoint.exists():
            rows[algo] = {
                "missing": f"no checkpoint; train it: python -m course_lib train --robot humanoid "
                f"--algo {algo} --task stand"
            }
            continue
        record = json.loads(exp.checkpoint.with_suffix(".json").read_text())
        policy = load_policy(exp.checkpoint)
        make = lambda exp=exp: exp.make_env(**EVAL_PUSHES)  # noqa: E731  (DQN keeps its discretising wrapper)
        act = lambda obs, policy=policy: policy.act(obs, deterministic=True)  # noqa: E731
        result = summarize(standing_episodes(act, episodes, make_env=make))
        rows[algo] = {
            **result,
            "train_steps": record.get("total_steps"),
            "train_wall_s": record.get("wall_clock_s"),
            "final_recent_return": record.get("final_recent_return"),
            "notes": exp.notes,
        }
        print(algo, rows[algo], flush=True)
    pd = PDStandController(gym.make(ENV_ID)).act
    rows["pd_stand"] = summarize(standing_episodes(pd, episodes))
    # Walking: every walking checkpoint on the same held-out test as benchmarks/humanoid_walk.py
    # (10 s at a 0.5 m/s command, no helping hand).
    walking, test_env = {}, walk_row(assist={}).make_env()
    for exp in experiments.rows("humanoid", "walk"):  # ppo, sac, td3
        algo = exp.algo
        if not exp.checkpoint.exists():
            walking[algo] = {
                "missing": f"no checkpoint; python -m course_lib train --robot humanoid --algo {algo} --task walk"
            }
            continue
        record = json.loads(exp.checkpoint.with_suffix(".json").read_text())
        result = measure_walking(load_policy(exp.checkpoint, test_env), test_env, episodes=10, seed=EVAL_SEED)
        walking[algo] = {
            **{k: result[k] for k in ("mean_seconds", "mean_speed", "walked")},
            "train_steps": record.get("total_steps"),
            "train_wall_s": record.get("wall_clock_s"),
            "notes": exp.notes,
        }
        print(algo, "walk", walking[algo], flush=True)
    walking["pd_stand"] = {
        k: v
        for k, v in measure_walking(PDStandController(test_env).act, test_env, episodes=10, seed=EVAL_SEED).items()
        if k != "episodes"
    }
    results = {
        **header,
        "env_id": ENV_ID,
        "walking": walking,
        "walking_test": "10 episodes of 10 s at a 0.5 m/s command, seeds from 1000, no helping hand; walked = "
        "up for 10 s at a mean speed of at least 0.5 m/s",
        "eval": {"episodes": episodes, "first_seed": EVAL_SEED, "pushes": EVAL_PUSHES},
        "rows": rows,
        "eval_wall_s": round(time.time() - start, 1),
    }
    write_result("humanoid_matrix", results, indent=2)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", nargs="?", default="stand", choices=("stand", "ablations", "matrix"))
    parser.add_argument("--episodes", type=int, default=None, help="evaluation episodes (stand 100, ablations 20)")
    parser.add_argument("--steps", type=int, default=ABLATION_STEPS, help="ablations: steps of training on per run")
    parser.add_argument(
        "--from-scratch",
        action="store_true",
        help="ablations: train each run from scratch (-> humanoid_ablations_scratch.json)",
    )
    args = parser.parse_args()
    if args.what == "stand":
        stand(args.episodes or 100)
    elif args.what == "matrix":
        matrix(args.episodes or 20)
    else:
        ablations(args.episodes or 20, args.steps, args.from_scratch)


if __name__ == "__main__":
    main()
