"""Mobile robot, the source's Figure 4: sensitivity to Q* (APF) and to tau (the reward's threshold).

Source: [sources: mobile robot] section 4.6: APF success "peaks when Q* ~ 0.2 m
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
    python benchmarks/mobile_sensitivity.py --sweep --only tau --taus 0.1 0.3 --seeds 0 1 2 --tau-steps 150000
                        # the tau points x seeds in parallel on Ray (course_lib.sweep, --set env.tau=...)

writes ``benchmarks/results/mobile_sensitivity.{json,png}``; with ``--sweep``
``mobile_sensitivity_sweep.{json,png}`` (``--out`` names another), so the shipped figures stay.
Through the sweep each tau is the PPO row with ``env.tau`` set (``course_lib/sweep.py``), trained
in ``runs/sweeps/mobile_sensitivity_tau_<steps>/env.tau=<tau>-seed<k>/``; a rerun skips finished
trials and resumes interrupted ones. The file keeps each seed's success and, per tau, the mean,
standard deviation and 95 % t-interval over seeds.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

import course_lib
from course_lib import experiments, sweep
from course_lib.controllers.apf import APFController
from course_lib.experiments.mobilenav import ENV_ID, test_map_options
from course_lib.records import result_header, result_path, save_figure, write_result

Q_STARS = (0.05, 0.1, 0.15, 0.2, 0.25, 0.3)
TAUS = (0.05, 0.1, 0.3, 0.5)
FULL_TAU_STEPS = 600_000  # the --tau-steps default
EPISODES = 100


def q_star_point(q_star: float) -> tuple[float, float]:
    env = gym.make(ENV_ID)
    apf = APFController(q_star=q_star)
    train = course_lib.evaluate(
        apf,
        env,
        episodes=EPISODES,
        seed=0,
        progress=False,
        reset_options=lambda i: {"map_set": "train", "map_index": i % 5},
    )
    test = course_lib.evaluate(apf, env, episodes=EPISODES, seed=0, progress=False, reset_options=test_map_options)
    env.close()
    return train.success_rate, test.success_rate


def held_out_success(exp, policy) -> float:
    """The deterministic policy's success on the 100 held-out maps (episode i on test map i)."""
    env = exp.make_env()
    r = course_lib.evaluate(policy, env, episodes=EPISODES, seed=0, progress=False, reset_options=test_map_options)
    env.close()
    return r.success_rate


def tau_point(tau: float, steps: int, seed: int) -> float:
    exp = experiments.get("mobilenav", "ppo")
    exp = dataclasses.replace(exp, env_kwargs={**exp.env_kwargs, "tau": tau})
    out = experiments.runs_dir() / "mobile_sensitivity" / f"ppo_tau{tau}_s{seed}"
    agent, _ = experiments.train(exp, total_steps=steps, seed=seed, run_dir=out, progress=False)
    return held_out_success(exp, agent.policy())


class HeldOut:
    """Sweep hook: a finished trial's held-out success, in the env the trial trained in."""

    def metrics(self, agent, trial, run_dir):
        return {"test_success": held_out_success(sweep.apply(ppo_row(), trial["settings"]), agent.policy())}


def ppo_row():
    """The registered PPO row (looked up where the trial runs)."""
    return experiments.get("mobilenav", "ppo")


def tau_sweep(args, seeds: list[int]) -> dict:
    """The tau points x seeds as one sweep (``env.tau``), summarised per tau over the seeds asked for."""
    label = f"mobile_sensitivity_tau_{args.tau_steps}"
    result = sweep.run(
        ppo_row(),
        seeds,
        {"env.tau": list(args.taus)},
        steps=args.tau_steps,
        name=label,
        hooks=HeldOut(),
        address=args.address,
        metric="test_success",
    )
    asked = [t for t in result["trials"] if t["settings"].get("env.tau") in args.taus and t["seed"] in seeds]
    groups = sweep.summarise(asked)
    t = {
        "values": [],
        "test_success": [],
        "std": [],
        "ci95": [],
        "per_seed": [],
        "seeds": seeds,
        "train_wall_s": [],
        "budget_steps": args.tau_steps,
        "episodes": EPISODES,
        "training_env": ppo_row().env_kwargs,
        "sweep": {
            k: result[k]
            for k in ("sweep", "scheduler", "wall_clock_s", "cpus_per_trial", "machine_at_start", "machine_at_end")
        },
    }
    for tau in sorted(args.taus):
        g = groups.get(f"env.tau={tau:g}")
        if g is None:
            print(f"tau = {tau}: no finished trial; run the same command again to resume")
            continue
        m, wall = g["metrics"]["test_success"], g["metrics"]["wall_clock_s"]
        t["values"].append(tau)
        t["test_success"].append(m["mean"])
        t["std"].append(m["std"])
        t["ci95"].append(m["ci95"])
        t["per_seed"].append(dict(zip(g["seeds"], m["values"], strict=True)))
        t["train_wall_s"].append(round(wall["mean"], 1))
        print(
            f"tau = {tau}: PPO held-out success {m['mean']:.2f} +- {m['std']:.2f} over seeds {g['seeds']} "
            f"(95% [{m['ci95'][0]:.2f}, {m['ci95'][1]:.2f}])",
            flush=True,
        )
    if args.tau_steps < FULL_TAU_STEPS or len(seeds) < 5:
        t["note"] = (
            f"reduced budget: {args.tau_steps} steps per trial and {len(seeds)} seed(s) (the main benchmark "
            f"trains {FULL_TAU_STEPS} steps; the source averages over more seeds), on the shared 2-core "
            "machine; read the figures as a check of the pipeline and a rough trend, not the source's "
            "Figure 4"
        )
    return t


def plot(out: dict, path: Path) -> None:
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
    if q.get("values"):
        axes[0].legend()
    else:
        axes[0].text(0.5, 0.5, "not measured in this file", ha="center", transform=axes[0].transAxes)
    t = out.get("tau", {})
    if t.get("values"):
        axes[1].plot(t["values"], t["test_success"], "o-", color="C2")
        # every seed's point through the sweep, and the 95% intervals (files before them hold neither: [])
        for value, runs in zip(t["values"], t.get("per_seed", []), strict=False):
            axes[1].scatter([value] * len(runs), list(runs.values()), color="C2", alpha=0.4, s=14)
        for value, (lo, hi) in zip(t["values"], t.get("ci95", []), strict=False):
            axes[1].plot([value, value], [max(lo, 0), min(hi, 1)], color="C2", lw=1)
    seeds = f"seeds {t['seeds']}" if "seeds" in t else f"seed {t.get('seed', '?')}"
    axes[1].axvline(0.1, color="gray", ls=":", lw=1)
    axes[1].set(
        xlabel="tau (proximity-penalty threshold on max p)",
        ylabel="PPO held-out success",
        ylim=(0, 1.02),
        xscale="log",
        title=f"PPO: tau ({t.get('budget_steps', '?')} steps, {seeds})",
    )
    if t.get("per_seed"):
        axes[1].legend(["mean over seeds, 95% interval; dots: seeds"], fontsize=8)
    fig.suptitle("Figure 4, measured")
    fig.tight_layout()
    save_figure(fig, path.stem, dpi=100)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--only", choices=("q_star", "tau"), default=None)
    parser.add_argument("--tau-steps", type=int, default=600_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--sweep", action="store_true", help="train the tau points through course_lib.sweep (Ray)")
    parser.add_argument("--seeds", nargs="+", type=int, default=None, help="with --sweep: seeds (default: --seed)")
    parser.add_argument("--taus", nargs="+", type=float, default=list(TAUS), help=f"tau values (default {TAUS})")
    parser.add_argument("--address", default=None, help="with --sweep: a Ray cluster (auto or ray://HOST:10001)")
    parser.add_argument(
        "--out",
        default=None,
        help="result file name in benchmarks/results (default: mobile_"
        "sensitivity.json, with --sweep mobile_sensitivity_sweep.json)",
    )
    args = parser.parse_args()
    if args.seeds and not args.sweep:
        parser.error("--seeds needs --sweep (without it, one --seed)")
    torch.set_num_threads(1)
    path = result_path(args.out or ("mobile_sensitivity_sweep" if args.sweep else "mobile_sensitivity"))
    out = json.loads(path.read_text()) if path.exists() else {}
    out.update(
        {
            "benchmark": "mobile_sensitivity",
            "what": "Figure 4 of [sources: mobile robot]",
            "source": {"q_star_peak_m": 0.2, "tau_peak": 0.3, "tau_main": 0.1},
        }
    )

    def save():
        header = result_header("mobile_sensitivity", seeds=args.seeds or [args.seed], torch_threads=1)
        out["date"], out["machine"], out["seeds"] = header["date"], header["machine"], header["seeds"]
        write_result(path.stem, out)
        plot(out, path)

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
    if args.only in (None, "tau") and args.sweep:
        out["tau"] = tau_sweep(args, args.seeds or [args.seed])
        save()
    elif args.only in (None, "tau"):
        t = out.get("tau", {})
        if t.get("budget_steps") != args.tau_steps or t.get("seed") != args.seed:
            t = {
                "values": [],
                "test_success": [],
                "train_wall_s": [],
                "budget_steps": args.tau_steps,
                "seed": args.seed,
                "episodes": EPISODES,
                "training_env": experiments.get("mobilenav", "ppo").env_kwargs,
            }
        for value in args.taus:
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
