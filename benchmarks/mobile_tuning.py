"""Mobile robot: how the course's PPO recipe was found, one change at a time.

Each variant trains the PPO settings of ``course_lib/experiments/mobilenav.py`` (the source's: lr 3e-4,
gamma 0.99, lambda 0.95, clip 0.2, 10 epochs; 8 envs x 256 steps; observation normalisation) with
seed 0 on a fresh random map per episode, and every 250k steps measures success on the 100
held-out test maps, with the deterministic policy (the source's protocol) and with the sampled
one (50 maps). The variants add, in order:

1. ``progress x10``: the progress term of the reward x10 (with the source's weight the robot
   stands still, ``mobile_learnability_probe*.json``);
2. ``+ reward x0.1, linear lr``: smaller returns for the shared actor-critic gradient clip, decay;
3. ``+ entropy 0.01``: more exploration (on variant 1);
4. ``soft proximity``: on variant 1, the proximity penalty 10 -> 1 per step and -10 on contact;
5. ``+ previous action``: variant 4 with the last action in the observation (``PreviousAction``),
   the recipe that the rows use;
6. ``PPO+SIL, positive-only value loss``: the PPO+SIL row (source SIL settings) with Oh et al.'s
   one-sided SIL value loss (``SILConfig.positive_value_only``), a test of chapter 06's diagnosis
   of why the source's two-sided SIL is unstable here;
7. ``PPO+SIL, linear lr decay``: the PPO+SIL row with the step size (PPO's and SIL's, one
   optimiser) decayed linearly to 0, a test of whether late updates are what undo it;
8. ``PPO+SIL, mean-only imitation``: SIL moves the policy's mean only (``SILConfig.imitate_std``
   False): a test of whether SIL's pull on the action spread is what undoes the mean action;
9. ``PPO+SIL, SIL weight to 0``: the SIL loss weighted by 1 - progress
   (``SILConfig.weight_schedule="linear"``): SIL for the fast start, plain PPO to finish;
10. ``PPO+SIL, successful episodes only``: the memory keeps only episodes that reached the goal
   (``SILConfig.successful_only``): in variants 8 and 9 the contacts per episode climb as the
   mean action fails, so SIL may be imitating the fast early steps of episodes that then crashed.

    python benchmarks/mobile_tuning.py                    # all variants, 1M steps each (about 30 min)
    python benchmarks/mobile_tuning.py --variants 4 5     # some of them
    python benchmarks/mobile_tuning.py --variants 6 --seed 1 --steps 800000 --eval-every 100000

writes ``benchmarks/results/mobile_tuning.{json,png}``.
"""

from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym
import torch

import course_lib
from course_lib.agents import PPO, SILConfig
from course_lib.envs.wrappers import PreviousAction, ScaleReward
from course_lib.experiments.mobilenav import ENV_ID, ppo_config, test_map_options
from course_lib.records import result_header, result_path, save_figure, write_result

PW10 = dict(map_set="random", progress_weight=10.0)
SOFT = dict(PW10, proximity_penalty=1.0, collision_penalty=10.0)
VARIANTS = {  # name: (env kwargs, PPO overrides, reward scale, previous action observed)
    "1 progress x10": (PW10, {}, 1.0, False),
    "2 + reward x0.1, linear lr": (PW10, {"lr_schedule": "linear"}, 0.1, False),
    "3 + entropy 0.01": (PW10, {"entropy_coef": 0.01}, 1.0, False),
    "4 soft proximity": (SOFT, {}, 1.0, False),
    "5 + previous action": (SOFT, {}, 1.0, True),
    "6 PPO+SIL, positive-only value loss": (SOFT, {"sil": SILConfig(positive_value_only=True)}, 1.0, True),
    "7 PPO+SIL, linear lr decay": (SOFT, {"sil": SILConfig(), "lr_schedule": "linear"}, 1.0, True),
    "8 PPO+SIL, mean-only imitation": (SOFT, {"sil": SILConfig(imitate_std=False)}, 1.0, True),
    "9 PPO+SIL, SIL weight to 0": (SOFT, {"sil": SILConfig(weight_schedule="linear")}, 1.0, True),
    "10 PPO+SIL, successful episodes only": (SOFT, {"sil": SILConfig(successful_only=True)}, 1.0, True),
}


def run_variant(name: str, steps: int, eval_every: int, seed: int = 0) -> dict:
    env_kwargs, overrides, scale, previous = VARIANTS[name]

    def make():
        env = ScaleReward(gym.make(ENV_ID, **env_kwargs), scale)
        return PreviousAction(env) if previous else env

    test_env = make()
    agent = PPO(make, ppo_config(seed=seed, **overrides))
    curve, start, next_eval = [], time.perf_counter(), [0]

    def callback(a):
        if a.step >= next_eval[0]:
            det = course_lib.evaluate(
                a.policy(), test_env, episodes=100, seed=0, reset_options=test_map_options, progress=False
            )
            sampled = course_lib.evaluate(
                a.policy(),
                test_env,
                episodes=50,
                seed=0,
                reset_options=test_map_options,
                progress=False,
                deterministic=False,
            )
            curve.append(
                {
                    "step": int(a.step),
                    "wall_s": round(time.perf_counter() - start, 1),
                    "test_success": det.success_rate,
                    "test_success_sampled": sampled.success_rate,
                    "collisions": det.collisions,
                    "mean_steps": det.mean_steps,
                }
            )
            print(name, curve[-1], flush=True)
            next_eval[0] += eval_every

    agent.learn(steps, callback=callback, progress=False)
    if curve[-1]["step"] != agent.step:
        next_eval[0] = 0
        callback(agent)
    return {
        "env_kwargs": env_kwargs,
        "ppo_overrides": {k: repr(v) for k, v in overrides.items()},
        "reward_scale": scale,
        "previous_action": previous,
        "seed": seed,
        "curve": curve,
    }


def plot(out: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), sharey=True)
    for name, run in out["variants"].items():
        steps = [c["step"] for c in run["curve"]]
        axes[0].plot(steps, [c["test_success"] for c in run["curve"]], "o-", label=name)
        sampled = [c.get("test_success_sampled") for c in run["curve"]]
        if any(s is not None for s in sampled):
            axes[1].plot(
                [s for s, v in zip(steps, sampled, strict=True) if v is not None],
                [v for v in sampled if v is not None],
                "o-",
                label=name,
            )
    axes[0].set(xlabel="environment steps", ylabel="success on held-out maps", ylim=(0, 1), title="deterministic")
    axes[1].set(xlabel="environment steps", title="sampled actions")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, "mobile_tuning", dpi=100)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--variants", nargs="+", type=int, default=list(range(1, len(VARIANTS) + 1)))
    parser.add_argument("--steps", type=int, default=1_000_000)
    parser.add_argument("--eval-every", type=int, default=250_000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    path = result_path("mobile_tuning")
    names = list(VARIANTS)
    for i in args.variants:
        name = names[i - 1]
        key = name if args.seed == 0 else f"{name} (seed {args.seed})"
        run = {**run_variant(name, args.steps, args.eval_every, args.seed), "total_steps": args.steps}
        # Read the file again just before writing: another seed may be running beside this one.
        out = json.loads(path.read_text()) if path.exists() else {"variants": {}}
        out["variants"][key] = run
        header = result_header("mobile_tuning", torch_threads=1)
        out.update(
            {
                "benchmark": "mobile_tuning",
                "eval": "100 held-out maps deterministic, 50 sampled; episode i on test map i",
                "date": header["date"],
                "machine": header["machine"],
            }
        )
        write_result("mobile_tuning", out)
        plot(out)


if __name__ == "__main__":
    main()
