"""Every algorithm on the Stewart platform: the results table of chapters 07 and 08.

    python benchmarks/stewart_agents.py            # evaluate the committed checkpoints (a few minutes)
    python -m course_lib train --robot stewart --algo sac   # retrain a row first (long: see the budgets)

For each trained row of ``course_lib/experiments/stewart.py`` (SAC, TD3, PPO, PPO+SIL, DQN)
and for the IK+PD baseline, the deterministic policy runs ``--episodes`` episodes, with
held-out seeds from 1000, on the circle it was trained on ([sources: parallel robots], section 5) and on two
targets it never saw: a figure-eight and point-to-point moves. Reported per trajectory: the
RMS position error (mm, mean over episodes), how many episodes ran their full 10 s (an early
end means the platform fell or left the workspace) and the mean return; per row: the
training budget and wall-clock, copied from the checkpoint's run record.

The learning curves come from the training runs themselves: the return of every training
episode (the checkpoint's log) and the RMS error of the deterministic policy measured every
few thousand steps during training (``results/stewart_<algo>_progress.json``, written by the
first checkpoints' runs, ``benchmarks/stewart_train.py``, since retired: ``benchmarks/README.md``).
The source's three phases of training (exploration, rapid learning, fine-tuning) are found on
every row's curve where the smoothed return crosses 10 % and 90 % of its total rise
(``rows.<algo>.phases``), and shaded on the plot for the run that learned most.

Writes ``results/stewart_agents.json`` and ``results/stewart_agents.png``.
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

from course_lib import experiments  # noqa: E402
from course_lib.agents import TrainingLog, load_policy, registry  # noqa: E402
from course_lib.analysis import training_phases  # noqa: E402
from course_lib.controllers.ik_pd import IKPDController  # noqa: E402
from course_lib.evaluate import evaluate  # noqa: E402
from course_lib.records import result_header, result_path, save_figure, write_result  # noqa: E402
from course_lib.viz.curves import smooth  # noqa: E402

ALGOS = tuple(e.algo for e in experiments.rows("stewart"))  # sac, td3, ppo, ppo_sil, dqn
LABELS = {
    **{a: registry.get(a).label for a in ALGOS},
    "dqn": "DQN (branching head, per-leg increments)",
    "ik_pd": "IK+PD",
}
TRAJECTORIES = ("circle", "figure_eight", "point_to_point")
TARGET_MM = 5.0  # the aim for SAC on the circle (the source's bonus tolerance is 10 mm)
EVAL_SEED = 1000


def evaluate_row(name, policy, env, episodes: int) -> dict:
    out = {}
    for traj in TRAJECTORIES:
        t0 = time.perf_counter()
        r = evaluate(
            policy,
            env,
            episodes=episodes,
            seed=EVAL_SEED,
            progress=False,
            name=name,
            reset_options={"trajectory": traj},
        )
        full = int(sum(n >= env.unwrapped.config.max_episode_steps for n in r.lengths))
        out[traj] = {
            "rms_position_mm": 1000 * r.extra["rms_position_error"],
            "rms_orientation_mrad": 1000 * r.extra["rms_orientation_error"],
            "full_episodes": full,
            "episodes": r.episodes,
            "mean_steps": r.mean_steps,
            "mean_return": r.mean_return,
            "eval_wall_s": time.perf_counter() - t0,
        }
        print(
            f"  {name:8s} {traj:15s} rms {out[traj]['rms_position_mm']:7.2f} mm  full {full}/{r.episodes}  "
            f"return {r.mean_return:9.1f}",
            flush=True,
        )
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--episodes", type=int, default=5)
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    header = result_header(
        "stewart_agents",
        budget={"episodes_per_trajectory": args.episodes},
        seeds=f"{EVAL_SEED}..{EVAL_SEED + args.episodes - 1}",
        torch_threads=1,
        note="2-core machine shared with five other engineers' jobs while training and measuring: "
        "wall-clock figures are upper bounds for an idle machine",
    )

    rows, curves = {}, {}
    sac = experiments.get("stewart", "sac")
    env = sac.make_env()  # the same env settings and reward for IK+PD as for the learners
    print("IK+PD baseline", flush=True)
    rows["ik_pd"] = {
        "label": LABELS["ik_pd"],
        "total_steps": 0,
        "wall_clock_s": 0.0,
        "eval": evaluate_row("ik_pd", IKPDController(env), env, args.episodes),
    }
    for algo in ALGOS:
        exp = experiments.get("stewart", algo)
        if not exp.checkpoint.exists():
            print(f"{algo}: no checkpoint at {exp.checkpoint}; skipped", flush=True)
            continue
        record = json.loads(exp.checkpoint.with_suffix(".json").read_text())
        row_env = exp.make_env()
        print(f"{algo}: {record['total_steps']} steps, {record['wall_clock_s']:.0f} s of training", flush=True)
        rows[algo] = {
            "label": LABELS[algo],
            "total_steps": record["total_steps"],
            "wall_clock_s": record["wall_clock_s"],
            "trained_on": record.get("machine"),
            "trained_date": record.get("date"),
            "notes": exp.notes,
            "eval": evaluate_row(algo, load_policy(exp.checkpoint, row_env), row_env, args.episodes),
        }
        circle = rows[algo]["eval"]["circle"]
        rows[algo]["reached_5mm_on_circle"] = bool(
            circle["rms_position_mm"] <= TARGET_MM and circle["full_episodes"] == circle["episodes"]
        )
        log = TrainingLog.load(exp.checkpoint)
        progress_path = result_path(f"stewart_{algo}_progress")
        progress = json.loads(progress_path.read_text()) if progress_path.exists() else None
        curves[algo] = {"steps": log.steps.tolist(), "returns": log.returns.tolist(), "progress": progress}
        rows[algo]["phases"] = training_phases(log.steps, log.returns)
        if progress and progress["rms_mm"]:
            ok = [
                s
                for s, e, n in zip(progress["step"], progress["rms_mm"], progress["steps"], strict=True)
                if e <= TARGET_MM and n >= 1000
            ]
            rows[algo]["first_step_at_or_below_5mm"] = ok[0] if ok else None

    result = {
        **header,
        "machine_note": header["machine"]["note"],  # chapter 08 quotes it
        "source": "[sources: parallel robots], sections 4-7 (the source trains SAC for 5e5 steps)",
        "protocol": {
            "episodes_per_trajectory": args.episodes,
            "first_seed": EVAL_SEED,
            "deterministic": True,
            "trained_on": "circle",
            "unseen": ["figure_eight", "point_to_point"],
            "target_mm": TARGET_MM,
            "reward": "source reward + PrecisionReward (course_lib/envs/stewart_rewards.py); RMS error in mm "
            "is independent of the reward",
        },
        "rows": rows,
        "curves": curves,
    }
    write_result("stewart_agents", result)
    save_figure(plot(result), "stewart_agents")
    print(table(result))
    return 0


def table(result) -> str:
    lines = [f"{'row':18s} {'steps':>8s} {'train s':>8s} " + " ".join(f"{t:>22s}" for t in TRAJECTORIES)]
    for row in result["rows"].values():
        cells = [
            f"{row['eval'][t]['rms_position_mm']:8.2f} mm {row['eval'][t]['full_episodes']}/"
            f"{row['eval'][t]['episodes']} full"
            for t in TRAJECTORIES
        ]
        lines.append(
            f"{row['label']:18s} {row['total_steps']:8d} {row['wall_clock_s']:8.0f} "
            + " ".join(f"{c:>22s}" for c in cells)
        )
    return "\n".join(lines)


def plot(result):
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.6))
    ax = axes[0]
    for algo, c in result["curves"].items():
        if c["returns"]:
            ax.plot(c["steps"], smooth(c["returns"], 20), label=LABELS[algo])
    # Shade the phases of the run that learned most (the highest final smoothed return).
    learned = {a: smooth(c["returns"], 20)[-1] for a, c in result["curves"].items() if c["returns"]}
    best = max(learned, key=learned.get) if learned else None
    ph = result["rows"][best].get("phases", {}) if best else {}
    if ph:
        end = ph["final_step"]
        for (a, b), name, color in (
            ((0, ph["exploration_end_step"]), "exploration", "tab:red"),
            ((ph["exploration_end_step"], ph["rapid_learning_end_step"]), "rapid learning", "tab:orange"),
            ((ph["rapid_learning_end_step"], end), "fine-tuning", "tab:green"),
        ):
            ax.axvspan(a, b, color=color, alpha=0.08)
            ax.text((a + b) / 2, 1.01, name, transform=ax.get_xaxis_transform(), ha="center", fontsize=8)
    ax.set(
        xlabel="environment steps",
        ylabel="training episode return (20-episode mean)",
        title=f"learning curves (phases of the {LABELS.get(best, '')} run shaded)",
    )
    ax.legend(fontsize=8)
    ax = axes[1]
    for algo, c in result["curves"].items():
        pr = c.get("progress")
        if pr and pr["step"]:
            ax.plot(pr["step"], pr["rms_mm"], "o-", ms=3, label=LABELS[algo])
    ik = result["rows"]["ik_pd"]["eval"]["circle"]["rms_position_mm"]
    ax.axhline(TARGET_MM, color="k", ls="--", lw=1, label="5 mm aim")
    ax.axhline(ik, color="tab:gray", ls=":", lw=1.5, label=f"IK+PD ({ik:.1f} mm)")
    ax.set_yscale("log")
    ax.set(
        xlabel="environment steps",
        ylabel="RMS position error on the circle (mm)",
        title="tracking error during training (deterministic policy)",
    )
    ax.legend(fontsize=8)
    ax = axes[2]
    keys = list(result["rows"])
    width = 0.8 / len(TRAJECTORIES)
    for k, traj in enumerate(TRAJECTORIES):
        vals = [result["rows"][r]["eval"][traj]["rms_position_mm"] for r in keys]
        ax.bar(np.arange(len(keys)) + (k - 1) * width, vals, width, label=traj.replace("_", "-"))
    ax.axhline(TARGET_MM, color="k", ls="--", lw=1)
    ax.set_xticks(np.arange(len(keys)), [result["rows"][r]["label"] for r in keys], rotation=20, fontsize=8)
    ax.set_yscale("log")
    ax.set(ylabel="RMS position error (mm, log)", title="trained on the circle; tested on all three")
    ax.legend(fontsize=8)
    fig.suptitle(
        "Stewart platform, every algorithm (shared 2-core machine; budgets in stewart_agents.json)", fontsize=10
    )
    fig.tight_layout()
    return fig


if __name__ == "__main__":
    raise SystemExit(main())
