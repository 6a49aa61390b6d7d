"""Is MobileNav learnable with an off-the-shelf PPO? A short probe, not a tuned result.

Trains stable-baselines3 PPO (its default hyperparameters, 6 envs as in the source's
section 3.2, observations normalised by VecNormalize) for a small budget in the
*empty* arena (no obstacles: only the walls), once with the source's reward
``(d_{t-1} - d_t) - 0.01 - 10 C_t`` and once with the progress term weighted 10x
(``MobileNavConfig(progress_weight=10)``). At full wheel speed the robot closes only
8.2 mm per 64 ms step, less than the 0.01 step cost, so under the source's reward
driving at the goal earns almost nothing until the +100 bonus is found. The probe asks
whether the env can be learnt at all in a small budget, and how much a stronger
shaping term speeds the first successes; one seed, so read it as a sketch.

    python benchmarks/mobile_learnability_probe.py     # a few minutes

Writes ``benchmarks/results/mobile_learnability_probe.json`` and ``.png``.
"""
from __future__ import annotations

import datetime
import json
import os
import platform
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.monitor import Monitor  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize  # noqa: E402

import course_lib  # noqa: E402
from course_lib.envs.mobile_nav import MobileNavEnv  # noqa: E402
from course_lib.envs.nav_maps import MapConfig  # noqa: E402

RESULTS = Path(__file__).parent / "results"
OPEN = MapConfig(n_circles=(0, 0), n_walls=(0, 0), require_blocked=False)
BUDGET = 120_000  # aggregated env steps per run (the source trains 1.2M)
CHUNK = 20_000
N_ENVS = 6  # source 3.2
SEED = 0
EVAL_EPISODES = 20
VARIANTS = {"source reward": {}, "progress_weight=10": {"progress_weight": 10.0}}


class SuccessLog(Monitor):
    """Monitor that also keeps info["success"] of every finished episode."""

    def __init__(self, env):
        super().__init__(env)
        self.successes = []

    def step(self, action):
        obs, reward, terminated, truncated, info = super().step(action)
        if terminated or truncated:
            self.successes.append(bool(info["success"]))
        return obs, reward, terminated, truncated, info


def run(overrides: dict) -> dict:
    venv = DummyVecEnv([lambda: SuccessLog(MobileNavEnv(maps=OPEN, **overrides)) for _ in range(N_ENVS)])
    venv = VecNormalize(venv, norm_reward=False)
    venv.seed(SEED)
    model = PPO("MlpPolicy", venv, seed=SEED, device="cpu", verbose=0)
    curve, start = [], time.perf_counter()
    for k in range(BUDGET // CHUNK):
        model.learn(CHUNK, reset_num_timesteps=False)
        recent = [r for env in venv.envs for r in env.get_episode_rewards()[-10:]]
        wins = [s for env in venv.envs for s in env.successes[-10:]]
        curve.append({"steps": (k + 1) * CHUNK, "mean_episode_return": float(np.mean(recent)) if recent else None,
                      "training_success_rate": float(np.mean(wins)) if wins else None})
        print(overrides, curve[-1], flush=True)
    venv.training = False

    class Policy:  # the trained network behind the same act(obs) as every controller
        def act(self, obs, deterministic=True):
            return model.predict(venv.normalize_obs(obs), deterministic=deterministic)[0]

    result = course_lib.evaluate(Policy(), MobileNavEnv(maps=OPEN, **overrides), episodes=EVAL_EPISODES,
                                 seed=10_000, progress=False, name=str(overrides or "source"))
    return {"overrides": overrides, "curve": curve, "train_wall_s": time.perf_counter() - start,
            "eval": {k: v for k, v in result.to_dict().items() if not isinstance(v, list)}}


def main() -> None:
    torch.set_num_threads(1)
    RESULTS.mkdir(exist_ok=True)
    runs = {name: run(overrides) for name, overrides in VARIANTS.items()}
    out = {
        "benchmark": "mobile_learnability_probe",
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "machine": {"cpu": platform.processor() or platform.machine(), "cores_visible": os.cpu_count(),
                    "torch_threads": 1, "note": "2-core machine shared with other engineers' jobs"},
        "setup": {"algorithm": "stable-baselines3 PPO, default hyperparameters, MlpPolicy",
                  "n_envs": N_ENVS, "budget_env_steps": BUDGET, "seed": SEED, "arena": "empty (walls only)",
                  "obs_normalisation": "VecNormalize(norm_reward=False)",
                  "eval": f"{EVAL_EPISODES} deterministic episodes, seeds 10000+"},
        "runs": runs,
    }
    (RESULTS / "mobile_learnability_probe.json").write_text(json.dumps(out, indent=1))
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for name, r in runs.items():
        steps = [c["steps"] for c in r["curve"]]
        ax.plot(steps, [c["training_success_rate"] for c in r["curve"]], "o-",
                label=f"{name}: eval success {r['eval']['success_rate']:.2f}")
    ax.set_xlabel("env steps (6 envs together)")
    ax.set_ylabel("success, last 10 episodes per env")
    ax.set_ylim(-0.05, 1.05)
    ax.set_title("SB3 PPO on MobileNav, empty arena (one seed)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(RESULTS / "mobile_learnability_probe.png", dpi=90)


if __name__ == "__main__":
    main()
