"""course_lib's agents against stable-baselines3's, same hyper-parameters, same env, same budget.

For each pair (PPO and DQN on CartPole-v1, SAC and TD3 on Pendulum-v1) and each seed, both
libraries train in this one process, one after the other, with one torch thread and no
progress bar. Reported per run: training steps per second (wall clock of ``learn``) and the
final policy's mean return over 10 deterministic evaluation episodes (env seeds 1000..1009,
the same for both). The hyper-parameters are rl-baselines3-zoo's tuned ones for these tasks,
set identically on both sides (see ``PAIRS``); only the step budget is shortened by default,
so the run takes minutes on a shared 2-core machine (``--full`` uses the zoo's budgets).

    python benchmarks/agents_vs_sb3.py            # writes benchmarks/results/agents_vs_sb3.{json,png}
    python benchmarks/agents_vs_sb3.py --full --seeds 0 1 2
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
import torch

torch.set_num_threads(1)

import stable_baselines3 as sb3  # noqa: E402
from stable_baselines3.common.env_util import make_vec_env  # noqa: E402
from stable_baselines3.common.noise import NormalActionNoise  # noqa: E402

from course_lib.agents import DQN, PPO, SAC, TD3, DQNConfig, PPOConfig, SACConfig, TD3Config  # noqa: E402
from course_lib.records import result_header, save_figure, write_result  # noqa: E402

EVAL_EPISODES, EVAL_SEED = 10, 1000
# The rates stated in issue 5, measured earlier on this machine with stable-baselines3 2.9.2.
ISSUE_SB3_RATES = {"PPO": 1543, "DQN": 2317, "SAC": 135, "TD3": 138}


def linear(start):
    return lambda progress_remaining: progress_remaining * start


def td3_starts(steps):
    return min(10_000, steps // 2)  # the zoo's 10k warm-up of its 20k steps, shortened with the budget


# name: (env, zoo budget, short budget, our agent factory, sb3 model factory)
PAIRS = {
    "PPO": (
        "CartPole-v1",
        100_000,
        20_000,
        lambda seed, steps: PPO(
            "CartPole-v1",
            PPOConfig(
                seed=seed,
                num_envs=8,
                n_steps=32,
                num_minibatches=1,
                num_epochs=20,
                gamma=0.98,
                gae_lambda=0.8,
                learning_rate=1e-3,
                lr_schedule="linear",
                anneal_clip=True,
                entropy_coef=0.0,
            ),
        ),
        lambda seed, steps: sb3.PPO(
            "MlpPolicy",
            make_vec_env("CartPole-v1", n_envs=8, seed=seed),
            seed=seed,
            n_steps=32,
            batch_size=256,
            n_epochs=20,
            gamma=0.98,
            gae_lambda=0.8,
            learning_rate=linear(1e-3),
            clip_range=linear(0.2),
            ent_coef=0.0,
        ),
    ),
    "DQN": (
        "CartPole-v1",
        50_000,
        10_000,
        lambda seed, steps: DQN("CartPole-v1", DQNConfig(seed=seed)),  # our defaults are the zoo's values
        lambda seed, steps: sb3.DQN(
            "MlpPolicy",
            "CartPole-v1",
            seed=seed,
            learning_rate=2.3e-3,
            batch_size=64,
            buffer_size=100_000,
            learning_starts=1000,
            gamma=0.99,
            target_update_interval=10,
            train_freq=256,
            gradient_steps=128,
            exploration_fraction=0.16,
            exploration_final_eps=0.04,
            policy_kwargs=dict(net_arch=[256, 256]),
        ),
    ),
    "SAC": (
        "Pendulum-v1",
        20_000,
        1_500,
        lambda seed, steps: SAC("Pendulum-v1", SACConfig(seed=seed, learning_rate=1e-3)),
        lambda seed, steps: sb3.SAC("MlpPolicy", "Pendulum-v1", seed=seed, learning_rate=1e-3),
    ),
    "TD3": (
        "Pendulum-v1",
        20_000,
        1_500,
        lambda seed, steps: TD3(
            "Pendulum-v1",
            TD3Config(
                seed=seed,
                gamma=0.98,
                buffer_size=200_000,
                learning_starts=td3_starts(steps),
                exploration_noise=0.1,
                learning_rate=1e-3,
                hidden=(400, 300),
            ),
        ),
        lambda seed, steps: sb3.TD3(
            "MlpPolicy",
            "Pendulum-v1",
            seed=seed,
            gamma=0.98,
            buffer_size=200_000,
            learning_starts=td3_starts(steps),
            learning_rate=1e-3,
            action_noise=NormalActionNoise(np.zeros(1), 0.1 * np.ones(1)),
            policy_kwargs=dict(net_arch=[400, 300]),
        ),
    ),
}


def evaluate(act, env_id):
    env = gym.make(env_id)
    returns = []
    for i in range(EVAL_EPISODES):
        obs, _ = env.reset(seed=EVAL_SEED + i)
        total, done = 0.0, False
        while not done:
            obs, r, terminated, truncated, _ = env.step(act(obs))
            total, done = total + r, terminated or truncated
        returns.append(total)
    return float(np.mean(returns))


def run_ours(name, seed, steps):
    env_id, _, _, make_ours, _ = PAIRS[name]
    agent = make_ours(seed, steps)
    t0 = time.perf_counter()
    agent.learn(steps, progress=False)
    wall = time.perf_counter() - t0
    return {
        "steps": agent.step,
        "seconds": wall,
        "steps_per_s": agent.step / wall,
        "mean_return": evaluate(lambda o: agent.act(o, deterministic=True), env_id),
        "config": agent.config.to_dict(),
    }


def run_sb3(name, seed, steps):
    env_id, _, _, _, make_sb3 = PAIRS[name]
    model = make_sb3(seed, steps)
    t0 = time.perf_counter()
    model.learn(steps, progress_bar=False)
    wall = time.perf_counter() - t0
    return {
        "steps": int(model.num_timesteps),
        "seconds": wall,
        "steps_per_s": model.num_timesteps / wall,
        "mean_return": evaluate(lambda o: model.predict(o, deterministic=True)[0], env_id),
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true", help="the zoo's step budgets instead of the short ones")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--algos", nargs="+", default=list(PAIRS), choices=list(PAIRS))
    args = parser.parse_args()

    results = {}
    for name in args.algos:
        env_id, full, short, _, _ = PAIRS[name]
        steps = full if args.full else short
        runs = {"course_lib": [], "sb3": []}
        for seed in args.seeds:
            # Alternate which library goes first, so a change in the machine's load hits both.
            order = [("course_lib", run_ours), ("sb3", run_sb3)]
            for lib, fn in order if seed % 2 == 0 else order[::-1]:
                r = fn(name, seed, steps)
                runs[lib].append({"seed": seed, **r})
                print(
                    f"{name:4s} {lib:10s} seed {seed}: {r['steps_per_s']:7.0f} steps/s, "
                    f"return {r['mean_return']:8.1f} ({r['seconds']:.0f} s)",
                    flush=True,
                )
        summary = {
            lib: {
                "steps_per_s_mean": float(np.mean([r["steps_per_s"] for r in rs])),
                "mean_return_mean": float(np.mean([r["mean_return"] for r in rs])),
                "mean_return_std": float(np.std([r["mean_return"] for r in rs])),
            }
            for lib, rs in runs.items()
        }
        ratios = [o["steps_per_s"] / s["steps_per_s"] for o, s in zip(runs["course_lib"], runs["sb3"])]
        results[name] = {
            "env": env_id,
            "steps": steps,
            "runs": runs,
            "summary": summary,
            "speed_ratio_per_seed": ratios,
            "speed_ratio_mean": float(np.mean(ratios)),
            "sb3_rate_quoted_in_issue": ISSUE_SB3_RATES[name],
        }

    out = {
        **result_header(
            "agents_vs_sb3",
            budget={
                "steps": "zoo (full)" if args.full else "short (see steps per algorithm; returns are not converged)"
            },
            seeds=args.seeds,
            torch=torch.__version__,
            stable_baselines3=sb3.__version__,
            torch_threads=1,
            note="a 2-core machine SHARED with other engineers' jobs while this ran: absolute rates are "
            "lower and noisier than on an idle machine; both libraries ran in the same process, "
            "alternating, so the ratio is the meaningful figure",
        ),
        "what": "course_lib agents vs stable-baselines3, matched rl-baselines3-zoo hyper-parameters",
        "eval": {
            "episodes": EVAL_EPISODES,
            "env_seeds": f"{EVAL_SEED}..{EVAL_SEED + EVAL_EPISODES - 1}",
            "deterministic": True,
        },
        "results": results,
    }
    write_result("agents_vs_sb3", out, indent=2)
    save_figure(plot(results), "agents_vs_sb3")
    for name, r in results.items():
        s = r["summary"]
        print(
            f"{name}: speed ratio {r['speed_ratio_mean']:.2f}x; return course_lib {s['course_lib']['mean_return_mean']:.1f} "
            f"vs sb3 {s['sb3']['mean_return_mean']:.1f}"
        )


def plot(results):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(results)
    x = np.arange(len(names))
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    for lib, dx, color in (("course_lib", -0.2, "tab:blue"), ("sb3", 0.2, "tab:gray")):
        rates = [[r["steps_per_s"] for r in results[n]["runs"][lib]] for n in names]
        axes[0].bar(x + dx, [np.mean(r) for r in rates], 0.4, yerr=[np.std(r) for r in rates], color=color, label=lib)
        rets = [[r["mean_return"] for r in results[n]["runs"][lib]] for n in names]
        axes[2].bar(x + dx, [np.mean(r) for r in rets], 0.4, yerr=[np.std(r) for r in rets], color=color, label=lib)
    axes[0].set(title="training steps / s (1 thread, shared machine)", xticks=x, xticklabels=names, yscale="log")
    axes[1].bar(x, [results[n]["speed_ratio_mean"] for n in names], 0.5, color="tab:blue")
    axes[1].axhline(1.5, color="k", ls="--", lw=1, label="aim: 1.5x")
    axes[1].set(title="speed ratio course_lib / sb3", xticks=x, xticklabels=names)
    axes[2].set(
        title="final mean return (10 det. episodes)",
        xticks=x,
        xticklabels=[f"{n}\n{results[n]['env']}\n{results[n]['steps']} steps" for n in names],
    )
    for ax in axes:
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


if __name__ == "__main__":
    main()
