"""Learnability of MobileNav: stable-baselines3 PPO's success under the source's reward and a 10x progress term.

Is MobileNav learnable with an off-the-shelf PPO? A short probe, not a tuned result.

Trains stable-baselines3 PPO (its default hyperparameters, 6 envs as in the source's
section 3.2, observations normalised by VecNormalize) for a small budget in the
*empty* arena (no obstacles: only the walls), once with the source's reward
``(d_{t-1} - d_t) - 0.01 - 10 C_t`` and once with the progress term weighted 10x
(``MobileNavConfig(progress_weight=10)``). At full wheel speed the robot closes only
8.2 mm per 64 ms step, less than the 0.01 step cost, so under the source's reward
driving at the goal earns almost nothing until the +100 bonus is found. The probe asks
whether the env can be learnt at all in a small budget, and how much a stronger
shaping term speeds the first successes; one seed, so read it as a sketch.

``--arena maps`` runs the harder question with the same two rewards: obstacle maps
drawn fresh each episode (``map_set="random"``), a larger budget, evaluation on the
100 held-out test maps, with the APF's test success beside it for scale.

    python benchmarks/mobile_learnability_probe.py               # empty arena, a few minutes
    python benchmarks/mobile_learnability_probe.py --arena maps  # obstacle maps, longer

Writes ``benchmarks/results/mobile_learnability_probe[_maps].json`` and ``.png``.
"""

from __future__ import annotations

import argparse
import json
import time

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
from course_lib.records import result_header, result_path, save_figure, write_result  # noqa: E402

OPEN = MapConfig(n_circles=(0, 0), n_walls=(0, 0), require_blocked=False)
CHUNK = 20_000
N_ENVS = 6  # source 3.2
SEED = 0
# arena -> (env settings for training, budget in aggregated env steps, variants, evaluation)
ARENAS = {
    "open": (
        {"maps": OPEN},
        120_000,
        {"source reward": {}, "progress_weight=10": {"progress_weight": 10.0}},
        {"episodes": 20, "reset_options": None},
    ),
    "maps": (
        {"map_set": "random"},
        300_000,
        {"source reward": {}, "progress_weight=10": {"progress_weight": 10.0}},
        {"episodes": 100, "reset_options": lambda i: {"map_set": "test", "map_index": i}},
    ),
}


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


def run(env_kwargs: dict, budget: int, overrides: dict, evaluation: dict) -> dict:
    kwargs = {**env_kwargs, **overrides}
    venv = DummyVecEnv([lambda: SuccessLog(MobileNavEnv(**kwargs)) for _ in range(N_ENVS)])
    venv = VecNormalize(venv, norm_reward=False)
    venv.seed(SEED)
    model = PPO("MlpPolicy", venv, seed=SEED, device="cpu", verbose=0)
    curve, start = [], time.perf_counter()
    for k in range(budget // CHUNK):
        model.learn(CHUNK, reset_num_timesteps=False)
        recent = [r for env in venv.envs for r in env.get_episode_rewards()[-10:]]
        wins = [s for env in venv.envs for s in env.successes[-10:]]
        curve.append(
            {
                "steps": (k + 1) * CHUNK,
                "mean_episode_return": float(np.mean(recent)) if recent else None,
                "training_success_rate": float(np.mean(wins)) if wins else None,
            }
        )
        print(overrides, curve[-1], flush=True)
    venv.training = False

    class Policy:  # the trained network behind the same act(obs) as every controller
        def act(self, obs, deterministic=True):
            return model.predict(venv.normalize_obs(obs), deterministic=deterministic)[0]

    result = course_lib.evaluate(
        Policy(),
        MobileNavEnv(**kwargs),
        episodes=evaluation["episodes"],
        seed=10_000,
        reset_options=evaluation["reset_options"],
        progress=False,
        name=str(overrides or "source"),
    )
    return {
        "overrides": overrides,
        "curve": curve,
        "train_wall_s": time.perf_counter() - start,
        "eval": {k: v for k, v in result.to_dict().items() if not isinstance(v, list)},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--arena", choices=sorted(ARENAS), default="open")
    arena = parser.parse_args().arena
    env_kwargs, budget, variants, evaluation = ARENAS[arena]
    torch.set_num_threads(1)
    stem = "mobile_learnability_probe" + ("" if arena == "open" else f"_{arena}")
    header = result_header(
        stem, budget={"env_steps": budget, "n_envs": N_ENVS}, seeds={"train": SEED, "eval": "10000+"}, torch_threads=1
    )
    runs = {name: run(env_kwargs, budget, overrides, evaluation) for name, overrides in variants.items()}
    out = {
        **header,
        "setup": {
            "algorithm": "stable-baselines3 PPO, default hyperparameters, MlpPolicy",
            "n_envs": N_ENVS,
            "budget_env_steps": budget,
            "seed": SEED,
            "arena": "empty (walls only)" if arena == "open" else "obstacle maps, a fresh random map per episode",
            "obs_normalisation": "VecNormalize(norm_reward=False)",
            "eval": f"{evaluation['episodes']} deterministic episodes, seeds 10000+"
            + ("" if arena == "open" else ", episode i on held-out test map i"),
        },
        "runs": runs,
    }
    baselines = result_path("mobile_baselines")
    if arena == "maps" and baselines.exists():  # for scale: the APF on the same 100 test maps
        out["apf_test_success_from_mobile_baselines"] = json.loads(baselines.read_text())["results"]["APF test"][
            "success_rate"
        ]
    write_result(stem, out)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for name, r in runs.items():
        steps = [c["steps"] for c in r["curve"]]
        ax.plot(
            steps,
            [c["training_success_rate"] for c in r["curve"]],
            "o-",
            label=f"{name}: eval success {r['eval']['success_rate']:.2f}",
        )
    ax.set_xlabel("env steps (6 envs together)")
    ax.set_ylabel("success, last 10 episodes per env")
    ax.set_ylim(-0.05, 1.05)
    ax.set_title(f"SB3 PPO on MobileNav, {'empty arena' if arena == 'open' else 'random obstacle maps'} (one seed)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, stem, dpi=90)


if __name__ == "__main__":
    main()
