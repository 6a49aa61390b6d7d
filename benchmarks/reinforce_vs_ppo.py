"""REINFORCE with a value baseline against PPO on CartPole-v1: same budget, same seeds, same networks.

Chapter 05 quotes this file. Both agents use one env and the same policy and value networks
(64-64 tanh); REINFORCE takes ``REINFORCEConfig()``'s defaults (8 whole episodes per gradient
step), PPO ``PPOConfig()``'s (stable-baselines3's: 2048 steps per rollout, 10 epochs of 32
minibatches, GAE lambda 0.95). Each run trains ``TOTAL_STEPS`` steps; its training log (every
episode's step and return), its wall-clock time and a final deterministic evaluation
(``EVAL_EPISODES`` episodes, seeds 10_000..) are written to the result file.

    nice -n 10 python benchmarks/reinforce_vs_ppo.py   # writes benchmarks/results/reinforce_vs_ppo.{json,png}
"""

from __future__ import annotations

import time

import matplotlib

matplotlib.use("Agg")
import torch  # noqa: E402

import course_lib  # noqa: E402
from course_lib.agents import PPO, PPOConfig  # noqa: E402
from course_lib.agents.reinforce import REINFORCE, REINFORCEConfig  # noqa: E402
from course_lib.records import result_header, save_figure, write_result  # noqa: E402
from course_lib.viz.curves import plot_seeds  # noqa: E402

ENV_ID = "CartPole-v1"
TOTAL_STEPS, SEEDS, EVAL_EPISODES = 100_000, (0, 1, 2), 20
AGENTS = {"REINFORCE + baseline": (REINFORCE, REINFORCEConfig), "PPO": (PPO, PPOConfig)}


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
        note="2-core machine shared with other jobs while measuring (nice -n 10)",
        torch=torch.__version__,
        torch_threads=1,
    )
    out = {
        **header,
        "env_id": ENV_ID,
        "total_steps": TOTAL_STEPS,
        "eval": f"{EVAL_EPISODES} deterministic episodes, seeds 10000..",
        "measured_at": header["date"],
        "runs": runs,
    }
    write_result("reinforce_vs_ppo", out, indent=None)
    ax = plot_seeds({name: [r["log"] for r in rs] for name, rs in runs.items()}, window=20)
    ax.set(title=f"CartPole-v1, {TOTAL_STEPS} steps, seeds {list(SEEDS)}")
    save_figure(ax.figure, "reinforce_vs_ppo", dpi=100)


if __name__ == "__main__":
    main()
