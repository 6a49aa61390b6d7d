"""Stewart platform baselines: IK+PD tracking error, and what the env costs over the physics.

1. IK+PD (``course_lib.controllers.ik_pd``) on ``Stewart-v0``, full 1000-step episodes
   (10 s) with seeds 0..9, on each target trajectory (circle, figure-eight, sinusoid,
   point-to-point). Reported: the episode RMS position error (mm) and orientation error
   (mrad) from ``info``, mean and worst over the seeds, the return and the number of
   early terminations. Two variants show what the classical controller owes to its
   model: without gravity compensation, and with a 10 kg payload it does not know about;
   a third runs it on the platform with counterbalance springs (``counterbalance=True``).
   Zero and uniformly random actions are the reference at the other end.
2. Step rate: ``StewartEnv.step`` against raw ``mujoco.mj_step`` on the same model for
   the same physics steps (``frame_skip`` = 5 per env step), with the same action
   sequence (IK+PD plus uniform noise of +-0.05). Blocks of the loops alternate and the
   median of the block ratios is reported, since the machine is shared. The aim is an
   env cost of at most 1.5x the physics.

    python benchmarks/stewart_baselines.py    # writes benchmarks/results/stewart_baselines.{json,png}
"""

from __future__ import annotations

import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

import course_lib  # noqa: E402,F401  (registers the environments)
from course_lib.controllers.ik_pd import IKPDController  # noqa: E402
from course_lib.controllers.random_policy import RandomPolicy  # noqa: E402
from course_lib.envs.stewart import StewartEnv  # noqa: E402
from course_lib.records import result_header, save_figure, write_result  # noqa: E402

try:  # the project's rule for benchmarks; torch itself is not used here
    import torch

    torch.set_num_threads(1)
except ImportError:  # pragma: no cover
    pass

SEEDS = list(range(10))
TRAJECTORIES = ["circle", "figure_eight", "sinusoid", "point_to_point"]
UNKNOWN_PAYLOAD = 10.0  # kg, the payload the "model mismatch" variant carries but does not model
RATE_BLOCKS, RATE_STEPS = 7, 2000
NOISE = 0.05


class _Zero:
    def act(self, obs):
        return np.zeros(6, dtype=np.float32)


def episodes(make_policy, trajectory, env_kwargs=None, keep_path=False):
    env = StewartEnv(**(env_kwargs or {}))
    rows, path = [], None
    for seed in SEEDS:
        policy = make_policy(env, seed)
        obs, _ = env.reset(seed=seed, options={"trajectory": trajectory})
        if hasattr(policy, "reset"):
            policy.reset()
        total, xy, err = 0.0, [], []
        while True:
            obs, reward, terminated, truncated, info = env.step(policy.act(obs))
            total += reward
            if keep_path and seed == SEEDS[0]:
                xy.append(env.platform_pose()[0].copy())
                err.append(info["position_error"])
            if terminated or truncated:
                break
        rows.append(
            {
                "seed": seed,
                "rms_position_mm": 1000 * info["rms_position_error"],
                "rms_orientation_mrad": 1000 * info["rms_orientation_error"],
                "return": total,
                "steps": info["episode_steps"],
                "terminated": bool(terminated),
            }
        )
        if keep_path and seed == SEEDS[0]:
            path = {"actual": np.array(xy), "target": env.targets[1 : len(xy) + 1, :3].copy(), "error": np.array(err)}
    return rows, path


def summary(rows):
    pos = [r["rms_position_mm"] for r in rows]
    return {
        "rms_position_mm_mean": float(np.mean(pos)),
        "rms_position_mm_max": float(np.max(pos)),
        "rms_orientation_mrad_mean": float(np.mean([r["rms_orientation_mrad"] for r in rows])),
        "return_mean": float(np.mean([r["return"] for r in rows])),
        "steps_mean": float(np.mean([r["steps"] for r in rows])),
        "terminated": int(sum(r["terminated"] for r in rows)),
        "episodes": rows,
    }


def step_rate():
    """Median over alternating blocks of (env step time) / (raw mj_step time, same physics)."""
    env = StewartEnv()
    ctrl = IKPDController(env)
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=0)
    actions = []
    for _ in range(RATE_STEPS):  # one recorded action sequence, replayed by both loops
        a = np.clip(ctrl.act(obs) + rng.uniform(-NOISE, NOISE, 6), -1, 1).astype(np.float32)
        actions.append(a)
        obs, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            obs, _ = env.reset(seed=0)
            ctrl.reset()
    wrapped = gym.make("course_lib/Stewart-v0")
    model, data, skip = env.model, env.data, env.config.frame_skip
    ratios, ratios_made, env_us, raw_us, made_us = [], [], [], [], []

    def run_env(e):
        e.reset(seed=0)
        t0 = time.perf_counter()
        for a in actions:
            _, _, terminated, truncated, _ = e.step(a)
            if terminated or truncated:
                e.reset(seed=0)
        return (time.perf_counter() - t0) / len(actions)

    for _ in range(RATE_BLOCKS):
        t_env = run_env(env)
        env.reset(seed=0)  # the same start state for the raw loop
        t0 = time.perf_counter()
        for a in actions:
            data.ctrl[:] = a
            mujoco.mj_step(model, data, nstep=skip)
        t_raw = (time.perf_counter() - t0) / len(actions)
        t_made = run_env(wrapped)
        ratios.append(t_env / t_raw)
        ratios_made.append(t_made / t_raw)
        env_us.append(1e6 * t_env)
        raw_us.append(1e6 * t_raw)
        made_us.append(1e6 * t_made)
    return {
        "frame_skip": skip,
        "steps_per_block": RATE_STEPS,
        "blocks": RATE_BLOCKS,
        "env_step_us_median": float(np.median(env_us)),
        "raw_mj_step_x5_us_median": float(np.median(raw_us)),
        "gym_make_step_us_median": float(np.median(made_us)),
        "ratio_env_over_physics_median": float(np.median(ratios)),
        "ratio_gym_make_over_physics_median": float(np.median(ratios_made)),
        "ratios": [round(r, 3) for r in ratios],
        "env_steps_per_s": float(1e6 / np.median(env_us)),
    }


def plot(paths, results):
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    for ax, name in zip(axes[:2], ["circle", "figure_eight"], strict=True):
        p = paths[name]
        ax.plot(1000 * p["target"][:, 0], 1000 * p["target"][:, 1], color="goldenrod", lw=3, label="target")
        ax.plot(1000 * p["actual"][:, 0], 1000 * p["actual"][:, 1], color="crimson", lw=1, label="IK+PD")
        s = results["ik_pd"][name]
        ax.set_title(f"{name}: RMS {s['rms_position_mm_mean']:.2f} mm (10 seeds)")
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_aspect("equal")
        ax.legend(fontsize=8)
    ax = axes[2]
    t = np.arange(1, len(paths["circle"]["error"]) + 1) * 0.01
    ax.semilogy(t, 1000 * paths["circle"]["error"], label="IK+PD")
    ax.semilogy(t, 1000 * paths["circle_mismatch"]["error"], label=f"IK+PD, {UNKNOWN_PAYLOAD:g} kg unmodelled payload")
    ax.semilogy(t, 1000 * paths["circle_no_gravity"]["error"], label="PD without gravity compensation")
    ax.axhline(10, color="grey", ls="--", lw=0.8, label="bonus tolerance (1 cm)")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("position error (mm)")
    ax.set_title("circle, seed 0")
    ax.legend(fontsize=7)
    fig.suptitle("Stewart platform baselines (shared 2-core machine)", fontsize=10)
    fig.tight_layout()
    return fig


def main():
    t_start = time.perf_counter()
    results = {
        **result_header("stewart_baselines", seeds=SEEDS, mujoco=mujoco.__version__),
        "source": "[sources: parallel robots], sections 3 and 5",
        "episode_steps": StewartEnv().config.max_episode_steps,
        "ik_pd": {},
        "variants": {},
        "references": {},
    }
    paths = {}
    ik = lambda env, seed: IKPDController(env)  # noqa: E731
    for name in TRAJECTORIES:
        rows, path = episodes(ik, name, keep_path=True)
        results["ik_pd"][name] = summary(rows)
        paths[name] = path
        print(f"IK+PD {name:15s} RMS {results['ik_pd'][name]['rms_position_mm_mean']:.3f} mm")

    def mismatch(env, seed):  # the controller's model keeps the default 2 kg payload
        ctrl = IKPDController(env)
        ctrl.mass = IKPDController(StewartEnv()).mass
        return ctrl

    rows, paths["circle_mismatch"] = episodes(mismatch, "circle", {"payload_mass": UNKNOWN_PAYLOAD}, keep_path=True)
    results["variants"][f"circle_unmodelled_{UNKNOWN_PAYLOAD:g}kg_payload"] = summary(rows)
    rows, paths["circle_no_gravity"] = episodes(
        lambda env, seed: IKPDController(env, gravity_compensation=False), "circle", keep_path=True
    )
    results["variants"]["circle_no_gravity_compensation"] = summary(rows)
    rows, _ = episodes(ik, "circle", {"counterbalance": True})
    results["variants"]["circle_with_counterbalance_springs"] = summary(rows)
    results["references"]["zero_action_circle_with_counterbalance"] = summary(
        episodes(lambda env, seed: _Zero(), "circle", {"counterbalance": True})[0]
    )
    results["references"]["zero_action_circle"] = summary(episodes(lambda env, seed: _Zero(), "circle")[0])
    results["references"]["random_action_circle"] = summary(episodes(RandomPolicy, "circle")[0])
    for k, v in {**results["variants"], **results["references"]}.items():
        print(
            f"{k:40s} RMS {v['rms_position_mm_mean']:.2f} mm, steps {v['steps_mean']:.0f}, terminated {v['terminated']}"
        )
    results["step_rate"] = step_rate()
    print("step rate", {k: v for k, v in results["step_rate"].items() if k != "ratios"})
    results["wall_time_s"] = round(time.perf_counter() - t_start, 1)
    path = write_result("stewart_baselines", results, indent=2)
    save_figure(plot(paths, results), "stewart_baselines")
    print(f"wrote {path} in {results['wall_time_s']} s")


if __name__ == "__main__":
    main()
