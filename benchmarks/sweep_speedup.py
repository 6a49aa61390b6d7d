"""The sweep's speed-up: 4 trials on a local Ray instance (2 at a time) against the same 4 in sequence.

Both runs are ``course_lib.sweep.run`` on the same trials (the mobile robot's PPO row, seeds 0-3,
a reduced budget): once with ``use_ray=False`` (one after another in this process, the way the
benchmarks ran seeds before), once on a local Ray instance sized to the machine with one CPU per
trial. The Ray wall-clock includes starting Ray and its workers. The same seeds must give the
same records both ways; the result file says whether they did. The machine is shared with other
jobs: the load average before and after each run is recorded beside the wall-clocks::

    python benchmarks/sweep_speedup.py                 # mobilenav PPO, 100k steps a trial, seeds 0-3
    python benchmarks/sweep_speedup.py --steps 20000   # a quick look

writes ``benchmarks/results/sweep_speedup.{json,png}``.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from course_lib import experiments, sweep
from course_lib.records import load_average, result_header, save_figure, write_result


def timed(label: str, exp, seeds, steps, root, use_ray: bool) -> dict:
    load_before, t0 = load_average(), time.time()
    start = time.perf_counter()
    result = sweep.run(
        exp, seeds, steps=steps, root=root, name=label, use_ray=use_ray, cpus_per_trial=1, progress=False
    )
    wall = time.perf_counter() - start
    failed = [t["name"] for t in result["trials"] if t["status"] != "finished"]
    if failed:
        raise SystemExit(f"{label}: trials {failed} failed: {[t.get('error') for t in result['trials']]}")
    print(
        f"{label}: {len(seeds)} trials in {wall:.1f} s (load {load_before[0]:.1f} -> {load_average()[0]:.1f})",
        flush=True,
    )
    trials = [
        {
            "seed": t["seed"],
            "start_s": round(t["started"] - t0, 1),
            "end_s": round(t["ended"] - t0, 1),
            "pid": t["pid"],
            "final_recent_return": t["record"]["final_recent_return"],
            "total_steps": t["record"]["total_steps"],
        }
        for t in result["trials"]
    ]
    return {
        "wall_clock_s": round(wall, 1),
        "scheduler": result["scheduler"],
        "workers": len({t["pid"] for t in trials}),
        "first_trial_started_s": min(t["start_s"] for t in trials),
        "load_average_before": load_before,
        "load_average_after": load_average(),
        "trials": trials,
    }


def plot(out: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 3.2))
    for row, key in enumerate(("sequential", "ray")):
        run = out[key]
        for t in run["trials"]:
            y = row + 0.3 * (t["seed"] % 2) - 0.15
            ax.barh(
                y,
                t["end_s"] - t["start_s"],
                left=t["start_s"],
                height=0.28,
                color=f"C{t['seed']}",
                edgecolor="k",
                lw=0.5,
            )
            ax.text(t["start_s"] + 1, y, f"seed {t['seed']}", va="center", fontsize=8)
        ax.plot([run["wall_clock_s"]] * 2, [row - 0.4, row + 0.4], "k-", lw=2)
    ax.set_yticks(
        [0, 1],
        [
            f"one after another\n{out['sequential']['wall_clock_s']:.0f} s",
            f"Ray, {out['ray']['workers']} at a time\n{out['ray']['wall_clock_s']:.0f} s",
        ],
    )
    ax.set(
        xlabel="seconds since the sweep started",
        title=f"{len(out['seeds'])} trials of {out['experiment']}, {out['steps']:,} steps each: "
        f"speed-up {out['speedup']:.2f}x",
    )
    fig.tight_layout()
    save_figure(fig, path.stem, dpi=100)
    plt.close(fig)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--robot", default="mobilenav")
    parser.add_argument("--algo", default="ppo")
    parser.add_argument("--seeds", default="0-3")
    parser.add_argument("--steps", type=int, default=100_000, help="training steps per trial")
    parser.add_argument(
        "--out", default="sweep_speedup", help="result name in benchmarks/results (default sweep_speedup)"
    )
    args = parser.parse_args()
    exp = experiments.get(args.robot, args.algo)
    seeds = sweep.parse_seeds(args.seeds)
    with tempfile.TemporaryDirectory(prefix="sweep_speedup_") as root:
        sequential = timed("sequential", exp, seeds, args.steps, root, use_ray=False)
        ray = timed("ray", exp, seeds, args.steps, root, use_ray=True)
    same = [t["final_recent_return"] for t in sequential["trials"]] == [t["final_recent_return"] for t in ray["trials"]]
    header = result_header(
        "sweep_speedup",
        note="2-core machine shared with other jobs while measuring; see each run's load_average_before/after",
    )
    out = {
        "benchmark": "benchmarks/sweep_speedup.py",
        "what": "wall-clock of a sweep's trials on a local Ray instance (one CPU each) against the same trials "
        "one after another in one process",
        **{k: header[k] for k in ("date", "machine")},
        "experiment": exp.name,
        "steps": args.steps,
        "seeds": seeds,
        "budget": {"total_steps_per_trial": args.steps, "trials": len(seeds)},
        "sequential": sequential,
        "ray": ray,
        "speedup": round(sequential["wall_clock_s"] / ray["wall_clock_s"], 2),
        "same_records": same,
    }
    path = write_result(args.out, out)
    plot(out, path.with_suffix(".png"))
    print(
        f"speed-up {out['speedup']:.2f}x ({sequential['wall_clock_s']:.0f} s -> {ray['wall_clock_s']:.0f} s); "
        f"same records both ways: {same}; wrote {args.out}"
    )


if __name__ == "__main__":
    main()
