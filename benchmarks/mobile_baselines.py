"""Mobile robot baselines: the APF controller on the training and test maps, and the env's step rate.

Reproduces the APF rows of the source's Tables 1-2 ([sources: mobile robot]:
APF success 0.67 on the 5 training maps, 0.43 on 100 held-out maps) with
``course_lib.evaluate``, and measures ``MobileNav-v0`` steps per second on one core.

    python benchmarks/mobile_baselines.py            # about a minute

Writes ``benchmarks/results/mobile_baselines.json`` and ``mobile_baselines.png``.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

import course_lib  # noqa: E402
from course_lib.controllers.apf import APFController  # noqa: E402
from course_lib.envs.mobile_nav import MobileNavEnv  # noqa: E402
from course_lib.envs.nav_maps import plot_map  # noqa: E402
from course_lib.evaluate import compare  # noqa: E402
from course_lib.records import result_header, save_figure, write_result  # noqa: E402

ENV_ID = "course_lib/MobileNav-v0"
EPISODES = 100  # source 4.2-4.3: 100 evaluation episodes
SEED = 0
RATE_STEPS = 50_000
SOURCE = {
    "APF": {
        "train_success": 0.67,
        "test_success": 0.43,
        "table1_success": 0.65,
        "table1_mean_steps": 260,
        "table1_collisions": 0.6,
        "table1_total_reward": 40,
    }
}


def cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown"


def train_options(i: int) -> dict:
    return {"map_set": "train", "map_index": i % 5}  # 20 episodes per training map, start poses differ


def test_options(i: int) -> dict:
    return {"map_set": "test", "map_index": i}  # each held-out map once


def step_rate(n_steps: int) -> float:
    """Env steps per second with random actions (the policy's cost left out), resets included."""
    env = MobileNavEnv()
    env.action_space.seed(SEED)
    actions = [env.action_space.sample() for _ in range(n_steps)]
    env.reset(seed=SEED)
    start = time.perf_counter()
    for t, a in enumerate(actions):
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset(seed=SEED + t)
    return n_steps / (time.perf_counter() - start)


def trajectory(map_index: int, seed: int = SEED):
    """One APF episode on a test map: the path, and where it ended."""
    env = MobileNavEnv(map_set="test", map_index=map_index)
    apf = APFController()
    obs, info = env.reset(seed=seed)
    path = [info["pose"][:2]]
    while True:
        obs, _, term, trunc, info = env.step(apf.act(obs, info=info))
        path.append(info["pose"][:2])
        if term or trunc:
            return env.nav_map, np.array(path), info


def main() -> None:
    torch.set_num_threads(1)
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})  # one core
    header = result_header(
        "mobile_baselines",
        seeds=f"episode i uses seed {SEED} + i",
        cpu=cpu_name(),
        cores_used=1,
        note="2-core machine shared with other engineers' jobs while measuring; step rates are lower bounds",
    )
    t0 = time.perf_counter()

    results = {}
    for variant, kwargs in (("APF", {}), ("APF (GPS+IMU state)", {"state_source": "observation"})):
        for split, options in (("train", train_options), ("test", test_options)):
            results[(variant, split)] = course_lib.evaluate(
                APFController(**kwargs),
                ENV_ID,
                episodes=EPISODES,
                seed=SEED,
                reset_options=options,
                name=f"{variant} {split}",
                progress=False,
            )
            print(results[(variant, split)])
    apf_train, apf_test = results[("APF", "train")], results[("APF", "test")]
    per_map_train = [float(np.mean(apf_train.successes[i::5])) for i in range(5)]
    rate = step_rate(RATE_STEPS)
    print(f"step rate: {rate:.0f} steps/s on one core")
    print(compare({f"{v} {s}": r for (v, s), r in results.items()}))

    out = {
        **header,
        "env": ENV_ID,
        "episodes": EPISODES,
        "protocol": {
            "train": "episode i on training map i % 5 (20 episodes per map)",
            "test": "episode i on held-out test map i (100 maps, one episode each)",
            "collisions": "mean collision events per episode (= fraction of episodes ending in contact)",
        },
        "results": {f"{v} {s}": r.to_dict() for (v, s), r in results.items()},
        "apf_train_success_per_map": per_map_train,
        "apf_success_drop_percent": 100 * (1 - apf_test.success_rate / apf_train.success_rate)
        if apf_train.success_rate
        else None,
        "step_rate": {
            "steps_per_second": rate,
            "steps": RATE_STEPS,
            "actions": "uniform random",
            "sensors": 8,
            "target": 5000,
        },
        "source": SOURCE,
        "wall_time_s": time.perf_counter() - t0,
    }
    path = write_result("mobile_baselines", out)

    # -- the figure: success against the source, and APF paths on three test maps ----------
    fig, axes = plt.subplot_mosaic([["a", "a", "a", "b", "b", "b"], ["c", "c", "d", "d", "e", "e"]], figsize=(13, 6.5))
    ax = axes["a"]
    labels = ["train (5 maps)", "test (100 maps)"]
    ours = [apf_train.success_rate, apf_test.success_rate]
    gps = [results[("APF (GPS+IMU state)", s)].success_rate for s in ("train", "test")]
    src = [SOURCE["APF"]["train_success"], SOURCE["APF"]["test_success"]]
    xs = np.arange(2)
    ax.bar(xs - 0.27, ours, 0.27, label="APF, odometry (ours)")
    ax.bar(xs, gps, 0.27, label="APF, GPS+IMU state (ours)")
    ax.bar(xs + 0.27, src, 0.27, label="APF (source Table 2)", color="0.6")
    ax.set_xticks(xs, labels)
    ax.set_ylim(0, 1)
    ax.set_ylabel("success rate")
    ax.set_title(f"APF success over {EPISODES} episodes")
    ax.legend(fontsize=8)
    ax = axes["b"]
    ax.bar(range(5), per_map_train, color="C0")
    ax.set_xlabel("training map")
    ax.set_ylabel("APF success (20 episodes each)")
    ax.set_ylim(0, 1)
    ax.set_title(f"step rate: {rate:.0f} env steps/s on one core (8 IR rays)")
    for key, index in zip("cde", (0, 1, 2), strict=True):
        ax = axes[key]
        nav_map, path, info = trajectory(index)
        plot_map(nav_map, ax)
        ax.plot(path[:, 0], path[:, 1], color="C0", lw=1.5)
        if info["collision"]:
            ax.plot(*path[-1], "rx", ms=10, mew=2)
        outcome = "success" if info["success"] else "collision" if info["collision"] else "time out"
        ax.set_title(f"test map {index}: {outcome}, {len(path) - 1} steps", fontsize=9)
    fig.tight_layout()
    save_figure(fig, "mobile_baselines", dpi=90)
    print(f"wrote {path} in {out['wall_time_s']:.0f} s")


if __name__ == "__main__":
    main()
