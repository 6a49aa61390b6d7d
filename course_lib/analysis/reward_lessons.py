"""The reward-engineering table of the Stewart source (001, section 7.1), one measured run per row.

| problem | symptom | solution |
|---|---|---|
| sparse reward | no learning progress | dense error-based penalty |
| no action penalty | chattering / oscillation | add lam |a|^2 or lam |delta a|^2 |
| reward hacking | agent finds loophole | add constraints, clip rewards |
| scale mismatch | orientation ignored | normalise and balance alpha, beta |

Each function below runs a few short episodes of simple, fixed policies (random actions,
IK+PD, IK+PD with a chattering dither, ...) under two rewards, the problem and its fix, and
returns the numbers that show the symptom. Nothing is trained, so each row takes a second
or two; ``steps`` sets the episode length (chapter 07 sizes it with ``course_lib.budget``).
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np

from course_lib.controllers.ik_pd import IKPDController
from course_lib.envs.stewart_rewards import PrecisionReward
from course_lib.envs.wrappers import ActionRatePenalty
from course_lib.experiments.stewart import ENV_KWARGS

ENV_ID = "course_lib/Stewart-v0"
SPARSE_TOL = 0.001  # m: the sparse reward pays +1 only within 1 mm ("+1 only at the exact target", 3.3)
DITHER = 0.3  # amplitude of the chattering added to IK+PD's command, alternating in sign each step


def make_env(steps: int, **reward: Any) -> gym.Env:
    if not isinstance(steps, (int, np.integer)) or steps < 1:
        raise ValueError(f"steps must be a positive integer, got {steps!r}")
    return gym.make(ENV_ID, **{**ENV_KWARGS, "max_episode_steps": int(steps), **reward})


def rollout(env: gym.Env, act: Any, seed: int = 0, trajectory: str = "circle") -> dict:
    """One episode of ``act(obs) -> action``: return, length, RMS errors, how much the command moves."""
    obs, _ = env.reset(seed=seed, options={"trajectory": trajectory})
    if hasattr(act, "__self__") and hasattr(act.__self__, "reset"):
        act.__self__.reset()
    ret, rewarded, sq_pos, sq_ori, rate, prev, n = 0.0, 0, 0.0, 0.0, 0.0, None, 0
    while True:
        a = np.asarray(act(obs), np.float32)
        obs, r, terminated, truncated, info = env.step(a)
        ret += r
        rewarded += r > 0
        sq_pos += info["position_error"] ** 2
        sq_ori += info["orientation_error"] ** 2
        rate += 0.0 if prev is None else float(np.abs(a - prev).mean())
        prev, n = a, n + 1
        if terminated or truncated:
            break
    return {
        "return": float(ret),
        "steps": n,
        "fell": bool(terminated),
        "rewarded_steps": int(rewarded),
        "rms_position_mm": 1000 * math.sqrt(sq_pos / n),
        "rms_orientation_mrad": 1000 * math.sqrt(sq_ori / n),
        "mean_action_change": rate / max(n - 1, 1),
    }


def random_policy(env: gym.Env, seed: int = 0) -> Any:
    rng = np.random.default_rng(seed)
    return lambda obs: rng.uniform(-1, 1, 6).astype(np.float32)


def sparse_reward(steps: int = 1000, seeds: tuple = (0, 1, 2)) -> dict:
    """Sparse (+1 within 1 mm, nothing else) vs dense: how often does exploration see a signal?"""
    sparse = dict(alpha=0.0, beta=0.0, lam=0.0, bonus=1.0, bonus_tol=SPARSE_TOL, termination_reward=0.0)
    env = make_env(steps, **sparse)
    explore = [rollout(env, random_policy(env, s), seed=s) for s in seeds]
    expert = rollout(env, IKPDController(env).act, seed=seeds[0])
    return {
        "random_steps": sum(r["steps"] for r in explore),
        "random_rewarded_steps": sum(r["rewarded_steps"] for r in explore),
        "ik_pd_steps": expert["steps"],
        "ik_pd_rewarded_steps": expert["rewarded_steps"],
        "note": "dense reward: every step's value differs with the error, so every step carries a signal",
    }


class Chattering:
    """IK+PD plus a dither of +-``amplitude`` that flips sign every step: the same tracking, a
    buzzing actuator (what a policy learns when nothing charges for it)."""

    def __init__(self, env, amplitude: float = DITHER):
        self.base, self.amplitude, self.sign = IKPDController(env), amplitude, 1.0

    def reset(self) -> None:
        self.base.reset()
        self.sign = 1.0

    def act(self, obs: np.ndarray) -> Any:
        self.sign = -self.sign
        return np.clip(self.base.act(obs) + self.sign * self.amplitude, -1, 1).astype(np.float32)


def action_penalty(steps: int = 1000, seed: int = 0) -> dict:
    """Smooth IK+PD vs the chattering one, under no action penalty, lam |a|^2 and lam |delta a|^2."""
    out = {}
    for name, kwargs, rate in (
        ("no action penalty", dict(lam=0.0), 0.0),
        ("lam ‖a‖² (lam = 0.1)", {}, 0.0),
        ("lam ‖Δa‖² (lam = 0.1)", dict(lam=0.0), 0.1),
    ):
        env = make_env(steps, **kwargs)
        if rate:
            env = ActionRatePenalty(env, weight=rate)
        smooth_run = rollout(env, IKPDController(env).act, seed=seed)
        chatter_run = rollout(env, Chattering(env).act, seed=seed)
        out[name] = {
            "smooth": smooth_run,
            "chattering": chatter_run,
            "return_gap": smooth_run["return"] - chatter_run["return"],
        }
    return out


def drop(obs: np.ndarray) -> Any:
    """Retract every leg: the platform falls and the episode ends at once."""
    return -np.ones(6, np.float32)


def reward_hacking(steps: int = 1000, seed: int = 0) -> dict:
    """A reward whose penalty grows without bound (alpha = 1e4 per m^2, no positive term) makes
    ending the episode (the -100 termination) pay better than tracking badly: the loophole.
    The fix, a bounded positive term (the course's reward), makes staying up always pay."""
    out = {}
    for name, wrap, kwargs in (
        ("alpha = 1e4, unbounded penalty", None, dict(alpha=1e4, bonus=0.0)),
        ("course reward (source + bounded precision term)", PrecisionReward, {}),
    ):
        env = make_env(steps, **kwargs)
        if wrap is not None:
            env = wrap(env)
        hold = IKPDController(env)

        # "hold still": IK+PD towards home, i.e. stay up but do not follow the circle
        def hold_home(obs, c=hold):
            x = np.array(obs, copy=True)
            x[18:24] = 0.0  # IK+PD reads the target pose: make it home
            return c.act(x)

        out[name] = {
            "drop": rollout(env, drop, seed=seed),
            "hold still": rollout(env, hold_home, seed=seed),
            "track (IK+PD)": rollout(env, IKPDController(env).act, seed=seed),
        }
    return out


class IgnoreOrientation:
    """IK+PD that aims for the target position but keeps the platform level."""

    def __init__(self, env):
        self.base = IKPDController(env)

    def reset(self) -> None:
        self.base.reset()

    def act(self, obs: np.ndarray) -> Any:
        x = np.array(obs, copy=True)
        x[21:24] = 0.0  # target roll, pitch, yaw -> level
        return self.base.act(x)


def scale_mismatch(steps: int = 1000, seed: int = 0) -> dict:
    """Position weighted per mm^2, orientation per rad^2: the orientation term vanishes and a
    controller that ignores it loses almost nothing; weights balanced by typical sizes (1 cm,
    0.02 rad, the env's observation scales) make it count. A sinusoid target with rotation."""
    out = {}
    for name, w in (
        ("alpha = 10 per mm^2, beta = 1 per rad^2", dict(alpha=1e7, beta=1.0)),
        ("balanced: alpha = 1 per cm^2, beta = 1 per (0.02 rad)^2", dict(alpha=1e4, beta=2.5e3)),
    ):
        env = make_env(steps, bonus=0.0, **w)
        full = rollout(env, IKPDController(env).act, seed=seed, trajectory="sinusoid")
        level = rollout(env, IgnoreOrientation(env).act, seed=seed, trajectory="sinusoid")
        out[name] = {
            "full IK+PD": full,
            "ignores orientation": level,
            "return_loss_percent": 100 * (full["return"] - level["return"]) / abs(full["return"]),
        }
    return out
