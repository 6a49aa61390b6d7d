"""Mobile robot, the source's Figures 1 and 3 and Table 3: PPO vs PPO+SIL over seeds.

Source: [sources: mobile robot] (Figure 1: learning curves, mean and 95% band
over 20 seeds; Figure 3: success against SIL updates per rollout 0 / 10 / 20, about 0.80 / 0.92;
Table 3: environment steps and wall-clock to 80% success, PPO 1.2M steps in 45 min, PPO+SIL 1.0M
in 60 min, on an i9 with an RTX 4070).

Each run trains a registered row (``course_lib/experiments/mobilenav.py``) with one seed and, every
``--eval-every`` steps, measures the deterministic policy's success on the 100 held-out test maps
(episode i on test map i). Wall-clock counts training only (the evaluations are subtracted).
Rows: ``ppo`` (SIL updates 0), ``ppo_sil`` (10, the source's), ``ppo_sil20`` (20, Figure 3's
right point). Each run keeps its folder under ``runs/mobile_seeds/``; with ``--promote`` the runs
of seed 0 become the course's pretrained checkpoints ``course_lib/checkpoints/mobilenav_<algo>.pt``.

Results are saved after every run and a rerun skips runs already done with the same budget, so
an interrupted benchmark resumes::

    python benchmarks/mobile_seeds.py                          # 5 seeds x (ppo, ppo_sil, ppo_sil20)
    python benchmarks/mobile_seeds.py --seeds 0 1 --rows ppo   # a subset
    python benchmarks/mobile_seeds.py --sweep --rows ppo --seeds 0 1 2 --steps 200000 --eval-every 50000
                                       # the seeds in parallel on Ray (course_lib.sweep), into mobile_seeds_sweep.json

writes ``benchmarks/results/mobile_seeds.{json,png}`` (Figure 1, Table 3) and
``benchmarks/results/mobile_sil_updates.{json,png}`` (Figure 3).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import time
from pathlib import Path

import numpy as np
import torch

import course_lib
from course_lib import experiments, sweep
from course_lib.experiments.mobilenav import test_map_options
from course_lib.records import result_header, result_path, save_figure, write_json, write_result
from course_lib.viz.curves import mean_band

RUNS = experiments.runs_dir() / "mobile_seeds"
SUCCESS_TARGET = 0.8  # Table 3: "steps to 80% success"
SIL_UPDATES = {"ppo": 0, "ppo_sil": 10, "ppo_sil20": 20}
SOURCE_TABLE_3 = {"PPO": {"steps": 1_200_000, "minutes": 45}, "PPO+SIL": {"steps": 1_000_000, "minutes": 60}}
SOURCE_FIGURE_3 = {"0": 0.80, "10": 0.92, "20": 0.84}  # section 4.5


def row(name: str) -> experiments.Experiment:
    """The registered row, or for ``ppo_sil20`` the PPO+SIL row with 20 SIL updates per rollout."""
    if name == "ppo_sil20":
        base = experiments.get("mobilenav", "ppo_sil")
        config = dataclasses.replace(base.config, sil=dataclasses.replace(base.config.sil, updates_per_rollout=20))
        return dataclasses.replace(base, config=config, notes=base.notes + " SIL updates per rollout: 20.")
    return experiments.get("mobilenav", name)


def held_out_success(policy, env, episodes: int) -> float:
    r = course_lib.evaluate(policy, env, episodes=episodes, seed=0, reset_options=test_map_options, progress=False)
    return r.success_rate


def run_one(name: str, seed: int, steps: int, eval_every: int, eval_episodes: int) -> dict:
    exp = row(name)
    eval_env = exp.make_env()
    curve = {"seed": seed, "steps": [], "wall_s": [], "test_success": []}
    clock = {"start": time.perf_counter(), "eval": 0.0, "next": eval_every}

    def evaluate_now(agent):
        t = time.perf_counter()
        curve["steps"].append(int(agent.step))
        curve["wall_s"].append(round(t - clock["start"] - clock["eval"], 1))
        curve["test_success"].append(held_out_success(agent.policy(), eval_env, eval_episodes))
        clock["eval"] += time.perf_counter() - t
        print(
            f"  {name} seed {seed}: step {agent.step:>8d}  train {curve['wall_s'][-1]:6.0f} s  "
            f"held-out success {curve['test_success'][-1]:.2f}",
            flush=True,
        )

    def callback(agent):
        if agent.step >= clock["next"]:
            evaluate_now(agent)
            clock["next"] += eval_every

    run_dir = RUNS / f"mobilenav_{name}_s{seed}"
    agent, record = experiments.train(
        exp, total_steps=steps, seed=seed, run_dir=run_dir, callback=callback, progress=False
    )
    if not curve["steps"] or curve["steps"][-1] != agent.step:
        evaluate_now(agent)
    eval_env.close()
    curve["run_dir"] = str(run_dir)
    return curve


class HeldOut:
    """Sweep hooks (``course_lib.sweep``) that measure a trial as ``run_one`` does: every
    ``eval_every`` steps, the deterministic policy's success on the held-out maps, with the
    training wall-clock (evaluations left out). The curve is kept in the trial's folder
    (``held_out.json``), so a resumed trial carries it on."""

    def __init__(self, name: str, eval_every: int, episodes: int):
        self.name, self.eval_every, self.episodes = name, eval_every, episodes

    def start(self, trial, run_dir):
        path = Path(run_dir) / "held_out.json"
        self.curve = (
            json.loads(path.read_text())
            if path.exists()
            else {"seed": trial["seed"], "steps": [], "wall_s": [], "test_success": [], "train_s": 0.0}
        )
        self.env, self.mark = row(self.name).make_env(), time.perf_counter()

    def _evaluate(self, agent, run_dir):
        t = time.perf_counter()
        self.curve["train_s"] += t - self.mark
        self.curve["steps"].append(int(agent.step))
        self.curve["wall_s"].append(round(self.curve["train_s"], 1))
        self.curve["test_success"].append(held_out_success(agent.policy(), self.env, self.episodes))
        write_json(Path(run_dir) / "held_out.json", self.curve)
        print(
            f"  {self.name} seed {self.curve['seed']}: step {agent.step:>8d}  train {self.curve['wall_s'][-1]:6.0f} s"
            f"  held-out success {self.curve['test_success'][-1]:.2f}",
            flush=True,
        )
        self.mark = time.perf_counter()

    def callback(self, agent, trial, run_dir):
        if agent.step >= (len(self.curve["steps"]) + 1) * self.eval_every:
            self._evaluate(agent, run_dir)

    def metrics(self, agent, trial, run_dir):
        if not self.curve["steps"] or self.curve["steps"][-1] != agent.step:
            self._evaluate(agent, run_dir)
        self.env.close()
        return {"final_test_success": self.curve["test_success"][-1], "curve": self.curve}


def run_sweep(args, steps: int, path: Path, out: dict) -> None:
    """Every row's seeds as one sweep each (in parallel on Ray where it is installed)."""
    out["sweeps"] = {}
    for name in args.rows:
        label = f"mobile_seeds_{name}_{steps}_eval{args.eval_every}x{args.eval_episodes}"
        result = sweep.run(
            row(name),
            args.seeds,
            steps=steps,
            name=label,
            hooks=HeldOut(name, args.eval_every, args.eval_episodes),
            address=args.address,
            metric="final_test_success",
        )
        finished = [t for t in result["trials"] if t["status"] == "finished"]
        out["curves"][name] = [{**t["record"]["curve"], "run_dir": os.path.relpath(t["run_dir"])} for t in finished]
        out["sweeps"][name] = {
            k: result[k]
            for k in ("sweep", "scheduler", "wall_clock_s", "cpus_per_trial", "machine_at_start", "machine_at_end")
        }
        out["sweeps"][name]["final_test_success"] = result["groups"]["default"]["metrics"]["final_test_success"]
        failed = [t["name"] for t in result["trials"] if t["status"] != "finished"]
        if failed:
            print(f"{name}: trials {failed} did not finish; run the same command again to resume them")
    header = result_header("mobile_seeds", torch_threads=1)  # the machine as of the sweep's end
    out["date"], out["machine"] = header["date"], header["machine"]
    out["seeds"] = {n: [c["seed"] for c in cs] for n, cs in out["curves"].items()}
    summarise(out)
    write_result(path.stem, out)
    plot(out, path)


def first_reaching(curve: dict, target: float):
    for step, wall, success in zip(curve["steps"], curve["wall_s"], curve["test_success"], strict=True):
        if success >= target:
            return step, wall
    return None, None


def band(curves: list[dict]):
    """Mean and 95% t-interval over seeds at the common evaluation steps."""
    n = min(len(c["steps"]) for c in curves)
    mean, lo, hi = mean_band([c["test_success"][:n] for c in curves])
    return np.array(curves[0]["steps"][:n]), mean, np.clip(lo, 0, 1), np.clip(hi, 0, 1)


def summarise(out: dict) -> None:
    out["table_3"] = {}
    for name, curves in out["curves"].items():
        hits = [first_reaching(c, SUCCESS_TARGET) for c in curves]
        out["table_3"][name] = {
            "steps_to_80": [h[0] for h in hits],
            "wall_s_to_80": [h[1] for h in hits],
            "reached": sum(h[0] is not None for h in hits),
            "runs": len(curves),
            "final_test_success": [c["test_success"][-1] for c in curves],
        }


def plot(out: dict, path: Path) -> None:
    """Figure 1 beside ``path`` (same name, .png) and Figure 3 as ``mobile_sil_updates*.{json,png}``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for name, curves in out["curves"].items():
        steps, mean, lo, hi = band(curves)
        ax.plot(steps, mean, label=f"{name} ({len(curves)} seeds)")
        ax.fill_between(steps, lo, hi, alpha=0.2)
    ax.axhline(SUCCESS_TARGET, color="gray", ls=":", lw=1)
    ax.set(
        xlabel="environment steps",
        ylabel="success on 100 held-out maps",
        ylim=(0, 1.02),
        title="Figure 1, measured: mean and 95% band over seeds",
    )
    ax.legend()
    fig.tight_layout()
    save_figure(fig, path.stem, dpi=100)
    sil_name = (
        path.stem.replace("mobile_seeds", "mobile_sil_updates")
        if "mobile_seeds" in path.stem
        else path.stem + "_sil_updates"
    )

    updates = {
        str(SIL_UPDATES[n]): [{"seed": c["seed"], "test_success": c["test_success"][-1]} for c in curves]
        for n, curves in out["curves"].items()
    }
    sil = {
        "benchmark": "mobile_seeds",
        "what": "Figure 3 of [sources: mobile robot]: held-out success at the "
        "end of training against SIL updates per rollout",
        "date": out["date"],
        "machine": out["machine"],
        "budget": out["budget"],
        "seeds": out["seeds"],
        "updates": sorted(int(k) for k in updates),
        "runs": updates,
        "source": SOURCE_FIGURE_3,
    }
    write_result(sil_name, sil)
    fig, ax = plt.subplots(figsize=(5, 3.6))
    for k in sil["updates"]:
        values = [r["test_success"] for r in updates[str(k)]]
        ax.scatter([k] * len(values), values, color="C0", alpha=0.5)
        ax.errorbar(k, np.mean(values), fmt="o", color="C0", ms=9)
    ax.plot([int(k) for k in SOURCE_FIGURE_3], list(SOURCE_FIGURE_3.values()), "s--", color="C1", label="source")
    ax.set(
        xlabel="SIL updates per rollout",
        ylabel="held-out success at the end",
        ylim=(0, 1.02),
        title="Figure 3, measured (dots: seeds)",
    )
    ax.legend()
    fig.tight_layout()
    save_figure(fig, sil_name, dpi=100)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rows", nargs="+", default=list(SIL_UPDATES), choices=list(SIL_UPDATES))
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    parser.add_argument("--steps", type=int, default=None, help="training steps per run (default: the row's)")
    parser.add_argument("--eval-every", type=int, default=100_000)
    parser.add_argument("--eval-episodes", type=int, default=100)
    parser.add_argument(
        "--promote", action="store_true", help="make the seed-0 runs of ppo and ppo_sil the course's checkpoints"
    )
    parser.add_argument("--sweep", action="store_true", help="run each row's seeds through course_lib.sweep (Ray)")
    parser.add_argument("--address", default=None, help="with --sweep: a Ray cluster (auto or ray://HOST:10001)")
    parser.add_argument(
        "--out",
        default=None,
        help="result file name in benchmarks/results (default: "
        "mobile_seeds.json, with --sweep mobile_seeds_sweep.json)",
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    path = result_path(args.out or ("mobile_seeds_sweep" if args.sweep else "mobile_seeds"))
    steps = args.steps or row("ppo").total_steps
    budget = {
        "total_steps": steps,
        "eval_every": args.eval_every,
        "eval_episodes": args.eval_episodes,
        "seeds": args.seeds,
        "eval": "deterministic policy, episode i on held-out test map i",
    }
    out = json.loads(path.read_text()) if path.exists() else {}
    if out.get("budget", {}).get("total_steps") != steps or out.get("budget", {}).get("eval_every") != args.eval_every:
        out = {}  # a different budget: start over
    out.update(
        {
            "benchmark": "mobile_seeds",
            "what": "Figure 1 and Table 3 of [sources: mobile robot]: held-out success along training, over seeds",
            "budget": budget,
            "source_table_3": SOURCE_TABLE_3,
        }
    )
    out.setdefault("curves", {})
    out.setdefault("configs", {})
    for name in args.rows:
        exp = row(name)
        out["configs"][name] = {
            "env_kwargs": exp.env_kwargs,
            "config": exp.config.to_dict(),
            "notes": exp.notes,
            "wrappers": [getattr(w, "__name__", repr(w)) for w in exp.wrappers],
        }
    if args.sweep:
        run_sweep(args, steps, path, out)
    for seed in [] if args.sweep else args.seeds:  # seeds outermost: an interrupted run has every row's seeds
        for name in args.rows:
            done = [c for c in out["curves"].get(name, []) if c["seed"] == seed]
            if done:
                print(f"{name} seed {seed}: done already (final {done[0]['test_success'][-1]:.2f})")
                continue
            print(f"{name} seed {seed}: training {steps} steps", flush=True)
            curve = run_one(name, seed, steps, args.eval_every, args.eval_episodes)
            out["curves"].setdefault(name, []).append(curve)
            out["curves"][name].sort(key=lambda c: c["seed"])
            header = result_header("mobile_seeds", torch_threads=1)  # the machine as of this run's end
            out["date"], out["machine"] = header["date"], header["machine"]
            out["seeds"] = {n: [c["seed"] for c in cs] for n, cs in out["curves"].items()}
            out["budget"]["seeds"] = sorted({s for seeds in out["seeds"].values() for s in seeds})
            summarise(out)
            write_result(path.stem, out)
            plot(out, path)
            if seed == 0 and name in ("ppo", "ppo_sil") and args.promote:
                experiments.promote(experiments.get("mobilenav", name), curve["run_dir"])
    for name, t in out.get("table_3", {}).items():
        print(
            f"{name:10s} reached {SUCCESS_TARGET:.0%} in {t['reached']}/{t['runs']} runs; steps {t['steps_to_80']}; "
            f"final held-out success {t['final_test_success']}"
        )


if __name__ == "__main__":
    main()
