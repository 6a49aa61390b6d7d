"""Mobile robot, the source's Figure 4: sensitivity to Q* (APF) and to tau (the reward's threshold).

Source: ``shared/seeds/002_384f3e69d036e1ed.txt`` section 4.6: APF success "peaks when Q* ~ 0.2 m
and declines outside this range"; PPO's success "is highest around tau ~ 0.3", with tau = 0.10
kept for the main comparison.

- Q*: the APF controller (``course_lib/controllers/apf.py``) with each influence radius, 100
  episodes on the 5 training maps (episode i on map i % 5) and one on each of the 100 held-out
  maps, seeds 0..99. Note our APF's distance proxy ``q = D_max (1 - p)`` tops out at D_max = 0.2 m,
  so from Q* > 0.2 m every sensor pushes, even with nothing in view.
- tau: the PPO row (``course_lib/experiments/mobilenav.py``) trained with each tau (where the
  proximity penalty starts; the row trains with a penalty of 1 per step and -10 on contact, see
  ``TRAIN_ENV``) for ``--tau-steps`` steps, then its held-out success (deterministic policy, 100
  held-out maps). Success itself does not depend on tau.

Results are saved after each point; a rerun skips points already measured with the same budget::

    python benchmarks/mobile_sensitivity.py                     # both sweeps
    python benchmarks/mobile_sensitivity.py --only q_star       # the APF sweep alone (about a minute)

writes ``benchmarks/results/mobile_sensitivity.{json,png}``.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import time

import gymnasium as gym
import numpy as np
import torch

import course_lib
from course_lib import experiments
from course_lib.controllers.apf import APFController
from course_lib.experiments.mobilenav import ENV_ID, test_map_options
from course_lib.records import result_header, result_path, save_figure, write_result

Q_STARS = (0.05, 0.1, 0.15, 0.2, 0.25, 0.3)
TAUS = (0.05, 0.1, 0.3, 0.5)
EPISODES = 100


def q_star_point(q_star: float) -> tuple[float, float]:
    env = gym.make(ENV_ID)
    apf = APFController(q_star=q_star)
    train = course_lib.evaluate(apf, env, episodes=EPISODES, seed=0, progress=False,
                                reset_options=lambda i: {"map_set": "train", "map_index": i % 5})
    test = course_lib.evaluate(apf, env, episodes=EPISODES, seed=0, progress=False, reset_options=test_map_options)
    env.close()
    return train.success_rate, test.success_rate


def tau_point(tau: float, steps: int, seed: int) -> float:
    exp = experiments.get("mobilenav", "ppo")
    exp = dataclasses.replace(exp, env_kwargs={**exp.env_kwargs, "tau": tau})
    out = experiments.runs_dir() / "mobile_sensitivity" / f"ppo_tau{tau}_s{seed}"
    agent, _ = experiments.train(exp, total_steps=steps, seed=seed, run_dir=out, progress=False)
    env = exp.make_env()
    r = course_lib.evaluate(agent.policy(), env, episodes=EPISODES, seed=0, progress=False,
                            reset_options=test_map_options)
    env.close()
    return r.success_rate


def plot(out: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    q = out.get("q_star", {})
    if q.get("values"):
        axes[0].plot(q["values"], q["train_success"], "o-", label="5 training maps")
        axes[0].plot(q["values"], q["test_success"], "s-", label="100 held-out maps")
    axes[0].axvline(0.2, color="gray", ls=":", lw=1)
    axes[0].set(xlabel="Q* (m)", ylabel="APF success", ylim=(0, 1.02), title="APF: influence radius Q*")
    axes[0].legend()
    t = out.get("tau", {})
    if t.get("values"):
        axes[1].plot(t["values"], t["test_success"], "o-", color="C2")
    axes[1].axvline(0.1, color="gray", ls=":", lw=1)
    axes[1].set(xlabel="tau (proximity-penalty threshold on max p)", ylabel="PPO held-out success", ylim=(0, 1.02),
                xscale="log", title=f"PPO: tau ({t.get('budget_steps', '?')} steps, seed {t.get('seed', '?')})")
    fig.suptitle("Figure 4, measured")
    fig.tight_layout()
    save_figure(fig, "mobile_sensitivity", dpi=100)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--only", choices=("q_star", "tau"), default=None)
    parser.add_argument("--tau-steps", type=int, default=600_000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    path = result_path("mobile_sensitivity")
    out = json.loads(path.read_text()) if path.exists() else {}
    out.update({"benchmark": "mobile_sensitivity", "what": "Figure 4 of source 002",
                "source": {"q_star_peak_m": 0.2, "tau_peak": 0.3, "tau_main": 0.1}})

    def save():
        header = result_header("mobile_sensitivity", seeds=[args.seed], torch_threads=1)
        out["date"], out["machine"], out["seeds"] = header["date"], header["machine"], header["seeds"]
        write_result("mobile_sensitivity", out)
        plot(out)

    if args.only in (None, "q_star"):
        t0 = time.perf_counter()
        q = {"values": [], "train_success": [], "test_success": [], "episodes": EPISODES}
        for value in Q_STARS:
            train, test = q_star_point(value)
            for k, v in (("values", value), ("train_success", train), ("test_success", test)):
                q[k].append(v)
            print(f"Q* = {value:.2f} m: APF success {train:.2f} (training maps), {test:.2f} (held-out)", flush=True)
        q["wall_s"] = round(time.perf_counter() - t0, 1)
        out["q_star"] = q
        save()
    if args.only in (None, "tau"):
        t = out.get("tau", {})
        if t.get("budget_steps") != args.tau_steps or t.get("seed") != args.seed:
            t = {"values": [], "test_success": [], "train_wall_s": [], "budget_steps": args.tau_steps,
                 "seed": args.seed, "episodes": EPISODES,
                 "training_env": experiments.get("mobilenav", "ppo").env_kwargs}
        for value in TAUS:
            if value in t["values"]:
                print(f"tau = {value}: done already")
                continue
            t0 = time.perf_counter()
            success = tau_point(value, args.tau_steps, args.seed)
            t["values"].append(value)
            t["test_success"].append(success)
            t["train_wall_s"].append(round(time.perf_counter() - t0, 1))
            order = np.argsort(t["values"])
            for k in ("values", "test_success", "train_wall_s"):
                t[k] = [t[k][i] for i in order]
            out["tau"] = t
            print(f"tau = {value}: PPO held-out success {success:.2f}", flush=True)
            save()


if __name__ == "__main__":
    main()
