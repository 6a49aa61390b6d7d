"""Learnability of standing: stable-baselines3 PPO on ``HumanoidStand-v0`` for 2e5 steps, time standing along it.

Is standing learnable in modest CPU time? A short PPO probe, kept as a benchmark.

Not the course's PPO and not the source's settings: stable-baselines3's PPO (a test
dependency) with small, common settings, as an independent check that the env's reward
and termination give a learning signal. The humanoid chapter trains the course's own PPO
(``course_lib.experiments.humanoid.SOURCE_PPO``) later.

The initial action noise matters: a policy whose action has standard deviation 1 (SB3's
default, log_std 0) topples the robot in about 1.4 s (see ``humanoid_baselines.json``,
random policy), so the probe starts at log_std -1 (std 0.37).

Reported: the mean episode length (s) over the last 20 training episodes at each
rollout (the learning signal: the stochastic policy learns to stay up despite its own
exploration noise), and a final evaluation of the deterministic policy over 10 episodes
of 10 s (seeds 100..109), unperturbed and with 100 N pushes every 2 s, beside the PD
stand on the same seeds. Note that the zero action *is* the PD stand, which stands
unperturbed for 10 s, so the unperturbed evaluation alone shows nothing learned.

    python benchmarks/humanoid_stand_ppo_probe.py   # writes benchmarks/results/humanoid_stand_ppo_probe.{json,png}
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env

import course_lib  # noqa: F401  (registers the environments)
from course_lib.controllers.pd_stand import PDStandController
from course_lib.records import result_header, save_figure, write_result

torch.set_num_threads(1)

ENV_ID = "course_lib/HumanoidStand-v0"
TOTAL_STEPS = 200_000
SEED = 0
EVAL_SEEDS = list(range(100, 110))
SETTINGS = dict(
    n_steps=512,
    batch_size=256,
    n_epochs=5,
    learning_rate=3e-4,
    gamma=0.99,
    gae_lambda=0.95,
    policy_kwargs=dict(log_std_init=-1.0, net_arch=[128, 128]),
)
N_ENVS = 4


class Curve(BaseCallback):
    """Mean episode length over the last 20 episodes, after each rollout."""

    def __init__(self, dt):
        super().__init__()
        self.dt, self.points = dt, []

    def _on_rollout_end(self):
        buf = self.model.ep_info_buffer
        if buf:
            self.points.append((int(self.num_timesteps), float(np.mean([e["l"] for e in buf]) * self.dt)))

    def _on_step(self):
        return True


PUSHES = dict(push_interval_s=2.0, push_force=100.0, push_duration_s=0.1)


def evaluate(act, **env_kwargs):
    env = gym.make(ENV_ID, **env_kwargs)
    times = []
    for seed in EVAL_SEEDS:
        obs, _ = env.reset(seed=seed)
        while True:
            action = act(obs)
            obs, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
        times.append(round(float(info["time"]), 3))
    return times


def main():
    header = result_header("humanoid_stand_ppo_probe", seeds={"train": SEED, "eval": EVAL_SEEDS}, torch_threads=1)
    dt = gym.make(ENV_ID).unwrapped.dt
    env = make_vec_env(ENV_ID, n_envs=N_ENVS, seed=SEED)
    model = PPO("MlpPolicy", env, seed=SEED, verbose=0, **SETTINGS)
    curve = Curve(dt)
    start = time.time()
    model.learn(TOTAL_STEPS, callback=curve)
    train_s = time.time() - start
    ppo = lambda obs: model.predict(obs, deterministic=True)[0]  # noqa: E731
    pd = PDStandController(gym.make(ENV_ID)).act
    times = evaluate(ppo)
    pushed = {"ppo": evaluate(ppo, **PUSHES), "pd_stand": evaluate(pd, **PUSHES)}
    results = {
        **header,
        "env_id": ENV_ID,
        "algorithm": "stable-baselines3 PPO (not the course's agent)",
        "budget": {"total_env_steps": TOTAL_STEPS, "n_envs": N_ENVS, "seed": SEED, "eval_seeds": EVAL_SEEDS},
        "settings": SETTINGS,
        "train_wall_s": round(train_s, 1),
        "curve_steps_vs_mean_episode_s": curve.points,
        "first_mean_episode_s": curve.points[0][1],
        "last_mean_episode_s": curve.points[-1][1],
        "eval_deterministic_times_s": times,
        "eval_mean_s": float(np.mean(times)),
        "eval_full_episodes": float(np.mean(np.array(times) >= 10.0 - 1e-9)),
        "eval_pushes": PUSHES,
        "eval_pushed_times_s": pushed,
        "eval_pushed_mean_s": {k: float(np.mean(v)) for k, v in pushed.items()},
    }
    write_result("humanoid_stand_ppo_probe", results, indent=2)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps, secs = zip(*curve.points)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(steps, secs, label="training episodes (stochastic policy)")
    ax.axhline(
        results["eval_mean_s"],
        color="tab:green",
        ls="--",
        label=f"final deterministic policy: {results['eval_mean_s']:.1f} s",
    )
    ax.axhline(
        results["eval_pushed_mean_s"]["ppo"],
        color="tab:red",
        ls=":",
        label=f"same, 100 N pushes: {results['eval_pushed_mean_s']['ppo']:.1f} s "
        f"(PD stand {results['eval_pushed_mean_s']['pd_stand']:.1f} s)",
    )
    ax.set(
        xlabel="env steps",
        ylabel="mean time standing (s)",
        ylim=(0, 10.5),
        title="SB3 PPO probe on HumanoidStand-v0 (shared 2-core machine)",
    )
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    save_figure(fig, "humanoid_stand_ppo_probe")
    print(
        f"trained {TOTAL_STEPS} steps in {train_s:.0f} s: mean episode {results['first_mean_episode_s']:.2f} s "
        f"-> {results['last_mean_episode_s']:.2f} s; deterministic eval {results['eval_mean_s']:.2f} s "
        f"({results['eval_full_episodes']:.0%} full episodes); with 100 N pushes: PPO "
        f"{results['eval_pushed_mean_s']['ppo']:.2f} s, PD stand {results['eval_pushed_mean_s']['pd_stand']:.2f} s"
    )


if __name__ == "__main__":
    main()
