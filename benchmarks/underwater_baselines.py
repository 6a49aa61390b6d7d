"""Underwater robot baselines and step rate: the classical rows of the source's Table 4.

Runs, on seeds 0..99 through ``course_lib.evaluate``:

- the scripted controller, discrete (``Underwater-v0``) and continuous
  (``UnderwaterContinuous-v0``);
- two reference policies: doing nothing (free fall) and uniformly random actions.

For each it reports the soft-landing success rate (``info["success"]``), the source's own
success test (episode return above 300, section 4.2), mean return, mean steps, crash rate,
waypoints passed and landing speed. Manual control (the source's keyboard row, 10%) needs a
person at the keyboard and is not measured here.

Then it measures env steps per second on one core (random actions, resetting at episode
ends), raw and through ``gym.make``.

    python benchmarks/underwater_baselines.py            # writes benchmarks/results/underwater_baselines.{json,png}
"""

from __future__ import annotations

import os
import time

import gymnasium as gym
import numpy as np

import course_lib
from course_lib.controllers.random_policy import RandomPolicy
from course_lib.controllers.underwater_scripted import UnderwaterScriptedController
from course_lib.records import result_header, save_figure, write_result

EPISODES, SEED = 100, 0
RATE_STEPS, RATE_REPEATS = 50_000, 3
IDS = {"discrete": "course_lib/Underwater-v0", "continuous": "course_lib/UnderwaterContinuous-v0"}
SOURCE_TABLE_4 = {
    "keyboard": {"success_rate": 0.10, "average_reward": -1072.3},
    "DQN": {"success_rate": 0.0, "average_reward": -300.4},
    "PPO": {"success_rate": 0.84, "average_reward": 401.3},
}


def policies(kind, env):
    yield "scripted", UnderwaterScriptedController(env)
    yield "free fall", (lambda obs: 0) if kind == "discrete" else (lambda obs: np.zeros(3, dtype=np.float32))
    yield "random", RandomPolicy(env.action_space, SEED)


def summarise(result, success_return):
    returns = np.array(result.returns)
    return {
        "episodes": result.episodes,
        "success_rate": result.success_rate,  # soft landing within tolerance of the flag
        "return_above_300_rate": float(np.mean(returns > success_return)),  # the source's definition
        "mean_return": result.mean_return,
        "std_return": result.std_return,
        "mean_steps": result.mean_steps,
        "crash_rate": result.collision_rate,
        "out_of_bounds_rate": result.extra.get("out_of_bounds", float("nan")),
        "mean_waypoints_passed": result.extra.get("waypoints_passed", float("nan")),
        "mean_landing_speed": result.extra.get("landing_speed", float("nan")),
        "mean_final_distance": result.extra.get("distance", float("nan")),
    }


def step_rate(env_id, raw):
    env = gym.make(env_id)
    if raw:
        env = env.unwrapped
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(1000)]
    rates = []
    for _ in range(RATE_REPEATS):
        env.reset(seed=0)
        start = time.perf_counter()
        for i in range(RATE_STEPS):
            _, _, terminated, truncated, _ = env.step(actions[i % 1000])
            if terminated or truncated:
                env.reset()
        rates.append(RATE_STEPS / (time.perf_counter() - start))
    return {"median": float(np.median(rates)), "all": rates}


def trajectories(env_id, n=8):
    """A few scripted flights, for the plot."""
    env = gym.make(env_id)
    ctl = UnderwaterScriptedController(env)
    paths = []
    for seed in range(SEED, SEED + n):
        obs, _ = env.reset(seed=seed)
        base = env.unwrapped
        xy, done = [tuple(base.body.position)], False
        while not done:
            obs, _, terminated, truncated, info = env.step(ctl.act(obs))
            xy.append(tuple(base.body.position))
            done = terminated or truncated
        paths.append(
            {"xy": np.array(xy), "flag": base.target[0], "waypoints": base.waypoints.copy(), "success": info["success"]}
        )
    return paths


def plot(results, paths, config):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.2), gridspec_kw={"width_ratios": [1, 1.4]})
    labels, soft, above = [], [], []
    for kind, rows in results.items():
        for name, row in rows.items():
            labels.append(f"{name} ({kind})")
            soft.append(row["success_rate"])
            above.append(row["return_above_300_rate"])
    for name, row in SOURCE_TABLE_4.items():
        labels.append(f"{name} (source, 20 ep.)")
        soft.append(np.nan)
        above.append(row["success_rate"])
    x = np.arange(len(labels))
    ax1.bar(x - 0.2, soft, 0.4, label="soft landing on the flag")
    ax1.bar(x + 0.2, above, 0.4, label="return > 300 (source's test)")
    ax1.set_xticks(x, labels, fontsize=7, rotation=35, ha="right")
    ax1.set_ylabel(f"success rate ({EPISODES} episodes)")
    ax1.set_ylim(0, 1.05)
    ax1.legend(fontsize=8)
    ax1.set_title("Underwater-v0 baselines")
    for p in paths:
        colour = "tab:green" if p["success"] else "tab:red"
        ax2.plot(p["xy"][:, 0], p["xy"][:, 1], color=colour, lw=1)
        ax2.plot(p["waypoints"][:, 0], p["waypoints"][:, 1], "D", color="gold", ms=5, mec="k", mew=0.5)
        ax2.plot([p["flag"]], [0.0], "^", color="red", ms=8)
    ax2.axhline(0.0, color="tan", lw=3)
    ax2.set_xlim(0, config.world_width)
    ax2.set_ylim(-0.3, config.world_height)
    ax2.set_aspect("equal")
    ax2.set_title("scripted controller (discrete): 8 flights, green = success")
    ax2.set_xlabel("x (m)")
    ax2.set_ylabel("height (m)")
    fig.tight_layout()
    return fig


def main():
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:
        pass
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})  # one core
    header = result_header(
        "underwater_baselines",
        seeds=f"{SEED}..{SEED + EPISODES - 1}",
        cores_used=1,
        note="2-core machine shared with other engineers' jobs while measuring; "
        "step rates pinned to one core and may be lower than on an idle machine",
    )
    started = time.perf_counter()

    results = {}
    for kind, env_id in IDS.items():
        env = gym.make(env_id)
        success_return = env.unwrapped.config.success_return
        results[kind] = {}
        for name, policy in policies(kind, env):
            r = course_lib.evaluate(policy, env_id, episodes=EPISODES, seed=SEED, progress=False, name=name)
            results[kind][name] = summarise(r, success_return)
            row = results[kind][name]
            print(
                f"{kind:10s} {name:9s} success {row['success_rate']:.2f}  return>300 {row['return_above_300_rate']:.2f}"
                f"  mean return {row['mean_return']:8.1f}  steps {row['mean_steps']:6.1f}  crashes {row['crash_rate']:.2f}"
            )

    rates = {}
    for kind, env_id in IDS.items():
        for raw in (True, False):
            key = f"{kind}_{'raw' if raw else 'gym_make'}"
            rates[key] = step_rate(env_id, raw)
            print(f"steps/s {key:20s} {rates[key]['median']:9.0f}")

    config = gym.make(IDS["discrete"]).unwrapped.config
    save_figure(plot(results, trajectories(IDS["discrete"]), config), "underwater_baselines")
    out = {
        **header,
        "budget": {
            "episodes": EPISODES,
            "seeds": f"{SEED}..{SEED + EPISODES - 1}",
            "rate_steps": RATE_STEPS,
            "rate_repeats": RATE_REPEATS,
        },
        "success_definitions": {
            "success_rate": "info['success']: touchdown at most max_landing_speed, within target_tolerance of the flag, "
            "tilt at most max_landing_tilt_deg",
            "return_above_300_rate": "the source's (section 4.2): episode return above 300",
        },
        "results": results,
        "steps_per_second": rates,
        "step_rate_target": 10_000,
        "source_table_4": SOURCE_TABLE_4,
        "manual_control": "not measured: needs a person (source keyboard row: 10% success, average reward -1072.3)",
        "config": {k: v for k, v in vars(config).items()},
        "wall_seconds": round(time.perf_counter() - started, 1),
    }
    path = write_result("underwater_baselines", out, indent=2)
    print(f"wrote {path} and .png in {out['wall_seconds']} s")


if __name__ == "__main__":
    main()
