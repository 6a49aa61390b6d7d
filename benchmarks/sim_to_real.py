"""Sim-to-real tools, measured: robustness to perturbed dynamics, action smoothness, safety.

Source: [sources: parallel robots], sections 7 and 8. Every policy here was
trained on the nominal simulator (or under the source's randomisation, the ``_dr``
policies); each is then evaluated on a *perturbed* one, the stand-in for the real robot.

1. **Humanoid robustness** (standing under the chapter's 100 N pushes every 2 s): the PD
   stand, PPO trained without randomisation (``humanoid_ppo_stand.pt``) and PPO trained
   with it (``humanoid_ppo_stand_dr.pt``), on: nominal, heavier torso (x1.3), friction
   x0.5, a 2-step actuator delay, sensor noise, stronger pushes (150 N) and all at once.
   Metric: fraction of 10 s episodes survived, mean time standing.
2. **Stewart robustness** (the circle): IK+PD and the SAC checkpoint ``stewart_sac.pt``
   (trained without randomisation, if present) on: nominal, payload 2 -> 4 kg, leg
   friction (damping) x0.5, delay 2 steps, sensor noise, 20 N pushes on the platform.
   Metric: RMS position error (mm) and the fraction of episodes ended early.
3. **Action smoothness**: mean |a_t - a_{t-1}| per joint and step of the command that
   reaches the robot, for the standing PPO, with and without the low-pass filter, and
   the PPO trained with the action-rate penalty (``humanoid_ppo_stand_smooth.pt``).
4. **Safety layer** on the Stewart platform: a random policy (the worst a policy can do)
   with and without ``stewart_safety_layer``: episodes ended early, share of steps on
   the fallback, largest command sent.
5. **Curriculum ladder**: IK+PD's RMS error at each stage of ``TrajectoryCurriculum``
   (how hard each stage is); **observation scales** of the Stewart platform: the spread of
   the entries' standard deviations in raw SI units, with the env's fixed scales, and after
   a running mean/std normaliser (why 7.2 calls normalisation "critical").

    python benchmarks/sim_to_real.py            # writes benchmarks/results/sim_to_real.{json,png}
    python benchmarks/sim_to_real.py --quick    # a smoke run with 2 episodes per cell
"""

from __future__ import annotations

import argparse
import functools
import json
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

import course_lib  # noqa: F401  (registers the environments)
from course_lib import experiments
from course_lib.agents import load_policy
from course_lib.agents.normalizers import RunningMeanStd
from course_lib.controllers.ik_pd import IKPDController
from course_lib.controllers.pd_stand import PDStandController
from course_lib.envs.stewart_training import TrajectoryCurriculum, stewart_safety_layer
from course_lib.envs.wrappers import (
    ActionDelay,
    ActionLowPass,
    ActionRecorder,
    FixedPerturbation,
    ObservationNoise,
    RandomPushes,
)
from course_lib.experiments.humanoid import EVAL_PUSHES
from course_lib.records import result_header, save_figure, write_result

torch.set_num_threads(1)
CHECKPOINTS = Path(course_lib.__file__).resolve().parent / "checkpoints"
HUMANOID = "course_lib/HumanoidStand-v0"
STEWART = "course_lib/Stewart-v0"
# The Stewart rows of the experiment matrix set the env (force limit, damping, scales): every
# Stewart policy here is evaluated on those settings, and a checkpoint trained on others is skipped.
STEWART_KWARGS = dict(experiments.get("stewart", "sac").env_kwargs)
SEED = 2000  # evaluation seeds SEED, SEED + 1, ...: none of them seen in training

# Perturbations: name -> (gym.make overrides, list of wrappers applied in order).
HUMANOID_CONDITIONS = {
    "nominal": ({}, []),
    "torso x1.3": ({}, [functools.partial(FixedPerturbation, mass_scale={"torso": 1.3})]),
    "friction x0.5": ({}, [functools.partial(FixedPerturbation, friction_scale=0.5)]),
    "delay 2 steps": ({}, [functools.partial(ActionDelay, delay=2)]),
    "noise 0.02": ({}, [functools.partial(ObservationNoise, std=0.02)]),
    "pushes 150 N": ({"push_force": 150.0}, []),
    "all at once": (
        {},
        [
            functools.partial(FixedPerturbation, mass_scale={"torso": 1.3}, friction_scale=0.5),
            functools.partial(ActionDelay, delay=2),
            functools.partial(ObservationNoise, std=0.02),
        ],
    ),
}
STEWART_CONDITIONS = {
    "nominal": ({}, []),
    "payload 2->4 kg": ({}, [functools.partial(FixedPerturbation, mass_scale={"platform": 7.0 / 5.0})]),
    "leg friction x0.5": ({}, [functools.partial(FixedPerturbation, damping_scale=0.5)]),
    "delay 2 steps": ({}, [functools.partial(ActionDelay, delay=2)]),
    "noise 0.05": ({}, [functools.partial(ObservationNoise, std=0.05)]),
    "pushes 20 N": ({}, [functools.partial(RandomPushes, body="platform", force=20.0, interval=100, duration=5)]),
}


def run_episodes(make_env, make_policy, episodes, seed=SEED):
    """Play ``episodes`` seeded episodes; per episode: length, fell/ended early, RMS error,
    mean action change of what reached the robot, safety overrides, largest command."""
    rows = []
    for i in range(episodes):
        env, recorder = make_env()
        act = make_policy(env)
        obs, info = env.reset(seed=seed + i)
        if hasattr(act, "reset"):
            act.reset()
        steps, terminated, sq_error, overrides = 0, False, 0.0, 0
        while True:
            obs, _, terminated, truncated, info = env.step(act.act(obs))
            steps += 1
            sq_error += info.get("position_error", 0.0) ** 2
            overrides += bool(info.get("safety_override", False))
            if terminated or truncated:
                break
        actions = np.array(recorder.actions)
        rows.append(
            {
                "steps": steps,
                "ended_early": bool(terminated),
                "rms_error_mm": 1000 * np.sqrt(sq_error / steps),
                "action_change": recorder.mean_action_change(),
                "override_share": overrides / steps,
                "max_abs_command": float(np.abs(actions).max()),
            }
        )
        env.close()
    return rows


def summary(rows, dt):
    return {
        "episodes": len(rows),
        "survived": float(np.mean([not r["ended_early"] for r in rows])),
        "mean_time_s": float(np.mean([r["steps"] for r in rows]) * dt),
        "rms_error_mm": float(np.mean([r["rms_error_mm"] for r in rows])),
        "action_change": float(np.mean([r["action_change"] for r in rows])),
        "override_share": float(np.mean([r["override_share"] for r in rows])),
        "max_abs_command": float(np.max([r["max_abs_command"] for r in rows])),
    }


def env_factory(env_id, kwargs, wrappers, outer=()):
    """Recorder innermost (it sees what the robot receives), then perturbations, then ``outer``."""

    def make():
        recorder = ActionRecorder(gym.make(env_id, **kwargs))
        env = recorder
        for wrap in list(wrappers) + list(outer):
            env = wrap(env)
        return env, recorder

    return make


class Fixed:
    """A loaded policy behind the ``act``/``reset`` interface, deterministic; ``action_wrapper``
    (an action wrapper of the policy's training env) turns its actions into the robot's."""

    def __init__(self, policy, action_wrapper=None):
        self.policy, self.action_wrapper = policy, action_wrapper

    def act(self, obs):
        action = self.policy.act(obs, deterministic=True)
        return action if self.action_wrapper is None else self.action_wrapper.action(action)


class Random:
    def __init__(self, env, seed=0):
        self.space, self.rng = env.action_space, np.random.default_rng(seed)

    def act(self, obs):
        return self.rng.uniform(self.space.low, self.space.high).astype(np.float32)


def humanoid_policies():
    out = {"PD stand": lambda env: PDStandController(env)}
    for name, label in (
        ("humanoid_ppo_stand", "PPO (no randomisation)"),
        ("humanoid_ppo_stand_dr", "PPO (randomised)"),
    ):
        path = CHECKPOINTS / f"{name}.pt"
        if path.exists():
            policy = Fixed(load_policy(path))
            out[label] = lambda env, p=policy: p
    return out


def stewart_policies(skipped):
    out = {"IK+PD": lambda env: IKPDController(env)}
    for path in sorted(CHECKPOINTS.glob("stewart_*.pt")):
        record = path.with_suffix(".json")
        trained_on = json.loads(record.read_text()).get("env_kwargs") if record.exists() else None
        if trained_on != STEWART_KWARGS:
            skipped[path.name] = f"trained on env settings {trained_on}, not the matrix's {STEWART_KWARGS}"
            continue
        policy = Fixed(load_policy(path), action_wrapper=_action_menu(path.stem))
        out[path.stem] = lambda env, p=policy: p
    return out


def _action_menu(name):
    """A discrete policy's action wrapper (DQN's DiscretizeAction), so that its index becomes the
    platform's six force commands; None for a continuous policy."""
    rows = {e.name: e for e in experiments.all_experiments()}
    if name not in rows:
        return None
    env = rows[name].make_env()
    while isinstance(env, gym.Wrapper) and not isinstance(env, gym.ActionWrapper):
        env = env.env
    return env if isinstance(env, gym.ActionWrapper) else None


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="2 episodes per cell (a smoke run)")
    parser.add_argument("--episodes", type=int, default=10, help="episodes per humanoid cell")
    args = parser.parse_args()
    n_h = 2 if args.quick else args.episodes
    n_s = 2 if args.quick else 5
    start = time.time()
    name = "sim_to_real_quick" if args.quick else "sim_to_real"
    h_dt = gym.make(HUMANOID).unwrapped.dt
    s_dt = gym.make(STEWART).unwrapped.config.dt
    results = {
        **result_header(name, seeds=f"{SEED}..", torch_threads=1),
        "budget": {
            "humanoid_episodes_per_cell": n_h,
            "stewart_episodes_per_cell": n_s,
            "first_seed": SEED,
            "humanoid_pushes": EVAL_PUSHES,
        },
    }

    # 1. humanoid robustness
    table = {}
    for label, make_policy in humanoid_policies().items():
        table[label] = {}
        for cond, (kwargs, wrappers) in HUMANOID_CONDITIONS.items():
            make = env_factory(HUMANOID, {**EVAL_PUSHES, **kwargs}, wrappers)
            table[label][cond] = summary(run_episodes(make, make_policy, n_h), h_dt)
            print(f"humanoid {label:24s} {cond:16s} survived {table[label][cond]['survived']:.0%}", flush=True)
    results["humanoid_robustness"] = table

    # 2. Stewart robustness
    table, skipped = {}, {}
    for label, make_policy in stewart_policies(skipped).items():
        table[label] = {}
        for cond, (kwargs, wrappers) in STEWART_CONDITIONS.items():
            make = env_factory(STEWART, {**STEWART_KWARGS, **kwargs}, wrappers)
            table[label][cond] = summary(run_episodes(make, make_policy, n_s), s_dt)
            print(
                f"stewart {label:12s} {cond:18s} rms {table[label][cond]['rms_error_mm']:.2f} mm "
                f"ended early {1 - table[label][cond]['survived']:.0%}",
                flush=True,
            )
    results["stewart_robustness"] = table
    results["stewart_env_kwargs"] = STEWART_KWARGS
    results["stewart_checkpoints_skipped"] = skipped

    # 3. action smoothness (humanoid, under the evaluation pushes)
    smooth = {}
    variants = [
        ("PPO", "humanoid_ppo_stand", ()),
        ("PPO + low-pass (alpha 0.5)", "humanoid_ppo_stand", (functools.partial(ActionLowPass, alpha=0.5),)),
        ("PPO + rate penalty", "humanoid_ppo_stand_smooth", ()),
        ("PPO + rate penalty + low-pass", "humanoid_ppo_stand_smooth", (functools.partial(ActionLowPass, alpha=0.5),)),
    ]
    for label, name, outer in variants:
        path = CHECKPOINTS / f"{name}.pt"
        if not path.exists():
            continue
        policy = Fixed(load_policy(path))
        make = env_factory(HUMANOID, dict(EVAL_PUSHES), [], outer)
        smooth[label] = summary(run_episodes(make, lambda env, p=policy: p, n_h), h_dt)
        print(f"smoothness {label:32s} mean |da| {smooth[label]['action_change']:.4f}", flush=True)
    results["humanoid_action_smoothness"] = smooth
    # The same filter on the Stewart platform, where sensor noise makes IK+PD's D term chatter.
    smooth = {}
    for label, outer in (
        ("IK+PD, noise 0.05", ()),
        ("IK+PD, noise 0.05 + low-pass (alpha 0.5)", (functools.partial(ActionLowPass, alpha=0.5),)),
    ):
        make = env_factory(STEWART, dict(STEWART_KWARGS), [functools.partial(ObservationNoise, std=0.05)], outer)
        smooth[label] = summary(run_episodes(make, lambda env: IKPDController(env), n_s), s_dt)
        print(
            f"smoothness {label:42s} mean |da| {smooth[label]['action_change']:.4f} "
            f"rms {smooth[label]['rms_error_mm']:.2f} mm",
            flush=True,
        )
    results["stewart_action_smoothness"] = smooth

    # 4. the safety layer on the Stewart platform, with a random policy
    safety = {}
    guard = functools.partial(stewart_safety_layer, fallback=IKPDController)
    for label, outer in (("random policy", ()), ("random policy + safety layer", (guard,))):
        make = env_factory(STEWART, dict(STEWART_KWARGS), [], outer)
        safety[label] = summary(run_episodes(make, lambda env: Random(env), n_s), s_dt)
        print(f"safety {label:30s} ended early {1 - safety[label]['survived']:.0%}", flush=True)
    results["stewart_safety"] = safety

    # 5. curriculum ladder and observation scales
    ladder = {}
    for k, stage in enumerate(("hold", "slow", "full")):
        make = env_factory(
            STEWART, dict(STEWART_KWARGS), [], (functools.partial(TrajectoryCurriculum, stage=k, promote_below=None),)
        )
        ladder[stage] = summary(run_episodes(make, lambda env: IKPDController(env), n_s), s_dt)
    results["stewart_curriculum_ikpd"] = ladder

    # Spread of the observation entries' std under IK+PD: raw SI units, the env's fixed scales
    # (typical sizes: 1 cm of error reads 1.0), and a running normaliser (the agents' RunningMeanStd,
    # as in ObservationNormalization: statistics learned on one episode, applied to the next).
    def episode_obs(normalize_obs, seed, steps=500):
        env = gym.make(STEWART, **{**STEWART_KWARGS, "normalize_obs": normalize_obs})
        controller = IKPDController(env)
        obs, _ = env.reset(seed=seed)
        seen = [obs]
        for _ in range(steps):
            obs, *_ = env.step(controller.act(obs))
            seen.append(obs)
        return np.array(seen, dtype=np.float64)

    def spread(observations):
        std = observations.std(0)
        std = std[std > 1e-12]  # entries that never change here (e.g. the circle's target angles) say nothing
        return {
            "min_std": float(std.min()),
            "max_std": float(std.max()),
            "ratio_max_over_min": float(std.max() / std.min()),
        }

    rms = RunningMeanStd((24,))
    rms.update(episode_obs(False, SEED))
    scales = {
        "raw": spread(episode_obs(False, SEED + 1)),
        "env scales": spread(episode_obs(True, SEED + 1)),
        "running normaliser": spread(rms.normalize(episode_obs(False, SEED + 1)).astype(np.float64)),
    }
    results["stewart_observation_scales"] = scales

    results["wall_time_s"] = round(time.time() - start, 1)
    path = write_result(name, results, indent=2)
    save_figure(plot(results), name, dpi=100)
    print(f"wrote {path} in {results['wall_time_s']} s")


def plot(results):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    for ax, key, metric, ylabel in (
        (axes[0], "humanoid_robustness", "survived", "humanoid: 10 s episodes survived"),
        (axes[1], "stewart_robustness", "rms_error_mm", "Stewart: RMS position error (mm)"),
    ):
        table = results[key]
        conds = list(next(iter(table.values())).keys())
        width = 0.8 / max(1, len(table))
        for k, (label, row) in enumerate(table.items()):
            ax.bar(np.arange(len(conds)) + k * width, [row[c][metric] for c in conds], width, label=label)
        ax.set_xticks(np.arange(len(conds)) + 0.4 - width / 2, conds, rotation=35, ha="right", fontsize=8)
        ax.set_ylabel(ylabel)
        ax.legend(fontsize=7)
    smooth = results["humanoid_action_smoothness"]
    axes[2].barh(list(smooth), [v["action_change"] for v in smooth.values()], color="tab:purple")
    axes[2].set_xlabel("mean |a_t - a_{t-1}| per joint and step")
    axes[2].tick_params(axis="y", labelsize=8)
    fig.suptitle("Sim-to-real tools on perturbed dynamics (shared 2-core machine)")
    fig.tight_layout()
    return fig


if __name__ == "__main__":
    main()
