"""Underwater robot, the source's Table 4 and Figures 4-5: scripted vs DQN vs PPO.

Source: [sources: underwater robot] section 4 (20 test episodes; "success" there
is an episode return above 300; keyboard 10% / -1072.3, DQN 0% / -300.4, PPO 84% / 401.3).

It evaluates the pretrained policies ``course_lib/checkpoints/underwater_<row>.pt`` (made by
``course_lib.experiments.train``, see ``course_lib/experiments/underwater.py``) with
``course_lib.evaluate`` on the *raw* env (returns in the source's units) on 20 episodes
(seeds 1000..1019, the source's test size) and on 100 (seeds 1000..1099), beside the scripted
controller and free fall. Manual (keyboard) control needs a person: chapter 04's panel
measures the reader's own row; the table shows the source's keyboard number.

For the DQN rows it also says *how* each episode ended (landed, crashed, left the world, or
still flying at the 1000-step limit) and how high the robot was at the end: the source's
DQN "keeps parking at the starting point", which shows up as time-limit episodes spent
hovering near the drop height.

    python benchmarks/underwater_agents.py            # evaluate the checkpoints
    python benchmarks/underwater_agents.py --train    # first train the rows whose checkpoint is missing

writes ``benchmarks/results/underwater_agents.{json,png}`` (Table 4, the learning curves of
Figures 4 and 5, and altitude traces of one test episode).
"""

from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym
import numpy as np
import torch

import course_lib
from course_lib import experiments
from course_lib.agents import load_policy
from course_lib.agents.checkpoint import read_checkpoint
from course_lib.agents.logs import TrainingLog
from course_lib.controllers.underwater_scripted import UnderwaterScriptedController
from course_lib.envs.underwater_rewards import REWARD_SCALE
from course_lib.experiments.underwater import CONTINUOUS_ID, ENV_ID
from course_lib.records import result_header, result_path, save_figure, write_result

SEED = 1000  # held-out test seeds (training resets with the agent's seed 0 and its own stream)
EPISODES = (20, 100)
ROWS = ("ppo", "ppo_sil", "dqn", "dqn_source", "dqn_source_gamma", "sac", "td3")  # experiment names after "underwater_"
SOURCE_TABLE_4 = {
    "keyboard": {"success_rate": 0.10, "average_reward": -1072.3},
    "DQN": {"success_rate": 0.0, "average_reward": -300.4},
    "PPO": {"success_rate": 0.84, "average_reward": 401.3},
}


class FreeFall:
    """Never fire a thruster."""

    def act(self, obs, deterministic: bool = True):
        return 0


def row_experiment(row: str):
    """Row name -> experiment: "dqn_source" is underwater / dqn / source; "ppo_sil" is an algorithm of its own."""
    if row.startswith("ppo_sil"):
        return experiments.get("underwater", "ppo_sil", row[len("ppo_sil_") :] or None)
    algo, _, task = row.partition("_")
    return experiments.get("underwater", algo, task or None)


def outcome_counts(env, policy, episodes: int, seed: int) -> dict:
    """How the episodes ended, and the altitude (m) at the end, for the parking diagnosis."""
    ends = {"success": 0, "crashed": 0, "landed_off_target": 0, "out_of_bounds": 0, "time_limit": 0}
    heights = []
    for i in range(episodes):
        obs, info = env.reset(seed=seed + i)
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(policy.act(obs, deterministic=True))
            done = terminated or truncated
        if info["success"]:
            ends["success"] += 1
        elif info["crashed"]:
            ends["crashed"] += 1
        elif info["landed"]:
            ends["landed_off_target"] += 1
        elif info["out_of_bounds"]:
            ends["out_of_bounds"] += 1
        else:
            ends["time_limit"] += 1
        heights.append(float(env.unwrapped.body.position.y))
    return {
        "ends": ends,
        "mean_final_height_m": float(np.mean(heights)),
        "drop_height_m": float(env.unwrapped.config.start_height),
    }


def altitude_trace(env, policy, seed: int) -> list[float]:
    obs, _ = env.reset(seed=seed)
    ys, done = [float(env.unwrapped.body.position.y)], False
    while not done:
        obs, _, terminated, truncated, _ = env.step(policy.act(obs, deterministic=True))
        ys.append(float(env.unwrapped.body.position.y))
        done = terminated or truncated
    return ys


def summarise(result) -> dict:
    returns = np.array(result.returns)
    return {
        "episodes": result.episodes,
        "success_rate": result.success_rate,
        "return_above_300_rate": float(np.mean(returns > 300.0)),
        "mean_return": result.mean_return,
        "std_return": result.std_return,
        "mean_steps": result.mean_steps,
        "crash_rate": result.collision_rate,
        "mean_waypoints_passed": result.extra.get("waypoints_passed"),
        "mean_landing_speed": result.extra.get("landing_speed"),
    }


def training_curve(log: TrainingLog) -> dict:
    """Per-episode returns in the env's units (the rows train on rewards x REWARD_SCALE)."""
    return {
        "episode_end_step": log.steps.tolist(),
        "return": (log.returns / REWARD_SCALE).round(2).tolist(),
        "success": [bool(s) for s in log.episodes["success"]],
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--train", action="store_true", help="train the rows whose course checkpoint is missing, and promote them to it"
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    header = result_header("underwater_agents", seeds=f"{SEED}..{SEED + max(EPISODES) - 1}", torch_threads=1)
    started = time.perf_counter()
    envs = {ENV_ID: gym.make(ENV_ID), CONTINUOUS_ID: gym.make(CONTINUOUS_ID)}  # raw envs: the source's units
    env = envs[ENV_ID]
    env_of = {}  # policy name -> the env it acts in (SAC and TD3 fly the continuous-thrust robot)

    policies, records, curves = {}, {}, {}
    for row in ROWS:
        exp = row_experiment(row)
        if not exp.checkpoint.exists():
            if not args.train:
                print(f"skipping {exp.name}: no checkpoint (run with --train)")
                continue
            experiments.train(exp)  # into runs/<name>/ ...
            experiments.promote(exp)  # ... then, explicitly, the course's checkpoint (it was missing)
        env_of[exp.name] = envs[exp.env_id]
        policies[exp.name] = load_policy(exp.checkpoint, env_of[exp.name])
        records[exp.name] = json.loads(exp.checkpoint.with_suffix(".json").read_text())
        curves[exp.name] = training_curve(TrainingLog.from_dict(read_checkpoint(exp.checkpoint)["log"]))
    policies["scripted"] = UnderwaterScriptedController(env)
    policies["free fall"] = FreeFall()
    env_of.update({"scripted": env, "free fall": env})

    table = {}
    for name, policy in policies.items():
        table[name] = {}
        modes = ("deterministic", "sampled") if name.startswith("underwater_") else ("deterministic",)
        for mode in modes:
            table[name][mode] = {}
            for n in EPISODES:
                if mode == "sampled":  # a freshly loaded policy: its sampling stream starts from its seed
                    policy = load_policy(row_experiment(name.removeprefix("underwater_")).checkpoint, env_of[name])
                r = course_lib.evaluate(
                    policy,
                    env_of[name],
                    episodes=n,
                    seed=SEED,
                    progress=False,
                    name=name,
                    deterministic=(mode == "deterministic"),
                )
                table[name][mode][str(n)] = summarise(r)
            s20, s100 = table[name][mode]["20"], table[name][mode]["100"]
            print(
                f"{name:30s} {mode:13s} 20 ep: success {s20['success_rate']:.2f} (return>300 "
                f"{s20['return_above_300_rate']:.2f}) mean return {s20['mean_return']:7.1f} | 100 ep: success "
                f"{s100['success_rate']:.2f} mean return {s100['mean_return']:7.1f}",
                flush=True,
            )
    diagnosis = {
        name: outcome_counts(env_of[name], p, 20, SEED)
        for name, p in policies.items()
        if name.startswith("underwater_dqn") or name in ("underwater_ppo", "underwater_sac", "underwater_td3")
    }
    for name, d in diagnosis.items():
        print(f"{name:32s} how 20 episodes ended: {d['ends']}, final height {d['mean_final_height_m']:.1f} m")
    traces = {name: altitude_trace(env_of[name], p, SEED) for name, p in policies.items()}

    plot(curves, traces, table)
    out = {
        **header,
        "what": "Table 4 of [sources: underwater robot] (20 test episodes) and on 100, learning curves of Figures 4-5",
        "budget": {
            "episodes": list(EPISODES),
            "seeds": f"{SEED}..{SEED + max(EPISODES) - 1}",
            "modes": {
                "deterministic": "argmax of the policy (PPO) or of Q (DQN)",
                "sampled": "PPO samples its categorical policy; DQN is epsilon-greedy with "
                "epsilon_end; seeded by the policy's seed",
            },
        },
        "success_definitions": {
            "success_rate": "info['success']: touchdown at most max_landing_speed, within target_tolerance of the "
            "flag, tilt at most max_landing_tilt_deg",
            "return_above_300_rate": "the source's (section 4.2): episode return above 300",
        },
        "source_table_4": SOURCE_TABLE_4,
        "table": table,
        "dqn_diagnosis_20_episodes": diagnosis,
        "training_records": {
            k: {f: v.get(f) for f in ("total_steps", "seed", "wall_clock_s", "episodes", "date", "notes", "machine")}
            for k, v in records.items()
        },
        "training_curves": curves,
        "altitude_traces": {k: [round(y, 3) for y in v] for k, v in traces.items()},
        "wall_seconds": round(time.perf_counter() - started, 1),
    }
    path = write_result("underwater_agents", out)
    result_path("underwater_agents", ".md").write_text(results_page(out))
    print(f"wrote {path} (and .md, .png) in {out['wall_seconds']} s")


def results_page(out: dict) -> str:
    """Table 4 beside the source's, as a Markdown page."""
    src = out["source_table_4"]
    lines = [
        f"# Underwater robot: Table 4 of [sources: underwater robot], measured ({out['date']})",
        "",
        "Written by `python benchmarks/underwater_agents.py` on a shared 2-core CPU machine. Test seeds "
        f"{out['budget']['seeds']}. *success* = soft landing on the flag (`info['success']`); "
        "*return > 300* = the source's success test.",
        "",
        "| method | episodes | success | return > 300 | mean return | source: success | source: mean return |",
        "|---|---|---|---|---|---|---|",
    ]
    source_of = {
        "underwater_dqn_source": "DQN",
        "underwater_dqn": "DQN",
        "underwater_ppo": "PPO",
    }  # the source rows each measured row stands beside
    lines.append(
        f"| keyboard (source only) | 20 | | | | {src['keyboard']['success_rate']:.0%} | "
        f"{src['keyboard']['average_reward']} |"
    )
    for name, modes in out["table"].items():
        for mode, by_n in modes.items():
            for n, r in by_n.items():
                s = src.get(source_of.get(name, ""), None)
                tail = f"{s['success_rate']:.0%} | {s['average_reward']} |" if s and n == "20" else " | |"
                lines.append(
                    f"| {name} ({mode}) | {n} | {r['success_rate']:.0%} | {r['return_above_300_rate']:.0%} | "
                    f"{r['mean_return']:.1f} | {tail}"
                )
    lines += [
        "",
        "How the DQN rows' 20 test episodes ended (deterministic policy):",
        "",
        "| row | ends | mean final height (m) |",
        "|---|---|---|",
    ]
    for name, d in out["dqn_diagnosis_20_episodes"].items():
        lines.append(f"| {name} | {d['ends']} | {d['mean_final_height_m']:.1f} (drop height {d['drop_height_m']}) |")
    lines += ["", "Training runs:", "", "| row | steps | wall-clock (s) | episodes |", "|---|---|---|---|"]
    for name, rec in out["training_records"].items():
        lines.append(f"| {name} | {rec['total_steps']} | {rec['wall_clock_s']:.0f} | {rec['episodes']} |")
    return "\n".join(lines) + "\n"


def plot(curves, traces, table):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from course_lib.viz.curves import smooth

    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    for ax, prefix, title in (
        (axes[0], "underwater_dqn", "Figure 4: DQN learning curves"),
        (axes[1], "underwater_ppo", "Figure 5: PPO learning curve"),
    ):
        for name, c in curves.items():
            if name == prefix or (prefix == "underwater_dqn" and name.startswith(prefix)):
                ret = np.array(c["return"])
                line = ax.plot(np.arange(1, len(ret) + 1), smooth(ret, 50), label=name.replace("underwater_", ""))[0]
                ax.scatter(np.arange(1, len(ret) + 1), ret, s=2, alpha=0.15, color=line.get_color())
        ax.axhline(300, color="gray", ls=":", lw=1, label="source's success line (300)")
        ax.set(xlabel="training episode", ylabel="episode return (mean of 50)", title=title, ylim=(-700, 700))
        ax.legend(fontsize=8)
    ax = axes[2]
    for name, ys in traces.items():
        ax.plot(np.arange(len(ys)) * 0.05, ys, label=name.replace("underwater_", ""))
    ax.set(xlabel="time (s)", ylabel="altitude of the robot (m)", title=f"one test episode (seed {SEED})")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, "underwater_agents", dpi=100)


if __name__ == "__main__":
    main()
