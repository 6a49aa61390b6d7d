"""Learnability of Stewart-v0: stable-baselines3 SAC's RMS circle error along 3e4 steps, beside zero and random actions.

Is Stewart-v0 learnable? A short SAC probe with stable-baselines3 (a reference implementation).

Trains SB3's SAC with the source's table 5.2 settings (MLP [256, 256], learning rate
3e-4, gamma 0.99, batch 256) for a small budget, and every ``EVAL_EVERY`` steps runs
the deterministic policy on circle episodes with held-out seeds. Reported: episode
length (1000 = no early termination), RMS position error (mm) and return, against
the same numbers for zero and random actions. It checks the MDP, not the course's
own SAC (``course_lib.agents``), and the budget is far below the source's 5e5 steps.

    python benchmarks/stewart_sac_probe.py [--steps 30000]   # writes results/stewart_sac_probe.{json,png}
    python benchmarks/stewart_sac_probe.py --counterbalance  # the same with leg springs: ..._counterbalance.*
    python benchmarks/stewart_sac_probe.py --row             # SB3's SAC on the course's SAC row: same env
                                                             # settings, reward wrapper and SAC settings as
                                                             # course_lib/experiments/stewart.py -> ..._row.*
"""

from __future__ import annotations

import argparse
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from stable_baselines3 import SAC  # noqa: E402
from stable_baselines3.common.callbacks import BaseCallback  # noqa: E402

from course_lib.envs.stewart import StewartEnv  # noqa: E402
from course_lib.records import result_header, save_figure, write_result  # noqa: E402

EVAL_SEEDS = [1000, 1001]
EVAL_EVERY = 5000
SEED = 0


ENV_KWARGS: dict = {}


def evaluate(act, seeds=EVAL_SEEDS):
    env = StewartEnv(**ENV_KWARGS)
    rows = []
    for seed in seeds:
        obs, _ = env.reset(seed=seed, options={"trajectory": "circle"})
        total = 0.0
        while True:
            obs, reward, terminated, truncated, info = env.step(act(obs))
            total += reward
            if terminated or truncated:
                break
        rows.append(
            {"steps": info["episode_steps"], "rms_position_mm": 1000 * info["rms_position_error"], "return": total}
        )
    return {k: float(np.mean([r[k] for r in rows])) for k in rows[0]}


class EvalCallback(BaseCallback):
    def __init__(self, history):
        super().__init__()
        self.history = history
        self.t0 = time.perf_counter()

    def _on_step(self) -> bool:
        if self.num_timesteps % EVAL_EVERY == 0:
            res = evaluate(lambda o: self.model.predict(o, deterministic=True)[0])
            res.update(step=self.num_timesteps, wall_s=time.perf_counter() - self.t0)
            self.history.append(res)
            print(res, flush=True)
        return True


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--steps", type=int, default=30_000)
    p.add_argument("--counterbalance", action="store_true", help="legs with counterbalance springs")
    p.add_argument(
        "--row", action="store_true", help="train on the course's SAC row (env settings, reward, SAC settings)"
    )
    args = p.parse_args()
    if args.counterbalance:
        ENV_KWARGS["counterbalance"] = True
    row = None
    if args.row:  # the same MDP and settings as our SAC's run, to tell an MDP problem from an agent problem
        from course_lib import experiments

        row = experiments.get("stewart", "sac")
        ENV_KWARGS.update(row.env_kwargs)
    name = "stewart_sac_probe" + ("_counterbalance" if args.counterbalance else "") + ("_row" if args.row else "")
    torch.set_num_threads(1)
    header = result_header(name, seeds={"train": SEED, "eval": EVAL_SEEDS}, torch_threads=1)
    t_start = time.perf_counter()
    rng = np.random.default_rng(0)
    references = {
        "zero_action": evaluate(lambda o: np.zeros(6, dtype=np.float32)),
        "random_action": evaluate(lambda o: rng.uniform(-1, 1, 6).astype(np.float32)),
    }
    if row is None:
        env = StewartEnv(**ENV_KWARGS)
        settings = dict(learning_rate=3e-4, gamma=0.99, batch_size=256, buffer_size=1_000_000, learning_starts=2000)
    else:
        env, c = row.make_env(), row.config
        settings = dict(
            learning_rate=c.learning_rate,
            gamma=c.gamma,
            batch_size=c.batch_size,
            buffer_size=c.buffer_size,
            learning_starts=c.learning_starts,
        )
    model = SAC(
        "MlpPolicy", env, policy_kwargs={"net_arch": [256, 256]}, seed=SEED, device="cpu", verbose=0, **settings
    )
    history = []
    model.learn(total_timesteps=args.steps, callback=EvalCallback(history))
    results = {
        **header,
        "env_kwargs": ENV_KWARGS,
        "algorithm": "stable-baselines3 SAC (reference implementation), source table 5.2 settings",
        "training_env": "the course's SAC row (experiments.get('stewart', 'sac').make_env())" if row else "StewartEnv",
        "sac_settings": settings,
        "budget": {
            "total_steps": args.steps,
            "learning_starts": settings["learning_starts"],
            "eval_every": EVAL_EVERY,
            "eval_seeds": EVAL_SEEDS,
            "trajectory": "circle",
            "train_seed": SEED,
        },
        "references": references,
        "history": history,
        "wall_time_s": round(time.perf_counter() - t_start, 1),
    }
    path = write_result(name, results, indent=2)
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.5))
    steps = [h["step"] for h in history]
    axes[0].plot(steps, [h["steps"] for h in history], "o-")
    axes[0].set_ylabel("episode length (steps)")
    axes[1].semilogy(steps, [h["rms_position_mm"] for h in history], "o-", label="SAC (SB3)")
    axes[1].axhline(references["zero_action"]["rms_position_mm"], color="grey", ls=":", label="zero action")
    axes[1].set_ylabel("RMS position error (mm)")
    axes[1].legend(fontsize=8)
    for ax in axes:
        ax.set_xlabel("training steps")
    fig.suptitle(
        f"Stewart-v0 SAC probe {ENV_KWARGS or ''}, circle, held-out seeds (shared 2-core machine)", fontsize=10
    )
    fig.tight_layout()
    save_figure(fig, name)
    print(f"wrote {path} in {results['wall_time_s']} s")


if __name__ == "__main__":
    main()
