"""The on-policy ladder on CartPole-v1: REINFORCE with a value baseline, A2C and PPO, same budget, seeds, networks.

Chapter 05 quotes this file. The three agents use one env and the same policy and value networks
(64-64 tanh, ``course_lib.agents.on_policy``); REINFORCE takes ``REINFORCEConfig()``'s defaults (8
whole episodes per gradient step), A2C ``A2CConfig()``'s (stable-baselines3's A2C: 5 steps per
rollout, one step on it, lambda 1), PPO ``PPOConfig()``'s (stable-baselines3's: 2048 steps per
rollout, 10 epochs of 32 minibatches, GAE lambda 0.95). Each run trains ``TOTAL_STEPS`` steps; its
training log (every episode's step and return), its wall-clock time, the steps until its last 20
training episodes first average ``SOLVED`` (NaN: never) and a final deterministic evaluation
(``EVAL_EPISODES`` episodes, seeds 10_000..) are written to the result file, with each figure over
the seeds (mean, IQM, worst seed, 95% bootstrap interval: ``course_lib.seed_stats``).

    nice -n 10 python benchmarks/reinforce_vs_ppo.py   # writes benchmarks/results/reinforce_vs_ppo.{json,png}
"""

from __future__ import annotations

import time

import matplotlib

matplotlib.use("Agg")
import torch  # noqa: E402

import course_lib  # noqa: E402
from course_lib import seed_stats  # noqa: E402
from course_lib.agents import PPO, PPOConfig  # noqa: E402
from course_lib.agents.a2c import A2C, A2CConfig  # noqa: E402
from course_lib.agents.reinforce import REINFORCE, REINFORCEConfig  # noqa: E402
from course_lib.records import result_header, save_figure, write_result  # noqa: E402
from course_lib.viz.curves import plot_seeds  # noqa: E402

ENV_ID = "CartPole-v1"
TOTAL_STEPS, SEEDS, EVAL_EPISODES = 100_000, (0, 1, 2, 3, 4), 20
SOLVED = 475.0  # CartPole-v1's threshold: a mean return of 475 over the last episodes
AGENTS = {
    "REINFORCE + baseline": (REINFORCE, REINFORCEConfig),
    "A2C": (A2C, A2CConfig),
    "PPO": (PPO, PPOConfig),
}


def steps_to_solve(log, window: int = 20) -> float:
    """The step at which the mean of the last ``window`` training episodes first reaches SOLVED (NaN: never)."""
    returns, steps = log.episodes["return"], log.episodes["step"]
    for i in range(window, len(returns) + 1):
        if sum(returns[i - window : i]) / window >= SOLVED:
            return float(steps[i - 1])
    return float("nan")


def summary(runs: dict) -> dict:
    """Per agent: the final evaluation over seeds, and how many seeds solved it and how fast."""
    out = {}
    for name, rs in runs.items():
        solved = [r["steps_to_solve"] for r in rs if r["steps_to_solve"] == r["steps_to_solve"]]
        out[name] = {
            "eval_mean_return": seed_stats.over_seeds([r["eval_mean_return"] for r in rs]),
            "seeds_solved": len(solved),
            "steps_to_solve": seed_stats.over_seeds(solved, higher_is_better=False) if solved else None,
            "wall_clock_s": [r["wall_clock_s"] for r in rs],
        }
    return out


def main():
    torch.set_num_threads(1)
    runs = {}
    for name, (cls, config) in AGENTS.items():
        for seed in SEEDS:
            started = time.perf_counter()
            agent = cls(ENV_ID, config(seed=seed))
            log = agent.learn(TOTAL_STEPS, progress=False)
            seconds = time.perf_counter() - started
            r = course_lib.evaluate(
                agent.policy(), ENV_ID, episodes=EVAL_EPISODES, seed=10_000, progress=False, deterministic=True
            )
            runs.setdefault(name, []).append(
                {
                    "seed": seed,
                    "steps": agent.step,
                    "wall_clock_s": round(seconds, 1),
                    "episodes": len(log),
                    "final_training_return_last20": log.recent_return(20),
                    "steps_to_solve": steps_to_solve(log),
                    "eval_mean_return": r.mean_return,
                    "log": {"episodes": log.episodes, "losses": {}},  # TrainingLog.load reads it back
                    "config": agent.config.to_dict(),
                }
            )
            print(
                f"{name:22s} seed {seed}: {seconds:5.1f} s, {len(log)} episodes, last 20 {log.recent_return(20):6.1f},"
                f" eval {r.mean_return:6.1f}",
                flush=True,
            )
            agent.close()
    header = result_header(
        "reinforce_vs_ppo",
        budget={"total_steps": TOTAL_STEPS},
        seeds=list(SEEDS),
        note="2-core machine shared with a training run and other jobs while measuring (nice -n 10): "
        "wall-clock figures are inflated",
        torch=torch.__version__,
        torch_threads=1,
    )
    out = {
        **header,
        "env_id": ENV_ID,
        "total_steps": TOTAL_STEPS,
        "eval": f"{EVAL_EPISODES} deterministic episodes, seeds 10000..",
        "measured_at": header["date"],
        "solved_at": f"the last 20 training episodes average {SOLVED}",
        "summary": summary(runs),
        "runs": runs,
    }
    write_result("reinforce_vs_ppo", out, indent=None)
    ax = plot_seeds({name: [r["log"] for r in rs] for name, rs in runs.items()}, window=20)
    ax.set(title=f"CartPole-v1, {TOTAL_STEPS} steps, seeds {list(SEEDS)}")
    save_figure(ax.figure, "reinforce_vs_ppo", dpi=100)


if __name__ == "__main__":
    main()
