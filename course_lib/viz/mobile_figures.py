"""The figures and tables of chapter 06 (the mobile robot), drawn from the result files and checkpoints.

    from course_lib.viz.mobile_figures import plot_held_out_paths, source_tables, plot_seed_success, table_3_rows
    rows = plot_held_out_paths(drivers, test_maps=(0, 1, 2), eval_options=EXP.eval_options)  # source Figure 2
    table_1, table_2 = source_tables(load_result("mobile_agents"))                         # source Tables 1, 2

The chapter shows what each figure means; these helpers hold the plotting and tabulating that a
reader need not see. Each takes the loaded result dict and reads every number from it.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from course_lib.envs.nav_maps import plot_map
from course_lib.evaluate import make_actor
from course_lib.viz.curves import mean_band

#: The chapter's colours for each driver (the source's Figure 2 uses the same three).
DRIVER_COLORS = {"APF": "tab:blue", "PPO": "tab:orange", "PPO+SIL": "tab:green"}
#: The labels of the mobile_seeds.json rows.
SEED_LABELS = {"ppo": "PPO", "ppo_sil": "PPO+SIL", "ppo_sil20": "PPO+SIL (20 updates)"}
#: The methods of the source's tables and the names of their rows in mobile_agents.json.
AGENT_KEYS = {"APF": "APF", "PPO": "mobilenav_ppo", "PPO+SIL": "mobilenav_ppo_sil"}


def drive_path(policy: Any, env: Any, seed: int, options: dict | None) -> tuple[np.ndarray, np.ndarray, dict]:
    """One deterministic episode: the (x, y) path from ``info["pose"]``, the contact points, the final info."""
    actor = make_actor(policy, deterministic=True)  # passes info to the APF (it needs the wheel encoders)
    if callable(getattr(policy, "reset", None)):
        policy.reset()
    obs, info = env.reset(seed=seed, options=options)
    path, contacts = [info["pose"][:2]], []
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(actor(obs, info))
        path.append(info["pose"][:2])
        if info["collision"]:
            contacts.append(info["pose"][:2])
        done = terminated or truncated
    return np.array(path), np.array(contacts).reshape(-1, 2), info


def plot_held_out_paths(
    drivers: dict[str, tuple[Any, Any]], test_maps: tuple[int, ...], eval_options: Callable[[int], dict]
) -> list[dict]:
    """Draw each driver's path on each test map (source Figure 2) and return one row per drive.

    ``drivers`` maps a label ("APF", "PPO", "PPO+SIL") to ``(policy, env)``; it must hold "APF", whose
    env draws the map. Episode ``k`` uses seed ``k`` and ``eval_options(k)`` (test map ``k``)."""
    fig, axes = plt.subplots(1, len(test_maps), figsize=(5.5 * len(test_maps), 3.8))
    rows = []
    for ax, k in zip(np.atleast_1d(axes), test_maps, strict=True):
        for label, (policy, env) in drivers.items():
            path, contacts, info = drive_path(policy, env, seed=k, options=eval_options(k))
            ax.plot(path[:, 0], path[:, 1], color=DRIVER_COLORS.get(label), lw=2, label=label)
            ax.plot(contacts[:, 0], contacts[:, 1], "rx", ms=10, mew=2)
            rows.append(
                {"test map": k, "driver": label, "success": bool(info["success"]), "contact": bool(info["collision"]),
                 "steps": len(path) - 1, "path length (m)": round(info["path_length"], 2)}
            )  # fmt: skip
        plot_map(drivers["APF"][1].unwrapped.nav_map, ax=ax)  # the map of this episode
        ax.set_title(f"held-out test map {k}")
    np.atleast_1d(axes)[0].legend(loc="upper left", fontsize=8)
    plt.tight_layout()
    plt.show()
    return rows


def source_tables(agents: dict) -> tuple[list[dict], list[dict]]:
    """The rows of Table 1 (training maps) and Table 2 (training vs held-out maps) from
    ``mobile_agents.json``: each source row, then the course's measured row beside it."""
    src, table = agents["source"], agents["table"]
    rows1, rows2 = [], []
    for method, key in AGENT_KEYS.items():
        s = src.get(method, {})
        rows1.append({"method": f"source: {method}", "success": s.get("success"), "mean steps": s.get("mean_steps"),
                      "to goal": None, "collisions": s.get("collisions"), "return": s.get("total_reward")})  # fmt: skip
        rows2.append({"method": f"source: {method}", "training maps": s.get("train_success"),
                      "test maps": s.get("test_success"), "drop (%)": s.get("drop")})  # fmt: skip
        if key not in table:
            continue
        r = table[key]["train"]
        rows1.append({"method": f"course: {method}", "success": r["success_rate"], "mean steps": r["mean_steps"],
                      "to goal": r["mean_steps_success"], "collisions": r["collisions"], "return": r["mean_return"]})  # fmt: skip
        tr, te = r["success_rate"], table[key]["test"]["success_rate"]
        drop = table[key].get("drop_percent", round(100 * (1 - te / tr), 1) if tr > 0 else None)  # older files lack it
        rows2.append({"method": f"course: {method}", "training maps": tr, "test maps": te, "drop (%)": drop})
    return rows1, rows2


def held_out_order(agents: dict) -> str:
    """The methods by held-out success, best first, and whether the order is the source's."""
    table = agents["table"]
    test = {m: table[k]["test"]["success_rate"] for m, k in AGENT_KEYS.items() if k in table}
    order = sorted(test, key=test.get, reverse=True)  # type: ignore[arg-type]
    matched = "(matched)" if order == ["PPO+SIL", "PPO", "APF"] else "(not matched)"
    return (
        "held-out success, best first: " + ", ".join(f"{m} {test[m]:.2f}" for m in order)
        + f" | the source's order: PPO+SIL, PPO, APF {matched}"
    )  # fmt: skip


def plot_seed_success(seeds: dict, ax: Any = None) -> Any:
    """Figure 1, measured: the mean held-out success over seeds of each row of ``mobile_seeds.json``,
    with its 95 % Student-t band, and the 80 % line of Table 3. Returns the axes."""
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4))
    for algo, runs in seeds["curves"].items():
        n = min(len(r["steps"]) for r in runs)  # the runs share their evaluation steps
        grid = runs[0]["steps"][:n]
        mean, lo, hi = mean_band([r["test_success"][:n] for r in runs])
        line = ax.plot(grid, mean, label=f"{SEED_LABELS.get(algo, algo)} ({len(runs)} seeds)")[0]
        ax.fill_between(grid, lo, hi, alpha=0.25, color=line.get_color())
    ax.axhline(0.8, ls=":", color="gray", label="80 % (Table 3)")
    ax.set(xlabel="environment steps (all envs)", ylabel="held-out success", ylim=(-0.02, 1.02),
           title="Figure 1, measured: mean and 95 % band over seeds")  # fmt: skip
    ax.legend()
    return ax


def table_3_rows(seeds: dict) -> list[dict]:
    """Table 3 from ``mobile_seeds.json``: per row, how many runs reached 80 % held-out success and the
    median steps and minutes they took (over the runs that reached it), beside the source's."""
    rows = []
    for algo, t3 in seeds["table_3"].items():
        label = SEED_LABELS.get(algo, algo)
        steps = [s for s in t3["steps_to_80"] if s is not None]
        walls = [w for w in t3["wall_s_to_80"] if w is not None]
        src = seeds.get("source_table_3", {}).get(label, {})
        rows.append(
            {"method": label, "runs reaching 80 %": f"{t3['reached']} / {t3['runs']}",
             "median steps to 80 %": int(np.median(steps)) if steps else "not reached",
             "median minutes to 80 %": round(float(np.median(walls)) / 60, 1) if walls else "not reached",
             "source: steps": src.get("steps"), "source: minutes": src.get("minutes")}
        )  # fmt: skip
    return rows


def plot_sil_updates(updates: dict) -> list[dict]:
    """Figure 3, measured: held-out success at the end against the SIL updates per rollout, each seed a
    dot, the mean with its std over seeds, the source's values as crosses. Returns the table's rows."""
    xs = updates["updates"]
    fig, ax = plt.subplots(figsize=(6, 3.8))
    rows = []
    for x in xs:
        vals = np.array([r["test_success"] for r in updates["runs"].get(str(x), [])], float)
        if len(vals) == 0:
            continue
        ax.scatter(np.full(len(vals), x), vals, color="tab:green", alpha=0.4, s=15)
        ax.errorbar(x, vals.mean(), yerr=vals.std(ddof=1) if len(vals) > 1 else 0, fmt="o", color="tab:green",
                    capsize=4, ms=8, label="course: mean, std over seeds" if x == xs[0] else None)  # fmt: skip
        rows.append({"SIL updates per rollout": x, "seeds": len(vals), "mean held-out success": float(vals.mean()),
                     "source": updates.get("source", {}).get(str(x))})  # fmt: skip
    src = {int(k): v for k, v in updates.get("source", {}).items()}
    if src:
        ax.plot(list(src), list(src.values()), "kx--", ms=9, label="source")
    ax.set(xlabel="SIL updates per PPO rollout (N)", ylabel="held-out success at the end", xticks=xs,
           ylim=(-0.02, 1.02), title="Figure 3, measured")  # fmt: skip
    ax.legend()
    plt.show()
    return rows


def training_records(agents: dict) -> list[str]:
    """One line per checkpoint that ``mobile_agents.json`` measured (steps, seed, minutes, date, notes), with
    a note where the checkpoint in ``course_lib/checkpoints`` now is a newer one than the one measured."""
    lines = []
    checkpoints = Path(__file__).resolve().parents[1] / "checkpoints"
    for key, rec in agents.get("training_records", {}).items():
        lines.append(f"{key}: {rec['total_steps']} steps, seed {rec['seed']}, {rec['wall_clock_s'] / 60:.1f} min, "
                     f"trained {rec.get('date')}: {rec.get('notes')}")  # fmt: skip
        try:
            current = json.loads((checkpoints / f"{key}.json").read_text())
        except (OSError, ValueError):
            continue
        if current.get("date") != rec.get("date"):
            lines.append(f"  note: the checkpoint here now was trained {current.get('date')}, not the one measured: "
                         "rerun python benchmarks/mobile_agents.py")  # fmt: skip
    return lines


def sil_variant_rows(results: dict[str, dict]) -> list[dict]:
    """One row per run of the PPO / PPO+SIL variants of ``benchmarks/mobile_bounded.py`` (its result files, by
    name): the held-out success of the deterministic policy at its peak and at the end, the sampled policy's at
    the end, the validation-kept policy's, and the policy's std at the end. A run stopped before its budget
    (left under ``partial``) is listed with the step it reached."""
    rows = []
    for file, data in results.items():
        runs = [(r, "finished") for r in data.get("runs", {}).values()]
        runs += [(r, "stopped") for r in data.get("partial", {}).values()]
        for run, status in runs:
            if not run.get("steps"):
                continue
            stds = run.get("policy_std") or [None]
            kept = run.get("kept") or {}
            rows.append(
                {"variant": run["variant"], "seed": run["seed"], "file": file,
                 "steps": run["steps"][-1] if status == "stopped" else run["total_steps"], "status": status,
                 "peak": max(run["test_success"]), "final": run["test_success"][-1],
                 "final, sampled": run["test_success_sampled"][-1], "kept (validation)": kept.get("test_success"),
                 "std at the end": stds[-1]}
            )  # fmt: skip
    return sorted(rows, key=lambda r: (r["variant"], r["seed"]))


def plot_driving_direction(data: dict, labels: dict[str, str], ax: Any = None) -> list[dict]:
    """Stacked bars from ``mobile_driving_direction.json``: for each checkpoint in ``labels`` (its key in the file ->
    a label), the share of held-out steps its deterministic policy drives backwards, turns on the spot and drives
    forwards, with its success written above the bar. Returns the table rows (deterministic and sampled policy)."""
    ax = ax or plt.subplots(figsize=(8, 3.4))[1]
    parts = (("backward_share", "backwards", "tab:red"), ("on_the_spot_share", "on the spot", "tab:gray"),
             ("forward_share", "forwards", "tab:green"))  # fmt: skip
    rows = []
    for i, (key, label) in enumerate(labels.items()):
        det, smp = data["checkpoints"][key]["deterministic"], data["checkpoints"][key]["sampled"]
        bottom = 0.0
        for part, name, colour in parts:
            ax.bar(i, det[part], bottom=bottom, color=colour, label=name if i == 0 else None)
            bottom += det[part]
        ax.text(i, 1.02, f"success {det['success_rate']:.2f}", ha="center", fontsize=7)
        rows.append(
            {"policy": label, "backwards": det["backward_share"], "forwards": det["forward_share"],
             "success": det["success_rate"], "contact": det["contact_rate"], "time-out": det["time_out_rate"],
             "sampled: backwards": smp["backward_share"], "sampled: success": smp["success_rate"]}
        )  # fmt: skip
    ax.set_xticks(range(len(labels)), list(labels.values()), fontsize=7)
    ax.set(ylabel="share of steps (deterministic)", ylim=(0, 1.12))
    ax.legend(fontsize=7, loc="lower right")
    return rows


def bounded_as_seeds(data: dict, labels: dict[str, str], source_table_3: dict | None = None) -> dict:
    """The runs of ``benchmarks/mobile_bounded.py`` (a result dict) in the shape of ``mobile_seeds.json``, for
    :func:`plot_seed_success` and :func:`table_3_rows`: ``labels`` maps a variant to its row's label. Steps to 80 %
    are those of the first evaluation at or above it; the minutes, its training wall-clock (``train_s``)."""
    curves: dict[str, list] = {}
    table_3: dict[str, dict] = {}
    for variant, label in labels.items():
        runs = sorted((r for r in data["runs"].values() if r["variant"] == variant), key=lambda r: r["seed"])
        if not runs:
            continue
        curves[label] = [{"seed": r["seed"], "steps": r["steps"], "test_success": r["test_success"]} for r in runs]
        first = [next((i for i, v in enumerate(r["test_success"]) if v >= 0.8), None) for r in runs]
        table_3[label] = {
            "steps_to_80": [None if i is None else r["steps"][i] for r, i in zip(runs, first, strict=True)],
            "wall_s_to_80": [None if i is None else r["train_s"][i] for r, i in zip(runs, first, strict=True)],
            "reached": sum(i is not None for i in first),
            "runs": len(runs),
            "final_test_success": [r["test_success"][-1] for r in runs],
        }
    return {"curves": curves, "table_3": table_3, "source_table_3": source_table_3 or {}}
