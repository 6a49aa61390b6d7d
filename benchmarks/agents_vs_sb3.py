"""course_lib's agents against stable-baselines3's, same hyper-parameters, same env, same budget.

For each pair (PPO and DQN on CartPole-v1, SAC and TD3 on Pendulum-v1, and DQN at
stable-baselines3's own defaults, "DQN-sb3-defaults") and each seed, both libraries train in this
one process, one after the other, with one torch thread and no progress bar, ``--repeats`` times
(default 3; which library goes first alternates). Reported per run: training steps per second
(wall clock of ``learn``) and the final policy's mean return over 10 deterministic evaluation
episodes (env seeds 1000..1009, the same for both). A seed's speed ratio is the ratio of the two
libraries' median rates over its repeats: on a shared virtual machine one run's rate can move by
a third with the host's load, and the median of three alternating runs damps that. The hyper-parameters
are rl-baselines3-zoo's tuned ones for these tasks, set identically on both sides (see ``PAIRS``);
only the step budget is shortened by default, so the run takes minutes on a shared 2-core
machine (``--full`` uses the zoo's budgets).

For the off-policy pairs the trained agents of the first seed then time their gradient steps
alone (``update_rounds`` rounds, alternating course_lib, stable-baselines3 and a matmul probe)
and report the **fraction of the compute limit**:

    (FLOPs of one update, counted from the layer sizes) / (seconds per update)
    / (GFLOP/s of a (batch, 256) x (256, 256) matmul, measured in the same round)

FLOPs are 2 x multiply-adds; a pass with no gradient counts 1 forward, a trained pass 3 (forward
and the two backward matmuls), a pass whose gradient goes to its input only (the critic inside
the actor's loss) 2 (see ``update_flops``). Elementwise work (activations, the optimiser) is
not counted: 100% is a bound, not a target.

    python benchmarks/agents_vs_sb3.py            # writes benchmarks/results/agents_vs_sb3.{json,png}
    python benchmarks/agents_vs_sb3.py --full --seeds 0 1 2
"""

from __future__ import annotations

import argparse
import itertools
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
ISSUE_SB3_RATES = {"PPO": 1543, "DQN": 2317, "SAC": 135, "TD3": 138, "DQN-sb3-defaults": None}
# Aims of issue 13 for the speed ratio course_lib / stable-baselines3 (PPO and DQN: issue 5's 1.5x).
AIM_RATIO = {"PPO": 1.5, "DQN": 1.5, "SAC": 3.0, "TD3": 3.0, "DQN-sb3-defaults": 2.0}
AIM_COMPUTE_FRACTION = 0.6  # issue 13, SAC and TD3
UPDATE_ROUNDS, UPDATES_PER_ROUND, MATMUL_WIDTH = 9, 40, 256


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
        1_000,
        lambda seed, steps: SAC("Pendulum-v1", SACConfig(seed=seed, learning_rate=1e-3)),
        lambda seed, steps: sb3.SAC("MlpPolicy", "Pendulum-v1", seed=seed, learning_rate=1e-3),
    ),
    "TD3": (
        "Pendulum-v1",
        20_000,
        1_000,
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
    # stable-baselines3's DQN defaults (a gradient step of batch 32 every 4 env steps, a [64, 64] net),
    # where the per-step overhead, not the arithmetic, sets the speed.
    "DQN-sb3-defaults": (
        "CartPole-v1",
        50_000,
        10_000,
        lambda seed, steps: DQN(
            "CartPole-v1",
            DQNConfig(
                seed=seed,
                learning_rate=1e-4,
                buffer_size=1_000_000,
                batch_size=32,
                learning_starts=100,
                train_freq=4,
                gradient_steps=1,
                target_update_interval=10_000,
                exploration_fraction=0.1,
                epsilon_end=0.05,
                max_grad_norm=10.0,
                hidden=(64, 64),
            ),
        ),
        lambda seed, steps: sb3.DQN("MlpPolicy", "CartPole-v1", seed=seed),
    ),
}


def mlp_macs(sizes):
    """Multiply-adds of one sample through an MLP with these layer widths (input ... output)."""
    return sum(a * b for a, b in itertools.pairwise(sizes))


def update_flops(name, config, obs_dim, act_dim):
    """FLOPs of one gradient step of ``name`` (the same maths on both sides), from the layer sizes.
    Units of one forward pass: no gradient 1, trained 3, gradient to the input only 2; FLOPs = 2 MACs."""
    hidden, batch = tuple(config["hidden"]), config["batch_size"]
    if name.startswith("DQN"):
        q = mlp_macs((obs_dim, *hidden, act_dim))  # act_dim: the number of actions
        passes = 1 * q + 3 * q  # target net on s'; online net on s, trained
    else:
        actor = mlp_macs((obs_dim, *hidden, (2 if name == "SAC" else 1) * act_dim))
        critic = mlp_macs((obs_dim + act_dim, *hidden, 1))
        if name == "SAC":
            # a' ~ pi(s'), twin target critics; twin critics trained; actor trained through both critics
            passes = 1 * actor + 2 * critic + 3 * 2 * critic + 3 * actor + 2 * 2 * critic
        else:  # TD3: every update the target actor, twin target critics and twin critics trained;
            # every policy_delay-th the actor, trained through Q1
            delay = config["policy_delay"]
            passes = 1 * actor + 2 * critic + 3 * 2 * critic + (3 * actor + 2 * critic) / delay
    return 2.0 * batch * passes


def matmul_gflops(batch, width=MATMUL_WIDTH, repeats=200):
    """Measured GFLOP/s of a (batch, width) x (width, width) float32 matmul on this thread."""
    a, b = torch.randn(batch, width), torch.randn(width, width)
    for _ in range(10):
        a @ b
    t0 = time.perf_counter()
    for _ in range(repeats):
        a @ b
    return 2.0 * batch * width * width * repeats / (time.perf_counter() - t0) / 1e9


def time_updates(name, agent, model):
    """Seconds per gradient step of both trained agents, and the compute-limit fraction, over
    alternating rounds (median over the rounds)."""
    c = agent.config
    flops = update_flops(name, c.to_dict(), agent.obs_dim, agent.n_actions if agent.discrete else agent.act_dim)
    rows = []
    for _ in range(UPDATE_ROUNDS):
        gflops = matmul_gflops(c.batch_size)
        t0 = time.perf_counter()
        for _ in range(UPDATES_PER_ROUND):
            agent.update()
        ours = (time.perf_counter() - t0) / UPDATES_PER_ROUND
        t0 = time.perf_counter()
        model.train(gradient_steps=UPDATES_PER_ROUND, batch_size=model.batch_size)
        theirs = (time.perf_counter() - t0) / UPDATES_PER_ROUND
        rows.append((gflops, ours, theirs))
    agent._losses.clear()  # the timing updates are not part of the training log
    gflops, ours, theirs = (float(np.median(col)) for col in zip(*rows, strict=True))
    return {
        "flops_per_update": flops,
        "matmul_gflops": gflops,
        "matmul": f"({c.batch_size}, {MATMUL_WIDTH}) x ({MATMUL_WIDTH}, {MATMUL_WIDTH}) float32, 1 thread",
        "compute_limit_s_per_update": flops / (gflops * 1e9),
        "rounds": [{"matmul_gflops": g, "course_lib_s": o, "sb3_s": t} for g, o, t in rows],
        "course_lib": {
            "s_per_update": ours,
            "compute_fraction": float(np.median([flops / o / (g * 1e9) for g, o, _ in rows])),
        },
        "sb3": {
            "s_per_update": theirs,
            "compute_fraction": float(np.median([flops / t / (g * 1e9) for g, _, t in rows])),
        },
        "update_speed_ratio": float(np.median([t / o for _, o, t in rows])),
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


def seed_rate(runs, seed):
    """A seed's training rate: the median steps/s over its repeated runs (same seed, same result,
    so the repeats differ only in how fast the machine was; one slow moment moves the median little)."""
    return float(np.median([r["steps_per_s"] for r in runs if r["seed"] == seed]))


def run_ours(name, seed, steps):
    env_id, _, _, make_ours, _ = PAIRS[name]
    agent = make_ours(seed, steps)
    t0 = time.perf_counter()
    agent.learn(steps, progress=False)
    wall = time.perf_counter() - t0
    return agent, {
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
    return model, {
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
    parser.add_argument(
        "--repeats",
        type=int,
        default=3,
        help="runs of each library per seed, alternating; a seed's rate is their median (default 3)",
    )
    parser.add_argument("--note", default="", help="what else the result file should say about this run's machine")
    args = parser.parse_args()
    if args.repeats < 1:
        parser.error(f"--repeats must be at least 1, got {args.repeats}")

    header = result_header(
        "agents_vs_sb3",
        budget={"steps": "zoo (full)" if args.full else "short (see steps per algorithm; returns are not converged)"},
        seeds=args.seeds,
        repeats=args.repeats,
        torch=torch.__version__,
        stable_baselines3=sb3.__version__,
        torch_threads=1,
        device="cpu (both libraries)",
        note="both libraries ran in the same process, alternating, so the ratio is the meaningful figure: "
        "absolute rates move with the machine's load (load_average_before/after) and with the virtual "
        "machine's speed, which the matmul probe of each update round shows" + (f"; {args.note}" if args.note else ""),
    )  # before the runs: its load average is the load before them
    results = {}
    for name in args.algos:
        env_id, full, short, _, _ = PAIRS[name]
        steps = full if args.full else short
        runs = {"course_lib": [], "sb3": []}
        trained = {}
        for seed in args.seeds:
            for repeat in range(args.repeats):
                # Alternate which library goes first, so a change in the machine's load hits both.
                order = [("course_lib", run_ours), ("sb3", run_sb3)]
                for lib, fn in order if (seed + repeat) % 2 == 0 else order[::-1]:
                    learner, r = fn(name, seed, steps)
                    trained.setdefault(lib, learner)  # the first seed's, for the update timing
                    runs[lib].append({"seed": seed, "repeat": repeat, **r})
                    print(
                        f"{name:4s} {lib:10s} seed {seed} run {repeat + 1}/{args.repeats}: "
                        f"{r['steps_per_s']:7.0f} steps/s, return {r['mean_return']:8.1f} ({r['seconds']:.0f} s)",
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
        ratios = [seed_rate(runs["course_lib"], seed) / seed_rate(runs["sb3"], seed) for seed in args.seeds]
        results[name] = {
            "env": env_id,
            "steps": steps,
            "runs": runs,
            "summary": summary,
            "speed_ratio_per_seed": ratios,
            "speed_ratio_mean": float(np.mean(ratios)),
            "speed_ratio_aim": AIM_RATIO[name],
            "sb3_rate_quoted_in_issue": ISSUE_SB3_RATES[name],
        }
        if name != "PPO":
            u = results[name]["updates"] = time_updates(name, trained["course_lib"], trained["sb3"])
            print(
                f"{name:4s} updates: course_lib {u['course_lib']['s_per_update'] * 1e3:.2f} ms "
                f"({100 * u['course_lib']['compute_fraction']:.0f}% of the compute limit), sb3 "
                f"{u['sb3']['s_per_update'] * 1e3:.2f} ms ({100 * u['sb3']['compute_fraction']:.0f}%); "
                f"matmul {u['matmul_gflops']:.0f} GFLOP/s",
                flush=True,
            )

    out = {
        **header,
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
        fraction = (
            f"; {100 * r['updates']['course_lib']['compute_fraction']:.0f}% of the compute limit"
            if "updates" in r
            else ""
        )
        print(
            f"{name}: speed ratio {r['speed_ratio_mean']:.2f}x (aim {r['speed_ratio_aim']}x){fraction}; "
            f"return course_lib {s['course_lib']['mean_return_mean']:.1f} vs sb3 {s['sb3']['mean_return_mean']:.1f}"
        )


def plot(results):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(results)
    labels = [n.replace("-sb3-defaults", "\n(sb3 defaults)") for n in names]
    x = np.arange(len(names))
    fig, axes = plt.subplots(1, 4, figsize=(21, 4.4))
    for lib, dx, color in (("course_lib", -0.2, "tab:blue"), ("sb3", 0.2, "tab:gray")):
        rates = [[r["steps_per_s"] for r in results[n]["runs"][lib]] for n in names]
        axes[0].bar(x + dx, [np.mean(r) for r in rates], 0.4, yerr=[np.std(r) for r in rates], color=color, label=lib)
        rets = [[r["mean_return"] for r in results[n]["runs"][lib]] for n in names]
        axes[2].bar(x + dx, [np.mean(r) for r in rets], 0.4, yerr=[np.std(r) for r in rets], color=color, label=lib)
    axes[0].set(title="training steps / s (1 thread)", xticks=x, xticklabels=labels, yscale="log")
    axes[1].bar(x, [results[n]["speed_ratio_mean"] for n in names], 0.5, color="tab:blue")
    axes[1].scatter(x, [results[n]["speed_ratio_aim"] for n in names], marker="_", s=600, color="k", label="aim")
    axes[1].set(title="speed ratio course_lib / sb3 (env + updates)", xticks=x, xticklabels=labels)
    timed = [n for n in names if "updates" in results[n]]
    xt = np.arange(len(timed))
    for lib, dx, color in (("course_lib", -0.2, "tab:blue"), ("sb3", 0.2, "tab:gray")):
        fractions = [100 * results[n]["updates"][lib]["compute_fraction"] for n in timed]
        axes[3].bar(xt + dx, fractions, 0.4, color=color, label=lib)
    axes[3].axhline(100 * AIM_COMPUTE_FRACTION, color="k", ls="--", lw=1, label="aim (SAC, TD3)")
    axes[3].set(
        title="% of the compute limit (updates alone)",
        xticks=xt,
        xticklabels=[labels[names.index(n)] for n in timed],
    )
    axes[2].set(
        title="final mean return (10 det. episodes)",
        xticks=x,
        xticklabels=[
            f"{lab}\n{results[n]['env']}\n{results[n]['steps']} steps" for n, lab in zip(names, labels, strict=True)
        ],
    )
    for ax in axes:
        ax.legend(fontsize=8)
        ax.tick_params(axis="x", labelsize=8)
    fig.tight_layout()
    return fig


if __name__ == "__main__":
    main()
