"""Mobile robot: PPO and PPO+SIL with a bounded action distribution, over seeds.

The registered rows (``course_lib/experiments/mobilenav.py``) use an unbounded Gaussian whose
actions the env clips; on the held-out maps the shipped policies' means lie outside the bounds
on 61-89% of steps (``mobile_action_bounds.json``), so PPO's ratios and SIL's imitated actions
are those of actions never executed. Each variant here changes one thing in a registered row:

- ``ppo_tanh`` / ``ppo_sil_tanh``: ``PPOConfig.action_dist="tanh"``, a tanh-squashed Gaussian
  (the action scored is the one executed; deterministic action tanh(mean));
- ``ppo`` / ``ppo_sil``: the rows as first registered (``FIRST_TRAIN_ENV``, before the reverse penalty, which every
  variant here starts from), rerun under this protocol (for the kept policy);
- ``ppo_sil_oh2018`` / ``ppo_sil_tanh_oh2018``: SIL as its paper's PPO code gives it
  (``SILConfig.oh2018()``: prioritised replay by (R - V)+, value weight 0.01, SIL loss x0.1).

Protocol (``benchmarks/mobile_seeds.py``'s, plus a validation set): every ``--eval-every`` steps
the deterministic policy's success on the 100 held-out test maps (episode i on test map i), and
on 100 validation maps (``course_lib.experiments.mobilenav.validation_map_options``: random-set maps
``VALIDATION_MAPS + i``, neither test maps nor, but for a negligible chance, training maps); the policy with the best validation success is kept. The
final policy and the kept one are reported separately: the kept policy is chosen on validation
maps, so its held-out success is not selected on the maps it is scored on. Wall-clock counts
training only.

Resumable: the results file is rewritten after every evaluation (a run in progress under
``partial``), and the full training checkpoint every ``--eval-every`` steps, so an interrupted
benchmark carries on where it stopped (a resumed run's envs restart their episodes)::

    python benchmarks/mobile_bounded.py --variants ppo_sil_tanh ppo_tanh --seeds 0 1 2

writes ``benchmarks/results/mobile_bounded.{json,png}``; policies go to ``runs/mobile_bounded/``.

Measured (800k steps, seeds 0-2; the table is ``table`` in the results file): neither change holds.
With the tanh policy, PPO+SIL still peaks early (0.86-0.93 held-out at 300-600k) and falls (final
0.48 / 0.82 / 0.33; seed 1 passed through 0.01 at 700k), although its outputs are now never outside
the bounds and saturated (|a| >= 0.99) on at most 7% of steps (``mobile_action_bounds_tanh.json``,
median |a| 0.91-0.97); its validation-kept policies score 0.82 / 0.84 / 0.93. PPO
alone gets worse with it (final 0.30 / 0.69 / 0.83; the Gaussian row's same seeds in
``mobile_seeds.json``: 0.83 / 0.77 / 0.71). Oh et al.'s SIL settings fall harder (0.75-0.86
peaks, final 0.00 / 0.00 / 0.03). In every SIL run the policy's std ends at 0.66-1.11, where PPO
alone narrows it to 0.40-0.53: the fall is not the clipping.

After these, eight more leads (nine runs), each one change to the PPO+SIL row, on seed 0 (800k steps, or stopped once
clearly behind), in ``benchmarks/results/mobile_sil_variants.json`` (run side by side, one per core, each into
its own ``--out``, then gathered with ``--merge``)::

    python benchmarks/mobile_bounded.py --variants ppo_sil_crash100 --seeds 0 --out mobile_sil_crash
    python benchmarks/mobile_bounded.py --out mobile_sil_variants --merge mobile_sil_crash ... --variants ppo_crash100 --seeds 0

Measured on seed 0: every one falls. Final / validation-kept held-out success: std schedule 1 -> 0.1 0.00 / 0.69
(sampled 0.00: the whole policy fails); SIL's own Adam 0.00 / 0.88; SIL as an early auxiliary (no value loss,
mean only, weight 1 -> 0) 0.61 / 0.61; the executed (clipped) actions in SIL's memory 0.12 / 0.13;
a contact costing 100 0.18 / 0.92 (sampled 0.94), where PPO with the same
reward ends at 0.74 / 0.83; a 1e4-step memory (0.00 at 400k, sampled 0.54), tanh with mean-only imitation
(0.35 at 200k) and no SIL value loss (0.52 at 400k, sampled 0.06) were stopped. In the falls that
keep the sampled policy, the mean action has become almost constant: with the contact cost, both wheels
near (-0.99, -0.84) with an std over an episode of 0.08-0.12 (PPO's: 0.5), so it circles until time runs out.

Over 5 seeds with the contact cost (the PPO row 5 seeds): PPO+SIL 0.18 / 0.87 / 0.81 / 0.11 / 0.82 (mean 0.56;
kept 0.92 / 0.86 / 0.84 / 0.89 / 0.87, mean 0.88); PPO 0.74 / 0.75 / 0.04 / 0.79 / 0.74 (mean 0.61; kept 0.83 /
0.75 / 0.12 / 0.85 / 0.80, mean 0.67). Both rows become unstable with it (some seeds of each fall to near 0),
and neither final mean reaches 0.82.

Then (seed 0 first, in ``mobile_sil_variants.json``): a categorical 5 x 5 grid falls the same way (PPO+SIL 0.00 final),
and what every fall shared was a robot driving backwards (``mobile_agents.py direction``). With the reverse cost
(``reverse_penalty=1``, the registered rows now): PPO 0.89 / 0.91 / 0.90 / 0.90 / 0.87 (mean 0.89, 80% in 5/5 seeds by
200k); PPO+SIL 0.59 / 0.50 / 0.73; with tanh PPO+SIL 0.70 / 0.71 / 0.69 and PPO 0.94 / 0.87 / 0.89; SIL's weight
1 -> 0 0.81 / 0.64 / 0.81 / 0.64 / 0.35 (80% first at a median 100k); mean-only SIL 0.25 (seed 0); Oh et al.'s
settings 0.03 at 700k (stopped). PPO+SIL's final policy stays below PPO's on the same reward.

Last, SIL for the start only (``SILConfig.start_only``: its weight 1 -> 0 over the first 200k steps, plain PPO for the
other 600k), 5 seeds each: with the std imitated too (``ppo_sil_norev_early``) 0.90 / 0.86 / 0.89 / 0.88 / 0.90 (mean
0.89), with the mean only (``ppo_sil_norev_early_mean_only``) 0.89 / 0.88 / 0.93 / 0.91 / 0.93 (mean 0.91; final
validation mean 0.95 against 0.94, so this is the registered PPO+SIL row now); both reach 80 % at 100k steps in 4 of
5 seeds (PPO: 2 of 5; median 100k against 200k). The final policy holds, and matches PPO's (0.89) within the seeds'
spread.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import time
from pathlib import Path

import numpy as np
import torch

import course_lib
from course_lib import experiments
from course_lib.agents import SILConfig
from course_lib.agents.checkpoint import read_checkpoint
from course_lib.envs.wrappers import DiscretizeAction
from course_lib.experiments.mobilenav import FIRST_TRAIN_ENV, test_map_options, validation_map_options
from course_lib.records import result_header, result_path, write_result

OUT = result_path("mobile_bounded")
RUNS = Path("runs") / "mobile_bounded"
SUCCESS_TARGET = 0.8
# The notes of every variant built on the PPO+SIL row, whose SIL variant() pins to the source's.
SOURCE_SIL_NOTES = "The PPO row plus the source's SIL (10 updates per rollout, batch 128, buffer 1e5)."
# The mobile-robot navigation source: Table 1 (success, 100 episodes), Table 2 (5 training maps / 100 held-out
# maps), Table 3 (aggregated environment steps to 80% success).
SOURCE = {
    "PPO": {"table_1": 0.80, "train_maps": 0.83, "test_maps": 0.70, "steps_to_80": 1_200_000},
    "PPO+SIL": {"table_1": 0.92, "train_maps": 0.93, "test_maps": 0.82, "steps_to_80": 1_000_000},
}
VARIANTS = {  # name: (registered row, PPOConfig overrides[, env overrides[, wrappers added outermost]])
    "ppo_tanh": ("ppo", {"action_dist": "tanh"}),
    "ppo_sil_tanh": ("ppo_sil", {"action_dist": "tanh"}),
    "ppo": ("ppo", {}),
    "ppo_sil": ("ppo_sil", {}),
    "ppo_sil_oh2018": ("ppo_sil", {"sil": SILConfig.oh2018()}),
    "ppo_sil_tanh_oh2018": ("ppo_sil", {"action_dist": "tanh", "sil": SILConfig.oh2018()}),
    # After these: every SIL run ends with a wide std (0.66-1.11) and a sampled policy far better than its
    # mean. Four tests of that lead (benchmarks/results/mobile_sil_variants.json):
    "ppo_std_anneal": ("ppo", {"std_schedule": (1.0, 0.1)}),  # the std a schedule, 1 -> 0.1, for both rows
    "ppo_sil_std_anneal": ("ppo_sil", {"std_schedule": (1.0, 0.1)}),
    "ppo_sil_small_buffer": ("ppo_sil", {"sil": SILConfig(capacity=10_000)}),  # imitate the last ~5 rollouts only
    "ppo_sil_tanh_mean_only": ("ppo_sil", {"action_dist": "tanh", "sil": SILConfig(imitate_std=False)}),
    # The std schedule did not stop the fall: at 550-650k steps episodes shorten to ~115 steps of crashes while
    # SIL's value loss (0.5 (R - V)^2 on its memory) has grown from 3 to ~450, where PPO's stays near 10. So:
    "ppo_sil_no_value": ("ppo_sil", {"sil": SILConfig(value_coef=0.0)}),  # SIL leaves the critic to PPO
    # ... and SIL as an auxiliary for the start only: the critic PPO's, the std PPO's, the SIL weight 1 -> 0.
    # The source's SIL with an Adam of its own: does SIL's share of PPO's Adam statistics slow PPO's steps?
    "ppo_sil_own_adam": ("ppo_sil", {"sil": SILConfig(separate_optimizer=True)}),
    "ppo_sil_aux": ("ppo_sil", {"sil": SILConfig(value_coef=0.0, imitate_std=False, weight_schedule="linear")}),
    # Every fall above ends with a mean action that drives into an obstacle within ~100 steps (own_adam, seed 0: both
    # wheels at -0.9, a contact in 10 of 10 episodes) while the sampled policy still succeeds. The training reward
    # pays for that: near an obstacle it costs 1 per step (discounted, up to 1 / (1 - 0.99) = 100) and a contact
    # only 10 and the end of the episode, so a quick crash beats a long struggle; SIL copies what paid best. A
    # contact that costs 100 makes a crash the worst way out, for both rows (the third entry: env overrides):
    # The mean SIL leaves behind sits beyond the bounds on one wheel (seed 0 above: on 96% of steps): the memory
    # holds the Gaussian's samples, which the env clipped, so SIL pulls the mean towards values the robot never ran.
    "ppo_sil_executed": ("ppo_sil", {"sil": SILConfig(imitate_executed=True)}),
    "ppo_crash100": ("ppo", {}, {"collision_penalty": 100.0}),
    "ppo_sil_crash100": ("ppo_sil", {}, {"collision_penalty": 100.0}),
    # In those falls the sampled policy keeps succeeding while its mean does not: where two ways round an obstacle
    # both paid, SIL's Gaussian likelihood is maximised by a mean between them (and a wide std), and the
    # deterministic action drives that average. A categorical policy over a grid of wheel-speed pairs can hold both
    # modes, and its deterministic action (the argmax) is one of them. Both rows on the same 5 x 5 grid
    # ({-1, -0.5, 0, 0.5, 1}^2, 25 actions), as Tang and Agrawal (AAAI 2020) discretise PPO's actions:
    "ppo_grid5": ("ppo", {}, {}, (functools.partial(DiscretizeAction, bins=5, mode="grid"),)),
    "ppo_sil_grid5": ("ppo_sil", {}, {}, (functools.partial(DiscretizeAction, bins=5, mode="grid"),)),
    # The categorical policy falls as the Gaussian did (seed 0: 0.64 at 600k, 0.00 at 700k; sampled 0.78), so the mean
    # between modes is not it. What the falls share: the policies drive backwards. On 10 test maps the deterministic
    # action reverses on 68% of steps for the shipped PPO and on 100% for the shipped PPO+SIL (87% for the grid
    # PPO+SIL, which collides in 10 of 10). The sensors look ahead (only the +-150 degree pair looks back), so a robot
    # that reverses rarely sees an obstacle and rarely pays the proximity term; SIL copies the returns that paid.
    # A step backwards at full speed costing as much as a step seen near an obstacle (1) takes that gain away:
    "ppo_norev": ("ppo", {}, {"reverse_penalty": 1.0}),
    "ppo_sil_norev": ("ppo_sil", {}, {"reverse_penalty": 1.0}),
    # With it PPO holds (seed 0: 0.88 at 200k, 0.91 at 700k) and PPO+SIL still peaks and falls (0.88 at 300k, 0.27 at
    # 600k). SIL as Oh et al. give it (prioritised by (R - V)+, value weight 0.01, loss x0.1), on the same reward:
    "ppo_sil_norev_oh2018": ("ppo_sil", {"sil": SILConfig.oh2018()}, {"reverse_penalty": 1.0}),
    # That falls further (0.05 at 600k). The plain SIL's fall with the cost (seed 0, final 0.59, sampled 0.90) now
    # drives forwards on every step, at 93% of full speed on average, and never turns on the spot: the mean
    # saturates, as before the cost. So the cost and the bounded (tanh) policy of the first two variants, together:
    "ppo_norev_tanh": ("ppo", {"action_dist": "tanh"}, {"reverse_penalty": 1.0}),
    "ppo_sil_norev_tanh": ("ppo_sil", {"action_dist": "tanh"}, {"reverse_penalty": 1.0}),
    # ... and the std: SIL's imitation widens it (-log pi of an action far from the mean falls as the std grows), so
    # its sampled policy and its mean part ways (std 0.66-1.11 at the end of every SIL run, PPO's 0.40-0.53). With
    # the cost, SIL moving the mean only, the std left to PPO:
    "ppo_sil_norev_mean_only": ("ppo_sil", {"sil": SILConfig(imitate_std=False)}, {"reverse_penalty": 1.0}),
    # With the cost every SIL variant peaks sooner than PPO (0.97 held-out at 100k on seed 1) and falls, while PPO
    # alone holds at about 0.9 from 300k on. SIL as a start-up aid, then: its loss weighted by 1 - progress.
    "ppo_sil_norev_linear": ("ppo_sil", {"sil": SILConfig(weight_schedule="linear")}, {"reverse_penalty": 1.0}),
    # That reaches 80% sooner (a median 100k, PPO's 200k) and still falls while SIL's weight is above ~0.5 (300-500k);
    # the mean-only run held until 200k. SIL for the start only, then: its weight 1 -> 0 over the first 200k steps
    # (a quarter of training), plain PPO for the rest; with the std SIL's to move, and left to PPO. Both hold (5 seeds:
    # final means 0.89 and 0.91); the mean-only one, better on the validation maps, is the registered row now.
    "ppo_sil_norev_early": ("ppo_sil", {"sil": SILConfig.start_only()}, {"reverse_penalty": 1.0}),
    "ppo_sil_norev_early_mean_only": (
        "ppo_sil",
        {"sil": SILConfig.start_only(imitate_std=False)},
        {"reverse_penalty": 1.0},
    ),
}


def variant(name: str) -> experiments.Experiment:
    base_name, overrides, *rest = VARIANTS[name]
    env_overrides = rest[0] if rest else {}
    extra_wrappers = rest[1] if len(rest) > 1 else ()
    base = experiments.get("mobilenav", base_name)
    # Every variant changes the source's SIL (the row's SIL when these ran), whatever the row's SIL is today.
    pinned = {"sil": SILConfig()} if base_name == "ppo_sil" else {}
    config = dataclasses.replace(base.config, **{**pinned, **overrides})
    notes = SOURCE_SIL_NOTES if pinned else base.notes
    changed = {**overrides, **{f"env.{k}": v for k, v in env_overrides.items()}}
    if extra_wrappers:
        changed["wrappers"] = [f"{w.func.__name__}({w.keywords})" for w in extra_wrappers]
    return dataclasses.replace(
        base,
        config=config,
        env_kwargs={**FIRST_TRAIN_ENV, **env_overrides},  # the rows' env before the reverse penalty, plus the variant's
        wrappers=tuple(base.wrappers) + tuple(extra_wrappers),
        notes=notes + (f" Changed: {changed}." if changed else ""),
    )


def success(policy, env, options, episodes: int, deterministic: bool = True) -> float:
    return course_lib.evaluate(
        policy, env, episodes=episodes, seed=0, reset_options=options, progress=False, deterministic=deterministic
    ).success_rate


def load() -> dict:
    return json.loads(OUT.read_text()) if OUT.exists() else {"runs": {}}


def save(out: dict) -> None:
    header = result_header(
        "mobile_bounded", torch_threads=1, note="2-core machine shared with other jobs; one training process at a time"
    )
    out.update(
        {
            "benchmark": "benchmarks/mobile_bounded.py",
            "source": SOURCE,
            "date": header["date"],
            "machine": header["machine"],
        }
    )
    summarise(out)
    write_result(OUT.stem, out)


def run_one(name: str, seed: int, steps: int, eval_every: int, episodes: int, out: dict) -> dict:
    exp = variant(name)
    key = f"{name} s{seed}"
    RUNS.mkdir(parents=True, exist_ok=True)
    run_dir = RUNS / f"{name}_s{seed}"  # experiments.train writes run.pt (resumable) and policy.pt there
    run_file, policy_file, kept_file = run_dir / "run.pt", run_dir / "policy.pt", run_dir / "kept.pt"
    partial = out.setdefault("partial", {}).get(key)
    resume = partial is not None and run_file.exists()
    if resume:  # keep the curve up to the checkpoint the run resumes from
        at = read_checkpoint(run_file)["step"]
        run = partial
        for k in ("steps", "train_s", "test_success", "test_success_sampled", "validation_success", "policy_std"):
            run[k] = [v for v, s in zip(run.get(k, []), run["steps"], strict=False) if s <= at]  # absent: []
        run["resumed_at"] = run.get("resumed_at", []) + [at]
        print(f"{key}: resuming at step {at}", flush=True)
    else:
        run = {
            "variant": name,
            "seed": seed,
            "total_steps": steps,
            "eval_every": eval_every,
            "config": exp.config.to_dict(),
            "steps": [],
            "train_s": [],
            "test_success": [],
            "test_success_sampled": [],
            "validation_success": [],
            "policy_std": [],  # the Gaussian's mean std at each evaluation
            "kept": None,
        }
    eval_env = exp.make_env()
    clock = {
        "start": time.perf_counter(),
        "eval": 0.0,
        "before": run["train_s"][-1] if run["train_s"] else 0.0,
        "next": (len(run["steps"]) + 1) * eval_every,
    }

    def evaluate_now(agent):
        t = time.perf_counter()
        policy = agent.policy()
        run["steps"].append(int(agent.step))
        run["train_s"].append(round(clock["before"] + t - clock["start"] - clock["eval"], 1))
        run["test_success"].append(success(policy, eval_env, test_map_options, episodes))
        run["test_success_sampled"].append(success(policy, eval_env, test_map_options, episodes // 2, False))
        run["validation_success"].append(success(policy, eval_env, validation_map_options, episodes))
        log_std = getattr(agent.actor, "log_std", None)  # a categorical policy has none
        run.setdefault("policy_std", []).append(
            None if log_std is None else round(float(log_std.detach().exp().mean()), 3)
        )
        best = run["kept"]
        if best is None or run["validation_success"][-1] > best["validation_success"]:
            agent.save(kept_file)
            run["kept"] = {
                "step": int(agent.step),
                "validation_success": run["validation_success"][-1],
                "test_success": run["test_success"][-1],
                "policy_file": str(kept_file),
            }
        out["partial"][key] = run
        save(out)
        clock["eval"] += time.perf_counter() - t
        print(
            f"  {key}: step {agent.step:>7d}  train {run['train_s'][-1]:5.0f} s  held-out {run['test_success'][-1]:.2f}"
            f" (sampled {run['test_success_sampled'][-1]:.2f})  validation {run['validation_success'][-1]:.2f}",
            flush=True,
        )

    def callback(agent):
        if agent.step >= clock["next"]:
            evaluate_now(agent)
            clock["next"] += eval_every

    agent, _ = experiments.train(
        exp,
        total_steps=steps,
        seed=seed,
        run_dir=run_dir,
        checkpoint_every=eval_every,
        resume=resume,
        callback=callback,
        progress=False,
    )
    if not run["steps"] or run["steps"][-1] != agent.step:
        evaluate_now(agent)
    eval_env.close()
    experiments.export_policy(kept_file, kept_file)  # the kept policy without its optimiser state
    run["policy_file"] = str(policy_file)
    del out["partial"][key]
    return run


def first_reaching(run: dict, target: float = SUCCESS_TARGET):
    return next((s for s, v in zip(run["steps"], run["test_success"], strict=True) if v >= target), None)


def summarise(out: dict) -> None:
    table = {}
    for name in VARIANTS:
        runs = [r for r in out["runs"].values() if r["variant"] == name]
        if not runs:
            continue
        final = [r["test_success"][-1] for r in runs]
        kept = [r["kept"]["test_success"] for r in runs]
        table[name] = {
            "seeds": [r["seed"] for r in runs],
            "steps": runs[0]["total_steps"],
            "final_test_success": final,
            "final_mean": round(float(np.mean(final)), 3),
            "final_range": [min(final), max(final)],
            "final_sampled_success": [r["test_success_sampled"][-1] for r in runs],
            "kept_test_success": kept,
            "kept_mean": round(float(np.mean(kept)), 3),
            "kept_step": [r["kept"]["step"] for r in runs],
            "peak_test_success": [max(r["test_success"]) for r in runs],
            "steps_to_80": [first_reaching(r) for r in runs],
            "train_s": [r["train_s"][-1] for r in runs],
        }
    out["table"] = table


def plot(out: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    for i, name in enumerate(VARIANTS):
        runs = [r for r in out["runs"].values() if r["variant"] == name]
        if not runs:
            continue
        n = min(len(r["steps"]) for r in runs)
        for r in runs:
            ax.plot(r["steps"], r["test_success"], color=f"C{i}", lw=0.7, alpha=0.4)
        mean = np.mean([r["test_success"][:n] for r in runs], 0)
        ax.plot(runs[0]["steps"][:n], mean, "o-", color=f"C{i}", label=f"{name} (mean of {len(runs)} seeds)")
    seeds_file = result_path("mobile_seeds")  # the registered (Gaussian) rows, same protocol without validation
    for name, curves in json.loads(seeds_file.read_text())["curves"].items() if seeds_file.exists() else []:
        if name in ("ppo", "ppo_sil"):
            n = min(len(c["steps"]) for c in curves)
            ax.plot(
                curves[0]["steps"][:n],
                np.mean([c["test_success"][:n] for c in curves], 0),
                "--",
                color="k" if name == "ppo" else "C3",
                label=f"{name}, Gaussian (mobile_seeds, {len(curves)} seeds)",
            )
    ax.axhline(SOURCE["PPO+SIL"]["test_maps"], color="C2", ls=":", lw=1, label="source PPO+SIL, held-out maps")
    ax.axhline(SOURCE["PPO"]["test_maps"], color="gray", ls=":", lw=1, label="source PPO, held-out maps")
    ax.set(
        xlabel="environment steps",
        ylabel="success on 100 held-out maps",
        ylim=(0, 1.02),
        title=f"{OUT.stem}: held-out success; thin lines: seeds",
    )
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(OUT.with_suffix(".png"), dpi=100)
    plt.close(fig)


def main():
    global OUT
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--variants", nargs="+", default=["ppo_sil_tanh", "ppo_tanh"], choices=list(VARIANTS))
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--steps", type=int, default=800_000)
    parser.add_argument("--eval-every", type=int, default=100_000)
    parser.add_argument("--eval-episodes", type=int, default=100)
    parser.add_argument(
        "--merge",
        nargs="+",
        default=[],
        metavar="NAME",
        help="first copy the finished runs of these result files (written by processes run side by side, one per "
        "core, each with its own --out) into this one",
    )
    parser.add_argument(
        "--out",
        default="mobile_bounded",
        help="result name (a smoke test: COURSE_RESULTS_DIR=/tmp/x to write elsewhere)",
    )
    args = parser.parse_args()
    OUT = result_path(args.out)
    torch.set_num_threads(1)
    out = load()
    for name in args.merge:  # runs of the same protocol from other result files; a run here already wins
        other = json.loads(result_path(name).read_text())
        for key, run in other["runs"].items():
            out["runs"].setdefault(key, run)
        for key, run in other.get("partial", {}).items():  # stopped runs: kept, and resumed if run again
            if key not in out["runs"]:
                out.setdefault("partial", {}).setdefault(key, run)
    if args.merge:
        save(out)
        plot(out)
    for seed in args.seeds:  # seeds outermost: an interrupted benchmark has every variant at the same seeds
        for name in args.variants:
            key = f"{name} s{seed}"
            if key in out["runs"] and out["runs"][key]["total_steps"] == args.steps:
                print(f"{key}: done already (final {out['runs'][key]['test_success'][-1]:.2f})")
                continue
            print(f"{key}: training {args.steps} steps", flush=True)
            out["runs"][key] = run_one(name, seed, args.steps, args.eval_every, args.eval_episodes, out)
            save(out)
            plot(out)
    for name, t in out.get("table", {}).items():
        print(
            f"{name:14s} seeds {t['seeds']}: final {t['final_test_success']} (mean {t['final_mean']}), "
            f"kept {t['kept_test_success']}, steps to 80% {t['steps_to_80']}"
        )


if __name__ == "__main__":
    main()
