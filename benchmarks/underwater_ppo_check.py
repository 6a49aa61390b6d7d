"""Learnability of Underwater-v0: stable-baselines3 PPO's soft-landing rate along 4e5 steps (an outside check).

Is Underwater-v0 learnable? A short stable-baselines3 PPO run.

Not the course's PPO (that is ``course_lib.agents``, chapter 05): this uses the reference
implementation from stable-baselines3 (a test dependency) with near-default settings, to
check that the reward and observation scaling of ``course_lib/Underwater-v0`` let a
standard agent learn the task in a small budget. It trains for ``TOTAL_STEPS``
transitions on 8 environments, evaluates with ``course_lib.evaluate`` every
``EVAL_EVERY`` steps (30 episodes, seeds 5000..) and at the end (100 episodes, seeds 0..99,
the same as the scripted baseline in ``underwater_baselines.py``).

    python benchmarks/underwater_ppo_check.py      # writes benchmarks/results/underwater_ppo_check.{json,png}
"""

from __future__ import annotations

import time

import numpy as np
import torch

import course_lib
from course_lib.records import result_header, save_figure, write_result

ENV_ID = "course_lib/Underwater-v0"
TOTAL_STEPS, EVAL_EVERY, SEED = 400_000, 50_000, 0
PPO_KWARGS = dict(n_steps=512, batch_size=256, gamma=0.99, gae_lambda=0.95, ent_coef=0.01, learning_rate=3e-4)


def evaluate(model, episodes, seed):
    r = course_lib.evaluate(model, ENV_ID, episodes=episodes, seed=seed, progress=False, name="SB3 PPO")
    return {
        "timesteps": int(model.num_timesteps),
        "success_rate": r.success_rate,
        "return_above_300_rate": float(np.mean(np.array(r.returns) > 300.0)),
        "mean_return": r.mean_return,
        "mean_steps": r.mean_steps,
        "crash_rate": r.collision_rate,
        "mean_waypoints_passed": r.extra["waypoints_passed"],
        "mean_landing_speed": r.extra["landing_speed"],
    }


def main():
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    torch.set_num_threads(1)
    header = result_header(
        "underwater_ppo_check",
        seeds={"train": SEED, "curve_eval": "5000..5029", "final_eval": "0..99"},
        torch_threads=1,
    )
    started = time.perf_counter()
    # Reward normalisation only: the observation is already scaled to about [-1, 1] by the env.
    venv = VecNormalize(make_vec_env(ENV_ID, n_envs=8, seed=SEED), norm_obs=False, norm_reward=True, gamma=0.99)
    model = PPO("MlpPolicy", venv, seed=SEED, verbose=0, **PPO_KWARGS)
    curve = []
    while model.num_timesteps < TOTAL_STEPS:
        model.learn(EVAL_EVERY, reset_num_timesteps=False)
        curve.append(evaluate(model, 30, 5000))
        row = curve[-1]
        print(
            f"{row['timesteps']:7d} steps  success {row['success_rate']:.2f}  return {row['mean_return']:7.1f}"
            f"  ({time.perf_counter() - started:.0f} s)",
            flush=True,
        )
    final = evaluate(model, 100, 0)
    print(
        f"final, 100 episodes: success {final['success_rate']:.2f}  return>300 {final['return_above_300_rate']:.2f}"
        f"  mean return {final['mean_return']:.1f}"
    )

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    steps = [r["timesteps"] for r in curve]
    ax.plot(steps, [r["success_rate"] for r in curve], "o-", label="soft landing on the flag")
    ax.plot(steps, [r["return_above_300_rate"] for r in curve], "s--", label="return > 300")
    ax.set(
        xlabel="environment steps",
        ylabel="success rate (30 episodes)",
        ylim=(0, 1.05),
        title="SB3 PPO on Underwater-v0 (learnability check)",
    )
    ax.legend()
    fig.tight_layout()
    save_figure(fig, "underwater_ppo_check")

    out = {
        **header,
        "what": "stable-baselines3 PPO (not course_lib's), a learnability check of the env's reward and scaling",
        "budget": {
            "total_steps": TOTAL_STEPS,
            "n_envs": 8,
            "eval_every": EVAL_EVERY,
            "seed": SEED,
            "curve_eval": "30 episodes, seeds 5000..5029",
            "final_eval": "100 episodes, seeds 0..99",
        },
        "ppo_kwargs": PPO_KWARGS,
        "vec_normalize": {"norm_obs": False, "norm_reward": True},
        "curve": curve,
        "final": final,
        "wall_seconds": round(time.perf_counter() - started, 1),
    }
    path = write_result("underwater_ppo_check", out, indent=2)
    print(f"wrote {path} in {out['wall_seconds']} s")


if __name__ == "__main__":
    main()
