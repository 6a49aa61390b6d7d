"""Humanoid baselines: how long the PD stand lasts, and what the env costs over the physics.

1. PD stand (``course_lib.controllers.pd_stand``) on ``HumanoidStand-v0``, episodes of
   10 s (seeds 0..9): unperturbed, then with a horizontal push of fixed force in a random
   direction every 2 s, lasting 0.1 s, for a range of forces. Reported: time standing
   (s) per episode, mean and minimum, and the share of episodes that last the full 10 s.
   A uniformly random policy is the reference at the other end.
2. Step rate: ``HumanoidEnv.step`` against raw ``mujoco.mj_step`` on the same model for
   the same number of physics steps (``frame_skip`` = 4 per env step), with the same
   action sequence (the PD stand plus uniform noise of +-0.3, resetting on a fall).
   Blocks of the two loops alternate and the median of the block ratios is reported,
   since the machine is shared. The aim is an env cost of at most 1.5x the physics.

    python benchmarks/humanoid_baselines.py    # writes benchmarks/results/humanoid_baselines.{json,png}
"""

from __future__ import annotations

import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import mujoco
import numpy as np

import course_lib  # noqa: F401  (registers the environments)
from course_lib.controllers.pd_stand import PDStandController
from course_lib.controllers.random_policy import RandomPolicy
from course_lib.envs.humanoid import HumanoidEnv
from course_lib.records import result_header, save_figure, write_result

try:  # the project's rule for benchmarks; torch itself is not used here
    import torch

    torch.set_num_threads(1)
except ImportError:  # pragma: no cover
    pass

ENV_ID = "course_lib/HumanoidStand-v0"
SEEDS = list(range(10))
PUSH_INTERVAL_S, PUSH_DURATION_S = 2.0, 0.1
PUSH_FORCES = [25.0, 50.0, 75.0, 100.0, 150.0, 200.0, 300.0]  # N
RATE_BLOCKS, RATE_STEPS = 7, 1500  # alternating blocks of env steps
NOISE = 0.3  # action noise for the step-rate runs


def stand_times(policy_factory, **env_kwargs):
    """Seconds standing in each episode (10 s = stood the whole episode)."""
    env = gym.make(ENV_ID, **env_kwargs)
    times = []
    for seed in SEEDS:
        policy = policy_factory(env, seed)
        obs, _ = env.reset(seed=seed)
        while True:
            obs, _, terminated, truncated, info = env.step(policy.act(obs))
            if terminated or truncated:
                break
        times.append(round(float(info["time"]), 3))
    env.close()
    return times


def summary(times, episode_s):
    t = np.array(times)
    return {
        "times_s": times,
        "mean_s": float(t.mean()),
        "min_s": float(t.min()),
        "max_s": float(t.max()),
        "full_episodes": float(np.mean(t >= episode_s - 1e-9)),
    }


def step_rate():
    """Median over alternating blocks of (env step time) / (same physics by raw mj_step)."""
    env = HumanoidEnv()
    rng = np.random.default_rng(0)
    actions = np.clip(rng.uniform(-NOISE, NOISE, (RATE_STEPS, env.n_joints)), -1, 1)
    targets = np.array([env.action_to_targets(a) for a in actions])
    wrapped = gym.make(ENV_ID)
    m, d, skip, min_h = env.model, env.data, env.config.frame_skip, env.config.min_torso_height

    def raw_block():
        mujoco.mj_resetDataKeyframe(m, d, env._key)
        t0 = time.perf_counter()
        for q in targets:
            d.ctrl[:] = q
            mujoco.mj_step(m, d, skip)
            if d.qpos[2] < min_h:
                mujoco.mj_resetDataKeyframe(m, d, env._key)
        return time.perf_counter() - t0

    def env_block(e):
        e.reset(seed=0)
        t0 = time.perf_counter()
        for a in actions:
            _, _, terminated, truncated, _ = e.step(a)
            if terminated or truncated:
                e.reset()
        return time.perf_counter() - t0

    raw, env_t, wrapped_t = [], [], []
    for _ in range(RATE_BLOCKS):
        raw.append(raw_block())
        env_t.append(env_block(env))
        wrapped_t.append(env_block(wrapped))
    raw, env_t, wrapped_t = map(np.array, (raw, env_t, wrapped_t))
    per = 1e6 / RATE_STEPS
    return {
        "env_steps_per_block": RATE_STEPS,
        "blocks": RATE_BLOCKS,
        "physics_steps_per_env_step": skip,
        "raw_mj_step_us_per_env_step": float(np.median(raw) * per),
        "env_step_us": float(np.median(env_t) * per),
        "gym_make_env_step_us": float(np.median(wrapped_t) * per),
        "ratio_env_over_physics": float(np.median(env_t / raw)),
        "ratio_gym_make_over_physics": float(np.median(wrapped_t / raw)),
        "env_steps_per_second": float(RATE_STEPS / np.median(env_t)),
        "aim_ratio_at_most": 1.5,
    }


def plot(results):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
    forces = [0.0] + PUSH_FORCES
    rows = [results["unperturbed"]] + [results["pushes"][str(f)] for f in PUSH_FORCES]
    mean = [r["mean_s"] for r in rows]
    lo = [r["mean_s"] - r["min_s"] for r in rows]
    hi = [r["max_s"] - r["mean_s"] for r in rows]
    ax1.errorbar(forces, mean, yerr=[lo, hi], marker="o", capsize=3, label="PD stand (min-max)")
    ax1.axhline(results["random_policy"]["mean_s"], color="grey", ls="--", label="random policy")
    ax1.set(
        xlabel=f"push force (N), every {PUSH_INTERVAL_S:g} s for {PUSH_DURATION_S:g} s",
        ylabel="time standing (s)",
        ylim=(0, 10.5),
        title=f"PD stand, {len(SEEDS)} episodes of 10 s",
    )
    ax1.legend(loc="upper right")
    r = results["step_rate"]
    ax2.bar(
        ["raw mj_step x4", "env.step", "gym.make env.step"],
        [r["raw_mj_step_us_per_env_step"], r["env_step_us"], r["gym_make_env_step_us"]],
        color=["grey", "tab:blue", "tab:cyan"],
    )
    ax2.set(
        ylabel="microseconds per env step (20 ms of robot time)",
        title=f"env / physics = {r['ratio_env_over_physics']:.2f} (aim <= 1.5)",
    )
    fig.suptitle("Humanoid baselines (shared 2-core machine)", fontsize=10)
    fig.tight_layout()
    return fig


def main():
    start = time.time()
    pd = lambda env, seed: PDStandController(env)  # noqa: E731
    probe = gym.make(ENV_ID).unwrapped
    episode_s = probe.config.episode_seconds
    results = {
        **result_header("humanoid_baselines", seeds=SEEDS, mujoco=mujoco.__version__),
        "env_id": ENV_ID,
        "budget": {
            "seeds": SEEDS,
            "episode_s": episode_s,
            "control_hz": 1.0 / probe.dt,
            "push_interval_s": PUSH_INTERVAL_S,
            "push_duration_s": PUSH_DURATION_S,
            "push_forces_n": PUSH_FORCES,
            "robot_mass_kg": probe.weight / 9.81,
        },
        "unperturbed": summary(stand_times(pd), episode_s),
        "pushes": {
            str(f): summary(
                stand_times(pd, push_interval_s=PUSH_INTERVAL_S, push_force=f, push_duration_s=PUSH_DURATION_S),
                episode_s,
            )
            for f in PUSH_FORCES
        },
        "random_policy": summary(stand_times(RandomPolicy), episode_s),
        "step_rate": step_rate(),
    }
    results["wall_time_s"] = round(time.time() - start, 1)
    path = write_result("humanoid_baselines", results, indent=2)
    save_figure(plot(results), "humanoid_baselines")
    print(
        f"PD stand unperturbed: mean {results['unperturbed']['mean_s']:.2f} s, "
        f"full episodes {results['unperturbed']['full_episodes']:.0%}"
    )
    for f in PUSH_FORCES:
        p = results["pushes"][str(f)]
        print(
            f"  pushes of {f:5.0f} N: mean {p['mean_s']:.2f} s (min {p['min_s']:.2f}), "
            f"full episodes {p['full_episodes']:.0%}"
        )
    print(f"random policy: mean {results['random_policy']['mean_s']:.2f} s")
    r = results["step_rate"]
    print(
        f"step: raw physics {r['raw_mj_step_us_per_env_step']:.1f} us, env {r['env_step_us']:.1f} us "
        f"(ratio {r['ratio_env_over_physics']:.2f}), gym.make {r['gym_make_env_step_us']:.1f} us "
        f"(ratio {r['ratio_gym_make_over_physics']:.2f})"
    )
    print(f"wrote {path} in {results['wall_time_s']} s")


if __name__ == "__main__":
    main()
