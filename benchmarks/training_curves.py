"""Training curves of finished or stopped runs, side by side: what the agent did while it learned.

Reads each run's training log (the episodes it finished: step, return, length, success) from its
checkpoint (``run.pt`` of a run folder, or any checkpoint or policy file) and bins the episodes by
training step. Useful where a run was stopped because it was not learning: the measured curve is
the reason. Nothing is trained here::

    python benchmarks/training_curves.py --out underwater_offpolicy_training --bin 40000 \\
        --run "SAC (the row)=runs/sweeps/matrix/underwater_sac-600000/seed0/run.pt" \\
        --run "TD3, noise 0.1=runs/underwater_td3_noise01_killed300k/seed0/run.pt"

writes ``benchmarks/results/<out>.{json,png}``: per run, per bin of ``--bin`` steps, the episodes
that ended in it, their mean training return and length, and the share that succeeded (the
training policy's own episodes: exploring, with the training reward).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from course_lib.agents.checkpoint import read_checkpoint
from course_lib.records import result_header, save_figure, write_result


def binned(log: dict, bin_steps: int, last_step: int) -> list[dict]:
    """The episodes of a training log, in bins of ``bin_steps`` training steps."""
    ep = log["episodes"]
    steps, returns, lengths = (np.asarray(ep[k], float) for k in ("step", "return", "length"))
    success = np.array([np.nan if s is None else float(s) for s in ep["success"]])
    rows = []
    for start in range(0, max(last_step, 1), bin_steps):
        inside = (steps > start) & (steps <= start + bin_steps)
        n = int(inside.sum())
        rows.append(
            {
                "steps": [start, start + bin_steps],
                "episodes": n,
                "mean_return": float(returns[inside].mean()) if n else None,
                "mean_length": float(lengths[inside].mean()) if n else None,
                "success_rate": float(np.nanmean(success[inside]))
                if n and np.isfinite(success[inside]).any()
                else None,
            }
        )
    return rows


def plot(runs: dict, name: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    # an env without a success flag (standing: the figure is how long the robot stays up) shows episode length
    with_success = any(b["success_rate"] is not None for run in runs.values() for b in run["bins"])
    left = "success_rate" if with_success else "mean_length"
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for label, run in runs.items():
        mid = [np.mean(b["steps"]) / 1000 for b in run["bins"]]
        axes[0].plot(mid, [b[left] for b in run["bins"]], marker="o", ms=3, label=label)
        axes[1].plot(mid, [b["mean_return"] for b in run["bins"]], marker="o", ms=3, label=label)
    if with_success:
        axes[0].set(xlabel="training steps (k)", ylabel="success of the training episodes", ylim=(-0.05, 1.05))
    else:
        axes[0].set(xlabel="training steps (k)", ylabel="mean training episode length (steps)")
    axes[1].set(xlabel="training steps (k)", ylabel="mean training return")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, name)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", action="append", required=True, help="LABEL=PATH of a run's checkpoint")
    parser.add_argument("--bin", type=int, default=20_000, help="training steps per bin (default 20000)")
    parser.add_argument("--out", required=True, help="result file name in benchmarks/results")
    args = parser.parse_args(argv)
    runs = {}
    for item in args.run:
        label, sep, path = item.partition("=")
        if not sep or not Path(path).exists():
            parser.error(f"--run wants LABEL=PATH of an existing checkpoint, got {item!r}")
        data = read_checkpoint(path)
        runs[label] = {
            "path": path,
            "algo": data["algo"],
            "env_id": data["env_id"],
            "config": data["config"],
            "wrappers": data.get("wrappers"),
            "steps_trained": int(data["step"]),
            "bins": binned(data["log"], args.bin, int(data["step"])),
        }
        bins = runs[label]["bins"]
        success = " ".join("-" if b["success_rate"] is None else f"{b['success_rate']:.2f}" for b in bins)
        length = " ".join("-" if b["mean_length"] is None else f"{b['mean_length']:.0f}" for b in bins)
        print(f"{label}: {data['step']} steps; by bin of {args.bin}: success {success}; length {length}", flush=True)
    write_result(args.out, {**result_header("training_curves", budget={"bin_steps": args.bin}), "runs": runs})
    plot(runs, args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
